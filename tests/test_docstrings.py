"""Every public module, class, function, method and property has a docstring, and the examples in them run.

"Public" is what the API reference documents (``docs/api/*.rst``, autodoc
with members): the modules of :func:`diskjet._reference.public_modules`, the
names each defines (those in its ``__all__``, or without a leading
underscore), and their methods and properties.
"""
import doctest
import importlib
import inspect

import pytest

from diskjet._reference import public_modules

MODULES = public_modules()


def _defined_here(module):
    """Public classes and functions defined in ``module`` (not imported into it)."""
    names = getattr(module, "__all__", None) or [n for n in vars(module) if not n.startswith("_")]
    for name in names:
        obj = getattr(module, name)
        target = getattr(obj, "py_func", obj)  # a Numba dispatcher: the function it compiles
        if (inspect.isclass(target) or inspect.isfunction(target)) and target.__module__ == module.__name__:
            yield name, obj


def _members(cls):
    for name, value in vars(cls).items():
        if name.startswith("_"):
            continue
        if isinstance(value, property) or inspect.isfunction(value) or isinstance(value, (classmethod, staticmethod)):
            yield name, value


def test_every_public_name_has_a_docstring():
    missing = []
    for module_name in MODULES:
        module = importlib.import_module(module_name)
        if not (module.__doc__ or "").strip():
            missing.append(module_name)
        for name, obj in _defined_here(module):
            if not (inspect.getdoc(obj) or "").strip():
                missing.append(f"{module_name}.{name}")
            if inspect.isclass(obj):
                for member, value in _members(obj):
                    doc = value.__doc__ if isinstance(value, property) else getattr(value, "__func__", value).__doc__
                    if not (doc or "").strip():
                        missing.append(f"{module_name}.{name}.{member}")
    assert not missing, f"public names without a docstring: {missing}"


@pytest.mark.parametrize("module_name", MODULES)
def test_docstring_examples(module_name):
    module = importlib.import_module(module_name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0

"""Sphinx extension of the diskjet documentation.

- Writes the generated reference pages (scene-file parameters, output
  variables, the physics each scene switches on) into ``docs/_generated/``
  before the sources are read, from :mod:`diskjet._reference`; the pages
  include them, so the reference always matches the code being documented.
- Leaves ``reliability`` out of the table of contents, with a note in its
  place, when ``docs/reliability.md`` is absent from the tree being built.
- Documents Numba-compiled functions of :mod:`diskjet.core` as functions
  (signature and docstring of the Python function they compile).
- Resolves references to re-exported names (``diskjet.Simulation``, or
  ``Particles`` inside :mod:`diskjet.simulation`) to the place where the API
  reference documents them (``diskjet.simulation.Simulation``,
  ``diskjet.particles.Particles``).
"""
import importlib
from pathlib import Path

from sphinx.ext.autodoc import FunctionDocumenter

RELIABILITY_NOTE = ("\n```{note}\nThe reliability notes (`docs/reliability.md`: guards, failure reports, "
                    "restarts, refused input, stress tests) are not part of this build.\n```\n")


def _write_reference(app):
    from diskjet._reference import write_pages

    write_pages(Path(app.srcdir) / "_generated")


def _reliability(app, docname, source):
    if docname != "index" or (Path(app.srcdir) / "reliability.md").exists():
        return
    text = source[0]
    text = text.replace("\nreliability\n", "\n", 1)
    source[0] = text.replace("<!-- reliability note -->", RELIABILITY_NOTE, 1)


class NumbaFunctionDocumenter(FunctionDocumenter):
    """A ``numba.njit`` dispatcher, documented as the Python function it compiles."""

    objtype = "numbafunction"
    directivetype = "function"
    priority = FunctionDocumenter.priority + 1

    @classmethod
    def can_document_member(cls, member, membername, isattr, parent):
        return hasattr(member, "py_func") and callable(getattr(member, "py_func"))

    def import_object(self, raiseerror=False):
        found = super().import_object(raiseerror)
        if found and hasattr(self.object, "py_func"):
            self.object = self.object.py_func
        return found


def _import_target(path):
    """The object a dotted name points to (module attribute chain), or None."""
    parts = path.split(".")
    for cut in range(len(parts) - 1, 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        try:
            for attr in parts[cut:]:
                obj = getattr(obj, attr)
        except AttributeError:
            return None
        return obj
    return None


def _canonical(obj):
    target = getattr(obj, "py_func", obj)
    module, qualname = getattr(target, "__module__", None), getattr(target, "__qualname__", None)
    return f"{module}.{qualname}" if module and qualname else None


def _resolve_reexport(app, env, node, contnode):
    if node.get("refdomain") != "py":
        return None
    target = node.get("reftarget", "")
    candidates = [target] + [f"{node[key]}.{target}" for key in ("py:class", "py:module") if node.get(key)]
    if node.get("py:module") and node.get("py:class"):
        candidates.append(f"{node['py:module']}.{node['py:class']}.{target}")
    for candidate in candidates:
        if not candidate.startswith("diskjet"):
            continue
        canonical = _canonical(_import_target(candidate))
        if canonical and canonical != target:
            domain = env.get_domain("py")
            found = domain.resolve_xref(env, node["refdoc"], app.builder, node["reftype"], canonical,
                                        node.copy(), contnode)
            if found is not None:
                return found
    return None


def setup(app):
    app.connect("builder-inited", _write_reference)
    app.connect("missing-reference", _resolve_reexport)
    app.connect("source-read", _reliability)
    app.setup_extension("sphinx.ext.autodoc")
    app.add_autodocumenter(NumbaFunctionDocumenter)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}

"""The package's structure: no import cycles, and no module reaches into another's private names.

Both checks read the source (``ast``), so they see every import, at module
level or inside a function, whether or not it runs in a test.

- An import of ``diskjet.a.b`` (absolute or relative, ``import`` or ``from``)
  is an edge to that module; ``from diskjet.a import b`` is an edge to
  ``diskjet.a.b`` when ``b`` is a module, else to ``diskjet.a``.  A package's
  ``__init__`` is the module of the package's name.  Importing a module also
  runs its parents' ``__init__``; those implied edges are left out (else every
  module of a package that re-exports its modules would be in a cycle).
- A private name is ``_name`` (not ``__name__``): ``obj._name`` where ``obj``
  is not ``self``, ``cls``, ``super()`` or ``type(self)``, and ``from module
  import _name`` from another module of the package.  A use that has a reason
  says so in a comment ``# private: <reason>`` on its line or the line before.
"""
import ast
import io
import re
import sys
import tokenize
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "diskjet"

#: the namedtuple methods, public although they start with an underscore
NAMEDTUPLE_API = {"_replace", "_asdict", "_fields", "_make", "_field_defaults"}

#: a reason for using a private name: "# private: ..." with some text after the colon
REASON = re.compile(r"#\s*private:\s*\S")

#: modules that still use other modules' private names, while the restructuring that removes them is under way
PENDING = set()


def package_modules():
    """Dotted name -> (path, whether it is a package's ``__init__``) of every module of diskjet."""
    modules = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        is_package = parts[-1] == "__init__"
        modules[".".join(parts[:-1] if is_package else parts)] = (path, is_package)
    return modules


MODULES = package_modules()


def _parse(name):
    path, _ = MODULES[name]
    return ast.parse(path.read_text(encoding="utf-8"), filename=str(path))


def _base(name, node):
    """The absolute name of the module an ``ImportFrom`` node imports from (relative imports resolved)."""
    if not node.level:
        return node.module
    _, is_package = MODULES[name]
    parts = name.split(".") if is_package else name.split(".")[:-1]
    parts = parts[:len(parts) - (node.level - 1)]
    return ".".join(parts + ([node.module] if node.module else []))


def imports_of(name):
    """(imported diskjet module, line) of every import in module ``name``, at any depth."""
    found = []
    for node in ast.walk(_parse(name)):
        if isinstance(node, ast.Import):
            found += [(alias.name, node.lineno) for alias in node.names if alias.name.split(".")[0] == "diskjet"]
        elif isinstance(node, ast.ImportFrom):
            base = _base(name, node)
            if base.split(".")[0] != "diskjet":
                continue
            for alias in node.names:
                submodule = f"{base}.{alias.name}"
                found.append((submodule if submodule in MODULES else base, node.lineno))
    return found


def import_graph():
    """module -> {imported module: first line of the import} over the modules of diskjet."""
    graph = {}
    for name in MODULES:
        edges = {}
        for target, line in imports_of(name):
            if target in MODULES and target != name:
                edges.setdefault(target, line)
        graph[name] = edges
    return graph


def strongly_connected(graph):
    """The strongly connected components of ``graph`` (Tarjan), each a sorted list."""
    index, low, on_stack, stack, components = {}, {}, set(), [], []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            components.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return components


def shortest_cycle(graph, start, members):
    """A shortest path ``start -> ... -> start`` inside ``members`` (breadth first)."""
    previous = {start: None}
    queue = [start]
    while queue:
        v = queue.pop(0)
        for w in sorted(graph[v]):
            if w == start:
                path = [v]
                while previous[path[-1]] is not None:
                    path.append(previous[path[-1]])
                return path[::-1] + [start]
            if w in members and w not in previous:
                previous[w] = v
                queue.append(w)
    return [start]


def describe_cycle(graph, path):
    steps = [path[0]]
    for a, b in zip(path, path[1:]):
        steps.append(f"-> {b} ({MODULES[a][0].relative_to(PACKAGE.parent)}:{graph[a][b]})")
    return " ".join(steps)


def cycles():
    """One line per import cycle: a shortest cycle of each strongly connected component."""
    graph = import_graph()
    return [describe_cycle(graph, shortest_cycle(graph, component[0], set(component)))
            for component in strongly_connected(graph) if len(component) > 1]


def _comment_lines(source):
    lines = set()
    for token in tokenize.generate_tokens(io.StringIO(source).readline):
        if token.type == tokenize.COMMENT and REASON.search(token.string):
            lines.add(token.start[0])
    return lines


def _own_object(node):
    """Whether ``node`` is ``self``, ``cls``, ``super()`` or ``type(self)``."""
    if isinstance(node, ast.Name):
        return node.id in ("self", "cls")
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
        if node.func.id == "super":
            return True
        return node.func.id == "type" and len(node.args) == 1 and _own_object(node.args[0])
    return False


def _private(name):
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__")) \
        and name not in NAMEDTUPLE_API


def private_uses(name):
    """``path:line: text`` of every use of another object's or module's private name in module ``name``."""
    path, _ = MODULES[name]
    source = path.read_text(encoding="utf-8")
    reasons = _comment_lines(source)
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Attribute) and _private(node.attr) and not _own_object(node.value):
            found.append((node.lineno, ast.unparse(node)))
        elif isinstance(node, ast.ImportFrom):
            base = _base(name, node)
            if base.split(".")[0] == "diskjet" and base != name:
                found += [(node.lineno, f"from {base} import {alias.name}") for alias in node.names
                          if _private(alias.name)]
    where = path.relative_to(PACKAGE.parent)
    return sorted({f"{where}:{line}: {text}" for line, text in found
                   if line not in reasons and line - 1 not in reasons})


# ---------------------------------------------------------------------------------------------------- the tests
def test_there_is_no_import_cycle():
    found = cycles()
    assert not found, "import cycles (a shortest one of each):\n" + "\n".join(found)


@pytest.mark.parametrize("name", [pytest.param(name, marks=pytest.mark.xfail(
    strict=False, reason="uses of other modules' private names that the restructuring is removing; "
                         "--runxfail lists them")) if name in PENDING else name for name in sorted(MODULES)])
def test_no_module_uses_private_names_of_another(name):
    found = private_uses(name)
    assert not found, f"{name} uses private names of other objects or modules (give the reason in a " \
                      f"'# private: ...' comment where one is needed):\n" + "\n".join(found)


# ------------------------------------------------------------------------------------- the checks can fail
def test_the_checks_see_function_level_and_relative_imports_and_private_names(tmp_path, monkeypatch):
    # a small package with a cycle through a function-level relative import and one private use of each form
    root = tmp_path / "diskjet"
    (root / "sub").mkdir(parents=True)
    (root / "__init__.py").write_text("")
    (root / "sub" / "__init__.py").write_text("from . import b\n")
    (root / "a.py").write_text("def f():\n    from .sub.b import g\n    return g\n")
    (root / "sub" / "b.py").write_text(
        "import diskjet.c\n"
        "def g(sim):\n"
        "    from .. import a\n"
        "    x = sim._state\n"
        "    # private: the test's own reason\n"
        "    y = sim._allowed\n"
        "    z = sim._too  # private: another reason\n"
        "    return self._mine, cls._ours, super()._base, type(self)._kind, t._replace(), sim.__dict__\n")
    (root / "c.py").write_text("from .sub.b import _helper\nfrom .a import f as _f\n")
    monkeypatch.setattr(sys.modules[__name__], "PACKAGE", root)
    monkeypatch.setattr(sys.modules[__name__], "MODULES", package_modules())
    assert set(MODULES) == {"diskjet", "diskjet.a", "diskjet.c", "diskjet.sub", "diskjet.sub.b"}
    assert import_graph()["diskjet.sub.b"] == {"diskjet.c": 1, "diskjet.a": 3}
    assert import_graph()["diskjet.sub"] == {"diskjet.sub.b": 1}
    found = cycles()
    assert found == ["diskjet.a -> diskjet.sub.b (diskjet/a.py:2) -> diskjet.a (diskjet/sub/b.py:3)"]
    assert private_uses("diskjet.sub.b") == ["diskjet/sub/b.py:4: sim._state"]
    assert private_uses("diskjet.c") == ["diskjet/c.py:1: from diskjet.sub.b import _helper"]


#: the longest a module may be: one job per module, readable in one sitting
MAX_LINES = 800


def test_no_module_is_longer_than_max_lines():
    long = {name: n for name, (path, _) in package_modules().items()
            if (n := len(path.read_text(encoding="utf-8").splitlines())) > MAX_LINES}
    assert not long, f"modules over {MAX_LINES} lines (split them by job): {long}"

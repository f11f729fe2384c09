"""A first run's Numba compilation, shared between two processes.

Numba compiles each function of :mod:`diskjet.core` the first time it is
called, one after another in one process, and keeps the machine code in its
disk cache.  The first default ``diskjet run`` after an installation therefore
spends most of its time compiling, on one core.  Before a run of a scene that
:data:`MANIFEST_FILE` describes, when the cache does not hold that scene's code
yet, :func:`compile_ahead` starts a helper process and both compile the
functions the run will call from Python, each taking the next function of the
list that neither has taken (the longest first), until none is left.  A function
that shares compiled callees with one the other process is compiling waits
until that one is done (the callees are then in the cache), while the process
takes the next function instead: otherwise both would compile the callees.  The run
then finds them compiled or in the cache.  A later run, or a cache that already
holds the code, costs one look into the cache.

The list (the function, the argument types of the call, and the seconds it
took to compile) is made by running the scene with an empty cache::

    python -m benchmarks.record_compile_manifest

(from a source checkout), which rewrites :data:`MANIFEST_FILE` (tests check that it still names what the
default run calls).  A function the list misses, or whose types have changed,
is compiled by the run itself as before: the list only ever saves time.

Set ``DISKJET_COMPILE_AHEAD=0`` in the environment to compile as the run goes,
in its own process only.
"""
import importlib
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import NamedTuple


#: the functions a default run (the ``accretion_disk`` scene) calls from Python, with their argument types
MANIFEST_FILE = Path(__file__).with_name("compile_manifest.txt")

#: the scenes whose runs the manifest describes
MANIFEST_SCENES = ("accretion_disk",)

#: environment variable that turns the shared compilation off (``0``)
ENVIRONMENT_SWITCH = "DISKJET_COMPILE_AHEAD"


class Entry(NamedTuple):
    """One compiled function of the manifest: where it lives, the argument types it is called with
    (Numba types), the seconds its compilation took when the manifest was recorded [s], and the names
    of the longer entries whose compiled callees it shares (it is compiled after them)."""

    module: str
    qualname: str
    args: tuple
    seconds: float
    after: tuple = ()

    @property
    def name(self):
        """``module.qualname``."""
        return f"{self.module}.{self.qualname}"


def _types_namespace():
    from numba.core import types

    namespace = {name: getattr(types, name) for name in dir(types) if not name.startswith("_")}
    namespace["__builtins__"] = {}
    return namespace


def read_manifest(path=MANIFEST_FILE):
    """The entries of a manifest file, longest compilation first (a list of :class:`Entry`)."""
    namespace = _types_namespace()
    entries = []
    for line in Path(path).read_text(encoding="utf-8").splitlines():
        if not line.strip() or line.startswith("#"):
            continue
        seconds, name, args, *after = line.split("\t")
        module, qualname = name.split(":")
        after = tuple(after[0].split(",")) if after and after[0] else ()
        entries.append(Entry(module, qualname, eval(args, namespace), float(seconds), after))
    entries.sort(key=lambda entry: -entry.seconds)
    return entries


def _type_text(numba_type):
    # the Numba type as text that read_manifest evaluates back to it: a first-class function type (the loops of
    # diskjet.core.ranges) as FunctionType(return_type(arguments)), every other type as its repr
    from numba.core import types

    if isinstance(numba_type, types.FunctionType):
        signature = numba_type.signature
        arguments = ", ".join(_type_text(argument) for argument in signature.args)
        return f"FunctionType({_type_text(signature.return_type)}({arguments}))"
    return repr(numba_type)


def _arguments_text(args):
    texts = [_type_text(argument) for argument in args]
    return "(" + ", ".join(texts) + ("," if len(texts) == 1 else "") + ")"


def write_manifest(entries, path=MANIFEST_FILE):
    """Write ``entries`` (:class:`Entry`) to a manifest file, longest compilation first."""
    lines = ["# The Numba functions a default `diskjet run` calls from Python: seconds of compilation when",
             "# recorded, module:function, argument types, and the entries whose compiled callees it shares.",
             "# Made by `python -m benchmarks.record_compile_manifest`; read by diskjet.compile_ahead."]
    for entry in sorted(entries, key=lambda entry: -entry.seconds):
        after = "\t" + ",".join(entry.after) if entry.after else ""
        lines.append(f"{entry.seconds:.2f}\t{entry.module}:{entry.qualname}\t{_arguments_text(entry.args)}{after}")
    Path(path).write_text("\n".join(lines) + "\n", encoding="utf-8")


def dispatcher(entry):
    """The Numba dispatcher an entry names, or None where the code no longer has it."""
    try:
        found = importlib.import_module(entry.module)
        for part in entry.qualname.split("."):
            found = getattr(found, part)
    except (ImportError, AttributeError):
        return None
    return found if hasattr(found, "compile") and hasattr(found, "py_func") else None


def in_cache(entry):
    """Whether Numba's disk cache holds the entry's function for its argument types."""
    function = dispatcher(entry)
    if function is None:
        return False
    if entry.args in function.overloads:
        return True
    try:
        # private: Numba has no public way to ask its disk cache without compiling on a miss
        return function._cache.load_overload(entry.args, function.targetctx) is not None
    except Exception:  # a cache that cannot be read is a cache without the code
        return False


def _claim(claims, index, mark=""):
    # the first process to create the entry's file compiles it (mark "done-": it has finished)
    try:
        os.close(os.open(os.path.join(claims, f"{mark}{index}"), os.O_CREAT | os.O_EXCL | os.O_WRONLY))
    except FileExistsError:
        return False
    return True


def _waits(entry, indices, claims):
    # whether an entry it follows is being compiled by another process now (claimed, not done)
    return any(os.path.exists(os.path.join(claims, str(index)))
               and not os.path.exists(os.path.join(claims, f"done-{index}"))
               for name in entry.after for index in indices.get(name, ()))


def compile_claimed(entries, claims):
    """Compile every entry that no other process has claimed in the folder ``claims``, in order.

    An entry whose ``after`` entries another process is compiling waits: the
    next entry that does not is taken first (the first waiting one when all
    wait).  Returns the names of the entries compiled here.  An entry that no
    longer compiles with its recorded types is skipped: the run compiles what
    it calls.
    """
    indices = {}
    for index, entry in enumerate(entries):
        indices.setdefault(entry.name, []).append(index)
    remaining = list(range(len(entries)))
    done = []
    while remaining:
        index = next((i for i in remaining if not _waits(entries[i], indices, claims)), remaining[0])
        remaining.remove(index)
        if not _claim(claims, index):
            continue
        entry = entries[index]
        function = dispatcher(entry)
        try:
            if function is not None:
                function.compile(entry.args)
                done.append(entry.name)
        except Exception:
            pass
        finally:
            _claim(claims, index, "done-")
    return done


def enabled(scene_name):
    """Whether a run of the scene named ``scene_name`` shares its first compilation (see the module)."""
    import numba

    return (scene_name in MANIFEST_SCENES and os.environ.get(ENVIRONMENT_SWITCH, "1") != "0"
            and not numba.config.DISABLE_JIT)


def compile_ahead(scene_name, manifest=MANIFEST_FILE):
    """Compile the functions of a run of ``scene_name`` in this process and a helper, if the cache lacks them.

    Returns the seconds spent [s] (0 when there was nothing to do: another
    scene, a warm cache, or ``DISKJET_COMPILE_AHEAD=0``).
    """
    if not enabled(scene_name):
        return 0.0
    started = time.perf_counter()
    try:
        entries = read_manifest(manifest)
    except (OSError, ValueError, SyntaxError, NameError, TypeError):  # an unreadable list: compile as the run goes
        return 0.0
    if not entries or in_cache(entries[0]):
        return 0.0
    claims = tempfile.mkdtemp(prefix="diskjet-compile-")
    try:
        helper = subprocess.Popen([sys.executable, "-m", "diskjet.compile_ahead", "helper", claims, str(manifest)],
                                  stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    except OSError:  # no second process: this one compiles the whole list
        helper = None
    try:
        compile_claimed(entries, claims)
        if helper is not None:
            try:
                helper.wait(timeout=60.0 + 4.0 * sum(entry.seconds for entry in entries))  # then in the cache
            except subprocess.TimeoutExpired:  # what it had not finished, the run compiles
                helper.kill()
                helper.wait()
    except BaseException:
        if helper is not None:
            helper.kill()
            helper.wait()
        raise
    finally:
        shutil.rmtree(claims, ignore_errors=True)
    return time.perf_counter() - started


def main(argv):
    """``helper CLAIMS MANIFEST``: the helper process of a run (started by :func:`compile_ahead`)."""
    if argv[:1] == ["helper"] and len(argv) == 3:
        compile_claimed(read_manifest(argv[2]), argv[1])
    else:
        raise SystemExit("usage: python -m diskjet.compile_ahead helper CLAIMS MANIFEST")


if __name__ == "__main__":
    main(sys.argv[1:])

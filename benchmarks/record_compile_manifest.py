"""Remake ``diskjet/compile_manifest.txt``: the Numba functions a default ``diskjet run`` calls from Python.

Run from a source checkout after changing a compiled function's arguments::

    python -m benchmarks.record_compile_manifest [PATH]

It runs the default scene (4 yr, figures included; about 2.5 minutes) in a new
process with an empty Numba cache and the shared compilation off, records each
function of diskjet compiled for a call from Python, with its argument types
and the seconds it took (its callees included), and writes them with
:func:`diskjet.compile_ahead.write_manifest`.  An entry whose compilation asks
for a callee that a longer entry compiled (one that took at least
:data:`SHARED_SECONDS`) is listed as following it, so that the two processes
of a first run do not compile that callee both at once.  Not a test.
"""
import os
import subprocess
import sys
import tempfile
import time

from numba.core import event
from numba.core.dispatcher import Dispatcher

from diskjet.compile_ahead import ENVIRONMENT_SWITCH, MANIFEST_FILE, Entry, write_manifest

#: a callee that took at least this long to compile [s] makes the entries that call it follow the one that compiled it
SHARED_SECONDS = 0.5


def _name(func):
    return f"{func.__module__}.{func.__qualname__}"


class _Recorder(event.Listener):
    # the diskjet functions compiled for calls from Python (depth 0), with their argument types and seconds; the
    # callees each one's compilation asked for, and the seconds of those it compiled itself
    def __init__(self):
        self.depth = 0
        self.open = []
        self.started = []
        self.entries = []
        self.uses = []
        self.callee_seconds = {}
        self.compiled_in = {}

    def asked(self, dispatcher):
        if self.open:
            self.open[-1][3].add(_name(dispatcher.py_func))

    def on_start(self, ev):
        if self.depth == 0:
            self.open.append((ev.data["dispatcher"].py_func, tuple(ev.data["args"]), time.perf_counter(), set()))
        self.started.append(time.perf_counter())
        self.depth += 1

    def on_end(self, ev):
        self.depth -= 1
        seconds = time.perf_counter() - self.started.pop()
        if self.depth > 0:
            name = _name(ev.data["dispatcher"].py_func)
            self.callee_seconds[name] = max(seconds, self.callee_seconds.get(name, 0.0))
            self.compiled_in.setdefault(name, len(self.entries))
        else:
            func, args, started, uses = self.open.pop()
            if func.__module__.startswith("diskjet."):
                self.entries.append(Entry(func.__module__, func.__qualname__, args, time.perf_counter() - started))
                self.uses.append(uses)
            else:  # not an entry: what it compiled belongs to none
                for name in [name for name, at in self.compiled_in.items() if at == len(self.entries)]:
                    del self.compiled_in[name]

    def with_order(self):
        """The entries, each with the longer entries that compiled a callee it asks for (``after``)."""
        result = []
        for index, entry in enumerate(self.entries):
            after = {self.entries[self.compiled_in[name]].name for name in self.uses[index]
                     if self.callee_seconds.get(name, 0.0) >= SHARED_SECONDS and name in self.compiled_in
                     and self.compiled_in[name] != index
                     and self.entries[self.compiled_in[name]].seconds > entry.seconds}
            result.append(entry._replace(after=tuple(sorted(after))))
        return result


def _record(outdir, path):
    recorder = _Recorder()
    event.register("numba:compile", recorder)
    compile_original = Dispatcher.compile

    def compile_traced(dispatcher, sig):
        recorder.asked(dispatcher)  # typing a call asks the callee's dispatcher, compiled or not
        return compile_original(dispatcher, sig)

    Dispatcher.compile = compile_traced
    from diskjet.cli import main as diskjet_main

    status = diskjet_main(["run", "-q", "--overwrite", "-o", outdir])
    if status != 0:
        raise SystemExit(f"the default run failed (exit status {status}); the manifest is unchanged")
    write_manifest(recorder.with_order(), path)
    print(f"{len(recorder.entries)} functions, {sum(e.seconds for e in recorder.entries):.1f} s of compilation: "
          f"wrote {path}")


def record_manifest(path=MANIFEST_FILE):
    """Run the default scene with an empty Numba cache (in a new process) and write what it compiled to ``path``."""
    with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as outdir:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache, **{ENVIRONMENT_SWITCH: "0"})
        subprocess.run([sys.executable, "-m", "benchmarks.record_compile_manifest", "--in-this-process", outdir,
                        str(path)], env=env, check=True)


if __name__ == "__main__":
    if sys.argv[1:2] == ["--in-this-process"]:
        _record(*sys.argv[2:4])
    else:
        record_manifest(*sys.argv[1:2])

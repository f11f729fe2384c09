"""Remake ``diskjet/compile_manifest.txt``: the Numba functions a default ``diskjet run`` calls from Python.

Run from a source checkout after changing a compiled function's arguments::

    python -m benchmarks.record_compile_manifest [PATH]

It runs the default scene (4 yr, figures included; about 2.5 minutes) in a new
process with an empty Numba cache and the shared compilation off, records each
function of diskjet compiled for a call from Python, with its argument types
and the seconds it took (its callees included), and writes them with
:func:`diskjet.compile_ahead.write_manifest`.  Not a test.
"""
import os
import subprocess
import sys
import tempfile
import time

from numba.core import event

from diskjet.compile_ahead import ENVIRONMENT_SWITCH, MANIFEST_FILE, Entry, write_manifest


class _Recorder(event.Listener):
    # the diskjet functions compiled for calls from Python (depth 0), with their argument types and seconds
    def __init__(self):
        self.depth = 0
        self.open = []
        self.entries = []

    def on_start(self, ev):
        if self.depth == 0:
            self.open.append((ev.data["dispatcher"].py_func, tuple(ev.data["args"]), time.perf_counter()))
        self.depth += 1

    def on_end(self, ev):
        self.depth -= 1
        if self.depth == 0:
            func, args, started = self.open.pop()
            if func.__module__.startswith("diskjet."):
                self.entries.append(Entry(func.__module__, func.__qualname__, args, time.perf_counter() - started))


def _record(outdir, path):
    recorder = _Recorder()
    event.register("numba:compile", recorder)
    from diskjet.cli import main as diskjet_main

    status = diskjet_main(["run", "-q", "--overwrite", "-o", outdir])
    if status != 0:
        raise SystemExit(f"the default run failed (exit status {status}); the manifest is unchanged")
    write_manifest(recorder.entries, path)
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

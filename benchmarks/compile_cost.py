"""Where the first run's compilation goes: per compiled function and per Numba compiler pass.

Run with an empty Numba cache, so that everything compiles::

    NUMBA_CACHE_DIR=$(mktemp -d) python -m benchmarks.compile_cost OUTDIR [--set KEY=VALUE ...]

It runs ``diskjet run`` of the default scene (or the scene and overrides given
after OUTDIR, passed on to the command line) to ``t_end = 0.01 yr`` and prints
the wall time, then the compiler passes and the functions that cost most, each
exclusive of the functions compiled inside it (from Numba's ``numba:compile``
and ``numba:run_pass`` events).  Not a test; the tables of
docs/performance.md ("The default disk run") come from it.
"""
import sys
import time

from numba.core import event


class _Exclusive(event.Listener):
    """Sums the time of nested events by key, each exclusive of the events inside it."""

    def __init__(self, key):
        self.key = key
        self.stack = []
        self.totals = {}

    def on_start(self, ev):
        self.stack.append([self.key(ev), time.perf_counter(), 0.0])

    def on_end(self, ev):
        name, started, inside = self.stack.pop()
        took = time.perf_counter() - started
        self.totals[name] = self.totals.get(name, 0.0) + took - inside
        if self.stack:
            self.stack[-1][2] += took


def _function(ev):
    func = ev.data["dispatcher"].py_func
    return f"{func.__module__}.{func.__qualname__}"


def _compiler_pass(ev):
    return ev.data["name"].split(" [")[0]


def _top(totals, count):
    return "\n".join(f"{seconds:8.2f}  {name}" for name, seconds in
                     sorted(totals.items(), key=lambda item: -item[1])[:count])


def main(argv):
    if not argv:
        raise SystemExit("usage: python -m benchmarks.compile_cost OUTDIR [scene] [--set KEY=VALUE ...]")
    functions = _Exclusive(_function)
    passes = _Exclusive(_compiler_pass)
    event.register("numba:compile", functions)
    event.register("numba:run_pass", passes)
    started = time.perf_counter()
    from diskjet.cli import main as diskjet_main

    code = diskjet_main(["run", "-q", "--overwrite", "--no-plots", "-o", argv[0], "--set", 'run.t_end="0.01 yr"',
                         *argv[1:]])
    wall = time.perf_counter() - started
    print(f"wall {wall:.1f} s (exit {code}); compilation {sum(functions.totals.values()):.1f} s in "
          f"{len(functions.totals)} functions")
    print("\nper compiler pass [s]\n" + _top(passes.totals, 12))
    print("\nper function [s]\n" + _top(functions.totals, 25))


if __name__ == "__main__":
    main(sys.argv[1:])

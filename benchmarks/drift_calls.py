"""Per-call times of the Kepler drift's parallel loops in one whole run (percentiles over the run).

Run from a source checkout::

    python -m benchmarks.drift_calls OUTDIR [scene args ...]

It runs ``diskjet run`` of Phantom's disc (``diskjet/bench/phantom_disc.toml``,
or the scene and ``--set`` overrides given after OUTDIR) with the three loops of
the moving-centre drift (``_mass_sums``, ``_kepler_heliocentric``,
``_to_inertial`` of :mod:`diskjet.core.kepler`) timed at every call, and prints
the wall time and the 10th, 50th, 90th and 99th percentiles of each loop's
calls [ms].  Not a test; the figures of docs/performance/phantom_disc.md ("The
drift row's spread") come from it.
"""
import sys
import time

import numpy as np


def main(argv):
    if not argv:
        raise SystemExit("usage: python -m benchmarks.drift_calls OUTDIR [scene] [--set KEY=VALUE ...]")
    import diskjet.core.kepler as kepler
    from diskjet import cli

    times = {}
    for name in ("_mass_sums", "_kepler_heliocentric", "_to_inertial"):
        loop = getattr(kepler, name)
        calls = times[name] = []

        def timed(*args, _loop=loop, _calls=calls):
            started = time.perf_counter()
            result = _loop(*args)
            _calls.append(time.perf_counter() - started)
            return result

        setattr(kepler, name, timed)  # the drift looks its loops up in the module at each call
    scene = argv[1:] or ["diskjet/bench/phantom_disc.toml"]
    started = time.perf_counter()
    try:
        cli.main(["run", *scene, "-o", argv[0], "--overwrite", "-q", "--no-plots"])
    except SystemExit:
        pass
    print(f"wall {time.perf_counter() - started:.1f} s")
    for name, calls in times.items():
        ms = np.array(calls) * 1e3
        if ms.size:
            p10, p50, p90, p99 = np.percentile(ms, [10, 50, 90, 99])
            print(f"{name:22s} {ms.size:6d} calls, {ms.sum() / 1e3:6.2f} s; p10 {p10:.3f}  p50 {p50:.3f}  "
                  f"p90 {p90:.3f}  p99 {p99:.3f} ms")


if __name__ == "__main__":
    main(sys.argv[1:])

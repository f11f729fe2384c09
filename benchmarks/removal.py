"""What taking a few particles out of a large state costs: ``Simulation.remove_particles`` against the old ways.

Run with ``python -m benchmarks.removal [--n 1000000] [--removed 4] [--repeats 7]``.

A state of the arrays a block-step disc holds (22 arrays, 240 bytes a
particle: four (N, 3) float64, eleven float64 and seven int64 columns) loses
``--removed`` rows chosen at random from its last 95% (an accreting sink's
particles lie all along the Morton curve).  Timed, median of ``--repeats``, in
milliseconds:

- ``runs moved``: ``diskjet.state.drop_rows`` (called by
  ``Simulation.remove_particles``) for a few rows: each run between the
  removed rows moved by one overlapping numpy copy, those before a split down
  and those after it up, whichever are fewer;
- ``compiled loop``: ``core.integrate.drop_rows``, its way for many rows;
- ``permutation``: every array permuted in place into a new order through
  an N-value work array (``core.integrate.permute_scalar``, ``permute_columns``),
  as a Morton sort of the survivors after every event did.

The numbers depend on the machine's memory bandwidth and load: compare the
rows of one run.
"""
import argparse
import time

import numpy as np

from diskjet import state
from diskjet.core import integrate as core_integrate


def _state(n, rng):
    return ([rng.random((n, 3)) for _ in range(4)] + [rng.random(n) for _ in range(11)]
            + [np.arange(n, dtype=np.int64) for _ in range(7)])


def _timed(arrays, step):
    clock = time.perf_counter()
    for values in arrays:
        step(values)
    return 1e3 * (time.perf_counter() - clock)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=1_000_000)
    parser.add_argument("--removed", type=int, default=4)
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args(argv)
    rng = np.random.default_rng(1)
    arrays = _state(args.n, rng)
    print(f"{len(arrays)} arrays, {sum(a.nbytes for a in arrays) / args.n:.0f} bytes a particle, N = {args.n}, "
          f"{args.removed} rows removed")
    scratch = np.empty(args.n)
    ways = {
        "runs moved": lambda values, removed: state.drop_rows(values, removed),
        "compiled loop": lambda values, removed: core_integrate.drop_rows(
            values.reshape(-1).view(np.int64), removed, values.size // values.shape[0]),
    }
    times = {name: [] for name in (*ways, "permutation")}
    for repeat in range(args.repeats + 1):  # the first round compiles
        for name, way in ways.items():
            n = arrays[0].shape[0]
            removed = np.sort(rng.choice(np.arange(n // 20, n), args.removed, replace=False)).astype(np.int64)
            kept = []
            elapsed = _timed(arrays, lambda values: kept.append(way(values, removed)))
            # the rows kept: drop_rows' view, the compiled loop's first rows
            arrays = [view if view is not None else values[:n - args.removed] for view, values in zip(kept, arrays)]
            if repeat:
                times[name].append(elapsed)
        m = arrays[0].shape[0]
        order = np.arange(m)
        order[::1000] = order[::1000][::-1]  # nearly the identity, as the next sort of a sorted state is

        def permute(values):
            if values.ndim == 2:
                core_integrate.permute_columns(values, order, scratch[:m])
            else:
                core_integrate.permute_scalar(values, order, scratch[:m].view(values.dtype))

        elapsed = _timed(arrays, permute)
        if repeat:
            times["permutation"].append(elapsed)
    for name, values in times.items():
        print(f"{name:14s} {np.median(values):7.1f} ms  (range {min(values):.1f}-{max(values):.1f})")


if __name__ == "__main__":
    main()

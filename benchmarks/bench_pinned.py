"""Time the same work on two versions of diskjet: the disk with the physics and time stepping pinned.

Run it once per checkout, as a script, with ``PYTHONPATH`` naming the code to time::

    PYTHONPATH=/path/to/old-checkout python benchmarks/bench_pinned.py --rounds 3
    PYTHONPATH=. python benchmarks/bench_pinned.py --rounds 3

(alternate the two, several times, on a quiet machine, and compare the medians).
The cases are those of the ``scaling`` and ``timesteps`` families with the
scene pinned by :mod:`reference_states` (the seed's toroidal field held at the
origin, the leapfrog and, unless a case asks for block steps, global steps),
so that a version whose defaults have changed still does the same work: the
final states of the two versions are the same to the last bit wherever
``python -m benchmarks.reference_states --compare`` says so.

- ``quiet-1e4``: 100 global steps of the quiet disk (no field, no infall) of
  10,000 particles on 2 threads, after 3 untimed steps;
- ``quiet-1e5``: 10 such steps of 100,000 particles on 1 thread;
- ``wide-block``: the block-step wide disk (R_out/R_in = 30) of 10,000
  particles to 2 yr on 2 threads, after the first forces.

Prints one JSON line per round: case -> wall time [s].  Not a test.
"""
import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(1, str(Path(__file__).resolve().parent))  # reference_states, after the code on PYTHONPATH

import numba  # noqa: E402

from reference_states import SEED_DISK, WIDE, pinned_stepping  # noqa: E402

QUIET = ["infall_fraction=0", 'field_strength="0 G"']


def _scene(overrides):
    from diskjet.scenes import load_scene

    return load_scene("accretion_disk", overrides=pinned_stepping("accretion_disk", SEED_DISK + overrides))


def quiet_steps(n, steps, threads):
    """Wall time [s] of ``steps`` global leapfrog steps of the quiet disk of ``n`` particles on ``threads``."""
    numba.set_num_threads(threads)
    sim = _scene([f"n_particles={n}"] + QUIET).build()
    for _ in range(3):
        sim.step()  # untimed: compiles or loads the passes, and lets the smoothing lengths settle
    started = time.perf_counter()
    for _ in range(steps):
        sim.step()
    return time.perf_counter() - started


def wide_block(threads):
    """Wall time [s] of the block-step wide disk (10,000 particles) from its first forces to 2 yr."""
    numba.set_num_threads(threads)
    scene = _scene(WIDE + ["n_particles=10000", "run.block=true", 'run.t_end="2 yr"'])
    sim = scene.build()
    initialise = getattr(sim, "initialise", None) or getattr(sim, "_ensure_initialised")  # older versions
    initialise()
    started = time.perf_counter()
    sim.evolve(scene.t_end)
    return time.perf_counter() - started


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=1, help="rounds of every case (one JSON line each)")
    args = parser.parse_args(argv)
    import diskjet

    for _ in range(max(1, args.rounds)):
        row = {"code": str(Path(diskjet.__file__).resolve().parent.parent),
               "quiet-1e4 (100 steps, 2 threads)": quiet_steps(10000, 100, 2),
               "quiet-1e5 (10 steps, 1 thread)": quiet_steps(100000, 10, 1),
               "wide-block (2 yr, 2 threads)": wide_block(2)}
        print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()

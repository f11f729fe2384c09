"""Tree self-gravity: time per force evaluation against N and theta, and REBOUND's tree on the same problem.

Usage::

    python benchmarks/bench_gravity.py                      # N = 1e4, 1e5, 1e6; writes docs/performance/gravity.md
    python benchmarks/bench_gravity.py --sizes 10000 100000 --threads 2 --rebound-max-n 100000

The problem is a Plummer sphere (G = M = a = 1, cut at 20 a, equal masses,
no softening).  For each N and theta the script times a complete diskjet
force evaluation (Morton sort, tree build, node moments, walk) and reports
particle-forces per second, the median and 99th-percentile relative force
error on 1000 random particles against exact direct summation, and, in the
same run, REBOUND's own Barnes-Hut tree (``gravity = "tree"``, same theta,
leapfrog, one step with a negligible dt so its accelerations belong to the
same positions) with its time and errors.  REBOUND's PyPI wheel runs on one
thread.

The force evaluations are those of :mod:`diskjet.bench.gravity` (the
benchmark suite, ``python -m diskjet.bench``).  Not part of the test run
(pytest collects ``tests/`` only).
"""
import argparse
import datetime
import os
import platform
from pathlib import Path

import numba
import numpy as np

from diskjet.bench.gravity import diskjet_forces, direct_reference, errors, rebound_forces
from diskjet.scenes.plummer import plummer_sphere

ROOT = Path(__file__).resolve().parents[1]


def run(sizes, thetas, thread_counts, rebound_max_n, repeats, seed=1):
    rng = np.random.default_rng(seed)
    rows = []
    # compile outside the timings
    small, _ = plummer_sphere(2000, rng)
    diskjet_forces(small, np.full(2000, 1 / 2000), 0.5)
    for n in sizes:
        pos, _ = plummer_sphere(n, rng)
        mass = np.full(n, 1.0 / n)
        targets = np.sort(rng.choice(n, min(1000, n), replace=False)).astype(np.int64)
        ref = direct_reference(pos, mass, targets)
        for theta in thetas:
            rebound_row = {}
            if n <= rebound_max_n:
                racc, rseconds = rebound_forces(pos, mass, theta, targets)
                rmed, rp99 = errors(racc, ref)
                rebound_row = dict(rebound_seconds=rseconds, rebound_rate=n / rseconds, rebound_median=rmed,
                                   rebound_p99=rp99)
            for threads in thread_counts:
                numba.set_num_threads(threads)
                best = np.inf
                for _ in range(repeats):
                    acc, seconds, interactions = diskjet_forces(pos, mass, theta)
                    best = min(best, seconds)
                med, p99 = errors(acc[targets], ref)
                row = {"n": n, "theta": theta, "threads": threads, "seconds": best, "rate": n / best,
                       "median": med, "p99": p99, "interactions": interactions / n, **rebound_row}
                rows.append(row)
                print(format_row(row), flush=True)
    return rows


def format_row(row):
    text = (f"| {row['n']:.0e} | {row['theta']:.1f} | {row['threads']} | {row['seconds']:.3f} | {row['rate']:.3g} | "
            f"{row['median']:.1e} | {row['p99']:.1e} | {row['interactions']:.0f} |")
    if "rebound_seconds" in row:
        text += (f" {row['rebound_seconds']:.3f} | {row['rebound_rate']:.3g} | {row['rebound_p99']:.1e} | "
                 f"{row['rebound_seconds'] / row['seconds']:.1f} |")
    else:
        text += " - | - | - | - |"
    return text


def write_markdown(rows, path, thread_counts, command, load_start):
    import rebound

    load = os.getloadavg() if hasattr(os, "getloadavg") else ("n/a",)
    lines = [
        "# Tree gravity performance",
        "",
        f"Written by `benchmarks/bench_gravity.py` on {datetime.date.today().isoformat()}: "
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, diskjet on "
        f"{' and '.join(map(str, thread_counts))} Numba thread(s) (numba {numba.__version__}, threading layer "
        f"{numba.threading_layer()}), REBOUND {rebound.__version__} (one thread). Load average (1 min) at the "
        f"start {load_start:.2f}, at the end {load[0]:.2f}.",
        "",
        "Problem: Plummer sphere, G = M = a = 1, no softening. One force evaluation of diskjet is the Morton sort, "
        "tree build, node moments and the walk; REBOUND's is one leapfrog step with its tree "
        "(`gravity = \"tree\"`, `opening_angle2 = theta^2`). Errors: relative force error "
        "|a - a_direct| / |a_direct| on 1000 random particles against exact direct summation.",
        "",
        "| N | theta | threads | diskjet s/eval | particle-forces/s | median error | 99th pct error "
        "| interactions/particle | REBOUND s/step | REBOUND forces/s | REBOUND 99th pct "
        "| time ratio REBOUND/diskjet |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    lines += [format_row(row) for row in rows]
    lines += [
        "",
        "Notes:",
        "",
        "- diskjet walks the tree once per group of up to 128 particles and accepts a node for the whole "
        "group when its size is below theta times the distance from its centre of mass to the group's box. "
        "That is stricter than REBOUND's per-particle test at the same theta: diskjet evaluates more "
        "interactions per particle and its errors are several times smaller. The far field (accepted "
        "nodes) is summed in single precision on vector units, the near field in double precision.",
        "- Times are the fastest of the repeats; on a shared machine the load of other processes "
        "slows both codes (a busy second core stalls diskjet's two threads at every parallel region).",
        "",
        f"Reproduce: `{command}`",
        "",
    ]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[10_000, 100_000, 1_000_000])
    parser.add_argument("--thetas", type=float, nargs="+", default=[0.3, 0.5, 0.7])
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2], help="Numba thread counts to time")
    parser.add_argument("--rebound-max-n", type=int, default=100_000,
                        help="largest N also run with REBOUND (its tree takes ~40 s per step at 1e6)")
    parser.add_argument("--repeats", type=int, default=5, help="timings per case (the fastest is kept)")
    parser.add_argument("--output", default=str(ROOT / "docs" / "performance" / "gravity.md"))
    args = parser.parse_args()
    load_start = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    rows = run(args.sizes, args.thetas, args.threads, args.rebound_max_n, args.repeats)
    command = "python benchmarks/bench_gravity.py " + " ".join(
        [f"--sizes {' '.join(map(str, args.sizes))}", f"--thetas {' '.join(map(str, args.thetas))}",
         f"--threads {' '.join(map(str, args.threads))}", f"--rebound-max-n {args.rebound_max_n}"])
    write_markdown(rows, Path(args.output), args.threads, command, load_start)
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()

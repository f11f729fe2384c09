"""Wall time of a sweep on a 2-worker LocalCluster against the same runs one after another.

Run with ``python -m benchmarks.bench_sweep [--runs 8] [--particles 2000] [--t-end "1 yr"] [--workers 2]``.

The runs are accretion-disk scenes that differ in magnetisation (and seed),
each with one Numba thread.  Three timings of the same runs:

- **serial**: one after another in this process, after a warm-up run that
  loads the compiled kernels (so it is the best case for serial);
- **sweep**: ``run_sweep`` on a LocalCluster that is already up (each worker
  still loads the compiled kernels on its first run);
- **sweep + start**: the same including the start of the LocalCluster, as
  ``diskjet sweep`` does it.

The ratios serial / sweep are the speed-up; on N free cores it approaches N as
the runs get longer against the per-worker start-up.  "Runs at once" is the
sum of the runs' own wall times over the sweep's (the workers' overlap).  The
machine may be shared: compare the ratios of one invocation, and read them
with the load average and the free cores printed (``workers`` pure-Python busy
loops side by side against one alone).  Prints a Markdown table.
"""
import argparse
import os
import platform
import shutil
import tempfile
import time
from pathlib import Path

from diskjet.sweep import parse_sweep, run_sweep


def sweep_for(runs, particles, t_end):
    """A 1-D sweep over the magnetisation with ``runs`` values."""
    document = {
        "scene": "accretion_disk",
        "set": {"n_particles": particles, "run": {"t_end": t_end, "n_snapshots": 2, "diagnostics_per_snapshot": 5}},
        "vary": {"magnetisation": {"start": 1.0, "stop": 4.0, "num": runs}},
    }
    return parse_sweep(document, text=f"# bench_sweep: {runs} runs, {particles} particles, t_end {t_end}\n")


def _spin(_):
    start = time.perf_counter()
    total = 0
    for i in range(10_000_000):
        total += i
    return time.perf_counter() - start


def free_cores(workers):
    """Cores the machine gives to ``workers`` busy processes at once (a pure-Python loop alone, then side by side)."""
    import multiprocessing

    alone = _spin(0)
    with multiprocessing.get_context("spawn").Pool(workers) as pool:
        pool.map(_spin, range(workers))  # start-up of the pool out of the timing
        start = time.perf_counter()
        pool.map(_spin, range(workers), chunksize=1)
        together = time.perf_counter() - start
    return workers * alone / together


def timed(function):
    start = time.perf_counter()
    result = function()
    return time.perf_counter() - start, result


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=8)
    parser.add_argument("--particles", type=int, default=2000)
    parser.add_argument("--t-end", default="1 yr")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    from distributed import Client

    from diskjet.sweep.execute import local_cluster

    sweep = sweep_for(args.runs, args.particles, args.t_end)
    work = Path(tempfile.mkdtemp(prefix="bench_sweep-"))
    try:
        warm = sweep_for(1, 300, "0.05 yr")
        run_sweep(warm, work / "warm", serial=True, progress=False)  # compiled kernels loaded in this process
        serial, report = timed(lambda: run_sweep(sweep, work / "serial", serial=True, progress=False))
        assert report.complete, report.describe()
        with local_cluster(workers=args.workers) as cluster, Client(cluster) as client:
            parallel, report = timed(lambda: run_sweep(sweep, work / "sweep", client=client, progress=False))
        assert report.complete, report.describe()
        # runs in progress at once, on average: the runs' own wall times over the sweep's
        overlap = sum(s["wall_s"] for s in report.summaries.values()) / parallel
        with_start, report = timed(lambda: run_sweep(sweep, work / "sweep_start", workers=args.workers,
                                                     progress=False, log=None))
        assert report.complete, report.describe()
        steps = sum(s["steps"] for s in report.summaries.values())
        cores_free = free_cores(args.workers)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    print(f"{args.runs} runs of accretion_disk, {args.particles} particles to t_end = {args.t_end} "
          f"({steps / args.runs:.0f} steps each), 1 Numba thread per run; {platform.machine()}, "
          f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}; {args.workers} busy processes got "
          f"{cores_free:.2f} cores' worth just after")
    print()
    print("| runs | workers | serial (s) | sweep (s) | sweep + cluster start (s) | serial / sweep | "
          "serial / (sweep + start) | runs at once |")
    print("|---|---|---|---|---|---|---|---|")
    print(f"| {args.runs} | {args.workers} | {serial:.1f} | {parallel:.1f} | {with_start:.1f} | "
          f"{serial / parallel:.2f} | {serial / with_start:.2f} | {overlap:.2f} |")
    return 0


if __name__ == "__main__":  # the guard matters: Dask starts its worker processes by re-importing this module
    raise SystemExit(main())

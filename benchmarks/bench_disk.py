"""The default disk-and-jet run: wall time, particle updates per second, and jet flux against resolution.

Run with ``python -m benchmarks.bench_disk [--repeats 3] [--sizes 1e4 3e4 1e5] [--threads 2]``.

1. The default run (``diskjet run``: the ``accretion_disk`` scene with its
   defaults) ``repeats`` times in a fresh process each, timed from the command
   line to the end (start-up, Numba cache load, stepping, output; no plots):
   median and spread of the wall time and of the particle updates per second.
2. A resolution study: the default scene at each ``--sizes`` particle number,
   reporting the jet mass (north + south) at the end, the time-averaged outflow
   rate over the second half of the run, the north/south ratio and the
   mean angle from the axis, and the relative change against the next resolution, so the
   table says whether the jet mass flux has converged.

Writes ``docs/performance/disk.md``; the numbers depend on the machine and
its load: compare rows measured in one run.
"""
import argparse
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

DOC = Path(__file__).resolve().parent.parent / "docs" / "performance" / "disk.md"


def run_default(outdir, threads, extra=()):
    env = dict(os.environ, NUMBA_NUM_THREADS=str(threads))
    cmd = [sys.executable, "-m", "diskjet.cli", "run", "-o", str(outdir), "-q", "--no-plots", "--overwrite"]
    for item in extra:
        cmd += ["--set", item]
    start = time.perf_counter()
    subprocess.run(cmd, check=True, env=env, stdout=subprocess.DEVNULL)
    return time.perf_counter() - start


def summary(outdir):
    import diskjet

    ds = diskjet.open_run(outdir)
    late = ds.time >= 0.5 * float(ds.time[-1])
    flux = float((ds.outflow_rate_north + ds.outflow_rate_south).where(late).mean("time"))
    jet = float(ds.mass_jet_north[-1] + ds.mass_jet_south[-1])
    ratio = float(ds.mass_jet_north[-1] / ds.mass_jet_south[-1]) if float(ds.mass_jet_south[-1]) > 0 else np.nan
    return dict(jet=jet, flux=flux, ratio=ratio, angle=float(ds.jet_mean_angle[-1]),
                steps=int(ds.n_steps[-1]), stepping=float(ds.wall_time[-1]),
                rate=float(ds.particle_updates_per_second[1:].median()), mass_units=ds.mass_disk.attrs["units"],
                rate_units=ds.outflow_rate_north.attrs["units"],
                total=float(ds.mass_total[0]))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--sizes", type=float, nargs="*", default=[1e4, 3e4, 1e5])
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--t-end", default="4 yr", help="simulated time of the resolution study (default 4 yr)")
    parser.add_argument("--no-write", action="store_true", help="print only")
    args = parser.parse_args(argv)
    lines = [f"# The default disk-and-jet run\n",
             f"Machine: {platform.machine()}, {os.cpu_count()} cores, {args.threads} Numba threads, Python "
             f"{platform.python_version()}. Command: `python -m benchmarks.bench_disk --repeats {args.repeats} "
             f"--sizes {' '.join(f'{s:g}' for s in args.sizes)} --threads {args.threads} --t-end '{args.t_end}'`. "
             f"Load average at the start: {os.getloadavg()[0]:.1f}.\n"]
    with tempfile.TemporaryDirectory() as tmp:
        walls, rates = [], []
        for k in range(args.repeats):
            out = Path(tmp) / f"default{k}"
            walls.append(run_default(out, args.threads))
            s = summary(out)
            rates.append(s["rate"])
            print(f"default run {k + 1}: {walls[-1]:.1f} s wall, {rates[-1]:.3g} particle updates/s", flush=True)
        lines += ["## Wall time of `diskjet run` (defaults: N = 10,000, 4 yr)\n",
                  "| runs | wall time median [s] | min | max | particle updates/s (median) | steps |",
                  "|---|---|---|---|---|---|",
                  f"| {args.repeats} | {statistics.median(walls):.1f} | {min(walls):.1f} | {max(walls):.1f} | "
                  f"{statistics.median(rates):.3g} | {s['steps']} |\n",
                  "Particle updates per second: the median over the diagnostics rows of the updates per second of "
                  "stepping (no start-up, no output).\n"]
        rows = []
        for size in args.sizes:
            n = int(size)
            out = Path(tmp) / f"n{n}"
            wall = run_default(out, args.threads, [f"n_particles={n}", f'run.t_end="{args.t_end}"'])
            s = summary(out)
            rows.append((n, wall, s))
            print(f"N = {n}: {wall:.1f} s, jet {s['jet']:.4g} {s['mass_units']}, flux {s['flux']:.4g} "
                  f"{s['rate_units']}, N/S {s['ratio']:.3f}, angle {s['angle']:.1f} deg", flush=True)
        lines += [f"## Jet mass flux against resolution (t_end = {args.t_end})\n",
                  "Jet mass at the end (north + south), outflow rate through both planes averaged over the "
                  "second half of the run, and the change against the next lower resolution.\n",
                  f"| N | wall [s] | steps | jet mass [{rows[0][2]['mass_units']}] | jet / gas | "
                  f"mean outflow [{rows[0][2]['rate_units']}] | change of outflow | N/S | "
                  f"mean angle from the axis [deg] |",
                  "|---|---|---|---|---|---|---|---|---|"]
        previous = None
        for n, wall, s in rows:
            change = f"{(s['flux'] / previous - 1) * 100:+.1f}%" if previous else ""
            lines.append(f"| {n:,} | {wall:.0f} | {s['steps']} | {s['jet']:.4g} | {s['jet'] / s['total']:.4f} | "
                         f"{s['flux']:.4g} | {change} | {s['ratio']:.3f} | {s['angle']:.1f} |")
            previous = s["flux"]
    text = "\n".join(lines) + "\n"
    print(text)
    if not args.no_write:
        DOC.parent.mkdir(parents=True, exist_ok=True)
        DOC.write_text(text)
        print(f"wrote {DOC}")


if __name__ == "__main__":
    main()

"""Speed of the SPH core: tree build, density pass, force pass and a full step, against N and threads.

Run with ``python -m benchmarks.bench_core [--sizes 1e4 1e5 1e6] [--repeats 5]``.
Each figure is the median of ``repeats`` timings of the same operation on the
same state (a jittered lattice of adiabatic gas with viscosity in a periodic
box, about 58 neighbours); the machine is shared, so compare ratios measured in
one run.  Writes a Markdown table to ``docs/performance.md`` (between markers).
"""
import argparse
import platform
import statistics
import time
from pathlib import Path

import numba
import numpy as np

from diskjet.core import density as core_density
from diskjet.core import forces as core_forces
from diskjet.core.tree import Tree, sort_order
from diskjet.scenes import load_scene

DOC = Path(__file__).resolve().parent.parent / "docs" / "performance.md"
BEGIN, END = "<!-- bench_core:begin -->", "<!-- bench_core:end -->"


def median_time(function, repeats):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def setup(n):
    n_side = max(4, int(round(n ** (1 / 3))))
    scene = load_scene("uniform_box", overrides=[f"n_side={n_side}", 'eos="adiabatic"', "viscosity=true",
                                                 "jitter=0.3"])
    sim = scene.build()
    sim.step()  # compiles everything and settles the smoothing lengths
    return sim


def measure(sim, repeats):
    s = sim.state
    hydro = sim.hydro

    def tree_build():
        order, keys = sort_order(s["position"])
        Tree(s["position"], s["support_radius"], sim.period, keys=keys)

    tree = sim.tree
    every = np.zeros(0, dtype=np.bool_)  # no mask: every particle of the leaves

    def density():
        core_density.density_pass(tree.leaves, every, s["position"], s["velocity"], s["mass"], s["smoothing_length"],
                                  (hydro.kernel_id, hydro.support, hydro.h_fact, hydro.h_tolerance, 50),
                                  tree.arrays, s["density"], s["omega"], s["div_v"], s["n_neighbours"], s["status"],
                                  np.zeros(0))

    def forces():
        core_forces.hydro_force_pass(tree.leaves, every, s["position"], s["velocity"], s["mass"],
                                     s["smoothing_length"],
                                     s["support_radius"], (s["density"], s["omega"], s["pressure"],
                                                           s["sound_speed"], s["internal_energy"], s["alpha"]),
                                     (hydro.kernel_id, True, 1.0, 2.0, 0.0, True, False), tree.arrays,
                                     (s["acceleration"], s["du_dt"], s["vsig_max"]), (0.0, np.zeros(0), np.zeros(0)))

    return {
        "tree": median_time(tree_build, repeats),
        "density": median_time(density, repeats),
        "forces": median_time(forces, repeats),
        "step": median_time(sim.step, repeats),
    }


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", nargs="+", type=float, default=[1e4, 1e5, 1e6])
    parser.add_argument("--threads", nargs="+", type=int, default=[1, 2])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--no-write", action="store_true", help="print only")
    args = parser.parse_args(argv)
    rows = []
    for n in args.sizes:
        sim = setup(int(n))
        repeats = args.repeats if sim.n < 5e5 else max(3, args.repeats // 2)
        for threads in args.threads:
            numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
            t = measure(sim, repeats)
            rows.append((sim.n, threads, t, repeats))
            print(f"N={sim.n:8d} threads={threads}: tree {t['tree'] * 1e3:8.1f} ms  density "
                  f"{sim.n / t['density']:.3g}/s  forces {sim.n / t['forces']:.3g}/s  step {sim.n / t['step']:.3g}/s",
                  flush=True)
    lines = [BEGIN, "", f"Machine: {platform.processor() or platform.machine()}, {numba.config.NUMBA_NUM_THREADS} "
             f"cores available; numba {numba.__version__}. Median of the repeats; particle updates per second "
             "(N / time).", "",
             "| N | threads | repeats | tree build (ms) | density pass (updates/s) | force pass (updates/s) | "
             "full step (updates/s) | step time (s) |", "|---|---|---|---|---|---|---|---|"]
    for n, threads, t, repeats in rows:
        lines.append(f"| {n} | {threads} | {repeats} | {t['tree'] * 1e3:.1f} | {n / t['density']:.3g} | "
                     f"{n / t['forces']:.3g} | {n / t['step']:.3g} | {t['step']:.3f} |")
    lines += ["", END]
    table = "\n".join(lines)
    if not args.no_write:
        text = DOC.read_text() if DOC.exists() else "# Performance\n\n"
        if BEGIN in text:
            text = text[:text.index(BEGIN)] + table + text[text.index(END) + len(END):]
        else:
            text += "\n## SPH core\n\n" + table + "\n"
        DOC.write_text(text)
    print(table)


if __name__ == "__main__":
    main()

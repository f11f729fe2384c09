"""Block against global time steps on wide disks: wall time to a fixed simulated time, and the diagnostics.

Run with ``python -m benchmarks.bench_timesteps [--repeats 3] [--threads 1] [--n 10000]``.

Each case is the ``accretion_disk`` scene made wide (``R_out / R_in`` of 30 or
100, the infall ring and escape radius moved out with it), run from the same
initial conditions with global steps (the default) and with block steps
(``[run] block = true``, 12 bins) to the same simulated time, in one
process, alternating global and block runs ``repeats`` times (the Numba cache
is warmed first).  The wall time is that of ``Simulation.evolve`` (the
set-up is the same for both); the table gives medians and the ratio of the
medians.  The diagnostics rows of :func:`diskjet.diagnostics.disk_row` at the
end are compared, next to the difference between the global run and one whose
steps are held 20% shorter (the size of an ordinary integration error).

Writes ``docs/performance/timesteps.md``; the machine is shared, so the load
average is recorded with the numbers.
"""
import argparse
import os
import platform
import statistics
import time
from pathlib import Path

import numpy as np

DOC = Path(__file__).resolve().parent.parent / "docs" / "performance" / "timesteps.md"

WIDE = ['outer_radius="30 AU"', 'inner_radius="1 AU"', 'infall_outer_radius="40 AU"', 'escape_radius="100 AU"']
WIDER = ['outer_radius="100 AU"', 'inner_radius="1 AU"', 'infall_outer_radius="130 AU"', 'escape_radius="300 AU"']

#: name -> (description, overrides, simulated time)
CASES = {
    "wide": ("R_out/R_in = 30, toroidal field (the scene's default field, charges and C_g = 0.3)", WIDE, "2 yr"),
    "wide-neutral": ("R_out/R_in = 30, no field (orbit and Courant criteria only)", WIDE + ['field_strength="0 G"'],
                     "2 yr"),
    "wide-cg01": ("R_out/R_in = 30, toroidal field, gyration step C_g = 0.1 (drift error 0.02%)",
                  WIDE + ["gyration_factor=0.1"], "2 yr"),
    "wider": ("R_out/R_in = 100, toroidal field", WIDER, "4 yr"),
}

#: diagnostics compared: name -> how (mass: in particle masses; else relative)
COMPARED = ("mass_disk", "mass_jet_north", "mass_jet_south", "mass_other", "mass_accreted", "mass_escaped",
            "angular_momentum_z", "energy_total", "jet_speed_mean", "jet_mean_angle", "aspect_ratio")


def build(overrides, t_end, n, block, max_step=None):
    from diskjet.scenes import load_scene

    extra = [f"n_particles={n}", f'run.t_end="{t_end}"', f"run.block={'true' if block else 'false'}"]
    if max_step is not None:
        extra.append(f'run.max_step="{max_step}"')
    scene = load_scene("accretion_disk", overrides=list(overrides) + extra)
    return scene, scene.build()


def timed_run(overrides, t_end, n, block, max_step=None):
    """Wall time of evolve to t_end, the first and last diagnostics rows, and the simulation."""
    from diskjet.diagnostics import disk_row

    scene, sim = build(overrides, t_end, n, block, max_step)
    sim.initialise()
    state = {}
    first = disk_row(sim, scene.parameters, state)
    start = time.perf_counter()
    sim.evolve(scene.t_end)
    wall = time.perf_counter() - start
    return wall, first, disk_row(sim, scene.parameters, state), sim


def differences(ref, other, particle):
    """name -> difference of ``other`` against ``ref`` (masses in particle masses, the rest relative)."""
    out = {}
    for name in COMPARED:
        a, b = ref[name], other[name]
        if name.startswith("mass_"):
            out[name] = (b - a) / particle
        else:
            out[name] = (b - a) / abs(a) if a else b - a
    sigma_ref, sigma = ref["surface_density"], other["surface_density"]
    filled = sigma_ref > 0.01 * sigma_ref.max()
    out["surface_density"] = float(np.max(np.abs(sigma[filled] - sigma_ref[filled]) / sigma_ref[filled]))
    return out


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--n", type=int, default=10000, help="gas particles (default 10000)")
    parser.add_argument("--cases", nargs="*", default=list(CASES), choices=list(CASES))
    parser.add_argument("--no-write", action="store_true", help="print only")
    args = parser.parse_args(argv)
    import numba

    import diskjet

    numba.set_num_threads(min(args.threads, numba.config.NUMBA_NUM_THREADS))
    load_start = os.getloadavg()[0]
    # compile (or load from the cache) every pass of both integrators before timing
    for block in (False, True):
        timed_run(WIDE, "0.05 yr", 500, block)

    results = {}
    for case in args.cases:
        description, overrides, t_end = CASES[case]
        walls = {False: [], True: []}
        for k in range(args.repeats):
            for block in (False, True):
                wall, first, last, sim = timed_run(overrides, t_end, args.n, block)
                walls[block].append(wall)
                print(f"{case} {'block' if block else 'global'} run {k + 1}: {wall:.2f} s, "
                      f"{sim.particle_updates} updates, {sim.steps_taken} steps", flush=True)
                if k == 0:
                    results.setdefault(case, {})[block] = (first, last, sim)
        results[case]["walls"] = walls
        # the scale of an ordinary integration error: global steps 20% shorter than the criteria's
        ref_sim = results[case][False][2]
        step = float(ref_sim.units.to_physical(ref_sim.time_code / ref_sim.steps_taken, "time").to_value("yr"))
        _, _, last, _ = timed_run(overrides, t_end, args.n, False, max_step=f"{0.8 * step!r} yr")
        results[case]["shorter"] = last
    load_end = os.getloadavg()[0]

    lines = ["# Block against global time steps\n",
             f"Written by `benchmarks/bench_timesteps.py` on {time.strftime('%Y-%m-%d')}: {platform.machine()}, "
             f"{os.cpu_count()} cores, {args.threads} Numba thread(s), diskjet {diskjet.__version__}, "
             f"N = {args.n} gas particles, {args.repeats} runs of each integrator per case (median). "
             f"Load average (1 min) at the start {load_start:.2f}, at the end {load_end:.2f}: the machine is "
             f"shared, so wall times are noisy; the particle updates are exact.\n",
             "Command: `python -m benchmarks.bench_timesteps --repeats {0} --threads {1} --n {2}`.\n".format(
                 args.repeats, args.threads, args.n),
             "Scene: `accretion_disk` with the overrides of each case; block steps are `[run] block = true` "
             "(12 bins, limiter 2 bins). The wall time is that of `Simulation.evolve` to the simulated time "
             "(set-up excluded, the same for both).\n",
             "| case | simulated time | global wall [s] | block wall [s] | wall ratio global/block | "
             "global updates | block updates | update ratio | bins in use (block) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for case in args.cases:
        description, overrides, t_end = CASES[case]
        walls = results[case]["walls"]
        g, b = statistics.median(walls[False]), statistics.median(walls[True])
        ref_sim, sim = results[case][False][2], results[case][True][2]
        used = np.count_nonzero(np.bincount(sim.state["time_bin"]))
        lines.append(f"| {case}: {description} | {t_end} | {g:.1f} | {b:.1f} | {g / b:.1f} | "
                     f"{ref_sim.particle_updates:.3g} | {sim.particle_updates:.3g} | "
                     f"{ref_sim.particle_updates / sim.particle_updates:.1f} | {used} |")
    lines += ["", "## Diagnostics: block against global at the end of each run\n",
              "Masses in particle masses (one particle is the smallest difference there is), the rest relative "
              "differences; surface density: largest relative difference over the radius bins that hold more "
              "than 1% of the peak. Each case has two columns: block against global, and a global run whose "
              "steps are held at 0.8 of the global run's mean step (`run.max_step`) against the global run: the "
              "scale of an ordinary integration error, or of the sensitivity of a diagnostic.\n"]
    header = "| diagnostic | " + " | ".join(f"{case}: block | {case}: 0.8 dt" for case in args.cases) + " |"
    lines += [header, "|---" * (2 * len(args.cases) + 1) + "|"]
    diffs = {}
    for case in args.cases:
        first, ref, _ = results[case][False]
        particle = float(results[case][False][2]._state["mass"][0])
        diffs[case] = (differences(ref, results[case][True][1], particle),
                       differences(ref, results[case]["shorter"], particle))
    first_case = args.cases[0]
    for name in list(COMPARED) + ["surface_density"]:
        cells = [_fmt(name, d[name]) for case in args.cases for d in diffs[case]]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    block_sim = results[first_case][True][2]
    lines += ["", f"## Where a block run spends its time ({first_case}, first run)\n", "```",
              block_sim.profile.table(), "```", "",
              "Notes:", "",
              "- The saving is the ratio of particle updates less what every substep costs whatever its "
              "number of active particles (the drift and tree refit of all particles, the walks that find the "
              "particles the active ones read and the limiter's leaves, the Python of a substep) and the extra "
              "cost per particle of small active sets (a tree walk and a candidate table per leaf).",
              "- The ideal update ratio is set by the spread of the particles' own steps. With the scene's "
              "field the gyration criterion (C_g / |omega_c|, omega_c ~ 1/R) gives steps ~ R, without it the "
              "orbit and Courant criteria give steps ~ R^1 to R^1.5, so the neutral disk and the wider disk "
              "gain more.",
              "- Diagnostics rows and snapshots synchronise every particle, so a run that writes rows more often "
              "than the longest step needs gains less (`diagnostics_per_snapshot`, `n_snapshots`)."]
    text = "\n".join(lines) + "\n"
    print(text)
    if not args.no_write:
        DOC.parent.mkdir(parents=True, exist_ok=True)
        DOC.write_text(text, encoding="utf-8")
        print(f"wrote {DOC}")


def _fmt(name, value):
    if name.startswith("mass_"):
        return f"{value:+.0f}"
    return f"{value:+.1e}"


if __name__ == "__main__":
    main()

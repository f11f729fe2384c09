"""Measurements of the Kepler drift (``TimeStepping(integrator="kepler")``) behind docs/performance/kepler.md.

``python -m benchmarks.bench_kepler drift``
    Wall time per particle of the straight-line drift and of the Kepler drift
    about a fixed and about a moving centre (a thin disk of N particles).
``python -m benchmarks.bench_kepler block``
    The wide disk of benchmarks.bench_timesteps in block steps, with each drift
    (wall time of ``evolve`` and particle updates).
``python -m benchmarks.bench_kepler relax``
    What a larger ``kepler_orbit_fraction`` buys: steps and Jupiter's distance
    from IAS15 for Sun-Jupiter-Saturn, steps of the wide disk without field.
``python -m benchmarks.bench_kepler compare REF RUN [RUN ...]``
    The end-of-run diagnostics of ``diskjet run`` output folders against
    those of ``REF`` (masses in particle masses, the rest relative; the
    surface density: largest relative difference over the bins holding more
    than 1% of the peak).

Run on one thread (``NUMBA_NUM_THREADS=1``) on a machine as quiet as can be:
the timings are noisy on a shared one, the counts and errors are not.
"""
import argparse
import math
import sys
import time
import tomllib
from pathlib import Path

import numpy as np

WIDE = ['outer_radius="30 AU"', 'inner_radius="1 AU"', 'infall_outer_radius="40 AU"', 'escape_radius="100 AU"']

#: diagnostics compared: masses in particle masses, the others relative
COMPARED = ("mass_disk", "mass_jet_north", "mass_jet_south", "mass_other", "mass_accreted", "mass_escaped",
            "angular_momentum_z", "energy_total", "jet_speed_mean", "jet_mean_angle", "aspect_ratio")


def thin_disk(n, seed=1):
    """Positions and circular velocities (G M = 1) of n particles between radii 1 and 4, and their masses."""
    rng = np.random.default_rng(seed)
    radius = rng.uniform(1.0, 4.0, n)
    phi = rng.uniform(0.0, 2 * math.pi, n)
    pos = np.column_stack([radius * np.cos(phi), radius * np.sin(phi), 0.05 * radius * rng.normal(size=n)])
    vel = np.column_stack([-np.sin(phi), np.cos(phi), np.zeros(n)]) / np.sqrt(radius)[:, None]
    return pos, vel, np.full(n, 1e-8)


def best_of(function, repeats):
    best = math.inf
    for _ in range(repeats):
        started = time.perf_counter()
        function()
        best = min(best, time.perf_counter() - started)
    return best


def bench_drift(n=200000, repeats=5):
    """Nanoseconds per particle of each drift, for steps of 0.001 and 0.05 of the inner orbit's 2 pi."""
    from diskjet.core import integrate
    from diskjet.core.kepler import drift_about_centre, drift_about_fixed

    pos, vel, mass = thin_disk(n)
    zero = np.zeros(3)
    rows = []
    for dt in (2 * math.pi * 1e-3, 2 * math.pi * 0.05):
        drifts = {
            "straight line": lambda: integrate.drift(pos, vel, dt, zero, zero),
            "Kepler, fixed centre": lambda: drift_about_fixed(pos, vel, zero, 1.0, dt),
            "Kepler, moving centre": lambda: drift_about_centre(pos, vel, mass, np.zeros((1, 3)), np.zeros((1, 3)),
                                                                np.ones(1), np.array([True]), 0, 1.0, dt),
        }
        for name, run in drifts.items():
            run()  # compiled outside the timing
            rows.append((dt / (2 * math.pi), name, best_of(run, repeats) / n * 1e9))
    print(f"| step [inner orbits] | drift | ns per particle (N = {n}) |\n|---|---|---|")
    for fraction, name, ns in rows:
        print(f"| {fraction:g} | {name} | {ns:.0f} |")


def bench_block(n=10000, t_end="2 yr", repeats=2):
    """The wide disk in block steps with each drift: wall time of evolve, substeps, updates, drift pass."""
    import astropy.units as u

    from diskjet.scenes import load_scene

    print(f"| integrator | wall [s] (best of {repeats}) | substeps | particle updates | drift pass [s] |\n"
          "|---|---|---|---|---|")
    for integrator in ("leapfrog", "kepler"):
        best = (math.inf, None)
        for _ in range(repeats):
            scene = load_scene("accretion_disk", overrides=WIDE + [f"n_particles={n}", "run.block=true",
                                                                   f"run.integrator={integrator}"])
            sim = scene.build()
            sim.initialise()
            started = time.perf_counter()
            sim.evolve(u.Quantity(t_end))
            wall = time.perf_counter() - started
            if wall < best[0]:
                best = (wall, sim)
        wall, sim = best
        print(f"| {integrator} | {wall:.2f} | {sim.steps_taken} | {sim.particle_updates:.3e} | "
              f"{sim.profile.to_dict().get('drift', 0.0):.2f} |")


def bench_relax():
    """Steps and errors against kepler_orbit_fraction: Sun-Jupiter-Saturn against IAS15, the wide neutral disk."""
    import astropy.units as u

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
    from test_kepler_drift import UNITS, sun_jupiter_saturn_sim

    from diskjet.scenes import load_scene
    from diskjet.validation.rebound import compare_with_rebound

    a_jupiter = 5.20336
    period = 2 * math.pi * math.sqrt(a_jupiter ** 3 / (1 + 9.547919e-4))
    print("| kepler_orbit_fraction | Sun-Jupiter-Saturn steps (10 Jupiter orbits) | Jupiter from IAS15 [a_J] | "
          "Saturn from IAS15 [AU] | wide disk, no field, N = 3000, 0.5 yr: global steps |\n|---|---|---|---|---|")
    for fraction in (None, 0.05, 0.1):
        sim = sun_jupiter_saturn_sim(kepler_orbit_fraction=fraction)
        ds = compare_with_rebound(sim, 10 * period * UNITS.unit("time"), n_outputs=10)
        dx = ds.position_difference.isel(time=-1).values
        extra = [] if fraction is None else [f"run.kepler_orbit_fraction={fraction}"]
        disk = load_scene("accretion_disk", overrides=WIDE + ["n_particles=3000", 'field_strength="0 G"',
                                                              "run.integrator=kepler"] + extra).build()
        disk.evolve(0.5 * u.yr)
        print(f"| {fraction or 'None (0.02)'} | {sim.steps_taken} | {dx[1] / a_jupiter:.1e} | {dx[2]:.1e} | "
              f"{disk.steps_taken} |")


def compare(reference, runs):
    """Markdown table of the end-of-run diagnostics of ``runs`` (folders) against ``reference``."""
    import xarray as xr

    ref = xr.open_dataset(Path(reference) / "diagnostics.nc")
    others = {run: xr.open_dataset(Path(run) / "diagnostics.nc") for run in runs}
    first = ref.isel(time=0)
    gas = float(first["mass_disk"] + first["mass_other"] + first["mass_jet_north"] + first["mass_jet_south"])
    n = tomllib.loads(ref.attrs["scene_resolved"]).get("parameters", {}).get("n_particles")
    particle = gas / n if n else None
    print("| diagnostic | " + " | ".join(f"{run} against {reference}" for run in runs) + " |")
    print("|---|" + "---|" * len(runs))
    for name in COMPARED + ("surface_density",):
        cells = []
        for data in others.values():
            a, b = ref[name].isel(time=-1).values, data[name].isel(time=-1).values
            if name == "surface_density":
                filled = a > 0.01 * a.max()
                cells.append(f"{np.max(np.abs(b[filled] - a[filled]) / a[filled]):.1e}")
            elif name.startswith("mass_") and particle:
                cells.append(f"{(float(b) - float(a)) / particle:+.0f}")
            else:
                cells.append(f"{(float(b) - float(a)) / abs(float(a)) if a else float(b - a):+.1e}")
        print(f"| {name} | " + " | ".join(cells) + " |")
    steps = {run: int(data["n_steps"].isel(time=-1)) for run, data in [(reference, ref)] + list(others.items())}
    print(f"\nsteps: {steps}")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("what", choices=("drift", "block", "relax", "compare"))
    parser.add_argument("folders", nargs="*", help="compare: the reference run's folder, then the others")
    parser.add_argument("--n", type=int, default=None, help="drift, block: number of particles")
    args = parser.parse_args(argv)
    if args.what == "drift":
        bench_drift(**({"n": args.n} if args.n else {}))
    elif args.what == "block":
        bench_block(**({"n": args.n} if args.n else {}))
    elif args.what == "relax":
        bench_relax()
    else:
        if len(args.folders) < 2:
            parser.error("compare needs the reference folder and at least one other")
        compare(args.folders[0], args.folders[1:])


if __name__ == "__main__":
    main()

"""Does a vertical field component collimate the disk's outflow?  The jet with a uniform B_z added, or a rotating field.

Run with ``python -m benchmarks.bench_collimation [--n 3000] [--t-end "2 yr"] [--bz 0 0.3 1]``, or
``python -m benchmarks.bench_collimation --rotating [--n 10000] [--t-end "6 yr"]`` for the scene of
``examples/collimated_jet.toml`` (a rotating hourglass field), one row per year.

Each case is the ``accretion_disk`` scene of the seed proposal's toroidal field model
with the scene's settings of the time these numbers were measured
(:data:`benchmarks.reference_states.SEED_DISK`) and a uniform vertical field
``B_z = bz |B0|`` added to the toroidal one (``FieldSum``).
The charges stay those of the toroidal field's magnetisation.  A vertical field
pushes the orbiting charged gas radially, ``(q/m) v_phi B_z``, so the initial
rotation of every particle is solved again with that force:
``v_phi^2 / R = g - (q/m) v_phi B_z`` with ``g = v_phi,0^2 / R`` of the
scene's own equilibrium (the infall ring keeps its sub-Keplerian fraction).
Prints the jet masses, the mean angle of the jet gas from the axis and its mean axial speed at the end.
Numbers are deterministic (no timings); see docs/disk.md.
"""
import argparse

import numpy as np


def run_case(bz_factor, n, t_end):
    """The disk-and-jet diagnostics row at ``t_end`` with ``B_z = bz_factor |B0|`` added.

    Parameters
    ----------
    bz_factor : float
        Vertical field in units of the toroidal amplitude ``|B0|`` (0: the scene as it is).
    n : int
        Particle number.
    t_end : str
        Simulated time, e.g. ``"2 yr"``.

    Returns
    -------
    dict, float
        :func:`diskjet.diagnostics.disk_row` at the end (code units of the scene: solMass, AU, ...), and
        the code velocity unit in km/s.
    """
    import diskjet
    from diskjet.diagnostics import disk_row
    from diskjet.physics.fields import FieldSum, Lorentz, VerticalField
    from diskjet.scenes import load_scene

    from benchmarks.reference_states import SEED_DISK

    scene = load_scene("accretion_disk", overrides=SEED_DISK + [f"n_particles={n}", f'run.t_end="{t_end}"'])
    values = scene.parameters
    sim = scene.build()
    if bz_factor != 0.0:
        units = sim.units
        state = sim.state
        pos, vel, qm = state["position"], state["velocity"].copy(), state["charge_to_mass"]
        b_z = bz_factor * abs(values["field_strength"])
        radius = np.hypot(pos[:, 0], pos[:, 1])
        v_phi = (pos[:, 0] * vel[:, 1] - pos[:, 1] * vel[:, 0]) / radius
        b = qm * b_z.to_value(units.unit("magnetic_field")) * radius
        v_new = 0.5 * (-b + np.sqrt(b * b + 4.0 * v_phi * v_phi)) * np.sign(v_phi)
        vel[:, 0] -= (v_new - v_phi) * pos[:, 1] / radius
        vel[:, 1] += (v_new - v_phi) * pos[:, 0] / radius
        particles = diskjet.Particles(position=pos * units.unit("length"), velocity=vel * units.unit("velocity"),
                                      mass=state["mass"] * units.unit("mass"),
                                      charge_to_mass=qm * units.unit("charge_to_mass"), units=units)
        field = FieldSum(sim.field.field, VerticalField(B0=b_z, reference_radius=values["reference_radius"]))
        sim = diskjet.Simulation(particles, units=units, hydro=sim.hydro, timestepping=sim.timestepping,
                                 central_mass=diskjet.CentralMass(mass=values["star_mass"],
                                                                  accretion_radius=values["accretion_radius"]),
                                 field=Lorentz(field), boundary=sim.boundary)
    sim.initialise()
    history = {}
    disk_row(sim, values, history)
    sim.evolve(scene.t_end)
    return disk_row(sim, values, history), float(sim.units.unit("velocity").to("km/s"))


def rotating_rows(n, t_end):
    """Yearly diagnostics rows of ``examples/collimated_jet.toml`` at ``n`` particles up to ``t_end`` (a string)."""
    from pathlib import Path

    import astropy.units as u

    from diskjet.diagnostics import disk_row
    from diskjet.scenes import load_scene

    path = Path(__file__).resolve().parents[1] / "examples" / "collimated_jet.toml"
    scene = load_scene(str(path), overrides=[f"n_particles={n}", f'run.t_end="{t_end}"'])
    values = scene.parameters
    sim = scene.build()
    sim.initialise()
    history = {}
    disk_row(sim, values, history)
    km_s = float(sim.units.unit("velocity").to("km/s"))
    end = u.Quantity(t_end).to_value(u.yr)
    for t in np.arange(1.0, end + 1e-9, 1.0):
        sim.evolve(t * u.yr)
        yield t, disk_row(sim, values, history), km_s


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=3000)
    parser.add_argument("--t-end", default="2 yr")
    parser.add_argument("--bz", type=float, nargs="*", default=[0.0, 0.3, 1.0],
                        help="B_z in units of |B0| (default 0 0.3 1)")
    parser.add_argument("--rotating", action="store_true",
                        help="the scene of examples/collimated_jet.toml instead, one row per year")
    args = parser.parse_args(argv)
    if args.rotating:
        print(f"examples/collimated_jet.toml, N = {args.n}\n")
        print("| t [yr] | jet north [solMass] | jet south [solMass] | disk [solMass] | escaped [solMass] | "
              "mean angle from the axis [deg] | mean axial jet speed [km/s] |")
        print("|---|---|---|---|---|---|---|")
        for t, row, km_s in rotating_rows(args.n, args.t_end):
            print(f"| {t:.0f} | {row['mass_jet_north']:.3e} | {row['mass_jet_south']:.3e} | {row['mass_disk']:.3e} | "
                  f"{row['mass_escaped']:.2e} | {np.degrees(row['jet_mean_angle']):.1f} | "
                  f"{row['jet_speed_mean'] * km_s:.3g} |", flush=True)
        return
    print(f"accretion_disk, N = {args.n}, t = {args.t_end}, uniform B_z added\n")
    print("| B_z / abs(B0) | jet north [solMass] | jet south [solMass] | disk [solMass] | "
          "mean angle from the axis [deg] | mean axial jet speed [km/s] |")
    print("|---|---|---|---|---|---|")
    for bz in args.bz:
        row, km_s = run_case(bz, args.n, args.t_end)
        print(f"| {bz:+.2f} | {row['mass_jet_north']:.3e} | {row['mass_jet_south']:.3e} | {row['mass_disk']:.3e} | "
              f"{np.degrees(row['jet_mean_angle']):.1f} | {row['jet_speed_mean'] * km_s:.3g} |", flush=True)


if __name__ == "__main__":
    main()

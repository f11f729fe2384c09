"""How tightly is gas tied to rotating field lines?  Charged test particles against the rigid-wire estimate.

``python -m benchmarks.bench_bead [--mu 3 10 30 100 300 1000] [--profile sheet] [--z0 1] [--flare 1.5]``

Test particles (no hydro) start at rest in the frame of the field lines of a
rotating :class:`~diskjet.HourglassField` with Keplerian footpoints around a
fixed 1 solMass star, on the line of footpoint ``R_f`` (default 1 au) a
little above the midplane.  Each has the poloidal magnetisation
``mu = (q/m) B0 / Omega_K(R_f)`` (the gyration frequency in the midplane field
over the footpoint's orbital rate).  A bead on a rigid wire turning at
``Omega_F = Omega_K(R_f)`` keeps the Jacobi constant, so at a height z on its
line (radius ``R = R_f g(z)``) its speed along the line is

    1/2 v'^2 = Phi_eff(start) - Phi_eff(R, z),    Phi_eff = -G M / r - Omega_F^2 R^2 / 2

(the "wire" column).  The particle itself keeps the canonical angular momentum
``R v_phi + (q/m) psi`` with ``psi = B0 R_f^2 / 2`` on the line of footpoint
``R_f``: to corotate at ``R`` it must gain ``Omega_F (R^2 - R_f^2)`` and cross
lines, ``Delta(R_f^2) / R_f^2 = -2 ((R/R_f)^2 - 1) / mu`` (inwards for ``q B0 > 0``).
It is tied only where ``mu >> 2 (R / R_f)^2``.  Prints, at the heights 5, 10
and 20 au, the particle's v_z against the wire's, its R against the line's,
its footpoint radius then, and the step count.
Code units: au, solMass, G = 1 (v_K(1 au) = 1 = 29.78 km/s, one year = 2 pi).
"""
import argparse
import math

import astropy.units as u
import numpy as np

KM_S = 29.784691  # code velocity (au, solMass, G = 1) in km/s


def g_of_z(z, z0, flare, profile):
    t = np.tanh(np.abs(z) / z0)
    return 1.0 + flare * (t * t if profile == "smooth" else t)


def wire_speed(r_f, z, z0, flare, profile, z_start):
    """Speed along a rigid wire (rotating at Omega_K(R_f)) at height z, from rest at height z_start [code]."""
    omega = r_f ** -1.5

    def phi_eff(zz):
        rr = r_f * g_of_z(zz, z0, flare, profile)
        return -1.0 / math.hypot(rr, zz) - 0.5 * omega ** 2 * rr ** 2

    value = 2.0 * (phi_eff(z_start) - phi_eff(z))
    return math.sqrt(value) if value > 0 else float("nan")


def run(mu, r_f=1.0, z_start=0.05, z0=1.0, flare=1.5, profile="sheet", gyration_factor=0.1, t_end_yr=6.0,
        rotation="exact", n_phi=1, heights=(5.0, 10.0, 20.0), max_step_yr=None, toroidal=0.0):
    """One test particle (or a ring of ``n_phi``) launched on the line of footpoint ``r_f``; crossings of ``heights``.

    Returns
    -------
    dict
        height -> (v_z, R, footpoint radius, v_phi) at the first crossing [code], plus "steps".
    """
    import diskjet

    units = diskjet.UnitSystem(u.AU, u.M_sun)
    b0 = 1.0  # code field; the magnetisation sets q/m
    qm = mu * r_f ** -1.5 / b0
    g0 = g_of_z(z_start, z0, flare, profile)
    radius = r_f * g0
    omega = r_f ** -1.5
    phi = np.linspace(0.0, 2.0 * math.pi, n_phi, endpoint=False)
    pos = np.column_stack([radius * np.cos(phi), radius * np.sin(phi), np.full(n_phi, z_start)])
    vel = np.column_stack([-omega * radius * np.sin(phi), omega * radius * np.cos(phi), np.zeros(n_phi)])
    p = diskjet.Particles(position=pos * units.unit("length"), velocity=vel * units.unit("velocity"),
                          mass=np.full(n_phi, 1e-12) * units.unit("mass"),
                          charge_to_mass=np.full(n_phi, qm) * units.unit("charge_to_mass"), units=units)
    field = diskjet.HourglassField(B0=b0 * units.unit("magnetic_field"), scale_height=z0 * u.AU, flare=flare,
                                   profile=profile, keplerian_mass=1 * u.M_sun, inner_radius=0.1 * u.AU)
    if toroidal:
        # the scene's toroidal field, B_phi = B_t (1 au / R) tanh(z / 0.1 au), with B_t = toroidal * B0
        field = field + diskjet.ToroidalField(B0=toroidal * b0 * units.unit("magnetic_field"),
                                              reference_radius=1 * u.AU, scale_height=0.1 * u.AU,
                                              inner_radius=0.3 * u.AU)
    sim = diskjet.Simulation(p, units=units, field=diskjet.Lorentz(field, gyration_factor=gyration_factor,
                                                                   rotation=rotation),
                             central_mass=diskjet.CentralMass(mass=1 * u.M_sun, fixed=True),
                             timestepping=diskjet.TimeStepping(max_step=None if max_step_yr is None
                                                               else max_step_yr * u.yr))
    found = {}
    t_end = t_end_yr * 2.0 * math.pi
    previous = sim.state["position"][0, 2]
    while sim.time_code < t_end and len(found) < len(heights):
        sim.step()
        x, v = sim.state["position"][0], sim.state["velocity"][0]
        for h in heights:
            if h not in found and previous < h <= x[2]:
                rr = math.hypot(x[0], x[1])
                v_phi = (x[0] * v[1] - x[1] * v[0]) / rr
                found[h] = (v[2], rr, rr / g_of_z(x[2], z0, flare, profile), v_phi)
        previous = x[2]
    found["steps"] = sim.steps_taken
    return found


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mu", type=float, nargs="*", default=[3, 10, 30, 100, 300, 1000])
    parser.add_argument("--profile", default="sheet", choices=("sheet", "smooth"))
    parser.add_argument("--z0", type=float, default=1.0)
    parser.add_argument("--flare", type=float, default=1.5)
    parser.add_argument("--r-f", type=float, default=1.0)
    parser.add_argument("--z-start", type=float, default=0.05)
    parser.add_argument("--gyration-factor", type=float, default=0.1)
    parser.add_argument("--rotation", default="exact", choices=("exact", "boris"))
    parser.add_argument("--t-end", type=float, default=6.0, help="years")
    parser.add_argument("--toroidal", type=float, default=0.0,
                        help="add the scene's toroidal field with B_phi(1 au) = this times B0 (default 0: none)")
    parser.add_argument("--max-step", type=float, default=None,
                        help="largest step [yr] (the gas's Courant steps: about 1/200 yr in the disk scene)")
    args = parser.parse_args(argv)
    gf = None if args.gyration_factor <= 0 else args.gyration_factor
    heights = (5.0, 10.0, 20.0)
    print(f"{args.profile} hourglass, z0 = {args.z0} au, flare {args.flare}, R_f = {args.r_f} au, start z = "
          f"{args.z_start} au, gyration factor {gf}, {args.rotation} rotation, largest step {args.max_step} yr, "
          f"toroidal B_phi(1 au) / B0 = {args.toroidal}")
    print("| mu | " + " | ".join(f"z={h:g}: v_z [km/s] (wire) | R [au] (line) | R_f now" for h in heights)
          + " | steps |")
    print("|---|" + "---|---|---|" * len(heights) + "---|")
    for mu in args.mu:
        found = run(mu, r_f=args.r_f, z_start=args.z_start, z0=args.z0, flare=args.flare, profile=args.profile,
                    gyration_factor=gf, t_end_yr=args.t_end, rotation=args.rotation, heights=heights,
                    max_step_yr=args.max_step, toroidal=args.toroidal)
        cells = []
        for h in heights:
            if h not in found:
                cells.append("not reached | | ")
                continue
            v_z, rr, foot, _ = found[h]
            wire = wire_speed(args.r_f, h, args.z0, args.flare, args.profile, args.z_start)
            line = args.r_f * g_of_z(h, args.z0, args.flare, args.profile)
            cells.append(f"{v_z * KM_S:.1f} ({wire * KM_S:.1f}) | {rr:.2f} ({line:.2f}) | {foot:.2f}")
        print(f"| {mu:g} | " + " | ".join(cells) + f" | {found['steps']} |", flush=True)


if __name__ == "__main__":
    main()

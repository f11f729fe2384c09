"""How the outflow of a run is tied to its field lines, height by height: ``bench_jet_profile OUTDIR``.

For the outflowing gas of the last snapshot (``|z| > jet_height``, moving
away from the plane, relative to the star at the origin), in bins of height,
prints the mass, the half-mass radius ``R_50``, the mass-weighted axial
speed ``<v_z sign z>``, the rotation ``<v_phi>``, and, for a run with the
rotating hourglass field:

- ``omega_c / Omega_F``: the gyration frequency ``|q/m B|`` at the gas over the
  rotation rate of its field line (the local magnetisation; the gas is tied
  where it is much larger than ``2 (R / R_f)^2``, see
  ``benchmarks/bench_bead.py``);
- ``v_phi / (Omega_F R)``: corotation with the line (1: rigidly tied);
- ``R_f / R_f0``: the footpoint of the gas's line now over that of its
  position at t = 0 (stable ids): how far it has slipped across lines;
- ``v' / v_wire``: its speed in the frame of its line over the speed that a
  bead on a rigid wire would have there, from rest at its t = 0 position
  (Jacobi constant).

Code units of the scene (au, solMass, G = 1); speeds printed in km/s.
"""
import argparse
import math
from pathlib import Path

import astropy.units as u
import numpy as np

KM_S = 29.784691  # code velocity (au, solMass, G = 1) in km/s


def g_of_z(z, z0, flare, smooth):
    t = np.tanh(np.abs(z) / z0)
    return 1.0 + flare * (t * t if smooth else t)


def profile(outdir, edges=(1.0, 2.0, 5.0, 10.0, 20.0, 40.0, 80.0)):
    """Rows of the height profile of the outflow (a list of dicts; code units of the scene)."""
    from diskjet.io.snapshots import read_snapshot
    from diskjet.scenes import load_scene

    outdir = Path(outdir)
    scene = load_scene(outdir / "scene.toml")
    values = scene.parameters
    units = scene.units
    to = units.to_code
    first = read_snapshot(outdir / "snapshots.nc", 0)
    last = read_snapshot(outdir / "snapshots.nc", -1)
    gm = units.G * to(values["star_mass"], "mass", "star_mass")
    x = to(last["position"], "length", "position")
    v = to(last["velocity"], "velocity", "velocity")
    m = to(last["mass"], "mass", "mass")
    ids = last["id"].value.astype(np.int64) if "id" in last else None
    x0 = to(first["position"], "length", "position")
    ids0 = first["id"].value.astype(np.int64) if "id" in first else np.arange(x0.shape[0])
    start = {int(i): k for k, i in enumerate(ids0)}
    qm = to(last["charge_to_mass"], "charge_to_mass", "q/m") if "charge_to_mass" in last else np.zeros(m.size)
    jet_height = to(values["jet_height"], "length", "jet_height")
    z = x[:, 2]
    outflow = (np.abs(z) > jet_height) & (z * v[:, 2] > 0)
    R = np.hypot(x[:, 0], x[:, 1])
    v_phi = (x[:, 0] * v[:, 1] - x[:, 1] * v[:, 0]) / np.maximum(R, 1e-300)
    from diskjet.physics.fields import FieldSum, HourglassField

    field = scene.build().field
    field = None if field is None else field.field
    terms = field.terms if isinstance(field, FieldSum) else (field,)
    lines = [term for term in terms if isinstance(term, HourglassField)]
    hourglass = bool(lines)
    if hourglass:
        field_b = to(field.evaluate(last["position"], unit=u.G), "magnetic_field", "B")
        z0 = to(lines[0].scale_height, "length", "poloidal_scale_height")
        flare = lines[0].flare
        smooth = lines[0].profile == "smooth"
        r_floor = to(values["accretion_radius"], "length", "accretion_radius")
        foot = np.maximum(R / g_of_z(z, z0, flare, smooth), r_floor)
        omega_f = np.sqrt(gm / foot ** 3)
        rows0 = np.array([start[int(i)] for i in ids]) if ids is not None else np.arange(m.size)
        R0 = np.hypot(x0[rows0, 0], x0[rows0, 1])
        z00 = x0[rows0, 2]
        foot0 = np.maximum(R0 / g_of_z(z00, z0, flare, smooth), r_floor)
        omega_f0 = np.sqrt(gm / foot0 ** 3)

        def phi_eff(rr, zz, om):
            return -gm / np.hypot(rr, zz) - 0.5 * om ** 2 * rr ** 2

        # the wire through the initial footpoint, at the gas's present height
        r_line = foot0 * g_of_z(z, z0, flare, smooth)
        wire2 = 2.0 * (phi_eff(R0, z00, omega_f0) - phi_eff(r_line, z, omega_f0))
        v_wire = np.sqrt(np.maximum(wire2, 0.0))
        u_line = np.column_stack([-omega_f * x[:, 1], omega_f * x[:, 0], np.zeros(m.size)])
        v_rel = np.sqrt(np.sum((v - u_line) ** 2, axis=1))
        omega_c = np.abs(qm) * np.sqrt(np.sum(field_b ** 2, axis=1))
    rows = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        sel = outflow & (np.abs(z) >= lo) & (np.abs(z) < hi)
        if not sel.any():
            rows.append({"z": (lo, hi), "mass": 0.0})
            continue
        w = m[sel] / m[sel].sum()
        order = np.argsort(R[sel])
        cumulative = (np.cumsum(m[sel][order]) - 0.5 * m[sel][order]) / m[sel].sum()
        row = {"z": (lo, hi), "mass": float(m[sel].sum()), "R50": float(np.interp(0.5, cumulative, R[sel][order])),
               "vz": float(np.sum(w * v[sel, 2] * np.sign(z[sel]))), "vphi": float(np.sum(w * v_phi[sel])),
               "charged": float(np.sum(w * (qm[sel] != 0)))}
        if hourglass:
            charged = sel & (qm != 0)
            if charged.any():
                wc = m[charged] / m[charged].sum()
                row.update({
                    "tie": float(np.exp(np.sum(wc * np.log(omega_c[charged] / omega_f[charged])))),
                    "corotation": float(np.sum(wc * v_phi[charged] / (omega_f[charged] * R[charged]))),
                    "slip": float(np.sum(wc * foot[charged] / foot0[charged])),
                    "wire": float(np.sum(wc * v_rel[charged]) / max(np.sum(wc * v_wire[charged]), 1e-300)),
                    "foot": float(np.sum(wc * foot[charged])), "foot0": float(np.sum(wc * foot0[charged])),
                })
        rows.append(row)
    return rows


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("outdir")
    args = parser.parse_args(argv)
    rows = profile(args.outdir)
    print("| abs z [au] | mass [solMass] | charged | R_50 [au] | <v_z sign z> [km/s] | <v_phi> [km/s] | "
          "omega_c/Omega_F (geo. mean) | v_phi/(Omega_F R) | R_f now, t=0 [au] | R_f/R_f0 | v'/v_wire |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for row in rows:
        lo, hi = row["z"]
        if row["mass"] == 0:
            print(f"| {lo:g}-{hi:g} | 0 | | | | | | | | | |")
            continue
        extra = (f"{row['tie']:.3g} | {row['corotation']:.2f} | {row['foot']:.2f}, {row['foot0']:.2f} | "
                 f"{row['slip']:.2f} | {row['wire']:.2f}") if "tie" in row else "| | | |"
        print(f"| {lo:g}-{hi:g} | {row['mass']:.2e} | {row['charged']:.2f} | {row['R50']:.2f} | "
              f"{row['vz'] * KM_S:.1f} | {row['vphi'] * KM_S:.1f} | {extra} |")


if __name__ == "__main__":
    main()

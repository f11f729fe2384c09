"""The jet criteria of a finished accretion-disk run: ``python -m benchmarks.bench_jet OUTDIR [OUTDIR ...]``.

Reads ``OUTDIR/snapshots.nc`` (the last snapshot, and the first for the disk
mass at t = 0), the scene from ``OUTDIR/scene.toml`` (``inner_radius``,
``star_mass``, ``jet_height``), the star's position and velocity from
``OUTDIR/checkpoint.npz`` (written at the time of the last snapshot; without
it the star is taken at rest at the origin, and the table says so) and the
accreted mass from the last row of ``OUTDIR/diagnostics.nc``.  Prints the
criteria of :mod:`diskjet.jet_metrics` as a table with pass or fail.
``--markdown`` prints one row per run for a table of runs instead.
"""
import argparse
import math
import sys
from pathlib import Path

import astropy.units as u
import numpy as np


def star_state(outdir, time):
    """The star's position [AU] and velocity [km/s] from the run's checkpoint, if it was written at ``time``.

    Parameters
    ----------
    outdir : Path
    time : Quantity [time]
        Time of the snapshot that is measured.

    Returns
    -------
    (Quantity, Quantity) or None
        None when there is no checkpoint or it belongs to another time.
    """
    from diskjet.io.checkpoint import read_checkpoint
    from diskjet.units import UnitSystem

    path = outdir / "checkpoint.npz"
    if not path.exists():
        return None
    header, _, pieces = read_checkpoint(path)
    units = UnitSystem.from_dict(header["units"])
    if not math.isclose(header["time"], units.to_code(time, "time", "time"), rel_tol=1e-9, abs_tol=1e-12):
        return None
    if "CentralMass" not in header["pieces"]:
        return None
    sinks = pieces[header["pieces"].index("CentralMass")]
    weights = sinks["mass"] / sinks["mass"].sum()
    position = (weights[:, None] * sinks["position"]).sum(axis=0)
    velocity = (weights[:, None] * sinks["velocity"]).sum(axis=0)
    return (units.to_physical(position, "length").to(u.AU), units.to_physical(velocity, "velocity").to(u.km / u.s))


def accreted_mass(outdir):
    """``mass_accreted`` of the last diagnostics row [solMass], or None without ``diagnostics.nc``."""
    path = outdir / "diagnostics.nc"
    if not path.exists():
        return None
    import diskjet

    ds = diskjet.open_run(outdir)
    return ds.diskjet.quantity("mass_accreted")[-1].to(u.solMass)


def measure(outdir):
    """The :class:`~diskjet.jet_metrics.JetCriteria` of a run's last snapshot, and notes on what was assumed.

    Parameters
    ----------
    outdir : str or Path
        A run's output directory.

    Returns
    -------
    JetCriteria, dict
        The criteria, and ``{"time": Quantity, "star": "checkpoint" or "origin", "inner_radius": ...}``.
    """
    from diskjet.io.snapshots import read_snapshot
    from diskjet.jet_metrics import jet_criteria
    from diskjet.scenes import load_scene

    outdir = Path(outdir)
    scene = load_scene(outdir / "scene.toml")
    values = scene.parameters
    first = read_snapshot(outdir / "snapshots.nc", 0)
    last = read_snapshot(outdir / "snapshots.nc", -1)
    common = dict(inner_radius=values["inner_radius"], star_mass=values["star_mass"],
                  jet_height=values["jet_height"])
    initial = jet_criteria(first["position"], first["velocity"], first["mass"], **common)
    star = star_state(outdir, last["time"])
    result = jet_criteria(last["position"], last["velocity"], last["mass"], **common,
                          star_position=None if star is None else star[0],
                          star_velocity=None if star is None else star[1],
                          initial_disk_mass=initial.disk_mass * u.solMass, accreted_mass=accreted_mass(outdir))
    notes = {"time": last["time"].to(u.yr), "star": "origin" if star is None else "checkpoint",
             "inner_radius": values["inner_radius"].to(u.AU), "n": int(last["mass"].size)}
    return result, notes


def _mark(ok):
    return "pass" if ok else "FAIL"


def table(result, notes):
    """The criteria as a text table with pass or fail (str)."""
    ok = result.passes()
    ratio = result.axial_speed_ratio
    r_in = notes["inner_radius"].to_value(u.AU)
    lines = [f"t = {notes['time']:.3g}, {notes['n']} particles, R_in = {r_in:g} au, "
             f"star from the {notes['star']}", "",
             f"{'criterion':<46} {'north':>10} {'south':>10} {'limit':>10}  result"]

    def row(name, north, south, limit, passed=None):
        mark = "" if passed is None else _mark(passed)
        lines.append(f"{name:<46} {north:>10} {south:>10} {limit:>10}  {mark}")

    row("outflow fraction of the gas (|z| > 2 R_in)", f"{result.outflow_fraction:.3f}", "",
        ">= 0.05", ok["substantial"])
    row("outflow mass [solMass]", f"{result.mass_north:.3e}", f"{result.mass_south:.3e}", "")
    row("|north - south| / mean", f"{result.imbalance:.3f}", "", "<= 0.10", ok["balanced"])
    row("slab 10-20 R_in: mass [solMass]", f"{result.slab_mass['north']:.2e}", f"{result.slab_mass['south']:.2e}",
        "")
    row("slab: R_50 / (tan 15 deg <|z|>)", f"{result.collimation['north']:.3f}",
        f"{result.collimation['south']:.3f}", "< 1", ok["collimated"])
    row("slab: half-mass angle atan(R_50/<|z|>) [deg]", f"{result.half_angle_deg['north']:.1f}",
        f"{result.half_angle_deg['south']:.1f}", "< 15", ok["collimated"])
    row("slab: <v_z sign z> / v_K(R_in)", f"{ratio['north']:.3f}", f"{ratio['south']:.3f}", ">= 1", ok["fast"])
    row("slab: <v_z sign z> [km/s]", f"{result.axial_speed['north']:.1f}", f"{result.axial_speed['south']:.1f}",
        f"{result.keplerian_speed:.1f}", ok["fast"])
    kept = result.disk_kept
    row("disk mass kept (vs t = 0)", "n/a" if kept is None else f"{kept:.3f}", "", ">= 0.5", ok["disk kept"])
    accreted = result.accreted_mass
    row("accreted [solMass]", "n/a" if accreted is None else f"{accreted:.3e}", "", "> 0", ok["accretes"])
    lines.append("")
    lines.append("all criteria hold" if result.all_pass() else
                 "failing: " + ", ".join(name for name, passed in ok.items() if not passed))
    return "\n".join(lines)


MARKDOWN_HEADER = ("| run | t [yr] | outflow | N/S imbalance | R_50/(tan15 <z>) N, S | half-angle N, S [deg] | "
                   "v_z / v_K N, S | disk kept | accreted [solMass] |\n|---|---|---|---|---|---|---|---|---|")


def markdown_row(name, result, notes):
    """One row of :data:`MARKDOWN_HEADER` (str)."""
    ratio = result.axial_speed_ratio
    kept = result.disk_kept
    return (f"| {name} | {notes['time'].to_value(u.yr):.3g} | {100 * result.outflow_fraction:.1f}% | "
            f"{100 * result.imbalance:.1f}% | {result.collimation['north']:.2f}, {result.collimation['south']:.2f} | "
            f"{result.half_angle_deg['north']:.1f}, {result.half_angle_deg['south']:.1f} | "
            f"{ratio['north']:.2f}, {ratio['south']:.2f} | "
            f"{'n/a' if kept is None else f'{100 * kept:.0f}%'} | "
            f"{'n/a' if result.accreted_mass is None else f'{result.accreted_mass:.2e}'} |")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("outdirs", nargs="+", help="run output directories")
    parser.add_argument("--markdown", action="store_true", help="one table row per run")
    args = parser.parse_args(argv)
    status = 0
    if args.markdown:
        print(MARKDOWN_HEADER)
    for outdir in args.outdirs:
        result, notes = measure(outdir)
        if args.markdown:
            print(markdown_row(Path(outdir).name, result, notes))
        else:
            print(f"{outdir}:")
            print(table(result, notes))
            print()
        status = status or (0 if result.all_pass() else 1)
    return status


if __name__ == "__main__":
    sys.exit(main())

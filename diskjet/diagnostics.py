"""Disk and jet diagnostics: one row of numbers per output time, with units.

Regions (relative to the centre of mass and velocity of the central mass):

- **jet**: material above ``|z| > jet_height`` moving away from the midplane
  (``z v_z > 0``), split into **north** (z > 0) and **south** (z < 0);
- **disk**: material bound to the central mass (``v^2/2 - G M / r < 0``) within
  ``|z| <= jet_height``;
- **other**: the rest of the gas (unbound material near the plane, material
  falling back towards the plane from above ``jet_height``);
- **accreted** (on the sinks) and **escaped** (through the open boundary) are
  counters kept by the pieces that removed the particles.

``disk + jet_north + jet_south + other + accreted + escaped`` is the initial gas
mass plus ``mass_supplied`` (a mass supply's) to round-off at every row.  Fluxes through the planes ``|z| = jet_height``
use the particles in a slab of thickness ``flux_slab`` about each plane:
``Mdot = sum m v_z sign(z) / flux_slab`` (positive outwards).

The per-particle sums run in one compiled pass
(:func:`diskjet.core.diagnostics.disk_jet_sums`); this module turns them into
a row in code units.  :data:`VARIABLES` gives the physical kind of every
entry, which the run converts once when it writes the file; the names are the
file format scripts read.
"""
import math

import numpy as np

from .core import diagnostics as core
from .core import eos as core_eos

#: name -> (physical kind, long name)
VARIABLES = {
    "mass_disk": ("mass", "gas mass in the disk (bound, |z| <= jet height)"),
    "mass_jet_north": ("mass", "gas mass in the northern jet (z > jet height, moving away from the plane)"),
    "mass_jet_south": ("mass", "gas mass in the southern jet (z < -jet height, moving away from the plane)"),
    "mass_other": ("mass", "gas mass neither in the disk nor in the jets"),
    "mass_accreted": ("mass", "gas mass accreted onto the central mass"),
    "mass_escaped": ("mass", "gas mass removed through the open boundary"),
    "mass_central": ("mass", "mass of the central object(s)"),
    "mass_total": ("mass", "gas + accreted + escaped mass (conserved but for mass_supplied)"),
    "mass_supplied": ("mass", "gas mass added by a mass supply (mass_total - mass_supplied: the initial gas mass)"),
    "outflow_rate_north": ("mass_rate", "mass flux outwards through z = +jet height"),
    "outflow_rate_south": ("mass_rate", "mass flux outwards through z = -jet height"),
    "accretion_rate": ("mass_rate", "accretion rate onto the central mass since the previous row"),
    "jet_speed_mean": ("velocity", "mass-weighted mean speed of jet material"),
    "jet_speed_max": ("velocity", "largest speed of jet material"),
    "jet_power": ("power", "kinetic-energy flux outwards through both jet planes"),
    "jet_opening_angle": ("angle", "mass-weighted mean angle of jet material from the z axis"),
    "angular_momentum_z": ("angular_momentum", "z angular momentum of gas and central mass about the origin"),
    "angular_momentum_disk_z": ("angular_momentum", "z angular momentum of the disk about the central mass"),
    "energy_kinetic": ("energy", "kinetic energy of gas and central mass"),
    "energy_thermal": ("energy", "thermal energy of the gas"),
    "energy_potential": ("energy", "gravitational potential energy"),
    "energy_total": ("energy", "kinetic + thermal + potential energy"),
    "energy_error": ("dimensionless", "relative change of the total energy since the first row"),
    "momentum": ("momentum", "momentum of gas and central mass"),
    "aspect_ratio": ("dimensionless", "mass-weighted rms z/R of the disk within 20% of the reference radius"),
    "surface_density": ("surface_density", "azimuthally averaged surface density of the disk"),
    "dt_min": ("time", "smallest time step since the previous row"),
    "dt_max": ("time", "largest time step since the previous row"),
    "n_steps": ("dimensionless", "steps taken so far"),
    "wall_time": ("wall_time", "wall-clock time spent stepping so far"),
    "particle_updates_per_second": ("rate", "particle updates per wall-clock second since the previous row"),
}

#: variables with a second dimension, and that axis
PROFILES = {"surface_density": "radius", "momentum": "axis"}

#: axes of the profiles that are not built from the scene: name -> (values, long name)
FIXED_AXES = {"axis": (np.array(["x", "y", "z"]), "Cartesian component")}


def regions(pos, vel, mass, centre, centre_velocity, gm, jet_height):
    """Boolean masks (disk, north, south, other) of the gas, in code units."""
    none = np.zeros(mass.size)
    _, _, region = core.disk_jet_sums(np.ascontiguousarray(pos, dtype=np.float64),
                                      np.ascontiguousarray(vel, dtype=np.float64), np.asarray(mass, np.float64),
                                      none, np.asarray(centre, np.float64), np.asarray(centre_velocity, np.float64),
                                      float(gm), float(jet_height), 0.0, 1.0, np.array([0.0, 1.0]))
    return region == core.DISK, region == core.NORTH, region == core.SOUTH, region == core.OTHER


def disk_jet_row(pos, vel, mass, internal_energy, centre, centre_velocity, gm, jet_height, slab, radius_edges,
                 reference_radius):
    """The gas part of a diagnostics row (code units); see :data:`VARIABLES`.

    ``internal_energy`` is per unit mass (an array, or None for no thermal energy).
    """
    if internal_energy is None:
        internal_energy = np.zeros(mass.size)
    sums, annulus_mass, _ = core.disk_jet_sums(pos, vel, mass, internal_energy, np.asarray(centre, np.float64),
                                               np.asarray(centre_velocity, np.float64), float(gm), float(jet_height),
                                               float(slab), float(reference_radius),
                                               np.asarray(radius_edges, np.float64))
    jet_mass = sums[core.MASS_NORTH] + sums[core.MASS_SOUTH]
    row = {
        "mass_disk": sums[core.MASS_DISK],
        "mass_jet_north": sums[core.MASS_NORTH],
        "mass_jet_south": sums[core.MASS_SOUTH],
        "mass_other": sums[core.MASS_OTHER],
        "outflow_rate_north": sums[core.FLUX_NORTH] / slab,
        "outflow_rate_south": sums[core.FLUX_SOUTH] / slab,
        "jet_power": sums[core.POWER] / slab,
        "jet_speed_mean": sums[core.JET_MASS_SPEED] / jet_mass if jet_mass > 0 else 0.0,
        "jet_speed_max": sums[core.JET_SPEED_MAX],
        "jet_opening_angle": sums[core.JET_MASS_ANGLE] / jet_mass if jet_mass > 0 else math.nan,
        "aspect_ratio": (math.sqrt(sums[core.RING_MASS_Z2] / sums[core.RING_MASS]) if sums[core.RING_MASS] > 0
                         else math.nan),
        "angular_momentum_disk_z": sums[core.DISK_LZ],
        "surface_density": annulus_mass / (math.pi * np.diff(np.asarray(radius_edges) ** 2)),
        "energy_thermal": sums[core.THERMAL],
    }
    return {k: (float(v) if np.ndim(v) == 0 else v) for k, v in row.items()}, sums


def specific_internal_energy(sim):
    """Specific internal energy of the gas (code units), or None without hydro.

    Evolved for adiabatic gas; for isothermal gas that of a monatomic ideal gas
    at the same temperature, ``u = 3/2 c_s^2``; for a polytrope ``P / ((gamma-1) rho)``.
    """
    s = sim.state
    if "internal_energy" in s:
        return s["internal_energy"]
    if sim.hydro is None or "sound_speed" not in s:
        return None
    passes = sim.hydro.passes
    if passes.eos_kind == core_eos.POLYTROPIC:
        return s["pressure"] / ((passes.eos_params[1] - 1.0) * s["density"])
    return 1.5 * s["sound_speed"] ** 2


def disk_row(sim, values, state):
    """A complete diagnostics row of the accretion-disk scene, in code units.

    ``values`` are the scene's validated parameters; ``state`` is a dict the
    caller keeps between rows (first energy, previous accreted mass, time,
    particle updates and wall time), saved in checkpoints.
    """
    units = sim.units
    s = sim.state
    central = sim.central_mass
    sinks_mass = central.mass_code
    gm = units.G * float(sinks_mass.sum())
    centre = (sinks_mass[:, None] * central.position_code).sum(axis=0) / sinks_mass.sum()
    centre_velocity = (sinks_mass[:, None] * central.velocity_code).sum(axis=0) / sinks_mass.sum()
    jet_height = units.to_code(values["jet_height"], "length", "jet_height")
    slab = units.to_code(values["flux_slab"], "length", "flux_slab")
    r0 = units.to_code(values["reference_radius"], "length", "reference_radius")
    edges = radius_edges(values, units)
    row, sums = disk_jet_row(s["position"], s["velocity"], s["mass"], specific_internal_energy(sim), centre,
                             centre_velocity, gm, jet_height, slab, edges, r0)
    accreted = float(central.accreted_mass_code.sum())
    escaped = sim.boundary.escaped_mass_code if hasattr(sim.boundary, "escaped_mass_code") else 0.0
    row["mass_accreted"] = accreted
    row["mass_escaped"] = escaped
    row["mass_central"] = float(sinks_mass.sum())
    row["mass_total"] = float(s["mass"].sum()) + accreted + escaped
    row["mass_supplied"] = sum(getattr(piece, "supplied_mass_code", 0.0) for piece in sim.pieces)
    dt_rows = sim.time_code - state.get("time", 0.0)
    row["accretion_rate"] = (accreted - state.get("accreted", 0.0)) / dt_rows if dt_rows > 0 else 0.0
    row["angular_momentum_z"] = float(sums[core.LZ]) + float(central.angular_momentum_code()[2])
    kinetic = float(sums[core.KINETIC]) + central.kinetic_energy_code()
    potential = sim.potential_energy_code()
    row["energy_kinetic"] = kinetic
    row["energy_potential"] = potential
    row["energy_total"] = kinetic + row["energy_thermal"] + potential
    first = state.setdefault("energy", row["energy_total"])
    row["energy_error"] = (row["energy_total"] - first) / abs(first) if first else 0.0
    row["momentum"] = sums[[core.MOMENTUM_X, core.MOMENTUM_Y, core.MOMENTUM_Z]] + central.momentum_code()
    row["dt_min"], row["dt_max"] = sim.take_step_range()
    row["n_steps"] = float(sim.steps_taken)
    row["wall_time"] = float(sim.wall_time)
    wall = sim.wall_time - state.get("wall_time", 0.0)
    updates = sim.particle_updates - state.get("particle_updates", 0)
    row["particle_updates_per_second"] = updates / wall if wall > 0 else math.nan
    state["time"] = sim.time_code
    state["accreted"] = accreted
    state["wall_time"] = float(sim.wall_time)
    state["particle_updates"] = int(sim.particle_updates)
    return row


def radius_edges(values, units):
    """Edges of the radius bins of the surface-density profile (code lengths): R_in/2 to 1.5 R_out."""
    r_in = units.to_code(values["inner_radius"], "length", "inner_radius")
    r_out = units.to_code(values["outer_radius"], "length", "outer_radius")
    return np.linspace(0.5 * r_in, 1.5 * r_out, values["n_radial_bins"] + 1)

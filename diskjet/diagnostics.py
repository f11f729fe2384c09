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
mass to round-off at every row.  Fluxes through the planes ``|z| = jet_height``
use the particles in a slab of thickness ``slab`` about each plane:
``Mdot = sum m v_z sign(z) / slab`` (positive outwards).

All functions here work in code units; :func:`row_units` gives the physical
kind of every entry, which the run converts once when it writes the file.
"""
import math

import numpy as np

#: name -> (physical kind, long name); profiles are marked with the axis name
VARIABLES = {
    "mass_disk": ("mass", "gas mass in the disk (bound, |z| <= jet height)"),
    "mass_jet_north": ("mass", "gas mass in the northern jet (z > jet height, moving away from the plane)"),
    "mass_jet_south": ("mass", "gas mass in the southern jet (z < -jet height, moving away from the plane)"),
    "mass_other": ("mass", "gas mass neither in the disk nor in the jets"),
    "mass_accreted": ("mass", "gas mass accreted onto the central mass"),
    "mass_escaped": ("mass", "gas mass removed through the open boundary"),
    "mass_central": ("mass", "mass of the central object(s)"),
    "mass_total": ("mass", "gas + accreted + escaped (conserved)"),
    "outflow_rate_north": ("mass_rate", "mass flux outwards through z = +jet height"),
    "outflow_rate_south": ("mass_rate", "mass flux outwards through z = -jet height"),
    "accretion_rate": ("mass_rate", "accretion rate onto the central mass since the previous row"),
    "jet_mean_speed": ("velocity", "mass-weighted mean speed of jet material"),
    "jet_max_speed": ("velocity", "largest speed of jet material"),
    "jet_power": ("power", "kinetic-energy flux outwards through both jet planes"),
    "jet_opening_angle": ("angle", "mass-weighted mean angle of jet material from the z axis"),
    "angular_momentum_z": ("angular_momentum", "z angular momentum of gas and central mass"),
    "kinetic_energy": ("energy", "kinetic energy of gas and central mass"),
    "thermal_energy": ("energy", "thermal energy of the gas"),
    "potential_energy": ("energy", "gravitational potential energy"),
    "total_energy": ("energy", "kinetic + thermal + potential energy"),
    "energy_error": ("dimensionless", "relative change of the total energy since the first row"),
    "momentum_x": ("momentum", "x momentum of gas and central mass"),
    "momentum_y": ("momentum", "y momentum of gas and central mass"),
    "momentum_z": ("momentum", "z momentum of gas and central mass"),
    "aspect_ratio": ("dimensionless", "mass-weighted rms z/R of the disk"),
    "time_step": ("time", "current time step"),
    "steps": ("dimensionless", "steps taken so far"),
    "wall_time": ("wall_time", "wall-clock time spent stepping so far"),
    "surface_density": ("surface_density", "azimuthally averaged surface density of the disk"),
}

#: profile variables and their axis
PROFILES = {"surface_density": "radius"}


def regions(pos, vel, mass, centre, centre_velocity, gm, jet_height):
    """Boolean masks (disk, north, south, other) of the gas, in code units."""
    rel = pos - centre
    v = vel - centre_velocity
    r = np.sqrt(np.einsum("ij,ij->i", rel, rel))
    z = rel[:, 2]
    energy = 0.5 * np.einsum("ij,ij->i", v, v) - gm / np.maximum(r, 1e-300)
    away = z * v[:, 2] > 0.0
    north = (z > jet_height) & away
    south = (z < -jet_height) & away
    disk = (energy < 0.0) & (np.abs(z) <= jet_height)
    other = ~(north | south | disk)
    return disk, north, south, other


def disk_jet_row(pos, vel, mass, internal_energy, centre, centre_velocity, gm, jet_height, slab, radius_edges):
    """The gas part of a diagnostics row (code units); see :data:`VARIABLES`."""
    disk, north, south, other = regions(pos, vel, mass, centre, centre_velocity, gm, jet_height)
    rel = pos - centre
    v = vel - centre_velocity
    z = rel[:, 2]
    radius = np.hypot(rel[:, 0], rel[:, 1])
    speed2 = np.einsum("ij,ij->i", v, v)
    row = {
        "mass_disk": float(mass[disk].sum()),
        "mass_jet_north": float(mass[north].sum()),
        "mass_jet_south": float(mass[south].sum()),
        "mass_other": float(mass[other].sum()),
    }
    vz_out = v[:, 2] * np.sign(z)
    in_north = np.abs(z - jet_height) < 0.5 * slab
    in_south = np.abs(z + jet_height) < 0.5 * slab
    row["outflow_rate_north"] = float((mass[in_north] * vz_out[in_north]).sum() / slab)
    row["outflow_rate_south"] = float((mass[in_south] * vz_out[in_south]).sum() / slab)
    planes = in_north | in_south
    row["jet_power"] = float((0.5 * mass[planes] * speed2[planes] * vz_out[planes]).sum() / slab)
    jet = north | south
    if jet.any():
        speed = np.sqrt(speed2[jet])
        row["jet_mean_speed"] = float((mass[jet] * speed).sum() / mass[jet].sum())
        row["jet_max_speed"] = float(speed.max())
        angle = np.arctan2(radius[jet], np.abs(z[jet]))
        row["jet_opening_angle"] = float((mass[jet] * angle).sum() / mass[jet].sum())
    else:
        row["jet_mean_speed"] = 0.0
        row["jet_max_speed"] = 0.0
        row["jet_opening_angle"] = math.nan
    if disk.any():
        ratio = z[disk] / np.maximum(radius[disk], 1e-300)
        row["aspect_ratio"] = float(np.sqrt((mass[disk] * ratio ** 2).sum() / mass[disk].sum()))
    else:
        row["aspect_ratio"] = math.nan
    annulus_mass, _ = np.histogram(radius[disk], bins=radius_edges, weights=mass[disk])
    row["surface_density"] = annulus_mass / (math.pi * np.diff(radius_edges ** 2))
    row["thermal_energy"] = float((mass * internal_energy).sum()) if internal_energy is not None else 0.0
    return row


def disk_row(sim, values, state):
    """A complete diagnostics row of the accretion-disk scene, in code units.

    ``values`` are the scene's validated parameters; ``state`` is a dict the
    caller keeps between rows (first energy, previous accreted mass and time).
    """
    units = sim.units
    s = sim._state
    central = sim.central_mass
    sinks_mass = central._mass
    gm = units.G * float(sinks_mass.sum())
    centre = (sinks_mass[:, None] * central._pos).sum(axis=0) / sinks_mass.sum()
    centre_velocity = (sinks_mass[:, None] * central._vel).sum(axis=0) / sinks_mass.sum()
    jet_height = units.to_code(values["jet_height"], "length", "jet_height")
    r_in = units.to_code(values["inner_radius"], "length", "inner_radius")
    r_out = units.to_code(values["outer_radius"], "length", "outer_radius")
    edges = radius_edges(values, units)
    slab = 0.1 * jet_height
    row = disk_jet_row(s["position"], s["velocity"], s["mass"], None, centre, centre_velocity, gm, jet_height, slab,
                       edges)
    accreted = float(central._accreted_mass.sum())
    escaped = sim.boundary.escaped_mass_code if hasattr(sim.boundary, "escaped_mass_code") else 0.0
    row["mass_accreted"] = accreted
    row["mass_escaped"] = escaped
    row["mass_central"] = float(sinks_mass.sum())
    row["mass_total"] = float(s["mass"].sum()) + accreted + escaped
    dt_rows = sim.time_code - state.get("time", 0.0)
    row["accretion_rate"] = (accreted - state.get("accreted", 0.0)) / dt_rows if dt_rows > 0 else 0.0
    m = s["mass"][:, None]
    lz = float((m[:, 0] * np.cross(s["position"], s["velocity"])[:, 2]).sum()) + float(
        central.angular_momentum_code()[2])
    row["angular_momentum_z"] = lz
    kinetic = 0.5 * float((m * s["velocity"] ** 2).sum()) + central.kinetic_energy_code()
    potential = float(sum(piece.potential_energy(sim) for piece in sim._pieces))
    row["kinetic_energy"] = kinetic
    row["potential_energy"] = potential
    row["total_energy"] = kinetic + row["thermal_energy"] + potential
    first = state.setdefault("energy", row["total_energy"])
    row["energy_error"] = (row["total_energy"] - first) / abs(first) if first else 0.0
    p = (m * s["velocity"]).sum(axis=0) + central.momentum_code()
    row["momentum_x"], row["momentum_y"], row["momentum_z"] = (float(v) for v in p)
    row["time_step"] = float(sim._dt_next or 0.0)
    row["steps"] = float(sim.steps_taken)
    row["wall_time"] = float(sim.wall_time)
    state["time"] = sim.time_code
    state["accreted"] = accreted
    return row


def radius_edges(values, units):
    """Edges of the radius bins of the surface-density profile (code lengths): R_in/2 to 1.5 R_out."""
    r_in = units.to_code(values["inner_radius"], "length", "inner_radius")
    r_out = units.to_code(values["outer_radius"], "length", "outer_radius")
    return np.linspace(0.5 * r_in, 1.5 * r_out, values["n_radial_bins"] + 1)

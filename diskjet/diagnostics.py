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
mass plus ``mass_supplied`` (a mass supply's) to round-off at every row.  Fluxes through the
planes ``|z| = flux_height``
(5 R_in by default: above the disk's atmosphere, where the gas that crosses is
the jet's) use the particles in a slab of thickness ``flux_slab`` about each
plane: ``Mdot = sum m v_z sign(z) / flux_slab`` (positive outwards).

What measures the jet (velocities split about the z axis through the centre
into ``v_R``, ``v_phi`` and ``v_z``; the rotation ``v_phi`` never counts as jet
speed):

- ``jet_speed_mean``, ``jet_speed_max``: the axial speed ``v_z sign(z)`` of
  the jet gas, mass-weighted and largest; ``jet_poloidal_speed`` the
  mass-weighted ``sqrt(v_R^2 + v_z^2)`` (0 while there is no jet gas);
- ``jet_power``: the poloidal kinetic energy carried outwards through both
  planes, ``sum m (v_R^2 + v_z^2)/2 v_z sign(z) / flux_slab`` over the
  flux-slab particles moving outwards (``v_z sign(z) > 0``);
- ``jet_opening_angle``: ``atan(R_50 / <|z|>)`` of the *slab gas*, the gas
  moving away from the plane with ``jet_slab_lower < |z| < jet_slab_upper``
  (``R_50`` its half-mass cylindrical radius,
  :func:`diskjet.jet_metrics.half_mass_radius`, ``<|z|>`` its mass-weighted
  height), both hemispheres together; ``jet_opening_angle_north`` and
  ``_south`` each hemisphere's, the half angle of
  :mod:`diskjet.jet_metrics` (NaN while a slab is empty);
  ``jet_mean_angle`` the mass-weighted mean angle ``atan(R / |z|)`` of all
  the jet gas;
- ``jet_unbound_fraction``: the mass fraction of the jet gas whose Bernoulli
  parameter ``v^2/2 - G M / r + h`` is positive (``G M / r`` the central
  mass's potential as in the disk's binding energy, self-gravity left out:
  the gas is ``disk_mass / star_mass`` of the central mass;
  ``h = u + P / rho`` the specific enthalpy, :func:`specific_enthalpy`;
  NaN while there is no jet gas);
- ``accretion_rate``: the mass accreted over the window of rows within
  ``accretion_window`` before the row (at least the previous row), over the
  time between them; ``mass_loading``: the outflow rate through both planes
  averaged over the same rows (trapezoid rule), over ``accretion_rate`` (NaN
  while nothing accretes).  :func:`record_window` and :func:`window_rates`
  keep the rows of the window in the state saved with checkpoints.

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
from .jet_metrics import half_mass_radius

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
    "outflow_rate_north": ("mass_rate", "mass flux outwards through the plane z = +flux_height (gas within "
                                        "flux_slab of it)"),
    "outflow_rate_south": ("mass_rate", "mass flux outwards through the plane z = -flux_height (gas within "
                                        "flux_slab of it)"),
    "accretion_rate": ("mass_rate", "accretion rate onto the central mass over the rows within accretion_window"),
    "mass_loading": ("dimensionless", "outflow rate through both flux planes (|z| = flux_height) over the "
                                      "accretion rate, both over the rows within accretion_window"),
    "jet_speed_mean": ("velocity", "mass-weighted mean axial speed v_z sign(z) of jet material"),
    "jet_speed_max": ("velocity", "largest axial speed v_z sign(z) of jet material"),
    "jet_poloidal_speed": ("velocity", "mass-weighted mean poloidal speed sqrt(v_R^2 + v_z^2) of jet material"),
    "jet_power": ("power", "poloidal kinetic-energy flux of the gas moving outwards through both flux planes "
                           "(|z| = flux_height)"),
    "jet_opening_angle": ("angle", "half-mass angle atan(R_50 / <|z|>) of the outflowing gas in both jet slabs"),
    "jet_opening_angle_north": ("angle", "half-mass angle atan(R_50 / <|z|>) of the outflowing gas in the "
                                         "northern jet slab"),
    "jet_opening_angle_south": ("angle", "half-mass angle atan(R_50 / <|z|>) of the outflowing gas in the "
                                         "southern jet slab"),
    "jet_mean_angle": ("angle", "mass-weighted mean angle of jet material from the z axis"),
    "jet_unbound_fraction": ("dimensionless", "mass fraction of jet material with Bernoulli parameter "
                                              "v^2/2 - G M/r + h > 0"),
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
    _, _, region, _ = core.disk_jet_sums(np.ascontiguousarray(pos, dtype=np.float64),
                                         np.ascontiguousarray(vel, dtype=np.float64), np.asarray(mass, np.float64),
                                         none, none, np.asarray(centre, np.float64),
                                         np.asarray(centre_velocity, np.float64), float(gm), float(jet_height), 0.0,
                                         0.0, math.inf, math.inf, 1.0, np.array([0.0, 1.0]))
    return region == core.DISK, region == core.NORTH, region == core.SOUTH, region == core.OTHER


def _ratio(numerator, denominator, empty):
    return numerator / denominator if denominator > 0 else empty


def half_mass_angle(pos, mass, centre, selected, mean_height):
    """``atan(R_50 / <|z|>)`` [rad] of the ``selected`` particles (NaN for none).

    ``R_50`` is their half-mass cylindrical radius about ``centre``
    (:func:`diskjet.jet_metrics.half_mass_radius`); ``mean_height`` their
    mass-weighted ``<|z|>`` (code units).
    """
    if not np.any(selected):
        return math.nan
    dx = pos[selected, 0] - centre[0]
    dy = pos[selected, 1] - centre[1]
    return math.atan2(half_mass_radius(np.hypot(dx, dy), mass[selected]), mean_height)


def disk_jet_row(pos, vel, mass, internal_energy, enthalpy, centre, centre_velocity, gm, jet_height, flux,
                 slab_bounds, radius_edges, reference_radius):
    """The gas part of a diagnostics row (code units); see :data:`VARIABLES`.

    Parameters
    ----------
    pos, vel : float64 array (N, 3)
        Gas positions [code length] and velocities [code velocity].
    mass : float64 array (N,)
        Gas masses [code mass].
    internal_energy, enthalpy : float64 array (N,) or None
        Specific internal energy ``u`` and enthalpy ``h`` [code specific energy]
        (None: 0, gas without thermal energy).
    centre, centre_velocity : float64 array (3,)
        Position and velocity of the centre of the central mass(es).
    gm : float
        ``G M`` of the central mass(es) [code units].
    jet_height : float
        Height above which outflowing gas is jet, and below which bound gas is disk [code length].
    flux : (float, float)
        ``(flux_height, flux_slab)``: height of the flux planes and thickness of the slabs about them
        [code length].
    slab_bounds : (float, float)
        ``(jet_slab_lower, jet_slab_upper)``: the heights between which the opening angles are measured
        [code length].
    radius_edges : float64 array
        Increasing edges of the surface-density bins [code length].
    reference_radius : float
        R0 of the aspect ratio [code length].

    Returns
    -------
    row : dict
        name -> value (code units; angles in radians).
    sums : float64 array
        The sums of :func:`diskjet.core.diagnostics.disk_jet_sums`.
    """
    none = np.zeros(mass.size)
    internal_energy = none if internal_energy is None else internal_energy
    enthalpy = none if enthalpy is None else enthalpy
    centre = np.asarray(centre, np.float64)
    lower, upper = (float(b) for b in slab_bounds)
    flux_height, slab = (float(f) for f in flux)
    sums, annulus_mass, _, slab_side = core.disk_jet_sums(
        pos, vel, mass, internal_energy, enthalpy, centre, np.asarray(centre_velocity, np.float64), float(gm),
        float(jet_height), flux_height, slab, lower, upper, float(reference_radius), np.asarray(radius_edges, np.float64))
    jet_mass = sums[core.MASS_NORTH] + sums[core.MASS_SOUTH]
    slab_north, slab_south = sums[core.SLAB_MASS_NORTH], sums[core.SLAB_MASS_SOUTH]
    height_north, height_south = sums[core.SLAB_MASS_HEIGHT_NORTH], sums[core.SLAB_MASS_HEIGHT_SOUTH]
    row = {
        "mass_disk": sums[core.MASS_DISK],
        "mass_jet_north": sums[core.MASS_NORTH],
        "mass_jet_south": sums[core.MASS_SOUTH],
        "mass_other": sums[core.MASS_OTHER],
        "outflow_rate_north": sums[core.FLUX_NORTH] / slab,
        "outflow_rate_south": sums[core.FLUX_SOUTH] / slab,
        "jet_power": sums[core.POWER] / slab,
        "jet_speed_mean": _ratio(sums[core.JET_MASS_AXIAL], jet_mass, 0.0),
        "jet_speed_max": sums[core.JET_AXIAL_MAX],
        "jet_poloidal_speed": _ratio(sums[core.JET_MASS_POLOIDAL], jet_mass, 0.0),
        "jet_mean_angle": _ratio(sums[core.JET_MASS_ANGLE], jet_mass, math.nan),
        "jet_unbound_fraction": _ratio(sums[core.JET_MASS_UNBOUND], jet_mass, math.nan),
        "jet_opening_angle": half_mass_angle(pos, mass, centre, slab_side != core.NO_SLAB,
                                             _ratio(height_north + height_south, slab_north + slab_south, 0.0)),
        "jet_opening_angle_north": half_mass_angle(pos, mass, centre, slab_side == core.SLAB_NORTH,
                                                   _ratio(height_north, slab_north, 0.0)),
        "jet_opening_angle_south": half_mass_angle(pos, mass, centre, slab_side == core.SLAB_SOUTH,
                                                   _ratio(height_south, slab_south, 0.0)),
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


def specific_enthalpy(sim):
    """Specific enthalpy ``h = u + P / rho`` of the gas (code units), or None without hydro.

    ``u`` is :func:`specific_internal_energy`, ``P`` and ``rho`` those of the
    last force evaluation: ``gamma u`` for adiabatic gas,
    ``gamma / (gamma - 1) P / rho`` for a polytrope.  Isothermal gas has no
    enthalpy of its own (``int dP / rho = c_s^2 ln rho`` has no zero point);
    it is taken as the monatomic ideal gas at its temperature that its thermal
    energy already assumes, ``h = 3/2 c_s^2 + c_s^2 = 5/2 c_s^2``.  In the
    jet it is small next to ``v^2 / 2`` and ``G M / r`` (for gas 1-3 au from
    the axis of the default disk 14-8 km2/s2, against ``G M / r`` = 89 km2/s2
    at 10 au), so the choice moves the Bernoulli parameter little.
    """
    u = specific_internal_energy(sim)
    s = sim.state
    if u is None or "pressure" not in s:
        return None
    return u + s["pressure"] / s["density"]


def record_window(history, time, accreted, outflow, window):
    """Add a row to the rows of the averaging window, and drop those no later row needs.

    Parameters
    ----------
    history : list
        ``[time, accreted mass, outflow rate]`` of earlier rows, oldest first (changed in place; plain
        floats, so that it is saved with a checkpoint's JSON header and read back to the bit).
    time, accreted, outflow : float
        This row's time, accreted mass and outflow rate through both planes [code units].
    window : float
        The averaging window [code time], > 0.

    Returns
    -------
    list
        ``history``.
    """
    history.append([float(time), float(accreted), float(outflow)])
    start = _window_start(time, window)
    # later rows start their windows later: rows before this one's start are never used again, but for the
    # row before this one, which is this row's window when the window is shorter than a row interval
    while len(history) > 2 and history[0][0] < start:
        history.pop(0)
    return history


def _window_start(time, window):
    # a row that lies a whole window back (a window that is a number of row intervals) counts, whatever the
    # round-off of time - window
    return time - window * (1.0 + 1e-9)


def window_rates(history, window):
    """Accretion rate and mean outflow rate over the window that ends at the last row of ``history``.

    The window's rows are the last one and the earlier ones no more than
    ``window`` before it, at least the one before the last: the rate is the
    accreted mass between the first and the last of them over the time
    between, and the outflow rate is averaged over them by the trapezoid rule.

    Parameters
    ----------
    history : list
        ``[time, accreted mass, outflow rate]`` rows, oldest first (:func:`record_window`).
    window : float
        [code time], > 0.

    Returns
    -------
    (float, float)
        Accretion rate and mean outflow rate [code mass / code time]; NaN for a single row.
    """
    rows = np.asarray(history, dtype=np.float64).reshape(-1, 3)
    if rows.shape[0] < 2:
        return math.nan, math.nan
    start = _window_start(rows[-1, 0], window)
    first = min(int(np.searchsorted(rows[:, 0], start, side="left")), rows.shape[0] - 2)
    time, accreted, outflow = rows[first:, 0], rows[first:, 1], rows[first:, 2]
    span = time[-1] - time[0]
    if not span > 0:
        return math.nan, math.nan
    mean_outflow = float(np.sum(0.5 * (outflow[1:] + outflow[:-1]) * np.diff(time))) / span
    return (accreted[-1] - accreted[0]) / span, mean_outflow


def disk_row(sim, values, state):
    """A complete diagnostics row of the accretion-disk scene, in code units.

    ``values`` are the scene's validated parameters; ``state`` is a dict the
    caller keeps between rows (first energy, the rows of the accretion window,
    particle updates and wall time), saved in checkpoints.

    Raises
    ------
    ValueError
        The Simulation has not evaluated its forces yet (``sim.initialise()``):
        the density and pressure of the enthalpy, and the jet's Bernoulli
        parameter with it, do not exist before.
    """
    if not sim.initialised:
        raise ValueError("disk_row: the Simulation has no densities and pressures yet; call sim.initialise() "
                         "(or take a step) before the first row")
    units = sim.units
    s = sim.state
    central = sim.central_mass
    sinks_mass = central.mass_code
    gm = units.G * float(sinks_mass.sum())
    centre = (sinks_mass[:, None] * central.position_code).sum(axis=0) / sinks_mass.sum()
    centre_velocity = (sinks_mass[:, None] * central.velocity_code).sum(axis=0) / sinks_mass.sum()

    def length(name):
        return units.to_code(values[name], "length", name)

    r0 = length("reference_radius")
    edges = radius_edges(values, units)
    row, sums = disk_jet_row(s["position"], s["velocity"], s["mass"], specific_internal_energy(sim),
                             specific_enthalpy(sim), centre, centre_velocity, gm, length("jet_height"),
                             (length("flux_height"), length("flux_slab")), (length("jet_slab_lower"), length("jet_slab_upper")), edges, r0)
    accreted = float(central.accreted_mass_code.sum())
    escaped = sim.boundary.escaped_mass_code if hasattr(sim.boundary, "escaped_mass_code") else 0.0
    row["mass_accreted"] = accreted
    row["mass_escaped"] = escaped
    row["mass_central"] = float(sinks_mass.sum())
    row["mass_total"] = float(s["mass"].sum()) + accreted + escaped
    row["mass_supplied"] = sum(getattr(piece, "supplied_mass_code", 0.0) for piece in sim.pieces)
    window = units.to_code(values["accretion_window"], "time", "accretion_window")
    history = record_window(state.setdefault("window", []), sim.time_code, accreted,
                            row["outflow_rate_north"] + row["outflow_rate_south"], window)
    row["accretion_rate"], outflow = window_rates(history, window)
    row["mass_loading"] = outflow / row["accretion_rate"] if row["accretion_rate"] > 0 else math.nan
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
    state["wall_time"] = float(sim.wall_time)
    state["particle_updates"] = int(sim.particle_updates)
    return row


def radius_edges(values, units):
    """Edges of the radius bins of the surface-density profile (code lengths): R_in/2 to 1.5 R_out."""
    r_in = units.to_code(values["inner_radius"], "length", "inner_radius")
    r_out = units.to_code(values["outer_radius"], "length", "outer_radius")
    return np.linspace(0.5 * r_in, 1.5 * r_out, values["n_radial_bins"] + 1)

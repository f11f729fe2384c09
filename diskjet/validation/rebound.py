"""Independent check of diskjet's gravity against REBOUND (Rein & Liu 2012).

:func:`compare_with_rebound` takes a diskjet Simulation of gravitating bodies
(the sinks of its :class:`~diskjet.CentralMass` and its particles, which are
gravity-only bodies or gas treated as test particles), builds the same system
in REBOUND in the same code units (``G = units.G``), integrates both to the
same output times and returns an :class:`xarray.Dataset` of the differences.
REBOUND's IAS15 (adaptive, 15th order, error at machine precision) is the
reference by default.

Which forces are the same in both codes:

- sinks and particles interact as in diskjet: with self-gravity every pair
  interacts; without it the particles pull on the sinks and the sinks on
  them, but particles do not pull on each other (REBOUND's
  ``testparticle_type = 1``); ``gas_as_test_particles=True`` makes them
  massless in REBOUND (no pull on the sinks at all).
- softening: REBOUND has one Plummer length for every pair.  A Plummer
  softening in diskjet (``SelfGravity(softening_kernel="plummer")`` or
  ``CentralMass(softening="plummer")``) is passed on when it is the only one
  in use; kernel softening is exactly Newtonian beyond the kernel support, so
  REBOUND runs without softening and agrees while pairs stay farther apart.
  Pressure forces (gas with hydro) have no REBOUND counterpart.
- REBOUND's own ``energy()`` ignores softening, so both energies are computed
  here from the positions, with the softening of each code.

The Dataset holds, against time: the distance between each body's position
in the two codes (``position_difference``) and likewise for the velocities,
each code's relative energy error ``(E - E0)/|E0|`` and relative angular
momentum error ``|L - L0|/|L0|``, and the Lagrangian radii (about the centre
of mass) of both, for the statistical comparison of chaotic N-body systems.
"""
import math

import numpy as np
import xarray as xr

__all__ = ["compare_with_rebound", "rebound_simulation", "lagrangian_radii", "potential_energy_pairs",
           "summary_table"]


def _gravity_pieces(sim):
    from ..physics.gravity import CentralMass, SelfGravity

    sinks = [p for p in sim.pieces if isinstance(p, CentralMass)]
    gravity = [p for p in sim.pieces if isinstance(p, SelfGravity)]
    return (sinks[0] if sinks else None), (gravity[0] if gravity else None)


def _rebound_softening(sim, sinks, gravity):
    """The Plummer length REBOUND must use, or an error when no single one reproduces diskjet."""
    from ..core import softening as core_softening

    lengths = set()
    notes = []
    if gravity is not None:
        if gravity.softening_mode == core_softening.PLUMMER:
            lengths.add(gravity.plummer_length)
        elif gravity.softening_mode >= 0:
            notes.append("self-gravity is kernel-softened: exact Newtonian beyond the kernel support")
    if sinks is not None and np.any(sinks.softening_code > 0.0):
        if sinks.softening_mode == core_softening.PLUMMER:
            for value in np.unique(sinks.softening_code[sinks.softening_code > 0.0]):
                lengths.add(float(value))
            if np.any(sinks.softening_code == 0.0):
                lengths.add(0.0)
        else:
            notes.append("sinks are kernel-softened: exact Newtonian beyond their softening length")
    plummer = sorted(lengths)
    if len(plummer) > 1 or (plummer and plummer[0] > 0.0 and sinks is not None and gravity is not None
                            and sinks.softening_mode != gravity.softening_mode):
        raise ValueError(f"REBOUND softens every pair with one Plummer length; this simulation uses several "
                         f"({plummer} code lengths, or Plummer for some pairs only), which REBOUND cannot "
                         f"reproduce: use one Plummer softening for all pairs, or kernel softening")
    return (plummer[0] if plummer else 0.0), notes


def _bodies(sim, sinks, gravity):
    """Masses, positions, velocities of sinks then particles (sorted by id), and the interaction flags."""
    s = sim.state
    order = np.argsort(s["ids"], kind="stable")
    pos = s["position"][order]
    vel = s["velocity"][order]
    mass = s["mass"][order]
    ids = s["ids"][order]
    if sinks is not None:
        pos = np.concatenate([sinks.position_code, pos])
        vel = np.concatenate([sinks.velocity_code, vel])
        mass = np.concatenate([sinks.mass_code, mass])
        ids = np.concatenate([-1 - np.arange(sinks.mass_code.size), ids])
    return mass, pos, vel, ids


def rebound_simulation(sim, integrator="ias15", gas_as_test_particles=False, dt=None):
    """A REBOUND Simulation of the same bodies as the diskjet Simulation ``sim`` (code units).

    Parameters
    ----------
    sim : diskjet.Simulation
        With a CentralMass and/or a SelfGravity piece.
    integrator : str
        REBOUND integrator ("ias15" is the accurate reference; "leapfrog",
        "whfast" ... need ``dt``).
    gas_as_test_particles : bool
        Put the particles in REBOUND as massless test particles.
    dt : float, optional
        REBOUND's (initial) step in code time units.

    Returns
    -------
    rebound.Simulation, dict
        The simulation and a description (softening, interaction rules, notes).
    """
    import rebound

    sinks, gravity = _gravity_pieces(sim)
    if sinks is None and gravity is None:
        raise ValueError("compare_with_rebound needs a simulation with gravity: a CentralMass and/or SelfGravity")
    softening, notes = _rebound_softening(sim, sinks, gravity)
    n_sinks = 0 if sinks is None else sinks.mass_code.size
    if sinks is not None and not np.all(sinks.moving):
        if n_sinks > 1 or gravity is not None or (not gas_as_test_particles and sim.n > 0):
            raise ValueError("a fixed sink has no REBOUND counterpart unless it is the only massive body: use a "
                             "single fixed sink with gas_as_test_particles=True and no self-gravity, or "
                             "let the sinks move")
        if np.any(sinks.velocity_code != 0.0):
            raise ValueError("a fixed sink must be at rest to be reproduced in REBOUND")
    if sim.hydro is not None:
        notes.append("pressure forces of the gas are not in REBOUND")
    mass, pos, vel, ids = _bodies(sim, sinks, gravity)
    test = np.zeros(mass.size, dtype=bool)
    if gravity is None:
        test[n_sinks:] = True
    rsim = rebound.Simulation()
    rsim.G = float(sim.units.G)
    rsim.integrator = integrator
    if dt is not None:
        rsim.dt = float(dt)
    rsim.softening = float(softening)
    m_rebound = mass.copy()
    if gas_as_test_particles:
        m_rebound[n_sinks:] = 0.0
        test[n_sinks:] = True
    for _ in range(mass.size):
        rsim.add(m=0.0)
    rsim.set_serialized_particle_data(m=np.ascontiguousarray(m_rebound), xyz=np.ascontiguousarray(pos),
                                      vxvyvz=np.ascontiguousarray(vel))
    if test.any():
        rsim.N_active = n_sinks
        rsim.testparticle_type = 0 if gas_as_test_particles else 1
    description = {"softening": softening, "n_sinks": n_sinks, "test_particles": bool(test.any()),
                   "testparticle_type": int(rsim.testparticle_type), "notes": notes}
    return rsim, description


def potential_energy_pairs(mass, pos, G, softening=0.0, n_active=None, chunk=2048):
    """Potential energy ``-G sum_{i<j} m_i m_j / sqrt(r^2 + softening^2)`` (code units).

    With ``n_active`` only pairs with at least one of the first ``n_active``
    bodies interact (REBOUND's test particles of type 1).
    """
    n = mass.size
    total = 0.0
    active = n if n_active is None else n_active
    for lo in range(0, n, chunk):
        hi = min(n, lo + chunk)
        d = pos[lo:hi, None, :] - pos[None, :, :]
        r = np.sqrt((d ** 2).sum(axis=2) + softening ** 2)
        pair = mass[lo:hi, None] * mass[None, :] / np.where(r > 0.0, r, np.inf)
        index_i = np.arange(lo, hi)[:, None]
        index_j = np.arange(n)[None, :]
        keep = index_j > index_i
        if active < n:
            keep &= (index_i < active) | (index_j < active)
        total -= float(pair[keep].sum())
    return G * total


def lagrangian_radii(mass, pos, fractions):
    """Radii about the centre of mass that enclose the given mass fractions (code units)."""
    centre = (mass[:, None] * pos).sum(axis=0) / mass.sum()
    r = np.sqrt(((pos - centre) ** 2).sum(axis=1))
    order = np.argsort(r)
    cumulative = np.cumsum(mass[order]) / mass.sum()
    return np.interp(fractions, cumulative, r[order])


def _diskjet_energy(sim, sinks):
    s = sim.state
    e = 0.5 * float(np.sum(s["mass"][:, None] * s["velocity"] ** 2))
    if sinks is not None:
        e += sinks.kinetic_energy_code()
    e += float(sum(p.potential_energy(sim) for p in sim.pieces))
    if sim.hydro is not None and sim.hydro.evolves_energy:
        e += float(np.sum(s["mass"] * s["internal_energy"]))
    return e


def _diskjet_angular_momentum(sim, sinks):
    s = sim.state
    L = (s["mass"][:, None] * np.cross(s["position"], s["velocity"])).sum(axis=0)
    if sinks is not None:
        L = L + sinks.angular_momentum_code()
    return L


def _rebound_state(rsim, n):
    xyz = np.zeros((n, 3))
    v = np.zeros((n, 3))
    rsim.serialize_particle_data(xyz=xyz, vxvyvz=v)
    return xyz, v


def _unit_label(unit):
    return unit.to_string()


def compare_with_rebound(sim, t_end, n_outputs=20, dt=None, integrator="ias15", gas_as_test_particles=False,
                         lagrangian_fractions=(0.1, 0.25, 0.5, 0.75, 0.9), output_units=None, rebound_dt=None):
    """Integrate ``sim`` and the same system in REBOUND to ``n_outputs`` common times and compare.

    Parameters
    ----------
    sim : diskjet.Simulation
        Gravitating bodies (sinks and/or gravity-only particles); it is
        advanced to ``t_end`` in place.
    t_end : Quantity [time]
        End time (absolute simulated time).
    n_outputs : int
        Number of equal intervals between the current time and ``t_end``.
    dt : Quantity [time], optional
        Fixed diskjet step (default: its time-step criteria).
    integrator : str
        REBOUND integrator of the reference ("ias15").
    gas_as_test_particles : bool
        Massless particles in REBOUND (see :func:`rebound_simulation`).
    lagrangian_fractions : sequence of float
        Mass fractions of the Lagrangian radii.
    output_units : dict, optional
        Units of the Dataset by kind ("length", "velocity", "time", "energy",
        "angular_momentum"); default: the unit system's length and time units.
    rebound_dt : Quantity [time], optional
        REBOUND step for fixed-step integrators.

    Returns
    -------
    xarray.Dataset
        Coordinates ``time`` and ``body`` (0..B-1: sinks first, then particles
        by id; ``body_id`` is the diskjet id, -1-k for sink k) and ``fraction``.
        Variables (each with a ``units`` attribute): ``position_difference``,
        ``velocity_difference`` (time, body); ``energy_diskjet``,
        ``energy_rebound``, ``energy_error_diskjet``, ``energy_error_rebound``,
        ``angular_momentum_error_diskjet``, ``angular_momentum_error_rebound``,
        ``steps_diskjet`` (time); ``lagrangian_radius_diskjet``,
        ``lagrangian_radius_rebound`` (time, fraction).
    """
    import astropy.units as u
    import rebound

    units = sim.units
    sim.initialise()
    t0 = sim.time_code
    t1 = units.to_code(t_end, "time", "t_end")
    if not t1 > t0:
        raise ValueError(f"t_end ({t_end}) must lie after the simulation's time ({sim.time})")
    if n_outputs < 1:
        raise ValueError(f"n_outputs must be at least 1, got {n_outputs}")
    rdt = None if rebound_dt is None else units.to_code(rebound_dt, "time", "rebound_dt")
    rsim, info = rebound_simulation(sim, integrator=integrator, gas_as_test_particles=gas_as_test_particles,
                                    dt=rdt)
    sinks, gravity = _gravity_pieces(sim)
    n_sinks = info["n_sinks"]
    rsim.t = t0
    mass0, _, _, ids = _bodies(sim, sinks, gravity)
    n_bodies = mass0.size
    n_active = n_sinks if info["test_particles"] else None
    m_rebound = mass0.copy()
    if gas_as_test_particles:
        m_rebound[n_sinks:] = 0.0

    def rebound_energy():
        xyz, v = _rebound_state(rsim, n_bodies)
        kinetic = 0.5 * float(np.sum(m_rebound[:, None] * v ** 2))
        return kinetic + potential_energy_pairs(m_rebound, xyz, rsim.G, info["softening"], n_active)

    def rebound_angular_momentum():
        xyz, v = _rebound_state(rsim, n_bodies)
        return (m_rebound[:, None] * np.cross(xyz, v)).sum(axis=0)

    times = t0 + (t1 - t0) * np.arange(n_outputs + 1) / n_outputs
    fractions = np.asarray(lagrangian_fractions, dtype=float)
    dpos = np.zeros((times.size, n_bodies))
    dvel = np.zeros((times.size, n_bodies))
    energy_dj = np.zeros(times.size)
    energy_rb = np.zeros(times.size)
    ang_dj = np.zeros((times.size, 3))
    ang_rb = np.zeros((times.size, 3))
    lag_dj = np.zeros((times.size, fractions.size))
    lag_rb = np.zeros((times.size, fractions.size))
    steps = np.zeros(times.size, dtype=np.int64)
    steps0 = sim.steps_taken
    time_unit = units.unit("time")
    for k, t in enumerate(times):
        if k > 0:
            sim.evolve(t * time_unit, dt=dt)
            rsim.integrate(t, exact_finish_time=1)
        if sim.n + n_sinks != n_bodies:
            raise ValueError(f"bodies were removed from the diskjet run (accretion or escape) by t = {sim.time}; "
                             f"REBOUND cannot follow: switch accretion off for the comparison")
        mass, pos, vel, _ = _bodies(sim, sinks, gravity)
        xyz, v = _rebound_state(rsim, n_bodies)
        dpos[k] = np.sqrt(((pos - xyz) ** 2).sum(axis=1))
        dvel[k] = np.sqrt(((vel - v) ** 2).sum(axis=1))
        energy_dj[k] = _diskjet_energy(sim, sinks)
        energy_rb[k] = rebound_energy()
        ang_dj[k] = _diskjet_angular_momentum(sim, sinks)
        ang_rb[k] = rebound_angular_momentum()
        lag_dj[k] = lagrangian_radii(mass, pos, fractions)
        lag_rb[k] = lagrangian_radii(mass, xyz, fractions)
        steps[k] = sim.steps_taken - steps0

    out = dict(output_units or {})
    length_unit = u.Unit(out.get("length", units.length.unit))
    time_out = u.Unit(out.get("time", units.time.unit))
    velocity_unit = u.Unit(out.get("velocity", length_unit / time_out))
    energy_unit = u.Unit(out.get("energy", units.mass.unit * velocity_unit ** 2))

    def phys(values, kind, unit):
        return units.to_physical(values, kind).to_value(unit)

    def relative_vector(series):
        ref = np.linalg.norm(series[0])
        scale = ref if ref > 0.0 else 1.0
        return np.linalg.norm(series - series[0], axis=1) / scale

    e_scale_dj = abs(energy_dj[0]) if energy_dj[0] != 0.0 else 1.0
    e_scale_rb = abs(energy_rb[0]) if energy_rb[0] != 0.0 else 1.0
    dims_tb = ("time", "body")
    ds = xr.Dataset(
        {
            "position_difference": (dims_tb, phys(dpos, "length", length_unit),
                                    {"units": _unit_label(length_unit),
                                     "long_name": "distance between the diskjet and REBOUND positions"}),
            "velocity_difference": (dims_tb, phys(dvel, "velocity", velocity_unit),
                                    {"units": _unit_label(velocity_unit),
                                     "long_name": "magnitude of the diskjet - REBOUND velocity difference"}),
            "energy_diskjet": ("time", phys(energy_dj, "energy", energy_unit),
                               {"units": _unit_label(energy_unit), "long_name": "total energy (diskjet)"}),
            "energy_rebound": ("time", phys(energy_rb, "energy", energy_unit),
                               {"units": _unit_label(energy_unit), "long_name": "total energy (REBOUND)"}),
            "energy_error_diskjet": ("time", (energy_dj - energy_dj[0]) / e_scale_dj,
                                     {"units": "1", "long_name": "relative energy error (E - E0)/|E0|, diskjet"}),
            "energy_error_rebound": ("time", (energy_rb - energy_rb[0]) / e_scale_rb,
                                     {"units": "1", "long_name": "relative energy error (E - E0)/|E0|, REBOUND"}),
            "angular_momentum_error_diskjet": ("time", relative_vector(ang_dj),
                                               {"units": "1", "long_name": "|L - L0| / |L0|, diskjet"}),
            "angular_momentum_error_rebound": ("time", relative_vector(ang_rb),
                                               {"units": "1", "long_name": "|L - L0| / |L0|, REBOUND"}),
            "steps_diskjet": ("time", steps, {"units": "1", "long_name": "diskjet steps since the start"}),
            "lagrangian_radius_diskjet": (("time", "fraction"), phys(lag_dj, "length", length_unit),
                                          {"units": _unit_label(length_unit),
                                           "long_name": "Lagrangian radius about the centre of mass, diskjet"}),
            "lagrangian_radius_rebound": (("time", "fraction"), phys(lag_rb, "length", length_unit),
                                          {"units": _unit_label(length_unit),
                                           "long_name": "Lagrangian radius about the centre of mass, REBOUND"}),
        },
        coords={
            "time": ("time", phys(times, "time", time_out), {"units": _unit_label(time_out), "long_name": "time"}),
            "body": ("body", np.arange(n_bodies)),
            "body_id": ("body", ids, {"long_name": "diskjet particle id (-1-k: sink k)"}),
            "fraction": ("fraction", fractions, {"units": "1", "long_name": "enclosed mass fraction"}),
        },
        attrs={
            "title": "diskjet gravity against REBOUND",
            "rebound_version": rebound.__version__,
            "rebound_integrator": integrator,
            "softening": phys(info["softening"], "length", length_unit),
            "softening_units": _unit_label(length_unit),
            "G_code": float(units.G),
            "code_units": repr(units),
            "test_particles": int(info["test_particles"]),
            "notes": "; ".join(info["notes"]) if info["notes"] else "",
        },
    )
    return ds


def summary_table(ds, rows=10):
    """A short text table of a comparison Dataset (worst position difference, energy and L errors)."""
    length_unit = ds["position_difference"].attrs["units"]
    time_unit = ds["time"].attrs["units"]
    header = (f"{'time [' + time_unit + ']':>16} {'steps':>8} {'max |dx| [' + length_unit + ']':>20} "
              f"{'dE/E diskjet':>13} {'dE/E REBOUND':>13} {'dL/L diskjet':>13}")
    lines = [header, "-" * len(header)]
    n = ds.sizes["time"]
    picks = sorted(set(np.linspace(0, n - 1, min(rows, n)).round().astype(int)))
    for k in picks:
        lines.append(f"{float(ds['time'][k]):16.6g} {int(ds['steps_diskjet'][k]):8d} "
                     f"{float(ds['position_difference'][k].max()):20.6g} "
                     f"{float(ds['energy_error_diskjet'][k]):13.3e} {float(ds['energy_error_rebound'][k]):13.3e} "
                     f"{float(ds['angular_momentum_error_diskjet'][k]):13.3e}")
    return "\n".join(lines)


def orbital_period(semi_major_axis, total_mass, G):
    """Kepler period ``2 pi sqrt(a^3 / (G M))`` in code units."""
    return 2.0 * math.pi * math.sqrt(semi_major_axis ** 3 / (G * total_mass))

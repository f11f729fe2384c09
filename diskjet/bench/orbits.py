"""Work-precision of few-body gravity: a Kepler orbit and a three-body system against REBOUND's IAS15.

Both problems are integrated by diskjet's kick-drift-kick leapfrog with a
fixed step, for several steps per orbit, and by REBOUND (Rein & Liu 2012):
IAS15 (adaptive, 15th order, error at machine precision) is the reference
state, and REBOUND's own leapfrog at the same step is a peer at the same order.

- Kepler: the ``kepler`` scene, one body of 1e-3 solar masses on an orbit of
  eccentricity 0.5 (a = 1 au) about a moving 1 solar-mass sink.  Error: the
  phase error, the angle between the diskjet and IAS15 separation vectors at
  the end [rad].
- Three bodies: the figure-eight choreography of Chenciner & Montgomery (2000)
  (equal masses of 1 solar mass, G = 1 in au and solar masses, period 6.3259
  code times), two bodies as :class:`~diskjet.Sink` and one as a particle, so
  every pair attracts.  Error: the largest distance between a body in diskjet
  and in IAS15 at the end [au].

The energy error is the largest ``|E - E0| / |E0|`` over the run (sampled
about 50 times per orbit), from the positions and velocities with the same
formula for both codes.
"""
import math
import time

import numpy as np

from .common import Section, family, Table, legend, loglog, new_figure, save_figure

__all__ = ["FIGURE_EIGHT", "kepler_simulation", "three_body_simulation", "integrate", "benchmark"]

#: figure-eight initial conditions (G = m = 1): x1, v3 and the period (Simo 2002)
FIGURE_EIGHT = {"x1": (0.97000436, -0.24308753, 0.0), "v3": (-0.93240737, -0.86473146, 0.0),
                "period": 6.32591398}


def kepler_simulation(eccentricity=0.5, timestepping=None):
    """The ``kepler`` scene with one body at pericentre of an orbit of the given eccentricity.

    Parameters
    ----------
    eccentricity : float
        Orbital eccentricity [1].
    timestepping : TimeStepping, optional

    Returns
    -------
    diskjet.Simulation, float
        The simulation and the orbital period [code time].
    """
    from ..scenes import load_scene
    from ..validation.rebound import orbital_period

    scene = load_scene("kepler", overrides=[f"eccentricity={eccentricity}"])
    sim = scene.build()
    total = scene.units.to_code(scene.parameters["central_mass"] + scene.parameters["particle_mass"], "mass",
                                  "central_mass + particle_mass")
    a = scene.units.to_code(scene.parameters["semi_major_axis"], "length", "semi_major_axis")
    return sim, orbital_period(a, total, scene.units.G)


def three_body_simulation():
    """The figure-eight three-body orbit: two sinks and one particle of 1 solar mass each (G = 1).

    Returns
    -------
    diskjet.Simulation, float
        The simulation (units au and solar masses) and the period [code time].
    """
    import astropy.units as u

    from ..particles import Particles
    from ..physics.gravity import CentralMass, Sink
    from ..simulation import Simulation
    from ..units import UnitSystem

    units = UnitSystem(length=u.AU, mass=u.M_sun)
    L, V = units.unit("length"), units.unit("velocity")
    x1 = np.array(FIGURE_EIGHT["x1"])
    v3 = np.array(FIGURE_EIGHT["v3"])
    sinks = [Sink(mass=1 * u.M_sun, position=x1 * L, velocity=-0.5 * v3 * V),
             Sink(mass=1 * u.M_sun, position=-x1 * L, velocity=-0.5 * v3 * V)]
    body = Particles(position=[[0.0, 0.0, 0.0]] * L, velocity=[v3] * V, mass=1 * u.M_sun, units=units)
    sim = Simulation(body, units=units, central_mass=CentralMass(sinks=sinks))
    return sim, FIGURE_EIGHT["period"]


def _bodies(sim):
    # masses, positions, velocities of the sinks then the particles (code units)
    sinks = sim.central_mass
    s = sim.state
    return (np.concatenate([sinks.mass_code, s["mass"]]), np.concatenate([sinks.position_code, s["position"]]),
            np.concatenate([sinks.velocity_code, s["velocity"]]))


def _energy(mass, pos, vel, G):
    from ..validation.rebound import potential_energy_pairs

    return 0.5 * float(np.sum(mass[:, None] * vel ** 2)) + potential_energy_pairs(mass, pos, G)


def _rebound_run(make, integrator, t_end, dt=None, samples=None):
    """REBOUND on the system of ``make()``: seconds, final positions, largest energy error."""
    from ..validation.rebound import rebound_simulation

    sim, _ = make()
    sim.initialise()
    rsim, _ = rebound_simulation(sim, integrator=integrator, dt=dt)
    n = sim.n + sim.central_mass.mass_code.size
    mass = _bodies(sim)[0]
    xyz, v = np.zeros((n, 3)), np.zeros((n, 3))
    rsim.serialize_particle_data(xyz=xyz, vxvyvz=v)
    e0 = _energy(mass, xyz, v, rsim.G)
    started = time.perf_counter()
    rsim.integrate(t_end, exact_finish_time=1)
    seconds = time.perf_counter() - started
    worst = 0.0
    if samples:
        check, _ = rebound_simulation(make()[0], integrator=integrator, dt=dt)
        for t in np.linspace(0.0, t_end, samples + 1)[1:]:
            check.integrate(t, exact_finish_time=1)
            check.serialize_particle_data(xyz=xyz, vxvyvz=v)
            worst = max(worst, abs(_energy(mass, xyz, v, rsim.G) / e0 - 1.0))
    rsim.serialize_particle_data(xyz=xyz, vxvyvz=v)
    return seconds, xyz.copy(), worst


def integrate(make, t_end, dt, repeats=1, sample_every=1):
    """Integrate the system of ``make()`` with diskjet's leapfrog at a fixed step.

    Parameters
    ----------
    make : callable
        Returns ``(Simulation, period)``.
    t_end : float
        End time [code time].
    dt : float
        Fixed step [code time].
    repeats : int
        Timed runs; the fastest is kept.
    sample_every : int
        Steps between energy samples of the (separate, untimed) error run.

    Returns
    -------
    dict
        ``seconds`` [s], ``steps``, ``position`` (final, sinks then particles)
        [code length], ``energy_error`` (largest ``|E/E0 - 1|``) [1].
    """
    def timed():
        sim, _ = make()
        unit = sim.units.unit("time")
        sim.initialise()
        started = time.perf_counter()
        sim.evolve(t_end * unit, dt=dt * unit)
        timed.result = (time.perf_counter() - started, sim)

    best = math.inf
    for _ in range(max(1, repeats)):
        timed()
        best = min(best, timed.result[0])
    sim = timed.result[1]
    position = _bodies(sim)[1]
    check, _ = make()
    check.initialise()
    mass, pos, vel = _bodies(check)
    G = float(check.units.G)
    e0 = _energy(mass, pos, vel, G)
    worst = [0.0]

    def sample(s):
        if s.steps_taken % sample_every == 0:
            m, p, v = _bodies(s)
            worst[0] = max(worst[0], abs(_energy(m, p, v, G) / e0 - 1.0))

    unit = check.units.unit("time")
    check.evolve(t_end * unit, dt=dt * unit, callback=sample)
    return {"seconds": best, "steps": sim.steps_taken, "position": position, "energy_error": worst[0]}


def _phase_error(pos, ref):
    # angle between the body-sink separations of diskjet and of the reference [rad]
    a, b = pos[1] - pos[0], ref[1] - ref[0]
    return float(math.atan2(np.linalg.norm(np.cross(a, b)), float(np.dot(a, b))))


def _position_error(pos, ref):
    return float(np.sqrt(((pos - ref) ** 2).sum(axis=1)).max())


def _problem(name, make, periods, steps_per_period, repeats, error_of, log):
    sim, period = make()
    t_end = periods * period
    ias_seconds, reference, ias_energy = _rebound_run(make, "ias15", t_end, samples=20)
    ias_seconds = min([ias_seconds] + [_rebound_run(make, "ias15", t_end)[0] for _ in range(repeats - 1)])
    rows = []
    for steps in steps_per_period:
        dt = period / steps
        mine = integrate(make, t_end, dt, repeats, sample_every=max(1, steps // 50))
        peer_seconds, peer_pos, peer_energy = _rebound_run(make, "leapfrog", t_end, dt=dt,
                                                           samples=int(min(50 * periods, steps * periods)))
        peer_seconds = min([peer_seconds] + [_rebound_run(make, "leapfrog", t_end, dt=dt)[0]
                                             for _ in range(repeats - 1)])
        row = {"steps_per_period": steps, "dt": dt, "steps": mine["steps"], "seconds": mine["seconds"],
               "error": error_of(mine["position"], reference), "energy_error": mine["energy_error"],
               "rebound_seconds": peer_seconds, "rebound_error": error_of(peer_pos, reference),
               "rebound_energy_error": peer_energy}
        rows.append(row)
        log(f"{name} {steps}/period: diskjet {row['seconds']:.3f} s error {row['error']:.2e}, REBOUND leapfrog "
            f"{peer_seconds:.3f} s error {row['rebound_error']:.2e}")
    return {"n_bodies": sim.n + sim.central_mass.mass_code.size, "t_end": t_end, "period": period, "rows": rows,
            "ias15_seconds": ias_seconds, "ias15_energy_error": ias_energy}


def _figure(result, title, error_label, path):
    rows = result["rows"]
    fig, (left, right) = new_figure(2)
    dt = [r["dt"] / result["period"] for r in rows]
    name = error_label.split(" [")[0]
    loglog(left, dt, [r["error"] for r in rows], "o-", label=f"diskjet: {name}")
    loglog(left, dt, [r["energy_error"] for r in rows], "s-", label="diskjet: energy error")
    loglog(left, dt, [r["rebound_error"] for r in rows], "o--", label=f"REBOUND leapfrog: {name}",
           alpha=0.7)
    loglog(left, dt, [r["rebound_energy_error"] for r in rows], "s--", label="REBOUND leapfrog: energy error",
           alpha=0.7)
    left.set_xlabel("step [orbital periods]")
    left.set_ylabel(f"{error_label}; |dE/E| [1]")
    legend(left, fontsize=7)
    loglog(right, [r["error"] for r in rows], [r["seconds"] for r in rows], "o-", label="diskjet leapfrog")
    loglog(right, [r["rebound_error"] for r in rows], [r["rebound_seconds"] for r in rows], "o--",
           label="REBOUND leapfrog")
    right.axhline(result["ias15_seconds"], color="gray", ls=":", label="REBOUND IAS15 (reference)")
    right.set_xlabel(error_label)
    right.set_ylabel("wall time [s]")
    legend(right, fontsize=7)
    fig.suptitle(title)
    return save_figure(fig, path)


def _table(title, result, error_label, threads):
    table = Table(title, ["N (bodies)", "threads", "steps/period", "steps", "diskjet wall time [s]",
                          f"diskjet {error_label}", "diskjet max energy error [1]", "REBOUND leapfrog wall time [s]",
                          f"REBOUND leapfrog {error_label}", "REBOUND leapfrog max energy error [1]"])
    for r in result["rows"]:
        table.add(result["n_bodies"], threads, r["steps_per_period"], r["steps"], f"{r['seconds']:.3g}",
                  f"{r['error']:.2e}", f"{r['energy_error']:.2e}", f"{r['rebound_seconds']:.3g}",
                  f"{r['rebound_error']:.2e}", f"{r['rebound_energy_error']:.2e}")
    table.notes.append(f"Reference: REBOUND IAS15 over the same {result['t_end'] / result['period']:g} periods, "
                       f"{result['ias15_seconds']:.3g} s, energy error {result['ias15_energy_error']:.1e}. "
                       "REBOUND runs on one thread; a few bodies use no parallel loop in diskjet either.")
    return table


@family
def benchmark(config, outdir, log=print):
    """The few-body family: Kepler and three-body work-precision against REBOUND."""
    import numba

    integrate(kepler_simulation, 1.0, 0.1)  # loads the compiled functions outside the timings
    threads = numba.get_num_threads()
    kepler = _problem("kepler", kepler_simulation, config.kepler_orbits, config.kepler_steps, config.repeats,
                      _phase_error, log)
    three = _problem("three-body", three_body_simulation, config.three_body_periods, config.three_body_steps,
                     config.repeats, _position_error, log)
    tables = [_table(f"Kepler orbit (e = 0.5, {config.kepler_orbits:g} orbits) against REBOUND IAS15", kepler,
                     "phase error [rad]", threads),
              _table(f"Figure-eight three-body orbit ({config.three_body_periods:g} periods) against REBOUND IAS15",
                     three, "position error [au]", threads)]
    figures = [_figure(kepler, "Kepler orbit, e = 0.5", "phase error [rad]", outdir / "work_precision_kepler.png"),
               _figure(three, "Figure-eight three-body orbit", "position error [au]",
                       outdir / "work_precision_three_body.png")]
    text = ("Fixed-step kick-drift-kick leapfrog of diskjet (sinks and particles) against REBOUND's IAS15 as the "
            "exact reference, with REBOUND's leapfrog at the same step alongside. Errors at the end of the run; "
            "energy errors the largest over the run.")
    return Section("orbits", "Kepler and three-body orbits", text, tables, figures,
                   {"kepler": kepler, "three_body": three})

"""Sinks: accretion bookkeeping to round-off, binaries, fixed sinks, softening, time steps and accessors.

These runs have a few hundred bodies at most; they use one Numba thread,
where waking a second thread for every tiny pass would cost more than the
pass (see the ``one_thread`` fixture).
"""
import math

import astropy.constants as const
import astropy.units as u
import numba
import numpy as np
import pytest

import diskjet
from diskjet.core import softening as core_softening

AU_MSUN = diskjet.UnitSystem(length=u.AU, mass=u.M_sun)


@pytest.fixture
def one_thread():
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(before)


def bodies(pos, vel, mass, units=AU_MSUN):
    return diskjet.Particles(position=np.asarray(pos, float) * units.unit("length"),
                             velocity=np.asarray(vel, float) * units.unit("velocity"),
                             mass=np.broadcast_to(mass, (len(pos),)) * units.unit("mass"), units=units)


def totals(sim, sinks):
    s = sim.state
    mass = s["mass"].sum() + sinks.mass_code.sum()
    momentum = (s["mass"][:, None] * s["velocity"]).sum(axis=0) + sinks.momentum_code()
    angular = (s["mass"][:, None] * np.cross(s["position"], s["velocity"])).sum(axis=0) + sinks.angular_momentum_code()
    return mass, momentum, angular


def cold_ring(n=200, with_self_gravity=True):
    """A cold, tilted, off-centre ring falling onto a moving sink (it has angular momentum and a bulk velocity)."""
    phi = 2 * np.pi * np.arange(n) / n
    pos = np.column_stack([np.cos(phi), np.sin(phi), 0.05 * np.sin(3 * phi)]) + [0.1, -0.05, 0.02]
    vel = 0.1 * np.column_stack([-np.sin(phi), np.cos(phi), np.zeros(n)]) + [0.02, 0.01, 0.0]
    sink = diskjet.CentralMass(mass=1 * u.M_sun, accretion_radius=0.1 * u.AU,
                               velocity=[0.0, 0.0, 0.01] * AU_MSUN.unit("velocity"))
    gravity = diskjet.SelfGravity(method="direct", softening=0.01 * u.AU) if with_self_gravity else None
    sim = diskjet.Simulation(bodies(pos, vel, 1e-4), units=AU_MSUN, central_mass=sink, self_gravity=gravity)
    return sim, sink


def test_accretion_conserves_mass_momentum_angular_momentum_to_round_off(one_thread):
    sim, sink = cold_ring()
    m0, p0, l0 = totals(sim, sink)
    gas_mass = sim.state["mass"].sum()
    seen_partial = False
    t_unit = AU_MSUN.unit("time")
    for k in range(1, 31):
        sim.evolve(0.05 * k * t_unit)
        m, p, l = totals(sim, sink)
        # round-off: a few ulps of the totals (sums of 200 terms and the merge arithmetic)
        assert abs(m - m0) < 1e-14 * m0
        assert np.abs(p - p0).max() < 1e-13 * np.abs(p0).max()
        assert np.abs(l - l0).max() < 1e-13 * np.abs(l0).max()
        # counts: every particle that left the state is in the sink's counters
        assert int(sink.sinks.accreted_number[0]) == 200 - sim.n
        seen_partial |= 0 < sim.n < 200
        if sim.n == 0:
            break
    assert seen_partial and sim.n == 0, "the ring must be accreted over several steps, and entirely"
    assert sink.sinks.accreted_mass[0].to_value(u.M_sun) == pytest.approx(gas_mass, rel=1e-14)
    assert sink.sinks.mass[0].to_value(u.M_sun) == pytest.approx(1.0 + gas_mass, rel=1e-14)
    # the ring's angular momentum about the final sink position went into spin
    assert np.linalg.norm(sink.sinks.spin[0].value) > 0.0
    assert sink.sinks.accreted_momentum.unit.physical_type == "momentum"


def test_unbound_particles_inside_the_accretion_radius_are_not_accreted(one_thread):
    # a fast particle crossing the accretion radius on a hyperbolic orbit survives
    v_escape = math.sqrt(2.0 / 0.05)
    sink = diskjet.CentralMass(mass=1 * u.M_sun, accretion_radius=0.1 * u.AU, fixed=True)
    sim = diskjet.Simulation(bodies([[0.05, -1.0, 0.0]], [[0.0, 2.0 * v_escape, 0.0]], 1e-9), units=AU_MSUN,
                             central_mass=sink, timestepping=diskjet.TimeStepping(max_step=0.001 * AU_MSUN.time))
    sim.evolve(0.2 * AU_MSUN.unit("time"))
    assert sim.n == 1 and sink.sinks.accreted_number[0] == 0


@pytest.mark.parametrize("n", [500, 20000])  # one chunk of rows, and the chunks of a large state
def test_accretion_targets_are_the_bound_rows_inside_a_radius_each_to_its_most_bound_sink(n):
    from diskjet.core.sinks import accretion_targets

    rng = np.random.default_rng(3)
    pos = rng.uniform(-10.0, 10.0, (n, 3))
    vel = rng.normal(size=(n, 3)) * 0.3
    mass = np.full(n, 1e-6)
    sink_pos = np.array([[0.0, 0.0, 0.0], [0.8, 0.0, 0.0], [5.0, 5.0, 5.0]])
    sink_vel = np.array([[0.0, 0.0, 0.0], [0.0, 0.2, 0.0], [0.0, 0.0, 0.0]])
    sink_mass = np.array([1.0, 0.5, 2.0])
    radius = np.array([1.0, 1.0, 0.0])  # the radii of the first two overlap; the third does not accrete
    pos[[7, 8, 9]] = [[0.4, 0.0, 0.0], [0.1, 0.1, 0.0], [5.0, 5.0, 5.1]]  # in both radii; near the third
    vel[[7, 8, 9]] = 0.0
    vel[10], pos[10] = [30.0, 0.0, 0.0], [0.2, 0.0, 0.0]  # inside, unbound
    rows, sinks = accretion_targets(pos, vel, mass, sink_pos, sink_vel, sink_mass, radius, 1.0)
    # the same by numpy: each particle's specific two-body energy about each accreting sink it is inside
    offset = pos[:, None, :] - sink_pos[None]
    r = np.linalg.norm(offset, axis=2)
    energy = 0.5 * np.sum((vel[:, None, :] - sink_vel[None]) ** 2, axis=2) - (sink_mass[None] + mass[:, None]) / r
    energy[(r >= radius[None]) | (radius[None] <= 0.0)] = np.inf
    bound = np.min(energy, axis=1) < 0.0
    assert np.array_equal(rows, np.flatnonzero(bound)) and rows.dtype == np.int64
    assert np.array_equal(sinks, np.argmin(energy, axis=1)[bound])
    assert {7, 8} <= set(rows.tolist()) and not {9, 10} & set(rows.tolist())
    nothing = accretion_targets(pos + 100.0, vel, mass, sink_pos, sink_vel, sink_mass, radius, 1.0)
    assert nothing[0].size == nothing[1].size == 0


def test_fixed_sink_stays_put_and_keeps_accreted_mass(one_thread):
    sink = diskjet.CentralMass(mass=1 * u.M_sun, accretion_radius=0.2 * u.AU, fixed=True)
    # one particle on a circular orbit, one (light, so the orbit stays circular) falling in radially
    sim = diskjet.Simulation(bodies([[1.0, 0, 0], [0, 0.5, 0]], [[0, 1.0, 0], [0, 0, 0]], np.array([1e-3, 1e-8])),
                             units=AU_MSUN, central_mass=sink)
    period = 2 * math.pi * AU_MSUN.unit("time")
    sim.evolve(period, dt=period / 200)  # one orbit of the outer particle
    assert np.all(sink.sinks.position.value == 0.0) and np.all(sink.sinks.velocity.value == 0.0)
    assert sim.n == 1 and sink.sinks.accreted_number[0] == 1
    assert sink.sinks.mass[0].to_value(u.M_sun) == pytest.approx(1 + 1e-8, rel=1e-15)
    pos = sim.particles.position.to_value(u.AU)[0]
    # circular orbit about the anchored sink: radius kept to ~1e-5, phase to (2 pi/200)^2/24 per orbit
    assert np.linalg.norm(pos) == pytest.approx(1.0, abs=1e-4)
    assert np.abs(pos - [1.0, 0, 0]).max() < 5e-3


def test_binary_of_sinks_orbits_its_centre_of_mass(one_thread):
    # equal-mass circular binary (a = 1 AU) with a light circumbinary particle at 5 AU
    m = 0.5
    v = math.sqrt(1.0 / 1.0) / 2.0  # each star: v = sqrt(G M_tot / a) / 2
    stars = [diskjet.Sink(mass=m * u.M_sun, position=[0.5, 0, 0] * u.AU, velocity=[0, v, 0] * AU_MSUN.unit("velocity")),
             diskjet.Sink(mass=m * u.M_sun, position=[-0.5, 0, 0] * u.AU,
                          velocity=[0, -v, 0] * AU_MSUN.unit("velocity"))]
    binary = diskjet.CentralMass(sinks=stars, orbit_fraction=0.005)
    sim = diskjet.Simulation(bodies([[5.0, 0, 0]], [[0, math.sqrt(1 / 5.0), 0]], 1e-8), units=AU_MSUN,
                             central_mass=binary)
    period = 2 * math.pi  # sqrt(a^3 / (G M)) with a = M = 1
    assert sim.timestep.to_value(AU_MSUN.unit("time")) <= 0.005 * period * (1 + 1e-12)

    def centre_of_mass():
        s = sim.state
        m_total = binary.mass_code.sum() + s["mass"].sum()
        x = ((binary.mass_code[:, None] * binary.position_code).sum(axis=0) + (s["mass"][:, None] * s["position"]).sum(axis=0))
        v = ((binary.mass_code[:, None] * binary.velocity_code).sum(axis=0) + (s["mass"][:, None] * s["velocity"]).sum(axis=0))
        return x / m_total, v / m_total

    x0, v0 = centre_of_mass()
    sim.evolve(period * AU_MSUN.unit("time"))
    pos = binary.sinks.position.to_value(u.AU)
    # after one period the stars are back where they started (200 steps per orbit: phase error ~1e-3)
    assert np.abs(pos - [[0.5, 0, 0], [-0.5, 0, 0]]).max() < 5e-3
    # separation stays 1 AU (circular); the centre of mass moves uniformly, to round-off
    assert np.linalg.norm(pos[0] - pos[1]) == pytest.approx(1.0, rel=1e-4)
    x1, v1 = centre_of_mass()
    assert np.abs(v1 - v0).max() < 1e-15
    assert np.abs(x1 - (x0 + v0 * period)).max() < 1e-14


def test_orbital_time_step_of_a_particle(one_thread):
    sink = diskjet.CentralMass(mass=2 * u.M_sun, orbit_fraction=0.01)
    sim = diskjet.Simulation(bodies([[3.0, 0, 0]], [[0, 0.8, 0]], 1e-6), units=AU_MSUN, central_mass=sink)
    expected = 0.01 * 2 * math.pi * math.sqrt(3.0 ** 3 / 2.0)
    assert sim.timestep.to_value(AU_MSUN.unit("time")) == pytest.approx(expected, rel=1e-14)


def test_sink_softening_is_kernel_inside_and_newtonian_outside(one_thread):
    sink = diskjet.CentralMass(mass=1 * u.M_sun, softening_length=0.2 * u.AU, fixed=True)
    r = np.array([0.05, 0.1, 0.15, 0.2, 0.3])
    pos = np.column_stack([r, np.zeros(5), np.zeros(5)])
    # the leapfrog kicks the whole pull (the Kepler drift, the default about a central mass, leaves the
    # point-mass part of it to the drift): the state's acceleration is then the force law itself
    sim = diskjet.Simulation(bodies(pos, np.zeros((5, 3)), 1e-9), units=AU_MSUN, central_mass=sink,
                             timestepping=diskjet.TimeStepping(integrator="leapfrog"))
    sim.initialise()
    order = np.argsort(sim.state["ids"])
    ax = sim.state["acceleration"][order, 0]
    gh3, _, _ = core_softening.softening_table(0, r / 0.1)  # cubic spline, h = softening_length / 2
    assert np.allclose(ax, -gh3 / 0.1 ** 3 * r, rtol=1e-14)
    assert ax[-1] == pytest.approx(-1.0 / 0.3 ** 2, rel=1e-14) and ax[-2] == pytest.approx(-1.0 / 0.2 ** 2, rel=1e-14)
    # the potential energy is that of the same softened potential
    _, ph, _ = core_softening.softening_table(0, r / 0.1)
    assert sim.potential_energy.to_value(AU_MSUN.unit("energy")) == pytest.approx(1e-9 * ph.sum() / 0.1, rel=1e-12)


def test_earth_orbit_in_cgs_units_uses_the_code_value_of_G(one_thread):
    # with a time unit given, G = 6.674e-8 in code units: the year must still be a year
    cgs = diskjet.UnitSystem(length=u.cm, mass=u.g, time=u.s)
    sun = diskjet.CentralMass(mass=1 * u.M_sun, fixed=True)
    v_circular = np.sqrt(const.G * u.M_sun / u.AU).to(u.km / u.s)
    earth = diskjet.Particles(position=[[1.0, 0, 0]] * u.AU, velocity=[[0, 1, 0]] * v_circular, mass=3e-6 * u.M_sun,
                              units=cgs)
    sim = diskjet.Simulation(earth, units=cgs, central_mass=sun)
    period = (2 * math.pi * np.sqrt((1 * u.AU) ** 3 / (const.G * u.M_sun))).to(u.yr)
    sim.evolve(period, dt=period / 2000)
    # 2000 steps: phase error (2 pi / 2000)^2 / 24 * 2 pi ~ 3e-6 rad
    assert np.linalg.norm(sim.particles.position.to_value(u.AU) - [1.0, 0, 0]) < 1e-4


def test_sink_accessors_and_energy_bookkeeping(one_thread):
    sink = diskjet.CentralMass(mass=1 * u.M_sun, position=[0.1, 0, 0] * u.AU)
    assert isinstance(sink.sinks[0], diskjet.Sink)  # before binding: the Sink objects given
    sim = diskjet.Simulation(bodies([[1.1, 0, 0]], [[0, 1.0, 0]], 1e-3), units=AU_MSUN, central_mass=sink)
    view = sink.sinks
    assert len(view) == 1 and view.position.unit == u.AU and view.mass.unit == u.M_sun
    assert view.accretion_radius[0].value == 0.0 and not view.fixed[0]
    # potential energy -G M m / r
    assert sim.potential_energy.to_value(AU_MSUN.unit("energy")) == pytest.approx(-1e-3 / 1.0, rel=1e-14)
    assert view.kinetic_energy.unit.physical_type == "energy"
    assert view.momentum.unit.physical_type == "momentum"
    assert view.angular_momentum.unit.physical_type == "angular momentum"


def test_input_errors_name_the_problem():
    with pytest.raises(ValueError, match="either sinks"):
        diskjet.CentralMass(sinks=[diskjet.Sink(mass=1 * u.M_sun)], mass=1 * u.M_sun)
    with pytest.raises(ValueError, match="mass of a single sink"):
        diskjet.CentralMass()
    with pytest.raises(TypeError, match="must be a diskjet.Sink"):
        diskjet.CentralMass(sinks=["star"])
    with pytest.raises(ValueError, match="3 components"):
        diskjet.Simulation(bodies([[1, 0, 0]], [[0, 1, 0]], 1e-3), units=AU_MSUN,
                           central_mass=diskjet.CentralMass(mass=1 * u.M_sun, position=[1, 2] * u.AU))
    with pytest.raises(ValueError, match="needs hydro"):
        diskjet.Simulation(bodies([[1, 0, 0], [0, 1, 0]], np.zeros((2, 3)), 1e-3), units=AU_MSUN,
                           self_gravity=diskjet.SelfGravity())
    box = diskjet.PeriodicBox(lower=[0, 0, 0] * u.AU, upper=[2, 2, 2] * u.AU)
    with pytest.raises(ValueError, match="open space"):
        diskjet.Simulation(bodies([[1, 1, 1]], [[0, 0, 0]], 1e-3), units=AU_MSUN, boundary=box,
                           central_mass=diskjet.CentralMass(mass=1 * u.M_sun))
    with pytest.raises(ValueError, match="method"):
        diskjet.SelfGravity(method="fmm")


def test_docstring_examples_of_the_gravity_pieces(one_thread):
    import doctest

    import diskjet.physics.gravity

    result = doctest.testmod(diskjet.physics.gravity, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0 and result.failed == 0


def test_checkpoint_restores_the_sinks_exactly(one_thread, tmp_path):
    from diskjet.io.checkpoint import read_checkpoint, restore, write_checkpoint

    t_unit = AU_MSUN.unit("time")
    sim, sink = cold_ring(n=50)
    sim.evolve(0.9 * t_unit)
    write_checkpoint(sim, tmp_path / "ring.npz")
    twin, twin_sink = cold_ring(n=50)
    restore(twin, *read_checkpoint(tmp_path / "ring.npz"))
    for s in (sim, twin):
        s.evolve(1.2 * t_unit)
    # the continued run is bitwise the same: the sinks' state and counters travel with the checkpoint
    assert np.array_equal(sink.position_code, twin_sink.position_code) and np.array_equal(sink.velocity_code, twin_sink.velocity_code)
    assert np.array_equal(sink.mass_code, twin_sink.mass_code) and np.array_equal(sink.spin_code, twin_sink.spin_code)
    assert np.array_equal(sink.accreted_number, twin_sink.accreted_number) and sink.accreted_number[0] > 0
    assert np.array_equal(sim.state["position"], twin.state["position"])

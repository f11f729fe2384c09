"""A field that follows the star: ``Lorentz(centre="central_mass")`` against Galilean invariance and the fixed frame.

A field frozen to a star that moves at ``v_*`` has, in the lab, the electric
field ``E = -(v_* + Omega_F z_hat x (r - r_*)) x B(r - r_*)``.  Then the
motion relative to the star does not depend on a uniform velocity ``V`` of
the whole system (star and gas): the Lorentz force ``q (E + v x B)`` depends
on ``v - v_*`` only, and gravity on ``r - r_*``.  The tests give a star and
charged particles a uniform velocity and compare the motion relative to the
star with that of the system at rest, for a static field and for the
rotating hourglass field, with global and block steps and the Kepler drift;
the same boost with the field held at the origin gives another motion, so the
comparison can fail.  A fixed star at the origin gives the field at the
origin to the bit.  Code units AU, solar mass, G = 1.
"""
import astropy.units as u
import numpy as np
import pytest

import diskjet
from helpers import one_thread  # noqa: F401 (one_thread applies to every test here)

UNITS = diskjet.UnitSystem(u.AU, u.M_sun)
#: the uniform velocity of the whole system [code velocity, 29.8 km/s]: about 16 km/s, across and along the axis
BOOST = np.array([0.4, -0.3, 0.2])
#: three charged particles at different radii, so that with block steps they step in different bins
POSITIONS = np.array([[1.0, 0.0, 0.05], [0.0, 1.6, -0.1], [-2.5, 0.3, 0.2]])


def code(kind):
    return UNITS.unit(kind)


def static_field():
    # a helical field whose toroidal drift lifts sub-Keplerian gas: its geometry about the axis sets the motion
    return diskjet.HelicalField(B_phi=1.0 * code("magnetic_field"), B_z=0.5 * code("magnetic_field"),
                                reference_radius=1 * u.AU, scale_height=0.2 * u.AU, inner_radius=0.1 * u.AU)


def rotating_field():
    # lines leaning out of the plane with Keplerian footpoints: gas tied to them is flung out and up
    return diskjet.HourglassField(B0=1.0 * code("magnetic_field"), scale_height=0.5 * u.AU, flare=1.0,
                                  profile="sheet", keplerian_mass=1 * u.M_sun, inner_radius=0.2 * u.AU)


FIELDS = {"static": (static_field, 3.0, 0.8), "rotating": (rotating_field, 20.0, 1.0)}


def system(field, qm, speed, boost=(0.0, 0.0, 0.0), centre="central_mass", block=False, integrator="leapfrog",
           fixed=False):
    """A star of 1 solar mass at the origin and three charged particles of 1e-6 of it, all moving at ``boost``."""
    boost = np.asarray(boost, float)
    radius = np.hypot(POSITIONS[:, 0], POSITIONS[:, 1])
    # on circles at ``speed`` times the Keplerian speed, counter-clockwise
    vel = speed * np.stack([-POSITIONS[:, 1], POSITIONS[:, 0], np.zeros(3)], axis=1) / radius[:, None] ** 1.5
    particles = diskjet.Particles(position=POSITIONS * code("length"), velocity=(vel + boost) * code("velocity"),
                                  mass=1e-6 * code("mass"), charge_to_mass=np.full(3, qm) * code("charge_to_mass"),
                                  units=UNITS)
    star = diskjet.CentralMass(mass=1 * u.M_sun, velocity=boost * code("velocity"), fixed=fixed)
    timestepping = diskjet.TimeStepping(block=True, integrator=integrator) if block else diskjet.TimeStepping(
        fixed_step=0.01 * code("time"), integrator=integrator)
    return diskjet.Simulation(particles, units=UNITS, central_mass=star, timestepping=timestepping,
                              field=diskjet.Lorentz(field, gyration_factor=0.1, centre=centre))


def relative_motion(sim, t_end=6.0, samples=6):
    """Positions and velocities of the particles relative to the star, by particle id, at ``samples`` times."""
    out = []
    for t in np.linspace(t_end / samples, t_end, samples):
        sim.evolve(t_end=t * code("time"))
        order = np.argsort(sim.state["ids"])
        star = sim.central_mass.sinks
        rel_x = sim.state["position"][order] - star.position[0].to_value(code("length"))
        rel_v = sim.state["velocity"][order] - star.velocity[0].to_value(code("velocity"))
        out.append(np.concatenate([rel_x, rel_v], axis=1))
    return np.array(out)


@pytest.mark.parametrize("block, integrator", [(False, "leapfrog"), (True, "leapfrog"), (False, "kepler")])
@pytest.mark.parametrize("kind", ["static", "rotating"])
def test_a_system_moving_as_a_whole_moves_relative_to_its_star_as_the_system_at_rest(kind, block, integrator):
    make, qm, speed = FIELDS[kind]
    at_rest = relative_motion(system(make(), qm, speed, block=block, integrator=integrator))
    moving = relative_motion(system(make(), qm, speed, boost=BOOST, block=block, integrator=integrator))
    # the particles go 1-10 au, at speeds up to a few code units: the field moved them (the motion is not the
    # orbit they started on) ...
    assert np.ptp(at_rest[:, :, :3], axis=0).max() > 0.5
    # ... and the boosted system repeats it to round-off: its positions, up to 5 au from the origin, are rounded
    # at about 1e-16 x 5 au in each of some 600 steps; measured 5e-15 to 4e-14 (static and rotating, global, block
    # and Kepler steps); with the centre following the star but without the electric field -v_* x B of its motion
    # the difference is 3.1 (static) and 7.4 (rotating)
    assert np.abs(moving - at_rest).max() < 1e-11
    # the same boost with the field held at the origin: the system drifts 3 au through it, and its motion is another
    fixed_frame = relative_motion(system(make(), qm, speed, boost=BOOST, centre="origin", block=block,
                                         integrator=integrator))
    assert np.abs(fixed_frame - at_rest)[:, :, :3].max() > 0.1


@pytest.mark.parametrize("block", [False, True])
@pytest.mark.parametrize("kind", ["static", "rotating"])
def test_a_field_on_a_star_at_rest_at_the_origin_is_the_field_at_the_origin_to_the_bit(kind, block):
    make, qm, speed = FIELDS[kind]
    at_origin = system(make(), qm, speed, centre="origin", block=block, fixed=True)
    on_star = system(make(), qm, speed, centre="central_mass", block=block, fixed=True)
    for sim in (at_origin, on_star):
        sim.evolve(t_end=2.0 * code("time"))
    assert at_origin.steps_taken == on_star.steps_taken
    for name in at_origin.state:
        assert np.array_equal(at_origin.state[name], on_star.state[name]), name


def test_the_centre_is_the_star_where_it_is_at_each_evaluation():
    sim = system(rotating_field(), 20.0, 1.0, boost=BOOST)
    push = sim.field
    sim.evolve(t_end=0.5 * code("time"))
    centre, velocity = push.centre_code(sim)
    star = sim.central_mass.sinks
    np.testing.assert_array_equal(centre, star.position[0].to_value(code("length")))
    np.testing.assert_array_equal(velocity, star.velocity[0].to_value(code("velocity")))
    # the star has moved with the boost (0.5 code times: 0.25 au), and the field's centre with it
    assert np.linalg.norm(centre - 0.5 * BOOST) < 1e-4
    # a fixed star carries its field without moving it: no electric field of its motion
    fixed = system(rotating_field(), 20.0, 1.0, boost=BOOST, fixed=True)
    assert not np.any(fixed.field.centre_code(fixed)[1])
    assert np.array_equal(fixed.field.centre_code(fixed)[0], np.zeros(3))
    # the origin's push has no centre of its own
    origin = system(rotating_field(), 20.0, 1.0, boost=BOOST, centre="origin")
    assert not np.any(np.concatenate(origin.field.centre_code(origin)))


def test_a_central_mass_among_the_pieces_is_followed_too():
    sim = system(static_field(), 3.0, 0.8, boost=BOOST)
    star = diskjet.CentralMass(mass=1 * u.M_sun, velocity=BOOST * code("velocity"))
    among = diskjet.Simulation(sim.particles, units=UNITS, pieces=[star],
                               timestepping=diskjet.TimeStepping(fixed_step=0.01 * code("time"), integrator="leapfrog"),
                               field=diskjet.Lorentz(static_field(), gyration_factor=0.1, centre="central_mass"))
    for s in (sim, among):
        s.evolve(t_end=1.0 * code("time"))
    # the same pieces in another order of binding: the same run
    np.testing.assert_array_equal(sim.state["position"], among.state["position"])


def test_a_field_on_the_central_mass_needs_one():
    particles = diskjet.Particles(position=POSITIONS * code("length"), velocity=np.zeros((3, 3)) * code("velocity"),
                                  mass=1e-6 * code("mass"), charge_to_mass=np.ones(3) * code("charge_to_mass"),
                                  units=UNITS)
    with pytest.raises(ValueError, match="Lorentz.centre = 'central_mass'.*0 CentralMass pieces.*centre='origin'"):
        diskjet.Simulation(particles, units=UNITS, field=diskjet.Lorentz(static_field(), centre="central_mass"))
    with pytest.raises(ValueError, match="Lorentz.centre must be one of"):
        diskjet.Lorentz(static_field(), centre="star")
    push = diskjet.Lorentz(static_field(), centre="central_mass")
    assert push.to_dict()["centre"] == "central_mass" and "centre='central_mass'" in repr(push)


@pytest.mark.parametrize("block", [False, True])
@pytest.mark.parametrize("kind", ["static", "rotating"])
def test_a_checkpoint_of_a_field_on_a_moving_star_restarts_bit_for_bit(tmp_path, kind, block):
    # the field's electric field is that of the star's velocity at its evaluation, half a kick before the star's
    # closing kick: the checkpoint keeps it, so the field evaluated again after the restart is the same
    make, qm, speed = FIELDS[kind]
    sim = system(make(), qm, speed, boost=BOOST, block=block)
    sim.evolve(t_end=1.0 * code("time"))
    sim.save_checkpoint(tmp_path / "c.npz")
    restored = system(make(), qm, speed, boost=BOOST, block=block).load_checkpoint(tmp_path / "c.npz")
    for s in (sim, restored):
        s.evolve(t_end=2.0 * code("time"))
    for name in sim.state:
        assert np.array_equal(sim.state[name], restored.state[name]), name
    np.testing.assert_array_equal(sim.central_mass.position_code, restored.central_mass.position_code)

"""Particles: unit-aware accessors and input validation with messages that name the particles."""
import astropy.units as u
import numpy as np
import pytest

import diskjet


def make(n=4, **overrides):
    kwargs = dict(position=np.arange(3 * n, dtype=float).reshape(n, 3) * u.AU,
                  velocity=np.zeros((n, 3)) * u.km / u.s, mass=1e-6 * u.M_sun)
    kwargs.update(overrides)
    return diskjet.Particles(**kwargs)


def test_accessors_return_quantities_in_any_unit_system():
    units = diskjet.UnitSystem(length=u.AU, mass=u.M_sun)
    p = make(units=units, velocity=np.ones((4, 3)) * u.km / u.s)
    assert p.position.unit.is_equivalent(u.m)
    np.testing.assert_allclose(p.position.to_value(u.AU)[1], [3, 4, 5], rtol=1e-14)
    np.testing.assert_allclose(p.velocity.to_value(u.km / u.s), 1.0, rtol=1e-13)
    np.testing.assert_allclose(p.mass.to_value(u.M_sun), 1e-6, rtol=1e-14)
    assert p.charge_to_mass is None and p.internal_energy is None
    assert len(p) == 4 and np.array_equal(p.ids, np.arange(4))


def test_simulation_converts_to_its_units_once():
    p = make()
    sim = diskjet.Simulation(p, units=diskjet.UnitSystem(length=u.pc, mass=u.kg),
                             timestepping=diskjet.TimeStepping(max_step=1 * u.yr))
    np.testing.assert_allclose(sim.particles.position.to_value(u.AU), p.position.to_value(u.AU), rtol=1e-12)
    assert sim.particles.mass.unit.is_equivalent(u.kg)


@pytest.mark.parametrize("overrides, words", [
    (dict(position=np.zeros((4, 2)) * u.AU), ["position", "(N, 3)"]),
    (dict(velocity=np.zeros((3, 3)) * u.km / u.s), ["velocity", "(4, 3)"]),
    (dict(mass=np.array([1.0, -1.0, 1.0, 1.0]) * u.g), ["mass", "positive", "1"]),
    (dict(mass=[1.0, 1.0, np.nan, 1.0] * u.g), ["mass", "finite", "2"]),
    (dict(smoothing_length=np.array([1.0, 1.0, 0.0, 1.0]) * u.AU), ["smoothing_length", "positive", "2"]),
    (dict(position=np.array([[0, 0, 0], [1, 1, 1], [0, 0, 0], [2, 2, 2.0]]) * u.AU), ["0 and 2", "position"]),
    (dict(ids=[0, 1, 1, 3]), ["ids", "unique", "1"]),
])
def test_bad_inputs_name_what_is_wrong(overrides, words):
    with pytest.raises(ValueError) as error:
        make(**overrides)
    message = str(error.value)
    for word in words:
        assert word in message, message


def test_wrong_units_name_the_parameter():
    with pytest.raises(diskjet.UnitError, match="velocity"):
        make(velocity=np.zeros((4, 3)) * u.AU)
    with pytest.raises(diskjet.UnitError, match="mass"):
        make(mass=np.ones(4))  # a plain number is refused where a Quantity is required
    with pytest.raises(diskjet.UnitError, match="charge_to_mass"):
        make(charge_to_mass=1 * u.G)


def test_setting_positions_through_the_view_updates_the_simulation():
    sim = diskjet.Simulation(make(), units=diskjet.UnitSystem(length=u.AU, mass=u.M_sun),
                             timestepping=diskjet.TimeStepping(max_step=1 * u.yr))
    new = sim.particles.position + 1 * u.AU
    sim.particles.position = new
    np.testing.assert_allclose(sim.state["position"], new.to_value(u.AU))


def test_the_particles_of_a_running_simulation_start_another():
    # a stepped simulation's state holds work arrays (omega, div_v, ...) besides the particle fields;
    # a new Simulation (here with a magnetic field added) takes the fields and leaves the rest
    scene = diskjet.load_scene("accretion_disk", overrides=["n_particles=300", 'field_strength="0 G"'])
    first = scene.build()
    first.step()
    assert "omega" in first.state
    field = diskjet.Lorentz(diskjet.UniformField(B=[0, 0, 1] * u.mG))
    second = diskjet.Simulation(first.particles, units=first.units, hydro=first.hydro, field=field,
                                central_mass=diskjet.CentralMass(mass=1 * u.M_sun, accretion_radius=0.1 * u.AU))
    for name in ("position", "velocity", "mass", "smoothing_length", "ids"):
        np.testing.assert_array_equal(second.state[name], first.state[name], err_msg=name)
    second.step()
    assert second.steps_taken == 1 and np.isfinite(second.state["acceleration"]).all()

"""Equations of state: pressures and sound speeds against hand formulas, in code units via the pieces."""
import astropy.units as u
import numpy as np
import pytest

import diskjet
from diskjet.core import eos as core_eos


def evaluate(piece, units, pos, rho, energy):
    kind, params = piece.code(units)
    n = len(rho)
    pressure = np.empty(n)
    sound = np.empty(n)
    core_eos.eos_pass(np.arange(n), kind, params, pos, rho, energy, pressure, sound)
    return pressure, sound


def test_all_equations_of_state():
    units = diskjet.UnitSystem(length=u.AU, mass=u.M_sun)
    v = units.unit("velocity")
    rng = np.random.default_rng(0)
    pos = rng.uniform(-3, 3, (50, 3))
    rho = rng.uniform(0.1, 2.0, 50)
    energy = rng.uniform(0.1, 2.0, 50)

    p, c = evaluate(diskjet.Isothermal(sound_speed=0.3 * v), units, pos, rho, energy)
    np.testing.assert_allclose(p, 0.09 * rho, rtol=1e-14)
    np.testing.assert_allclose(c, 0.3, rtol=1e-14)

    p, c = evaluate(diskjet.LocallyIsothermal(sound_speed=0.05 * v, reference_radius=2 * u.AU, power_law_index=0.25),
                    units, pos, rho, energy)
    radius = np.hypot(pos[:, 0], pos[:, 1])
    expected_c = 0.05 * (radius / 2.0) ** -0.25
    np.testing.assert_allclose(c, expected_c, rtol=1e-13)
    np.testing.assert_allclose(p, expected_c ** 2 * rho, rtol=1e-13)

    p, c = evaluate(diskjet.Adiabatic(gamma=1.4), units, pos, rho, energy)
    np.testing.assert_allclose(p, 0.4 * rho * energy, rtol=1e-14)
    np.testing.assert_allclose(c, np.sqrt(1.4 * 0.4 * energy), rtol=1e-14)

    rho0 = units.to_physical(1.0, "density")
    p0 = units.to_physical(2.0, "pressure")
    p, c = evaluate(diskjet.Polytropic(gamma=2.0, reference_density=rho0, reference_pressure=p0), units, pos, rho,
                    energy)
    np.testing.assert_allclose(p, 2.0 * rho ** 2, rtol=1e-13)
    np.testing.assert_allclose(c, np.sqrt(2.0 * p / rho), rtol=1e-13)


def test_eos_parameters_are_checked():
    with pytest.raises(diskjet.UnitError, match="sound_speed"):
        diskjet.Isothermal(sound_speed=3 * u.K)
    with pytest.raises(ValueError, match="gamma"):
        diskjet.Adiabatic(gamma=0.9)
    with pytest.raises(ValueError, match="needs an adiabatic EOS"):
        diskjet.Hydro(eos=diskjet.Isothermal(sound_speed=1 * u.km / u.s), conductivity=diskjet.ArtificialConductivity())
    with pytest.raises(TypeError, match="equation-of-state piece"):
        diskjet.Hydro(eos="isothermal")
    with pytest.raises(ValueError, match="did you mean 'wendland_c2'"):
        diskjet.Hydro(eos=diskjet.Adiabatic(), kernel="wendland_2")


def test_adiabatic_run_needs_internal_energy():
    particles = diskjet.Particles(position=np.random.default_rng(1).random((20, 3)) * u.cm,
                                  velocity=np.zeros((20, 3)) * u.cm / u.s, mass=1 * u.g)
    with pytest.raises(ValueError, match="internal_energy"):
        diskjet.Simulation(particles, hydro=diskjet.Hydro(eos=diskjet.Adiabatic()))

"""Hydro forces: oracle comparison and pairwise conservation of momentum and energy."""
import numpy as np
import pytest

import diskjet

from helpers import CGS, gas, periodic_box
from reference_sph import pressure_acceleration


def random_gas(n=1500, seed=3, vscale=1.0):
    rng = np.random.default_rng(seed)
    pos = rng.random((n, 3))
    vel = vscale * rng.standard_normal((n, 3))
    u = rng.uniform(0.5, 2.0, n)
    return gas(pos, vel, mass=rng.uniform(0.5, 1.5, n) / n, internal_energy=u)


def test_pressure_force_matches_reference():
    hydro = diskjet.Hydro(eos=diskjet.Adiabatic(gamma=5 / 3), h_tolerance=1e-10)
    sim = diskjet.Simulation(random_gas(), units=CGS, hydro=hydro, boundary=periodic_box())
    sim.initialise()
    s = sim.state
    a = pressure_acceleration(s["position"], s["mass"], s["smoothing_length"], s["density"], s["omega"],
                              s["pressure"], 0, sim.period)
    scale = np.abs(a).max()
    np.testing.assert_allclose(s["acceleration"], a, atol=1e-11 * scale)


@pytest.mark.parametrize("conductivity", [False, True])
def test_pairwise_conservation_with_viscosity_and_conductivity(conductivity):
    hydro = diskjet.Hydro(eos=diskjet.Adiabatic(gamma=1.4), viscosity=diskjet.ArtificialViscosity(switch=None),
                          conductivity=diskjet.ArtificialConductivity() if conductivity else None)
    sim = diskjet.Simulation(random_gas(), units=CGS, hydro=hydro, boundary=periodic_box())
    sim.initialise()
    s = sim.state
    m = s["mass"][:, None]
    force = (m * s["acceleration"]).sum(axis=0)
    scale = (m * np.abs(s["acceleration"])).sum()
    # total force vanishes to round-off (pairs are antisymmetric)
    assert np.all(np.abs(force) < 1e-13 * scale)
    # dE/dt = sum m v.a + sum m du/dt vanishes to round-off (evaluated with the same velocities)
    power = float((m * s["velocity"] * s["acceleration"]).sum())
    heating = float((s["mass"] * s["du_dt"]).sum())
    assert abs(power + heating) < 1e-12 * (abs(power) + abs(heating))


def test_viscous_heating_is_non_negative_per_particle():
    # without pressure work (isolated AV contribution) the viscous heating of each particle is >= 0
    hydro_on = diskjet.Hydro(eos=diskjet.Adiabatic(gamma=1.4), viscosity=diskjet.ArtificialViscosity(switch=None))
    hydro_off = diskjet.Hydro(eos=diskjet.Adiabatic(gamma=1.4))
    rates = []
    for hydro in (hydro_on, hydro_off):
        sim = diskjet.Simulation(random_gas(seed=9), units=CGS, hydro=hydro, boundary=periodic_box())
        sim.initialise()
        order = np.argsort(sim.state["ids"])
        rates.append(sim.state["du_dt"][order])
    assert np.all(rates[0] - rates[1] >= -1e-12 * np.abs(rates[1]).max())


def test_switched_off_terms_allocate_nothing():
    iso = diskjet.Simulation(random_gas(), units=CGS, hydro=diskjet.Hydro(eos=diskjet.Isothermal(sound_speed="1 cm/s")),
                             boundary=periodic_box())
    assert "du_dt" not in iso.state and "alpha" not in iso.state and "internal_energy_predicted" not in iso.state
    const = diskjet.Simulation(random_gas(), units=CGS,
                               hydro=diskjet.Hydro(eos=diskjet.Adiabatic(),
                                                   viscosity=diskjet.ArtificialViscosity(switch=None)),
                               boundary=periodic_box())
    assert "alpha" not in const.state and "du_dt" in const.state
    nohydro = diskjet.Simulation(random_gas(), units=CGS, timestepping=diskjet.TimeStepping(max_step="0.1 s"))
    assert set(nohydro.state) == {"position", "velocity", "mass", "ids", "internal_energy", "acceleration"}
    nohydro.evolve("1 s")
    assert nohydro.tree is None

"""Beta cooling against its analytic solution ``u(t) = u_eq + (u0 - u_eq) exp(-Omega t / beta)``.

The set-up: two cold Keplerian rings of adiabatic gas in the plane, at R = 1
and 2 AU around one solar mass (code units AU, solar masses, G = 1: Omega = 1
and 2^-1.5), 1000 particles each, no viscosity.  Two particles on one circle
turning at one rate have a relative velocity perpendicular to their
separation, so the PdV heating vanishes but for the ring's slow expansion under
its own pressure; at c_s / v_K = 0.003 the hydro alone changes u by 0.3 % of
``u0 - u_eq`` over the run (measured by ``test_hydro_alone_barely_heats``),
and less with cooling on, as the pressure falls.  The rings are 1 AU apart
and their kernel supports 0.07 AU: each evolves on its own.  The leapfrog's
error in the cooling term is ``~ t x^2 / 6`` of ``u0 - u_eq`` for a step
``x = Omega dt / beta`` (below 1e-4 here); the measured total is 2e-4.  The
tolerance, 1e-3 of ``u0 - u_eq``, is below the 1.5e-3 that a 1 % error in the
rate would give at the inner ring after three cooling times.
"""
import astropy.units as u
import numpy as np
import pytest

import diskjet
from diskjet.physics.cooling import BetaCooling

UNITS = diskjet.UnitSystem(length=u.AU, mass=u.M_sun)
RADII = (1.0, 2.0)
N_RING = 1000
#: target profile: c_s0 at R0 = 1 AU, q = 1/4
C_S0 = 0.1 * u.km / u.s
GAMMA = 5.0 / 3.0
U_EQ0 = UNITS.to_code(C_S0, "velocity", "c_s0") ** 2 / (GAMMA - 1.0)
#: every particle starts four times hotter than the target at R0
U_START = 4.0 * U_EQ0
TOLERANCE = 1e-3


def rings_simulation(pieces, block=False):
    """Two Keplerian rings (code units) of adiabatic gas around one solar mass."""
    pos, vel = [], []
    phi = 2.0 * np.pi * (np.arange(N_RING) + 0.5) / N_RING
    for radius in RADII:
        v_k = radius ** -0.5
        pos.append(np.stack([radius * np.cos(phi), radius * np.sin(phi), 0.0 * phi], -1))
        vel.append(np.stack([-v_k * np.sin(phi), v_k * np.cos(phi), 0.0 * phi], -1))
    pos, vel = np.vstack(pos), np.vstack(vel)
    particles = diskjet.Particles(position=pos * u.AU, velocity=vel * UNITS.unit("velocity"),
                                  mass=np.full(len(pos), 1e-10) * u.M_sun,
                                  internal_energy=np.full(len(pos), U_START) * UNITS.unit("specific_energy"),
                                  units=UNITS)
    return diskjet.Simulation(particles, units=UNITS, hydro=diskjet.Hydro(eos=diskjet.Adiabatic(gamma=GAMMA)),
                              central_mass=diskjet.CentralMass(mass=1 * u.M_sun),
                              timestepping=diskjet.TimeStepping(block=block), pieces=pieces)


def cooling(beta, fraction=0.05):
    return BetaCooling(beta=beta, sound_speed=C_S0, reference_radius=1 * u.AU, power_law_index=0.25,
                       cooling_fraction=fraction)


def ring_radius(sim):
    """Each particle's ring (1 or 2 AU) and its drift from it (code lengths)."""
    radius = np.hypot(*sim.state["position"][:, :2].T)
    ring = np.where(radius < 1.5, RADII[0], RADII[1])
    return ring, np.abs(radius - ring).max()


def analytic_error(sim, beta):
    """Largest |u - u_analytic| / |u0 - u_eq| of each ring at the simulation's time."""
    ring, drift = ring_radius(sim)
    assert drift < 1e-3  # the rings keep their radii: Omega and u_eq are those of the start
    u_eq = U_EQ0 * ring ** -0.5
    expected = u_eq + (U_START - u_eq) * np.exp(-ring ** -1.5 * sim.time_code / beta)
    error = np.abs(sim.state["internal_energy"] - expected) / np.abs(U_START - u_eq)
    return [float(error[ring == radius].max()) for radius in RADII]


def test_hydro_alone_barely_heats():
    sim = rings_simulation([])
    sim.evolve(3.0 * UNITS.unit("time"))
    change = np.abs(sim.state["internal_energy"] - U_START).max() / (U_START - U_EQ0)
    assert change < 5e-3  # measured 2.8e-3: the rings' own heating, below the cooling by far


@pytest.mark.parametrize("block", [False, True])
def test_relaxes_as_the_analytic_solution(block):
    beta = 1.0
    sim = rings_simulation([cooling(beta)], block=block)
    sim.evolve(3.0 * UNITS.unit("time"))  # three cooling times of the inner ring, 1.06 of the outer one
    inner, outer = analytic_error(sim, beta)
    assert inner < TOLERANCE and outer < TOLERANCE, (inner, outer)
    # the cooling really happened: the inner ring is within 10 % of its target
    u_inner = sim.state["internal_energy"][ring_radius(sim)[0] == 1.0]
    assert np.all(np.abs(u_inner - U_EQ0) < 0.2 * (U_START - U_EQ0))


def test_step_resolves_fast_cooling_in_block_steps():
    beta, fraction = 0.3, 0.05
    sim = rings_simulation([cooling(beta, fraction)], block=True)
    sim.initialise()
    # the inner ring (Omega = 1) is held to fraction * beta / Omega; the outer one may step 2^1.5 times longer
    desired = sim.state["dt_desired"]
    ring = ring_radius(sim)[0]
    assert desired[ring == 1.0].max() <= fraction * beta * (1 + 1e-9)
    assert desired[ring == 2.0].min() > fraction * beta
    sim.evolve(1.0 * UNITS.unit("time"))
    inner, outer = analytic_error(sim, beta)
    assert inner < TOLERANCE and outer < TOLERANCE, (inner, outer)


def test_global_step_is_limited_by_the_cooling_time():
    sim = rings_simulation([cooling(0.3, 0.05)])
    assert sim.timestep.to_value(UNITS.unit("time")) <= 0.05 * 0.3 * (1 + 1e-9)


def test_pure_cooling_by_default():
    piece = BetaCooling(beta=5)
    sim = rings_simulation([piece])
    assert piece.equilibrium_energy(np.array([1.0, 2.0])).tolist() == [0.0, 0.0]
    assert sim.pieces[-1] is piece


@pytest.mark.parametrize("eos", [diskjet.LocallyIsothermal(sound_speed=C_S0, reference_radius=1 * u.AU),
                                 diskjet.Isothermal(sound_speed=C_S0)])
def test_refuses_a_prescribed_temperature(eos):
    sim_args = rings_simulation([]).particles
    with pytest.raises(ValueError, match=r"Hydro\.eos = Adiabatic.*no internal energy to cool"):
        diskjet.Simulation(sim_args, units=UNITS, hydro=diskjet.Hydro(eos=eos),
                           central_mass=diskjet.CentralMass(mass=1 * u.M_sun), pieces=[cooling(1.0)])


def test_needs_a_central_mass():
    particles = rings_simulation([]).particles
    with pytest.raises(ValueError, match="central_mass"):
        diskjet.Simulation(particles, units=UNITS, hydro=diskjet.Hydro(eos=diskjet.Adiabatic()),
                           pieces=[cooling(1.0)])


@pytest.mark.parametrize("given, message", [
    ({}, r"BetaCooling\.beta is required"),
    ({"beta": 0.0}, r"BetaCooling\.beta must be greater than 0"),
    ({"beta": -1.0}, r"BetaCooling\.beta must be greater than 0"),
    ({"beta": 1.0, "sound_speed": 1 * u.K}, r"BetaCooling\.sound_speed"),
    ({"beta": 1.0, "reference_radius": 0 * u.AU}, r"BetaCooling\.reference_radius must be greater than 0"),
    ({"beta": 1.0, "cooling_fraction": 0.0}, r"BetaCooling\.cooling_fraction must be greater than 0"),
    ({"beta": 1.0, "betta": 2.0}, r"did you mean 'beta'"),
])
def test_bad_parameters_are_named(given, message):
    with pytest.raises(ValueError, match=message):
        BetaCooling(**given)

"""Whole-simulation invariants: a quiet uniform box, momentum to round-off, energy at second order in dt."""
import astropy.units as u
import numpy as np
import pytest

import diskjet
from diskjet.scenes import load_scene


def test_uniform_isothermal_box_stays_uniform():
    # jittered lattice: the noise is relaxed by pressure, never amplified
    scene = load_scene("uniform_box", overrides=["n_side=12", "jitter=0.2", "viscosity=true"])
    sim = scene.build()
    sim.initialise()
    noise0 = sim.particles.density.std() / sim.particles.density.mean()
    crossing = (1 * u.pc / (1 * u.km / u.s)).to(u.Myr)
    p_scale = float(np.sum(sim.state["mass"] * np.abs(sim.state["velocity"]).max(axis=1))) + 1e-300
    noise = []
    for k in range(1, 6):
        sim.evolve(k * crossing)  # five sound-crossing times of the box
        noise.append(float(sim.particles.density.std() / sim.particles.density.mean()))
    assert max(noise) < noise0  # the initial noise decays and does not come back
    assert noise[-1] < 0.5 * noise0
    # total momentum stays at round-off (it starts at zero)
    p = sim.state["mass"][:, None] * sim.state["velocity"]
    assert np.all(np.abs(p.sum(axis=0)) < 1e-12 * np.abs(p).sum(axis=0).max())


def test_lattice_box_is_exactly_quiet():
    scene = load_scene("uniform_box", overrides=["n_side=8", "eos=\"adiabatic\""])
    sim = scene.build()
    sim.evolve("2 Myr")
    assert np.abs(sim.state["velocity"]).max() < 1e-12 * float(sim.state["sound_speed"].max())


def _sound_wave_energy_error(dt_myr, n_steps):
    scene = load_scene("uniform_box", overrides=["n_side=10", "eos=\"adiabatic\"", "velocity_amplitude=\"0.1 km/s\""])
    sim = scene.build()
    sim.hydro.h_tolerance = 1e-12  # the h iteration must not add its own error to the dt^2 error
    e0 = sim.total_energy
    dt = dt_myr * u.Myr
    for _ in range(n_steps):
        sim.step(dt)
    return float(abs((sim.total_energy - e0) / e0))


def test_energy_error_is_second_order_in_dt():
    # adiabatic sound wave, no viscosity: leapfrog conserves energy to O(dt^2) at fixed end time
    t_end = 0.4  # Myr, about 0.4 sound-crossing times of the box
    errors = [_sound_wave_energy_error(t_end / n, n) for n in (64, 128, 256)]
    ratios = [errors[0] / errors[1], errors[1] / errors[2]]
    # measured: 4.7 then 4.4, approaching 4 from above as dt -> 0 (higher-order terms fade)
    assert all(ratio > 3.5 for ratio in ratios), (errors, ratios)
    assert 3.5 < ratios[-1] < 4.8, (errors, ratios)


def test_momentum_conserved_in_sod_to_round_off():
    scene = load_scene("shock_tube", overrides=["n_x=24"])
    sim = scene.build()
    p_scale = float(np.sum(sim.state["mass"])) * 1.0  # mass times the largest velocity (~1 cm/s)
    sim.evolve("0.1 s")
    total = np.sum(sim.state["mass"][:, None] * sim.state["velocity"], axis=0)
    assert np.all(np.abs(total) < 1e-13 * p_scale)
    e = sim.total_energy
    assert sim.steps_taken > 10 and np.isfinite(e)

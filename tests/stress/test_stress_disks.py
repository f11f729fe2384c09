"""Disks at the edges of the parameter space: very cold and hot, self-gravitating at Toomre Q = 1, and long.

Pass criteria (all: the run completes with no guard failure and the mass
bookkeeping, gas + accreted + escaped, is exact to 1e-12):

- cold (H/R = 0.01) and hot (H/R = 0.3) disks: L_z of gas + sink + escaped
  gas conserved to 1e-12; the measured aspect ratio at R0 stays within a
  factor 2 of its initial value.  The energy is reported, not bounded: a
  locally isothermal gas exchanges energy with its heat bath.
- Q = 1 with self-gravity: L_z to 1e-5 and the momentum to 1e-5 of
  M_disk v_K(R0); the densest particle stays below 1000 times the median
  density (no runaway collapse).  The full run (10,000 particles, two orbits
  at the outer edge) fails the momentum bound: see ``TREE_MOMENTUM``.
- long run (the default disk; full: 10,000 particles for 100 orbits at R0):
  L_z drift below 1e-9 and |Delta E / E| below 0.5, both reported.
"""
import math

import astropy.units as u
import numpy as np
import pytest

from conftest import SIZES
from diskjet.diagnostics import disk_row
from diskjet.scenes import load_scene
from scenarios import SEED_DISK, conserved, drift, self_gravitating_disk


def mass_error(sim, mass0):
    gone = float(sim.central_mass.accreted_mass_code.sum()) + sim.boundary.escaped_mass_code
    return abs(float(sim.state["mass"].sum()) + gone - mass0) / mass0



def run_disk(overrides):
    scene = load_scene("accretion_disk", overrides=SEED_DISK + list(overrides))
    sim = scene.build()
    sim.initialise()
    state = {}
    first = disk_row(sim, scene.parameters, state)
    before, mass0 = conserved(sim), float(sim.state["mass"].sum())
    sim.evolve(scene.t_end)
    last = disk_row(sim, scene.parameters, state)
    return sim, first, last, before, conserved(sim), mass0


@pytest.mark.parametrize("aspect_ratio", [0.01, 0.3], ids=["cold", "hot"])
@pytest.mark.parametrize("size", SIZES)
def test_cold_and_hot_disks(size, aspect_ratio, stress_report):
    n, t_end = {"short": (1000, "1 yr"), "full": (10000, "4 yr")}[size]
    sim, first, last, before, after, mass0 = run_disk([f"n_particles={n}", f"aspect_ratio={aspect_ratio}",
                                                       f'run.t_end="{t_end}"'])
    ratio = last["aspect_ratio"] / first["aspect_ratio"]
    stress_report(n=n, steps=sim.steps_taken, lz_drift=drift(before, after, "lz"),
                  energy_change=drift(before, after, "energy"), aspect_ratio_start=first["aspect_ratio"],
                  aspect_ratio_end=last["aspect_ratio"], mass_error=mass_error(sim, mass0))
    assert drift(before, after, "lz") < 1e-12
    assert mass_error(sim, mass0) < 1e-12
    assert 0.5 < ratio < 2.0


TREE_MOMENTUM = pytest.mark.xfail(strict=True, reason=(
    "Barnes-Hut tree forces are not pairwise symmetric, so the total momentum random-walks: 1.8e-5 of "
    "M_disk v_K(R0) after 3900 steps at 10,000 particles (bound 1e-5; 1.6e-7 after 200 steps at 1000). "
    "Direct summation conserves it to round-off (test_direct_self_gravity_conserves_momentum); a tree with "
    "symmetric node-node interactions would too."))


@pytest.mark.parametrize("size", [pytest.param("short", id="short"),
                                  pytest.param("full", id="full", marks=[pytest.mark.stress, TREE_MOMENTUM])])
def test_self_gravitating_disk_at_toomre_q_1(size, stress_report):
    n, t_end = {"short": (1000, 2.0), "full": (10000, 16.0)}[size]  # full: two orbits at the outer edge
    sim, disk_mass = self_gravitating_disk(n, q_min=1.0)
    before = conserved(sim)
    mass0 = float(sim.state["mass"].sum())
    sim.evolve(t_end * u.yr)
    after = conserved(sim)
    s = sim.state
    momentum_scale = disk_mass * math.sqrt(sim.units.G * 1.0 / 1.0)
    momentum = float(np.abs(after["momentum"] - before["momentum"]).max() / momentum_scale)
    peak = float(s["density"].max() / np.median(s["density"]))
    stress_report(n=n, disk_mass_solmass=disk_mass, steps=sim.steps_taken, lz_drift=drift(before, after, "lz"),
                  momentum_drift=momentum, energy_change=drift(before, after, "energy"), peak_density=peak,
                  mass_error=mass_error(sim, mass0))
    assert drift(before, after, "lz") < 1e-5
    assert momentum < 1e-5
    assert peak < 1000.0
    assert mass_error(sim, mass0) < 1e-12


def test_direct_self_gravity_conserves_momentum(stress_report):
    # the same Q = 1 disk with direct summation: momentum and L_z to round-off, so the tree is what drifts
    sim, disk_mass = self_gravitating_disk(1000, q_min=1.0)
    sim.self_gravity.method = "direct"
    before = conserved(sim)
    sim.evolve(2.0 * u.yr)
    after = conserved(sim)
    momentum = float(np.abs(after["momentum"] - before["momentum"]).max() / (disk_mass * math.sqrt(sim.units.G)))
    stress_report(steps=sim.steps_taken, momentum_drift=momentum, lz_drift=drift(before, after, "lz"))
    assert momentum < 1e-12 and drift(before, after, "lz") < 1e-12


@pytest.mark.parametrize("size", SIZES)
def test_long_run_of_the_default_disk(size, stress_report):
    overrides = {"short": ["n_particles=1000", 'run.t_end="4 yr"'], "full": ['run.t_end="100 yr"']}[size]
    sim, first, last, before, after, mass0 = run_disk(overrides)
    stress_report(n=sim.n, steps=sim.steps_taken, lz_drift=drift(before, after, "lz"),
                  energy_change=drift(before, after, "energy"), mass_error=mass_error(sim, mass0),
                  accreted=float(sim.central_mass.accreted_mass_code.sum() / mass0),
                  escaped=float(sim.boundary.escaped_mass_code / mass0))
    assert drift(before, after, "lz") < 1e-9
    assert drift(before, after, "energy") < 0.5
    assert mass_error(sim, mass0) < 1e-12

"""Particles added to a running Simulation (``sim.add_particles``), with global and block steps.

A mass supply adds gas while the run goes on: the new particles must join
every state array with new ids, the tree and the force evaluation.  The check:
after the step in which a piece added them, the density and acceleration of
every particle equal those of a fresh Simulation built from the same
positions, velocities and smoothing lengths.
"""
import numpy as np
import pytest

import diskjet
from diskjet.physics.base import PhysicsPiece
from diskjet.scenes import load_scene

from helpers import one_thread  # noqa: F401  (autouse)


class Injector(PhysicsPiece):
    """Adds the particles of a template (positions, h, mass) once, after the first drift."""

    profile_name = "supply"

    def __init__(self, position, smoothing_length, mass):
        super().__init__()
        self.position, self.smoothing_length, self.mass = position, smoothing_length, mass
        self.added = None

    def after_drift(self, sim):
        if self.added is None:
            self.added = sim.add_particles(self.position, np.zeros_like(self.position), self.mass,
                                           smoothing_length=self.smoothing_length)


def box_particles(block, shift=0.0):
    """The particles (code units) and the Simulation of a jittered uniform box."""
    scene = load_scene("uniform_box", overrides=["n_side=8", "jitter=0.2", f"run.block={str(block).lower()}"])
    sim = scene.build()
    sim.initialise()
    s = sim.state
    return sim, (s["position"] + shift) % sim.period, s["smoothing_length"].copy(), float(s["mass"][0])


def rebuilt(sim, pieces=()):
    """A new Simulation of the same gas, physics and time stepping (with ``pieces`` added)."""
    p = sim.particles
    particles = diskjet.Particles(position=p.position, velocity=p.velocity, mass=p.mass,
                                  smoothing_length=p.smoothing_length, ids=p.ids, units=sim.units)
    return diskjet.Simulation(particles, units=sim.units, hydro=diskjet.Hydro(eos=sim.hydro.eos),
                              boundary=sim.boundary, timestepping=sim.timestepping, pieces=list(pieces))


@pytest.mark.parametrize("block", [False, True])
def test_particles_added_inside_a_step_get_the_forces_of_a_fresh_evaluation(block):
    base, _, _, _ = box_particles(block)
    _, position, h, mass = box_particles(block, shift=0.5 / 8)
    injector = Injector(position[::4], h[::4], mass)
    sim = rebuilt(base, [injector])
    n_before = sim.n
    sim.step()
    s = sim.state
    assert injector.added.size == position[::4].shape[0] and sim.n == n_before + injector.added.size
    assert np.unique(s["ids"]).size == sim.n  # new ids, distinct from the others
    assert all(values.shape[0] == sim.n for values in s.values())
    fresh = rebuilt(sim)
    fresh.initialise()
    order, fresh_order = np.argsort(s["ids"]), np.argsort(fresh.state["ids"])
    # densities to the smoothing-length iteration's tolerance (1e-4 in h: 3e-4 in rho)
    rho, rho_fresh = s["density"][order], fresh.state["density"][fresh_order]
    assert np.max(np.abs(rho / rho_fresh - 1)) < 1e-3
    # accelerations: the same pairs with those densities (relative to the largest, which the holes set)
    a, a_fresh = s["acceleration"][order], fresh.state["acceleration"][fresh_order]
    assert np.max(np.linalg.norm(a - a_fresh, axis=1)) < 1e-2 * np.max(np.linalg.norm(a_fresh, axis=1))


@pytest.mark.parametrize("block", [False, True])
def test_particles_added_between_steps_get_forces_before_the_next_step(block):
    sim, _, _, _ = box_particles(block)
    sim.step()
    s = sim.state
    n = sim.n
    h = float(np.median(s["smoothing_length"]))
    ids = sim.add_particles(s["position"].mean(axis=0)[None, :] + 0.01 * h, np.zeros((1, 3)), float(s["mass"][0]),
                            smoothing_length=h)
    assert sim.n == n + 1 and ids[0] == int(sim.state["ids"].max())
    assert not sim.initialised  # the next step evaluates every particle's forces first
    sim.step()
    s = sim.state
    row = int(np.flatnonzero(s["ids"] == ids[0])[0])
    assert s["density"][row] > 0 and np.all(np.isfinite(s["acceleration"]))


def test_bad_added_particles_are_refused_and_change_nothing():
    sim, _, _, _ = box_particles(False)
    n = sim.n
    with pytest.raises(ValueError, match="smoothing_length"):
        sim.add_particles(np.zeros((1, 3)), np.zeros((1, 3)), 1.0)
    with pytest.raises(ValueError, match="no array 'temperature'"):
        sim.add_particles(np.zeros((1, 3)), np.zeros((1, 3)), 1.0, smoothing_length=0.1, temperature=1.0)
    with pytest.raises(ValueError, match="velocity of the new particles is not finite"):
        sim.add_particles(np.zeros((1, 3)), np.full((1, 3), np.nan), 1.0, smoothing_length=0.1)
    assert sim.n == n and all(values.shape[0] == n for values in sim.state.values())

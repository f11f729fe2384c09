"""The protocol of the physics pieces a Simulation composes (gravity, sinks, fields ...).

A piece is a :class:`~diskjet.parameters.Piece` (declared, unit-checked
parameters) that also implements some of the hooks below.  The Simulation calls
them at fixed points of each kick-drift-kick step; a hook a piece does not
override costs one Python call per step, never a pass over the particles.
All hooks work in code units on ``sim._state`` (a dict of float64 arrays).
"""
import numpy as np

from ..parameters import Piece


class PhysicsPiece(Piece):
    """Base class of the pieces passed to :class:`diskjet.Simulation` (``central_mass=``, ``self_gravity=``, ``field=``)."""

    def bind(self, sim):
        """Called once by the Simulation: convert parameters to code units, add the arrays the piece needs."""

    def accelerate(self, sim, velocity):
        """Add this piece's acceleration to ``sim._state["acceleration"]`` at the current positions.

        ``velocity`` is the velocity to use for velocity-dependent terms (the
        predicted velocity inside a step).
        """

    def half_kick(self, sim, dt_half):
        """Perform the gas half kick ``v += a dt/2`` itself (return True), e.g. with a magnetic rotation.

        At most one piece may take over the kick; returning False (the
        default) leaves it to the Simulation.
        """
        return False

    def kick(self, sim, dt_half):
        """Half kick of the piece's own bodies (sinks)."""

    def drift(self, sim, dt):
        """Drift of the piece's own bodies (sinks)."""

    def after_drift(self, sim):
        """After the drift: accretion, removal of escaping particles ..."""

    def timestep(self, sim):
        """Largest stable step in code units (``inf``: no constraint)."""
        return np.inf

    def potential_energy(self, sim):
        """Potential energy in code units (0 for non-conservative or non-gravitational pieces)."""
        return 0.0

    def checkpoint_state(self, sim):
        """Arrays and numbers (code units) that restore this piece exactly (``{}`` if it holds no state)."""
        return {}

    def restore_state(self, sim, state):
        """Put back what :meth:`checkpoint_state` returned."""

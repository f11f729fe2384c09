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
    """Base class of the pieces passed to :class:`diskjet.Simulation` (``central_mass=``, ``self_gravity=``, ``field=``).

    With block time steps (``TimeStepping(block=True)``) only the *active*
    particles ``sim._active`` (and ``sim._active_mask``, a boolean (N,) array,
    None when every particle is active) are updated: :meth:`accelerate` adds
    to their rows only, and :meth:`particle_timestep` gives each of them its
    own limit.
    """

    #: the pass of :class:`diskjet.profiling.PassTimer` this piece's hooks are timed under
    profile_name = "gravity"

    def bind(self, sim):
        """Called once by the Simulation: convert parameters to code units, add the arrays the piece needs."""

    def accelerate(self, sim, velocity):
        """Add this piece's acceleration to ``sim._state["acceleration"]`` at the current positions.

        ``velocity`` is the velocity to use for velocity-dependent terms (the
        predicted velocity inside a step).
        """

    #: whether :meth:`half_kick` and :meth:`kick_reaction` also take ``dt_half`` as a float64 array of one half step
    #: per particle of the group (block steps then kick every step length at once); a piece that overrides neither
    #: needs no flag
    kicks_each = False

    def half_kick(self, sim, dt_half):
        """Perform the gas half kick ``v += a dt/2`` itself (return True), e.g. with a magnetic rotation.

        At most one piece may take over the kick; returning False (the
        default) leaves it to the Simulation.
        """
        return False

    def kick(self, sim, dt_half):
        """Half kick of the piece's own bodies (sinks)."""

    def kick_reaction(self, sim, group, dt_half):
        """Block steps: the particles ``group`` were kicked by ``dt_half``; give the piece's bodies the reaction."""

    def drift(self, sim, dt):
        """Drift of the piece's own bodies (sinks)."""

    def after_drift(self, sim):
        """After the drift: accretion, removal of escaping particles ..."""

    def timestep(self, sim):
        """Largest stable step in code units (``inf``: no constraint)."""
        return np.inf

    def after_forces(self, sim):
        """Block steps, after the forces of the active particles: refresh what the kicks and steps use."""

    def particle_timestep(self, sim, out):
        """Block steps: lower ``out[i]`` (code time) of each active particle ``i`` to this piece's limit.

        The default applies :meth:`timestep` to every active particle (safe for
        any piece); pieces with per-particle criteria override it.
        """
        dt = self.timestep(sim)
        if dt < np.inf and sim._active.size:
            active = sim._active
            out[active] = np.minimum(out[active], dt)

    def body_timestep(self, sim):
        """Block steps: largest stable step of the piece's own bodies (sinks), code time (``inf``: none).

        The sinks move with the shortest step of each moment; this criterion
        shortens those steps where the sinks need it.
        """
        return np.inf

    def potential_energy(self, sim):
        """Potential energy in code units (0 for non-conservative or non-gravitational pieces)."""
        return 0.0

    def checkpoint_state(self, sim):
        """Arrays and numbers (code units) that restore this piece exactly (``{}`` if it holds no state)."""
        return {}

    def restore_state(self, sim, state):
        """Put back what :meth:`checkpoint_state` returned."""

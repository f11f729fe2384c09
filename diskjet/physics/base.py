"""The protocol of the physics pieces a Simulation composes (hydro, gravity, sinks, fields, cooling ...).

A piece is a :class:`~diskjet.parameters.Piece` (declared, unit-checked
parameters) that also implements some of the hooks below.  The integrators
call them at fixed points of each step; a hook a piece does not override costs
one Python call per step, never a pass over the particles.  All hooks work in
code units on the public state of the Simulation: ``sim.state`` (named arrays,
see :mod:`diskjet.state`), ``sim.active`` and ``sim.active_mask``, ``sim.tree``,
``sim.evaluation`` (the force evaluation in progress), ``sim.add_particles`` and
``sim.remove_particles``.  The page "Adding a physics piece" of the docs walks
through writing one.
"""
from typing import NamedTuple

import numpy as np

from ..parameters import Piece


class ForceRequest(NamedTuple):
    """What one force evaluation (:meth:`diskjet.Simulation.compute_forces`) covers.

    Attributes
    ----------
    velocity : ndarray (N, 3)
        Velocity of velocity-dependent terms (inside a step: the predicted one) [code velocity].
    internal_energy : ndarray or None
        Specific internal energy at which the EOS is evaluated [code specific energy].
    dt : float
        Step over which the viscosity switch evolves [code time] (0: none; block steps use ``step_tick``).
    mask : ndarray (N,) bool or None
        The particles evaluated (``sim.active``); None: every particle.
    leaves : ndarray or None
        Block steps: the tree leaves that hold the active particles (None: the hydro piece
        builds the tree itself, for every particle).
    eos_targets : ndarray or None
        Block steps: the particles whose pressure the active ones read.
    threads : object or None
        Block steps: ``heavy()`` / ``light()`` switch the Numba threads of neighbour and light passes.
    leaf_flags : ndarray or None
        Block steps: node flags of the leaves whose radii change in the density pass.
    step_tick : float or None
        Block steps: the tick [code time]; each particle's step is ``(tick_end - tick_start) * step_tick``.
    """

    velocity: np.ndarray
    internal_energy: object = None
    dt: float = 0.0
    mask: object = None
    leaves: object = None
    eos_targets: object = None
    threads: object = None
    leaf_flags: object = None
    step_tick: object = None


class PhysicsPiece(Piece):
    """Base class of the pieces of a :class:`diskjet.Simulation` (``pieces=[...]``, or ``hydro=``, ``central_mass=``,
    ``self_gravity=``, ``field=``).

    With block time steps (``TimeStepping(block=True)``) only the *active*
    particles ``sim.active`` (and ``sim.active_mask``, a boolean (N,) array,
    None when every particle is active) are updated: :meth:`accelerate` adds
    to their rows only, and :meth:`particle_timestep` gives each of them its
    own limit.

    A piece declares the state arrays it owns in :meth:`bind` with
    ``sim.state.declare(ArraySpec(...))`` (or the name of one in
    :data:`diskjet.state.REGISTRY`); they are then reordered, compacted,
    extended and checkpointed with the particles.
    """

    #: the pass of :class:`diskjet.profiling.PassTimer` this piece's hooks are timed under (any name)
    profile_name = "gravity"

    #: whether :meth:`accelerate` times its own passes into ``sim.profile`` (the caller then adds nothing,
    #: so that no second counts them again)
    times_itself = False

    #: whether :meth:`accelerate` is a neighbour pass or tree walk (block steps run it on every thread)
    heavy_pass = False

    def bind(self, sim):
        """Called once by the Simulation: convert parameters to code units, declare the arrays the piece needs."""

    def resized(self, sim):
        """The number of particles changed (accretion, escape, added particles, a restored checkpoint)."""

    def accelerate(self, sim, velocity):
        """Add this piece's acceleration to ``sim.state["acceleration"]`` at the current positions.

        ``velocity`` is the velocity to use for velocity-dependent terms (the
        predicted velocity inside a step); ``sim.evaluation`` says which
        particles the evaluation covers.
        """

    def pair_terms(self, sim):
        """What the hydro force pass adds for this piece while it visits the neighbour pairs, or None.

        Self-gravity softened by h returns ``(G, zeta/Omega or an empty array,
        potential array)``: the softened part of the pairs inside a kernel
        support (:meth:`diskjet.SelfGravity.pair_terms`).
        """
        return None

    def needs_morton_order(self, sim):
        """Whether the piece walks a tree of its own on the particles' Morton order (block steps keep it sorted)."""
        return False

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
        if dt < np.inf and sim.active.size:
            active = sim.active
            out[active] = np.minimum(out[active], dt)

    def body_timestep(self, sim):
        """Block steps: largest stable step of the piece's own bodies (sinks), code time (``inf``: none).

        The sinks move with the shortest step of each moment; this criterion
        shortens those steps where the sinks need it.
        """
        return np.inf

    def particles_to_add(self, sim, until):
        """At most how many particles the piece adds from now until ``until`` [code time] (a mass supply; 0: none).

        A run keeps room for their ids in its snapshot file.
        """
        return 0

    def potential_energy(self, sim):
        """Potential energy in code units (0 for non-conservative or non-gravitational pieces)."""
        return 0.0

    def checkpoint_state(self, sim):
        """Arrays and numbers (code units) that restore this piece exactly (``{}`` if it holds no state)."""
        return {}

    def restore_state(self, sim, state):
        """Put back what :meth:`checkpoint_state` returned."""


def refuse_periodic(sim, name):
    """Raise for a gravity piece ``name`` in a periodic box (open space only: no Ewald sums)."""
    if sim.periodic:
        raise ValueError(f"{name} works in open space: periodic gravity needs Ewald sums, which diskjet does "
                         f"not have; remove the PeriodicBox or the gravity piece")

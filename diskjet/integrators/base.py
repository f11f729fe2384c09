"""The protocol of a time integrator, and the pieces of a step that every integrator shares.

An integrator is made by the Simulation for itself (``make_integrator``) and
drives it through its public state only: ``sim.state``, ``sim.set_active``,
``sim.pieces``, ``sim.compute_forces``, ``sim.set_time``, ``sim.check_finite``,
``sim.fit_step`` (the next step fitted to the rows of an ``evolve``) and the
step counters.  The protocol, in the order the Simulation calls it:

``__init__(sim)``
    create: read the settings of ``sim.timestepping``, declare its state arrays;
``initialise()``
    after the first force evaluation: choose the first step;
``step(dt)``
    advance every particle by ``dt`` [code time] and end synchronised (a block-step
    integrator takes a whole cycle);
``step(dt, pauses, on_pause)``
    only up to :attr:`Integrator.max_pauses` pauses: the same, calling
    ``on_pause()`` at each of ``pauses`` evenly spaced moments inside the step
    (``pauses + 1`` a power of two), where the particles are not synchronised;
``synchronise()``
    bring every particle to the Simulation's time (a no-op for integrators whose
    steps always end synchronised, as both built-in ones do);
``next_step()``
    the step the next call should take [code time];
``set_next_step(dt)``, ``added_particles(k)``
    checkpoints and pieces that add particles.

Inside a step an integrator moves the particles with its :meth:`Integrator.drift`.
"""
import time as wallclock

from ..core import integrate as core_integrate


class Integrator:
    """Base of the integrators (:class:`~diskjet.integrators.GlobalLeapfrog`, :class:`~diskjet.integrators.BlockSteps`).

    Parameters
    ----------
    sim : Simulation
        The simulation this integrator advances.
    """

    #: name recorded in checkpoints (a restart needs the same integrator)
    name = ""

    #: the tick [code time] of per-particle steps that the hydro viscosity switch reads (None: one global step)
    step_tick = None

    #: how many evenly spaced pauses :meth:`step` can make inside a step (``step(dt, pauses, on_pause)``; 0: none):
    #: the Simulation then lets a step run across the rows of ``evolve`` that fall on its pauses instead of ending a
    #: step at each
    max_pauses = 0

    def __init__(self, sim):
        self.sim = sim
        self._dt_next = None

    def initialise(self):
        """After the first forces: choose the first step (code time)."""
        raise NotImplementedError

    def step(self, dt):
        """Advance every particle by ``dt`` [code time], ending synchronised."""
        raise NotImplementedError

    def synchronise(self):
        """Bring every particle to the Simulation's time (the built-in integrators always end synchronised)."""

    def next_step(self):
        """The step the next call of :meth:`step` should take [code time] (None before :meth:`initialise`)."""
        return self._dt_next

    def set_next_step(self, dt):
        """Set the next step [code time] (checkpoints)."""
        self._dt_next = dt

    def added_particles(self, k):
        """``k`` particles were appended to the state (:meth:`diskjet.Simulation.add_particles`)."""

    def drift(self, dt):
        """The drift of every particle and of the pieces' bodies over ``dt`` [code time]; returns the clock.

        ``x += v dt`` here (:func:`drift_all`); an integrator with another
        drift (the Kepler drift about a central mass) overrides it.
        """
        return drift_all(self.sim, dt)


def drift_all(sim, dt):
    """``x += v dt`` of every particle (wrapped into a periodic box) and the pieces' own bodies; time "drift"."""
    s = sim.state
    clock = wallclock.perf_counter()
    core_integrate.drift(s["position"], s["velocity"], dt, sim.box_lower, sim.period)
    for piece in sim.pieces:
        piece.drift(sim, dt)
    return clock


def after_drift(sim, clock):
    """The pieces' work after a drift (accretion, escape ...), each timed under its own pass; returns the clock."""
    clock = sim.profile.lap("drift", clock)
    for piece in sim.pieces:
        piece.after_drift(sim)
        clock = sim.profile.lap(piece.profile_name, clock)
    return clock


def take_over_kick(sim, dt_half):
    """Let a piece do the gas half kick itself (the magnetic push); True if one did (timed "magnetic")."""
    return any(piece.half_kick(sim, dt_half) for piece in sim.pieces)


def record_step(sim, dt_low, dt_high, updates):
    """Count a step: steps taken, particle updates and the range of step lengths [code time]."""
    sim.steps_taken += 1
    sim.particle_updates += updates
    sim.step_range[0] = min(sim.step_range[0], dt_low)
    sim.step_range[1] = max(sim.step_range[1], dt_high)

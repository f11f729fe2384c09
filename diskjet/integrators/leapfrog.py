"""The global kick-drift-kick leapfrog: every particle takes the same step (``TimeStepping(block=False)``).

Each step::

    v_half = v + a dt/2                     (u likewise, adiabatic runs)
    x     += v_half dt                      (then accretion, escape ...)
    (tree, density, EOS, forces at x with the predicted v_half + a dt/2)
    v      = v_half + a_new dt/2

A piece may take over the velocity kicks (the magnetic push rotates the
velocity instead).  The next step is the shortest of every piece's criterion
(Courant and force steps of the hydro piece, orbits about the sinks,
gyration ...), grown by at most ``TimeStepping.growth``.
"""
import time as wallclock

import numpy as np

from .. import guards
from ..core import integrate as core_integrate
from ..errors import SimulationError
from ..physics.base import ForceRequest
from .base import Integrator, after_drift, record_step, take_over_kick


class GlobalLeapfrog(Integrator):
    """Kick-drift-kick with one step for every particle."""

    name = "global"

    def initialise(self):
        """The first step from the criteria at the first forces (code time)."""
        self._dt_next = self._criteria(None)
        return self._dt_next

    def step(self, dt):
        """One kick-drift-kick step of ``dt`` [code time]."""
        sim = self.sim
        half = 0.5 * dt
        self._half_kick(half)
        clock = self.drift(dt)
        clock = after_drift(sim, clock)
        s = sim.state  # pieces may have removed particles
        active = sim.active
        if sim.hydro is not None:
            core_integrate.predict_smoothing_length(s["smoothing_length"], s["div_v"], dt)
            core_integrate.predict(active, s["velocity"], s["acceleration"], half, s["velocity_predicted"])
            if sim.evolves_energy:
                core_integrate.predict(active, s["internal_energy"], s["du_dt"], half,
                                       s["internal_energy_predicted"])
                u_eval = s["internal_energy_predicted"]
            else:
                u_eval = s.get("internal_energy", sim.hydro.passes.no_energy)
            sim.profile.lap("drift", clock)
            sim.compute_forces(ForceRequest(s["velocity_predicted"], u_eval, dt))
        else:
            sim.compute_forces(ForceRequest(s["velocity"], None))
        self._half_kick(half)
        sim.set_time(sim.time_code + dt)
        record_step(sim, dt, dt, active.size)
        clock = wallclock.perf_counter()
        sim.check_finite()
        clock = sim.profile.lap("guards", clock)
        self._dt_next = self._criteria(dt)
        clock = sim.profile.lap("timesteps", clock)
        limiting = sim.hydro.passes.limiting_row(sim) if sim.hydro is not None else None
        guards.check_step(sim, self._dt_next, dt, limiting)
        sim.profile.lap("guards", clock)

    def _half_kick(self, dt_half):
        sim = self.sim
        s = sim.state
        clock = wallclock.perf_counter()
        if take_over_kick(sim, dt_half):
            clock = sim.profile.lap("magnetic", clock)
        else:
            core_integrate.kick(sim.active, s["velocity"], s["acceleration"], dt_half)
        for piece in sim.pieces:
            piece.kick(sim, dt_half)
        if sim.evolves_energy:
            core_integrate.kick_scalar(sim.active, s["internal_energy"], s["du_dt"], dt_half)
        sim.profile.lap("kicks", clock)

    def _criteria(self, previous):
        """The next step: the shortest criterion of every piece, grown by at most ``growth`` (code time)."""
        sim = self.sim
        ts = sim.timestep_code
        if ts["fixed"] is not None:
            return ts["fixed"]
        dt = ts["max"]
        for piece in sim.pieces:
            dt = min(dt, piece.timestep(sim))
        if previous is not None:
            dt = min(dt, ts["growth"] * previous)
        if not np.isfinite(dt) and sim.n > 0:  # with no particle left the sinks coast: any step is exact
            raise SimulationError("no time-step criterion applies (no hydro and no max_step): set "
                                  "TimeStepping(max_step=...) or fixed_step")
        return dt

"""Block (hierarchical) time steps of a :class:`diskjet.Simulation` (``TimeStepping(block=True)``).

Each particle steps with the longest power-of-two fraction of a *cycle*
``dt_top`` that its own criteria allow (Courant, force, orbits about the sinks,
gyration; see :mod:`diskjet.core.timebins` for the bins and the integer time
line).  A cycle runs from one moment when every particle is synchronised to
the next; ``Simulation.step`` and every call of the ``evolve`` callback take
whole cycles, so checkpoints and snapshots always see a synchronised state.
A cycle may pause at evenly spaced ticks inside it (``step(dt, pauses,
on_pause)``): ``Simulation.evolve`` runs one cycle across several diagnostics
rows where the particles' steps allow, instead of ending every step at each
row (a synchronisation costs the density and forces of every particle), and
the rows see the state predicted to their time (:meth:`BlockSteps.predicted_state`),
as the energy file of Phantom's individual time steps is written between its
synchronisations.

Within a cycle every particle follows its own kick-drift-kick leapfrog:
``v += a dt_i/2`` when its step starts, a drift with the rest, and
``v += a_new dt_i/2`` when its step ends, which is second order and, for a
fixed bin, symplectic.  At every tick where some step ends (a *substep*):

1. the sinks take the opening half of their kick from each other (they move
   with the shortest step of the moment); the pull between a sink and a
   particle is kicked with the particle's own step on both sides (the sink
   takes the opposite momentum), so each pair keeps its momentum and the
   scheme stays symplectic for gravity;
2. every particle is drifted (the inactive ones too: they are their active
   neighbours' neighbours), the sinks as well; accretion and escape;
3. the tree is refit to the drifted positions, and rebuilt (Morton sort, new
   topology) at the start of every cycle and whenever the particle updates
   since the last rebuild reach :data:`REBUILD_FRACTION` of N (at every
   substep in a periodic box, where a particle that wraps round would stretch
   a refit leaf across the box);
4. the particles that the active ones read (those in the leaves within
   :data:`READ_MARGIN` times the force pass's reach of a leaf with an active
   particle) are *predicted*: ``h`` and ``rho`` by the continuity equation
   from the tick they were last brought to, ``v`` and ``u`` to first order in
   their own step, and their pressure from the EOS, so that active particles
   see them where and as they are; the others wait until they are read, or
   until the end of the cycle, when every particle is active;
5. density and forces of the particles whose step ends now (the *active*
   ones), then their closing half kick, new steps with the growth limit and
   the Saitoh & Makino limiter (an inactive particle within reach of a much
   shorter step is woken: its step is cut short and its opening kick is
   redone for the shorter step), and their next opening half kick;
6. the sinks' closing half kick from each other.

The last substep of a cycle ends every step; the desired steps of all
particles then give the next cycle, as the global step is chosen after a
global step: the shortest desired step times the largest power of two within
the longest (and the growth limit), fitted to the rows and end of the
``evolve`` in progress (:meth:`diskjet.Simulation.fit_step`: a cycle that
lands on a row, or runs across several, may be as long as the longest desired
step, since its bins are then those of the rows' spacing whatever the
proposal), and the limiter sets the bins of the cycle so fitted.  With one bin
(``max_levels=1``) this is the global leapfrog.
"""
import contextlib
import math
import time as wallclock

import numba
import numpy as np

from .. import guards
from ..core import guards as core_guards
from ..core import integrate as core_integrate
from ..core import timebins as core_timebins
from ..core.tree import Tree
from ..errors import SimulationError
from ..physics.base import ForceRequest, PhysicsPiece
from ..state import LeadingRows
from .base import Integrator, after_drift, take_over_kick

#: the tree is rebuilt (sort and topology) when the particle updates since the last rebuild reach this
#: fraction of N, and at the start of every cycle; in between it is refit to the drifted positions
REBUILD_FRACTION = 1.0

#: the bins are aligned on this fraction of the shortest desired step, so that the shortest-stepping particles
#: do not fall to half their step at the first small decrease of their criterion
ALIGN_MARGIN = 0.8

#: below this many particles the light passes of a substep (drift, refit, predictions, EOS, kicks, steps) run on
#: one thread, the neighbour passes (density, forces) on every thread: starting a parallel region costs ~3 us with
#: spinning OpenMP threads and 15-70 us with ``OMP_WAIT_POLICY=PASSIVE`` (a sleeping thread is woken), more than a
#: light pass over 1e4 particles (a drift of 1e4 takes ~20 us on one thread)
PARALLEL_MIN = 32768

#: the walks of the read set and of the limiter run on every thread from more leaves with active particles than
#: this (at 31 leaves two threads are no faster than one, at 77 they are 1.4x faster: N = 1e4, wide disk)
WALKS_PARALLEL_MIN = 48

#: up to this many leaves with sources the limiter tests them (in groups of eight) against every leaf to raise,
#: instead of walking the tree from each leaf to raise (a walk visits some hundred nodes); with the substep's
#: read flags too it then reads only the flagged leaves (64, 256, 1024 and no limit took 157, 141, 129 and 146 us
#: per substep on average over the wide disk's run: N = 1e4, two threads)
LIMITER_LIST_MAX = 1024

#: per-particle state arrays of block steps: bin, current step's first and last tick, desired step [code time],
#: tick to which h, rho and the predicted velocity and energy were last brought
BLOCK_ARRAYS = {"time_bin": np.int64, "tick_start": np.int64, "tick_end": np.int64, "dt_desired": np.float64,
                "tick_predicted": np.int64}

#: the particles that active ones read are those within this factor of the force pass's reach of an active leaf;
#: above the density pass's cache margin (1.05), and room for the growth of a predicted ``h`` since the tree's
#: radii were last set from it
READ_MARGIN = 1.1


def _piece_kicks_each(piece):
    """Whether a piece's half kicks take one half step per particle (it says so, or it has no half kicks)."""
    cls = type(piece)
    return bool(getattr(piece, "kicks_each", False)) or (
        getattr(cls, "half_kick", PhysicsPiece.half_kick) is PhysicsPiece.half_kick
        and getattr(cls, "kick_reaction", PhysicsPiece.kick_reaction) is PhysicsPiece.kick_reaction)


class BlockSteps(Integrator):
    """The block-step integrator of one Simulation (made by the Simulation when ``TimeStepping(block=True)``).

    Attributes
    ----------
    levels : int
        Number of bins.
    woken : int
        Particles woken by the limiter so far.
    clipped : int
        Steps whose criterion asked for less than the shortest bin in the middle of a cycle
        (taken at the shortest bin; the next cycle is shortened to fit).
    """

    name = "block"

    def __init__(self, sim):
        super().__init__(sim)
        ts = sim.timestepping
        self.levels = int(ts.max_levels)
        self.apart = int(ts.limiter_levels)
        self.top = 1 << (self.levels - 1)
        self._pause_every = 0  # ticks between the pauses of the cycle in progress (0: none)
        self.tick = 0.0
        self.now = 0
        self.updates = 0
        self.woken = 0
        self.clipped = 0
        self._rebuild = True
        self._periodic = sim.periodic
        self._woken_end = LeadingRows(lambda size: np.full(size, -1, dtype=np.int64))  # kept at -1 between uses
        self._no_flags = np.zeros(0, dtype=np.bool_)
        self._no_leaves = np.zeros(0, dtype=np.int64)
        self._active_leaves = None  # the leaves that hold the current substep's active particles
        self._read_flags = None  # the leaves the current substep read, while they cover the limiter's reach
        self._threads = self._threads_now = 1  # the caller's Numba threads, and those in use
        self._kicks_each = False  # every piece's half kicks take one half step per particle
        self._everyone = LeadingRows(lambda size: np.arange(size, dtype=np.int64))
        self._dt_out = LeadingRows(np.empty)
        self._added = False  # particles were added in the current substep
        for name in BLOCK_ARRAYS:
            sim.state.declare(name)

    @property
    def step_tick(self):
        """The tick [code time]: each particle's step is ``(tick_end - tick_start)`` ticks."""
        return self.tick

    def added_particles(self, k):
        """New particles (the last ``k`` rows) start a step of their own in the current substep.

        A piece adds them after the drift: they are active in this substep (a
        step of zero length ends now), get their forces with the others, and
        their first real step from their own criteria.
        """
        sim = self.sim
        s = sim.state
        new = slice(sim.n - k, sim.n)
        for name in ("tick_start", "tick_end", "tick_predicted"):
            s[name][new] = self.now
        s["time_bin"][new] = self.levels - 1
        self._rebuild = True  # they are in no leaf of the tree yet
        self._added = True

    # ------------------------------------------------------------ helpers
    def _set_threads(self, k):
        if k != self._threads_now:
            numba.set_num_threads(k)
            self._threads_now = k

    def heavy(self):
        """Every thread: for the neighbour passes (density, forces) of a substep."""
        self._set_threads(self._threads)

    def light(self):
        """One thread below :data:`PARALLEL_MIN` particles: for the drift, refit, predictions, EOS, kicks and steps."""
        self._set_threads(self._threads if self.sim.n >= PARALLEL_MIN else 1)

    def _walks(self, sources):
        """Every thread for the walks from more than :data:`WALKS_PARALLEL_MIN` leaves (read set, limiter)."""
        if sources is None or sources.size > WALKS_PARALLEL_MIN:
            self.heavy()
        else:
            self.light()

    def _all(self, n):
        return self._everyone(n)

    def _dt_buffer(self):
        return self._dt_out(self.sim.n)

    def _limiter_on(self):
        sim = self.sim
        return sim.hydro is not None and sim.tree is not None and sim.n > 0

    # -------------------------------------------------------------- kicks
    def _kick(self, idx, sign, lengths=None):
        """Gas half kicks ``sign * (step length)/2`` of the particles ``idx``, one call per step length."""
        if idx.size == 0:
            return
        s = self.sim.state
        if lengths is None:
            lengths = s["tick_end"][idx] - s["tick_start"][idx]
        shortest, longest = core_timebins.extremes(lengths)
        if shortest == longest:  # one step length (the usual case in a small substep)
            self._gas_half_kick(idx, sign * 0.5 * float(shortest) * self.tick)
        elif self._kicks_each:
            # every step length in one pass: each particle's own half step (the same value as a group's)
            self._gas_half_kick(idx, sign * 0.5 * lengths * self.tick)
        else:  # a piece takes one half step per call
            for length in np.unique(lengths):
                self._gas_half_kick(idx[lengths == length], sign * 0.5 * float(length) * self.tick)

    def _gas_half_kick(self, group, dt_half):
        # dt_half: a float, or (pieces permitting) one half step per particle of group [code time]
        sim = self.sim
        s = sim.state
        each = isinstance(dt_half, np.ndarray)
        clock = wallclock.perf_counter()
        saved, saved_mask = sim.active, sim.active_mask
        sim.set_active(group, saved_mask)  # the pieces' half kicks act on sim.active
        if take_over_kick(sim, dt_half):
            clock = sim.profile.lap("magnetic", clock)
        elif each:
            core_integrate.kick_each(group, s["velocity"], s["acceleration"], dt_half)
        else:
            core_integrate.kick(group, s["velocity"], s["acceleration"], dt_half)
        if sim.evolves_energy:
            if each:
                core_integrate.kick_scalar_each(group, s["internal_energy"], s["du_dt"], dt_half)
            else:
                core_integrate.kick_scalar(group, s["internal_energy"], s["du_dt"], dt_half)
        clock = sim.profile.lap("kicks", clock)
        for piece in sim.pieces:
            piece.kick_reaction(sim, group, dt_half)  # the sinks take the opposite momentum
        sim.set_active(saved, saved_mask)
        sim.profile.lap("gravity", clock)

    def _body_kick(self, dt_half):
        clock = wallclock.perf_counter()
        for piece in self.sim.pieces:
            piece.kick(self.sim, dt_half)
        self.sim.profile.lap("kicks", clock)

    # --------------------------------------------------------- time steps
    def _desired(self, active, limit_growth):
        """Desired steps of the active particles into the state's ``dt_desired`` (code time)."""
        sim = self.sim
        s = sim.state
        ts = sim.timestep_code
        out = self._dt_buffer()
        if sim.hydro is None:  # the hydro piece (the first) writes each particle's Courant step
            out[active] = np.inf
        for piece in sim.pieces:
            piece.particle_timestep(sim, out)
        core_timebins.limit_growth(active, out, s["tick_start"], s["tick_end"], self.tick,
                                   ts["growth"] if limit_growth else 0.0, ts["max"])
        s["dt_desired"][active] = out[active]

    def _check_collapse(self, active):
        # as Simulation._check_timestep, per particle: below min_step, or a fall by more than collapse_factor
        sim = self.sim
        if active.size == 0:
            return
        s = sim.state
        ts = sim.timestep_code
        k = core_guards.collapsed_step(active, s["dt_desired"], s["tick_start"], s["tick_end"], self.tick,
                                       ts["min"], ts["collapse"], sim.time_code)
        if k < 0:
            return
        dt = s["dt_desired"][active]
        last = (s["tick_end"][active] - s["tick_start"][active]) * self.tick
        i = active[k]
        raise guards.collapse_error(sim, f"the time step of particle id {s['ids'][i]} collapsed from {last[k]:.4g} "
                                         f"to {dt[k]:.4g} code times", guards.limiting_particle(sim, i),
                                    s["ids"][[i]])

    def _limit(self, mask, now, within_reach=None, sources=None):
        """Run the limiter on the current tree; return the woken particles and the ``tick_end`` they had.

        ``within_reach``: node flags of a superset of the leaves within reach of the particles ``mask``
        (the leaves the substep read), or None; ``sources``: the leaves that hold them, or None.
        """
        sim = self.sim
        s = sim.state
        tree = sim.tree
        woken_end = self._woken_end(sim.n)
        flags = self._no_flags if within_reach is None else within_reach
        n_woken = core_timebins.limiter(tree.leaves, mask, now, self.levels, self.apart, s["position"],
                                        s["support_radius"], tree.arrays, s["time_bin"], s["tick_start"],
                                        s["tick_end"], woken_end, flags,
                                        sources if sources is not None and sources.size <= LIMITER_LIST_MAX
                                        else self._no_leaves)
        if n_woken == 0:
            return np.empty(0, dtype=np.int64), np.empty(0, dtype=np.int64)
        self.woken += int(n_woken)
        woken = np.flatnonzero(woken_end >= 0)
        ends = woken_end[woken]
        woken_end[woken] = -1
        return woken, ends

    def _pause(self, on_pause):
        """Call ``on_pause()`` inside the cycle, with every thread and the predicted state (timed apart)."""
        self.heavy()
        try:
            with self.predicted_state():
                on_pause()
        finally:
            self.light()

    @contextlib.contextmanager
    def predicted_state(self):
        """Inside a cycle: the state's velocities (and internal energies) predicted to the current tick.

        A particle between the ends of its step holds the velocity half kicked
        at its start; ``v + a ((now - start) - (end - start)/2) tick`` is its
        velocity now to first order in its step (the prediction its neighbours
        read, :func:`diskjet.core.timebins.predict_particles`), and exact for a
        particle whose step has just ended.  Inside the ``with`` block
        ``state["velocity"]`` (and ``state["internal_energy"]``) hold the
        predictions, in the arrays of the predicted values (which a substep
        writes anew before it reads them), so nothing is allocated; nothing
        may change the state there.
        """
        sim = self.sim
        s = sim.state
        clock = wallclock.perf_counter()
        start, end = s["tick_start"], s["tick_end"]
        lever = (self.now - start).astype(np.float64)
        lever -= 0.5 * (end - start)
        lever *= self.tick
        swapped = [("velocity", "acceleration", "velocity_predicted")]
        if sim.evolves_energy:
            swapped.append(("internal_energy", "du_dt", "internal_energy_predicted"))
        kept = {}
        for name, rate, predicted in swapped:
            values = s[name]
            out = s[predicted] if predicted in s else np.empty_like(values)
            np.multiply(s[rate], lever[:, None] if values.ndim == 2 else lever, out=out)
            out += values
            kept[name] = values
            s[name] = out
        del lever
        sim.profile.lap("drift", clock)
        try:
            yield s
        finally:
            s.update(kept)

    def _plan_next(self, previous):
        """Length of the next cycle from the desired steps of every particle (all synchronised now).

        The cycle the steps propose, fitted to the rows and end of the ``evolve`` in progress
        (:meth:`diskjet.Simulation.fit_step`), so that the limiter works in the bins the cycle will have.
        """
        sim = self.sim
        s = sim.state
        ts = sim.timestep_code
        dt = s["dt_desired"]
        body = min([piece.body_timestep(sim) for piece in sim.pieces], default=np.inf)
        dt_next = min(ts["max"], body * self.top)
        limit = ts["growth"] * previous if previous is not None else np.inf
        longest = dt_next
        if sim.n:
            # the shortest desired step times the largest power of two that stays within the longest desired
            # step (and the bins, and the growth limit): the shortest step is then taken exactly, as the global
            # step would be, and every other particle steps a power-of-two multiple of it
            margin = ALIGN_MARGIN if self.levels > 1 else 1.0  # one bin has no halving to avoid
            shortest = margin * float(dt.min())
            cap = min(dt_next, float(dt.max()), limit)
            if shortest <= cap:
                m = min(self.levels - 1, int(math.floor(math.log2(cap / shortest))))
                while m > 0 and math.ldexp(shortest, m) > cap:
                    m -= 1
                dt_next = math.ldexp(shortest, m)
                # a longer cycle whose shortest bin still reaches the shortest step (a cycle that lands on a
                # row has the bins of the rows' spacing anyway, whatever the proposal)
                longest = min(cap, math.ldexp(shortest, self.levels - 1))
            else:
                dt_next = longest = cap
        dt_next = min(dt_next, limit)
        longest = max(min(longest, limit), dt_next)
        if not np.isfinite(dt_next) and sim.n > 0:
            raise SimulationError("no time-step criterion applies (no hydro and no max_step): set "
                                  "TimeStepping(max_step=...) or fixed_step")
        if np.isfinite(dt_next):
            dt_next = sim.fit_step(dt_next, longest)
        if self._limiter_on() and np.isfinite(dt_next):
            # limit in the bins of the next cycle; the capped desired steps keep the limit for any shorter cycle
            core_timebins.start_cycle(dt, dt_next, self.levels, s["time_bin"], s["tick_start"], s["tick_end"])
            self._limit(np.ones(sim.n, dtype=np.bool_), 0)
            core_timebins.cap_desired(dt, s["time_bin"], dt_next)
        return dt_next

    def initialise(self):
        """Desired steps of every particle after the first forces; returns the first cycle's length."""
        sim = self.sim
        clock = wallclock.perf_counter()
        sim.set_active(self._all(sim.n))
        for piece in sim.pieces:
            piece.after_forces(sim)
        self._desired(sim.active, False)
        self._dt_next = self._plan_next(None)
        sim.profile.lap("timesteps", clock)
        return self._dt_next

    # ---------------------------------------------------------------- tree
    def _tree(self):
        """Rebuild or refit the neighbour tree (a rebuild reorders every state array)."""
        sim = self.sim
        s = sim.state
        n = sim.n
        if n == 0:  # every particle accreted or escaped: the sinks coast
            return
        clock = wallclock.perf_counter()
        # periodic boxes: a particle that wraps round would stretch its leaf across the box, so no refits.
        # Particles taken away keep the others in the last sort's order, with its keys (Simulation.remove_particles)
        keys = sim.sort_keys
        rebuild = (self._rebuild or self.updates >= REBUILD_FRACTION * n or keys is None or keys.size != n
                   or self._periodic)
        if sim.hydro is not None:
            support = sim.hydro.support
            core_integrate.support_radius(s["smoothing_length"], support, s["support_radius"])
            if rebuild:
                sim.tree = None  # the last tree goes before the new order and tree are made
                keys = sim.reorder()
                sim.tree = Tree(s["position"], s["support_radius"], sim.period, keys=keys)
                self.updates = 0
            elif sim.tree is None:
                # particles were taken away and a leaf emptied: a new topology on the survivors' last sort, boxes
                # of their current positions (as good as a refit; sorting again moved every array at every
                # accretion event)
                sim.tree = Tree(s["position"], s["support_radius"], sim.period, keys=keys)
            else:
                sim.tree.refit(s["position"], s["support_radius"])
        elif rebuild and any(piece.needs_morton_order(sim) for piece in sim.pieces):
            sim.reorder()  # self-gravity builds its tree on this order (see SelfGravity.accelerate)
            self.updates = 0
        self._rebuild = False
        sim.profile.lap("tree", clock)

    # --------------------------------------------------------------- cycle
    @property
    def max_pauses(self):
        """A cycle can pause at every tick inside it (see :meth:`step`)."""
        return self.top - 1

    def step(self, dt, pauses=0, on_pause=None):
        """One cycle of ``dt`` [code time]: every particle in block steps, ending synchronised.

        ``pauses``: call ``on_pause()`` at each of the ``pauses`` evenly spaced
        ticks inside the cycle (``pauses + 1`` a power of two up to the number
        of ticks), with the state predicted there (:meth:`predicted_state`).
        """
        self.cycle(dt, pauses, on_pause)

    def cycle(self, dt_top, pauses=0, on_pause=None):
        """Advance every particle by ``dt_top`` (code time) in block steps, ending synchronised (see :meth:`step`)."""
        sim = self.sim
        s = sim.state
        if pauses and ((pauses + 1) & pauses or pauses + 1 > self.top):
            raise ValueError(f"a cycle pauses at 2^k - 1 evenly spaced ticks (at most {self.top - 1}), not {pauses}")
        self._pause_every = self.top // (pauses + 1) if pauses else 0
        self.tick = dt_top / self.top  # exact: a power of two
        t0 = sim.time_code
        clock = wallclock.perf_counter()
        core_timebins.start_cycle(s["dt_desired"], dt_top, self.levels, s["time_bin"], s["tick_start"],
                                  s["tick_end"])
        if "tick_predicted" not in s:  # restored from a checkpoint written before the array existed
            s["tick_predicted"] = np.zeros(sim.n, dtype=np.int64)
        s["tick_predicted"][...] = 0  # the last cycle ended with every particle predicted (all were active)
        self.now = 0
        self._rebuild = True
        everyone = self._all(sim.n)
        sim.set_active(everyone)
        for piece in sim.pieces:
            piece.after_forces(sim)  # the magnetic push's vectors after a restart (no-op otherwise)
        sim.profile.lap("timesteps", clock)
        self._threads = self._threads_now = numba.get_num_threads()
        self._kicks_each = all(_piece_kicks_each(piece) for piece in sim.pieces)
        try:
            self.light()
            self._kick(everyone, +1)  # opening half kicks of every particle
            every = self._pause_every
            while self.now < self.top:
                self._substep(t0, dt_top)
                if every and self.now % every == 0 and self.now < self.top:
                    self._pause(on_pause)
        finally:
            self.heavy()  # the caller's threads again
        sim.set_time(t0 + dt_top)
        sim.set_active(self._all(sim.n))

    def _substep(self, t0, dt_top):
        sim = self.sim
        s = sim.state
        now = self.now
        top = self.top
        tick = self.tick
        clock = wallclock.perf_counter()
        # the next tick at which a step ends (a particle's, or the sinks' own criterion)
        end = int(s["tick_end"].min()) if sim.n else top
        body = min([piece.body_timestep(sim) for piece in sim.pieces], default=np.inf)
        if body < np.inf:
            step = top >> core_timebins.bin_of(body, dt_top, self.levels)
            end = min(end, (now // step + 1) * step)
        if self._pause_every:  # a substep ends at each pause
            end = min(end, (now // self._pause_every + 1) * self._pause_every)
        dt_sub = (end - now) * tick
        sim.profile.lap("timesteps", clock)
        self.light()
        self._body_kick(0.5 * dt_sub)
        clock = self.drift(dt_sub)
        self.now = now = end
        sim.set_time(t0 + now * tick)
        clock = after_drift(sim, clock)
        s = sim.state  # pieces may have removed particles
        n = sim.n
        hydro = sim.hydro
        self._tree()  # may reorder: the active set is found after it
        clock = wallclock.perf_counter()
        mask = s["tick_end"] == now
        active = np.flatnonzero(mask)
        everyone = active.size == n
        sim.set_active(active, None if everyone else mask)
        velocity = s["velocity"]
        self._read_flags = flags = self._active_leaves = None
        if hydro is not None and n:
            tree = sim.tree
            if everyone:
                leaves, passes_mask, read = tree.leaves, None, self._all(n)
            else:
                leaves = self._active_leaves = core_timebins.leaves_holding(tree.leaves, tree.start, tree.count, active)
                passes_mask = mask
                self._walks(leaves)
                flags = core_timebins.reached_leaves(leaves, READ_MARGIN, 0, self._no_leaves, self._no_leaves,
                                                     tree.next, tree.lower, tree.upper, tree.rmax, tree.walk_period)
                self.light()
                read = core_timebins.flagged_particles(tree.leaves, flags, tree.start, tree.count)
            # only the particles that the active ones read are brought to the current tick (the others when
            # they are read, or at the end of the cycle, when every particle is active)
            energy_on = sim.evolves_energy
            if energy_on:
                u_base, du_dt, u_eval = s["internal_energy"], s["du_dt"], s["internal_energy_predicted"]
            else:
                none = hydro.passes.no_energy
                u_base, du_dt, u_eval = none, none, s.get("internal_energy", none)
            core_timebins.predict_particles(read, now, tick, hydro.support, s["smoothing_length"], s["density"],
                                            s["div_v"], s["tick_predicted"], s["support_radius"], s["tick_start"],
                                            s["tick_end"], (s["velocity"], s["acceleration"], s["velocity_predicted"]),
                                            (energy_on, u_base, du_dt, u_eval))
            tree.update_radii(s["support_radius"], flags)  # the radii of the particles read (every one: None)
            velocity = s["velocity_predicted"]
            sim.profile.lap("drift", clock)
            rmax_read = tree.rmax.copy() if flags is not None else None
            # the accelerations of the active particles are cleared after the predictions, which use the old ones
            sim.compute_forces(ForceRequest(velocity, u_eval, 0.0, mask=passes_mask, leaves=leaves, eos_targets=read,
                                            threads=self, leaf_flags=flags, step_tick=tick))
            if flags is not None and np.all(tree.rmax <= READ_MARGIN * rmax_read):
                self._read_flags = flags  # they cover the limiter's reach with the new smoothing lengths
        else:
            sim.compute_forces(ForceRequest(velocity, None, 0.0, mask=None if everyone else mask, threads=self,
                                            step_tick=tick))
        self.light()
        clock = wallclock.perf_counter()
        for piece in sim.pieces:
            piece.after_forces(sim)
        sim.profile.lap("magnetic", clock)
        self._kick(active, +1)  # closing half kicks
        self._body_kick(0.5 * dt_sub)
        sim.steps_taken += 1
        sim.particle_updates += active.size
        self.updates += active.size
        if active.size:
            lengths = s["tick_end"][active] - s["tick_start"][active]
            if lengths.min() == 0:  # particles added in this substep took no step yet
                lengths = lengths[lengths > 0] if np.any(lengths > 0) else lengths
            sim.step_range[0] = min(sim.step_range[0], float(lengths.min()) * tick)
            sim.step_range[1] = max(sim.step_range[1], float(lengths.max()) * tick)
        clock = wallclock.perf_counter()
        sim.check_finite(None if everyone else active)
        clock = sim.profile.lap("guards", clock)
        self._desired(active, True)
        if self._added:  # particles added in this substep: their first step has no growth limit
            self._added = False
            fresh = active[s["tick_start"][active] == s["tick_end"][active]]
            self._desired(fresh, False)
        self._check_collapse(active)
        if now >= top:
            self.heavy()
            self._dt_next = self._plan_next(dt_top)
            sim.profile.lap("timesteps", clock)
            return
        finest = math.ldexp(dt_top, -(self.levels - 1))
        if active.size and float(s["dt_desired"][active].min()) < finest:
            self.clipped += int(np.count_nonzero(s["dt_desired"][active] < finest))
        core_timebins.next_bins(active, s["dt_desired"], dt_top, self.levels, now, s["time_bin"])
        if self._limiter_on():
            self._walks(self._active_leaves)
            woken, woken_end = self._limit(mask, now, self._read_flags, self._active_leaves)
            self.light()
        else:
            woken = np.empty(0, dtype=np.int64)
        core_timebins.start_steps(active, now, self.levels, s["time_bin"], s["tick_start"], s["tick_end"])
        sim.profile.lap("timesteps", clock)
        self._kick(active, +1)  # opening half kicks of the next steps
        if woken.size:
            # a woken particle's step was cut short: take back its opening kick, give the shorter one, and
            # move it to where that kick's drift would have taken it
            before = s["velocity"][woken]
            self._kick(woken, -1, woken_end - s["tick_start"][woken])
            self._kick(woken, +1)
            clock = wallclock.perf_counter()
            core_timebins.shift_woken(woken, s["position"], s["velocity"], before, s["tick_start"], now, tick,
                                      sim.box_lower, sim.period)
            sim.profile.lap("drift", clock)

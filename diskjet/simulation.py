"""The Simulation: the particle state, the physics pieces and the integrator that a script drives.

A Simulation holds

- the particle state ``sim.state`` (:class:`diskjet.state.State`: named float64
  arrays in code units, with a registry of what each holds);
- an open list of physics pieces ``sim.pieces`` (:class:`diskjet.physics.base.PhysicsPiece`):
  hydrodynamics (:class:`diskjet.Hydro`, always first when present), sinks,
  self-gravity, the magnetic push, boundaries, cooling ..., each adding its
  term through the same hooks;
- an integrator ``sim.integrator`` (:mod:`diskjet.integrators`): the global
  kick-drift-kick leapfrog, or block time steps with ``TimeStepping(block=True)``.

One force evaluation, :meth:`Simulation.compute_forces`, serves every
integrator: it clears the accelerations of the particles it covers and calls
each piece's ``accelerate`` in order.  Only the pieces a scene switched on
run, and only their arrays exist.  Nothing Python-level runs per particle
inside the step loop: every pass is a compiled ``prange`` loop.
``Simulation.profile`` keeps the wall time of every pass
(:mod:`diskjet.profiling`).
"""
import copy
import time as wallclock

import numpy as np

from . import guards
from .core import integrate as core_integrate
from .core.tree import morton_order
from .errors import SimulationError
from .integrators import make_integrator
from .io.checkpoint import read_checkpoint, restore, write_checkpoint
from .particles import Particles
from .physics.base import ForceRequest, PhysicsPiece
from .physics.boundary import OpenBoundary, PeriodicBox
from .physics.hydro import Hydro
from .profiling import PassTimer
from .state import LeadingRows, State, drop_rows
from .timestepping import TimeStepping
from .units import UnitSystem

#: Largest work array of :meth:`Simulation.reorder` that permutes whole rows (bytes): row by row takes half the
#: time of column by column, whose work array is a third of the size (N = 1e6 disks permute column by column).
ROW_PERMUTATION_BYTES = 16 * 2**20

__all__ = ["Simulation", "SimulationError", "TimeStepping"]


class Simulation:
    """A particle simulation that a script can drive.

    Parameters
    ----------
    particles : Particles
        Initial conditions (copied into the simulation's unit system).
    units : UnitSystem, optional
        Code units (default: the particles' units).
    hydro : Hydro or None
        Gas dynamics; None runs no SPH pass at all.
    boundary : PeriodicBox, OpenBoundary or None
        Periodic box or escape sphere; None is open space.
    timestepping : TimeStepping or None
        Step control and the choice of integrator (default ``TimeStepping()``).
    central_mass, self_gravity, field : PhysicsPiece or None
        Shorthand for the sinks, self-gravity and magnetic push (:class:`diskjet.CentralMass`,
        :class:`diskjet.SelfGravity`, :class:`diskjet.Lorentz`).
    pieces : list of PhysicsPiece, optional
        Further pieces (cooling, a mass supply, one of your own), called after the
        shorthand ones in the order given.  A :class:`Hydro` among them takes the
        place of ``hydro=``.

    Examples
    --------
    A uniform periodic box of isothermal gas:

    >>> import numpy as np, astropy.units as u, diskjet
    >>> g = (np.arange(8) + 0.5) / 8
    >>> pos = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3) * u.pc
    >>> particles = diskjet.Particles(position=pos, velocity=np.zeros(pos.shape) * u.km / u.s,
    ...                               mass=1 * u.M_sun)
    >>> sim = diskjet.Simulation(particles, units=diskjet.UnitSystem(length=u.pc, mass=u.M_sun),
    ...     hydro=diskjet.Hydro(eos=diskjet.Isothermal(sound_speed=1 * u.km / u.s)),
    ...     boundary=diskjet.PeriodicBox(lower=[0, 0, 0] * u.pc, upper=[1, 1, 1] * u.pc))
    >>> sim.evolve(t_end=0.1 * u.Myr)
    >>> round(float(sim.time.to_value(u.Myr)), 6)
    0.1
    >>> sim.particles.density.unit.physical_type
    PhysicalType('mass density')
    """

    def __init__(self, particles, units=None, hydro=None, boundary=None, timestepping=None,
                 central_mass=None, self_gravity=None, field=None, pieces=None):
        if not isinstance(particles, Particles):
            raise TypeError(f"particles must be diskjet.Particles, got {type(particles).__name__}")
        self.units = units if units is not None else particles.units
        if not isinstance(self.units, UnitSystem):
            raise TypeError(f"units must be a diskjet.UnitSystem, got {self.units!r}")
        extra = list(pieces) if pieces is not None else []
        for k, piece in enumerate(extra):
            if not isinstance(piece, PhysicsPiece):
                raise TypeError(f"pieces[{k}] must be a diskjet physics piece, got {piece!r}")
        given_hydro = [piece for piece in extra if isinstance(piece, Hydro)]
        if given_hydro:
            if hydro is not None or len(given_hydro) > 1:
                raise ValueError("give one Hydro: either hydro= or one Hydro in pieces=")
            hydro = given_hydro[0]
            extra = [piece for piece in extra if piece is not hydro]
        if hydro is not None and not isinstance(hydro, Hydro):
            raise TypeError(f"hydro must be diskjet.Hydro or None, got {hydro!r}")
        if boundary is not None and not isinstance(boundary, (PeriodicBox, OpenBoundary)):
            raise TypeError(f"boundary must be diskjet.PeriodicBox, diskjet.OpenBoundary or None, got {boundary!r}")
        if hydro is not None and hydro.bound:
            hydro = copy.copy(hydro)  # its passes keep per-simulation work arrays
        self.hydro = hydro
        self.boundary = boundary
        self.central_mass = central_mass
        self.self_gravity = self_gravity
        self.field = field
        self._pieces = [hydro] if hydro is not None else []
        open_boundary = boundary if isinstance(boundary, OpenBoundary) else None
        for keyword, piece in (("central_mass", central_mass), ("self_gravity", self_gravity), ("field", field),
                               ("boundary", open_boundary)):
            if piece is None:
                continue
            if not isinstance(piece, PhysicsPiece):
                raise TypeError(f"{keyword} must be a diskjet physics piece or None, got {piece!r}")
            self._pieces.append(piece)
        self._pieces += extra
        self.timestepping = timestepping if timestepping is not None else TimeStepping()
        if not isinstance(self.timestepping, TimeStepping):
            raise TypeError(f"timestepping must be diskjet.TimeStepping or None, got {self.timestepping!r}")

        self._state = State(particles.to_units(self.units))
        del particles  # a caller's temporary initial conditions are freed before the pieces allocate their arrays
        self.n = self._state.n
        self._next_id = int(self._state["ids"].max()) + 1 if self.n else 0
        self._time = 0.0
        self.steps_taken = 0
        self.particle_updates = 0
        self.wall_time = 0.0
        #: smallest and largest step taken since the last take_step_range() (code units)
        self.step_range = [np.inf, 0.0]
        #: the neighbour tree of the last hydro pass (:class:`diskjet.core.tree.Tree`), or None
        self.tree = None
        #: Morton keys of the last sort (:meth:`reorder`), or None
        self.sort_keys = None
        #: what the force evaluation in progress covers (:class:`diskjet.physics.base.ForceRequest`)
        self.evaluation = None
        self._every_row = LeadingRows(lambda size: np.arange(size, dtype=np.int64))
        self._active = self._every_row(self.n)
        self._active_mask = None
        self._stepping = False  # inside a step of the integrator (pieces' hooks run)
        self._schedule = None  # [rows, t_end, index of the step's first row] of the evolve in progress, code time
        #: seconds spent in each pass (:class:`diskjet.profiling.PassTimer`)
        self.profile = PassTimer()

        if isinstance(boundary, PeriodicBox):
            self._box_lower, self._period = boundary.code(self.units)
            position = self._state["position"]
            core_integrate.drift(position, np.zeros_like(position), 0.0, self._box_lower, self._period)
        else:
            self._box_lower, self._period = np.zeros(3), np.zeros(3)
        self._periodic = bool(np.any(self._period > 0))

        self.timestep_code = self.timestepping.code(self.units)
        self._state.declare("acceleration")
        for piece in self._pieces:
            piece.bind(self)
        #: the time integrator (:mod:`diskjet.integrators`), chosen by ``TimeStepping.block``
        self.integrator = make_integrator(self)
        self._initialised = False

    # -------------------------------------------------------------- accessors
    @property
    def particles(self):
        """The live particle state, with Quantity accessors (:class:`Particles`)."""
        return Particles.view(self._state, self.units)

    @property
    def time(self):
        """Simulated time, Quantity [time]."""
        return self.units.to_physical(self._time, "time")

    @property
    def time_code(self):
        """Simulated time in code units (float)."""
        return self._time

    def set_time(self, time_code):
        """Set the simulated time [code time] (integrators, checkpoints)."""
        self._time = float(time_code)

    @property
    def evolves_energy(self):
        """Whether the internal energy is integrated (hydro with an adiabatic EOS)."""
        return self.hydro is not None and self.hydro.evolves_energy

    @property
    def kinetic_energy(self):
        """Total kinetic energy, Quantity [energy]."""
        s = self._state
        return self.units.to_physical(0.5 * float(np.sum(s["mass"][:, None] * s["velocity"] ** 2)), "energy")

    @property
    def thermal_energy(self):
        """Total thermal energy ``sum m u`` (adiabatic runs; 0 otherwise), Quantity [energy]."""
        s = self._state
        if "internal_energy" not in s or not self.evolves_energy:
            return self.units.to_physical(0.0, "energy")
        return self.units.to_physical(float(np.sum(s["mass"] * s["internal_energy"])), "energy")

    @property
    def total_energy(self):
        """Kinetic plus thermal energy, Quantity [energy]."""
        return self.kinetic_energy + self.thermal_energy

    @property
    def potential_energy(self):
        """Potential energy of the pieces (gravity) at the current positions, Quantity [energy]."""
        self.initialise()
        return self.units.to_physical(self.potential_energy_code(), "energy")

    def potential_energy_code(self):
        """Potential energy of the pieces at the last force evaluation, code units (float)."""
        return float(sum(piece.potential_energy(self) for piece in self._pieces))

    @property
    def momentum(self):
        """Total linear momentum, Quantity [momentum] (3,)."""
        s = self._state
        return self.units.to_physical(np.sum(s["mass"][:, None] * s["velocity"], axis=0), "momentum")

    @property
    def timestep(self):
        """The step the next call to :meth:`step` will take, Quantity [time]."""
        self.initialise()
        return self.units.to_physical(self.integrator.next_step(), "time")

    # ------------------------------------------------------ the public state
    @property
    def state(self):
        """The particle state: named arrays in code units (:class:`diskjet.state.State`)."""
        return self._state

    @property
    def active(self):
        """Rows of the particles the passes update now (every row, except inside a block-step substep)."""
        return self._active

    @property
    def active_mask(self):
        """Boolean (N,) form of :attr:`active`, or None when every particle is active."""
        return self._active_mask

    def set_active(self, rows, mask=None):
        """Make the particles ``rows`` (int64 array) the active ones; ``mask`` is its boolean (N,) form or None."""
        self._active = rows
        self._active_mask = mask

    @property
    def next_id(self):
        """The id that the next particle added (:meth:`add_particles`) gets (int)."""
        return self._next_id

    @property
    def pieces(self):
        """The physics pieces, in the order their hooks are called (tuple)."""
        return tuple(self._pieces)

    @property
    def box_lower(self):
        """Lower corner of the periodic box, code lengths (3,) (zeros in open space)."""
        return self._box_lower

    @property
    def period(self):
        """Period of the box along each axis, code lengths (3,) (0: not periodic)."""
        return self._period

    @property
    def periodic(self):
        """Whether any axis is periodic."""
        return self._periodic

    @property
    def initialised(self):
        """Whether the first forces and the first step have been computed."""
        return self._initialised

    # ------------------------------------------------ particles in and out
    def reorder(self):
        """Sort every per-particle array along the Morton curve; return (and keep as ``sort_keys``) the keys."""
        self.sort_keys = None  # the last sort's keys go before the new ones are made
        order, keys = morton_order(self._state["position"])
        if order is not None:  # None: in order already (remove_particles keeps a sorted state sorted)
            self._take_rows(order)
        self.sort_keys = keys
        return keys

    def _take_rows(self, rows):
        """``values = values[rows]`` for every state array, in place (``rows``: a permutation, int64)."""
        m = rows.size
        arrays = list(self._state.values())
        # one work array for every permutation, freed when they are done (the tree built next needs the room), read
        # as float64 or int64: the rows of the widest array while that is small, else m values, a column at a time
        width = max((values.shape[1] for values in arrays if values.ndim == 2), default=1)
        by_rows = 8 * width * m <= ROW_PERMUTATION_BYTES
        scratch = np.empty(m * width if by_rows else m)
        line = scratch[:m]
        for values in arrays:
            if values.ndim == 2 and by_rows:  # (N, 3), or one column triple per sink (block steps)
                core_integrate.permute_rows(values, rows, scratch[:m * values.shape[1]].reshape(m, values.shape[1]))
            elif values.ndim == 2:
                core_integrate.permute_columns(values, rows, line)
            elif values.dtype == np.int64:
                core_integrate.permute_scalar(values, rows, line.view(np.int64))
            else:
                core_integrate.permute_scalar(values, rows, line)

    def remove_particles(self, remove):
        """Drop the particles where the boolean (N,) mask ``remove`` is True from every state array.

        Pieces that take particles away (accretion onto a sink, escape) call
        this after doing their bookkeeping; ids of the others are unchanged.
        The others keep their order, in place: each array becomes a view of
        the rows kept (:func:`diskjet.state.drop_rows`; nothing is
        allocated).  A state that :meth:`reorder` sorted keeps the last sort's
        keys of the survivors (``sort_keys``), and ``tree`` the particles left
        (:meth:`Tree.drop_rows <diskjet.core.tree.Tree.drop_rows>`; None where
        a leaf would be left empty): block steps go on with that order and
        tree, or build a tree on those keys, without sorting again.
        """
        self.remove_rows(np.flatnonzero(np.asarray(remove, dtype=bool)))

    def remove_rows(self, removed):
        """Drop the particles of the rows ``removed`` (int64, ascending, each once) from every state array.

        As :meth:`remove_particles`, for a piece that knows the few rows it takes
        (no mask of N to make and scan).
        """
        if removed.size == 0:
            return
        s = self._state
        n = self.n
        if removed[0] < 0 or removed[-1] >= n or (removed.size > 1 and np.any(removed[1:] <= removed[:-1])):
            raise ValueError(f"remove_rows needs rows in 0 .. {n - 1}, ascending and each once; got "
                             f"{removed[:5].tolist()}{' ...' if removed.size > 5 else ''} ({removed.size} rows)")
        m = n - removed.size
        keys = self.sort_keys
        for name in list(s):
            values = s[name]
            if values.size and m > 0:  # not (N, 0), a column per sink with no sink, and not every row removed
                if not values.flags.c_contiguous:
                    values = np.ascontiguousarray(values)
                s[name] = drop_rows(values, removed)
            else:
                s[name] = values[:m]
        if keys is not None and keys.size == n and m > 0:
            self.sort_keys = drop_rows(keys, removed)
        else:
            self.sort_keys = None
        tree = self.tree
        self._resized()
        if tree is not None and m > 0 and tree.drop_rows(removed):
            self.tree = tree  # its boxes still bound the particles left: no new topology at each accretion event

    def add_particles(self, position, velocity, mass, **arrays):
        """Append particles to the state (code units); return their new ids (int64).

        Parameters
        ----------
        position, velocity : array (k, 3) [code length, code velocity]
        mass : array (k,) or float [code mass]
        **arrays
            Values of other state arrays for the new rows (e.g. ``smoothing_length``,
            ``internal_energy``, ``charge_to_mass``), each (k,) or (k, 3) or a float.
            Every array of the state that is not given starts at 0 for them, except
            those the integrator sets.

        Notes
        -----
        Called by a piece inside a step (from ``after_drift``, e.g. a mass supply),
        the new particles join the force evaluation that follows (block steps: they
        start a step of their own in the current substep).  Called between steps,
        the next step first evaluates the forces of every particle again.
        """
        position = np.ascontiguousarray(position, dtype=np.float64).reshape(-1, 3)
        k = position.shape[0]
        if k == 0:
            return np.zeros(0, dtype=np.int64)
        values = dict(arrays, position=position, velocity=velocity, mass=mass)
        unknown = sorted(set(values) - set(self._state) - {"ids"})
        if unknown:
            raise ValueError(f"add_particles: the state has no array {', '.join(map(repr, unknown))}; it holds "
                             f"{', '.join(sorted(self._state))}")
        if "smoothing_length" in self._state and "smoothing_length" not in values:
            raise ValueError("add_particles: give smoothing_length= for the new particles (a first guess; the "
                             "density pass iterates it)")
        ids = np.arange(self._next_id, self._next_id + k, dtype=np.int64)
        values["ids"] = ids
        s = self._state
        rows = {}
        for name, old in s.items():  # every row checked before the state changes
            new = rows[name] = np.zeros((k,) + old.shape[1:], dtype=old.dtype)
            if name in values:
                try:
                    new[...] = np.asarray(values[name], dtype=old.dtype)
                except ValueError as error:
                    raise ValueError(f"add_particles: {name} must be one value or {new.shape}: {error}") from None
                if not np.all(np.isfinite(new)):
                    raise ValueError(f"add_particles: {name} of the new particles is not finite")
        for name, new in rows.items():
            s[name] = np.concatenate([s[name], new])
        self._next_id += k
        self._resized()
        if self._stepping:
            self.integrator.added_particles(k)
        else:
            self._initialised = False
        return ids

    def replace_state(self, arrays):
        """Replace every state array by ``arrays`` (name -> array; checkpoints and rollbacks)."""
        specs = self._state.specs
        self._state.clear()
        self._state.update(arrays)
        self._state.specs = specs
        for spec in specs.values():  # e.g. from a checkpoint written before a piece declared an array
            self._state.declare(spec)
        self._resized()
        if self.n:
            self._next_id = max(self._next_id, int(self._state["ids"].max()) + 1)

    def _resized(self):
        # work arrays and the active set follow the number of particles
        self.n = self._state.n
        self._active = self._every_row(self.n)
        self._active_mask = None
        self.tree = None
        for piece in self._pieces:
            piece.resized(self)

    # ------------------------------------------------------------ the forces
    def compute_forces(self, request):
        """One force evaluation: clear the accelerations it covers, then each piece's ``accelerate`` in order.

        Parameters
        ----------
        request : ForceRequest
            The velocity and energy to evaluate at, and which particles (every
            one, or a block-step substep's active ones with the tree ready).
        """
        acceleration = self._state["acceleration"]
        if request.mask is None:
            acceleration[...] = 0.0
        else:
            acceleration[self._active] = 0.0
        threads = request.threads
        self.evaluation = request
        try:
            clock = wallclock.perf_counter()
            for piece in self._pieces:
                if threads is not None and piece is not self.hydro:  # the hydro passes switch for themselves
                    threads.heavy() if piece.heavy_pass else threads.light()
                piece.accelerate(self, request.velocity)
                clock = (wallclock.perf_counter() if piece.times_itself
                         else self.profile.lap(piece.profile_name, clock))
        finally:
            self.evaluation = None

    def initialise(self):
        """First forces (every particle, at the initial state) and the first step, if not done yet."""
        if self._initialised:
            return
        s = self._state
        u_now = s.get("internal_energy", self.hydro.passes.no_energy) if self.hydro is not None else None
        self.compute_forces(ForceRequest(s["velocity"], u_now, 0.0, step_tick=self.integrator.step_tick))
        self.integrator.initialise()
        self._initialised = True

    def restore_progress(self, time, dt_next, initialised, steps_taken, particle_updates, wall_time, step_range,
                         next_id=None):
        """Put back the clock and counters of a saved state (checkpoints, rollbacks); times in code units.

        ``next_id`` is the id the next added particle gets (None: one above the highest id present).
        """
        if next_id is not None:
            self._next_id = max(int(next_id), int(self._state["ids"].max()) + 1 if self.n else 0)
        self.set_time(time)
        self.integrator.set_next_step(dt_next)
        self.mark_initialised(initialised)
        self.steps_taken = steps_taken
        self.particle_updates = particle_updates
        self.wall_time = wall_time
        self.step_range = list(step_range)

    def mark_initialised(self, initialised):
        """Checkpoints: whether the restored state already holds its first forces and step."""
        self._initialised = bool(initialised)

    # ------------------------------------------------------------- stepping
    def step(self, dt=None):
        """Advance by one step of the integrator (block steps: one cycle, which ends with every particle synchronised).

        Parameters
        ----------
        dt : Quantity [time], optional
            Step to take (default: the step from the time-step criteria).
        """
        started = wallclock.perf_counter()
        self.initialise()
        dt_code = self.integrator.next_step() if dt is None else _positive_step(
            self.units.to_code(dt, "time", "dt"), dt)
        self._take_step(dt_code)
        self.wall_time += wallclock.perf_counter() - started

    def _take_step(self, dt_code, pauses=0, on_pause=None):
        self._stepping = True
        try:
            if pauses:
                self.integrator.step(dt_code, pauses, on_pause)
            else:
                self.integrator.step(dt_code)
        finally:
            self._stepping = False
        if not self._initialised:  # particles were added between steps by a callback
            self.initialise()

    def take_step_range(self):
        """Smallest and largest step (code units) taken since the previous call, and start afresh.

        Both are NaN when no step was taken.
        """
        low, high = self.step_range
        self.step_range = [np.inf, 0.0]
        return (low, high) if high > 0.0 else (np.nan, np.nan)

    def check_finite(self, rows=None):
        """Raise :class:`SimulationError` if a state value is not finite (``rows``: only those particles)."""
        guards.check_finite(self, rows)

    # ---------------------------------------------------------- checkpoints
    def save_checkpoint(self, path, scene_text=None):
        """Write the complete state to ``path`` (a ``.npz`` file, written atomically).

        A simulation restored from it continues bitwise identically to the
        uninterrupted run (same thread count; the passes do no cross-thread
        reductions, so in practice any thread count).
        """
        self.initialise()
        write_checkpoint(self, path, scene_text=scene_text)

    def load_checkpoint(self, path):
        """Replace this simulation's state by a checkpoint written by one built the same way."""
        restore(self, *read_checkpoint(path))
        return self

    def evolve(self, t_end, dt=None, progress=False, callback=None, rows=None, on_row=None):
        """Integrate until ``t_end`` (the last step is shortened to land on it exactly).

        Parameters
        ----------
        t_end : Quantity [time]
            Absolute simulated time to reach.
        dt : Quantity [time], optional
            Fixed step (default: the time-step criteria).
        progress : bool or tqdm-like
            Show a progress bar (simulated time, steps, particle updates per second).
        callback : callable, optional
            Called as ``callback(sim)`` after every step.
        rows : Quantity [time] (k,), optional
            Increasing times from now to before ``t_end`` at which ``on_row(sim)``
            is called (diagnostics rows).  Global steps land on each.  Block steps
            land on a row or run one cycle across several evenly spaced ones,
            where the particles' steps allow: the cycle is then a power of two
            times the rows' spacing and the rows fall on ticks of it, where it
            pauses.  A block-step cycle is planned at the end of the one before,
            fitted to the rows (:meth:`fit_step`): where the particles' desired
            steps allow, it is longer than the cycle their shortest step
            proposes, to land on a row or run across several (the first cycle of
            a call was planned before its rows were known and goes as far as
            the proposal).  At a row inside a cycle :attr:`synchronised` is False and
            ``state["velocity"]`` (and ``state["internal_energy"]``) hold each
            particle's value predicted to the row's time, to first order in its
            own step; ``on_row`` must not change the state.  Where the
            particles' steps are shorter than the rows' spacing, the cycles
            land on each row.
        on_row : callable, optional
            Called as ``on_row(sim)`` at each of ``rows`` (required with them).
        """
        target = self.units.to_code(t_end, "time", "t_end")
        fixed = None if dt is None else _positive_step(self.units.to_code(dt, "time", "dt"), dt)
        marks = self._row_times(rows, on_row, target)
        self._schedule = [marks, target, 0] if fixed is None else None
        try:
            self._evolve(target, fixed, marks, progress, callback, on_row)
        finally:
            self._schedule = None

    def _evolve(self, target, fixed, marks, progress, callback, on_row):
        self.initialise()
        bar = _progress_bar(progress, self, target)
        started = wallclock.perf_counter()
        updates0 = self.particle_updates
        row = 0  # the next of marks
        try:
            while True:
                goal = marks[row] if row < len(marks) else target
                if self._reached(goal):
                    if row == len(marks):
                        break
                    on_row(self)  # landed on it
                    row += 1
                    continue
                step_start = wallclock.perf_counter()
                if fixed is None:
                    self._schedule[2] = row
                    # a step planned inside this evolve is fitted already (fit_step), and fits to itself here;
                    # one planned before it (the first) goes as far as it proposes
                    step = self.integrator.next_step()
                    step, pauses, goal = self._fit(step, step, marks[row:], target)
                else:
                    pauses, remaining = 0, goal - self._time
                    step = remaining if fixed >= remaining * (1 - 1e-12) else fixed
                if pauses:
                    clock = [step_start]
                    paused = iter(marks[row:row + pauses])

                    def pause():
                        now = wallclock.perf_counter()
                        self.wall_time += now - clock[0]  # a row's rate counts the stepping up to it
                        ticked = self._time
                        self._time = next(paused)  # the row's own time (the tick's differs in the last bits)
                        try:
                            on_row(self)
                        finally:
                            self._time = ticked
                        clock[0] = wallclock.perf_counter()

                    self._take_step(step, pauses, pause)
                    row += pauses
                    step_start = clock[0]
                else:
                    self._take_step(step)
                self.wall_time += wallclock.perf_counter() - step_start
                if callback is not None:
                    callback(self)
                if bar is not None:
                    elapsed = max(wallclock.perf_counter() - started, 1e-9)
                    bar.n = min(self._time, target)
                    bar.set_postfix(steps=self.steps_taken,
                                    updates_per_s=f"{(self.particle_updates - updates0) / elapsed:.3g}",
                                    refresh=False)
                    bar.refresh()
        finally:
            if bar is not None and bar is not progress:
                bar.close()

    def _row_times(self, rows, on_row, target):
        """``rows`` of :meth:`evolve` in code time (a list), checked."""
        if rows is None:
            if on_row is not None:
                raise ValueError("evolve: on_row is given without rows (the times to call it at)")
            return []
        if on_row is None or not callable(on_row):
            raise ValueError(f"evolve: rows need on_row, a function to call at each, got {on_row!r}")
        marks = np.atleast_1d(self.units.to_code(rows, "time", "rows")).astype(np.float64).tolist()
        if marks and not (np.all(np.diff(marks) > 0) and marks[0] >= self._time * (1 - 1e-14)
                          and marks[-1] < target):
            raise ValueError(f"evolve: rows must increase from the current time (t = {self.time}) to before "
                             f"t_end = {target * self.units.unit('time')}, got {rows}")
        return marks

    def fit_step(self, step, longest):
        """The step to take next toward the rows and the end of the :meth:`evolve` in progress [code time].

        For an integrator that plans its next step at the end of the last one
        (block steps: a cycle's bins): ``step`` is the step its criteria propose
        and ``longest`` (at least ``step``) the longest they allow.  Returns the
        step ``evolve`` will take from the Simulation's time: one that lands on
        the next row, runs across several evenly spaced rows or lands on
        ``t_end`` where ``longest`` reaches them, else ``step`` (or half the way
        to the next row, to avoid a tiny last step).  Outside ``evolve``, or at
        its end, ``step``.
        """
        if self._schedule is None:
            return step
        marks, target, row = self._schedule
        while row < len(marks) and self._reached(marks[row]):  # the rows this step paused at or lands on
            row += 1
        if row == len(marks) and self._reached(target):
            return step
        return self._fit(step, longest, marks[row:], target)[0]

    def _reached(self, mark):
        # the test of evolve's loop: a row or end this close to the time is landed on
        return not (self._time < mark * (1 - 1e-14) and mark - self._time > 1e-300)

    def _fit(self, step, longest, ahead, target):
        """A proposed ``step`` (allowed up to ``longest``) toward the rows ``ahead`` and ``target``: the step,
        the rows it pauses at inside it and where it ends (code time)."""
        pauses, goal = self._rows_within(longest, ahead, target)
        remaining = goal - self._time
        if longest >= remaining * (1 - 1e-12):
            step = remaining
        elif step > 0.5 * remaining:
            step = 0.5 * remaining  # avoid a tiny last step
        return step, pauses, goal

    def _rows_within(self, step, ahead, target):
        """How many rows of ``ahead`` one step may pause at, and where it then ends (code time).

        From a row's time (the rows' spacing behind), a step whose length
        reaches several evenly spaced rows runs across the largest power of two
        of them that fits (with ``target`` as the row after the last); else it
        ends at the next row, as a step does that lands on each.
        """
        goal = ahead[0] if ahead else target
        limit = self.integrator.max_pauses
        if not ahead or not limit or step < (goal - self._time) * (1 - 1e-12):
            return 0, goal
        ends = ahead + [target]
        spacing = ends[0] - self._time
        count = 1
        while (2 * count <= len(ends) and 2 * count - 1 <= limit
               and ends[2 * count - 1] - self._time <= step * (1 + 1e-12)
               and all(abs(ends[j] - self._time - (j + 1) * spacing) <= 1e-9 * (j + 1) * spacing
                       for j in range(count, 2 * count))):
            count *= 2
        return count - 1, ends[count - 1]

    @property
    def synchronised(self):
        """Whether every particle is at the Simulation's time (False inside a step: a piece's hooks, a row of
        :meth:`evolve` inside a block-step cycle)."""
        return not self._stepping

    def __repr__(self):
        pieces = [f"hydro={self.hydro!r}" if self.hydro else "hydro=None",
                  f"boundary={self.boundary!r}" if self.boundary else "boundary=None"]
        return f"<Simulation: {self.n} particles at t = {self.time:.6g}, {', '.join(pieces)}>"


def _positive_step(code, given):
    # a step that does not move time forward is a user error, not a time-step collapse
    if not code > 0.0:
        raise ValueError(f"dt must be a positive time, got {given}")
    return code


def _progress_bar(progress, sim, target):
    if not progress:
        return None
    if progress is not True:
        return progress
    from tqdm.auto import tqdm

    unit = sim.units.time
    return tqdm(total=target, initial=sim.time_code, unit="t",
                bar_format="{l_bar}{bar}| t={n:.4g}/{total:.4g} [" + f"x {unit:.4g}" + "] {elapsed}<{remaining}{postfix}")

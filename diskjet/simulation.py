"""The Simulation: owns the particle state, the physics pieces and the integrator.

The state is a dict of float64 arrays in code units.  Each step is a
kick-drift-kick leapfrog::

    v_half = v + a dt/2                     (u likewise, adiabatic runs)
    x     += v_half dt
    (Morton reorder, tree, density, EOS, forces at x with the predicted v_half + a dt/2)
    v      = v_half + a_new dt/2

Only the passes the scene switched on run, and only their arrays exist: with
``hydro=None`` there is no tree, density or force pass; an isothermal run has
no energy equation; a run without viscosity has no alpha array.  Nothing
Python-level runs per particle inside the step loop: every pass is a compiled
``prange`` loop.  With ``TimeStepping(block=True)`` each particle steps in a
power-of-two bin of its own criteria instead (:mod:`diskjet.blocksteps`), and
``Simulation.profile`` keeps the wall time of every pass
(:mod:`diskjet.profiling`).
"""
import math
import time as wallclock

import astropy.units as u
import numpy as np

from .core import density as core_density
from .core import eos as core_eos
from .core import forces as core_forces
from .core import guards as core_guards
from .core import integrate as core_integrate
from .core.kernels import neighbour_number
from .core.tree import Tree, sort_order
from .errors import SimulationError
from .particles import Particles
from .physics.base import PhysicsPiece
from .physics.boundary import OpenBoundary, PeriodicBox
from .physics.hydro import Hydro
from .profiling import PassTimer
from .timestepping import TimeStepping
from .units import UnitSystem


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
    boundary : PeriodicBox or None
        Periodic box; None is open space.
    timestepping : TimeStepping or None
        Step control (default ``TimeStepping()``).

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
                 central_mass=None, self_gravity=None, field=None):
        if not isinstance(particles, Particles):
            raise TypeError(f"particles must be diskjet.Particles, got {type(particles).__name__}")
        self.units = units if units is not None else particles.units
        if not isinstance(self.units, UnitSystem):
            raise TypeError(f"units must be a diskjet.UnitSystem, got {self.units!r}")
        if hydro is not None and not isinstance(hydro, Hydro):
            raise TypeError(f"hydro must be diskjet.Hydro or None, got {hydro!r}")
        if boundary is not None and not isinstance(boundary, (PeriodicBox, OpenBoundary)):
            raise TypeError(f"boundary must be diskjet.PeriodicBox, diskjet.OpenBoundary or None, got {boundary!r}")
        self.hydro = hydro
        self.boundary = boundary
        self.central_mass = central_mass
        self.self_gravity = self_gravity
        self.field = field
        self._pieces = []
        open_boundary = boundary if isinstance(boundary, OpenBoundary) else None
        for keyword, piece in (("central_mass", central_mass), ("self_gravity", self_gravity), ("field", field),
                               ("boundary", open_boundary)):
            if piece is None:
                continue
            if not isinstance(piece, PhysicsPiece):
                raise TypeError(f"{keyword} must be a diskjet physics piece or None, got {piece!r}")
            self._pieces.append(piece)
        self.timestepping = timestepping if timestepping is not None else TimeStepping()
        if not isinstance(self.timestepping, TimeStepping):
            raise TypeError(f"timestepping must be diskjet.TimeStepping or None, got {self.timestepping!r}")

        arrays = particles.to_units(self.units)
        n = arrays["mass"].size
        self.n = n
        self._state = arrays
        self._time = 0.0
        self.steps_taken = 0
        self.particle_updates = 0
        self.wall_time = 0.0
        # smallest and largest step taken since the last take_step_range() (code units)
        self.step_range = [np.inf, 0.0]
        self._dt_next = None
        self.tree = None
        self._active = np.arange(n, dtype=np.int64)
        # block steps: which particles the passes update (None: all of them)
        self._active_mask = None
        self._all_particles = np.zeros(0, dtype=np.bool_)  # the passes' "every particle" mask
        self._block = None
        self._wants_zeta = False  # self-gravity's grad-h term needs zeta/Omega from the density pass
        self._gravity_pairs = None  # self-gravity whose softened pairs the hydro force pass adds
        #: seconds spent in each pass (:class:`diskjet.profiling.PassTimer`)
        self.profile = PassTimer()

        if isinstance(boundary, PeriodicBox):
            self._box_lower, self._period = boundary.code(self.units)
            core_integrate.drift(arrays["position"], np.zeros_like(arrays["position"]), 0.0,
                                 self._box_lower, self._period)
        else:
            self._box_lower, self._period = np.zeros(3), np.zeros(3)
        self._periodic = bool(np.any(self._period > 0))

        self.timestep_code = self._timestep_code()
        arrays["acceleration"] = np.zeros((n, 3))
        if hydro is not None:
            self._setup_hydro(arrays, n)
        for piece in self._pieces:
            piece.bind(self)
        if self.timestepping.block:
            from .blocksteps import BlockSteps

            self._block = BlockSteps(self)
        self._initialised = False

    # ---------------------------------------------------------------- set-up
    def _timestep_code(self):
        ts = self.timestepping
        to = self.units.to_code
        return {
            "courant": ts.courant,
            "force": ts.force,
            "growth": ts.growth,
            "max": to(ts.max_step, "time", "TimeStepping.max_step") if ts.max_step is not None else np.inf,
            "fixed": to(ts.fixed_step, "time", "TimeStepping.fixed_step") if ts.fixed_step is not None else None,
            "min": to(ts.min_step, "time", "TimeStepping.min_step") if ts.min_step is not None else 0.0,
            "collapse": ts.collapse_factor,
        }

    def _setup_hydro(self, arrays, n):
        hydro = self.hydro
        self._eos_kind, self._eos_params = hydro.eos.code(self.units)
        self._energy_on = hydro.evolves_energy
        if self._energy_on and "internal_energy" not in arrays:
            raise ValueError("an adiabatic EOS evolves the internal energy: give Particles(internal_energy=...)")
        if self._energy_on and np.any(arrays["internal_energy"] < 0):
            bad = np.nonzero(arrays["internal_energy"] < 0)[0][:10]
            raise ValueError(f"internal_energy must be non-negative; particle(s) {bad.tolist()} are negative")
        needed = neighbour_number(hydro.kernel_id, hydro.h_fact)
        if n < needed:
            # with fewer particles than neighbours no smoothing length satisfies rho = m (h_fact / h)^3
            raise ValueError(f"Hydro with the {hydro.kernel} kernel and h_fact = {hydro.h_fact:.4g} needs at least "
                             f"{math.ceil(needed)} particles (its neighbour number), got {n}")
        for name in ("density", "omega", "div_v", "pressure", "sound_speed", "support_radius"):
            arrays[name] = np.zeros(n)
        arrays["n_neighbours"] = np.zeros(n, dtype=np.int64)
        arrays["status"] = np.zeros(n, dtype=np.int64)
        arrays["vsig_max"] = np.zeros(n)
        arrays["velocity_predicted"] = np.zeros((n, 3))
        if self._energy_on:
            arrays["du_dt"] = np.zeros(n)
            arrays["internal_energy_predicted"] = np.zeros(n)
        visc = hydro.viscosity
        self._viscosity_on = visc is not None
        if visc is not None and visc.switch is not None:
            arrays["alpha"] = np.full(n, visc.alpha_min)
        self._disk_viscosity = visc is not None and visc.switch == "shakura_sunyaev"
        if self._disk_viscosity and self.central_mass is None:
            raise ValueError("ArtificialViscosity(switch='shakura_sunyaev') measures H = c_s / Omega_K about the "
                             "central mass: give the Simulation a central_mass=CentralMass(...)")
        self._alpha_constant = visc.alpha if visc is not None else 0.0
        self._beta = visc.beta if visc is not None else 0.0
        self._all_pairs = bool(visc is not None and (visc.all_pairs or self._disk_viscosity))
        self._conductivity_alpha = hydro.conductivity.alpha_u if hydro.conductivity is not None else 0.0
        self._no_alpha = np.zeros(1)
        self._no_energy = np.zeros(1)
        self._no_zeta = np.zeros(0)  # no self-gravity grad-h term: the density pass skips it
        self._scratch_vector = np.empty((n, 3))
        self._scratch_scalar = np.empty(n)
        self._scratch_int = np.empty(n, dtype=np.int64)
        self._dt_particles = np.empty(n)
        self.tree = None

    # -------------------------------------------------------------- accessors
    @property
    def particles(self):
        """The live particle state, with Quantity accessors (:class:`Particles`)."""
        return Particles._view(self._state, self.units)

    @property
    def time(self):
        """Simulated time, Quantity [time]."""
        return self.units.to_physical(self._time, "time")

    @property
    def time_code(self):
        """Simulated time in code units (float)."""
        return self._time

    @property
    def kinetic_energy(self):
        """Total kinetic energy, Quantity [energy]."""
        s = self._state
        return self.units.to_physical(0.5 * float(np.sum(s["mass"][:, None] * s["velocity"] ** 2)), "energy")

    @property
    def thermal_energy(self):
        """Total thermal energy ``sum m u`` (adiabatic runs; 0 otherwise), Quantity [energy]."""
        s = self._state
        if "internal_energy" not in s or self.hydro is None or not self.hydro.evolves_energy:
            return self.units.to_physical(0.0, "energy")
        return self.units.to_physical(float(np.sum(s["mass"] * s["internal_energy"])), "energy")

    @property
    def total_energy(self):
        """Kinetic plus thermal energy, Quantity [energy]."""
        return self.kinetic_energy + self.thermal_energy

    @property
    def potential_energy(self):
        """Potential energy of the pieces (gravity) at the current positions, Quantity [energy]."""
        self._ensure_initialised()
        return self.units.to_physical(float(sum(piece.potential_energy(self) for piece in self._pieces)), "energy")

    @property
    def momentum(self):
        """Total linear momentum, Quantity [momentum] (3,)."""
        s = self._state
        return self.units.to_physical(np.sum(s["mass"][:, None] * s["velocity"], axis=0), "momentum")

    @property
    def timestep(self):
        """The step the next call to :meth:`step` will take, Quantity [time]."""
        self._ensure_initialised()
        return self.units.to_physical(self._dt_next, "time")

    # ------------------------------------------------------ the public state
    @property
    def state(self):
        """The particle state: a dict of named arrays in code units (see :mod:`diskjet.state` for the registry)."""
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
        """Make the particles ``rows`` (int64 array) the active ones; ``mask`` is its boolean (N,) form or None (all)."""
        self._active = rows
        self._active_mask = mask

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

    def reorder(self):
        """Sort every per-particle array along the Morton curve; return the sorted keys (int64)."""
        return self._reorder()

    def remove_particles(self, remove):
        """Drop the particles where the boolean (N,) mask ``remove`` is True from every state array."""
        self._remove_particles(remove)

    def initialise(self):
        """First forces and first step, if not done yet (``step`` and ``evolve`` call this)."""
        self._ensure_initialised()

    # ------------------------------------------------------------ the passes
    def _reorder(self):
        """Sort every per-particle array along the Morton curve; return the sorted keys."""
        s = self._state
        order, keys = sort_order(s["position"])
        for name, values in s.items():
            if values.ndim == 2 and values.shape[1] != 3:
                values[...] = values[order]  # e.g. one column triple per sink (block steps)
            elif values.ndim == 2:
                core_integrate.permute_vector(values, order, self._scratch_vector)
            elif values.dtype == np.int64:
                core_integrate.permute_scalar(values, order, self._scratch_int)
            else:
                core_integrate.permute_scalar(values, order, self._scratch_scalar)
        return keys

    def _hydro_forces(self, velocity, internal_energy, dt):
        """Tree, density, EOS, viscosity switch (over ``dt``) and hydro forces at the current positions.

        ``velocity`` and ``internal_energy`` are state arrays (they are reordered with the rest).
        """
        s = self._state
        hydro = self.hydro
        clock = wallclock.perf_counter()
        keys = self._reorder()
        support = hydro.support
        first = "smoothing_length" not in s
        if first:
            s["smoothing_length"] = np.zeros(self.n)
            core_integrate.support_radius(s["smoothing_length"], support, s["support_radius"])
        else:
            core_integrate.support_radius(s["smoothing_length"], support, s["support_radius"])
        tree = Tree(s["position"], s["support_radius"], self._period, keys=keys)
        if first:
            core_density.estimate_smoothing_length(s["mass"], hydro.h_fact, tree.start, tree.count, tree.next,
                                                   tree.lower, tree.upper, s["smoothing_length"])
            core_integrate.support_radius(s["smoothing_length"], support, s["support_radius"])
            tree.refit(s["position"], s["support_radius"])
        self.profile.lap("tree", clock)
        active = self._active
        self._hydro_passes(tree, tree.leaves, self._all_particles, active, active, velocity, internal_energy, dt)

    def _hydro_passes(self, tree, leaves, mask, active, eos_targets, velocity, internal_energy, dt, threads=None,
                      leaf_flags=None):
        """Density, EOS, viscosity switch and hydro forces of the particles ``active`` (in ``leaves``).

        ``mask`` is the boolean (N,) form of ``active`` or an empty array for
        every particle; the EOS runs on ``eos_targets`` (block steps: the
        particles that active ones read, with their predicted density).
        ``threads`` (block steps) has ``heavy()`` and ``light()``: the thread
        counts of the neighbour passes and of the light ones between them.
        ``leaf_flags`` (block steps): node flags of leaves that hold every
        active particle; only their radii are updated after the density pass.
        """
        s = self._state
        hydro = self.hydro
        support = hydro.support
        clock = wallclock.perf_counter()
        if self._wants_zeta and "zeta_omega" not in s:  # restored from a checkpoint written without it
            s["zeta_omega"] = np.zeros(self.n)
        if threads is not None:
            threads.heavy()
        core_density.density_pass(leaves, mask, s["position"], velocity, s["mass"], s["smoothing_length"],
                                  hydro.kernel_id, support, hydro.h_fact, hydro.h_tolerance, 50,
                                  tree.start, tree.count, tree.next, tree.lower, tree.upper, tree.rmax, tree.period,
                                  s["density"], s["omega"], s["div_v"], s["n_neighbours"], s["status"],
                                  s.get("zeta_omega", self._no_zeta))
        if threads is not None:
            threads.light()
        if core_guards.any_nonzero(s["status"], active):
            bad = active[s["status"][active] != 0]
            k = bad[0]
            raise SimulationError(f"smoothing length did not converge for {bad.size} particle(s) at t = "
                                  f"{self.time:.6g} (step {self.steps_taken}); ids {s['ids'][bad][:10].tolist()}; "
                                  f"first: position={s['position'][k]}, h={s['smoothing_length'][k]:.4g}, "
                                  f"rho={s['density'][k]:.4g}, {s['n_neighbours'][k]} neighbours (code units). "
                                  f"Likely cause: a particle far from all others (h runs away), a density jump "
                                  f"that no h resolves, or Hydro.h_tolerance ({self.hydro.h_tolerance:.3g}) "
                                  f"below round-off.", ids=s["ids"][bad], cause="smoothing-length")
        clock = self.profile.lap("density", clock)
        if leaf_flags is None:
            core_integrate.support_radius(s["smoothing_length"], support, s["support_radius"])
        else:  # only the active particles' h changed
            core_integrate.support_radius_rows(active, s["smoothing_length"], support, s["support_radius"])
        tree.update_radii(s["support_radius"], leaf_flags)  # the positions have not moved since the tree was fit
        self.tree = tree
        if self._periodic:
            self._check_minimum_image(tree)
        clock = self.profile.lap("tree", clock)
        core_eos.eos_pass(eos_targets, self._eos_kind, self._eos_params, s["position"], s["density"],
                          internal_energy, s["pressure"], s["sound_speed"])
        if self._disk_viscosity:
            central = self.central_mass
            total = float(central._mass.sum())
            centre = (central._mass[:, None] * central._pos).sum(axis=0) / total
            core_integrate.shakura_sunyaev_alpha(active, s["alpha"], s["position"], s["smoothing_length"],
                                                 s["sound_speed"], centre, self.units.G * total,
                                                 hydro.viscosity.alpha_ss)
        elif "alpha" in s and self._block is not None:
            self._block.viscosity_switch(active)  # each particle over its own step
        elif "alpha" in s and dt > 0.0:
            visc = hydro.viscosity
            core_integrate.viscosity_switch(active, s["alpha"], s["div_v"], s["smoothing_length"],
                                            s["sound_speed"], visc.alpha_min, visc.alpha, visc.decay, dt)
        alpha = s.get("alpha", self._no_alpha)
        du_dt = s.get("du_dt", self._no_energy)
        grav_G, zeta, grav_pot = 0.0, self._no_zeta, self._no_zeta
        if self._gravity_pairs is not None:
            grav_G, zeta, grav_pot = self._gravity_pairs.hydro_pair_terms(self)
        if threads is not None:
            threads.heavy()
        core_forces.hydro_force_pass(leaves, mask, s["position"], velocity, s["mass"], s["smoothing_length"],
                                     s["support_radius"], s["density"], s["omega"], s["pressure"],
                                     s["sound_speed"], internal_energy, alpha, hydro.kernel_id,
                                     self._viscosity_on, self._alpha_constant, self._beta,
                                     self._conductivity_alpha, self._energy_on, self._all_pairs,
                                     tree.start, tree.count, tree.next, tree.lower, tree.upper, tree.rmax,
                                     tree.period, s["acceleration"], du_dt, s["vsig_max"], grav_G, zeta, grav_pot)
        if threads is not None:
            threads.light()
        self.profile.lap("forces", clock)

    def _check_minimum_image(self, tree):
        # each pair must have a single periodic image inside the kernel: R + half a leaf < L / 2
        s = self._state
        leaves = tree.leaves
        extent = (tree.upper[leaves] - tree.lower[leaves]).max(axis=0)
        reach = float(s["support_radius"].max())
        for k in np.nonzero(self._period > 0)[0]:
            if reach + 0.5 * extent[k] >= 0.5 * self._period[k]:
                worst = s["ids"][np.argmax(s["support_radius"])]
                raise SimulationError(
                    f"the kernel support ({reach:.4g} code lengths, particle id {worst}) is too large for the "
                    f"periodic box: axis {'xyz'[k]} has period {self._period[k]:.4g}, and the support plus "
                    f"half a tree leaf must stay below half of it; use a larger box or more particles",
                    ids=[worst], cause="minimum-image")

    def _compute_forces(self, velocity, internal_energy, dt=0.0):
        self._state["acceleration"][...] = 0.0
        if self.hydro is not None and self.n > 0:  # every particle may have been accreted or escaped
            self._hydro_forces(velocity, internal_energy, dt)
        self._piece_forces(velocity)

    def _piece_forces(self, velocity):
        # gravity, ... of the pieces, each timed under its own pass name
        clock = wallclock.perf_counter()
        for piece in self._pieces:
            piece.accelerate(self, velocity)
            clock = self.profile.lap(piece.profile_name, clock)

    def _half_kick(self, dt_half):
        s = self._state
        clock = wallclock.perf_counter()
        if any(piece.half_kick(self, dt_half) for piece in self._pieces):
            clock = self.profile.lap("magnetic", clock)
        else:
            core_integrate.kick(self._active, s["velocity"], s["acceleration"], dt_half)
        for piece in self._pieces:
            piece.kick(self, dt_half)
        if self.hydro is not None and self._energy_on:
            core_integrate.kick_scalar(self._active, s["internal_energy"], s["du_dt"], dt_half)
        self.profile.lap("kicks", clock)

    def _remove_particles(self, remove):
        """Drop the particles where the boolean mask ``remove`` is True from every state array.

        Pieces that take particles away (accretion onto a sink, escape) call
        this after doing their bookkeeping; ids of the others are unchanged.
        """
        keep = ~np.asarray(remove, dtype=bool)
        if keep.all():
            return
        s = self._state
        for name in list(s):
            s[name] = np.ascontiguousarray(s[name][keep])
        self._resize(int(keep.sum()))

    def _resize(self, n):
        # work arrays follow the number of particles
        self.n = n
        self._active = np.arange(n, dtype=np.int64)
        self._active_mask = None
        if self.hydro is not None:
            self._scratch_vector = np.empty((n, 3))
            self._scratch_scalar = np.empty(n)
            self._scratch_int = np.empty(n, dtype=np.int64)
            self._dt_particles = np.empty(n)
        self.tree = None

    def _next_timestep(self, previous):
        ts = self.timestep_code
        if ts["fixed"] is not None:
            return ts["fixed"]
        s = self._state
        dt = ts["max"]
        if self.hydro is not None:
            core_integrate.hydro_timestep(self._active, s["smoothing_length"], s["vsig_max"], ts["courant"],
                                          self._dt_particles)
            core_integrate.force_timestep(self._active, s["smoothing_length"], s["acceleration"], ts["force"],
                                          self._dt_particles)
            if self.n:
                dt = min(dt, float(self._dt_particles.min()))
        for piece in self._pieces:
            dt = min(dt, piece.timestep(self))
        if previous is not None:
            dt = min(dt, ts["growth"] * previous)
        if not np.isfinite(dt) and self.n > 0:  # with no particle left the sinks coast: any step is exact
            raise SimulationError("no time-step criterion applies (no hydro and no max_step): set "
                                  "TimeStepping(max_step=...) or fixed_step")
        return dt

    def _ensure_initialised(self):
        if self._initialised:
            return
        s = self._state
        u_now = s.get("internal_energy", self._no_energy) if self.hydro is not None else None
        self._compute_forces(s["velocity"], u_now)
        if self._block is not None:
            self._dt_next = self._block.initialise()
        else:
            self._dt_next = self._next_timestep(None)
        self._initialised = True

    # ------------------------------------------------------------- stepping
    def step(self, dt=None):
        """Advance by one kick-drift-kick step (block steps: one cycle, which ends with every particle synchronised).

        Parameters
        ----------
        dt : Quantity [time], optional
            Step to take (default: the step from the time-step criteria).
        """
        started = wallclock.perf_counter()
        self._ensure_initialised()
        dt_code = self._dt_next if dt is None else _positive_step(self.units.to_code(dt, "time", "dt"), dt)
        self._step_code(dt_code)
        self.wall_time += wallclock.perf_counter() - started

    def _step_code(self, dt):
        if self._block is not None:
            self._block.cycle(dt)  # a whole cycle of block steps, from one synchronisation to the next
            return
        s = self._state
        half = 0.5 * dt
        self._half_kick(half)
        clock = wallclock.perf_counter()
        core_integrate.drift(s["position"], s["velocity"], dt, self._box_lower, self._period)
        for piece in self._pieces:
            piece.drift(self, dt)
        clock = self._after_drift(clock)
        s = self._state  # pieces may have removed particles
        active = self._active
        if self.hydro is not None:
            core_integrate.predict_smoothing_length(s["smoothing_length"], s["div_v"], dt)
            core_integrate.predict(active, s["velocity"], s["acceleration"], half, s["velocity_predicted"])
            if self._energy_on:
                core_integrate.predict(active, s["internal_energy"], s["du_dt"], half,
                                       s["internal_energy_predicted"])
                u_eval = s["internal_energy_predicted"]
            else:
                u_eval = s.get("internal_energy", self._no_energy)
            self.profile.lap("drift", clock)
            self._compute_forces(s["velocity_predicted"], u_eval, dt)
        else:
            self._compute_forces(s["velocity"], None)
        self._half_kick(half)
        self._time += dt
        self.steps_taken += 1
        self.particle_updates += active.size
        self.step_range[0] = min(self.step_range[0], dt)
        self.step_range[1] = max(self.step_range[1], dt)
        clock = wallclock.perf_counter()
        self._check_finite()
        clock = self.profile.lap("guards", clock)
        self._dt_next = self._next_timestep(dt)
        clock = self.profile.lap("timesteps", clock)
        self._check_timestep(dt)
        self.profile.lap("guards", clock)

    def _after_drift(self, clock):
        # accretion, escape ...: timed under each piece's pass; returns the clock reading
        clock = self.profile.lap("drift", clock)
        for piece in self._pieces:
            piece.after_drift(self)
            clock = self.profile.lap(piece.profile_name, clock)
        return clock

    def take_step_range(self):
        """Smallest and largest step (code units) taken since the previous call, and start afresh.

        Both are NaN when no step was taken.
        """
        low, high = self.step_range
        self.step_range = [np.inf, 0.0]
        return (low, high) if high > 0.0 else (np.nan, np.nan)

    def _check_finite(self, rows=None):
        # a few vectorised reductions per step: cheap next to the passes; block steps check the particles
        # ``rows`` whose values a substep has just computed (the others only drifted with finite velocities)
        s = self._state
        for name in ("position", "velocity", "acceleration", "internal_energy", "density"):
            values = s.get(name)
            if values is None:
                continue
            if rows is not None:
                if core_guards.rows_finite(values.reshape(values.shape[0], -1), rows):
                    continue
                values = values[rows]
            elif np.isfinite(values).all():
                continue
            bad = ~np.isfinite(values.reshape(values.shape[0], -1)).all(axis=1)
            where = np.nonzero(bad)[0] if rows is None else rows[bad]
            ids = s["ids"][where]
            k = where[0]
            detail = ", ".join(f"{key}={s[key][k]}" for key in ("position", "velocity", "density", "smoothing_length",
                                                              "internal_energy") if key in s)
            cause = ("a negative or zero internal energy or density (too large a step for a strong shock or "
                     "rarefaction)" if name in ("internal_energy", "density") else
                     "an acceleration that diverged (particles on top of each other, or too large a step)")
            raise SimulationError(f"non-finite {name} for {ids.size} particle(s) at t = {self.time:.6g} "
                                  f"(step {self.steps_taken}); ids {ids[:10].tolist()}; first: {detail} (code units). "
                                  f"Likely cause: {cause}.", ids=ids, cause="non-finite")
        energy = s.get("internal_energy")
        if self.hydro is not None and self.hydro.evolves_energy and self.n and energy.min() < 0.0:
            # P = (gamma - 1) rho u < 0: the run would go on with imaginary sound speeds
            bad = energy < 0.0
            ids = s["ids"][bad]
            k = int(np.argmin(energy))
            raise SimulationError(f"negative internal energy for {ids.size} particle(s) at t = {self.time:.6g} "
                                  f"(step {self.steps_taken}); ids {ids[:10].tolist()}; lowest: id {s['ids'][k]} at "
                                  f"{s['position'][k]} with u = {energy[k]:.4g}, du/dt = {s['du_dt'][k]:.4g}, "
                                  f"rho = {s['density'][k]:.4g}, h = {s['smoothing_length'][k]:.4g} (code units). "
                                  f"Likely cause: a step too long for the cooling rate of the particle (a fixed step, "
                                  f"or a Courant factor above 0.3, at a strong shock or rarefaction).",
                                  ids=ids, cause="negative-energy")

    def _check_timestep(self, previous):
        ts = self.timestep_code
        if ts["fixed"] is not None:
            return
        dt = self._dt_next
        collapsed = dt < ts["min"] or dt * ts["collapse"] < previous or self._time + dt == self._time
        if not collapsed:
            return
        s = self._state
        ids = np.empty(0, dtype=np.int64)
        where = ""
        if self.hydro is not None and self.n:
            k = int(np.argmin(self._dt_particles))
            ids = s["ids"][[k]]
            where = (f"; the limiting particle is id {ids[0]} at {s['position'][k]} with h = "
                     f"{s['smoothing_length'][k]:.4g}, v_sig = {s['vsig_max'][k]:.4g}, |a| = "
                     f"{np.linalg.norm(s['acceleration'][k]):.4g} (code units)")
        raise SimulationError(f"the time step collapsed from {previous:.4g} to {dt:.4g} code times at "
                              f"t = {self.time:.6g} (step {self.steps_taken}){where}. Likely cause: a particle "
                              f"pair that came very close, a density spike or an unresolved shock.", ids=ids,
                              cause="timestep-collapse")

    # ---------------------------------------------------------- checkpoints
    def save_checkpoint(self, path, scene_text=None):
        """Write the complete state to ``path`` (a ``.npz`` file, written atomically).

        A simulation restored from it continues bitwise identically to the
        uninterrupted run (same thread count; the passes do no cross-thread
        reductions, so in practice any thread count).
        """
        from .io.checkpoint import write_checkpoint

        self._ensure_initialised()
        write_checkpoint(self, path, scene_text=scene_text)

    def load_checkpoint(self, path):
        """Replace this simulation's state by a checkpoint written by one built the same way."""
        from .io.checkpoint import read_checkpoint, restore

        restore(self, *read_checkpoint(path))
        return self

    @classmethod
    def from_checkpoint(cls, path):
        """Rebuild a simulation from a checkpoint that holds its scene (runs made from scenes)."""
        import tomllib

        from .io.checkpoint import read_checkpoint, restore
        from .scenes import scene_from_document

        header, state, pieces = read_checkpoint(path)
        if not header.get("scene"):
            raise ValueError(f"checkpoint {path} holds no scene; build the Simulation as before and call "
                             "sim.load_checkpoint(path)")
        scene = scene_from_document(tomllib.loads(header["scene"]), text=header["scene"], source=str(path))
        return restore(scene.build(), header, state, pieces)

    def evolve(self, t_end, dt=None, progress=False, callback=None):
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
        """
        target = self.units.to_code(t_end, "time", "t_end")
        fixed = None if dt is None else _positive_step(self.units.to_code(dt, "time", "dt"), dt)
        self._ensure_initialised()
        bar = _progress_bar(progress, self, target)
        started = wallclock.perf_counter()
        updates0 = self.particle_updates
        try:
            while self._time < target * (1 - 1e-14) and target - self._time > 1e-300:
                step_start = wallclock.perf_counter()
                step = fixed if fixed is not None else self._dt_next
                remaining = target - self._time
                if step >= remaining * (1 - 1e-12):
                    step = remaining
                elif step > 0.5 * remaining and fixed is None:
                    step = 0.5 * remaining  # avoid a tiny last step
                self._step_code(step)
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

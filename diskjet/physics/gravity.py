"""Gravity pieces: sink particles (a central mass, a binary); self-gravity is in :mod:`diskjet.physics.self_gravity`.

:class:`CentralMass` holds one or several :class:`Sink` bodies.  Sinks are not
rows of the particle state: they live in the piece as code-unit arrays, are
kicked and drifted with the particles (unless fixed), pull on every particle
and feel the particles' pull in return.  A particle that comes inside a sink's
accretion radius bound to it is accreted: its mass, momentum and angular
momentum go to the sink (the sink moves to the centre of mass of the pair, the
angular momentum the orbit does not carry goes into the sink's spin), so that
the totals over particles plus sinks stay the same to round-off.

:class:`SelfGravity` is the mutual gravity of the particles: a Barnes-Hut tree
(monopole and quadrupole) or direct summation, softened by the SPH kernel with
each particle's smoothing length, or by a fixed length for gravity-only
particles.  See :mod:`diskjet.core.softening`, :mod:`diskjet.core.gravity_tree` and :mod:`diskjet.core.sinks` for the equations.

Both work in the code units of the Simulation with ``G = units.G`` (1 unless
the unit system was given a time unit).
"""
import math

import numpy as np
from numba import njit

from ..core import kepler as core_kepler
from ..core import sinks as core_sinks
from ..core import softening as core_softening
from ..core.kernels import CUBIC, SUPPORT
from ..parameters import Parameter, Piece
from .base import PhysicsPiece, refuse_periodic
from .self_gravity import SelfGravity

__all__ = ["Sink", "CentralMass", "SelfGravity", "SinkView"]

#: block steps: state array (N, 3 S) of each particle's acceleration towards each sink at its last force evaluation
PULL = "sink_pull"
#: block steps under a Kepler split (:meth:`CentralMass.split_centre`) with a softened centre: state array (N, 3) of
#: each particle's softened pull towards the centre less its point-mass pull, at its last force evaluation
PULL_CENTRE = "sink_pull_centre"


@njit(cache=True)
def _advance(values, rates, moving, dt):
    # values += rates dt for the moving sinks (a handful of bodies: one compiled loop, no temporaries)
    for s in range(values.shape[0]):
        if moving[s]:
            for k in range(3):
                values[s, k] += rates[s, k] * dt


def _vector3(value, units, kind, name):
    if value is None:
        return np.zeros(3)
    code = np.asarray(units.to_code(value, kind, name), dtype=np.float64)
    if code.shape == ():
        if code != 0.0:
            raise ValueError(f"{name} must have 3 components (or be 0), got {value}")
        return np.zeros(3)
    if code.shape != (3,):
        raise ValueError(f"{name} must have 3 components, got shape {code.shape}")
    return code.copy()


class Sink(Piece):
    """A sink particle: a point mass that can accrete.

    Parameters
    ----------
    mass : Quantity [mass]
        Mass M of the sink.
    position : Quantity [length], shape (3,)
        Initial position (default the origin).
    velocity : Quantity [velocity], shape (3,)
        Initial velocity (default at rest).
    softening_length : Quantity [length] or None
        Radius beyond which the sink's pull is exactly Newtonian; inside it
        the pull is that of a cubic-spline mass distribution of that support
        radius (kernel softening, h = softening_length / 2), or of a Plummer
        sphere of that length with ``CentralMass(softening="plummer")``.
        None: a point mass.
    accretion_radius : Quantity [length] or None
        Particles inside it that are bound to the sink are accreted (None: no accretion).
    fixed : bool
        Keep the sink where it is (it then does not feel the particles).

    Examples
    --------
    >>> import astropy.units as u, diskjet
    >>> star = diskjet.Sink(mass=1 * u.M_sun, accretion_radius=0.1 * u.AU)
    >>> star.mass
    <Quantity 1. solMass>
    """

    parameters = (
        Parameter("mass", "mass", required=True, minimum=0, strict=True, doc="mass of the sink"),
        Parameter("position", "length", None, doc="initial position (3,), default the origin"),
        Parameter("velocity", "velocity", None, doc="initial velocity (3,), default at rest"),
        Parameter("softening_length", "length", None, minimum=0,
                  doc="radius beyond which the pull is Newtonian (None: point mass)"),
        Parameter("accretion_radius", "length", None, minimum=0,
                  doc="bound particles inside it are accreted (None: no accretion)"),
        Parameter("fixed", "boolean", False, doc="keep the sink in place (no reflex motion)"),
    )


class SinkView:
    """Quantity accessors to the sinks of a :class:`CentralMass` (live state, physical units).

    Array attributes have one row per sink, in the order the sinks were given.
    """

    def __init__(self, piece):
        self._piece = piece
        self._units = piece.units

    def _q(self, name, kind):
        return self._units.to_physical(np.array(self._piece.code_state()[name], dtype=np.float64), kind)

    def __len__(self):
        return self._piece.mass_code.size

    mass = property(lambda self: self._q("mass", "mass"), doc="Masses, Quantity [mass] (S,).")
    position = property(lambda self: self._q("position", "length"), doc="Positions, Quantity [length] (S, 3).")
    velocity = property(lambda self: self._q("velocity", "velocity"),
                        doc="Velocities, Quantity [velocity] (S, 3).")
    acceleration = property(lambda self: self._q("acceleration", "acceleration"),
                            doc="Accelerations at the last force evaluation, Quantity [acceleration] (S, 3).")
    spin = property(lambda self: self._q("spin", "angular_momentum"),
                    doc="Spin angular momentum gained by accretion, Quantity [angular momentum] (S, 3).")
    accreted_mass = property(lambda self: self._q("accreted_mass", "mass"),
                             doc="Mass accreted so far, Quantity [mass] (S,).")
    accreted_number = property(lambda self: self._piece.accreted_number.copy(),
                               doc="Number of particles accreted so far, int array (S,).")
    accreted_momentum = property(lambda self: self._q("accreted_momentum", "momentum"),
                                 doc="Linear momentum accreted so far, Quantity [momentum] (S, 3).")
    accreted_angular_momentum = property(
        lambda self: self._q("accreted_angular_momentum", "angular_momentum"),
        doc="Angular momentum (about the origin) accreted so far, Quantity [angular momentum] (S, 3).")
    accretion_radius = property(lambda self: self._q("accretion_radius", "length"),
                                doc="Accretion radii, Quantity [length] (S,) (0: no accretion).")
    softening_length = property(lambda self: self._q("softening_length", "length"),
                                doc="Softening lengths, Quantity [length] (S,) (0: point mass).")
    fixed = property(lambda self: ~self._piece.moving.copy(), doc="Which sinks are held in place, bool (S,).")

    @property
    def kinetic_energy(self):
        """Kinetic energy of the sinks, Quantity [energy]."""
        return self._units.to_physical(self._piece.kinetic_energy_code(), "energy")

    @property
    def momentum(self):
        """Total momentum of the sinks, Quantity [momentum] (3,)."""
        return self._units.to_physical(self._piece.momentum_code(), "momentum")

    @property
    def angular_momentum(self):
        """Orbital plus spin angular momentum of the sinks about the origin, Quantity [angular momentum] (3,)."""
        return self._units.to_physical(self._piece.angular_momentum_code(), "angular_momentum")

    def __repr__(self):
        return f"<SinkView: {len(self)} sink(s), masses {self.mass}>"


class CentralMass(PhysicsPiece):
    """One or several sink particles (``Simulation(central_mass=...)``).

    Give either ``sinks=[Sink(...), ...]`` or the parameters of a single sink
    (``mass=``, ``position=`` ...) directly.

    Parameters
    ----------
    sinks : sequence of Sink, optional
        The sinks (a binary star is two).
    mass, position, velocity, softening_length, accretion_radius, fixed
        Parameters of a single sink (see :class:`Sink`), when ``sinks`` is not given.
    softening : {"kernel", "plummer"}
        Form of the sinks' softening (cubic-spline kernel of support
        ``softening_length``, or a Plummer sphere of length ``softening_length``).
    orbit_fraction : float
        Time step: at most this fraction of the orbital period
        ``2 pi sqrt(r^3 / (G M))`` of every particle about every sink (r at
        least the softening length) and of every pair of sinks.
    force_factor : float
        Time step of a softened sink: ``C_f sqrt(softening_length / |a|)``.

    Attributes
    ----------
    sinks : SinkView
        Live state of the sinks as Quantities (after the Simulation is built).

    Examples
    --------
    >>> import numpy as np, astropy.units as u, diskjet
    >>> units = diskjet.UnitSystem(length=u.AU, mass=u.M_sun)
    >>> planet = diskjet.Particles(position=[[1.0, 0, 0]] * u.AU, velocity=[[0, 29.78, 0]] * u.km / u.s,
    ...                            mass=3e-6 * u.M_sun, units=units)
    >>> sun = diskjet.CentralMass(mass=1 * u.M_sun)
    >>> sim = diskjet.Simulation(planet, units=units, central_mass=sun)
    >>> sim.evolve(1 * u.yr)
    >>> float(np.linalg.norm(sim.particles.position.to_value(u.AU))).__round__(3)
    1.0
    """

    parameters = (
        Parameter("sinks", "vector", None, doc="list of Sink objects"),
        Parameter("mass", "mass", None, minimum=0, strict=True, doc="mass of a single sink"),
        Parameter("position", "length", None, doc="position of a single sink (3,)"),
        Parameter("velocity", "velocity", None, doc="velocity of a single sink (3,)"),
        Parameter("softening_length", "length", None, minimum=0, doc="softening length of a single sink"),
        Parameter("accretion_radius", "length", None, minimum=0, doc="accretion radius of a single sink"),
        Parameter("fixed", "boolean", False, doc="hold a single sink in place"),
        Parameter("softening", "choice", "kernel", choices=("kernel", "plummer"),
                  doc="form of the sinks' softening"),
        Parameter("orbit_fraction", "number", 0.02, minimum=0.0, strict=True,
                  doc="largest fraction of a local orbital period per step"),
        Parameter("force_factor", "number", 0.25, minimum=0.0, strict=True,
                  doc="C_f in dt = C_f sqrt(softening_length/|a|) for softened sinks"),
    )

    def __init__(self, **given):
        self._units = None
        super().__init__(**given)
        single = {name: getattr(self, name) for name in ("mass", "position", "velocity", "softening_length",
                                                         "accretion_radius")}
        if self._sinks_param is not None:
            extra = [name for name, value in single.items() if value is not None]
            if extra:
                raise ValueError(f"CentralMass takes either sinks=[...] or the parameters of one sink, not both "
                                 f"(got sinks and {', '.join(extra)})")
            given_sinks = self._sinks_param
            sinks = [given_sinks] if isinstance(given_sinks, Sink) else list(given_sinks)
            for k, sink in enumerate(sinks):
                if not isinstance(sink, Sink):
                    raise TypeError(f"CentralMass.sinks[{k}] must be a diskjet.Sink, got {sink!r}")
            if not sinks:
                raise ValueError("CentralMass.sinks is empty: give at least one Sink")
            self.sinks_given = tuple(sinks)
        else:
            if self.mass is None:
                raise ValueError("CentralMass needs sinks=[Sink(...), ...] or the mass of a single sink "
                                 "(mass=...)")
            self.sinks_given = (Sink(**{k: v for k, v in single.items() if v is not None}, fixed=self.fixed),)

    def to_dict(self):
        """Parameters as plain values, the sinks as a list of their parameters (for files)."""
        out = {p.name: v for p, v in zip(self.parameters, Piece.to_dict(self).values()) if p.name != "sinks"}
        out["sinks"] = [sink.to_dict() for sink in self.sinks_given]
        return out

    # --------------------------------------------------------------- set-up
    def bind(self, sim):
        """Convert the sinks to code units and reset the accretion counters."""
        refuse_periodic(sim, "CentralMass")
        units = sim.units
        self._units = units
        self._G = float(units.G)
        n_sinks = len(self.sinks_given)
        self._mass = np.empty(n_sinks)
        self._pos = np.zeros((n_sinks, 3))
        self._vel = np.zeros((n_sinks, 3))
        self._soft = np.zeros(n_sinks)
        self._racc = np.zeros(n_sinks)
        self._moving = np.ones(n_sinks, dtype=np.bool_)
        for k, sink in enumerate(self.sinks_given):
            label = f"CentralMass.sinks[{k}]"
            self._mass[k] = units.to_code(sink.mass, "mass", f"{label}.mass")
            self._pos[k] = _vector3(sink.position, units, "length", f"{label}.position")
            self._vel[k] = _vector3(sink.velocity, units, "velocity", f"{label}.velocity")
            if sink.softening_length is not None:
                self._soft[k] = units.to_code(sink.softening_length, "length", f"{label}.softening_length")
            if sink.accretion_radius is not None:
                self._racc[k] = units.to_code(sink.accretion_radius, "length", f"{label}.accretion_radius")
            self._moving[k] = not sink.fixed
        if self.softening == "plummer":
            self._mode = core_softening.PLUMMER
            self._h = self._soft.copy()
        else:
            self._mode = CUBIC
            self._h = self._soft / SUPPORT[CUBIC]
        self._acc = np.zeros((n_sinks, 3))
        self._spin = np.zeros((n_sinks, 3))
        self._accreted_mass = np.zeros(n_sinks)
        self._accreted_number = np.zeros(n_sinks, dtype=np.int64)
        self._accreted_momentum = np.zeros((n_sinks, 3))
        self._accreted_angular_momentum = np.zeros((n_sinks, 3))
        self._accreting = bool(np.any(self._racc > 0.0))
        self._energy = 0.0
        self._acc_bodies = np.zeros((n_sinks, 3))
        self._nobody = np.zeros(0, dtype=np.bool_)
        self._centre = None  # the sink an integrator drifts every other body about (split_centre)
        self._centre_fraction = self.orbit_fraction
        self._others = np.arange(n_sinks)
        self._difference = np.zeros((0, 3))

    @property
    def sinks(self):
        """Live state of the sinks, a :class:`SinkView` of Quantities (the given Sink objects before binding)."""
        if self._units is None:
            return self.sinks_given if hasattr(self, "sinks_given") else self._sinks_param
        return SinkView(self)

    @sinks.setter
    def sinks(self, value):
        # the declared parameter: the Sink objects given to __init__
        self._sinks_param = value

    # ---------------------------------------------------------------- hooks
    def accelerate(self, sim, velocity):
        """Sink pull on the particles (added to the state's acceleration), reflex and sink-sink pulls."""
        s = sim.state
        if self._centre is not None:
            self._split_accelerate(sim)
            return
        if sim.timestepping.block:
            self._block_accelerate(sim)
            return
        self._acc, e_gas = core_sinks.sink_gas_gravity(s["position"], s["mass"], s["acceleration"], self._pos,
                                                       self._mass, self._h, self._moving, self._mode, self._G)
        e_sinks = core_sinks.sink_sink_gravity(self._pos, self._mass, self._h, self._moving, self._mode,
                                               self._G, self._acc)
        self._energy = e_gas + e_sinks

    def _block_accelerate(self, sim):
        # block steps: the particle-sink pairs are kicked with the particle's own step, on both sides
        # (kick_reaction), the sinks' mutual pull with every substep; _acc (every particle's reflex plus
        # the sinks' pull) and the energy are kept for the diagnostics and the softened sinks' step
        s = sim.state
        n_sinks = self._mass.size
        pull = s.get(PULL)
        if pull is None or pull.shape != (sim.n, 3 * n_sinks):
            pull = s[PULL] = np.zeros((sim.n, 3 * n_sinks))
        core_sinks.sink_pulls(sim.active, s["position"], s["acceleration"], self._pos, self._mass, self._h,
                              self._mode, self._G, pull)
        self._acc_bodies = np.zeros((n_sinks, 3))
        e_sinks = core_sinks.sink_sink_gravity(self._pos, self._mass, self._h, self._moving, self._mode,
                                               self._G, self._acc_bodies)
        if sim.active_mask is not None and not np.any(self._moving & (self._soft > 0.0)):
            # in the middle of a cycle only a moving softened sink's step reads the particles' reflex (a
            # pass over every particle); the diagnostics read it, and the energy, at the cycle's end, when
            # every particle is active
            return
        if self._nobody.size != sim.n:
            self._nobody = np.zeros(sim.n, dtype=np.bool_)
        self._acc, e_gas = core_sinks.sink_gas_gravity(s["position"], s["mass"], s["acceleration"], self._pos,
                                                       self._mass, self._h, self._moving, self._mode, self._G,
                                                       update=self._nobody)
        self._acc += self._acc_bodies
        self._energy = e_gas + e_sinks

    def kick(self, sim, dt_half):
        """``v += a dt/2`` for the sinks that move (block steps: their mutual pull only; see also split_centre)."""
        if sim.timestepping.block or self._centre is not None:
            _advance(self._vel, self._acc_bodies, self._moving, dt_half)
        else:
            _advance(self._vel, self._acc, self._moving, dt_half)

    #: kick_reaction takes one half step per particle of the group too (see PhysicsPiece.kicks_each)
    kicks_each = True

    def kick_reaction(self, sim, group, dt_half):
        """Block steps: the momentum the sinks' pull gave the particles ``group`` in a kick, taken from the sinks.

        ``dt_half`` [code time]: a float, or one half step per particle of ``group``.
        """
        if self._centre is not None:
            self._split_reaction(sim, group, dt_half)
            return
        pull = sim.state.get(PULL)
        if pull is not None and group.size:
            core_sinks.sink_reaction(group, sim.state["mass"], pull, self._mass, self._moving,
                                     np.atleast_1d(np.asarray(dt_half, dtype=np.float64)), self._vel)

    def drift(self, sim, dt):
        """``x += v dt`` for the sinks that move (nothing under a Kepler split: the integrator's drift moves them)."""
        if self._centre is None:
            _advance(self._pos, self._vel, self._moving, dt)

    def after_drift(self, sim):
        """Accrete the bound particles inside the accretion radii (exact bookkeeping)."""
        if not self._accreting or sim.n == 0:
            return
        s = sim.state
        # a few rows: the sums below run on them, not on N
        accreted, target = core_sinks.accretion_targets(s["position"], s["velocity"], s["mass"], self._pos,
                                                        self._vel, self._mass, self._racc, self._G)
        if accreted.size == 0:
            return
        for k in np.unique(target):
            chosen = accreted[target == k]
            m = s["mass"][chosen]
            x = s["position"][chosen]
            v = s["velocity"][chosen]
            dm = float(m.sum())
            dp = (m[:, None] * v).sum(axis=0)
            dl = (m[:, None] * np.cross(x, v)).sum(axis=0)
            m0 = self._mass[k]
            m1 = m0 + dm
            if self._moving[k]:
                # the merged body sits at the centre of mass with the total momentum; the angular
                # momentum that its orbit does not carry becomes spin, so nothing is lost
                l_before = m0 * np.cross(self._pos[k], self._vel[k]) + dl
                self._pos[k] = (m0 * self._pos[k] + (m[:, None] * x).sum(axis=0)) / m1
                self._vel[k] = (m0 * self._vel[k] + dp) / m1
                self._spin[k] += l_before - m1 * np.cross(self._pos[k], self._vel[k])
            else:
                # a fixed sink is anchored: the momentum goes to the anchor, the angular momentum
                # about the sink to its spin
                self._spin[k] += (m[:, None] * np.cross(x - self._pos[k], v - self._vel[k])).sum(axis=0)
            self._mass[k] = m1
            self._accreted_mass[k] += dm
            self._accreted_number[k] += chosen.size
            self._accreted_momentum[k] += dp
            self._accreted_angular_momentum[k] += dl
        sim.remove_rows(accreted)

    def timestep(self, sim):
        """Fraction of the shortest orbital period about the sinks, and the softened sinks' force criterion."""
        dt = np.inf
        s = sim.state
        if sim.n:
            for pos, mass, soft, fraction in self._orbit_groups():
                dt = min(dt, core_sinks.sink_orbit_timestep(s["position"], pos, mass, soft, self._G, fraction))
        return min(dt, self.body_timestep(sim))

    def particle_timestep(self, sim, out):
        """Block steps: each active particle's fraction of its orbital period about every sink."""
        if sim.active.size:
            for pos, mass, soft, fraction in self._orbit_groups():
                core_sinks.sink_orbit_timestep_each(sim.active, sim.state["position"], pos, mass, soft, self._G,
                                                    fraction, out)

    def _orbit_groups(self):
        # (positions, masses, softening lengths, orbit fraction) of the sinks by the fraction of their criterion
        if self._centre is None:
            return [(self._pos, self._mass, self._soft, self.orbit_fraction)]
        c, others = [self._centre], self._others
        groups = [(self._pos[c], self._mass[c], self._soft[c], self._centre_fraction)]
        if others.size:
            groups.append((self._pos[others], self._mass[others], self._soft[others], self.orbit_fraction))
        return groups

    def body_timestep(self, sim):
        """Orbits of the pairs of sinks and the softened sinks' force criterion (code time)."""
        dt = np.inf
        n_sinks = self._mass.size
        for a in range(n_sinks):
            for b in range(a + 1, n_sinks):
                r = max(float(np.linalg.norm(self._pos[a] - self._pos[b])), self._soft[a], self._soft[b])
                if r > 0.0:
                    period = 2.0 * math.pi * math.sqrt(r ** 3 / (self._G * (self._mass[a] + self._mass[b])))
                    fraction = self._centre_fraction if self._centre in (a, b) else self.orbit_fraction
                    dt = min(dt, fraction * period)
        for k in range(n_sinks):
            if not (self._moving[k] and self._soft[k] > 0.0):
                continue
            a = float(np.linalg.norm(self._acc[k]))
            if a > 0.0:
                dt = min(dt, self.force_factor * math.sqrt(self._soft[k] / a))
        return dt

    def potential_energy(self, sim):
        """Sink-particle and sink-sink potential energy at the last force evaluation (code units)."""
        return self._energy

    # ------------------------------------------------------- Kepler split
    def split_centre(self, orbit_fraction=None):
        """Hand the pull of the most massive sink to an integrator that drifts every other body on its Kepler orbit.

        From then on :meth:`accelerate` leaves out the centre's point-mass
        pull on the particles and the pull between it and the other moving
        sinks (the drift carries both ways of each), and the sinks move only
        in that drift (:meth:`drift` does nothing).  The kicks keep everything
        else: the other sinks' pulls and their reactions, and a softened
        centre's pull less the point-mass pull (zero beyond a kernel's
        support).  The energy and ``sinks.acceleration`` stay those of every
        pull.  Call it after the Simulation has bound the piece.

        Parameters
        ----------
        orbit_fraction : float or None
            The orbit criterion's fraction for the orbits about the centre
            (None: ``orbit_fraction``); the other sinks keep ``orbit_fraction``.

        Returns
        -------
        int
            Index of the centre among the sinks.
        """
        if self._units is None:
            raise RuntimeError("CentralMass.split_centre: the piece is not bound to a Simulation yet")
        self._centre = int(np.argmax(self._mass))
        self._centre_fraction = self.orbit_fraction if orbit_fraction is None else float(orbit_fraction)
        self._others = np.flatnonzero(np.arange(self._mass.size) != self._centre)
        return self._centre

    @property
    def centre(self):
        """Index of the sink an integrator drifts every other body about (None: no Kepler split)."""
        return self._centre

    def _split_accelerate(self, sim):
        # the pulls of a Kepler split: the other sinks' as usual, a softened centre's difference from a point
        # mass; _acc_bodies is what the sinks' kicks take (the others' reflex with global steps, every sink-sink
        # pair but the centre's point-mass pairs); _acc and the energy those of every pull (diagnostics)
        s = sim.state
        c, others = self._centre, self._others
        block = sim.timestepping.block
        pos, mass, acc = s["position"], s["mass"], s["acceleration"]
        kick = np.zeros((self._mass.size, 3))
        if block:
            pull = s.get(PULL)
            if pull is None or pull.shape != (sim.n, 3 * others.size):
                pull = s[PULL] = np.zeros((sim.n, 3 * others.size))
            if others.size:
                core_sinks.sink_pulls(sim.active, pos, acc, self._pos[others], self._mass[others],
                                      self._h[others], self._mode, self._G, pull)
        elif others.size:
            kick[others], _ = core_sinks.sink_gas_gravity(pos, mass, acc, self._pos[others], self._mass[others],
                                                          self._h[others], self._moving[others], self._mode,
                                                          self._G)
        if self._h[c] > 0.0:
            if block:
                difference = s.get(PULL_CENTRE)
                if difference is None or difference.shape[0] != sim.n:
                    difference = s[PULL_CENTRE] = np.zeros((sim.n, 3))
            else:
                if self._difference.shape[0] != sim.n:
                    self._difference = np.zeros((sim.n, 3))
                difference = self._difference
            core_kepler.softening_difference(sim.active, pos, acc, self._pos[c], self._mass[c], self._h[c],
                                             self._mode, self._G, difference)
            if not block and self._moving[c]:
                kick[c] -= (mass[:, None] * difference).sum(axis=0) / self._mass[c]
        pairs = np.zeros((self._mass.size, 3))
        e_sinks = core_sinks.sink_sink_gravity(self._pos, self._mass, self._h, self._moving, self._mode, self._G,
                                               pairs)
        self._acc_bodies = pairs.copy()
        core_kepler.remove_centre_pairs(self._pos, self._mass, self._moving, c, self._G, self._acc_bodies)
        self._acc_bodies += kick
        if block and sim.active_mask is not None and not np.any(self._moving & (self._soft > 0.0)):
            return  # as _block_accelerate: the diagnostics' pass over every particle only where it is read
        if self._nobody.size != sim.n:
            self._nobody = np.zeros(sim.n, dtype=np.bool_)
        self._acc, e_gas = core_sinks.sink_gas_gravity(pos, mass, acc, self._pos, self._mass, self._h,
                                                       self._moving, self._mode, self._G, update=self._nobody)
        self._acc += pairs
        self._energy = e_gas + e_sinks

    def _split_reaction(self, sim, group, dt_half):
        # block steps under a Kepler split: the other sinks' reactions, and a softened centre's to its difference
        if group.size == 0:
            return
        s = sim.state
        dt = np.atleast_1d(np.asarray(dt_half, dtype=np.float64))
        for rows, pull in ((self._others, s.get(PULL)), (np.array([self._centre]), s.get(PULL_CENTRE))):
            if rows.size and pull is not None and pull.shape[1] == 3 * rows.size:
                vel = self._vel[rows]
                core_sinks.sink_reaction(group, s["mass"], pull, self._mass[rows], self._moving[rows], dt, vel)
                self._vel[rows] = vel

    # ---------------------------------------------------------- diagnostics
    @property
    def units(self):
        """The UnitSystem of the Simulation this piece is bound to (None before binding)."""
        return self._units

    def code_state(self):
        """The sinks' live arrays in code units, by name (mass, position, velocity, acceleration, spin,
        accreted_mass, accreted_momentum, accreted_angular_momentum, accretion_radius, softening_length)."""
        return {"mass": self._mass, "position": self._pos, "velocity": self._vel, "acceleration": self._acc,
                "spin": self._spin, "accreted_mass": self._accreted_mass,
                "accreted_momentum": self._accreted_momentum,
                "accreted_angular_momentum": self._accreted_angular_momentum, "accretion_radius": self._racc,
                "softening_length": self._soft}

    @property
    def mass_code(self):
        """Live masses of the sinks [code mass] (S,)."""
        return self._mass

    @property
    def position_code(self):
        """Live positions of the sinks [code length] (S, 3)."""
        return self._pos

    @property
    def velocity_code(self):
        """Live velocities of the sinks [code velocity] (S, 3)."""
        return self._vel

    @property
    def softening_code(self):
        """Softening length of each sink [code length] (S,) (0: a point mass)."""
        return self._soft

    @property
    def softening_mode(self):
        """Form of the sinks' softening: a kernel id of :mod:`diskjet.core.kernels`, or PLUMMER / NEWTON."""
        return self._mode

    @property
    def moving(self):
        """Whether each sink moves (S,) bool (False: anchored)."""
        return self._moving

    @property
    def accreted_mass_code(self):
        """Mass each sink has accreted [code mass] (S,)."""
        return self._accreted_mass

    @property
    def accreted_number(self):
        """Number of particles each sink has accreted (S,) int."""
        return self._accreted_number

    @property
    def spin_code(self):
        """Spin angular momentum of each sink [code angular momentum] (S, 3)."""
        return self._spin

    def kinetic_energy_code(self):
        """Kinetic energy of the sinks (code units)."""
        return 0.5 * float(np.sum(self._mass * np.sum(self._vel ** 2, axis=1)))

    def momentum_code(self):
        """Total momentum of the sinks (code units, (3,))."""
        return (self._mass[:, None] * self._vel).sum(axis=0)

    def angular_momentum_code(self):
        """Orbital plus spin angular momentum of the sinks about the origin (code units, (3,))."""
        return (self._mass[:, None] * np.cross(self._pos, self._vel)).sum(axis=0) + self._spin.sum(axis=0)

    def checkpoint_state(self, sim):
        """The sinks' state and the accretion counters (code units)."""
        state = {"mass": self._mass, "position": self._pos, "velocity": self._vel, "acceleration": self._acc,
                "spin": self._spin, "accreted_mass": self._accreted_mass,
                "accreted_number": self._accreted_number, "accreted_momentum": self._accreted_momentum,
                "accreted_angular_momentum": self._accreted_angular_momentum,
                "energy": np.array(self._energy)}
        if sim.timestepping.block or self._centre is not None:
            state["acceleration_bodies"] = self._acc_bodies
        return state

    def restore_state(self, sim, state):
        """Put back what :meth:`checkpoint_state` returned."""
        self._mass = np.array(state["mass"], dtype=np.float64)
        self._pos = np.array(state["position"], dtype=np.float64)
        self._vel = np.array(state["velocity"], dtype=np.float64)
        self._acc = np.array(state["acceleration"], dtype=np.float64)
        self._spin = np.array(state["spin"], dtype=np.float64)
        self._accreted_mass = np.array(state["accreted_mass"], dtype=np.float64)
        self._accreted_number = np.array(state["accreted_number"], dtype=np.int64)
        self._accreted_momentum = np.array(state["accreted_momentum"], dtype=np.float64)
        self._accreted_angular_momentum = np.array(state["accreted_angular_momentum"], dtype=np.float64)
        self._energy = float(state["energy"])
        if "acceleration_bodies" in state:
            self._acc_bodies = np.array(state["acceleration_bodies"], dtype=np.float64)

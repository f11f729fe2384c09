"""The Lorentz push of charged particles in a background field, and what a field is to a Simulation.

:class:`Lorentz` is the ``field=`` piece of a Simulation: each half kick
rotates the velocities of the charged particles about the local field
(:mod:`diskjet.core.lorentz`), and the gyration frequency limits the step.
Every field (:class:`~diskjet.physics.fields.geometries.MagneticField`) is a
:class:`FieldPiece`, so a bare field can be passed as ``field=`` too: it is
then pushed by a :class:`Lorentz` with the default settings.

A field is written in its own frame (centred on the origin, axis along z);
``Lorentz(centre="central_mass")`` carries it with the central sink wherever
that moves, with the electric field that a field frozen to a moving star has
in the lab.
"""
import weakref

import numpy as np

from ...core import lorentz as core_lorentz
from ...parameters import Parameter
from ..base import PhysicsPiece
from ..gravity import CentralMass

__all__ = ["FieldPiece", "Lorentz", "DEFAULT_GYRATION_FACTOR"]

#: state array of the charged runs: the round-off deficit of ``|v|^2`` that the last rotation of each
#: particle left over, made up at its next rotation [code velocity^2] (see diskjet.core.lorentz.rotate)
RESIDUAL = "lorentz_residual"
#: state array of the gyration vectors (q/m) B with block time steps (each particle's own, reordered with it)
OMEGA = "lorentz_omega"
#: state array of the velocity of the field lines' frame with block time steps (the drift E x B / B^2 of rotating
#: lines plus the velocity of the star that carries the field)
DRIFT = "lorentz_drift"

#: where a Lorentz push can centre its field
CENTRES = ("origin", "central_mass")

#: default C_g of the gyration step ``dt <= C_g / |omega_c|`` (radians of gyration per step)
DEFAULT_GYRATION_FACTOR = 0.1

#: what the half kick passes for the arrays a push does not use
_NO_DRIFT = np.zeros((0, 3))
_NO_RESIDUAL = np.zeros(0)
#: the centre and the centre's velocity of a field at the origin (zeros: the arithmetic of a field that does not
#: move, to the bit)
_AT_REST = np.zeros(3)


class FieldPiece(PhysicsPiece):
    """A background field as a Simulation ``field=`` piece: pushed by a :class:`Lorentz` of default settings.

    The base of :class:`~diskjet.physics.fields.geometries.MagneticField`;
    a subclass gives the field in code units through ``code(units)`` and
    ``rotation_code(units)``, which the push reads.
    """

    profile_name = "magnetic"

    def typed_dict(self):
        """``{"type": class name, parameters ...}``: the field as files store it (inside a push or a sum)."""
        return dict(type=type(self).__name__, **self.to_dict())

    def _pusher(self):
        pusher = self.__dict__.get("_default_pusher")
        if pusher is None:
            pusher = self.__dict__["_default_pusher"] = Lorentz(self)
        return pusher

    def bind(self, sim):
        """Bind the default :class:`Lorentz` push of this field to ``sim``."""
        self._pusher().bind(sim)

    #: half_kick takes one half step per particle of the group too (see PhysicsPiece.kicks_each)
    kicks_each = True

    def half_kick(self, sim, dt_half):
        """Magnetic half kick with the default settings (see :meth:`Lorentz.half_kick`)."""
        return self._pusher().half_kick(sim, dt_half)

    def timestep(self, sim):
        """Gyration step with the default factor (see :meth:`Lorentz.timestep`) [code time]."""
        return self._pusher().timestep(sim)

    def drift(self, sim, dt):
        """Marks the field at the particles for re-evaluation (see :meth:`Lorentz.drift`)."""
        self._pusher().drift(sim, dt)

    def after_forces(self, sim):
        """Block steps: gyration vectors of the active particles (see :meth:`Lorentz.after_forces`)."""
        self._pusher().after_forces(sim)

    def particle_timestep(self, sim, out):
        """Block steps: per-particle gyration step (see :meth:`Lorentz.particle_timestep`) [code time]."""
        self._pusher().particle_timestep(sim, out)

    def checkpoint_state(self, sim):
        """The push's state (see :meth:`Lorentz.checkpoint_state`)."""
        return self._pusher().checkpoint_state(sim)

    def restore_state(self, sim, state):
        """Put back what :meth:`checkpoint_state` returned."""
        self._pusher().restore_state(sim, state)


class _Binding:
    """What a Lorentz piece keeps per Simulation.

    The code-unit field, the charged-particle flag, and ``omega`` (N, 3), the
    gyration vectors ``(q/m) B`` at the current positions with the largest
    ``|omega|``: positions change only in the drift, so the field is evaluated
    once per step (at the second half kick) and serves the gyration step and
    the first half kick of the next step as well.
    """

    __slots__ = ("kinds", "params", "scales", "kernels", "rotation", "drift", "qm", "charged", "omega", "largest",
                 "fresh", "position", "sinks", "sink", "moving", "framed", "frame_velocity", "moved")


class Lorentz(PhysicsPiece):
    """The Lorentz push of charged particles in a background field: the Simulation's ``field=`` piece.

    Each half kick is Strang split, ``v += a dt/4; rotate v about B by
    |omega_c| dt/2; v += a dt/4`` (``dt`` the full step, ``a`` every other
    acceleration, ``omega_c = (q/m) B``), so that the magnetic force does no
    work: in a pure field the speed is kept to round-off for any step and any
    number of steps, and with gravity and hydro the step stays second order.
    Neutral particles get the plain kick.  With no charged particle no
    magnetic pass runs and nothing is allocated; with charged particles the
    state holds one extra array, ``"lorentz_residual"`` (the round-off that
    each particle's last rotation left in ``|v|^2``, made up at the next).

    A field whose lines rotate (:class:`RotatingField`, a rotating
    :class:`HourglassField`) carries the electric field
    ``E = -(Omega_F z_hat x r) x B``; each half kick then rotates the velocity
    relative to the field lines, ``v - u`` with ``u = E x B / |B|^2``, so the
    speed in the frame of the lines is kept and the field does work on the
    gas.  ``u`` is kept per particle (N, 3) next to ``omega_c``, and the
    residual bookkeeping is not used.

    With ``centre="central_mass"`` the field follows the central sink: it is
    evaluated at ``r - r_*`` (``r_*`` the sink's position at each evaluation of
    the field), its lines rotate about the sink, and, when the sink moves at
    ``v_*``, they move with it: in the lab the field carries
    ``E = -(v_* + Omega_F z_hat x (r - r_*)) x B``, and a static field
    ``E = -v_* x B``.  The push then rotates ``v - v_* - u`` (with ``u`` that
    of the rotation about the sink), so a system that moves as a whole, star
    and gas, is pushed as the same system at rest.  The axis stays along z
    (the field is carried, not turned).

    Parameters
    ----------
    field : MagneticField
        The background field.
    gyration_factor : float or None
        ``C_g`` of the step criterion ``dt <= C_g / max|omega_c|`` (radians of
        gyration per step; default 0.1, which keeps the gyration radius of
        the leapfrog within ``C_g^2 / 24 = 0.04%`` and the drift under a
        constant force within ``C_g^2 / 48``).  None switches the criterion
        off; the push stays stable (the rotation keeps the speed, and an
        unresolved gyration, over 0.5 rad per half kick, turns by a Boris-like
        angle that saturates below pi, so drifts keep their direction and stay
        within 2% of guiding-centre theory) but the gyration phase is lost.
    rotation : {"exact", "boris"}
        Rotation angle ``|omega_c| dt/2`` per half kick (the exact gyration
        phase in a uniform field, for half kicks of up to 0.5 rad; see
        above for longer ones), or the Boris angle ``2 atan(|omega_c| dt/4)``,
        whose phase lags but whose drift under a constant force is exact for
        any step (a choice for long steps, ``gyration_factor=None``).
    centre : {"origin", "central_mass"}
        Where the field is centred: the origin (default; a field fixed in the
        frame of the Simulation), or the central sink, the most massive sink
        of the Simulation's :class:`~diskjet.CentralMass` when the run starts
        (the first of equal masses, the same rule as the Kepler split), at its
        live position and with its velocity (zero for a ``fixed`` sink).

    Notes
    -----
    The field is evaluated once per step, after the drift: the second half
    kick, the gyration step and the next step's first half kick all act at
    those positions and share it.  With ``centre="central_mass"`` that
    evaluation reads the sink where it is then, drifted (and after accretion)
    with the particles; with block steps too, where every particle and the
    sinks are drifted at every substep and an inactive particle keeps the
    field of its own last evaluation, made with the sink of that moment.  The
    sink's velocity is the one it has at the evaluation, before its closing
    half kick: it lags the sink's velocity at the particles' time by
    ``a_* dt / 2`` (``a_*`` the sink's acceleration by the gas), which the
    electric field ``-v_* x B`` carries.

    Examples
    --------
    >>> import astropy.units as u, diskjet
    >>> piece = diskjet.Lorentz(diskjet.UniformField(B=[0, 0, 1] * u.mG), gyration_factor=0.05)
    """

    profile_name = "magnetic"

    parameters = (
        Parameter("gyration_factor", "number", DEFAULT_GYRATION_FACTOR, minimum=0, strict=True,
                  doc="C_g of dt <= C_g / |omega_c| (None: off)"),
        Parameter("rotation", "choice", "exact", choices=("exact", "boris"), doc="rotation angle of the push"),
        Parameter("centre", "choice", "origin", choices=CENTRES,
                  doc="centre of the field: the origin, or the central sink wherever it moves (its axis along z)"),
    )

    def __init__(self, field, **given):
        if not isinstance(field, FieldPiece):
            raise TypeError(f"Lorentz.field must be a magnetic field (UniformField, ToroidalField, ...), "
                            f"got {field!r}")
        super().__init__(**given)
        self.field = field
        self._scheme = core_lorentz.BORIS if self.rotation == "boris" else core_lorentz.EXACT
        self._bindings = weakref.WeakKeyDictionary()

    def __repr__(self):
        return (f"Lorentz({self.field!r}, gyration_factor={self.gyration_factor!r}, rotation={self.rotation!r}, "
                f"centre={self.centre!r})")

    def to_dict(self):
        """Push settings and the field (``{"type": ..., parameters ...}``), for files."""
        out = super().to_dict()
        out["field"] = self.field.typed_dict()
        return out

    def bind(self, sim):
        """Convert the field to the Simulation's code units (B in its magnetic-field unit)."""
        b = _Binding()
        kinds, params, customs = self.field.code(sim.units)
        b.kinds, b.params = kinds, params
        b.kernels, b.scales = core_lorentz.field_kernels(customs)
        b.rotation = self.field.rotation_code(sim.units)
        b.drift = None
        b.qm = None
        b.charged = False
        b.omega = None
        b.largest = 0.0
        b.fresh = False
        b.position = None
        b.sinks = _central_mass(sim) if self.centre == "central_mass" else None
        b.sink = None
        b.moving = False
        b.framed = b.rotation is not None
        b.frame_velocity = np.zeros(3)
        b.moved = True
        self._bindings[sim] = b
        self._charged(sim, b)

    def _binding(self, sim):
        b = self._bindings.get(sim)
        if b is None:
            self.bind(sim)
            b = self._bindings[sim]
        return b

    @staticmethod
    def _frame(b):
        """The centre [code length] and its live velocity [code velocity] (float64 (3,) each)."""
        if b.sinks is None:
            return _AT_REST, _AT_REST
        if b.sink is None:
            # chosen at the first use: a CentralMass given among pieces= is bound after this piece
            b.sink = int(np.argmax(b.sinks.mass_code))
            b.moving = bool(b.sinks.moving[b.sink])
            b.framed = b.rotation is not None or b.moving
            b.fresh = False
        centre = b.sinks.position_code[b.sink]
        return centre, b.sinks.velocity_code[b.sink] if b.moving else _AT_REST

    def centre_code(self, sim):
        """The field's centre and its velocity now, float64 arrays (3,) [code length, code velocity].

        The origin at rest with ``centre="origin"``; else the central sink's
        live position and velocity (zero velocity for a fixed sink).
        """
        centre, velocity = self._frame(self._binding(sim))
        return centre.copy(), velocity.copy()

    @staticmethod
    def _charged(sim, b):
        # q/m is in code units already (Particles converted it); the flag is re-read only when
        # the array is replaced (particle removal, a checkpoint), since reordering permutes it in place
        qm = sim.state.get("charge_to_mass")
        if qm is not b.qm:
            b.qm = qm
            b.charged = qm is not None and core_lorentz.any_charged(qm)
            b.fresh = False
        return b.charged

    def _gyration_vectors(self, sim, b):
        # (q/m) B at the current positions; recomputed after a drift or when the state was replaced
        s = sim.state
        position = s["position"]
        targets = sim.active
        centre, velocity = self._frame(b)
        if b.moving:
            # the star's velocity at the first evaluation after the particles moved; kept (and checkpointed), so that
            # the field evaluated again at the same positions, after a restart, is the same to the bit
            if b.moved:
                b.frame_velocity = velocity.copy()
                b.moved = False
            velocity = b.frame_velocity
        framed = b.framed
        if sim.timestepping.block:
            # block steps: an inactive particle keeps the omega (and drift) of its step's start (its opening
            # kick used it), so they are state arrays, reordered, removed and checkpointed with the particle
            omega = s.get(OMEGA)
            drift = s.get(DRIFT) if framed else None
            if omega is None or omega.shape[0] != position.shape[0] or (
                    framed and (drift is None or drift.shape[0] != position.shape[0])):
                omega = s[OMEGA] = np.zeros((position.shape[0], 3))
                if framed:
                    drift = s[DRIFT] = np.zeros((position.shape[0], 3))
                b.fresh = False
                targets = np.arange(position.shape[0])
            b.omega = omega
            b.drift = drift
        if b.fresh and position is b.position and b.omega.shape[0] == position.shape[0]:
            return
        if b.omega is None or b.omega.shape[0] != position.shape[0]:
            b.omega = np.zeros((position.shape[0], 3))
        if framed and (b.drift is None or b.drift.shape[0] != position.shape[0]):
            b.drift = np.zeros((position.shape[0], 3))
        if b.rotation is not None:
            b.largest = float(core_lorentz.drift_gyration_vectors(targets, position, b.qm, b.kinds, b.params,
                                                                  b.rotation, centre, velocity, b.omega, b.drift))
        else:
            b.largest = float(b.kernels.gyration_vectors(targets, position, b.qm, b.kinds, b.params, b.scales,
                                                         centre, b.omega))
            if framed:
                core_lorentz.frame_drift(targets, b.qm, velocity, b.drift)
        b.position = position
        b.fresh = True

    def charged(self, sim):
        """Whether ``sim`` has a charged particle (the magnetic pass runs only then)."""
        return self._charged(sim, self._binding(sim))

    #: half_kick takes one half step per particle of the group too (see PhysicsPiece.kicks_each)
    kicks_each = True

    def half_kick(self, sim, dt_half):
        """Half kick with the magnetic rotation (returns True), or nothing (False) when no particle is charged.

        Parameters
        ----------
        sim : Simulation
        dt_half : float or float64 array
            Half step [code time]: one for every particle of ``sim.active``, or one per particle.
        """
        b = self._binding(sim)
        if not self._charged(sim, b):
            return False
        s = sim.state
        self._frame(b)
        if not b.framed:
            residual = s.get(RESIDUAL)
            if residual is None or residual.shape != b.qm.shape:
                residual = s[RESIDUAL] = np.zeros(b.qm.shape)
        else:
            residual = _NO_RESIDUAL  # a push in moving lines keeps no round-off residual (u changes every step)
        self._gyration_vectors(sim, b)
        drift = b.drift if b.framed else _NO_DRIFT
        core_lorentz.rotation_half_kick(sim.active, s["velocity"], s["acceleration"], b.qm, b.omega, residual,
                                        drift, np.atleast_1d(np.asarray(dt_half, dtype=np.float64)), self._scheme)
        return True

    def drift(self, sim, dt):
        """The particles have moved: the field at them is evaluated afresh at the next use."""
        b = self._bindings.get(sim)
        if b is not None:
            b.fresh = False
            b.moved = True

    def checkpoint_state(self, sim):
        """The velocity of the moving star at the last evaluation of the field, if the field follows one.

        Restored, the field evaluated again at the same positions is the same
        to the bit (the star has taken its closing kick since).  ``{}`` for a
        field at the origin or on a fixed star.
        """
        b = self._bindings.get(sim)
        if b is None or not b.moving:
            return {}
        return {"frame_velocity": b.frame_velocity}

    def restore_state(self, sim, state):
        """Put back what :meth:`checkpoint_state` returned."""
        b = self._binding(sim)
        b.fresh = False
        if "frame_velocity" in state:
            b.frame_velocity = np.array(state["frame_velocity"], dtype=np.float64)
            b.moved = False

    def after_forces(self, sim):
        """Block steps: the gyration vectors of the active particles at their new positions."""
        b = self._binding(sim)
        if self._charged(sim, b):
            self._gyration_vectors(sim, b)

    def particle_timestep(self, sim, out):
        """Block steps: ``C_g / |omega_c|`` of each active charged particle (code time)."""
        if self.gyration_factor is None:
            return
        b = self._binding(sim)
        if not self._charged(sim, b):
            return
        self._gyration_vectors(sim, b)
        core_lorentz.gyration_timestep(sim.active, b.qm, b.omega, self.gyration_factor, out)

    def max_gyrofrequency(self, sim):
        """Largest ``|omega_c|`` over the charged particles [code frequency] (0 if none)."""
        b = self._binding(sim)
        if not self._charged(sim, b):
            return 0.0
        self._gyration_vectors(sim, b)
        return b.largest

    def timestep(self, sim):
        """``C_g / max|omega_c|`` [code time]; inf when the criterion is off or nothing is charged."""
        if self.gyration_factor is None:
            return np.inf
        w = self.max_gyrofrequency(sim)
        return self.gyration_factor / w if w > 0.0 else np.inf


def _central_mass(sim):
    """The one :class:`~diskjet.CentralMass` of ``sim``, which a field centred on the central sink follows."""
    found = [piece for piece in sim.pieces if isinstance(piece, CentralMass)]
    if len(found) != 1:
        raise ValueError(f"Lorentz.centre = 'central_mass' centres the field on the most massive sink of the "
                         f"simulation's CentralMass; this simulation has {len(found)} CentralMass pieces (expected "
                         f"1): add central_mass=CentralMass(...), or give Lorentz(..., centre='origin') for a field "
                         f"fixed at the origin")
    return found[0]

"""The Lorentz push of charged particles in a background field, and what a field is to a Simulation.

:class:`Lorentz` is the ``field=`` piece of a Simulation: each half kick
rotates the velocities of the charged particles about the local field
(:mod:`diskjet.core.lorentz`), and the gyration frequency limits the step.
Every field (:class:`~diskjet.physics.fields.geometries.MagneticField`) is a
:class:`FieldPiece`, so a bare field can be passed as ``field=`` too: it is
then pushed by a :class:`Lorentz` with the default settings.
"""
import weakref

import numpy as np

from ...core import lorentz as core_lorentz
from ...parameters import Parameter
from ..base import PhysicsPiece

__all__ = ["FieldPiece", "Lorentz", "DEFAULT_GYRATION_FACTOR"]

#: state array of the charged runs: the round-off deficit of ``|v|^2`` that the last rotation of each
#: particle left over, made up at its next rotation [code velocity^2] (see diskjet.core.lorentz.rotate)
RESIDUAL = "lorentz_residual"
#: state array of the gyration vectors (q/m) B with block time steps (each particle's own, reordered with it)
OMEGA = "lorentz_omega"
#: state array of the drift velocity E x B / B^2 of rotating field lines with block time steps
DRIFT = "lorentz_drift"

#: default C_g of the gyration step ``dt <= C_g / |omega_c|`` (radians of gyration per step)
DEFAULT_GYRATION_FACTOR = 0.1

#: what the half kick passes for the arrays a push does not use
_NO_DRIFT = np.zeros((0, 3))
_NO_RESIDUAL = np.zeros(0)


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


class _Binding:
    """What a Lorentz piece keeps per Simulation.

    The code-unit field, the charged-particle flag, and ``omega`` (N, 3), the
    gyration vectors ``(q/m) B`` at the current positions with the largest
    ``|omega|``: positions change only in the drift, so the field is evaluated
    once per step (at the second half kick) and serves the gyration step and
    the first half kick of the next step as well.
    """

    __slots__ = ("kinds", "params", "scales", "kernels", "rotation", "drift", "qm", "charged", "omega", "largest",
                 "fresh", "position")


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

    Notes
    -----
    The field is evaluated once per step, after the drift: the second half
    kick, the gyration step and the next step's first half kick all act at
    those positions and share it.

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
        return f"Lorentz({self.field!r}, gyration_factor={self.gyration_factor!r}, rotation={self.rotation!r})"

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
        self._bindings[sim] = b
        self._charged(sim, b)

    def _binding(self, sim):
        b = self._bindings.get(sim)
        if b is None:
            self.bind(sim)
            b = self._bindings[sim]
        return b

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
        rotating = b.rotation is not None
        if sim.timestepping.block:
            # block steps: an inactive particle keeps the omega (and drift) of its step's start (its opening
            # kick used it), so they are state arrays, reordered, removed and checkpointed with the particle
            omega = s.get(OMEGA)
            drift = s.get(DRIFT) if rotating else None
            if omega is None or omega.shape[0] != position.shape[0] or (
                    rotating and (drift is None or drift.shape[0] != position.shape[0])):
                omega = s[OMEGA] = np.zeros((position.shape[0], 3))
                if rotating:
                    drift = s[DRIFT] = np.zeros((position.shape[0], 3))
                b.fresh = False
                targets = np.arange(position.shape[0])
            b.omega = omega
            b.drift = drift
        if b.fresh and position is b.position and b.omega.shape[0] == position.shape[0]:
            return
        if b.omega is None or b.omega.shape[0] != position.shape[0]:
            b.omega = np.zeros((position.shape[0], 3))
        if rotating:
            if b.drift is None or b.drift.shape[0] != position.shape[0]:
                b.drift = np.zeros((position.shape[0], 3))
            b.largest = float(core_lorentz.drift_gyration_vectors(targets, position, b.qm, b.kinds, b.params,
                                                                  b.rotation, b.omega, b.drift))
        else:
            b.largest = float(b.kernels.gyration_vectors(targets, position, b.qm, b.kinds, b.params, b.scales,
                                                         b.omega))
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
        if b.rotation is None:
            residual = s.get(RESIDUAL)
            if residual is None or residual.shape != b.qm.shape:
                residual = s[RESIDUAL] = np.zeros(b.qm.shape)
        else:
            residual = _NO_RESIDUAL  # a rotating push keeps no round-off residual (u changes every step)
        self._gyration_vectors(sim, b)
        drift = _NO_DRIFT if b.rotation is None else b.drift
        core_lorentz.rotation_half_kick(sim.active, s["velocity"], s["acceleration"], b.qm, b.omega, residual,
                                        drift, np.atleast_1d(np.asarray(dt_half, dtype=np.float64)), self._scheme)
        return True

    def drift(self, sim, dt):
        """The particles have moved: the field at them is evaluated afresh at the next use."""
        b = self._bindings.get(sim)
        if b is not None:
            b.fresh = False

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

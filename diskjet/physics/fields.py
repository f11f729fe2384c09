"""Background magnetic fields, charged particles and the Lorentz push.

The field is prescribed (pseudo-MHD): it acts on charged particles through
``a = (q/m) v x B`` and is not evolved.  Field objects carry astropy
Quantities and compose with ``+``::

    >>> import astropy.units as u, diskjet
    >>> field = (diskjet.ToroidalField(B0=1 * u.mG, reference_radius=1 * u.AU, scale_height=0.05 * u.AU)
    ...          + diskjet.VerticalField(B0=0.1 * u.mG))
    >>> field.evaluate([1.0, 0.0, 1.0] * u.AU).round(6)
    <Quantity [0.    , 0.001 , 0.0001] G>

Any field object can be passed as ``Simulation(field=...)``: it then pushes
the charged particles with the default settings of :class:`Lorentz`, which
can be given explicitly to change them (``field=Lorentz(field, gyration_factor=0.05)``).

Every field is centred on the origin with its symmetry axis along z (where a
disk scene puts the central mass).  Cylindrical radius ``R = sqrt(x^2 + y^2)``,
spherical radius ``r = |x|``, azimuthal unit vector ``phi_hat = (-y, x, 0)/R``.
"""
import weakref

import astropy.constants as const
import astropy.units as u
import numpy as np

from ..core import lorentz as core_lorentz
from ..parameters import Parameter
from ..units import UnitError, UnitSystem, require_quantity
from .base import PhysicsPiece

__all__ = [
    "MagneticField", "UniformField", "ToroidalField", "VerticalField", "DipoleField", "SplitMonopoleField",
    "HelicalField", "HourglassField", "RotatingField", "FieldSum", "CustomField", "Lorentz",
    "charge_to_mass_for_magnetisation", "charge_to_mass_by_region", "DEFAULT_GYRATION_FACTOR",
]

#: state array of the charged runs: the round-off deficit of ``|v|^2`` that the last rotation of each
#: particle left over, made up at its next rotation [code velocity^2] (see diskjet.core.lorentz.rotate)
RESIDUAL = "lorentz_residual"
#: state array of the gyration vectors (q/m) B with block time steps (each particle's own, reordered with it)
OMEGA = "lorentz_omega"
#: state array of the drift velocity E x B / B^2 of rotating field lines with block time steps
DRIFT = "lorentz_drift"

#: default C_g of the gyration step ``dt <= C_g / |omega_c|`` (radians of gyration per step)
DEFAULT_GYRATION_FACTOR = 0.1

_EVALUATION_UNITS = UnitSystem(u.AU, u.solMass)

#: what the half kick passes for the arrays a push does not use
_NO_DRIFT = np.zeros((0, 3))
_NO_RESIDUAL = np.zeros(0)


def _row(*values):
    row = np.zeros(core_lorentz.N_PARAMS)
    row[:len(values)] = values
    return row


class MagneticField(PhysicsPiece):
    """Base class of the background fields; also a Simulation ``field=`` piece with default push settings.

    Subclasses implement ``_components(units)`` (a list of ``(kind, row)`` of
    preset components in code units) and, for a field of a user's own,
    ``_customs(units)`` (a list of ``(function, length_scale, field_scale)``).
    """

    profile_name = "magnetic"

    # ------------------------------------------------------------ composition
    def __add__(self, other):
        if not isinstance(other, MagneticField):
            return NotImplemented
        return FieldSum(self, other)

    def __radd__(self, other):
        if isinstance(other, (int, float)) and other == 0:  # lets sum() start from 0
            return self
        return NotImplemented

    def _components(self, units):
        return []

    def _rotations(self, units):
        # one row (mode, value, r_in) per preset component: none rotates unless a subclass says so
        return [np.zeros(core_lorentz.N_ROTATION) for _ in self._components(units)]

    def _customs(self, units):
        return []

    def rotation_code(self, units):
        """The rotation of the field lines in code units, or None if the field is static.

        Returns
        -------
        float64 array (n_components, 3) or None
            One row per preset component (see
            :func:`diskjet.core.lorentz.field_and_drift`).

        Raises
        ------
        ValueError
            If poloidal components rotate differently (or one rotates and
            another does not): their electric field would then have a part
            along ``B``, which no rotation of field lines makes.
        """
        kinds, _, customs = self.code(units)
        rows = np.array(self._rotations(units), dtype=np.float64).reshape(len(kinds), core_lorentz.N_ROTATION)
        if not np.any(rows[:, 0] != core_lorentz.ROTATION_NONE):
            return None
        if customs:
            raise ValueError(f"{self!r}: a rotating field cannot include a CustomField (its field lines' rotation "
                             f"is not known)")
        poloidal = rows[kinds != core_lorentz.TOROIDAL]
        if poloidal.shape[0] > 1 and (np.any(poloidal != poloidal[0])
                                      or poloidal[0, 0] == core_lorentz.ROTATION_KEPLER):
            raise ValueError(f"{self!r}: the poloidal parts of a rotating field must rotate together as one "
                             f"(one RotatingField around them all, or a single rotating HourglassField); field "
                             f"lines that rotate at different rates would have an electric field along B")
        return rows

    def code(self, units):
        """The field in code units, as the compiled push reads it.

        Parameters
        ----------
        units : UnitSystem

        Returns
        -------
        kinds : int64 array (n_components,)
        params : float64 array (n_components, 8)
            Preset components [code magnetic field, code length] (see
            :func:`diskjet.core.lorentz.preset_field`).
        customs : list of (function, float, float)
            User functions with the factor from code length to their length
            unit and from their field unit to the code field.
        """
        rows = self._components(units)
        kinds = np.array([k for k, _ in rows], dtype=np.int64)
        params = np.array([r for _, r in rows], dtype=np.float64).reshape(len(rows), core_lorentz.N_PARAMS)
        return kinds, params, self._customs(units)

    @property
    def reference_strength(self):
        """Characteristic field strength at the reference radius, Quantity [magnetic field].

        Used by :func:`charge_to_mass_for_magnetisation`.  Defined for the
        presets; a sum or a custom field has none (give the strength explicitly).
        """
        raise TypeError(f"{type(self).__name__} has no single reference strength; give field_strength as a "
                        f"Quantity (for example 1 * u.mG)")

    # ------------------------------------------------------------ evaluation
    def evaluate(self, position, units=None, unit=u.G):
        """The field at given points.

        Parameters
        ----------
        position : Quantity [length], shape (3,) or (N, 3)
            Points.
        units : UnitSystem, optional
            Units in which to evaluate; needed only by a :class:`CustomField`
            written in code units (the result of the presets does not depend on it).
        unit : astropy unit of magnetic field
            Unit of the result (default gauss).

        Returns
        -------
        Quantity [magnetic field], shape (3,) or (N, 3)
            ``(Bx, By, Bz)``, computed by the same compiled code as the push.
        """
        position = require_quantity(position, "length", "position")
        if position.shape[-1:] != (3,) or position.ndim > 2:
            raise ValueError(f"position must have shape (3,) or (N, 3), got {position.shape}")
        if units is None:
            if self._needs_code_units():
                raise UnitError(f"{self!r} works in code units: give evaluate(..., units=UnitSystem(...))")
            units = _EVALUATION_UNITS
        pos = np.ascontiguousarray(np.atleast_2d(units.to_code(position, "length", "position")), dtype=np.float64)
        kinds, params, customs = self.code(units)
        kernels, scales = _kernels(customs)
        out = np.empty_like(pos)
        kernels.field_values(pos, kinds, params, scales, out)
        if position.ndim == 1:
            out = out[0]
        return units.to_physical(out, "magnetic_field", unit)

    def _needs_code_units(self):
        return False

    def drift_velocity(self, position, unit=u.km / u.s):
        """Velocity ``E x B / |B|^2`` of the field lines at given points (zero for a static field).

        A rotating field carries the electric field ``E = -(Omega_F z_hat x
        r) x B``; a charged particle gyrates about a guiding centre that moves
        with this velocity, whatever its charge.

        Parameters
        ----------
        position : Quantity [length], shape (3,) or (N, 3)
        unit : astropy unit of velocity
            Unit of the result (default km/s).

        Returns
        -------
        Quantity [velocity], shape (3,) or (N, 3)
        """
        position = require_quantity(position, "length", "position")
        if position.shape[-1:] != (3,) or position.ndim > 2:
            raise ValueError(f"position must have shape (3,) or (N, 3), got {position.shape}")
        units = _EVALUATION_UNITS
        pos = np.ascontiguousarray(np.atleast_2d(units.to_code(position, "length", "position")), dtype=np.float64)
        out = np.zeros_like(pos)
        rotation = self.rotation_code(units)
        if rotation is not None:
            kinds, params, _ = self.code(units)
            core_lorentz.drift_values(pos, kinds, params, rotation, out)
        if position.ndim == 1:
            out = out[0]
        return units.to_physical(out, "velocity", unit)

    # ------------------------------------------------ Simulation piece hooks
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


def _kernels(customs):
    if not customs:
        return core_lorentz.PRESET_KERNELS, np.zeros((0, 2))
    kernels = core_lorentz.custom_kernels(tuple(f for f, _, _ in customs))
    scales = np.array([[ls, fs] for _, ls, fs in customs], dtype=np.float64)
    return kernels, scales


def _to(units, value, kind, name):
    return units.to_code(value, kind, name)


class UniformField(MagneticField):
    """A uniform field.

    Parameters
    ----------
    B : Quantity [magnetic field], shape (3,)
        The field vector ``(Bx, By, Bz)``.

    Examples
    --------
    >>> import astropy.units as u, diskjet
    >>> diskjet.UniformField(B=[0, 0, 1] * u.uG).evaluate([1, 2, 3] * u.pc)
    <Quantity [0.e+00, 0.e+00, 1.e-06] G>
    """

    parameters = (Parameter("B", "magnetic_field", required=True, doc="field vector (Bx, By, Bz)"),)

    def __init__(self, **given):
        super().__init__(**given)
        if self.B.shape != (3,):
            raise ValueError(f"UniformField.B must have 3 components, got shape {self.B.shape}")

    def _components(self, units):
        b = _to(units, self.B, "magnetic_field", "UniformField.B")
        return [(core_lorentz.UNIFORM, _row(*b))]

    @property
    def reference_strength(self):
        """``|B|``, Quantity [magnetic field]."""
        return np.sqrt(np.sum(self.B ** 2))


_PROFILES = {"tanh": core_lorentz.PROFILE_TANH, "sign": core_lorentz.PROFILE_SIGN,
             "constant": core_lorentz.PROFILE_CONSTANT}


def _toroidal_row(units, owner, B0, R0, p, z0, profile, r_in):
    return (core_lorentz.TOROIDAL, _row(
        _to(units, B0, "magnetic_field", f"{owner}.B0" if owner == "ToroidalField" else f"{owner}.B_phi"),
        _to(units, R0, "length", f"{owner}.reference_radius"), p,
        _to(units, z0, "length", f"{owner}.scale_height") if z0 is not None else 1.0,
        _PROFILES[profile],
        _to(units, r_in, "length", f"{owner}.inner_radius") if r_in is not None else 0.0))


def _check_toroidal(owner, profile, scale_height):
    if profile == "tanh" and scale_height is None:
        raise ValueError(f"{owner}.scale_height is required with profile='tanh' (f(z) = tanh(z / scale_height))")


class ToroidalField(MagneticField):
    """Toroidal field ``B_phi = B0 (R/R0)^-p f(z)``, antisymmetric about the midplane by default.

    Parameters
    ----------
    B0 : Quantity [magnetic field]
        Amplitude at ``R0`` away from the midplane (``f -> 1``); its sign is the
        direction of the field above the plane (positive: along +phi).
    reference_radius : Quantity [length]
        ``R0``.
    power_law_index : float
        ``p`` (default 1: the current-free field of a current along the axis).
    scale_height : Quantity [length]
        ``z0`` of ``f(z) = tanh(z / z0)`` (required for ``profile="tanh"``).
    profile : {"tanh", "sign", "constant"}
        ``f(z)``: ``tanh(z/z0)`` (default), ``sign(z)`` (a current sheet in the
        midplane), or 1 (a field of one sign on both sides of the plane).
    inner_radius : Quantity [length], optional
        Inside this cylindrical radius the amplitude falls linearly to zero on
        the axis instead of following the power law (a current-carrying core).

    Notes
    -----
    ``B_phi`` is 0 on the axis (where ``phi_hat`` is undefined); without
    ``inner_radius`` and with ``p > 0`` it grows without bound towards the
    axis, and so does the gyration frequency of particles there.

    Examples
    --------
    >>> import astropy.units as u, diskjet
    >>> field = diskjet.ToroidalField(B0=2 * u.mG, reference_radius=1 * u.AU, scale_height=0.1 * u.AU)
    >>> field.evaluate([[2, 0, 10], [2, 0, -10]] * u.AU).round(6)
    <Quantity [[ 0.   ,  0.001,  0.   ],
               [ 0.   , -0.001,  0.   ]] G>
    """

    parameters = (
        Parameter("B0", "magnetic_field", required=True, doc="amplitude at R0 away from the midplane"),
        Parameter("reference_radius", "length", required=True, minimum=0, strict=True, doc="R0"),
        Parameter("power_law_index", "number", 1.0, doc="p in B_phi = B0 (R/R0)^-p f(z)"),
        Parameter("scale_height", "length", None, minimum=0, strict=True, doc="z0 in f(z) = tanh(z/z0)"),
        Parameter("profile", "choice", "tanh", choices=("tanh", "sign", "constant"), doc="vertical profile f(z)"),
        Parameter("inner_radius", "length", None, minimum=0, strict=True,
                  doc="radius inside which B_phi falls linearly to 0 on the axis"),
    )

    def __init__(self, **given):
        super().__init__(**given)
        _check_toroidal("ToroidalField", self.profile, self.scale_height)

    def _components(self, units):
        return [_toroidal_row(units, "ToroidalField", self.B0, self.reference_radius, self.power_law_index,
                              self.scale_height, self.profile, self.inner_radius)]

    @property
    def reference_strength(self):
        """``|B0|``, Quantity [magnetic field]."""
        return abs(self.B0)


def _vertical_row(units, owner, name, B0, R0, p, r_in):
    return (core_lorentz.VERTICAL, _row(
        _to(units, B0, "magnetic_field", f"{owner}.{name}"),
        _to(units, R0, "length", f"{owner}.reference_radius") if R0 is not None else 1.0, p,
        _to(units, r_in, "length", f"{owner}.inner_radius") if r_in is not None else 0.0))


def _check_vertical(owner, index_name, p, reference_radius, inner_radius):
    if p != 0 and reference_radius is None:
        raise ValueError(f"{owner}.reference_radius is required when {owner}.{index_name} is not 0")
    if p > 0 and inner_radius is None:
        raise ValueError(f"{owner}.inner_radius is required when {owner}.{index_name} > 0 "
                         f"(B_z = B0 (R/R0)^-p diverges on the axis)")


class VerticalField(MagneticField):
    """Vertical (poloidal) field ``B_z = B0 (R/R0)^-p``, the same at every height.

    A field of this form is divergence-free for any ``p``.

    Parameters
    ----------
    B0 : Quantity [magnetic field]
        ``B_z`` at ``R0`` (everywhere when ``p = 0``).
    reference_radius : Quantity [length], optional
        ``R0`` (required when ``p != 0``).
    power_law_index : float
        ``p`` (default 0: uniform).
    inner_radius : Quantity [length], optional
        Inside this radius ``B_z`` stays at its value there (required when ``p > 0``).

    Examples
    --------
    >>> import astropy.units as u, diskjet
    >>> field = diskjet.VerticalField(B0=1 * u.mG, reference_radius=1 * u.AU, power_law_index=1,
    ...                               inner_radius=0.1 * u.AU)
    >>> field.evaluate([2, 0, 5] * u.AU)
    <Quantity [0.    , 0.    , 0.0005] G>
    """

    parameters = (
        Parameter("B0", "magnetic_field", required=True, doc="B_z at R0"),
        Parameter("reference_radius", "length", None, minimum=0, strict=True, doc="R0"),
        Parameter("power_law_index", "number", 0.0, doc="p in B_z = B0 (R/R0)^-p"),
        Parameter("inner_radius", "length", None, minimum=0, strict=True,
                  doc="radius inside which B_z is constant"),
    )

    def __init__(self, **given):
        super().__init__(**given)
        _check_vertical("VerticalField", "power_law_index", self.power_law_index, self.reference_radius,
                        self.inner_radius)

    def _components(self, units):
        return [_vertical_row(units, "VerticalField", "B0", self.B0, self.reference_radius, self.power_law_index,
                              self.inner_radius)]

    @property
    def reference_strength(self):
        """``|B0|``, Quantity [magnetic field]."""
        return abs(self.B0)


class DipoleField(MagneticField):
    """A dipole along the z axis, ``B = mu (3 z r / r^5 - z_hat / r^3)`` with ``mu = B0 R0^3 / 2``.

    Parameters
    ----------
    B0 : Quantity [magnetic field]
        Field at the pole at distance ``R0``: ``B(0, 0, R0) = B0 z_hat``; the
        field in the equatorial plane at ``R0`` is ``-B0/2 z_hat``.
    reference_radius : Quantity [length]
        ``R0`` (a stellar radius, say).
    inner_radius : Quantity [length], optional
        Inside this radius the field is uniform, ``2 mu / r_in^3 z_hat`` (that of a
        uniformly magnetised sphere); without it the field is 0 at the centre.

    Examples
    --------
    >>> import astropy.units as u, diskjet
    >>> field = diskjet.DipoleField(B0=1 * u.kG, reference_radius=2 * u.R_sun)
    >>> field.evaluate([0, 0, 4] * u.R_sun)
    <Quantity [  0.,   0., 125.] G>
    >>> field.evaluate([4, 0, 0] * u.R_sun)
    <Quantity [  0. ,   0. , -62.5] G>
    """

    parameters = (
        Parameter("B0", "magnetic_field", required=True, doc="polar field at distance R0"),
        Parameter("reference_radius", "length", required=True, minimum=0, strict=True, doc="R0"),
        Parameter("inner_radius", "length", None, minimum=0, strict=True,
                  doc="radius inside which the field is uniform"),
    )

    def _components(self, units):
        b0 = _to(units, self.B0, "magnetic_field", "DipoleField.B0")
        r0 = _to(units, self.reference_radius, "length", "DipoleField.reference_radius")
        r_in = _to(units, self.inner_radius, "length", "DipoleField.inner_radius") if self.inner_radius is not None \
            else 0.0
        return [(core_lorentz.DIPOLE, _row(0.5 * b0 * r0 ** 3, r_in))]

    @property
    def reference_strength(self):
        """``|B0|`` (the polar field at R0), Quantity [magnetic field]."""
        return abs(self.B0)


class SplitMonopoleField(MagneticField):
    """Split monopole ``B = B0 (R0/r)^2 g(z) r_hat``, radial and of opposite sign on the two sides of the plane.

    Parameters
    ----------
    B0 : Quantity [magnetic field]
        ``|B|`` at distance ``R0``; positive: outward above the plane.
    reference_radius : Quantity [length]
        ``R0``.
    scale_height : Quantity [length], optional
        If given, ``g(z) = tanh(z / z0)`` smooths the current sheet of the
        midplane (the smoothed field is not divergence-free inside the sheet);
        otherwise ``g = sign(z)``.
    inner_radius : Quantity [length], optional
        Inside this radius the amplitude falls linearly to 0 at the centre.

    Examples
    --------
    >>> import astropy.units as u, diskjet
    >>> field = diskjet.SplitMonopoleField(B0=1 * u.G, reference_radius=1 * u.AU)
    >>> field.evaluate([[0, 0, 2], [0, 0, -2]] * u.AU)
    <Quantity [[0.  , 0.  , 0.25],
               [0.  , 0.  , 0.25]] G>
    """

    parameters = (
        Parameter("B0", "magnetic_field", required=True, doc="|B| at R0 (positive: outward above the plane)"),
        Parameter("reference_radius", "length", required=True, minimum=0, strict=True, doc="R0"),
        Parameter("scale_height", "length", None, minimum=0, strict=True,
                  doc="z0 of a tanh(z/z0) current sheet (default: sign(z))"),
        Parameter("inner_radius", "length", None, minimum=0, strict=True,
                  doc="radius inside which the amplitude falls linearly to 0"),
    )

    def _components(self, units):
        o = "SplitMonopoleField"
        return [(core_lorentz.SPLIT_MONOPOLE, _row(
            _to(units, self.B0, "magnetic_field", f"{o}.B0"),
            _to(units, self.reference_radius, "length", f"{o}.reference_radius"),
            _to(units, self.inner_radius, "length", f"{o}.inner_radius") if self.inner_radius is not None else 0.0,
            _to(units, self.scale_height, "length", f"{o}.scale_height") if self.scale_height is not None else 0.0))]

    @property
    def reference_strength(self):
        """``|B0|``, Quantity [magnetic field]."""
        return abs(self.B0)


class HelicalField(MagneticField):
    """Helical field: a toroidal ``B_phi = B_phi0 (R/R0)^-p f(z)`` plus a vertical ``B_z = B_z0 (R/R0)^-p_z``.

    Above the plane the field lines wind round the z axis with pitch
    ``B_z / B_phi``; with the default antisymmetric ``f`` the winding reverses
    below it, as in a disk that twists an open vertical field.

    Parameters
    ----------
    B_phi : Quantity [magnetic field]
        Toroidal amplitude at ``R0`` away from the midplane.
    B_z : Quantity [magnetic field]
        Vertical field at ``R0``.
    reference_radius : Quantity [length]
        ``R0``.
    power_law_index : float
        ``p`` of the toroidal part (default 1).
    vertical_power_law_index : float
        ``p_z`` of the vertical part (default 0).
    scale_height : Quantity [length]
        ``z0`` of ``f = tanh(z/z0)`` (required for ``profile="tanh"``).
    profile : {"tanh", "sign", "constant"}
        ``f(z)`` as in :class:`ToroidalField`.
    inner_radius : Quantity [length], optional
        Core radius of both parts (required when ``p_z > 0``).

    Examples
    --------
    >>> import astropy.units as u, diskjet
    >>> field = diskjet.HelicalField(B_phi=1 * u.mG, B_z=0.5 * u.mG, reference_radius=1 * u.AU, profile="sign")
    >>> field.evaluate([1, 0, 1] * u.AU)
    <Quantity [0.    , 0.001 , 0.0005] G>
    """

    parameters = (
        Parameter("B_phi", "magnetic_field", required=True, doc="toroidal amplitude at R0"),
        Parameter("B_z", "magnetic_field", required=True, doc="vertical field at R0"),
        Parameter("reference_radius", "length", required=True, minimum=0, strict=True, doc="R0"),
        Parameter("power_law_index", "number", 1.0, doc="p of B_phi"),
        Parameter("vertical_power_law_index", "number", 0.0, doc="p_z of B_z"),
        Parameter("scale_height", "length", None, minimum=0, strict=True, doc="z0 in f(z) = tanh(z/z0)"),
        Parameter("profile", "choice", "tanh", choices=("tanh", "sign", "constant"), doc="vertical profile f(z)"),
        Parameter("inner_radius", "length", None, minimum=0, strict=True, doc="core radius of both parts"),
    )

    def __init__(self, **given):
        super().__init__(**given)
        _check_toroidal("HelicalField", self.profile, self.scale_height)
        _check_vertical("HelicalField", "vertical_power_law_index", self.vertical_power_law_index,
                        self.reference_radius, self.inner_radius)

    def _components(self, units):
        return [_toroidal_row(units, "HelicalField", self.B_phi, self.reference_radius, self.power_law_index,
                              self.scale_height, self.profile, self.inner_radius),
                _vertical_row(units, "HelicalField", "B_z", self.B_z, self.reference_radius,
                              self.vertical_power_law_index, self.inner_radius)]

    @property
    def reference_strength(self):
        """``sqrt(B_phi^2 + B_z^2)``, Quantity [magnetic field]."""
        return np.sqrt(self.B_phi ** 2 + self.B_z ** 2)


class HourglassField(MagneticField):
    """Poloidal hourglass field whose lines flare out of the disk and turn vertical: ``R = R_f g(z)``.

    The field of the flux function ``psi = B0 R^2 / (2 g(z)^2)``:
    ``B_z = B0 / g^2``, ``B_R = B0 R g'(z) / g^3``, divergence-free, with
    ``B_z = B0`` in the midplane.  Its field lines become vertical at
    ``R = (1 + k) R_f`` for ``|z| >> z0``: a nozzle that collimates flow along
    it.  Two profiles:

    - ``"sheet"``: ``g = 1 + k tanh(|z| / z0)``.  ``B_R`` flips sign in the
      midplane (the current sheet of a disk that has dragged an open field
      outward) and the lines leave the disk at ``atan(k R_f / z0)`` from the
      vertical.
    - ``"smooth"``: ``g = 1 + k tanh(z / z0)^2``.  The lines cross the disk
      vertically and lean out most, by ``atan(0.77 k R_f / z0)``, at
      ``|z| = 0.66 z0``.

    The field lines can rotate about the z axis, which gives the electric
    field of ideal MHD, ``E = -(Omega_F z_hat x r) x B``; charged particles
    tied to rotating lines are flung out along them when the lines lean out
    more than 30 degrees from the vertical (Blandford & Payne 1982), and the
    field does work on them.

    Parameters
    ----------
    B0 : Quantity [magnetic field]
        ``B_z`` in the midplane.
    scale_height : Quantity [length]
        ``z0``: the height over which the lines turn vertical.
    flare : float
        ``k`` (default 1): lines end at ``(1 + k)`` times their footpoint radius.
    angular_velocity : Quantity [frequency], optional
        Rigid rotation ``Omega_F`` of all the field lines.
    keplerian_mass : Quantity [mass], optional
        Each field line rotates at the Keplerian angular velocity
        ``sqrt(G M / R_f^3)`` of its footpoint (isorotation, constant along
        the line: a field anchored in a Keplerian disk around ``M``).
    inner_radius : Quantity [length], optional
        With ``keplerian_mass``, footpoints inside this radius rotate at its
        angular velocity (required then: the Keplerian rate diverges on the axis).

    Examples
    --------
    >>> import astropy.units as u, diskjet
    >>> field = diskjet.HourglassField(B0=1 * u.mG, scale_height=1 * u.AU)
    >>> field.evaluate([[1, 0, 0], [0, 0, 100]] * u.AU).to(u.mG).round(6)
    <Quantity [[0.  , 0.  , 1.  ],
               [0.  , 0.  , 0.25]] mG>
    """

    parameters = (
        Parameter("B0", "magnetic_field", required=True, doc="B_z in the midplane"),
        Parameter("scale_height", "length", required=True, minimum=0, strict=True,
                  doc="z0 of g(z) = 1 + k tanh(|z|/z0)"),
        Parameter("flare", "number", 1.0, minimum=0.0, doc="k: field lines end at (1 + k) R_f"),
        Parameter("profile", "choice", "sheet", choices=("sheet", "smooth"),
                  doc="g(z) = 1 + k tanh(|z|/z0) (sheet) or 1 + k tanh(z/z0)^2 (smooth)"),
        Parameter("angular_velocity", "frequency", None, doc="rigid rotation Omega_F of the field lines"),
        Parameter("keplerian_mass", "mass", None, minimum=0, strict=True,
                  doc="field lines rotate at the Keplerian rate of their footpoints around this mass"),
        Parameter("inner_radius", "length", None, minimum=0, strict=True,
                  doc="footpoint radius inside which the Keplerian rotation is held at its value there"),
    )

    def __init__(self, **given):
        super().__init__(**given)
        if self.angular_velocity is not None and self.keplerian_mass is not None:
            raise ValueError("HourglassField: give angular_velocity (rigid rotation) or keplerian_mass "
                             "(Keplerian footpoints), not both")
        if self.keplerian_mass is not None and self.inner_radius is None:
            raise ValueError("HourglassField.inner_radius is required with keplerian_mass (the Keplerian rate "
                             "of footpoints diverges on the axis)")

    def _components(self, units):
        o = "HourglassField"
        return [(core_lorentz.HOURGLASS, _row(_to(units, self.B0, "magnetic_field", f"{o}.B0"),
                                              _to(units, self.scale_height, "length", f"{o}.scale_height"),
                                              float(self.flare), float(self.profile == "smooth")))]

    def _rotations(self, units):
        o = "HourglassField"
        row = np.zeros(core_lorentz.N_ROTATION)
        if self.angular_velocity is not None:
            row[:2] = core_lorentz.ROTATION_RIGID, _to(units, self.angular_velocity, "frequency",
                                                       f"{o}.angular_velocity")
        elif self.keplerian_mass is not None:
            row[:] = (core_lorentz.ROTATION_KEPLER,
                      units.G * _to(units, self.keplerian_mass, "mass", f"{o}.keplerian_mass"),
                      _to(units, self.inner_radius, "length", f"{o}.inner_radius"))
        return [row]

    @property
    def reference_strength(self):
        """``|B0|``, Quantity [magnetic field]."""
        return abs(self.B0)


class RotatingField(MagneticField):
    """A preset field whose field lines rotate rigidly about the z axis at ``Omega_F``.

    The rotation adds the electric field of ideal MHD,
    ``E = -(Omega_F z_hat x r) x B``, static for an axisymmetric field; a
    charged particle then feels ``q (v - Omega_F z_hat x r) x B`` (for its
    motion across the field) and gains or loses energy, while ``E - Omega_F
    L_z`` (the Jacobi constant, per unit mass) is conserved.  A toroidal
    part carries no electric field.  A stellar magnetosphere is
    ``RotatingField(DipoleField(...), angular_velocity=...)``.

    Parameters
    ----------
    field : MagneticField
        An axisymmetric preset field (a UniformField only along z; no CustomField).
    angular_velocity : Quantity [frequency]
        ``Omega_F`` (positive: counter-clockwise seen from +z).

    Examples
    --------
    >>> import astropy.units as u, diskjet
    >>> field = diskjet.RotatingField(diskjet.VerticalField(B0=1 * u.mG), angular_velocity=1 / u.yr)
    >>> field.drift_velocity([1, 0, 0] * u.AU, unit=u.AU / u.yr)[1]    # the field line at 1 au moves at 1 au/yr
    <Quantity 1. AU / yr>
    """

    parameters = (Parameter("angular_velocity", "frequency", required=True, doc="Omega_F of the field lines"),)

    def __init__(self, field, **given):
        if not isinstance(field, MagneticField):
            raise TypeError(f"RotatingField.field must be a magnetic field, got {field!r}")
        super().__init__(**given)
        terms = field.terms if isinstance(field, FieldSum) else (field,)
        for term in terms:
            if isinstance(term, CustomField):
                raise TypeError("RotatingField.field cannot include a CustomField (its axisymmetry is not known)")
            if isinstance(term, UniformField) and np.any(term.B[:2].value != 0):
                raise ValueError(f"RotatingField.field: a UniformField rotates only if it lies along z, got "
                                 f"B = {term.B}")
            if isinstance(term, RotatingField) or (isinstance(term, HourglassField)
                                                   and (term.angular_velocity is not None
                                                        or term.keplerian_mass is not None)):
                raise ValueError(f"RotatingField.field rotates already: {term!r}")
        self.field = field

    def _components(self, units):
        return self.field._components(units)

    def _rotations(self, units):
        spin = _to(units, self.angular_velocity, "frequency", "RotatingField.angular_velocity")
        rows = []
        for kind, _ in self._components(units):
            row = np.zeros(core_lorentz.N_ROTATION)
            if kind != core_lorentz.TOROIDAL:
                row[:2] = core_lorentz.ROTATION_RIGID, spin
            rows.append(row)
        return rows

    @property
    def reference_strength(self):
        """The wrapped field's reference strength, Quantity [magnetic field]."""
        return self.field.reference_strength

    def __repr__(self):
        return f"RotatingField({self.field!r}, angular_velocity={self.angular_velocity!r})"

    def to_dict(self):
        """The rotation and the wrapped field (``{"type": ..., parameters ...}``)."""
        out = super().to_dict()
        out["field"] = dict(type=type(self.field).__name__, **self.field.to_dict())
        return out


class FieldSum(MagneticField):
    """The sum of several fields (what ``field_a + field_b`` makes).

    Parameters
    ----------
    *fields : MagneticField
        The terms; nested sums are flattened.
    """

    def __init__(self, *fields):
        super().__init__()
        terms = []
        for f in fields:
            if not isinstance(f, MagneticField):
                raise TypeError(f"FieldSum terms must be magnetic fields, got {f!r}")
            terms.extend(f.terms if isinstance(f, FieldSum) else [f])
        if not terms:
            raise ValueError("FieldSum needs at least one field")
        self.terms = tuple(terms)

    def _components(self, units):
        return [row for f in self.terms for row in f._components(units)]

    def _rotations(self, units):
        return [row for f in self.terms for row in f._rotations(units)]

    def _customs(self, units):
        return [c for f in self.terms for c in f._customs(units)]

    def _needs_code_units(self):
        return any(f._needs_code_units() for f in self.terms)

    def __repr__(self):
        return " + ".join(repr(f) for f in self.terms)

    def to_dict(self):
        """The terms' parameters, as ``{"terms": [{"type": ..., ...}, ...]}``."""
        return {"terms": [dict(type=type(f).__name__, **f.to_dict()) for f in self.terms]}


class CustomField(MagneticField):
    """A field of the user's own: a Numba-compiled function of position.

    Parameters
    ----------
    function : numba dispatcher
        ``function(x, y, z) -> (Bx, By, Bz)``, compiled with ``@numba.njit``,
        taking three floats and returning a tuple of three floats.  It runs
        inside the compiled push, once per charged particle and half kick.
    length_unit : astropy unit of length, optional
        Unit of ``x, y, z`` as the function receives them (default: code length).
    field_unit : astropy unit of magnetic field, optional
        Unit of the returned components (default: the code field unit).

    Examples
    --------
    A field that winds up with height, written in AU and milligauss:

    >>> import numba, astropy.units as u, diskjet
    >>> @numba.njit
    ... def twisted(x, y, z):
    ...     R2 = x * x + y * y + 1e-12
    ...     b_phi = 2.0 * z / (1.0 + z * z)      # mG, rises and falls with height
    ...     return -b_phi * y / R2 ** 0.5, b_phi * x / R2 ** 0.5, 1.0
    >>> field = diskjet.CustomField(twisted, length_unit=u.AU, field_unit=u.mG)
    >>> field.evaluate([1, 0, 1] * u.AU).to(u.mG).round(6)
    <Quantity [0., 1., 1.] mG>

    Custom fields add to the presets: ``field + diskjet.VerticalField(B0=...)``.
    """

    def __init__(self, function, length_unit=None, field_unit=None):
        super().__init__()
        if not hasattr(function, "py_func") or not hasattr(function, "compile"):
            raise TypeError(f"CustomField.function must be compiled with @numba.njit, got {function!r}")
        self.length_unit = _unit(length_unit, "length", "CustomField.length_unit")
        self.field_unit = _unit(field_unit, "magnetic_field", "CustomField.field_unit")
        try:
            result = function(1.0, 0.5, 0.25)
            ok = len(result) == 3 and all(isinstance(float(c), float) for c in result)
        except Exception as exc:  # noqa: BLE001 - reported with the cause
            raise TypeError(f"CustomField.function must take (x, y, z) floats and return (Bx, By, Bz); calling it "
                            f"with (1.0, 0.5, 0.25) failed: {exc}") from exc
        if not ok:
            raise TypeError(f"CustomField.function must return a tuple (Bx, By, Bz) of floats, got {result!r}")
        self.function = function

    def _customs(self, units):
        ls = 1.0 if self.length_unit is None else float((1 * units.unit("length")).to_value(self.length_unit))
        fs = 1.0 if self.field_unit is None else float((1 * self.field_unit).to_value(units.unit("magnetic_field")))
        return [(self.function, ls, fs)]

    def _needs_code_units(self):
        return self.length_unit is None or self.field_unit is None

    def __repr__(self):
        return (f"CustomField({getattr(self.function, '__name__', self.function)!r}, "
                f"length_unit={self.length_unit}, field_unit={self.field_unit})")

    def to_dict(self):
        """Name and units of the function (the function itself cannot be written to a file)."""
        return {"function": getattr(self.function, "__name__", repr(self.function)),
                "length_unit": None if self.length_unit is None else self.length_unit.to_string(),
                "field_unit": None if self.field_unit is None else self.field_unit.to_string()}


def _unit(value, kind, name):
    if value is None:
        return None
    try:
        unit = u.Unit(value)
    except (TypeError, ValueError):
        raise UnitError(f"{name} must be a unit of {kind.replace('_', ' ')}, got {value!r}") from None
    require_quantity(1 * unit, kind, name)
    return unit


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
        if not isinstance(field, MagneticField):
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
        out["field"] = dict(type=type(self.field).__name__, **self.field.to_dict())
        return out

    def bind(self, sim):
        """Convert the field to the Simulation's code units (B in its magnetic-field unit)."""
        b = _Binding()
        kinds, params, customs = self.field.code(sim.units)
        b.kinds, b.params = kinds, params
        b.kernels, b.scales = _kernels(customs)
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


# --------------------------------------------------------------- charges
def charge_to_mass_for_magnetisation(magnetisation, central_mass, reference_radius, field_strength):
    """Charge-to-mass ratio that gives a dimensionless magnetisation ``omega_c / Omega_K`` at a radius.

    ``q/m = (omega_c / Omega_K) Omega_K(R0) / B`` with
    ``Omega_K(R0) = sqrt(G M / R0^3)``: a particle of this q/m at ``R0`` in a
    field of strength ``B`` gyrates ``magnetisation`` times per orbital radian.

    Parameters
    ----------
    magnetisation : float or array_like
        ``omega_c / Omega_K`` (dimensionless); its sign is the sign of the
        charge.  An array gives one ratio per entry (per particle or region).
    central_mass : Quantity [mass]
        ``M``.
    reference_radius : Quantity [length]
        ``R0``.
    field_strength : Quantity [magnetic field] or MagneticField
        ``B`` at ``R0``, or a preset field, whose ``reference_strength`` is used
        (for a toroidal field, ``|B0|``: the amplitude away from the midplane).

    Returns
    -------
    Quantity [C/kg]
        Same shape as ``magnetisation``.

    Examples
    --------
    >>> import astropy.units as u, diskjet
    >>> field = diskjet.ToroidalField(B0=1 * u.mG, reference_radius=1 * u.AU, scale_height=0.05 * u.AU)
    >>> qm = diskjet.charge_to_mass_for_magnetisation(100, 1 * u.M_sun, 1 * u.AU, field)
    >>> round(float((qm * 1 * u.mG).to_value(1 / u.yr)), 1)   # 100 x 2 pi per year
    628.3
    """
    m = np.asarray(require_quantity(magnetisation, "dimensionless", "magnetisation").to_value(
        u.dimensionless_unscaled), dtype=np.float64)
    mass = require_quantity(central_mass, "mass", "central_mass")
    r0 = require_quantity(reference_radius, "length", "reference_radius")
    if isinstance(field_strength, MagneticField):
        b = field_strength.reference_strength
    else:
        b = require_quantity(field_strength, "magnetic_field", "field_strength")
    if np.any(b.value == 0):
        raise ValueError("field_strength must be non-zero")
    omega_k = np.sqrt(const.G * mass / r0 ** 3)
    return (m * omega_k / abs(b)).to(u.C / u.kg)


def charge_to_mass_by_region(position, regions, default=0 * u.C / u.kg):
    """Per-particle charge-to-mass ratios set region by region.

    Parameters
    ----------
    position : Quantity [length], shape (N, 3)
        Particle positions (passed to callable selectors).
    regions : sequence of (selector, value)
        ``selector`` is a boolean array (N,) or a callable
        ``selector(position) -> bool array``; ``value`` a Quantity [C/kg],
        scalar or (N,).  Later regions override earlier ones where they overlap.
    default : Quantity [C/kg]
        Value outside every region (default 0: neutral).

    Returns
    -------
    Quantity [C/kg], shape (N,)

    Examples
    --------
    Charge only the disk's upper half:

    >>> import numpy as np, astropy.units as u, diskjet
    >>> pos = [[1, 0, 0.1], [1, 0, -0.1]] * u.AU
    >>> diskjet.charge_to_mass_by_region(pos, [(lambda p: p[:, 2] > 0, 1e-3 * u.C / u.kg)])
    <Quantity [0.001, 0.   ] C / kg>
    """
    position = require_quantity(position, "length", "position")
    if position.ndim != 2 or position.shape[1] != 3:
        raise ValueError(f"position must have shape (N, 3), got {position.shape}")
    n = position.shape[0]
    out = np.broadcast_to(require_quantity(default, "charge_to_mass", "default").to_value(u.C / u.kg), (n,)).copy()
    for k, entry in enumerate(regions):
        try:
            selector, value = entry
        except (TypeError, ValueError):
            raise ValueError(f"regions[{k}] must be a pair (selector, value), got {entry!r}") from None
        mask = np.asarray(selector(position) if callable(selector) else selector, dtype=bool)
        if mask.shape != (n,):
            raise ValueError(f"regions[{k}]: the selector must give a boolean array of shape ({n},), "
                             f"got shape {mask.shape}")
        v = require_quantity(value, "charge_to_mass", f"regions[{k}] value").to_value(u.C / u.kg)
        out[mask] = np.broadcast_to(v, (n,))[mask]
    return out * (u.C / u.kg)

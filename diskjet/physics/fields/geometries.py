"""Background magnetic field geometries: the presets, their sum and a field of the user's own.

Every field is written in its own frame: centred on the origin with its
symmetry axis along z.  Cylindrical radius ``R = sqrt(x^2 + y^2)``, spherical
radius ``r = |x|``, azimuthal unit vector ``phi_hat = (-y, x, 0)/R``, all
measured from the field's centre; :meth:`MagneticField.evaluate` and
:meth:`MagneticField.drift_velocity` take positions in that frame.  The push
places the field at the origin or on the central sink, whose motion it follows
with the axis kept along z (:class:`~diskjet.physics.fields.push.Lorentz`,
``centre``).
Each preset converts its Quantities into one or two component rows of the
compiled field (:data:`diskjet.core.lorentz.PRESETS`, built by
:func:`diskjet.core.lorentz.preset_row` slot by slot).
"""
import astropy.units as u
import numpy as np

from ...core import lorentz as core_lorentz
from ...parameters import Parameter
from ...units import UnitError, UnitSystem, require_quantity
from .push import FieldPiece

__all__ = ["MagneticField", "UniformField", "ToroidalField", "VerticalField", "DipoleField", "SplitMonopoleField",
           "HelicalField", "HourglassField", "FieldSum", "CustomField"]

_EVALUATION_UNITS = UnitSystem(u.AU, u.solMass)


class MagneticField(FieldPiece):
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
            Preset components [code magnetic field, code length], one row each
            (:data:`diskjet.core.lorentz.PRESETS`).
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

        Used by :func:`~diskjet.physics.fields.charges.charge_to_mass_for_magnetisation`.  Defined for the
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
            Points, relative to the field's centre.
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
        kernels, scales = core_lorentz.field_kernels(customs)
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
        with this velocity, whatever its charge.  This is the field's own
        frame, its centre at rest; a field carried by a star moving at ``v_*``
        adds ``v_*`` across the field (:class:`~diskjet.physics.fields.push.Lorentz`).

        Parameters
        ----------
        position : Quantity [length], shape (3,) or (N, 3)
            Points, relative to the field's centre.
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


def _to(units, value, kind, name):
    return units.to_code(value, kind, name)


def _component(kind, **slots):
    # (kind, row) of one preset component, its row given slot by slot (diskjet.core.lorentz.PRESETS)
    return kind, core_lorentz.preset_row(kind, **slots)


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
        return [_component(core_lorentz.UNIFORM, Bx=b[0], By=b[1], Bz=b[2])]

    @property
    def reference_strength(self):
        """``|B|``, Quantity [magnetic field]."""
        return np.sqrt(np.sum(self.B ** 2))


_PROFILES = {"tanh": core_lorentz.PROFILE_TANH, "sign": core_lorentz.PROFILE_SIGN,
             "constant": core_lorentz.PROFILE_CONSTANT}


def _toroidal_row(units, owner, B0, R0, p, z0, profile, r_in):
    return _component(
        core_lorentz.TOROIDAL,
        B0=_to(units, B0, "magnetic_field", f"{owner}.B0" if owner == "ToroidalField" else f"{owner}.B_phi"),
        R0=_to(units, R0, "length", f"{owner}.reference_radius"), p=p,
        z0=_to(units, z0, "length", f"{owner}.scale_height") if z0 is not None else 1.0,
        profile=_PROFILES[profile],
        R_in=_to(units, r_in, "length", f"{owner}.inner_radius") if r_in is not None else 0.0)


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
    return _component(
        core_lorentz.VERTICAL, B0=_to(units, B0, "magnetic_field", f"{owner}.{name}"),
        R0=_to(units, R0, "length", f"{owner}.reference_radius") if R0 is not None else 1.0, p=p,
        R_in=_to(units, r_in, "length", f"{owner}.inner_radius") if r_in is not None else 0.0)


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
        return [_component(core_lorentz.DIPOLE, mu=0.5 * b0 * r0 ** 3, r_in=r_in)]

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
        return [_component(
            core_lorentz.SPLIT_MONOPOLE, B0=_to(units, self.B0, "magnetic_field", f"{o}.B0"),
            R0=_to(units, self.reference_radius, "length", f"{o}.reference_radius"),
            r_in=_to(units, self.inner_radius, "length", f"{o}.inner_radius") if self.inner_radius is not None else 0.0,
            z0=_to(units, self.scale_height, "length", f"{o}.scale_height") if self.scale_height is not None else 0.0)]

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

    The field lines can rotate about the z axis (through the field's centre:
    the origin, or the central sink, see :class:`~diskjet.physics.fields.push.Lorentz`),
    which gives the electric field of ideal MHD, ``E = -(Omega_F z_hat x r) x B``; charged particles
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
        return [_component(
            core_lorentz.HOURGLASS, B0=_to(units, self.B0, "magnetic_field", f"{o}.B0"),
            z0=_to(units, self.scale_height, "length", f"{o}.scale_height"), k=float(self.flare),
            smooth=float(self.profile == "smooth"))]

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
        return [row for f in self.terms for row in f._components(units)]  # private: same protocol

    def _rotations(self, units):
        return [row for f in self.terms for row in f._rotations(units)]  # private: same protocol

    def _customs(self, units):
        return [c for f in self.terms for c in f._customs(units)]  # private: same protocol

    def _needs_code_units(self):
        return any(f._needs_code_units() for f in self.terms)  # private: same protocol

    def __repr__(self):
        return " + ".join(repr(f) for f in self.terms)

    def to_dict(self):
        """The terms' parameters, as ``{"terms": [{"type": ..., ...}, ...]}``."""
        return {"terms": [f.typed_dict() for f in self.terms]}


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

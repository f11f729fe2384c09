"""Unit boundary between physical astropy Quantities and dimensionless code units.

Physical inputs arrive as :class:`astropy.units.Quantity` objects (or strings
such as ``"1 AU"``).  The numerical core works on plain float64 numbers and
arrays expressed in *code units*, where by default the gravitational constant
is G = 1.  A :class:`UnitSystem` defines one code unit of length, mass, time
and magnetic field; every other code unit is composed from those four.

Every physical input is converted exactly once, through
:meth:`UnitSystem.to_code`, which checks its physical type and raises
:class:`UnitError` with a message that names the offending parameter.

Examples
--------
>>> import astropy.units as u
>>> units = UnitSystem(length=u.AU, mass=u.solMass)
>>> units.G
1.0
>>> round(units.to_code(29.78 * u.km / u.s, "velocity", "v_kepler"), 3)
1.0
"""

from __future__ import annotations

import math
import numbers
from typing import NamedTuple

import numpy as np
import astropy.constants as const
import astropy.units as u

__all__ = [
    "UnitError",
    "UnitSystem",
    "KINDS",
    "parse_quantity",
    "require_quantity",
    "gyro_frequency",
]


class UnitError(ValueError):
    """A physical input has missing, unparsable or wrong units, or bad values.

    The message always names the parameter concerned.
    """


class _Kind(NamedTuple):
    """One physical kind known to the unit system.

    Attributes
    ----------
    exponents : tuple of int
        Powers of the (length, mass, time, magnetic field) code units that
        make up the code unit of this kind.
    label : str
        Human phrase used in error messages ("specific energy").
    example : str
        Example input shown when a plain number is given ("3 * u.AU").
    reference : astropy.units.UnitBase
        SI unit of the kind, used for the physical-type check.
    """

    exponents: tuple[int, int, int, int]
    label: str
    example: str
    reference: u.UnitBase


#: Table of physical kinds: name -> (exponents of (length, mass, time,
#: magnetic field), human label, example input, SI reference unit).
KINDS: dict[str, _Kind] = {
    "length": _Kind((1, 0, 0, 0), "length", "3 * u.AU", u.m),
    "mass": _Kind((0, 1, 0, 0), "mass", "1 * u.solMass", u.kg),
    "time": _Kind((0, 0, 1, 0), "time", "10 * u.yr", u.s),
    "velocity": _Kind((1, 0, -1, 0), "velocity", "30 * u.km / u.s", u.m / u.s),
    "acceleration": _Kind(
        (1, 0, -2, 0), "acceleration", "1e-3 * u.m / u.s**2", u.m / u.s**2
    ),
    "specific_energy": _Kind(
        (2, 0, -2, 0), "specific energy", "1e12 * u.erg / u.g", u.J / u.kg
    ),
    "energy": _Kind((2, 1, -2, 0), "energy", "1e44 * u.erg", u.J),
    "power": _Kind((2, 1, -3, 0), "power", "1e33 * u.erg / u.s", u.W),
    "density": _Kind(
        (-3, 1, 0, 0), "density", "1e-10 * u.g / u.cm**3", u.kg / u.m**3
    ),
    "surface_density": _Kind(
        (-2, 1, 0, 0), "surface density", "100 * u.g / u.cm**2", u.kg / u.m**2
    ),
    "pressure": _Kind((-1, 1, -2, 0), "pressure", "1 * u.dyn / u.cm**2", u.Pa),
    "momentum": _Kind(
        (1, 1, -1, 0), "momentum", "1e30 * u.g * u.cm / u.s", u.kg * u.m / u.s
    ),
    "angular_momentum": _Kind(
        (2, 1, -1, 0),
        "angular momentum",
        "1e50 * u.g * u.cm**2 / u.s",
        u.kg * u.m**2 / u.s,
    ),
    "specific_angular_momentum": _Kind(
        (2, 0, -1, 0),
        "specific angular momentum",
        "1e20 * u.cm**2 / u.s",
        u.m**2 / u.s,
    ),
    "mass_rate": _Kind(
        (0, 1, -1, 0), "mass rate", "1e-8 * u.solMass / u.yr", u.kg / u.s
    ),
    "frequency": _Kind((0, 0, -1, 0), "frequency", "1 / u.yr", 1 / u.s),
    "magnetic_field": _Kind((0, 0, 0, 1), "magnetic field", "1 * u.G", u.T),
    "charge_to_mass": _Kind(
        (0, 0, -1, -1), "charge-to-mass ratio", "9.58e7 * u.C / u.kg", u.C / u.kg
    ),
    "dimensionless": _Kind(
        (0, 0, 0, 0),
        "dimensionless number",
        "0.1 * u.dimensionless_unscaled",
        u.dimensionless_unscaled,
    ),
}

# Equivalencies allowed when checking / converting a kind (rad/s for frequency).
_EQUIVALENCIES: dict[str, list] = {"frequency": u.dimensionless_angles()}

# The four base quantities of a UnitSystem and the kinds that check them.
_BASES = ("length", "mass", "time", "magnetic_field")


def _article(label: str) -> str:
    """Return ``"a label"`` or ``"an label"``."""
    return ("an " if label[0] in "aeiou" else "a ") + label


def _kind_info(kind: str) -> _Kind:
    """Look up ``kind`` in :data:`KINDS`, raising ValueError listing valid kinds."""
    try:
        return KINDS[kind]
    except (KeyError, TypeError):
        raise ValueError(
            f"unknown physical kind {kind!r}; valid kinds are: "
            + ", ".join(KINDS)
        ) from None


def _is_plain_number(value) -> bool:
    return isinstance(value, (numbers.Number, np.number, np.bool_))


def _describe_plain(value) -> str:
    """Describe a non-Quantity input for an error message."""
    if value is None:
        return "None"
    if _is_plain_number(value):
        return f"the plain number {value!r}"
    if isinstance(value, np.ndarray):
        return f"a plain array of shape {value.shape}"
    return f"{type(value).__name__} {value!r}"


def _unscale(q: u.Quantity) -> u.Quantity:
    """Move any scale factor of ``q``'s unit into its value ("1 10 pc" -> "10 pc")."""
    unit = q.unit
    scale = getattr(unit, "scale", 1.0)
    if scale == 1.0:
        return q
    return u.Quantity(q.value * scale, u.CompositeUnit(1.0, unit.bases, unit.powers))


def _format_quantity(q: u.Quantity, exact: bool = False) -> str:
    """Format a scalar Quantity as ``"value unit"`` (parsable by ``Quantity``)."""
    value = float(q.value)
    text = repr(value) if exact else f"{value:g}"
    unit = q.unit.to_string()
    return f"{text} {unit}" if unit else text


def parse_quantity(text, name: str) -> u.Quantity:
    """Parse a string such as ``"1 AU"`` or ``"1e-3 g/cm3"`` into a Quantity.

    Parameters
    ----------
    text : str or astropy.units.Quantity
        Number followed by an astropy unit string (any unit); a bare number
        such as ``"3"`` gives a dimensionless Quantity.  A Quantity is
        returned unchanged.
    name : str
        Parameter name used in error messages.

    Returns
    -------
    astropy.units.Quantity
        The parsed Quantity, in the units written in ``text``.

    Raises
    ------
    UnitError
        If ``text`` cannot be parsed, or is neither a string nor a Quantity.
    """
    if isinstance(text, u.Quantity):
        return text
    if not isinstance(text, str):
        raise UnitError(
            f"{name} must be a string such as '1 AU' or a Quantity, "
            f"got {_describe_plain(text)}"
        )
    try:
        return u.Quantity(text)
    except (TypeError, ValueError) as exc:
        raise UnitError(
            f"{name}: cannot parse {text!r} as a quantity "
            f"(expected a number and a unit, for example '1 AU'): "
            f"{str(exc).split('.  ')[0]}"
        ) from None


def _check_quantity(value, kind: str, name: str, finite: bool = True) -> u.Quantity:
    """Return ``value`` as a Quantity of physical kind ``kind`` or raise UnitError."""
    info = _kind_info(kind)
    if isinstance(value, str):
        value = parse_quantity(value, name)
    elif isinstance(value, (list, tuple)) and any(
        isinstance(v, u.Quantity) for v in value
    ):
        try:
            value = u.Quantity(value)
        except (TypeError, ValueError) as exc:
            raise UnitError(f"{name}: cannot combine {value!r} into one Quantity: {exc}") from None

    if not isinstance(value, u.Quantity):
        if kind == "dimensionless" and value is not None:
            try:
                value = u.Quantity(value, u.dimensionless_unscaled, dtype=None)
            except (TypeError, ValueError):
                raise UnitError(
                    f"{name} must be {_article(info.label)}, got "
                    f"{_describe_plain(value)}"
                ) from None
        else:
            raise UnitError(
                f"{name} must be a Quantity with units of {info.label} "
                f"(for example {info.example}), got {_describe_plain(value)}"
            )

    if not value.unit.is_equivalent(info.reference, _EQUIVALENCIES.get(kind, [])):
        raise UnitError(f"{name} must be {_article(info.label)}, got {_show(value)}")
    if np.iscomplexobj(value.value):
        raise UnitError(f"{name} must be real, got {_show(value)}")
    if finite:
        try:
            ok = bool(np.all(np.isfinite(value.value)))
        except TypeError:
            raise UnitError(f"{name} must be numeric, got {value!r}") from None
        if not ok:
            bad = int(np.size(value.value) - np.count_nonzero(np.isfinite(value.value)))
            raise UnitError(f"{name} has non-finite values ({bad} of {np.size(value.value)}): {_show(value)}")
    return value


def _show(value):
    # a short description of a Quantity for messages: large arrays by shape and unit
    if np.size(value.value) > 6:
        return f"an array of shape {np.shape(value.value)} in {value.unit}"
    return str(value)


def require_quantity(value, physical_type: str, name: str, *, finite: bool = True) -> u.Quantity:
    """Check that ``value`` is a Quantity of the given physical kind.

    Used by physics objects that store physical Quantities rather than code
    numbers.  The Quantity is returned in the units it was given in.

    Parameters
    ----------
    value : astropy.units.Quantity or str
        The input; strings such as ``"1 AU"`` are parsed with
        :func:`parse_quantity`.  For ``physical_type="dimensionless"`` plain
        numbers are accepted too.
    physical_type : str
        One of the kinds of :data:`KINDS` (``"length"``, ``"velocity"``, ...).
    name : str
        Parameter name used in error messages.
    finite : bool, optional
        If True (default), non-finite values (nan, inf) are refused.

    Returns
    -------
    astropy.units.Quantity
        ``value`` as a Quantity, units unchanged.

    Raises
    ------
    UnitError
        If ``value`` is not a Quantity, has the wrong physical type, or has
        non-finite values.
    ValueError
        If ``physical_type`` is not a known kind.
    """
    return _check_quantity(value, physical_type, name, finite=finite)


def gyro_frequency(charge_to_mass, magnetic_field) -> u.Quantity:
    """Signed gyro-frequency ``(q/m) * B`` of a charged particle.

    Parameters
    ----------
    charge_to_mass : astropy.units.Quantity
        Charge-to-mass ratio q/m [C/kg or compatible]; negative for electrons.
    magnetic_field : astropy.units.Quantity
        Magnetic field strength B [G, T or compatible].

    Returns
    -------
    astropy.units.Quantity
        Angular gyro-frequency in 1/s (radians per second); its sign is the
        sign of the charge.  A proton in 1 G gives about 9.58e3 1/s.
    """
    qm = require_quantity(charge_to_mass, "charge_to_mass", "charge_to_mass")
    b = require_quantity(magnetic_field, "magnetic_field", "magnetic_field")
    return (qm * b).to(1 / u.s)


def _base_quantity(value, kind: str, param: str) -> u.Quantity:
    """Validate one base size of a UnitSystem (a Unit, Quantity or string)."""
    info = KINDS[kind]
    original = value
    if isinstance(value, str):
        try:
            value = u.Quantity(value)
        except (TypeError, ValueError):
            try:
                value = u.Unit(value)
            except ValueError:
                raise UnitError(
                    f"UnitSystem {param}: cannot parse {original!r} as a unit or quantity"
                ) from None
    if isinstance(value, u.UnitBase):
        value = u.Quantity(1.0, value)
    if not isinstance(value, u.Quantity):
        raise UnitError(
            f"UnitSystem {param} must be a Unit or Quantity of {info.label} "
            f"(for example {info.example}), got {_describe_plain(value)}"
        )
    if not value.unit.is_equivalent(info.reference):
        raise UnitError(f"UnitSystem {param} must be {_article(info.label)}, got {original}")
    if not value.isscalar:
        raise UnitError(f"UnitSystem {param} must be a scalar, got {original}")
    v = float(value.value)
    if not (math.isfinite(v) and v > 0):
        raise UnitError(f"UnitSystem {param} must be finite and > 0, got {original}")
    return _unscale(u.Quantity(v, value.unit))


class UnitSystem:
    """A system of code units defined by four base sizes.

    Parameters
    ----------
    length : astropy.units.Unit, Quantity or str
        Size of one code length unit, e.g. ``u.AU`` or ``10 * u.pc``.
    mass : astropy.units.Unit, Quantity or str
        Size of one code mass unit, e.g. ``u.solMass``.
    time : astropy.units.Unit, Quantity, str or None, optional
        Size of one code time unit.  If None (default) it follows from G = 1:
        ``time = sqrt(length**3 / (G * mass))``.  If given, the gravitational
        constant in code units is generally not 1 (see :attr:`G`).
    magnetic_field : astropy.units.Unit, Quantity or str, optional
        Size of one code magnetic-field unit; default 1 gauss.

    Attributes
    ----------
    length : astropy.units.Quantity
        One code unit of length.
    mass : astropy.units.Quantity
        One code unit of mass.
    time : astropy.units.Quantity
        One code unit of time (in yr when derived from G = 1 and at least
        0.01 yr, otherwise in s, or in the units given).
    magnetic_field : astropy.units.Quantity
        One code unit of magnetic field.
    G : float
        Gravitational constant in code units (dimensionless); exactly 1.0
        when ``time`` is None.
    time_from_G : bool
        True if the time unit was derived from G = 1.

    Raises
    ------
    UnitError
        If a base size has the wrong physical type, or is not finite and > 0.

    Examples
    --------
    >>> import astropy.units as u
    >>> UnitSystem(u.AU, u.solMass)
    UnitSystem(length=1 AU, mass=1 solMass, time=0.159158 yr (G = 1))
    >>> round(UnitSystem(u.cm, u.g, u.s).G, 11)
    6.674e-08
    """

    def __init__(self, length, mass, time=None, magnetic_field=u.G):
        self.length = _base_quantity(length, "length", "length")
        self.mass = _base_quantity(mass, "mass", "mass")
        self.magnetic_field = _base_quantity(
            magnetic_field, "magnetic_field", "magnetic_field"
        )
        if time is None:
            t = np.sqrt(self.length**3 / (const.G * self.mass)).to(u.s)
            if t >= 0.01 * u.yr:
                t = t.to(u.yr)
            self.time = u.Quantity(float(t.value), t.unit)
            self.G = 1.0
            self.time_from_G = True
        else:
            self.time = _base_quantity(time, "time", "time")
            self.G = float(
                (const.G * self.time**2 * self.mass / self.length**3).to_value(
                    u.dimensionless_unscaled
                )
            )
            self.time_from_G = False
        self._units: dict[str, u.UnitBase] = {}

    # ------------------------------------------------------------------ units
    def unit(self, kind: str) -> u.UnitBase:
        """Code unit of a physical kind, as a scaled composite astropy Unit.

        Parameters
        ----------
        kind : str
            One of ``"length"``, ``"mass"``, ``"time"``, ``"velocity"``,
            ``"acceleration"``, ``"specific_energy"``, ``"energy"``,
            ``"power"``, ``"density"``, ``"surface_density"``,
            ``"pressure"``, ``"momentum"``, ``"angular_momentum"``,
            ``"specific_angular_momentum"``, ``"mass_rate"``,
            ``"frequency"``, ``"magnetic_field"``, ``"charge_to_mass"``,
            ``"dimensionless"``.

        Returns
        -------
        astropy.units.UnitBase
            The code unit, e.g. ``6.28307 AU / yr`` for velocity in an
            AU / solar-mass system.  The charge-to-mass unit is
            ``1 / (time unit * magnetic-field unit)`` expressed in C/kg, so
            that ``(q/m) * B`` in code units is a code frequency.

        Raises
        ------
        ValueError
            If ``kind`` is unknown (the message lists the valid kinds).
        """
        info = _kind_info(kind)
        cached = self._units.get(kind)
        if cached is not None:
            return cached
        if kind == "dimensionless":
            unit = u.dimensionless_unscaled
        else:
            unit = u.dimensionless_unscaled
            for base, power in zip(_BASES, info.exponents):
                if power:
                    q = getattr(self, base)
                    unit = unit * u.CompositeUnit(float(q.value), [q.unit], [1]) ** power
            if kind == "charge_to_mass":
                unit = u.CompositeUnit(unit.to(info.reference), [u.C, u.kg], [1, -1])
        self._units[kind] = unit
        return unit

    def to_code(self, value, kind: str, name: str):
        """Convert a physical input to code units, checking its physical type.

        Parameters
        ----------
        value : astropy.units.Quantity or str
            Physical value (scalar or array) in any unit of the right kind;
            strings such as ``"1 AU"`` are parsed.  ``frequency`` accepts
            angular units (rad/s); for ``kind="dimensionless"`` plain numbers
            and arrays are accepted.
        kind : str
            Physical kind (see :meth:`unit`).
        name : str
            Parameter name used in error messages.

        Returns
        -------
        float or numpy.ndarray
            Python float for a scalar, float64 array otherwise, in code units
            of ``kind``.

        Raises
        ------
        UnitError
            If ``value`` is not a Quantity (except for dimensionless), has the
            wrong physical type, or has non-finite values.
        ValueError
            If ``kind`` is unknown.
        """
        q = _check_quantity(value, kind, name)
        converted = q.to_value(self.unit(kind), _EQUIVALENCIES.get(kind, []))
        arr = np.asarray(converted, dtype=np.float64)
        if arr.ndim == 0:
            return float(arr)
        return arr

    def to_physical(self, value, kind: str, unit=None) -> u.Quantity:
        """Attach code units of ``kind`` to a code number or array.

        Parameters
        ----------
        value : float or array_like
            Value(s) in code units.
        kind : str
            Physical kind (see :meth:`unit`).
        unit : astropy.units.Unit or str, optional
            If given, the result is converted to this unit (which must be of
            the same kind; angular units are accepted for frequency).

        Returns
        -------
        astropy.units.Quantity
            In the code unit of ``kind`` (a scaled composite unit), or in
            ``unit`` if given.

        Raises
        ------
        UnitError
            If ``value`` is already a Quantity, or ``unit`` is not of ``kind``.
        ValueError
            If ``kind`` is unknown.
        """
        code_unit = self.unit(kind)
        if isinstance(value, u.Quantity):
            raise UnitError(
                f"to_physical expects code-unit numbers for {kind}, got the Quantity {value}"
            )
        q = u.Quantity(np.asarray(value, dtype=np.float64), code_unit)
        if unit is None:
            return q
        info = KINDS[kind]
        equiv = _EQUIVALENCIES.get(kind, [])
        try:
            target = u.Unit(unit)
        except (TypeError, ValueError):
            raise UnitError(f"to_physical unit {unit!r} is not a valid unit") from None
        if not target.is_equivalent(info.reference, equiv):
            raise UnitError(
                f"to_physical unit must be a unit of {info.label}, got {target}"
            )
        return q.to(target, equiv)

    # ------------------------------------------------------ representation
    def __repr__(self) -> str:
        g = "G = 1" if self.time_from_G else f"G = {self.G:.6g}"
        text = (
            f"UnitSystem(length={_format_quantity(self.length)}, "
            f"mass={_format_quantity(self.mass)}, "
            f"time={_format_quantity(self.time)} ({g})"
        )
        if not u.isclose(self.magnetic_field, 1 * u.G, rtol=1e-12):
            text += f", magnetic_field={_format_quantity(self.magnetic_field)}"
        return text + ")"

    def __eq__(self, other) -> bool:
        if not isinstance(other, UnitSystem):
            return NotImplemented
        return all(
            math.isclose(
                getattr(self, b).to_value(KINDS[b].reference),
                getattr(other, b).to_value(KINDS[b].reference),
                rel_tol=1e-12,
            )
            for b in _BASES
        )

    __hash__ = None

    def to_dict(self) -> dict[str, str]:
        """Serialise the unit system to strings (exact round trip).

        Returns
        -------
        dict of str to str
            Keys ``"length"``, ``"mass"``, ``"time"``, ``"magnetic_field"``
            (values like ``"1.0 AU"``, full float precision) and
            ``"time_from_G"`` (``"true"`` or ``"false"``).
        """
        return {
            "length": _format_quantity(self.length, exact=True),
            "mass": _format_quantity(self.mass, exact=True),
            "time": _format_quantity(self.time, exact=True),
            "magnetic_field": _format_quantity(self.magnetic_field, exact=True),
            "time_from_G": "true" if self.time_from_G else "false",
        }

    @classmethod
    def from_dict(cls, d) -> "UnitSystem":
        """Rebuild a unit system from :meth:`to_dict` output.

        Parameters
        ----------
        d : mapping of str to str
            Must contain ``"length"`` and ``"mass"``; ``"time"`` is used
            unless ``"time_from_G"`` is ``"true"`` or it is absent;
            ``"magnetic_field"`` defaults to 1 G.

        Returns
        -------
        UnitSystem
        """
        try:
            length = d["length"]
            mass = d["mass"]
        except KeyError as exc:
            raise UnitError(f"UnitSystem dictionary lacks the key {exc.args[0]!r}") from None
        from_g = str(d.get("time_from_G", "false")).strip().lower() in ("true", "1", "yes")
        time = None if from_g else d.get("time")
        return cls(length, mass, time=time, magnetic_field=d.get("magnetic_field", u.G))

    def describe(self) -> str:
        """One-line human summary, e.g. for a netCDF global attribute.

        Returns
        -------
        str
            Base sizes, the value of G and the code velocity in km/s.
        """
        g = "G = 1" if self.time_from_G else f"G = {self.G:.6g}"
        v = (1 * self.unit("velocity")).to_value(u.km / u.s)
        return (
            f"code units: length = {_format_quantity(self.length)}, "
            f"mass = {_format_quantity(self.mass)}, "
            f"time = {_format_quantity(self.time)} ({g}), "
            f"magnetic field = {_format_quantity(self.magnetic_field)}; "
            f"velocity = {v:.6g} km / s"
        )

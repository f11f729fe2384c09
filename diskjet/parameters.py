"""Declared parameters: one place for validation, defaults and documentation.

A physics piece or a scene declares its parameters as :class:`Parameter`
objects (name, physical kind, default, doc).  The same declarations validate
user input (with messages that name the parameter), fill in defaults, and
generate the scene-file reference and ``diskjet scenes``.
"""
import difflib
import math
from dataclasses import dataclass, field
from types import SimpleNamespace

import astropy.units as u

from .units import UnitError, require_quantity

#: kinds that are not physical quantities
PLAIN_KINDS = ("number", "integer", "boolean", "string", "choice", "vector")


def quantity_text(quantity):
    """A Quantity as the text that parses back to it: ``"0.3 AU"``, ``"[1.0, 2.0] km / s"``.

    The number is written with :func:`repr` (the shortest text that reads back
    as the same float) and the unit with astropy's own spelling, so
    ``astropy.units.Quantity(quantity_text(q))`` has the same value and unit as ``q``.

    Parameters
    ----------
    quantity : astropy.units.Quantity
        A scalar or an array (written as a list).

    Returns
    -------
    str
    """
    # plain floats: repr() of a numpy scalar would write "np.float64(...)"
    number = quantity.value.tolist() if quantity.ndim else float(quantity.value)
    return f"{number!r} {quantity.unit.to_string()}".rstrip()


@dataclass(frozen=True)
class Parameter:
    """A declared input.

    Attributes
    ----------
    name : str
        Keyword / scene-file key.
    kind : str
        A physical kind understood by :class:`diskjet.UnitSystem` (``"length"``,
        ``"velocity"``, ``"density"`` ...), or one of ``"number"``, ``"integer"``,
        ``"boolean"``, ``"string"``, ``"choice"``.
    default : object
        Default value (a Quantity string such as ``"1 AU"`` for physical kinds);
        ``None`` means "off" or "required" as ``required`` says.
    doc : str
        One-line description, with units where they matter.
    choices : tuple
        Allowed values for ``kind="choice"``.
    minimum : float or None
        Lower bound (inclusive unless ``strict``) on the value in any unit (checked on the
        number for plain kinds, on the value's sign for physical kinds when 0).
    strict : bool
        Whether ``minimum`` is exclusive.
    required : bool
        Whether the parameter must be given.
    """

    name: str
    kind: str
    default: object = None
    doc: str = ""
    choices: tuple = ()
    minimum: float = None
    strict: bool = False
    required: bool = False
    allow_none: bool = field(default=True)

    def default_value(self):
        """The default, parsed (a Quantity for physical kinds)."""
        if self.default is None:
            return None
        return self.validate(self.default, owner="default")

    def validate(self, value, owner=""):
        """Check and normalise ``value``; errors name ``owner.name``."""
        label = f"{owner}.{self.name}" if owner else self.name
        if value is None:
            if self.required:
                raise ValueError(f"{label} is required: {self.doc}")
            return None
        if self.kind == "boolean":
            if not isinstance(value, bool):
                raise ValueError(f"{label} must be true or false, got {value!r}")
            return value
        if self.kind == "string":
            if not isinstance(value, str):
                raise ValueError(f"{label} must be a string, got {value!r}")
            return value
        if self.kind == "choice":
            if value not in self.choices:
                hint = difflib.get_close_matches(str(value), [str(c) for c in self.choices], n=1)
                extra = f" (did you mean {hint[0]!r}?)" if hint else ""
                raise ValueError(f"{label} must be one of {list(self.choices)}, got {value!r}{extra}")
            return value
        if self.kind == "integer":
            if isinstance(value, bool) or not isinstance(value, int):
                if isinstance(value, float) and value.is_integer():
                    value = int(value)
                else:
                    raise ValueError(f"{label} must be an integer, got {value!r}")
            self._check_minimum(value, label)
            return value
        if self.kind == "number":
            if isinstance(value, u.Quantity):
                if value.unit.physical_type != "dimensionless":
                    raise UnitError(f"{label} must be a dimensionless number, got {value}")
                value = float(value.to_value(u.dimensionless_unscaled))
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f"{label} must be a number, got {value!r}")
            value = float(value)
            if not math.isfinite(value):
                raise ValueError(f"{label} must be a finite number, got {value!r}")
            self._check_minimum(value, label)
            return value
        if self.kind == "vector":
            return value
        quantity = require_quantity(value, self.kind, label)
        if self.minimum is not None and quantity.isscalar:
            if (quantity.value < self.minimum) or (self.strict and quantity.value == self.minimum):
                word = "greater than" if self.strict else "at least"
                raise ValueError(f"{label} must be {word} {self.minimum} {quantity.unit}, got {quantity}")
        return quantity

    def _check_minimum(self, value, label):
        if self.minimum is None:
            return
        if value < self.minimum or (self.strict and value == self.minimum):
            word = "greater than" if self.strict else "at least"
            raise ValueError(f"{label} must be {word} {self.minimum}, got {value!r}")

    def describe(self):
        """A one-line reference entry: name, kind, default and doc."""
        default = "required" if self.required else repr(self.default)
        kind = f"one of {list(self.choices)}" if self.kind == "choice" else self.kind
        return f"{self.name} ({kind}, default {default}): {self.doc}"


def resolve(parameters, given, owner):
    """Validate a mapping of user values against declared parameters.

    Unknown keys raise ``ValueError`` that names the key and suggests the
    closest declared name.  Returns a dict with every declared name (defaults
    filled in).
    """
    by_name = {p.name: p for p in parameters}
    for key in given:
        if key not in by_name:
            hint = difflib.get_close_matches(key, list(by_name), n=1)
            extra = f"; did you mean {hint[0]!r}?" if hint else ""
            raise ValueError(f"{owner} has no parameter {key!r}{extra} (valid: {', '.join(by_name)})")
    values = {}
    for p in parameters:
        values[p.name] = p.validate(given[p.name], owner) if p.name in given else p.default_value()
        if values[p.name] is None and p.required:
            raise ValueError(f"{owner}.{p.name} is required: {p.doc}")
    return values


def to_code_values(parameters, values, units):
    """Every declared value in code units, converted in one call with the declared kinds and names.

    Parameters
    ----------
    parameters : sequence of Parameter
        The declarations (a scene's ``PARAMETERS``).
    values : mapping
        Validated values by name (from :func:`resolve`): Quantities for the
        physical kinds, plain values for the others.
    units : diskjet.UnitSystem
        The code units.

    Returns
    -------
    types.SimpleNamespace
        One attribute per declared parameter: a float (or float64 array) in
        code units for a physical kind, the value as given for the plain kinds
        (:data:`PLAIN_KINDS`) and for None.

    Raises
    ------
    diskjet.UnitError
        If a physical value has the wrong dimension (naming the parameter).

    Examples
    --------
    >>> import astropy.units as u
    >>> from diskjet import UnitSystem
    >>> declared = (Parameter("radius", "length", "1 AU"), Parameter("n", "integer", 3))
    >>> code = to_code_values(declared, {"radius": 2 * u.AU, "n": 3}, UnitSystem(u.AU, u.solMass))
    >>> code.radius, code.n
    (2.0, 3)
    """
    code = {}
    for p in parameters:
        value = values[p.name]
        plain = p.kind in PLAIN_KINDS or value is None
        code[p.name] = value if plain else units.to_code(value, p.kind, p.name)
    return SimpleNamespace(**code)


class Piece:
    """Base of the physics pieces: declared parameters become validated attributes.

    Subclasses list ``parameters``; ``__init__`` accepts them as keywords,
    checks each (physical type, bounds, choices) and stores the result as an
    attribute of the same name.
    """

    parameters = ()

    def __init__(self, **given):
        values = resolve(self.parameters, given, type(self).__name__)
        for name, value in values.items():
            setattr(self, name, value)

    def __repr__(self):
        args = ", ".join(f"{p.name}={getattr(self, p.name)!r}" for p in self.parameters)
        return f"{type(self).__name__}({args})"

    def to_dict(self):
        """Parameters as plain values (Quantities written as strings), for files."""
        out = {}
        for p in self.parameters:
            value = getattr(self, p.name)
            if isinstance(value, u.Quantity):
                value = quantity_text(value)
            out[p.name] = value
        return out

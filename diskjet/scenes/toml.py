"""Writing scene and sweep values as TOML text (reading is :mod:`tomllib`'s).

One writer for every file diskjet writes in TOML: the resolved ``scene.toml``
of a run, the scene text of a checkpoint and the ``key=value`` overrides of a
sweep's runs.  Whatever it writes, :func:`tomllib.loads` reads back as the same
value (the same float to the last bit, the same string).
"""
import re

import astropy.units as u
import numpy as np

from ..parameters import quantity_text

_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")
_ESCAPES = {'"': '\\"', "\\": "\\\\", "\b": "\\b", "\t": "\\t", "\n": "\\n", "\f": "\\f", "\r": "\\r"}


def toml_string(text):
    """``text`` as a TOML basic string (in double quotes).

    Quotes, backslashes and control characters are escaped, every other
    character is written as it is: JSON would write a character beyond the
    Basic Multilingual Plane as a surrogate pair, which TOML refuses.

    Parameters
    ----------
    text : str

    Returns
    -------
    str
    """
    out = []
    for ch in text:
        if ch in _ESCAPES:
            out.append(_ESCAPES[ch])
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def toml_value(value):
    """``value`` as TOML text, to follow ``key = `` in a file or ``key=`` in an override.

    Parameters
    ----------
    value : bool, int, float, str, list, tuple or astropy.units.Quantity
        NumPy scalars count as the Python ones; a scalar Quantity is written as
        its quantity string (``"0.3 AU"``), as scene files hold quantities.

    Returns
    -------
    str
        Text that :mod:`tomllib` reads back as the same value (floats to the last bit).

    Raises
    ------
    ValueError
        For a value TOML cannot hold (None, a dict, an object).
    """
    if isinstance(value, (bool, np.bool_)):
        return "true" if value else "false"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        # the shortest text that reads back as the same float; nan, inf and -inf are TOML too
        return repr(float(value))
    if isinstance(value, str):
        return toml_string(value)
    if isinstance(value, u.Quantity):
        return toml_string(quantity_text(value))
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    raise ValueError(f"cannot write {value!r} ({type(value).__name__}) as a TOML value: expected a boolean, a "
                     f"number, a string, a Quantity or a list of them")


def toml_key(name):
    """``name`` as a TOML key: bare when it can be (letters, digits, ``_`` and ``-``), else quoted."""
    return name if _BARE_KEY.fullmatch(name) else toml_string(name)


def document_to_toml(document, header=""):
    """A document of top-level keys and flat tables (dicts of values) as TOML text.

    Parameters
    ----------
    document : dict
        Top-level values first, then the tables, in the order given.
    header : str, optional
        Comment lines (without ``#``) written at the top.

    Returns
    -------
    str
    """
    lines = [f"# {line}".rstrip() for line in header.splitlines()]
    lines += [f"{toml_key(key)} = {toml_value(value)}" for key, value in document.items()
              if not isinstance(value, dict)]
    for key, table in document.items():
        if isinstance(table, dict):
            lines += ["", f"[{toml_key(key)}]"]
            lines += [f"{toml_key(name)} = {toml_value(value)}" for name, value in table.items()]
    return "\n".join(lines) + "\n"

"""Boundaries: periodic boxes for test problems."""
import numpy as np

from ..parameters import Parameter, Piece


class PeriodicBox(Piece):
    """A box ``[lower, upper)`` with periodic (minimum-image) axes.

    Parameters
    ----------
    lower, upper : Quantity [length], shape (3,)
        Corners of the box.
    periodic : tuple of 3 bool
        Which axes wrap; a non-periodic axis is open (the box does not limit it).

    Examples
    --------
    >>> import astropy.units as u, diskjet
    >>> box = diskjet.PeriodicBox(lower=[-1, 0, 0] * u.cm, upper=[1, 0.1, 0.1] * u.cm,
    ...                           periodic=(False, True, True))
    """

    parameters = (
        Parameter("lower", "length", required=True, doc="lower corner (3,)"),
        Parameter("upper", "length", required=True, doc="upper corner (3,)"),
        Parameter("periodic", "vector", (True, True, True), doc="periodic axes (x, y, z)"),
    )

    def __init__(self, **given):
        super().__init__(**given)
        if self.lower.shape != (3,) or self.upper.shape != (3,):
            raise ValueError(f"PeriodicBox.lower and upper must have 3 components, got shapes "
                             f"{self.lower.shape} and {self.upper.shape}")
        if np.any(self.upper <= self.lower):
            raise ValueError(f"PeriodicBox.upper must exceed lower on every axis, got lower={self.lower}, "
                             f"upper={self.upper}")
        periodic = tuple(bool(p) for p in self.periodic)
        if len(periodic) != 3:
            raise ValueError(f"PeriodicBox.periodic must have 3 entries, got {self.periodic!r}")
        self.periodic = periodic

    def code(self, units):
        """Lower corner and periods (0 for open axes) in code units."""
        lower = units.to_code(self.lower, "length", "PeriodicBox.lower")
        upper = units.to_code(self.upper, "length", "PeriodicBox.upper")
        period = np.where(self.periodic, upper - lower, 0.0)
        return np.asarray(lower, dtype=np.float64), period.astype(np.float64)

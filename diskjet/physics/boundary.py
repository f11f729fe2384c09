"""Boundaries: periodic boxes for test problems and an open escape sphere for disks."""
import numpy as np

from ..core import integrate as core_integrate
from ..parameters import Parameter, Piece
from .base import PhysicsPiece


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


class OpenBoundary(PhysicsPiece):
    """Open space with an escape sphere: particles beyond ``escape_radius`` are removed and counted.

    The mass, momentum and angular momentum they carry are kept in
    ``escaped_*`` counters, so the bookkeeping of a run stays exact.

    Parameters
    ----------
    escape_radius : Quantity [length]
        Radius of the sphere about ``centre`` beyond which particles escape.
    centre : Quantity [length], shape (3,)
        Centre of the sphere (default the origin).
    """

    profile_name = "boundary"

    parameters = (
        Parameter("escape_radius", "length", required=True, minimum=0, strict=True,
                  doc="particles beyond this distance from the centre are removed"),
        Parameter("centre", "length", "0 AU", doc="centre of the escape sphere (3,) or 0"),
    )

    def bind(self, sim):
        """Convert to code units and reset the counters."""
        self._units = sim.units
        self._radius = sim.units.to_code(self.escape_radius, "length", "OpenBoundary.escape_radius")
        centre = np.asarray(sim.units.to_code(self.centre, "length", "OpenBoundary.centre"), dtype=np.float64)
        self._centre = np.broadcast_to(centre, (3,)).copy()
        self.escaped_mass_code = 0.0
        self.escaped_count = 0
        self.escaped_momentum_code = np.zeros(3)
        self.escaped_angular_momentum_code = np.zeros(3)

    def after_drift(self, sim):
        """Remove the particles outside the escape sphere, keeping what they carried."""
        s = sim.state
        # a scan without temporaries first: it runs after every drift, and almost always finds no one
        if core_integrate.count_outside(s["position"], self._centre, self._radius) == 0:
            return
        offset = s["position"] - self._centre
        outside = np.einsum("ij,ij->i", offset, offset) > self._radius ** 2
        m = s["mass"][outside]
        v = s["velocity"][outside]
        self.escaped_mass_code += float(m.sum())
        self.escaped_count += int(outside.sum())
        self.escaped_momentum_code += (m[:, None] * v).sum(axis=0)
        self.escaped_angular_momentum_code += (m[:, None] * np.cross(s["position"][outside], v)).sum(axis=0)
        sim.remove_particles(outside)

    def checkpoint_state(self, sim):
        """Counters of escaped material."""
        return {"mass": self.escaped_mass_code, "count": self.escaped_count,
                "momentum": self.escaped_momentum_code, "angular_momentum": self.escaped_angular_momentum_code}

    def restore_state(self, sim, state):
        """Counters back from a checkpoint."""
        self.escaped_mass_code = float(state["mass"])
        self.escaped_count = int(state["count"])
        self.escaped_momentum_code = np.array(state["momentum"], dtype=np.float64)
        self.escaped_angular_momentum_code = np.array(state["angular_momentum"], dtype=np.float64)

    @property
    def escaped_mass(self):
        """Mass removed through the escape sphere so far, Quantity [mass] (after ``bind``)."""
        return self._units.to_physical(self.escaped_mass_code, "mass")

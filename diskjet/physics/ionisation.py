"""Ionisation of the gas that flows into an ionised region: neutral particles become charged there."""
import math

import numpy as np

from ..parameters import Parameter
from .base import PhysicsPiece

#: the golden-ratio Weyl sequence frac(id * PHI) chooses which particles of an id range get charged: any run of
#: consecutive ids holds the fraction asked for to within a few particles
PHI = (math.sqrt(5.0) - 1.0) / 2.0


class Ionisation(PhysicsPiece):
    """Charges neutral gas that comes within a cylindrical radius of the axis (an ionised inner disk).

    After every drift, each neutral particle with ``x^2 + y^2 < radius^2``
    that is among the chosen ``fraction`` of all ids (``frac(id * 0.618...) <
    fraction``, a deterministic choice that spreads evenly over any range of
    ids) gets ``charge_to_mass``; charged gas stays charged wherever it goes.
    Gas not chosen stays neutral, so a fraction below 1 leaves the part of an
    inflow that is not tied to the field free to cross the region.  The new
    charges change the state array ``charge_to_mass`` (a new array, so the
    Lorentz push sees them at its next use); a particle charged in the middle
    of a block step takes the rest of that step as it was chosen, and its next
    step from the gyration criterion.

    Parameters
    ----------
    radius : Quantity [length]
        Cylindrical radius of the ionised region about the z axis.
    charge_to_mass : Quantity [charge / mass]
        q/m given to the gas that is ionised.
    fraction : float
        Fraction of the particles (by id) that are charged when they enter (0 .. 1).

    Attributes
    ----------
    ionised : int
        Particles charged by this piece so far.
    """

    profile_name = "ionisation"

    parameters = (
        Parameter("radius", "length", required=True, minimum=0, strict=True,
                  doc="cylindrical radius of the ionised region about the z axis"),
        Parameter("charge_to_mass", "charge_to_mass", required=True, doc="q/m of the ionised gas"),
        Parameter("fraction", "number", 1.0, minimum=0.0, doc="fraction of the particles (by id) that are charged"),
    )

    def __init__(self, **given):
        super().__init__(**given)
        if self.fraction > 1.0:
            raise ValueError(f"Ionisation.fraction must be at most 1, got {self.fraction!r}")
        self.ionised = 0
        self.ionised_mass_code = 0.0

    def bind(self, sim):
        """Convert the radius and q/m to code units; the run must have charges (the array ``charge_to_mass``)."""
        if "charge_to_mass" not in sim.state:
            raise ValueError("Ionisation needs particles with a charge_to_mass array (give charge_to_mass= to the "
                             "Particles, 0 where neutral)")
        self._radius2 = sim.units.to_code(self.radius, "length", "Ionisation.radius") ** 2
        self._qm = float(sim.units.to_code(self.charge_to_mass, "charge_to_mass", "Ionisation.charge_to_mass"))
        self.ionised = 0
        self.ionised_mass_code = 0.0

    def after_drift(self, sim):
        """Charge the chosen neutral particles inside the radius."""
        s = sim.state
        qm = s["charge_to_mass"]
        x = s["position"]
        inside = (x[:, 0] ** 2 + x[:, 1] ** 2 < self._radius2) & (qm == 0.0)
        if not inside.any():
            return
        rows = np.flatnonzero(inside)
        rows = rows[np.modf(s["ids"][rows] * PHI)[0] < self.fraction]
        if rows.size == 0:
            return
        charged = qm.copy()
        charged[rows] = self._qm
        s["charge_to_mass"] = charged
        self.ionised += int(rows.size)
        self.ionised_mass_code += float(s["mass"][rows].sum())

    def checkpoint_state(self, sim):
        """The counters of ionised particles and mass."""
        return {"ionised": np.int64(self.ionised), "ionised_mass": np.float64(self.ionised_mass_code)}

    def restore_state(self, sim, state):
        """Counters back from a checkpoint."""
        self.ionised = int(state["ionised"])
        self.ionised_mass_code = float(state["ionised_mass"])

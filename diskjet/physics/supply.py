"""A mass supply: gas particles added at a steady rate where a source places them (an infall boundary)."""
import math

import numpy as np

from ..parameters import Parameter
from .base import PhysicsPiece

#: a particle owed to within this fraction counts as owed (the sums of rate dt / m fall short of whole numbers by
#: round-off); the count is then at most this much ahead of rate x t
OWED_ROUNDING = 1e-9


class MassSupply(PhysicsPiece):
    """Adds gas particles of one mass at a steady mass rate, placed and moving as a *source* gives them.

    Every drift of ``dt`` owes ``rate dt / particle_mass`` particles more;
    after the drift the whole particles owed are added with
    :meth:`diskjet.Simulation.add_particles`, and the fraction left is carried
    to the next drift, so the supplied mass is ``rate t`` to less than one
    particle mass at every moment (never more than 1e-9 of one ahead), with global and block steps alike (block
    steps drift every substep, and the new particles start a step of their own
    there).  The source gives the new particles from their sequence numbers
    0, 1, 2 ...: a deterministic function of them, so that a run continued
    from a checkpoint (which holds the count and the fraction owed) adds the
    same particles as the uninterrupted run.

    The new particles' smoothing length is, unless the source gives one, that
    of the nearest particle already there (the density pass iterates it).

    Parameters
    ----------
    source : callable
        ``source(sequence) -> dict`` of code-unit arrays for the ``k``
        sequence numbers (int64 (k,)): ``"position"`` (k, 3) and
        ``"velocity"`` (k, 3), and optionally other state arrays
        (``"charge_to_mass"``, ``"internal_energy"``, ``"smoothing_length"``),
        (k,) each.  An array the run does not have must be zero (e.g. no
        charges where nothing is charged).
    rate : Quantity [mass / time]
        Mass added per unit time (0: none; the piece then does nothing).
    particle_mass : Quantity [mass]
        Mass of each added particle.

    Attributes
    ----------
    added : int
        Particles added so far.

    Examples
    --------
    >>> import numpy as np, astropy.units as u
    >>> def source(sequence):  # a point source at (10, 0, 0) code lengths, at rest
    ...     k = sequence.size
    ...     return {"position": np.tile([10.0, 0.0, 0.0], (k, 1)), "velocity": np.zeros((k, 3))}
    >>> supply = MassSupply(source, rate=1e-3 * u.solMass / u.yr, particle_mass=1e-6 * u.solMass)
    """

    profile_name = "supply"

    parameters = (
        Parameter("rate", "mass_rate", required=True, minimum=0, doc="mass added per unit time (0: none)"),
        Parameter("particle_mass", "mass", required=True, minimum=0, strict=True,
                  doc="mass of each added particle"),
    )

    def __init__(self, source, **given):
        if not callable(source):
            raise TypeError(f"MassSupply.source must be a function of the sequence numbers, got {source!r}")
        super().__init__(**given)
        self.source = source
        self.added = 0
        self._owed = 0.0
        self._per_time = 0.0
        self._units = None

    def __repr__(self):
        return f"MassSupply({self.source!r}, rate={self.rate!r}, particle_mass={self.particle_mass!r})"

    def bind(self, sim):
        """Convert the rate and the particle mass to code units; start with nothing added."""
        self._units = sim.units
        self._mass = sim.units.to_code(self.particle_mass, "mass", "MassSupply.particle_mass")
        self._per_time = sim.units.to_code(self.rate, "mass_rate", "MassSupply.rate") / self._mass
        self.added = 0
        self._owed = 0.0

    def drift(self, sim, dt):
        """The particles owed grow by ``rate dt / particle_mass``."""
        self._owed += self._per_time * dt

    def after_drift(self, sim):
        """Add the whole particles owed; the fraction waits for the next drift."""
        # a particle owed to round-off (a rate of 3 per 10 steps, say) is added now, not one step late
        k = int(self._owed + OWED_ROUNDING)
        if k == 0:
            return
        self._owed -= k
        sequence = np.arange(self.added, self.added + k, dtype=np.int64)
        new = dict(self.source(sequence))
        position = np.asarray(new.pop("position"), dtype=np.float64).reshape(k, 3)
        velocity = np.asarray(new.pop("velocity"), dtype=np.float64).reshape(k, 3)
        s = sim.state
        for name in list(new):
            if name not in s:
                if np.any(np.asarray(new[name]) != 0):
                    raise ValueError(f"MassSupply: the source gives {name} for the new particles, which this run "
                                     f"does not have (it holds {', '.join(sorted(s))})")
                del new[name]
        if "smoothing_length" in s and "smoothing_length" not in new:
            new["smoothing_length"] = self._nearest_smoothing_length(sim, position)
        sim.add_particles(position, velocity, self._mass, **new)
        self.added += k

    @staticmethod
    def _nearest_smoothing_length(sim, position):
        # the guess of h: that of the nearest particle (the supply adds a few per step, so k N distances are cheap)
        s = sim.state
        if sim.n == 0:
            raise ValueError("MassSupply: the source gives no smoothing_length, and there is no particle whose h "
                             "could be the first guess")
        old = s["position"]
        h = np.empty(position.shape[0])
        for row, x in enumerate(position):
            offset = old - x
            h[row] = s["smoothing_length"][int(np.argmin(np.einsum("ij,ij->i", offset, offset)))]
        return h

    def particles_to_add(self, sim, until):
        """At most how many particles the supply adds from now until ``until`` [code time]."""
        return max(0, math.ceil(self._owed + self._per_time * max(until - sim.time_code, 0.0)) + 1)

    @property
    def supplied_mass_code(self):
        """Mass added so far [code mass]."""
        return self.added * self._mass if self._units is not None else 0.0

    @property
    def supplied_mass(self):
        """Mass added so far, Quantity [mass] (after ``bind``)."""
        return self._units.to_physical(self.supplied_mass_code, "mass")

    def checkpoint_state(self, sim):
        """The count of particles added and the fraction of one owed."""
        return {"added": np.int64(self.added), "owed": np.float64(self._owed)}

    def restore_state(self, sim, state):
        """Count and fraction back from a checkpoint."""
        self.added = int(state["added"])
        self._owed = float(state["owed"])

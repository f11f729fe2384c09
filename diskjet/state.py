"""The particle state of a Simulation: named arrays in code units, and a registry of what each holds.

``sim.state`` is a :class:`State`, a dict of NumPy arrays (float64 unless the
registry says otherwise), one row per particle, in code units.  Every array
that the Simulation, an integrator or a physics piece keeps per particle is
declared once, as an :class:`ArraySpec` in :data:`REGISTRY` or by the piece
that owns it (``PhysicsPiece.arrays``): its name, what it holds, its physical
kind (a kind of :class:`diskjet.UnitSystem`, or ``"dimensionless"``,
``"count"``, ``"flag"``, ``"ticks"``) and the owner.  Arrays exist only while
a scene needs them: a run without viscosity has no ``alpha``, a neutral gas no
``charge_to_mass``.  Every array is reordered (Morton sort), compacted (accretion,
escape), extended (:meth:`diskjet.Simulation.add_particles`) and checkpointed
with the particles.

The registry is documented in ``docs/architecture.md``; ``State.describe``
lists the arrays of a live simulation.
"""
from dataclasses import dataclass

import numpy as np

from .core import integrate as core_integrate

#: :func:`drop_rows` moves each run between the removed rows with one copy when there are at most this many, and
#: row by row in a compiled loop when there are more
FEW_ROWS = 64


@dataclass(frozen=True)
class ArraySpec:
    """One per-particle array of the state.

    Attributes
    ----------
    name : str
        Key in ``sim.state``.
    holds : str
        What it holds, one line.
    kind : str
        Physical kind of its values in code units (``"length"``, ``"velocity"`` ...), or
        ``"dimensionless"``, ``"count"``, ``"flag"``, ``"ticks"`` (block-step integer time).
    owner : str
        Who allocates and writes it: ``"particles"`` (initial conditions), ``"simulation"``,
        ``"hydro"``, an integrator's name, or a piece's class name.
    columns : int
        0 for an (N,) array, 3 for (N, 3); -1 for a width the owner chooses (e.g. 3 per sink).
    dtype : type
        ``np.float64`` or ``np.int64``.
    """

    name: str
    holds: str
    kind: str
    owner: str
    columns: int = 0
    dtype: type = np.float64

    def allocate(self, n, fill=0.0):
        """A new array of this spec for ``n`` particles, filled with ``fill``."""
        shape = (n,) if self.columns == 0 else (n, self.columns)
        return np.full(shape, fill, dtype=self.dtype)


def _specs(owner, *rows):
    return {row[0]: ArraySpec(row[0], row[1], row[2], owner, *row[3:]) for row in rows}


#: every array of the state that the Simulation, the integrators and the built-in pieces keep
REGISTRY = {
    **_specs("particles",
             ("position", "position", "length", 3),
             ("velocity", "velocity", "velocity", 3),
             ("mass", "particle mass", "mass"),
             ("ids", "stable particle id (follows the particle through reorders)", "count", 0, np.int64),
             ("internal_energy", "specific internal energy u", "specific_energy"),
             ("charge_to_mass", "charge-to-mass ratio q/m", "charge_to_mass"),
             ("smoothing_length", "smoothing length h (the particles' guess, else found by the first density pass)",
              "length")),
    **_specs("simulation",
             ("acceleration", "acceleration of the last force evaluation", "acceleration", 3)),
    **_specs("hydro",
             ("density", "SPH density rho", "density"),
             ("omega", "grad-h factor Omega", "dimensionless"),
             ("div_v", "velocity divergence", "frequency"),
             ("pressure", "pressure", "pressure"),
             ("sound_speed", "sound speed", "velocity"),
             ("support_radius", "kernel support radius (support x h)", "length"),
             ("n_neighbours", "neighbours inside the support", "count", 0, np.int64),
             ("status", "smoothing-length iteration status (0: converged)", "flag", 0, np.int64),
             ("vsig_max", "largest signal speed over the neighbours", "velocity"),
             ("velocity_predicted", "velocity predicted to the force evaluation", "velocity", 3),
             ("du_dt", "rate of change of u (adiabatic runs)", "specific_power"),
             ("internal_energy_predicted", "u predicted to the force evaluation (adiabatic runs)",
              "specific_energy"),
             ("alpha", "viscosity parameter alpha_AV of the particle (switch or disk viscosity)", "dimensionless")),
    **_specs("SelfGravity",
             ("zeta_omega", "zeta/Omega of the softening's grad-h term, summed in the density pass",
              "dimensionless")),
    **_specs("CentralMass",
             ("sink_pull", "block steps: acceleration towards each sink at the last evaluation", "acceleration",
              -1)),
    **_specs("block",
             ("time_bin", "block steps: the particle's bin (step = cycle / 2**bin)", "count", 0, np.int64),
             ("tick_start", "block steps: tick at which the current step started", "ticks", 0, np.int64),
             ("tick_end", "block steps: tick at which the current step ends", "ticks", 0, np.int64),
             ("dt_desired", "block steps: step the particle's criteria ask for", "time"),
             ("tick_predicted", "block steps: tick to which h, rho, v and u were last predicted", "ticks", 0,
              np.int64)),
}


class State(dict):
    """The particle arrays of one Simulation (a dict: name -> array), with the specs of the declared ones.

    Parameters
    ----------
    arrays : dict
        Initial arrays (code units), e.g. from :meth:`diskjet.Particles.to_units`.
    """

    def __init__(self, arrays=()):
        super().__init__(arrays)
        #: name -> ArraySpec of the arrays declared so far (the registry's, and the pieces' own)
        self.specs = {name: REGISTRY[name] for name in self if name in REGISTRY}

    @property
    def n(self):
        """Number of particles (rows)."""
        return int(self["mass"].size)

    def declare(self, spec, fill=0.0):
        """Record ``spec`` (an ArraySpec, or the name of one in :data:`REGISTRY`); allocate its array if missing.

        Returns the array.
        """
        if isinstance(spec, str):
            spec = REGISTRY[spec]
        self.specs[spec.name] = spec
        if spec.name not in self:
            self[spec.name] = spec.allocate(self.n, fill)
        return self[spec.name]

    def describe(self):
        """One line per array: name, shape, kind and owner (undeclared arrays say so)."""
        lines = []
        for name, values in self.items():
            spec = self.specs.get(name) or REGISTRY.get(name)
            what = f"{spec.kind}, {spec.owner}: {spec.holds}" if spec else "undeclared"
            lines.append(f"{name} {values.shape} {values.dtype}: {what}")
        return "\n".join(lines)


class LeadingRows:
    """The first ``n`` rows of an array made for the largest ``n`` asked so far (a view).

    For work arrays that follow the number of particles: particles are
    removed far more often than added (accretion events), and a removal then
    makes no new array.  ``make(size)`` makes the array; what a caller writes
    into a view stays in the array, the rows beyond ``n`` included (an array
    kept at a fill value between uses stays at it).
    """

    def __init__(self, make):
        self._make = make
        self._values = make(0)

    def __call__(self, n):
        """The first ``n`` rows (a view of the array, made anew only for a larger ``n``)."""
        if self._values.shape[0] < n:
            self._values = self._make(n)
        return self._values[:n]


def drop_rows(values, removed):
    """Take the rows ``removed`` out of the C-contiguous ``values`` (N, ...) in place; returns the rows kept (a view).

    ``removed``: sorted int64 row indices, at least one.  The view returned
    holds the ``N - removed.size`` rows kept, in their order, bit for bit
    (any dtype and units; nothing is allocated).  At most :data:`FEW_ROWS`
    removed rows: one overlapping numpy copy per run between them, the runs
    before a split moved down and those after it up, the split where the
    fewest rows move (:func:`cheapest_split`: the view then starts at the
    split's count of removed rows); more: the compiled loop
    :func:`diskjet.core.integrate.drop_rows`, every run moved up.
    """
    n = values.shape[0]
    width = values.size // n
    flat = values.reshape(-1)
    if removed.size > FEW_ROWS and values.itemsize == 8:
        core_integrate.drop_rows(flat.view(np.int64), removed, width)
        return values[:n - removed.size]
    # a sink accretes a few particles at a time: each run between them is one overlapping copy, a memmove that
    # outruns any compiled row loop (docs/performance/phantom_disc.md, "Accretion events without a sort")
    rows = removed.tolist()
    split = cheapest_split(rows, n)
    # the runs after the split's removed rows move up over them, the lowest first ...
    write = rows[split] if split < len(rows) else n
    for row, stop in zip(rows[split:], rows[split + 1:] + [n]):
        start = row + 1
        flat[write * width:(write + stop - start) * width] = flat[start * width:stop * width]
        write += stop - start
    # ... and the runs before them down, the highest first, each by the removed rows above it up to the split
    for t in range(split - 1, -1, -1):
        start = rows[t - 1] + 1 if t else 0
        shift = split - t
        flat[(start + shift) * width:(rows[t] + shift) * width] = flat[start * width:rows[t] * width]
    return values[split:split + n - len(rows)]


def cheapest_split(rows, n):
    """How many of the removed ``rows`` (sorted list) to close by moving the rows before them down, not up.

    Moving the kept rows before the first ``split`` removed ones down and
    those after the others up moves about ``rows[split - 1] + n -
    rows[split]`` rows; the split returned moves the fewest (ties: fewer
    moved down).
    """
    best, best_moved = 0, n - rows[0]
    for split in range(1, len(rows) + 1):
        moved = rows[split - 1] + (n - rows[split] if split < len(rows) else 0)
        if moved < best_moved:
            best, best_moved = split, moved
    return best

"""Particles: a structure of float64 arrays in code units, read and written as Quantities.

A :class:`Particles` object made by a user holds its own arrays in a unit
system of its own (or the one it is given); a Simulation converts them once
into its unit system and hands back a Particles view on its live state, so
``sim.particles.position`` is always a Quantity of the current positions.
"""
import astropy.units as u
import numpy as np

from .units import UnitSystem, require_quantity

#: accessor name -> (state array name, physical kind, long name)
FIELDS = {
    "position": ("position", "length", "position"),
    "velocity": ("velocity", "velocity", "velocity"),
    "mass": ("mass", "mass", "particle mass"),
    "smoothing_length": ("smoothing_length", "length", "smoothing length h"),
    "internal_energy": ("internal_energy", "specific_energy", "specific internal energy"),
    "charge_to_mass": ("charge_to_mass", "charge_to_mass", "charge-to-mass ratio q/m"),
    "density": ("density", "density", "SPH density"),
    "pressure": ("pressure", "pressure", "pressure"),
    "sound_speed": ("sound_speed", "velocity", "sound speed"),
    "acceleration": ("acceleration", "acceleration", "acceleration"),
}


def _default_units(position, mass):
    # a unit system of the inputs' own units, with G = 1
    return UnitSystem(length=position.unit, mass=mass.unit)


def _sharing_a_hash(pos):
    """Rows (ascending) of the positions (N, 3) whose hash another position shares: all rows of equal positions.

    The hash mixes the bits of the three coordinates (``-0.0`` counted as
    ``0.0``, which compares equal to it); equal positions have equal hashes,
    so they are among the rows returned, with the rare unequal ones whose
    hashes collide.
    """
    bits = (pos + 0.0).view(np.uint64)
    key = bits[:, 0] * np.uint64(0x9E3779B97F4A7C15)
    key ^= bits[:, 1]
    key *= np.uint64(0xC2B2AE3D27D4EB4F)
    key ^= bits[:, 2]
    ordered = np.sort(key)
    repeated = ordered[1:][ordered[1:] == ordered[:-1]]
    if repeated.size == 0:
        return np.empty(0, dtype=np.int64)
    return np.flatnonzero(np.isin(key, repeated))


def _indices(mask):
    found = np.nonzero(mask)[0]
    text = ", ".join(str(i) for i in found[:10])
    return text + (f" (and {found.size - 10} more)" if found.size > 10 else "")


class Particles:
    """A set of particles with unit-aware accessors.

    Parameters
    ----------
    position : Quantity [length], shape (N, 3)
    velocity : Quantity [velocity], shape (N, 3)
    mass : Quantity [mass], shape (N,) or scalar (the same for all)
    smoothing_length : Quantity [length], shape (N,), optional
        Initial guess of h; found from the density if omitted.
    internal_energy : Quantity [energy/mass], shape (N,) or scalar, optional
        Specific internal energy (adiabatic runs).
    charge_to_mass : Quantity [C/kg], shape (N,) or scalar, optional
        Charge-to-mass ratio q/m (None: neutral particles, no array exists).
    ids : int array (N,), optional
        Stable particle ids (default 0..N-1); they follow particles when the
        code reorders them.
    units : UnitSystem, optional
        Unit system in which to store the arrays (defaults to the inputs' units with G = 1).

    Raises
    ------
    UnitError
        For a missing or wrong unit (the message names the parameter).
    ValueError
        For bad shapes, non-finite values, non-positive masses or smoothing
        lengths, or particles at the same position (the message names them).

    Examples
    --------
    >>> import numpy as np, astropy.units as u, diskjet
    >>> p = diskjet.Particles(position=np.eye(3) * u.AU, velocity=np.zeros((3, 3)) * u.km / u.s,
    ...                       mass=1e-6 * u.M_sun)
    >>> p.position.unit
    Unit("AU")
    """

    def __init__(self, position, velocity, mass, smoothing_length=None, internal_energy=None,
                 charge_to_mass=None, ids=None, units=None):
        # non-finite values are reported below with the particles they belong to
        position = require_quantity(position, "length", "position", finite=False)
        velocity = require_quantity(velocity, "velocity", "velocity", finite=False)
        mass = require_quantity(mass, "mass", "mass", finite=False)
        if position.ndim != 2 or position.shape[1] != 3:
            raise ValueError(f"position must have shape (N, 3), got {position.shape}")
        n = position.shape[0]
        if n == 0:
            raise ValueError("Particles needs at least one particle, got position of shape (0, 3)")
        if velocity.shape != (n, 3):
            raise ValueError(f"velocity must have shape ({n}, 3) like position, got {velocity.shape}")
        self.units = units if units is not None else _default_units(position, mass)
        arrays = {
            "position": np.array(position.to_value(self.units.unit("length")), dtype=np.float64),
            "velocity": np.array(velocity.to_value(self.units.unit("velocity")), dtype=np.float64),
            "mass": self._per_particle(mass, "mass", n),
        }
        if smoothing_length is not None:
            arrays["smoothing_length"] = self._per_particle(smoothing_length, "length", n, "smoothing_length")
        if internal_energy is not None:
            arrays["internal_energy"] = self._per_particle(internal_energy, "specific_energy", n,
                                                           "internal_energy")
        if charge_to_mass is not None:
            arrays["charge_to_mass"] = self._per_particle(charge_to_mass, "charge_to_mass", n, "charge_to_mass")
        if ids is None:
            ids = np.arange(n, dtype=np.int64)
        ids = np.asarray(ids)
        if ids.shape != (n,) or not np.issubdtype(ids.dtype, np.integer):
            raise ValueError(f"ids must be an integer array of shape ({n},), got {ids.dtype} {ids.shape}")
        values, counts = np.unique(ids, return_counts=True)
        if values.size != n:
            repeated = ", ".join(str(v) for v in values[counts > 1][:10])
            raise ValueError(f"ids must be unique; repeated ids: {repeated}")
        if ids.min() < 0:
            raise ValueError(f"ids must be non-negative, got {ids.min()}")
        arrays["ids"] = ids.astype(np.int64)
        self._validate(arrays)
        self._arrays = arrays

    def _per_particle(self, value, kind, n, name=None):
        name = name or kind
        quantity = require_quantity(value, kind, name, finite=False)
        with np.errstate(invalid="ignore"):
            code = np.asarray(quantity.to_value(self.units.unit(kind)), dtype=np.float64)
        if code.ndim == 0:
            code = np.full(n, float(code))
        if code.shape != (n,):
            raise ValueError(f"{name} must be a scalar or have shape ({n},), got {code.shape}")
        return np.array(code, dtype=np.float64)

    @staticmethod
    def _validate(arrays):
        for name, values in arrays.items():
            if name == "ids":
                continue
            bad = ~np.isfinite(values).reshape(values.shape[0], -1).all(axis=1)
            if bad.any():
                raise ValueError(f"{name} is not finite for particle(s) {_indices(bad)}")
        if np.any(arrays["mass"] <= 0):
            raise ValueError(f"mass must be positive; particle(s) {_indices(arrays['mass'] <= 0)} have "
                             f"{arrays['mass'][arrays['mass'] <= 0][:3]} (code units)")
        if "smoothing_length" in arrays and np.any(arrays["smoothing_length"] <= 0):
            bad = arrays["smoothing_length"] <= 0
            raise ValueError(f"smoothing_length must be positive; particle(s) {_indices(bad)} are not")
        pos = arrays["position"]
        if pos.shape[0] > 1:
            rows = _sharing_a_hash(pos)
            if rows.size:  # the exact test on them only: a lexsort of every position is slow at large N
                order = rows[np.lexsort(pos[rows].T[::-1])]
                same = np.all(pos[order[1:]] == pos[order[:-1]], axis=1)
                if same.any():
                    k = np.nonzero(same)[0][0]
                    a, b = sorted((int(order[k]), int(order[k + 1])))
                    raise ValueError(f"particles {a} and {b} (and {int(same.sum()) - 1} more pairs) share the "
                                     f"position {pos[a]} (code units); SPH needs distinct positions")

    @classmethod
    def view(cls, arrays, units):
        """A Particles object that reads (and writes) an existing dict of code-unit arrays (in ``units``)."""
        view = cls.__new__(cls)
        view._arrays = arrays  # private: an instance of this class, made here
        view.units = units
        return view

    def to_units(self, units):
        """Copy of the particle fields (:data:`FIELDS` and ``ids``) converted to another UnitSystem (dict of arrays).

        A running Simulation's :attr:`~diskjet.Simulation.particles` also holds its work arrays
        (``omega``, time bins, ...); they are not particle data and are left out, so that the
        particles of one simulation can start another.
        """
        out = {}
        for name, values in self._arrays.items():
            if name == "ids":
                out[name] = values.copy()
                continue
            if name not in FIELDS:
                continue
            kind = FIELDS[name][1]
            quantity = self.units.to_physical(values, kind)
            out[name] = np.array(units.to_code(quantity, kind, name), dtype=np.float64)
        return out

    def __len__(self):
        return self._arrays["mass"].shape[0]

    @property
    def n(self):
        """Number of particles."""
        return len(self)

    @property
    def ids(self):
        """Stable particle ids (int64 array)."""
        return self._arrays["ids"]

    def _get(self, name):
        if name not in self._arrays:
            return None
        kind = FIELDS[name][1]
        return self.units.to_physical(self._arrays[name], kind)

    def _set(self, name, value):
        kind = FIELDS[name][1]
        code = np.asarray(self.units.to_code(require_quantity(value, kind, name), kind, name))
        target = self._arrays[name]
        target[...] = code

    position = property(lambda self: self._get("position"), lambda self, v: self._set("position", v),
                        doc="Positions, Quantity [length] (N, 3).")
    velocity = property(lambda self: self._get("velocity"), lambda self, v: self._set("velocity", v),
                        doc="Velocities, Quantity [velocity] (N, 3).")
    mass = property(lambda self: self._get("mass"), doc="Masses, Quantity [mass] (N,).")
    smoothing_length = property(lambda self: self._get("smoothing_length"),
                                doc="Smoothing lengths h, Quantity [length] (N,); None before the first density.")
    internal_energy = property(lambda self: self._get("internal_energy"),
                               lambda self, v: self._set("internal_energy", v),
                               doc="Specific internal energy, Quantity [energy/mass] (N,), or None.")
    charge_to_mass = property(lambda self: self._get("charge_to_mass"),
                              doc="Charge-to-mass ratio q/m, Quantity [C/kg] (N,), or None for neutral gas.")
    density = property(lambda self: self._get("density"), doc="SPH density, Quantity [mass/length^3] (N,).")
    pressure = property(lambda self: self._get("pressure"), doc="Pressure, Quantity [pressure] (N,).")
    sound_speed = property(lambda self: self._get("sound_speed"), doc="Sound speed, Quantity [velocity] (N,).")
    acceleration = property(lambda self: self._get("acceleration"),
                            doc="Acceleration at the last force evaluation, Quantity [acceleration] (N, 3): what the kicks "
                                "carry, so with the Kepler drift (the default about a CentralMass) without the "
                                "central sink's point-mass pull, which the drift integrates.")

    def __repr__(self):
        return f"<Particles: {len(self)} particles, units {self.units!r}>"

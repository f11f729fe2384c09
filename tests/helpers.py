"""Small builders shared by the tests (code units are cgs-like: cm, g, s)."""
import astropy.units as u
import numpy as np

import diskjet

CGS = diskjet.UnitSystem(length=u.cm, mass=u.g, time=u.s)


def gas(position, velocity=None, mass=1.0, internal_energy=None, units=CGS):
    """Particles from plain code-unit arrays."""
    position = np.asarray(position, dtype=float)
    velocity = np.zeros_like(position) if velocity is None else np.asarray(velocity, dtype=float)
    energy = None if internal_energy is None else np.broadcast_to(internal_energy, (len(position),)) * units.unit(
        "specific_energy")
    return diskjet.Particles(position=position * units.unit("length"), velocity=velocity * units.unit("velocity"),
                             mass=np.broadcast_to(mass, (len(position),)) * units.unit("mass"),
                             internal_energy=energy, units=units)


def periodic_box(size=1.0, units=CGS):
    return diskjet.PeriodicBox(lower=[0.0, 0.0, 0.0] * units.unit("length"),
                               upper=[size, size, size] * units.unit("length"))

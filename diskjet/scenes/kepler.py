"""Test particles (or a few light bodies) on Kepler orbits around a central sink.

``n_particles`` bodies of mass ``particle_mass`` start at pericentre of
orbits with eccentricity ``eccentricity`` and semi-major axes spaced
logarithmically from ``semi_major_axis`` to ``outer_semi_major_axis``, at
azimuths spread evenly round the sink and with inclinations up to
``max_inclination``.  The sink moves under their reflex pull unless
``fixed_sink``; the system starts with its centre of mass at rest at the
origin.  With ``n_particles = 1`` this is the two-body problem, the standard
check of the leapfrog against REBOUND (``diskjet validate-gravity kepler``).
"""
import math

import numpy as np

from ..parameters import Parameter, to_code_values
from ..particles import Particles
from ..physics.gravity import CentralMass, Sink
from ..simulation import Simulation
from .registry import register

PARAMETERS = (
    Parameter("central_mass", "mass", "1 solMass", minimum=0, strict=True, doc="mass of the sink"),
    Parameter("n_particles", "integer", 1, minimum=1, doc="number of orbiting bodies"),
    Parameter("particle_mass", "mass", "1e-3 solMass", minimum=0, strict=True, doc="mass of each orbiting body"),
    Parameter("semi_major_axis", "length", "1 AU", minimum=0, strict=True, doc="semi-major axis (innermost orbit)"),
    Parameter("outer_semi_major_axis", "length", None, minimum=0, strict=True,
              doc="semi-major axis of the outermost orbit (default: all equal)"),
    Parameter("eccentricity", "number", 0.0, minimum=0.0, doc="orbital eccentricity (< 1)"),
    Parameter("max_inclination", "number", 0.0, minimum=0.0, doc="largest inclination [rad]"),
    Parameter("fixed_sink", "boolean", False, doc="hold the sink in place"),
    Parameter("softening_length", "length", None, minimum=0, doc="softening length of the sink"),
    Parameter("accretion_radius", "length", None, minimum=0, doc="accretion radius of the sink"),
)


@register("kepler", "bodies on Kepler orbits around a central sink (two-body and test-particle checks)", PARAMETERS,
          default_units={"length": "1 AU", "mass": "1 solMass"},
          output_units={"length": "AU", "velocity": "km/s", "mass": "solMass", "time": "yr",
                        "acceleration": "km/s2"},
          default_t_end="100 yr")
def build_kepler(values, units, timestepping=None):
    """Simulation of Kepler orbits from validated parameters."""
    code = to_code_values(PARAMETERS, values, units)
    e = code.eccentricity
    if e >= 1.0:
        raise ValueError(f"kepler.parameters.eccentricity must be below 1 (bound orbits), got {e}")
    n = code.n_particles
    m_sink, m = code.central_mass, code.particle_mass
    a_in = code.semi_major_axis
    a_out = code.outer_semi_major_axis if code.outer_semi_major_axis is not None else a_in
    a = a_in * (a_out / a_in) ** (np.arange(n) / max(n - 1, 1))
    phase = 2.0 * math.pi * np.arange(n) / n
    inclination = code.max_inclination * (np.arange(n) / max(n - 1, 1))
    mu = units.G * (m_sink + m)
    r_peri = a * (1.0 - e)
    v_peri = np.sqrt(mu / a * (1.0 + e) / (1.0 - e))
    radial = np.column_stack([np.cos(phase), np.sin(phase), np.zeros(n)])
    along = np.column_stack([-np.sin(phase) * np.cos(inclination), np.cos(phase) * np.cos(inclination),
                             np.sin(inclination)])
    pos = r_peri[:, None] * radial
    vel = v_peri[:, None] * along
    m_total = m_sink + n * m
    fixed = code.fixed_sink
    if fixed:
        sink_pos = np.zeros(3)
        sink_vel = np.zeros(3)
    else:
        # centre of mass at rest at the origin
        sink_pos = -m * pos.sum(axis=0) / m_sink
        sink_vel = -m * vel.sum(axis=0) / m_sink
        shift = (m_sink * sink_pos + m * pos.sum(axis=0)) / m_total
        pos = pos - shift
        sink_pos = sink_pos - shift
    L = units.unit("length")
    V = units.unit("velocity")
    particles = Particles(position=pos * L, velocity=vel * V, mass=m * units.unit("mass"), units=units)
    sink = Sink(mass=values["central_mass"], position=sink_pos * L, velocity=sink_vel * V,
                softening_length=values["softening_length"], accretion_radius=values["accretion_radius"],
                fixed=fixed)
    return Simulation(particles, units=units, central_mass=CentralMass(sinks=[sink]), timestepping=timestepping)

"""The spreading viscous ring: the disk viscosity against Lynden-Bell & Pringle's analytic solution.

A light gas ring around a central sink, with the analytic surface density
``Sigma(R, tau0)`` of :mod:`diskjet.validation.viscous_ring` at the starting
dimensionless time ``initial_tau`` and its viscous radial velocity.  The gas is
locally isothermal with ``c_s ~ R^(-3/4)``, so the Shakura-Sunyaev viscosity
``nu = alpha_ss c_s H = alpha_ss (H/R)_0^2 R0^2 Omega0`` is the same at every
radius, as the analytic solution assumes.  Vertical Gaussian structure and a
pressure-corrected rotation as in the accretion-disk scene; particles on a
shifted Halton sequence.
"""
import math

import astropy.units as u
import numpy as np

from ..parameters import Parameter, to_code_values
from ..particles import Particles
from ..physics.gravity import CentralMass
from ..physics.hydro import ArtificialViscosity, Hydro, LocallyIsothermal
from ..simulation import Simulation
from ..validation import viscous_ring as analytic
from .disk_ic import halton, inverse_normal
from .registry import register

SOUND_SPEED_INDEX = 0.75  # c_s^2 ~ Omega: constant nu

PARAMETERS = (
    Parameter("star_mass", "mass", "1 solMass", minimum=0, strict=True, doc="mass of the central sink"),
    Parameter("accretion_radius", "length", "0.1 AU", minimum=0, strict=True, doc="accretion radius of the sink"),
    Parameter("ring_mass", "mass", "1e-4 solMass", minimum=0, strict=True, doc="gas mass of the ring"),
    Parameter("ring_radius", "length", "1 AU", minimum=0, strict=True, doc="radius R0 of the ring"),
    Parameter("aspect_ratio", "number", 0.1, minimum=0.0, strict=True, doc="H/R at R0"),
    Parameter("alpha_ss", "number", 0.1, minimum=0.0, strict=True, doc="Shakura-Sunyaev viscosity alpha_SS"),
    Parameter("initial_tau", "number", 0.016, minimum=0.0, strict=True,
              doc="dimensionless starting time tau0 = 12 nu t0 / R0^2 of the analytic profile"),
    Parameter("n_particles", "integer", 4000, minimum=100, doc="number of gas particles"),
    Parameter("seed", "integer", 1, doc="seed of the particle placement"),
)


def ring_viscosity(values, units):
    """nu = alpha_ss (H/R)_0^2 R0^2 Omega0 in code units."""
    code = to_code_values(PARAMETERS, values, units)
    r0, gm = code.ring_radius, units.G * code.star_mass
    return code.alpha_ss * code.aspect_ratio ** 2 * r0 ** 2 * math.sqrt(gm / r0 ** 3)


def ring_particles(values, units):
    """Positions, velocities, masses (code units) and c_s at R0 of the ring at tau0."""
    code = to_code_values(PARAMETERS, values, units)
    r0, gm, m_ring = code.ring_radius, units.G * code.star_mass, code.ring_mass
    tau0 = code.initial_tau
    n = code.n_particles
    nu = ring_viscosity(values, units)
    # tabulated enclosed mass; the profile is negligible beyond 8 sqrt(tau0) of the ring
    width = 8.0 * math.sqrt(tau0)
    grid = np.linspace(max(1.0 - width, 1e-3), 1.0 + width, 4001) * r0
    sigma = analytic.surface_density(grid, tau0, 1.0, r0)
    dm = 2.0 * math.pi * grid * sigma
    cdf = np.concatenate([[0.0], np.cumsum(0.5 * (dm[1:] + dm[:-1]) * np.diff(grid))])
    cdf /= cdf[-1]
    points = halton(n, code.seed)
    radius = np.interp(points[:, 0], cdf, grid)
    omega0 = math.sqrt(gm / r0 ** 3)
    c0 = code.aspect_ratio * omega0 * r0
    c_s = c0 * (radius / r0) ** -SOUND_SPEED_INDEX
    omega = np.sqrt(gm / radius ** 3)
    height = c_s / omega
    z = height * inverse_normal(points[:, 1])
    phi = 2.0 * math.pi * points[:, 2]
    log_sigma = np.log(np.maximum(sigma, 1e-300))
    slope = np.interp(radius, grid, np.gradient(log_sigma, np.log(grid)))
    q = SOUND_SPEED_INDEX
    dlnp = slope - 2.0 * q - (1.5 - q) + (1.5 - q) * (z / height) ** 2
    gravity = gm * radius ** 2 / (radius ** 2 + z ** 2) ** 1.5
    v_phi = np.sqrt(np.maximum(gravity + c_s ** 2 * dlnp, 0.0))
    v_r = analytic.radial_velocity(radius, tau0, nu, r0)
    cos, sin = np.cos(phi), np.sin(phi)
    position = np.column_stack([radius * cos, radius * sin, z])
    velocity = np.column_stack([v_r * cos - v_phi * sin, v_r * sin + v_phi * cos, np.zeros(n)])
    return position, velocity, np.full(n, m_ring / n), c0


@register("viscous_ring", "a spreading viscous ring (Lynden-Bell & Pringle 1974): checks the disk viscosity",
          PARAMETERS, default_units={"length": "1 AU", "mass": "1 solMass"},
          output_units={"length": "AU", "velocity": "km/s", "mass": "solMass", "density": "g/cm3",
                        "pressure": "Ba", "specific_energy": "km2/s2", "time": "yr", "acceleration": "km/s2"},
          default_t_end="1 yr")
def build_viscous_ring(values, units, timestepping=None):
    """Simulation of the viscous ring from validated parameters."""
    pos, vel, mass, c0 = ring_particles(values, units)
    L, V, M = units.unit("length"), units.unit("velocity"), units.unit("mass")
    particles = Particles(position=pos * L, velocity=vel * V, mass=mass * M, units=units)
    hydro = Hydro(eos=LocallyIsothermal(sound_speed=c0 * V, reference_radius=values["ring_radius"],
                                        power_law_index=SOUND_SPEED_INDEX),
                  viscosity=ArtificialViscosity(switch="shakura_sunyaev", alpha_ss=values["alpha_ss"]))
    return Simulation(particles, units=units, hydro=hydro, timestepping=timestepping,
                      central_mass=CentralMass(mass=values["star_mass"], accretion_radius=values["accretion_radius"]))

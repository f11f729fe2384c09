"""A Plummer sphere of gravity-only particles in equilibrium (Aarseth, Henon & Wielen 1974).

Density ``rho(r) = 3 M / (4 pi a^3) (1 + r^2/a^2)^(-5/2)``; positions from the
inverse of the cumulative mass ``M(r) = M r^3 / (r^2 + a^2)^(3/2)`` (cut at
``truncation`` scale radii), speeds from the isotropic distribution function
``f(E) ~ (-E)^(7/2)`` by rejection sampling, and the centre of mass put at
rest at the origin.  In virial equilibrium the total energy is
``E = -3 pi G M^2 / (64 a)`` and the crossing time ``sqrt(a^3 / (G M))``.
Self-gravity uses a fixed Plummer softening ``softening``.
"""
import numpy as np

from ..parameters import Parameter, to_code_values
from ..particles import Particles
from ..physics.gravity import SelfGravity
from ..simulation import Simulation
from .registry import register

PARAMETERS = (
    Parameter("n_particles", "integer", 1000, minimum=2, doc="number of particles"),
    Parameter("total_mass", "mass", "1000 solMass", minimum=0, strict=True, doc="mass M of the cluster"),
    Parameter("scale_radius", "length", "1 pc", minimum=0, strict=True, doc="Plummer scale radius a"),
    Parameter("truncation", "number", 20.0, minimum=1.0, doc="outer cut in units of a"),
    Parameter("softening", "length", "0.01 pc", minimum=0, doc="Plummer softening length"),
    Parameter("theta", "number", 0.5, minimum=0.0, doc="opening angle of the tree"),
    Parameter("method", "choice", "direct", choices=("tree", "direct"), doc="self-gravity method"),
    Parameter("seed", "integer", 1, doc="random seed"),
)


def plummer_sphere(n, rng, truncation=20.0):
    """Positions and velocities of a Plummer sphere with ``G = M = a = 1`` (equal masses 1/n).

    Returns ``(position (n, 3), velocity (n, 3))`` with the centre of mass at
    rest at the origin (dimensionless).
    """
    cut = truncation ** 3 / (1.0 + truncation ** 2) ** 1.5  # mass fraction inside the cut
    x = rng.random(n) * cut
    r = 1.0 / np.sqrt(x ** (-2.0 / 3.0) - 1.0)
    direction = rng.normal(size=(n, 3))
    direction /= np.linalg.norm(direction, axis=1)[:, None]
    pos = r[:, None] * direction
    # speed q v_esc with q from g(q) = q^2 (1 - q^2)^(7/2), by rejection
    q = np.empty(n)
    todo = np.arange(n)
    while todo.size:
        trial = rng.random(todo.size)
        accept = rng.random(todo.size) * 0.1 < trial ** 2 * (1.0 - trial ** 2) ** 3.5
        q[todo[accept]] = trial[accept]
        todo = todo[~accept]
    speed = q * np.sqrt(2.0) * (1.0 + r ** 2) ** -0.25
    direction = rng.normal(size=(n, 3))
    direction /= np.linalg.norm(direction, axis=1)[:, None]
    vel = speed[:, None] * direction
    pos -= pos.mean(axis=0)
    vel -= vel.mean(axis=0)
    return pos, vel


@register("plummer", "gravity-only Plummer star cluster in equilibrium", PARAMETERS,
          default_units={"length": "1 pc", "mass": "1 solMass"},
          output_units={"length": "pc", "velocity": "km/s", "mass": "solMass", "time": "Myr",
                        "acceleration": "km/s2"},
          default_t_end="2 Myr")
def build_plummer(values, units, timestepping=None):
    """Simulation of a Plummer sphere from validated parameters."""
    code = to_code_values(PARAMETERS, values, units)
    n = code.n_particles
    mass, a = code.total_mass, code.scale_radius
    pos, vel = plummer_sphere(n, np.random.default_rng(code.seed), code.truncation)
    v_unit = np.sqrt(units.G * mass / a)
    particles = Particles(position=pos * a * units.unit("length"), velocity=vel * v_unit * units.unit("velocity"),
                          mass=mass / n * units.unit("mass"), units=units)
    gravity = SelfGravity(theta=values["theta"], method=values["method"], softening=values["softening"])
    return Simulation(particles, units=units, self_gravity=gravity, timestepping=timestepping)

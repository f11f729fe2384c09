"""Evrard (1988) collapse: a cold, self-gravitating gas sphere with rho ~ 1/r.

A sphere of mass ``M`` and radius ``R`` with ``rho(r) = M / (2 pi R^2 r)``,
at rest, with uniform specific internal energy ``u = thermal_factor G M / R``
(0.05 in the standard test) and gamma = 5/3.  The sphere falls in, bounces
near ``t ~ 1.1 sqrt(R^3 / (G M))`` (maximum compression, peak thermal and
lowest potential energy) and a shock moves out.  Initial potential energy
``-2/3 G M^2 / R``.

Particles sit on a close-packed lattice cut to a sphere and stretched
radially, ``r = R (r_lattice / R)^(3/2)``, which maps the uniform sphere onto
``M(r) = M (r/R)^2``.  Self-gravity is softened with each particle's
smoothing length (Price & Monaghan 2007).
"""
import numpy as np

from ..core.kernels import KERNEL_IDS
from ..parameters import Parameter, to_code_values
from ..particles import Particles
from ..physics.gravity import SelfGravity
from ..physics.hydro import Adiabatic, ArtificialViscosity, Hydro
from ..simulation import Simulation
from .lattice import close_packed_lattice
from .registry import register

PARAMETERS = (
    Parameter("total_mass", "mass", "1 solMass", minimum=0, strict=True, doc="mass M of the sphere"),
    Parameter("radius", "length", "1 pc", minimum=0, strict=True, doc="radius R of the sphere"),
    Parameter("n_particles", "integer", 10000, minimum=100, doc="approximate number of particles"),
    Parameter("thermal_factor", "number", 0.05, minimum=0.0, doc="u = thermal_factor G M / R"),
    Parameter("gamma", "number", 5.0 / 3.0, minimum=1.0, strict=True, doc="adiabatic index"),
    Parameter("alpha", "number", 1.0, minimum=0.0, doc="artificial viscosity alpha (maximum of the switch)"),
    Parameter("theta", "number", 0.5, minimum=0.0, doc="opening angle of the gravity tree"),
    Parameter("kernel", "choice", "cubic", choices=tuple(KERNEL_IDS), doc="smoothing kernel"),
)


def evrard_positions(n):
    """Positions (R = 1) of about ``n`` particles with ``M(r) ~ r^2``, from a stretched fcc lattice."""
    cells = max(2, int(round((n * 6.0 / np.pi / 4.0) ** (1.0 / 3.0))))
    pos, _ = close_packed_lattice([-1.0] * 3, [1.0] * 3, (cells, cells, cells))
    r = np.sqrt((pos ** 2).sum(axis=1))
    pos = pos[r < 1.0]
    r = r[r < 1.0]
    return pos * np.sqrt(r)[:, None]  # r -> r^(3/2)


@register("evrard", "Evrard collapse of a cold self-gravitating gas sphere (rho ~ 1/r)", PARAMETERS,
          default_units={"length": "1 pc", "mass": "1 solMass"},
          output_units={"length": "pc", "velocity": "km/s", "mass": "solMass", "density": "g/cm3",
                        "pressure": "Ba", "specific_energy": "km2/s2", "time": "Myr", "acceleration": "km/s2"},
          default_t_end="44.7 Myr")
def build_evrard(values, units, timestepping=None):
    """Simulation of the Evrard collapse from validated parameters (default t_end = 3 sqrt(R^3/(G M)))."""
    code = to_code_values(PARAMETERS, values, units)
    mass, radius = code.total_mass, code.radius
    pos = evrard_positions(code.n_particles) * radius
    n = pos.shape[0]
    u0 = code.thermal_factor * units.G * mass / radius
    particles = Particles(position=pos * units.unit("length"), velocity=np.zeros_like(pos) * units.unit("velocity"),
                          mass=mass / n * units.unit("mass"), internal_energy=u0 * units.unit("specific_energy"),
                          units=units)
    hydro = Hydro(eos=Adiabatic(gamma=values["gamma"]), viscosity=ArtificialViscosity(alpha=values["alpha"]),
                  kernel=values["kernel"])
    gravity = SelfGravity(theta=values["theta"])
    return Simulation(particles, units=units, hydro=hydro, self_gravity=gravity, timestepping=timestepping)

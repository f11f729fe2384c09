"""A uniform periodic box of gas, optionally with a sound wave.

A cubic lattice (optionally jittered) of density ``density``; isothermal or
adiabatic.  A velocity perturbation ``v_x = velocity_amplitude sin(2 pi x / L)``
launches a standing sound wave, which the energy-conservation tests use.
"""
import numpy as np

from ..parameters import Parameter, to_code_values
from ..particles import Particles
from ..physics.boundary import PeriodicBox
from ..physics.hydro import Adiabatic, ArtificialViscosity, Hydro, Isothermal
from ..simulation import Simulation
from .lattice import cubic_lattice
from .registry import register

PARAMETERS = (
    Parameter("box_size", "length", "1 pc", minimum=0, strict=True, doc="edge of the periodic box"),
    Parameter("density", "density", "1e-20 g/cm3", minimum=0, strict=True, doc="gas density"),
    Parameter("sound_speed", "velocity", "1 km/s", minimum=0, strict=True,
              doc="sound speed (isothermal c_s; adiabatic: sets u = c_s^2 / (gamma (gamma-1)))"),
    Parameter("eos", "choice", "isothermal", choices=("isothermal", "adiabatic"), doc="equation of state"),
    Parameter("gamma", "number", 5.0 / 3.0, minimum=1.0, strict=True, doc="adiabatic index (adiabatic EOS)"),
    Parameter("n_side", "integer", 16, minimum=2, doc="lattice layers along each axis"),
    Parameter("jitter", "number", 0.0, minimum=0.0, doc="random displacement of lattice points, in spacings"),
    Parameter("velocity_amplitude", "velocity", "0 km/s", doc="amplitude of the sound-wave velocity along x"),
    Parameter("viscosity", "boolean", False, doc="switch on artificial viscosity"),
    Parameter("seed", "integer", 1, doc="random seed of the jitter"),
)


@register("uniform_box", "uniform periodic box of gas (optionally a sound wave)", PARAMETERS,
          default_units={"length": "1 pc", "mass": "1 solMass"},
          output_units={"length": "pc", "velocity": "km/s", "mass": "solMass", "density": "g/cm3",
                        "pressure": "Ba", "specific_energy": "km2/s2", "time": "Myr", "acceleration": "km/s2"},
          default_t_end="10 Myr")
def build_uniform_box(values, units, timestepping=None):
    """Simulation of a uniform box from validated parameters."""
    code = to_code_values(PARAMETERS, values, units)
    size, rho = code.box_size, code.density
    pos, counts = cubic_lattice([0.0] * 3, [size] * 3, size / code.n_side)
    if code.jitter > 0:
        rng = np.random.default_rng(code.seed)
        pos = (pos + code.jitter * size / code.n_side * rng.uniform(-0.5, 0.5, pos.shape)) % size
    m = rho * size ** 3 / len(pos)
    velocity = np.zeros_like(pos)
    velocity[:, 0] = code.velocity_amplitude * np.sin(2 * np.pi * pos[:, 0] / size)
    gamma = code.gamma
    if code.eos == "isothermal":
        eos = Isothermal(sound_speed=values["sound_speed"])
        energy = None
    else:
        eos = Adiabatic(gamma=gamma)
        c = code.sound_speed
        energy = np.full(len(pos), c * c / (gamma * (gamma - 1.0))) * units.unit("specific_energy")
    L = units.unit("length")
    particles = Particles(position=pos * L, velocity=velocity * units.unit("velocity"), mass=m * units.unit("mass"),
                          internal_energy=energy, units=units)
    box = PeriodicBox(lower=[0.0] * 3 * L, upper=[size] * 3 * L)
    hydro = Hydro(eos=eos, viscosity=ArtificialViscosity() if code.viscosity else None)
    return Simulation(particles, units=units, hydro=hydro, boundary=box, timestepping=timestepping)

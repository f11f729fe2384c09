"""3D shock tube (Riemann problem), periodic in y and z.

The tube spans ``-half_length <= x < half_length`` with the interface at x = 0.
Both states sit on close-packed (fcc) lattices of (nearly) equal particle mass:
the denser side sets the cell, the lighter side's cell is larger by the cube
root of the density ratio, rounded so that whole cells fill the cross-section
(exactly equal masses when the ratio is a cube, as for Sod's 8).  Along x the box is periodic too, so a
second, mirrored interface sits at x = +-half_length; its waves stay out of
``|x| < half_length / 2`` until ``t = half_length / (2 max wave speed)`` (the
Sod defaults reach t = 0.2 with a margin).  The defaults are Sod (1978) in cgs.
"""
import astropy.units as u
import numpy as np

from ..particles import Particles
from ..physics.boundary import PeriodicBox
from ..physics.hydro import Adiabatic, ArtificialConductivity, ArtificialViscosity, Hydro
from ..parameters import Parameter, to_code_values
from ..simulation import Simulation
from .lattice import cells_for, close_packed_lattice
from .registry import register

PARAMETERS = (
    Parameter("left_density", "density", "1 g/cm3", minimum=0, strict=True, doc="density for x < 0"),
    Parameter("left_pressure", "pressure", "1 Ba", minimum=0, strict=True, doc="pressure for x < 0"),
    Parameter("left_velocity", "velocity", "0 cm/s", doc="x velocity for x < 0"),
    Parameter("right_density", "density", "0.125 g/cm3", minimum=0, strict=True, doc="density for x > 0"),
    Parameter("right_pressure", "pressure", "0.1 Ba", minimum=0, strict=True, doc="pressure for x > 0"),
    Parameter("right_velocity", "velocity", "0 cm/s", doc="x velocity for x > 0"),
    Parameter("gamma", "number", 1.4, minimum=1.0, strict=True, doc="adiabatic index"),
    Parameter("half_length", "length", "1 cm", minimum=0, strict=True, doc="the tube spans -half_length..half_length"),
    Parameter("n_x", "integer", 64, minimum=4,
              doc="particle spacings across one half of the tube on the denser side (resolution)"),
    Parameter("n_yz", "integer", 10, minimum=2, doc="fcc cells across y and z on the denser side"),
    Parameter("alpha", "number", 1.0, minimum=0.0, doc="artificial viscosity alpha (maximum of the switch)"),
    Parameter("alpha_min", "number", 0.1, minimum=0.0, doc="floor of the viscosity switch"),
    Parameter("alpha_u", "number", 1.0, minimum=0.0, doc="artificial conductivity (0 turns it off)"),
    Parameter("kernel", "choice", "cubic", choices=("cubic", "quintic", "wendland_c2", "wendland_c4"),
              doc="smoothing kernel"),
)


def shock_tube_particles(values, units):
    """Particles (lattices) of a shock tube and its periodic box, from validated parameters."""
    code = to_code_values(PARAMETERS, values, units)
    rho_l, rho_r = code.left_density, code.right_density
    p_l, p_r = code.left_pressure, code.right_pressure
    v_l, v_r = code.left_velocity, code.right_velocity
    half = code.half_length
    gamma = code.gamma
    rho_dense = max(rho_l, rho_r)
    cell_dense = half / cells_for(half, half / code.n_x)
    width = code.n_yz * cell_dense
    sides = []
    for rho, lo, hi in ((rho_l, -half, 0.0), (rho_r, 0.0, half)):
        ratio = (rho_dense / rho) ** (1.0 / 3.0)
        across = max(1, int(round(code.n_yz / ratio)))
        along = max(1, int(round((hi - lo) / (width / across))))
        pos, volume = close_packed_lattice([lo, 0.0, 0.0], [hi, width, width], (along, across, across))
        sides.append((pos, rho * volume))
    position = np.concatenate([sides[0][0], sides[1][0]])
    mass = np.concatenate([np.full(len(sides[0][0]), sides[0][1]), np.full(len(sides[1][0]), sides[1][1])])
    left = position[:, 0] < 0.0
    velocity = np.zeros_like(position)
    velocity[:, 0] = np.where(left, v_l, v_r)
    energy = np.where(left, p_l / ((gamma - 1.0) * rho_l), p_r / ((gamma - 1.0) * rho_r))
    L = units.unit("length")
    particles = Particles(position=position * L, velocity=velocity * units.unit("velocity"),
                          mass=mass * units.unit("mass"), internal_energy=energy * units.unit("specific_energy"),
                          units=units)
    box = PeriodicBox(lower=[-half, 0.0, 0.0] * L, upper=[half, width, width] * L, periodic=(True, True, True))
    return particles, box


@register("shock_tube", "3D shock tube (Sod by default), periodic in y and z", PARAMETERS,
          default_units={"length": "1 cm", "mass": "1 g", "time": "1 s"},
          output_units={"length": "cm", "velocity": "cm/s", "mass": "g", "density": "g/cm3", "pressure": "Ba",
                        "specific_energy": "erg/g", "time": "s", "acceleration": "cm/s2"},
          default_t_end="0.2 s")
def build_shock_tube(values, units, timestepping=None):
    """Simulation of a shock tube from validated parameters."""
    particles, box = shock_tube_particles(values, units)
    hydro = Hydro(eos=Adiabatic(gamma=values["gamma"]),
                  viscosity=ArtificialViscosity(alpha=values["alpha"], alpha_min=values["alpha_min"]),
                  conductivity=ArtificialConductivity(alpha_u=values["alpha_u"]) if values["alpha_u"] > 0 else None,
                  kernel=values["kernel"])
    return Simulation(particles, units=units, hydro=hydro, boundary=box, timestepping=timestepping)

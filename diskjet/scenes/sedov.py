"""3D Sedov-Taylor blast wave in a periodic box.

A uniform close-packed (fcc) lattice of density ``density`` in a box of edge ``box_size``
centred on the origin; the energy ``energy`` is put into the particles near the
centre, weighted by the smoothing kernel over one smoothing length of the
lattice, so that ``sum m u`` of the blast equals ``energy`` exactly.  The
shock radius follows ``R = xi_0 (E t^2 / rho)^(1/5)`` (xi_0 = 1.15167 for
gamma = 5/3) and the peak density tends to ``(gamma+1)/(gamma-1) rho``.
"""
import numpy as np

from ..core.kernels import DEFAULT_H_FACT, KERNEL_IDS, kernel_table
from ..parameters import Parameter, to_code_values
from ..particles import Particles
from ..physics.boundary import PeriodicBox
from ..physics.hydro import Adiabatic, ArtificialConductivity, ArtificialViscosity, Hydro
from ..simulation import Simulation
from .lattice import cells_for, close_packed_lattice
from .registry import register

PARAMETERS = (
    Parameter("energy", "energy", "1 erg", minimum=0, strict=True, doc="blast energy E"),
    Parameter("density", "density", "1 g/cm3", minimum=0, strict=True, doc="ambient density"),
    Parameter("ambient_pressure", "pressure", "1e-6 Ba", minimum=0, strict=True, doc="ambient pressure"),
    Parameter("box_size", "length", "1 cm", minimum=0, strict=True, doc="edge of the periodic box"),
    Parameter("n_side", "integer", 32, minimum=4, doc="particle spacings along each axis (N ~ n_side^3)"),
    Parameter("gamma", "number", 5.0 / 3.0, minimum=1.0, strict=True, doc="adiabatic index"),
    Parameter("alpha", "number", 1.0, minimum=0.0, doc="artificial viscosity alpha (maximum of the switch)"),
    Parameter("alpha_u", "number", 1.0, minimum=0.0, doc="artificial conductivity (0 turns it off)"),
    Parameter("kernel", "choice", "cubic", choices=tuple(KERNEL_IDS), doc="smoothing kernel"),
)


@register("sedov", "3D Sedov-Taylor blast wave in a periodic box", PARAMETERS,
          default_units={"length": "1 cm", "mass": "1 g", "time": "1 s"},
          output_units={"length": "cm", "velocity": "cm/s", "mass": "g", "density": "g/cm3", "pressure": "Ba",
                        "specific_energy": "erg/g", "time": "s", "acceleration": "cm/s2"},
          default_t_end="0.05 s")
def build_sedov(values, units, timestepping=None):
    """Simulation of a Sedov blast from validated parameters."""
    code = to_code_values(PARAMETERS, values, units)
    size, rho, energy, p_amb = code.box_size, code.density, code.energy, code.ambient_pressure
    gamma = code.gamma
    cells = cells_for(size, size / code.n_side)
    pos, volume = close_packed_lattice([-0.5 * size] * 3, [0.5 * size] * 3, (cells, cells, cells))
    spacing = volume ** (1.0 / 3.0)
    m = rho * volume
    u_amb = p_amb / ((gamma - 1.0) * rho)
    kernel = KERNEL_IDS[values["kernel"]]
    h = DEFAULT_H_FACT[kernel] * spacing
    r = np.sqrt((pos ** 2).sum(axis=1))
    weight, _ = kernel_table(kernel, r / h)
    u_blast = energy * weight / (m * weight.sum())
    internal_energy = u_amb + u_blast
    L = units.unit("length")
    particles = Particles(position=pos * L, velocity=np.zeros_like(pos) * units.unit("velocity"),
                          mass=m * units.unit("mass"), internal_energy=internal_energy * units.unit("specific_energy"),
                          units=units)
    box = PeriodicBox(lower=[-0.5 * size] * 3 * L, upper=[0.5 * size] * 3 * L)
    hydro = Hydro(eos=Adiabatic(gamma=gamma), viscosity=ArtificialViscosity(alpha=values["alpha"]),
                  conductivity=ArtificialConductivity(alpha_u=values["alpha_u"]) if values["alpha_u"] > 0 else None,
                  kernel=values["kernel"])
    return Simulation(particles, units=units, hydro=hydro, boundary=box, timestepping=timestepping)

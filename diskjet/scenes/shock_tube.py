"""3D shock tube (Riemann problem), periodic in y and z.

The tube spans ``-half_length <= x < half_length`` with the interface at x = 0.
Both states sit on close-packed lattices of (nearly) equal particle mass: the
denser side has the nearest-neighbour spacing ``d = half_length / n_x``, the
lighter side a spacing larger by the cube root of the density ratio, rounded
so that whole rows and layers fill the cross-section (exactly equal masses
when the ratio is a cube, as for Sod's 8).  ``n_x`` is the resolution of
Phantom's shock set-up at the same spacing (Phantom's ``nx`` particles across
its left state of width 0.5 give ``d = 1 / (2 nx)``; here ``d = 1 / n_x`` for
the default 1 cm).

The lattice is hexagonal close packing with rows along x (``lattice = "hcp"``):
its planes normal to x lie ``d / 2`` apart, so the rarefaction, which stretches
the lattice along x by up to 2.35 in Sod's problem, keeps the SPH pressure
gradient accurate.  ``lattice = "fcc"`` is the face-centred cubic lattice with
a cube axis along x, whose planes lie ``0.71 d`` apart; stretched, its
pressure gradient falls 7% short and the star pressure comes out 8% high at
every resolution (docs/performance/shocks.md).

The flow keeps the lattice's symmetry across the tube, so the cross-section
changes the cost, not the result; it only has to hold the kernel support on
both periodic axes.  By default ``n_yz`` (rows across y and layers across z on
the denser side) is the fewest that do, from the lowest density the exact
Riemann solution reaches; a smaller ``n_yz`` is refused before anything is
built, with the value that would work.

The artificial conductivity is off by default (``alpha_u = 0``): its signal
speed ``sqrt(|P_i - P_j| / rho)`` is large all through the rarefaction, where it
diffuses heat and lowers the entropy.  On Sod's tube the L1 density error is a
fifth smaller without it (0.0082 for 0.0104 at spacing 1/128, cubic kernel at
h_fact 1.2), the velocity and pressure errors about the same; what is left at
the contact is a pressure blip a few smoothing lengths wide.

With the cubic kernel the scene's ``h_fact`` is 1.3 (the kernel's general
default is 1.2): the pressure gradient on the lattice that the rarefaction
stretches swings less with the stretch, and the error keeps falling beyond
spacing 1/128 (0.0051 at 1/256, against 0.0068 at 1.2).

Along x the box is periodic too, so a second, mirrored interface sits at
x = +-half_length; its waves stay out of ``|x| < half_length / 2`` until
``t = half_length / (2 max wave speed)`` (the Sod defaults reach t = 0.2 with a
margin).  The defaults are Sod (1978) in cgs.
"""
import math

import numpy as np

from ..core.kernels import DEFAULT_H_FACT, KERNEL_IDS, SUPPORT
from ..particles import Particles
from ..physics.boundary import PeriodicBox
from ..physics.hydro import Adiabatic, ArtificialConductivity, ArtificialViscosity, Hydro
from ..parameters import Parameter, to_code_values
from ..simulation import Simulation
from ..validation.riemann import exact_riemann, star_state
from .lattice import close_packed_lattice, hexagonal_close_packed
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
              doc="resolution: the denser side's nearest-neighbour spacing is half_length / n_x"),
    Parameter("n_yz", "integer", None, minimum=2,
              doc="rows across y and layers across z on the denser side, even (None: the fewest that hold the "
                  "kernel support)"),
    Parameter("lattice", "choice", "hcp", choices=("hcp", "fcc"),
              doc="hcp: hexagonal close packing, rows along x; fcc: face-centred cubic, a cube axis along x"),
    Parameter("alpha", "number", 1.0, minimum=0.0, doc="artificial viscosity alpha (maximum of the switch)"),
    Parameter("alpha_min", "number", 0.1, minimum=0.0, doc="floor of the viscosity switch"),
    Parameter("alpha_u", "number", 0.0, minimum=0.0,
              doc="artificial conductivity alpha_u (0, the default, turns it off: it diffuses heat through the "
                  "rarefaction, and Sod's density error is a fifth smaller without it)"),
    Parameter("kernel", "choice", "cubic", choices=tuple(KERNEL_IDS), doc="smoothing kernel"),
    Parameter("h_fact", "number", None, minimum=0.0, strict=True,
              doc="h = h_fact (m/rho)^(1/3) (None: 1.3 with the cubic kernel, the kernel's default otherwise: "
                  "1.0 quintic)"),
)

#: the scene's h_fact where none is given (other kernels: the kernel's default): 1.3 for the cubic kernel,
#: whose pressure gradient on the rarefaction's stretched lattice swings less than at its general 1.2
#: (docs/performance/shocks.md: L1(rho) 0.0051 against 0.0068 at spacing 1/256, with the same particles)
SCENE_H_FACT = {"cubic": 1.3}

#: spacing of the lattice planes normal to y and z, in nearest-neighbour spacings (hcp: rows, layers; fcc: layers)
PLANE_SPACING = {"hcp": (math.sqrt(3.0) / 2.0, math.sqrt(2.0 / 3.0)), "fcc": (1.0 / math.sqrt(2.0),) * 2}

#: margin of the cross-section over twice the largest support radius: the smoothing lengths of a Sod run rise
#: at most 0.5% above that of the lowest density of the exact solution (the overshoots at the rarefaction's
#: head and the contact)
SUPPORT_MARGIN = 1.05


def _nearest(value):
    # the nearest whole number, halves up; ratios of spacings that are whole in exact arithmetic stay whole
    return math.floor(round(value, 9) + 0.5)


def _even(value):
    return max(2, 2 * _nearest(0.5 * value))


def _even_up(value):
    return max(2, 2 * math.ceil(0.5 * value - 1e-9))


def _density_ratios(values):
    rho_l, rho_r = (values[k].to_value("g/cm3") for k in ("left_density", "right_density"))
    dense = max(rho_l, rho_r)
    return rho_l, rho_r, dense


def lowest_density(values):
    """Lowest density of the exact Riemann solution of the scene's states, relative to the denser state.

    The rarefaction lowers the density below both initial states; the lowest
    value (a star density, or the lighter state) sets the largest smoothing
    length of the run.

    Parameters
    ----------
    values : dict
        Validated scene parameters.

    Returns
    -------
    float
        ``min(rho) / max(rho_left, rho_right)`` over the exact solution (dimensionless, <= 1).
    """
    rho_l, rho_r, dense = _density_ratios(values)
    p_l, p_r = (values[k].to_value("Ba") for k in ("left_pressure", "right_pressure"))
    v_l, v_r = (values[k].to_value("cm/s") for k in ("left_velocity", "right_velocity"))
    states = (rho_l, v_l, p_l, rho_r, v_r, p_r, values["gamma"])
    try:
        _, u_star = star_state(*states)
    except ValueError as error:
        raise ValueError(f"shock_tube: the states left_* and right_* (velocities {values['left_velocity']} and "
                         f"{values['right_velocity']}) have no solution without vacuum, which SPH particles "
                         f"cannot represent: {error}") from None
    # both star densities, just either side of the contact (t = 1, the solution is self-similar)
    rho, _, _ = exact_riemann(np.array([u_star - 1e-9, u_star + 1e-9]), 1.0, *states)
    return float(min(rho.min(), rho_l, rho_r)) / dense


def _counts(lattice, length, spacing, n_yz, dense_spacing):
    """Lattice counts of one state: (cells or points along x, rows and layers across), and the points per cell."""
    across = _even(n_yz * dense_spacing / spacing)
    if lattice == "hcp":
        return max(1, _nearest(length / spacing)), across, 1
    # fcc: four points per cubic cell of edge sqrt(2) d, two planes per cell along each axis
    return max(1, _nearest(length / (math.sqrt(2.0) * spacing))), across // 2, 4


def _side(lattice, lower, upper, spacing, n_yz, dense_spacing):
    """Lattice points of one state between ``lower`` and ``upper`` (code units) and the volume per point."""
    along, across, _ = _counts(lattice, upper[0] - lower[0], spacing, n_yz, dense_spacing)
    if lattice == "hcp":
        return hexagonal_close_packed(lower, upper, (along, across, across))
    return close_packed_lattice(lower, upper, (along, across, across))


def scene_h_fact(kernel):
    """The scene's ``h_fact`` (dimensionless) for the kernel named ``kernel`` where the parameter is not given."""
    return SCENE_H_FACT.get(kernel, float(DEFAULT_H_FACT[KERNEL_IDS[kernel]]))


def _widest_support(values, n_yz):
    """Largest support radius of the run and the narrower width of the cross-section, in dense-side spacings.

    The particles' masses follow from the lattice counts of each state as they
    will be built (rounding included); the largest support radius is that of
    the heavier particles at the lowest density of the exact solution.
    """
    kernel = KERNEL_IDS[values["kernel"]]
    h_fact = values["h_fact"] if values["h_fact"] is not None else scene_h_fact(values["kernel"])
    rho_l, rho_r, dense = _density_ratios(values)
    lattice = values["lattice"]
    plane_y, plane_z = PLANE_SPACING[lattice]
    n_x = values["n_x"]
    heaviest = 0.0
    for rho in (rho_l, rho_r):
        spacing = (dense / rho) ** (1.0 / 3.0)
        along, across, per_cell = _counts(lattice, n_x, spacing, n_yz, 1.0)
        volume = n_x * (n_yz * plane_y) * (n_yz * plane_z) / (along * across * across * per_cell)
        heaviest = max(heaviest, rho / dense * volume)
    support = SUPPORT[kernel] * h_fact * (heaviest / lowest_density(values)) ** (1.0 / 3.0)
    return support, n_yz * min(plane_y, plane_z)


def minimum_n_yz(values):
    """Fewest rows (and layers) across the tube on the denser side that hold the kernel support all run long.

    Each periodic axis must be longer than twice the largest support radius
    (:meth:`diskjet.physics.sph.SPHPasses.check_minimum_image`), with the
    margin :data:`SUPPORT_MARGIN`.  The largest support radius is that of the
    lowest density of the exact solution (:func:`lowest_density`), for the
    particle masses of the lattices as built.

    Parameters
    ----------
    values : dict
        Validated scene parameters (``h_fact`` may be None: the kernel's default).

    Returns
    -------
    int
        An even number of rows.
    """
    n_yz = 2
    while True:
        support, width = _widest_support(values, n_yz)
        if 2.0 * SUPPORT_MARGIN * support < width:
            return n_yz
        n_yz += 2


def default_n_yz(values):
    """The cross-section the scene takes when ``n_yz`` is not given: the fewest rows, or a few more.

    The lighter side has ``n_yz`` divided by the cube root of the density ratio
    rows, rounded to an even number, on a lattice stretched to fill the
    cross-section, so its particles' mass is off by about the square of the
    rounding; of the counts from :func:`minimum_n_yz` to a third above it, the
    first that keeps the masses within 2% (Sod: exactly equal), else the closest.

    Parameters
    ----------
    values : dict
        Validated scene parameters.

    Returns
    -------
    int
    """
    rho_l, rho_r, dense = _density_ratios(values)
    light_spacing = (dense / min(rho_l, rho_r)) ** (1.0 / 3.0)

    def mismatch(n_yz):
        rows = n_yz / light_spacing
        return abs((_even(rows) / rows) ** 2 - 1.0)

    fewest = minimum_n_yz(values)
    candidates = range(fewest, _even_up(4.0 / 3.0 * fewest) + 1, 2)
    return next((n for n in candidates if mismatch(n) < 0.02), min(candidates, key=mismatch))


def complete_values(values):
    """The scene's values with ``h_fact`` and ``n_yz`` filled in, or ``n_yz`` checked against the minimum.

    ``h_fact`` None becomes :func:`scene_h_fact`; ``n_yz`` None becomes :func:`default_n_yz`.

    Raises
    ------
    ValueError
        If ``n_yz`` is odd, or too small for the kernel support (naming the value that would work).
    """
    out = dict(values)
    if out["h_fact"] is None:
        out["h_fact"] = scene_h_fact(out["kernel"])
    if out["n_yz"] is None:
        out["n_yz"] = default_n_yz(out)
    elif out["n_yz"] % 2:
        raise ValueError(f"shock_tube.n_yz = {out['n_yz']}: the lattice needs an even number of rows and layers "
                         f"across the tube; use n_yz = {out['n_yz'] + 1}")
    else:
        needed = minimum_n_yz(out)
        if out["n_yz"] < needed:
            raise ValueError(f"shock_tube.n_yz = {out['n_yz']} is too few rows for the {values['kernel']} kernel "
                             f"(h_fact {out['h_fact']:g}) on the {values['lattice']} lattice: the periodic "
                             f"cross-section must be wider than twice the kernel support at the lowest density of "
                             f"the run; use n_yz >= {needed} (or leave n_yz unset)")
    return out


def shock_tube_particles(values, units):
    """Particles (lattices) of a shock tube and its periodic box, from validated and completed parameters."""
    code = to_code_values(PARAMETERS, values, units)
    rho_l, rho_r = code.left_density, code.right_density
    p_l, p_r = code.left_pressure, code.right_pressure
    v_l, v_r = code.left_velocity, code.right_velocity
    half = code.half_length
    gamma = code.gamma
    lattice = values["lattice"]
    n_yz = values["n_yz"]
    rho_dense = max(rho_l, rho_r)
    spacing = half / code.n_x
    plane_y, plane_z = PLANE_SPACING[lattice]
    width = np.array([n_yz * plane_y * spacing, n_yz * plane_z * spacing])
    sides = []
    for rho, lo, hi in ((rho_l, -half, 0.0), (rho_r, 0.0, half)):
        side_spacing = spacing * (rho_dense / rho) ** (1.0 / 3.0)
        pos, volume = _side(lattice, np.array([lo, 0.0, 0.0]), np.array([hi, width[0], width[1]]), side_spacing,
                            n_yz, spacing)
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
    box = PeriodicBox(lower=[-half, 0.0, 0.0] * L, upper=[half, width[0], width[1]] * L, periodic=(True, True, True))
    return particles, box


@register("shock_tube", "3D shock tube (Sod by default), periodic in y and z", PARAMETERS,
          default_units={"length": "1 cm", "mass": "1 g", "time": "1 s"},
          output_units={"length": "cm", "velocity": "cm/s", "mass": "g", "density": "g/cm3", "pressure": "Ba",
                        "specific_energy": "erg/g", "time": "s", "acceleration": "cm/s2"},
          default_t_end="0.2 s", complete=complete_values)
def build_shock_tube(values, units, timestepping=None):
    """Simulation of a shock tube from validated parameters."""
    values = complete_values(values)
    particles, box = shock_tube_particles(values, units)
    hydro = Hydro(eos=Adiabatic(gamma=values["gamma"]),
                  viscosity=ArtificialViscosity(alpha=values["alpha"], alpha_min=values["alpha_min"]),
                  conductivity=ArtificialConductivity(alpha_u=values["alpha_u"]) if values["alpha_u"] > 0 else None,
                  kernel=values["kernel"], h_fact=values["h_fact"])
    return Simulation(particles, units=units, hydro=hydro, boundary=box, timestepping=timestepping)

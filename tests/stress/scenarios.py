"""Set-ups of the stress cases that no built-in scene provides, and the conserved quantities they check.

Everything is built through the public Python API (Particles, Hydro,
Simulation ...) in cgs-like code units with G = 1 unless a case needs
gravity in physical units.
"""
import math

import astropy.units as u
import numpy as np

import diskjet
from diskjet.scenes.disk_ic import disk_particles
from diskjet.scenes.lattice import close_packed_lattice, cubic_lattice

CGS = diskjet.UnitSystem(length=u.cm, mass=u.g, time=u.s)
L, V, M, E = u.cm, u.cm / u.s, u.g, u.erg / u.g


#: the disk scene's seed model (a static toroidal field fixed at the origin, the former infall, sink and boundary), on
#: which these conservation checks were written: the default hourglass field's lines rotate and do work on the gas,
#: and a field carried by the moving star exerts a torque about the origin's axis (r_* x F) and does work (-v_* x B);
#: with the time stepping of then, global leapfrog steps (block steps keep L_z to 1e-6, not round-off)
SEED_DISK = ['field_model="toroidal"', 'field_centre="origin"', "infall_rotation=0.5", 'accretion_radius="0.3 AU"',
             'escape_radius="20 AU"', "run.block=false", "run.integrator=leapfrog"]

def conserved(sim):
    """Energy, z angular momentum and momentum of gas + sinks + what escaped (code units).

    The energy is kinetic + thermal (adiabatic gas) + potential (the pieces'),
    plus the sinks' kinetic energy; the angular momentum and momentum include
    the sinks (spin holds what they accreted) and the open boundary's
    counters.  Escaped energy is not counted.
    """
    s = sim.state
    m, x, v = s["mass"], s["position"], s["velocity"]
    energy = 0.5 * float(np.sum(m[:, None] * v ** 2))
    if sim.hydro is not None and sim.hydro.evolves_energy:
        energy += float(np.sum(m * s["internal_energy"]))
    sim.initialise()
    energy += float(sum(piece.potential_energy(sim) for piece in sim.pieces))
    lz = float(np.sum(m * (x[:, 0] * v[:, 1] - x[:, 1] * v[:, 0])))
    momentum = (m[:, None] * v).sum(axis=0)
    central = sim.central_mass
    if central is not None:
        energy += central.kinetic_energy_code()
        lz += float(central.angular_momentum_code()[2])
        momentum = momentum + central.momentum_code()
    boundary = sim.boundary
    if hasattr(boundary, "escaped_angular_momentum_code"):
        lz += float(boundary.escaped_angular_momentum_code[2])
        momentum = momentum + boundary.escaped_momentum_code
    return {"energy": energy, "lz": lz, "momentum": np.asarray(momentum, dtype=np.float64)}


def drift(before, after, key, scale=None):
    """Relative change ``|after - before| / scale`` (scale: ``|before|``)."""
    scale = abs(before[key]) if scale is None else scale
    return float(np.max(np.abs(np.asarray(after[key]) - np.asarray(before[key]))) / scale)


def adiabatic_hydro(kernel="cubic", h_fact=None, conductivity=True):
    return diskjet.Hydro(eos=diskjet.Adiabatic(gamma=5.0 / 3.0), viscosity=diskjet.ArtificialViscosity(),
                         conductivity=diskjet.ArtificialConductivity() if conductivity else None,
                         kernel=kernel, h_fact=h_fact)


def noh_sphere(cells):
    """The 3D Noh problem: a cold unit sphere (rho = 1) falling in at unit speed, gamma = 5/3.

    The exact solution has a shock at ``R = t/3`` with ``rho = 64`` behind it
    and ``rho = (1 + t/r)^2`` ahead of it.  The sphere is cut from an fcc
    lattice of ``4 cells^3`` points in the cube [-1, 1]^3.
    """
    pos, volume = close_packed_lattice([-1.0] * 3, [1.0] * 3, (cells, cells, cells))
    r = np.sqrt((pos ** 2).sum(axis=1))
    keep = r < 1.0
    pos, r = pos[keep], r[keep]
    velocity = -pos / np.maximum(r, 1e-12)[:, None]
    velocity[r < 1e-12] = 0.0
    n = len(pos)
    particles = diskjet.Particles(position=pos * L, velocity=velocity * V, mass=np.full(n, volume) * M,
                                  internal_energy=np.full(n, 1e-6) * E, units=CGS)
    return diskjet.Simulation(particles, units=CGS, hydro=adiabatic_hydro())


def colliding_streams(n_x, mach, n_yz=6):
    """Two cold streams colliding head-on at ``+-1`` with Mach number ``mach`` in a periodic box.

    The box is [0, 1] x [0, w]^2 with ``w = n_yz / n_x``; gas at x < 1/2 moves
    at +1, at x > 1/2 at -1 (so they meet at x = 1/2 and, through the
    periodic boundary, at x = 0).  rho = 1, gamma = 5/3; the strong-shock
    solution is rho = 4, u = 1/2 (all the kinetic energy thermalised),
    shock speed 1/3 relative to the shocked gas.
    """
    width = n_yz / n_x
    spacing = 1.0 / n_x
    pos, _ = cubic_lattice([0.0] * 3, [1.0, width, width], spacing)
    n = len(pos)
    velocity = np.zeros_like(pos)
    velocity[:, 0] = np.where(pos[:, 0] < 0.5, 1.0, -1.0)  # lattice points sit half a spacing off x = 0, 1/2
    c_s = 1.0 / mach
    gamma = 5.0 / 3.0
    u0 = c_s ** 2 / (gamma * (gamma - 1.0))
    particles = diskjet.Particles(position=pos * L, velocity=velocity * V, mass=np.full(n, spacing ** 3) * M,
                                  internal_energy=np.full(n, u0) * E, units=CGS)
    box = diskjet.PeriodicBox(lower=[0.0, 0.0, 0.0] * L, upper=[1.0, width, width] * L)
    return diskjet.Simulation(particles, units=CGS, hydro=adiabatic_hydro(), boundary=box)


def dense_clump(n_side, contrast, n_clump, sph_equilibrium=True):
    """A dense clump at rest in a hot uniform medium, in pressure equilibrium, in a periodic unit box.

    Equal-mass particles: the medium is an ``n_side^3`` lattice (rho = 1), the
    clump ``n_clump`` particles on a lattice ``contrast^(1/3)`` times finer
    (rho = ``contrast``), with ``u`` lower by ``contrast`` (same pressure).
    Medium particles inside the clump's radius are removed.  The medium's
    sound speed is 1; gamma = 5/3.  With ``sph_equilibrium`` the internal
    energies are then set from the SPH densities so that the discrete
    pressures are uniform.  Returns the Simulation, the clump's particle ids,
    its radius and its centre.
    """
    spacing = 1.0 / n_side
    medium, _ = cubic_lattice([0.0] * 3, [1.0] * 3, spacing)
    fine = spacing / contrast ** (1.0 / 3.0)
    side = int(math.ceil((6.0 * n_clump / math.pi) ** (1.0 / 3.0))) + 2
    grid = (np.arange(side) - (side - 1) / 2.0) * fine
    clump = np.stack(np.meshgrid(grid, grid, grid, indexing="ij"), -1).reshape(-1, 3)
    order = np.argsort((clump ** 2).sum(axis=1), kind="stable")
    clump = clump[order[:n_clump]]
    radius = float(np.sqrt((clump ** 2).sum(axis=1)).max()) + 0.5 * fine
    centre = np.array([0.5, 0.5, 0.5]) + 0.25 * spacing  # between medium lattice points
    medium = medium[np.sqrt(((medium - centre) ** 2).sum(axis=1)) > radius]
    pos = np.vstack([medium, clump + centre])
    n = len(pos)
    gamma = 5.0 / 3.0
    u_medium = 1.0 / (gamma * (gamma - 1.0))
    energy = np.concatenate([np.full(len(medium), u_medium), np.full(n_clump, u_medium / contrast)])
    particles = diskjet.Particles(position=pos * L, velocity=np.zeros((n, 3)) * V,
                                  mass=np.full(n, spacing ** 3) * M, internal_energy=energy * E, units=CGS)
    box = diskjet.PeriodicBox(lower=[0.0] * 3 * L, upper=[1.0] * 3 * L)
    sim = diskjet.Simulation(particles, units=CGS, hydro=adiabatic_hydro(), boundary=box)
    if sph_equilibrium:
        # the medium particles next to the clump hold clump mass in their kernels, so their SPH density
        # (and pressure) is far above 1: set u from the SPH density so that every particle has the pressure
        # P0 = (gamma - 1) u_medium of the medium, as an equilibrium of the discrete equations
        sim.initialise()
        s = sim.state
        s["internal_energy"][:] = (gamma - 1.0) * u_medium / ((gamma - 1.0) * s["density"])
        sim.mark_initialised(False)
        sim.initialise()
    return sim, np.arange(len(medium), n), radius, centre


def noisy_box(n_side, kernel, h_fact, jitter=0.3, seed=3):
    """An isothermal periodic unit box (c_s = 1) on a jittered lattice, for the pairing test."""
    spacing = 1.0 / n_side
    pos, _ = cubic_lattice([0.0] * 3, [1.0] * 3, spacing)
    rng = np.random.default_rng(seed)
    pos = (pos + jitter * spacing * rng.uniform(-0.5, 0.5, pos.shape)) % 1.0
    n = len(pos)
    particles = diskjet.Particles(position=pos * L, velocity=np.zeros((n, 3)) * V, mass=np.full(n, spacing ** 3) * M,
                                  units=CGS)
    hydro = diskjet.Hydro(eos=diskjet.Isothermal(sound_speed=1.0 * V), viscosity=diskjet.ArtificialViscosity(),
                          kernel=kernel, h_fact=h_fact)
    box = diskjet.PeriodicBox(lower=[0.0] * 3 * L, upper=[1.0] * 3 * L)
    return diskjet.Simulation(particles, units=CGS, hydro=hydro, boundary=box)


def nearest_neighbour_distance(sim):
    """Distance of each particle to its nearest neighbour (minimum image in the unit box), code units."""
    from scipy.spatial import cKDTree

    pos = sim.state["position"] % 1.0
    distance, _ = cKDTree(pos, boxsize=1.0).query(pos, k=2)
    return distance[:, 1]


def toomre_q(sim_units, star_mass, disk_mass, r_in, r_out, aspect_ratio, radius, p=1.0, q=0.25, r0=1.0):
    """Toomre ``Q = c_s Omega / (pi G Sigma)`` of the power-law disk at ``radius`` (code units, Keplerian Omega)."""
    G = sim_units.G
    omega = math.sqrt(G * star_mass / radius ** 3)
    c_s = aspect_ratio * math.sqrt(G * star_mass / r0) * (radius / r0) ** (-q)
    a = 2.0 - p
    sigma0 = disk_mass * a / (2.0 * math.pi * (r_out ** a - r_in ** a))
    return c_s * omega / (math.pi * G * sigma0 * radius ** (-p))


def self_gravitating_disk(n, q_min=1.0, aspect_ratio=0.05, seed=1):
    """A locally isothermal disk with self-gravity whose Toomre Q reaches ``q_min`` (at its outer edge).

    Central mass 1 solMass, R = 1..4 AU, Sigma ~ 1/R, c_s ~ R^-1/4; the disk
    mass is chosen so that min Q over the disk is ``q_min``.  Returns the
    Simulation and the disk mass in solMass.
    """
    units = diskjet.UnitSystem(length=u.AU, mass=u.M_sun)
    r_in, r_out = 1.0, 4.0
    radii = np.linspace(r_in, r_out, 200)
    q_unit = min(toomre_q(units, 1.0, 1.0, r_in, r_out, aspect_ratio, r) for r in radii)
    disk_mass = q_unit / q_min  # Q scales as 1 / disk mass
    ic = disk_particles(n, r_in, r_out, disk_mass, 1.0, 0.25, aspect_ratio, 1.0, units.G * 1.0, G=units.G,
                        self_gravity=True, seed=seed)
    particles = diskjet.Particles(position=ic["position"] * u.AU, velocity=ic["velocity"] * units.unit("velocity"),
                                  mass=ic["mass"] * u.M_sun, units=units)
    hydro = diskjet.Hydro(eos=diskjet.LocallyIsothermal(sound_speed=ic["sound_speed_r0"] * units.unit("velocity"),
                                                        reference_radius=1 * u.AU, power_law_index=0.25),
                          viscosity=diskjet.ArtificialViscosity())
    sim = diskjet.Simulation(particles, units=units, hydro=hydro,
                             central_mass=diskjet.CentralMass(mass=1 * u.M_sun, accretion_radius=0.5 * u.AU),
                             self_gravity=diskjet.SelfGravity(theta=0.5),
                             boundary=diskjet.OpenBoundary(escape_radius=20 * u.AU))
    return sim, disk_mass

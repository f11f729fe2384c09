"""The accretion disk and its jet: a charged gas disk around a central mass in a field anchored in it.

The scene (and the default of ``diskjet run``):

- a central sink of mass ``star_mass`` that accretes bound gas inside ``accretion_radius``;
- a locally isothermal gas disk between ``inner_radius`` and ``outer_radius`` in
  equilibrium (see :mod:`diskjet.scenes.disk_ic`), with a Shakura-Sunyaev
  viscosity ``alpha_ss`` realised as an artificial viscosity on all pairs with
  a per-particle ``alpha_AV = 10 alpha_ss H / h`` (Lodato & Price 2010), so that
  ``nu = alpha_ss c_s H`` everywhere and at any resolution;
- optionally (``cooling_beta > 0``), adiabatic gas instead, starting with the
  internal energy of the isothermal profile and cooling back towards it on
  ``cooling_beta / Omega`` (:class:`~diskjet.physics.cooling.BetaCooling`), so
  that viscous and compressional heating can warm the disk;
- an optional *infall ring* just outside the disk (``infall_fraction`` of the
  particles between ``outer_radius`` and ``infall_outer_radius``) rotating at
  ``infall_rotation`` times the equilibrium speed, so that it falls inwards,
  most of it (at the default 0.2) onto the star;
- the field and the charges of :mod:`diskjet.scenes.disk_field`: by default
  (``field_model = "hourglass"``) a poloidal hourglass field whose lines turn
  with the Keplerian rate of their footpoints, and charges in the ionised
  inner disk tied to it, which launch a collimated magnetocentrifugal jet;
  ``field_model = "toroidal"`` is the seed proposal's toroidal field alone, a fountain;
  either is centred on the star and moves with it (``field_centre``);
- optionally (``star_velocity``), the star, its disk and its infall ring all
  moving at one velocity: the system drifts as a whole, and its jet with it;
- an open boundary at ``escape_radius``;
- optionally (``supply_rate`` > 0), a mass supply that adds gas to the infall
  ring at a steady rate (:mod:`diskjet.scenes.disk_supply`), and
  (``ionised_inflow`` > 0) the ionisation of that fraction of the gas that
  enters ``ionised_radius`` later (:class:`~diskjet.physics.ionisation.Ionisation`):
  with both the jet lasts (the variant ``long``);
- or, with ``initial_conditions`` (a Phantom dump), the dump's gas, sinks and
  equation of state in place of the disk, star and infall ring
  (:mod:`diskjet.io.phantom`), under the same field, charges and boundary.

The toroidal field launches by the guiding-centre drift
``v_d = F x omega_c / omega_c^2``: sub-Keplerian gas (the infall ring) feels a
net inward force F, and with ``q B0 < 0`` it drifts away from the midplane on
both sides.  The magnetic force does no work, so this outflow is a bound,
wide-angle fountain.  The rotating hourglass field carries the electric field
``E = -(Omega_F z_hat x r) x B``, which does work: gas tied to its lines is
flung out along them where they lean out, leaves the star's potential, and
follows them where they turn vertical.  With the field and the infall off the
scene is a quiet viscous disk.
"""
import warnings

import astropy.units as u
import numpy as np

from ..diagnostics import disk_row
from ..parameters import Parameter, to_code_values
from ..particles import Particles
from ..physics.boundary import OpenBoundary
from ..physics.cooling import BetaCooling
from ..physics.fields import Lorentz
from ..physics.gravity import CentralMass, SelfGravity
from ..physics.hydro import Adiabatic, ArtificialViscosity, Hydro, LocallyIsothermal
from ..simulation import Simulation
from .disk_field import PARAMETERS as FIELD_PARAMETERS
from .disk_field import disk_field, inflow_ionisation, model_values
from .disk_ic import disk_particles
from .disk_supply import disk_supply
from .registry import register

PARAMETERS = (
    Parameter("star_mass", "mass", "1 solMass", minimum=0, strict=True, doc="mass of the central sink"),
    Parameter("star_velocity", "velocity", "[0.0, 0.0, 0.0] km / s",
              doc="velocity (vx, vy, vz) of the star at t = 0, given to its disk and infall ring too: the system "
                  "drifts as a whole (a Galilean boost; the open boundary stays centred on the origin)"),
    Parameter("accretion_radius", "length", "0.5 AU", minimum=0, strict=True, doc="accretion radius of the sink"),
    Parameter("disk_mass", "mass", "0.01 solMass", minimum=0, strict=True, doc="gas mass of the disk"),
    Parameter("inner_radius", "length", "1 AU", minimum=0, strict=True, doc="inner edge of the disk R_in"),
    Parameter("outer_radius", "length", "4 AU", minimum=0, strict=True, doc="outer edge of the disk R_out"),
    Parameter("reference_radius", "length", "1 AU", minimum=0, strict=True,
              doc="R0, where the aspect ratio and the magnetisation are given"),
    Parameter("surface_density_index", "number", 1.0, doc="p in Sigma ~ R^-p"),
    Parameter("sound_speed_index", "number", 0.25, doc="q in c_s ~ R^-q"),
    Parameter("aspect_ratio", "number", 0.08, minimum=0.0, strict=True, doc="H/R at R0"),
    Parameter("edge_taper", "number", 1.0, minimum=0.0,
              doc="width of the smooth disk edges in local scale heights (0: sharp edges, not in pressure balance)"),
    Parameter("cooling_beta", "number", 0.0, minimum=0.0,
              doc="beta of the cooling t_cool = beta / Omega towards the isothermal profile (0: a locally "
                  "isothermal disk; > 0: adiabatic gas that cools, see BetaCooling)"),
    Parameter("adiabatic_index", "number", 5.0 / 3.0, minimum=1.0, strict=True,
              doc="gamma of the adiabatic gas when cooling_beta > 0"),
    Parameter("alpha_ss", "number", 0.01, minimum=0.0, doc="Shakura-Sunyaev viscosity alpha_SS (0: none)"),
    Parameter("self_gravity", "boolean", False,
              doc="gas self-gravity (Barnes-Hut tree, softened with h); the rotation then includes the enclosed mass"),
    Parameter("n_particles", "integer", 10000, minimum=100, doc="number of gas particles (disk + infall)"),
    Parameter("infall_fraction", "number", 0.25, minimum=0.0, doc="fraction of the particles in the infall ring"),
    Parameter("infall_outer_radius", "length", "6 AU", minimum=0, strict=True, doc="outer edge of the infall ring"),
    Parameter("infall_rotation", "number", 0.2, minimum=0.0,
              doc="rotation of the infall ring as a fraction of the equilibrium speed (0.2: most of it falls "
                  "within the accretion radius)"),
    Parameter("supply_rate", "mass_rate", "0 solMass/yr", minimum=0,
              doc="gas added to the infall ring per unit time, with its rotation and the disk's particle mass "
                  "(0: none; see diskjet.scenes.disk_supply)"),
    *FIELD_PARAMETERS,
    Parameter("jet_height", "length", "1 AU", minimum=0, strict=True,
              doc="|z| above which gas moving away from the midplane (z v_z > 0) is jet"),
    Parameter("flux_height", "length", "5 AU", minimum=0, strict=True,
              doc="|z| of the planes through which the outflow rates and the jet power are measured (5 R_in of the "
                  "default disk: above its atmosphere)"),
    Parameter("flux_slab", "length", "1 AU", minimum=0, strict=True,
              doc="thickness of the slabs about z = +-flux_height that measure the outflow rates"),
    Parameter("jet_slab_lower", "length", "10 AU", minimum=0, strict=True,
              doc="lower |z| of the slabs where the jet's opening angle is measured (10 R_in of the default disk)"),
    Parameter("jet_slab_upper", "length", "20 AU", minimum=0, strict=True, doc="upper |z| of those slabs"),
    Parameter("accretion_window", "time", "0.5 yr", minimum=0, strict=True,
              doc="accretion_rate and mass_loading are averaged over the diagnostics rows within this time"),
    Parameter("escape_radius", "length", "40 AU", minimum=0, strict=True,
              doc="gas beyond this is removed (well beyond the 10-20 R_in where the jet is measured)"),
    Parameter("n_radial_bins", "integer", 24, minimum=2, doc="radius bins of the surface-density profile"),
    Parameter("seed", "integer", 1, doc="seed of the particle placement"),
    Parameter("initial_conditions", "string", None,
              doc="a Phantom dump to start from: its gas, sinks (star mass, accretion radius) and equation of state "
                  "replace the scene's disk, star and infall ring (needs sarracen; a relative path is from the "
                  "working directory)"),
)


#: above this fraction of the weight carried by pressure in the midplane at R0, (p + q + 3/2) (H/R)^2, the
#: thin-disk initial conditions are poor and the scene warns
THICK_DISK_SUPPORT = 0.5


def check_star_velocity(values):
    """Refuse a ``star_velocity`` that is not three components (or 0), or one given with ``initial_conditions``.

    Raises
    ------
    ValueError
        Naming the parameter and the value given: the dump's velocities are
        its own, so the scene moves only its own star, disk and infall ring.
    """
    velocity = values["star_velocity"]
    if velocity.shape not in ((3,), ()) or (velocity.shape == () and velocity.value != 0):
        raise ValueError(f"accretion_disk.star_velocity must have three components (vx, vy, vz), for example "
                         f"\"[1.0, 0.0, 0.0] km / s\", got {velocity}")
    if values["initial_conditions"] is not None and np.any(velocity.value != 0):
        raise ValueError(f"accretion_disk.star_velocity ({velocity}) moves the scene's own star, disk and infall "
                         f"ring; with initial_conditions the velocities are the dump's: set star_velocity = "
                         f"\"[0.0, 0.0, 0.0] km / s\"")


def complete_values(values):
    """The validated values with the field model's defaults filled in (:func:`model_values`), or an error.

    Raises
    ------
    ValueError
        If ``aspect_ratio`` is 1 or more, the jet slabs are empty
        (``jet_slab_lower >= jet_slab_upper``) or start at or beyond the escape radius, the flux
        slabs reach the escape radius or overlap at the midplane, or ``star_velocity`` is refused
        (:func:`check_star_velocity`).

    Warns
    -----
    UserWarning
        If pressure carries more than :data:`THICK_DISK_SUPPORT` of the weight in the midplane at R0, or
        the jet slabs reach beyond the escape radius.
    """
    check_star_velocity(values)
    h = values["aspect_ratio"]
    if not h < 1.0:
        raise ValueError(f"accretion_disk.aspect_ratio ({h!r}) must be below 1: the initial disk is a thin disk in "
                         f"vertical hydrostatic balance, H = c_s / Omega, whose pressure at H/R >= 1 outweighs "
                         f"gravity (aspect_ratio = 5 failed with non-finite values after about a hundred steps); "
                         f"give H/R at R0 well below 1, e.g. 0.05-0.3")
    support = (values["surface_density_index"] + values["sound_speed_index"] + 1.5) * h * h
    if support > THICK_DISK_SUPPORT:
        warnings.warn(f"accretion_disk.aspect_ratio ({h!r}) makes a thick disk: pressure carries {support:.0%} of "
                      f"the weight in the midplane at R0, and the initial conditions (a Gaussian vertical profile) "
                      f"assume H/R << 1; expect the disk to readjust at the start", UserWarning, stacklevel=2)
    lower, upper, escape = values["jet_slab_lower"], values["jet_slab_upper"], values["escape_radius"]
    if not lower < upper:
        raise ValueError(f"accretion_disk.jet_slab_lower ({lower}) must be below jet_slab_upper ({upper}): the "
                         f"opening angle is measured in the slabs between them")
    if not lower < escape:
        raise ValueError(f"accretion_disk.jet_slab_lower ({lower}) must be below escape_radius ({escape}): gas beyond "
                         f"the escape radius is removed, so the jet slabs would be empty")
    flux_height, flux_slab = values["flux_height"], values["flux_slab"]
    if not flux_height + 0.5 * flux_slab < escape:
        raise ValueError(f"accretion_disk.flux_height ({flux_height}) plus half of flux_slab ({flux_slab}) must be "
                         f"below escape_radius ({escape}): gas beyond the escape radius is removed, so no outflow "
                         f"would be measured")
    if not flux_slab < 2.0 * flux_height:
        raise ValueError(f"accretion_disk.flux_slab ({flux_slab}) must be below twice flux_height ({flux_height}): "
                         f"the slabs about z = +-flux_height would overlap at the midplane")
    if upper > escape:
        warnings.warn(f"accretion_disk.jet_slab_upper ({upper}) lies beyond escape_radius ({escape}): the jet slabs "
                      f"hold gas up to the escape radius only", UserWarning, stacklevel=2)
    return model_values(values)


#: named settings of the scene (``diskjet run --variant NAME``); the values of a run's own file and ``--set`` win
VARIANTS = {
    "long": {"doc": "a sustained jet: 40 orbits at R_in, fed by the mass supply, with a tenth of the inflow "
                    "ionised in ionised_radius (a steady jet over the second half; docs/disk.md)",
             "parameters": {"supply_rate": "1e-3 solMass/yr", "ionised_inflow": 0.1},
             "run": {"t_end": "40 yr", "n_snapshots": 160, "block": True}},
}


def disk_setup(values, units):
    """Particles, hydro and the code-unit numbers of the scene (used by the builder and the diagnostics)."""
    code = to_code_values(PARAMETERS, values, units)
    G = units.G
    gm = G * code.star_mass
    r_in, r_out, r0 = code.inner_radius, code.outer_radius, code.reference_radius
    if not r_in < r_out:
        raise ValueError(f"accretion_disk.inner_radius ({values['inner_radius']}) must be below outer_radius "
                         f"({values['outer_radius']})")
    m_disk = code.disk_mass
    p, q, h0 = code.surface_density_index, code.sound_speed_index, code.aspect_ratio
    n = code.n_particles
    n_infall = int(round(code.infall_fraction * n))
    disk = disk_particles(n - n_infall, r_in, r_out, m_disk, p, q, h0, r0, gm, G=G, seed=code.seed,
                          taper=code.edge_taper, self_gravity=code.self_gravity)
    pos, vel, mass, density = disk["position"], disk["velocity"], disk["mass"], disk["density"]
    if n_infall:
        r_fall = code.infall_outer_radius
        if not r_fall > r_out:
            raise ValueError("accretion_disk.infall_outer_radius must exceed outer_radius")
        # the ring continues the disk's surface density, so its particles have the disk's mass
        ring_mass = m_disk / (n - n_infall) * n_infall
        # the ring is meant to fall in: its rotation ignores the disk's own gravity
        ring = disk_particles(n_infall, r_out, r_fall, ring_mass, p, q, h0, r0, gm, G=G, seed=code.seed + 1,
                              taper=code.edge_taper)
        pos = np.vstack([pos, ring["position"]])
        vel = np.vstack([vel, code.infall_rotation * ring["velocity"]])
        mass = np.concatenate([mass, ring["mass"]])
        density = np.concatenate([density, ring["density"]])
    return pos, vel, mass, disk["sound_speed_r0"], density


@register("accretion_disk", "gas disk around a central mass with a field anchored in it: a collimated bipolar jet",
          PARAMETERS,
          default_units={"length": "1 AU", "mass": "1 solMass"},
          output_units={"length": "AU", "velocity": "km/s", "mass": "solMass", "density": "g/cm3",
                        "pressure": "Ba", "specific_energy": "km2/s2", "time": "yr", "acceleration": "km/s2",
                        "charge_to_mass": "C/kg", "mass_rate": "solMass/yr", "energy": "erg", "power": "erg/s",
                        "momentum": "solMass km/s", "angular_momentum": "solMass AU km/s",
                        "surface_density": "g/cm2"},
          default_t_end="4 yr", diagnostics=lambda sim, values, state: disk_row(sim, values, state),
          complete=complete_values, run_defaults={"block": True}, variants=VARIANTS)
def build_accretion_disk(values, units, timestepping=None):
    """Simulation of the disk-and-jet scene from validated parameters."""
    dump = None
    if values["initial_conditions"] is not None:
        dump = _read_initial_conditions(values, units)
        values = {**values, "star_mass": dump.star_mass, "accretion_radius": dump.accretion_radius}
        mass = dump.particles.mass
    else:
        pos, vel, mass, c0, density = disk_setup(values, units)
    L, V, M = units.unit("length"), units.unit("velocity"), units.unit("mass")
    values = model_values(values)
    check_star_velocity(values)
    boost = np.broadcast_to(units.to_code(values["star_velocity"], "velocity", "star_velocity"), (3,))
    moving = bool(np.any(boost != 0.0))
    gas_position = pos if dump is None else units.to_code(dump.particles.position, "length", "position")
    centre = None
    if dump is not None and values["field_centre"] == "central_mass":
        # the field, and so its ionised region, is centred on the dump's star: its most massive sink, which the
        # push follows (Lorentz, centre)
        star = dump.sinks[int(np.argmax([units.to_code(sink.mass, "mass", "sink mass") for sink in dump.sinks]))]
        if star.position is not None:
            centre = units.to_code(star.position, "length", "sink position")
    field, charge, gyration_factor = disk_field(values, units, gas_position, centre)
    supplied_mass = float(mass[0]) if dump is None else None  # the supply adds particles of the disk's mass
    viscosity = (ArtificialViscosity(switch="shakura_sunyaev", alpha_ss=values["alpha_ss"])
                 if values["alpha_ss"] > 0 else None)
    cooling = []
    if dump is None:
        profile = dict(sound_speed=c0 * V, reference_radius=values["reference_radius"],
                       power_law_index=values["sound_speed_index"])
        energy, eos = None, LocallyIsothermal(**profile)
        if values["cooling_beta"] > 0:
            # adiabatic gas that starts on the isothermal profile (the same pressure) and cools back towards it
            gamma = values["adiabatic_index"]
            eos = Adiabatic(gamma=gamma)
            cooling = [BetaCooling(beta=values["cooling_beta"], **profile)]
            r0 = units.to_code(values["reference_radius"], "length", "reference_radius")
            radius = np.hypot(pos[:, 0], pos[:, 1])
            energy = c0 ** 2 * (radius / r0) ** (-2.0 * values["sound_speed_index"]) / (gamma - 1.0) \
                * units.unit("specific_energy")
        if moving:
            vel = vel + boost
        hydro = Hydro(eos=eos, viscosity=viscosity)
        # the first guess of h from the profile's density: the first density pass starts next to its root
        # instead of at a leaf's mean density, which a thin disk's leaves underestimate
        smoothing = (u.Quantity(hydro.h_fact * np.cbrt(mass / density), L, copy=False)
                     if np.all(density > 0.0) else None)  # None: the leaves' estimate
        del density
        # Quantities on the arrays themselves (no copies): Particles copies them once, and they are freed before
        # the Simulation allocates its state
        particles = Particles(position=u.Quantity(pos, L, copy=False), velocity=u.Quantity(vel, V, copy=False),
                              mass=u.Quantity(mass, M, copy=False), charge_to_mass=charge,
                              smoothing_length=smoothing, internal_energy=energy,
                              units=units)
        central_mass = CentralMass(mass=values["star_mass"], accretion_radius=values["accretion_radius"],
                                   velocity=values["star_velocity"] if moving else None)
        del pos, vel, mass, gas_position, smoothing
    else:
        if values["cooling_beta"] > 0:
            raise ValueError(f"accretion_disk.cooling_beta ({values['cooling_beta']}) starts the scene's own disk on "
                             f"its isothermal profile; with initial_conditions the dump's EOS is kept: set "
                             f"cooling_beta = 0")
        particles, eos, central_mass = dump.gas(charge_to_mass=charge, units=units), dump.eos, dump.central_mass
        hydro = Hydro(eos=eos, viscosity=viscosity, h_fact=dump.h_fact)
    supply = disk_supply(values, units, supplied_mass,
                         gamma=values["adiabatic_index"] if values["cooling_beta"] > 0 else None)
    ionisation = inflow_ionisation(values, units)
    # handed over as the only reference, so that the Simulation frees them as soon as it has copied them
    handover = [particles]
    del particles
    sim = Simulation(handover.pop(), units=units, hydro=hydro, timestepping=timestepping, central_mass=central_mass,
                     field=(Lorentz(field, gyration_factor=gyration_factor, centre=values["field_centre"])
                            if field is not None else None),
                     self_gravity=SelfGravity() if values["self_gravity"] else None,
                     boundary=OpenBoundary(escape_radius=values["escape_radius"]),
                     pieces=cooling + [piece for piece in (supply, ionisation) if piece is not None])
    return sim


def _read_initial_conditions(values, units):
    """The Phantom dump of ``initial_conditions``, checked against the scene's escape radius."""
    from ..io.phantom import read_phantom

    dump = read_phantom(values["initial_conditions"])
    if not dump.sinks:
        raise ValueError(f"accretion_disk.initial_conditions: {values['initial_conditions']!r} has no sink; the "
                         f"scene needs the central star as a sink particle")
    escape = units.to_code(values["escape_radius"], "length", "escape_radius")
    distance = np.linalg.norm(units.to_code(dump.particles.position, "length", "position"), axis=1)
    if np.any(distance > escape):
        farthest = units.to_physical(float(distance.max()), "length").to(values["escape_radius"].unit)
        raise ValueError(f"accretion_disk.escape_radius ({values['escape_radius']}) is inside the gas of "
                         f"{values['initial_conditions']!r} ({int((distance > escape).sum())} particles beyond it, "
                         f"the farthest at {farthest:.4g}); set escape_radius above that")
    return dump

"""The mass supply of the accretion-disk scene: gas added to the infall ring at ``supply_rate``.

The supplied gas is placed as the infall ring is at t = 0 (between
``outer_radius`` and ``infall_outer_radius``, the disk's surface-density law
and vertical Gaussian, the tapered edges) and turns at ``infall_rotation`` of
the equilibrium speed, so it falls inwards as the ring does: onto the star,
and into the disk where it meets it.  Its particles have the disk's particle
mass; their positions come from the ring's shifted Halton sequence (seed
``seed + 2``) at the supply's sequence numbers, so a run is reproducible and
a restarted one adds the same particles.  They carry the scene's charges for
where they are placed (none outside the ionised radius of the hourglass
model) and, for adiabatic gas, the internal energy of the isothermal profile.
"""
import math

import astropy.units as u
import numpy as np

from ..physics.supply import MassSupply
from .disk_field import charge_rule
from .disk_ic import DiskPlacement, halton_points

__all__ = ["InfallSource", "disk_supply"]


class InfallSource:
    """Where the supplied gas of the accretion-disk scene appears, and how it moves (a :class:`MassSupply` source).

    Parameters
    ----------
    placement : diskjet.scenes.disk_ic.DiskPlacement
        The ring's profile (code units).
    rotation : float
        Fraction of the equilibrium rotation speed (``infall_rotation``).
    seed : int
        Seed of the Halton sequence's shift.
    charges : callable or None
        ``charges(position) -> q/m`` [C/kg] (:func:`~diskjet.scenes.disk_field.charge_rule`).
    charge_unit : float
        One C/kg in code units of charge-to-mass.
    gamma : float or None
        Adiabatic index of adiabatic gas (None: the gas is locally isothermal and has no internal energy).
    """

    def __init__(self, placement, rotation, seed, charges=None, charge_unit=1.0, gamma=None):
        self.placement, self.rotation, self.seed = placement, rotation, seed
        self.charges, self.charge_unit, self.gamma = charges, charge_unit, gamma

    def __repr__(self):
        return (f"InfallSource(R = {self.placement.r_in:.4g} .. {self.placement.r_out:.4g}, rotation "
                f"{self.rotation:g}, seed {self.seed})")

    def __call__(self, sequence):
        """The new particles of sequence numbers ``sequence`` (int64 (k,)), code units."""
        placed = self.placement.place(halton_points(np.asarray(sequence, dtype=np.int64) + 1, self.seed))
        position = placed["position"]
        out = {"position": position, "velocity": self.rotation * placed["velocity"]}
        if self.charges is not None:
            out["charge_to_mass"] = self.charges(position) * self.charge_unit
        if self.gamma is not None:
            p = self.placement
            out["internal_energy"] = (placed["sound_speed_r0"] ** 2 * (placed["radius"] / p.r0) ** (-2.0 * p.q)
                                      / (self.gamma - 1.0))
        return out


def disk_supply(values, units, particle_mass, gamma=None):
    """The scene's :class:`~diskjet.physics.supply.MassSupply`, or None when ``supply_rate`` is 0.

    Parameters
    ----------
    values : dict
        The scene's validated parameters (model defaults filled in).
    units : diskjet.UnitSystem
    particle_mass : float
        The disk's particle mass [code mass].
    gamma : float or None
        Adiabatic index of adiabatic gas (None: locally isothermal).

    Raises
    ------
    ValueError
        Naming the parameter: the ring does not fit (its outer edge not beyond
        ``outer_radius``, or its gas beyond ``escape_radius``), the rate would
        add more than the scene's whole gas per orbit at ``inner_radius``, or
        the scene starts from ``initial_conditions``.
    """
    rate = values["supply_rate"]
    if rate.value == 0:
        return None
    if values["initial_conditions"] is not None:
        raise ValueError(f"accretion_disk.supply_rate ({rate}) places gas on the scene's own disk profile; with "
                         f"initial_conditions ({values['initial_conditions']!r}) set supply_rate = 0 solMass/yr")

    def length(name):
        return units.to_code(values[name], "length", name)

    r_out, r_fall = length("outer_radius"), length("infall_outer_radius")
    if not r_fall > r_out:
        raise ValueError(f"accretion_disk.infall_outer_radius ({values['infall_outer_radius']}) must exceed "
                         f"outer_radius ({values['outer_radius']}): supply_rate ({rate}) adds gas between them")
    gm = units.G * units.to_code(values["star_mass"], "mass", "star_mass")
    placement = DiskPlacement(r_out, r_fall, 1.0, values["surface_density_index"], values["sound_speed_index"],
                              values["aspect_ratio"], length("reference_radius"), gm, G=units.G,
                              taper=values["edge_taper"])
    r_max, z_max = placement.extent
    farthest = math.hypot(r_max, z_max)
    if not farthest < length("escape_radius"):
        far = units.to_physical(farthest, "length").to(values["escape_radius"].unit)
        raise ValueError(f"accretion_disk.escape_radius ({values['escape_radius']}) is inside the supplied gas: "
                         f"supply_rate ({rate}) places it out to {far:.4g} (infall_outer_radius "
                         f"{values['infall_outer_radius']} and its tapered edge); set escape_radius above that or "
                         f"infall_outer_radius lower")
    rate_code = units.to_code(rate, "mass_rate", "supply_rate")
    r_in = length("inner_radius")
    orbit = 2.0 * math.pi * math.sqrt(r_in ** 3 / gm)
    gas = particle_mass * values["n_particles"]
    if rate_code * orbit > gas:
        limit = units.to_physical(gas / orbit, "mass_rate").to(rate.unit)
        raise ValueError(f"accretion_disk.supply_rate ({rate}) adds more than the scene's whole gas "
                         f"({values['n_particles']} particles) per orbit at inner_radius: the particle number would "
                         f"grow by N every orbit; give at most {limit:.3g}, or more disk_mass per particle")
    charges = charge_rule(values, units)
    charge_unit = units.to_code(1.0 * u.C / u.kg, "charge_to_mass", "charge_to_mass") if charges else 1.0
    source = InfallSource(placement, values["infall_rotation"], values["seed"] + 2, charges=charges,
                          charge_unit=charge_unit, gamma=gamma)
    return MassSupply(source, rate=rate, particle_mass=units.to_physical(particle_mass, "mass"))

"""Charge-to-mass ratios of the particles: from a magnetisation, or region by region."""
import astropy.constants as const
import astropy.units as u
import numpy as np

from ...units import require_quantity
from .geometries import MagneticField

__all__ = ["charge_to_mass_for_magnetisation", "charge_to_mass_by_region"]


def charge_to_mass_for_magnetisation(magnetisation, central_mass, reference_radius, field_strength):
    """Charge-to-mass ratio that gives a dimensionless magnetisation ``omega_c / Omega_K`` at a radius.

    ``q/m = (omega_c / Omega_K) Omega_K(R0) / B`` with
    ``Omega_K(R0) = sqrt(G M / R0^3)``: a particle of this q/m at ``R0`` in a
    field of strength ``B`` gyrates ``magnetisation`` times per orbital radian.

    Parameters
    ----------
    magnetisation : float or array_like
        ``omega_c / Omega_K`` (dimensionless); its sign is the sign of the
        charge.  An array gives one ratio per entry (per particle or region).
    central_mass : Quantity [mass]
        ``M``.
    reference_radius : Quantity [length]
        ``R0``.
    field_strength : Quantity [magnetic field] or MagneticField
        ``B`` at ``R0``, or a preset field, whose ``reference_strength`` is used
        (for a toroidal field, ``|B0|``: the amplitude away from the midplane).

    Returns
    -------
    Quantity [C/kg]
        Same shape as ``magnetisation``.

    Examples
    --------
    >>> import astropy.units as u, diskjet
    >>> field = diskjet.ToroidalField(B0=1 * u.mG, reference_radius=1 * u.AU, scale_height=0.05 * u.AU)
    >>> qm = diskjet.charge_to_mass_for_magnetisation(100, 1 * u.M_sun, 1 * u.AU, field)
    >>> round(float((qm * 1 * u.mG).to_value(1 / u.yr)), 1)   # 100 x 2 pi per year
    628.3
    """
    m = np.asarray(require_quantity(magnetisation, "dimensionless", "magnetisation").to_value(
        u.dimensionless_unscaled), dtype=np.float64)
    mass = require_quantity(central_mass, "mass", "central_mass")
    r0 = require_quantity(reference_radius, "length", "reference_radius")
    if isinstance(field_strength, MagneticField):
        b = field_strength.reference_strength
    else:
        b = require_quantity(field_strength, "magnetic_field", "field_strength")
    if np.any(b.value == 0):
        raise ValueError("field_strength must be non-zero")
    omega_k = np.sqrt(const.G * mass / r0 ** 3)
    return (m * omega_k / abs(b)).to(u.C / u.kg)


def charge_to_mass_by_region(position, regions, default=0 * u.C / u.kg):
    """Per-particle charge-to-mass ratios set region by region.

    Parameters
    ----------
    position : Quantity [length], shape (N, 3)
        Particle positions (passed to callable selectors).
    regions : sequence of (selector, value)
        ``selector`` is a boolean array (N,) or a callable
        ``selector(position) -> bool array``; ``value`` a Quantity [C/kg],
        scalar or (N,).  Later regions override earlier ones where they overlap.
    default : Quantity [C/kg]
        Value outside every region (default 0: neutral).

    Returns
    -------
    Quantity [C/kg], shape (N,)

    Examples
    --------
    Charge only the disk's upper half:

    >>> import numpy as np, astropy.units as u, diskjet
    >>> pos = [[1, 0, 0.1], [1, 0, -0.1]] * u.AU
    >>> diskjet.charge_to_mass_by_region(pos, [(lambda p: p[:, 2] > 0, 1e-3 * u.C / u.kg)])
    <Quantity [0.001, 0.   ] C / kg>
    """
    position = require_quantity(position, "length", "position")
    if position.ndim != 2 or position.shape[1] != 3:
        raise ValueError(f"position must have shape (N, 3), got {position.shape}")
    n = position.shape[0]
    out = np.broadcast_to(require_quantity(default, "charge_to_mass", "default").to_value(u.C / u.kg), (n,)).copy()
    for k, entry in enumerate(regions):
        try:
            selector, value = entry
        except (TypeError, ValueError):
            raise ValueError(f"regions[{k}] must be a pair (selector, value), got {entry!r}") from None
        mask = np.asarray(selector(position) if callable(selector) else selector, dtype=bool)
        if mask.shape != (n,):
            raise ValueError(f"regions[{k}]: the selector must give a boolean array of shape ({n},), "
                             f"got shape {mask.shape}")
        v = require_quantity(value, "charge_to_mass", f"regions[{k}] value").to_value(u.C / u.kg)
        out[mask] = np.broadcast_to(v, (n,))[mask]
    return out * (u.C / u.kg)

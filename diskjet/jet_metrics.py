"""Does a snapshot hold a jet?  The four measured criteria of a collimated, fast bipolar jet from a surviving disk.

Everything is measured from the positions, velocities and masses of one
snapshot, relative to the star (its position and velocity), with ``R_in`` the
inner radius of the disk:

- **substantial and balanced**: the *outflow* is the gas with ``|z| > 2 R_in``
  moving away from the plane (``z v_z > 0``); its fraction of the gas mass in
  the snapshot is at least :data:`MIN_OUTFLOW_FRACTION`, and its northern
  (``z > 0``) and southern masses differ by at most :data:`MAX_IMBALANCE` of
  their mean;
- **collimated**: in each hemisphere, for the outflow in the slab
  ``10 R_in < |z| < 20 R_in``, the cylindrical radius ``R_50`` that holds half
  its mass is below ``tan(15 deg)`` times its mass-weighted mean height
  ``<|z|>`` (the *collimation ratio* ``R_50 / (tan(15 deg) <|z|>)`` is below 1);
- **fast**: in each hemisphere, that slab gas's mass-weighted axial speed
  ``<v_z sign(z)>`` is at least the Keplerian speed ``v_K(R_in) = sqrt(G M / R_in)``
  (rotation does not count);
- **from a disk that survives and accretes**: the disk (``|z| < jet_height``
  and bound to the star, ``|v|^2 / 2 - G M / r < 0``) holds at least half the
  mass it held at t = 0, and some gas has reached the star.

:func:`jet_criteria_code` works on plain float arrays in any consistent units
(``gm = G M`` in them); :func:`jet_criteria` takes astropy Quantities.  Both
return a :class:`JetCriteria`.  ``python -m benchmarks.bench_jet OUTDIR``
prints them for a run.
"""
import math
from dataclasses import dataclass

import astropy.constants as const
import astropy.units as u
import numpy as np

__all__ = ["JetCriteria", "jet_criteria", "jet_criteria_code", "outflow_mask", "disk_mask", "half_mass_radius",
           "MIN_OUTFLOW_FRACTION", "MAX_IMBALANCE", "MAX_HALF_ANGLE_DEG", "MIN_DISK_KEPT",
           "OUTFLOW_HEIGHT", "SLAB_LOWER", "SLAB_UPPER"]

#: the outflow starts at ``|z| = OUTFLOW_HEIGHT R_in``
OUTFLOW_HEIGHT = 2.0
#: the collimation and speed slab, ``SLAB_LOWER R_in < |z| < SLAB_UPPER R_in``
SLAB_LOWER, SLAB_UPPER = 10.0, 20.0
#: least outflow mass fraction of the gas
MIN_OUTFLOW_FRACTION = 0.05
#: largest ``|north - south| / mean(north, south)`` of the outflow masses
MAX_IMBALANCE = 0.10
#: ``R_50`` below ``tan(MAX_HALF_ANGLE_DEG) <|z|>`` in each hemisphere's slab [deg]
MAX_HALF_ANGLE_DEG = 15.0
#: least fraction of the initial disk mass that the disk keeps
MIN_DISK_KEPT = 0.5


@dataclass
class JetCriteria:
    """The measured criteria of one snapshot (units: those of the input, or solMass, AU, km/s for Quantities).

    Attributes
    ----------
    gas_mass : float
        Gas mass in the snapshot [mass].
    outflow_fraction : float
        Outflow mass over ``gas_mass`` (outflow: ``|z| > 2 R_in``, ``z v_z > 0``).
    mass_north, mass_south : float
        Outflow mass above and below the plane [mass].
    imbalance : float
        ``|mass_north - mass_south| / ((mass_north + mass_south) / 2)`` (NaN without outflow).
    slab_mass : dict
        ``{"north": m, "south": m}``: outflow mass in ``10 R_in < |z| < 20 R_in`` [mass].
    half_mass_radius : dict
        ``R_50`` of each hemisphere's slab gas [length] (NaN if the slab is empty).
    mean_height : dict
        Mass-weighted ``<|z|>`` of each slab [length] (NaN if empty).
    collimation : dict
        ``R_50 / (tan(15 deg) <|z|>)`` per hemisphere: below 1 is collimated (NaN if empty).
    half_angle_deg : dict
        ``atan(R_50 / <|z|>)`` per hemisphere [deg].
    axial_speed : dict
        Mass-weighted ``<v_z sign(z)>`` of each slab [velocity] (NaN if empty).
    keplerian_speed : float
        ``v_K(R_in) = sqrt(G M / R_in)`` [velocity].
    disk_mass : float
        Bound gas with ``|z| < jet_height`` [mass].
    initial_disk_mass : float or None
        The same at t = 0 [mass], if known.
    accreted_mass : float or None
        Gas mass accreted by the star so far [mass], if known.
    """

    gas_mass: float
    outflow_fraction: float
    mass_north: float
    mass_south: float
    imbalance: float
    slab_mass: dict
    half_mass_radius: dict
    mean_height: dict
    collimation: dict
    half_angle_deg: dict
    axial_speed: dict
    keplerian_speed: float
    disk_mass: float
    initial_disk_mass: float = None
    accreted_mass: float = None

    @property
    def axial_speed_ratio(self):
        """``<v_z sign(z)> / v_K(R_in)`` per hemisphere (dict)."""
        return {side: speed / self.keplerian_speed for side, speed in self.axial_speed.items()}

    @property
    def disk_kept(self):
        """``disk_mass / initial_disk_mass`` (None when the initial disk mass is not known)."""
        if self.initial_disk_mass is None or not self.initial_disk_mass > 0:
            return None
        return self.disk_mass / self.initial_disk_mass

    def passes(self):
        """Which criteria hold: ``{"substantial", "balanced", "collimated", "fast", "disk kept", "accretes"}``.

        A criterion that cannot be judged (an empty slab, an unknown initial
        disk mass or accreted mass) does not hold.  ``"collimated"`` and
        ``"fast"`` must hold in both hemispheres.
        """
        kept = self.disk_kept
        return {
            "substantial": bool(self.outflow_fraction >= MIN_OUTFLOW_FRACTION),
            "balanced": bool(self.imbalance <= MAX_IMBALANCE),
            "collimated": all(bool(c < 1.0) for c in self.collimation.values()),
            "fast": all(bool(r >= 1.0) for r in self.axial_speed_ratio.values()),
            "disk kept": bool(kept is not None and kept >= MIN_DISK_KEPT),
            "accretes": bool(self.accreted_mass is not None and self.accreted_mass > 0),
        }

    def all_pass(self):
        """True when every criterion of :meth:`passes` holds."""
        return all(self.passes().values())


def _relative(position, velocity, star_position, star_velocity):
    pos = np.asarray(position, dtype=np.float64)
    vel = np.asarray(velocity, dtype=np.float64)
    if pos.ndim != 2 or pos.shape[1] != 3:
        raise ValueError(f"position must have shape (N, 3), got {pos.shape}")
    if vel.shape != pos.shape:
        raise ValueError(f"velocity must have the shape of position {pos.shape}, got {vel.shape}")
    centre = np.zeros(3) if star_position is None else np.asarray(star_position, dtype=np.float64).reshape(3)
    moving = np.zeros(3) if star_velocity is None else np.asarray(star_velocity, dtype=np.float64).reshape(3)
    return pos - centre, vel - moving


def outflow_mask(position, velocity, inner_radius, star_position=None, star_velocity=None):
    """The outflow: ``|z| > 2 R_in`` and ``z v_z > 0``, z and v_z relative to the star.

    Parameters
    ----------
    position, velocity : float array (N, 3)
        Particle positions [length] and velocities [velocity], in consistent units.
    inner_radius : float
        ``R_in`` [length].
    star_position, star_velocity : float array (3,), optional
        The star's position and velocity (default: at rest at the origin).

    Returns
    -------
    bool array (N,)
    """
    dx, dv = _relative(position, velocity, star_position, star_velocity)
    return (np.abs(dx[:, 2]) > OUTFLOW_HEIGHT * inner_radius) & (dx[:, 2] * dv[:, 2] > 0.0)


def disk_mask(position, velocity, gm, jet_height, star_position=None, star_velocity=None):
    """The disk: ``|z| < jet_height`` and bound to the star, ``|v|^2 / 2 - G M / r < 0`` (relative to the star).

    Parameters
    ----------
    position, velocity : float array (N, 3)
        [length], [velocity].
    gm : float
        ``G M`` of the star [length velocity^2].
    jet_height : float
        [length].
    star_position, star_velocity : float array (3,), optional

    Returns
    -------
    bool array (N,)
    """
    dx, dv = _relative(position, velocity, star_position, star_velocity)
    r = np.sqrt(np.sum(dx * dx, axis=1))
    with np.errstate(divide="ignore"):
        energy = 0.5 * np.sum(dv * dv, axis=1) - gm / r
    return (np.abs(dx[:, 2]) < jet_height) & (energy < 0.0)


def half_mass_radius(radius, mass):
    """The radius that holds half the mass: the mass-weighted median of ``radius``.

    Each particle's mass is spread evenly about its radius in the cumulative
    mass (the midpoint rule of weighted percentiles), and the median is
    interpolated linearly between particles, so that two equal masses give the
    mean of their radii and a single one its own radius.

    Parameters
    ----------
    radius : float array (N,)
        Cylindrical radii [length].
    mass : float array (N,)
        Masses [mass], positive.

    Returns
    -------
    float
        [length]; NaN for an empty set.
    """
    radius = np.asarray(radius, dtype=np.float64)
    mass = np.asarray(mass, dtype=np.float64)
    if radius.size == 0:
        return math.nan
    order = np.argsort(radius, kind="stable")
    r, m = radius[order], mass[order]
    centres = (np.cumsum(m) - 0.5 * m) / m.sum()
    return float(np.interp(0.5, centres, r))


def jet_criteria_code(position, velocity, mass, inner_radius, gm, jet_height, star_position=None,
                      star_velocity=None, initial_disk_mass=None, accreted_mass=None):
    """The criteria of one snapshot, on plain arrays in consistent units.

    Parameters
    ----------
    position, velocity : float array (N, 3)
        Gas positions [length] and velocities [velocity].
    mass : float array (N,)
        Gas masses [mass].
    inner_radius : float
        ``R_in`` of the disk [length], > 0.
    gm : float
        ``G M`` of the star [length velocity^2], > 0.
    jet_height : float
        Height below which bound gas is disk [length], > 0.
    star_position, star_velocity : float array (3,), optional
        The star (default: at rest at the origin): z, v_z and R are measured from it.
    initial_disk_mass : float, optional
        The disk mass at t = 0 [mass] (for the "disk kept" criterion).
    accreted_mass : float, optional
        Mass the star has accreted [mass] (for the "accretes" criterion).

    Returns
    -------
    JetCriteria
    """
    for name, value in (("inner_radius", inner_radius), ("gm", gm), ("jet_height", jet_height)):
        if not (np.isfinite(value) and value > 0):
            raise ValueError(f"jet_criteria: {name} must be a positive finite number, got {value!r}")
    mass = np.asarray(mass, dtype=np.float64)
    dx, dv = _relative(position, velocity, star_position, star_velocity)
    if mass.shape != (dx.shape[0],):
        raise ValueError(f"mass must have shape ({dx.shape[0]},), got {mass.shape}")
    z, vz = dx[:, 2], dv[:, 2]
    outflow = outflow_mask(dx, dv, inner_radius)
    north, south = outflow & (z > 0.0), outflow & (z < 0.0)
    m_north, m_south = float(mass[north].sum()), float(mass[south].sum())
    gas = float(mass.sum())
    mean_ns = 0.5 * (m_north + m_south)
    cylindrical = np.hypot(dx[:, 0], dx[:, 1])
    tan_limit = math.tan(math.radians(MAX_HALF_ANGLE_DEG))
    height = np.abs(z)
    in_slab = (height > SLAB_LOWER * inner_radius) & (height < SLAB_UPPER * inner_radius)
    slab_mass, r50, z_mean, collimation, angle, speed = {}, {}, {}, {}, {}, {}
    for side, hemisphere in (("north", north), ("south", south)):
        chosen = hemisphere & in_slab
        m = mass[chosen]
        slab_mass[side] = float(m.sum())
        if m.size == 0:
            r50[side] = z_mean[side] = collimation[side] = angle[side] = speed[side] = math.nan
            continue
        r50[side] = half_mass_radius(cylindrical[chosen], m)
        z_mean[side] = float(np.sum(m * height[chosen]) / m.sum())
        collimation[side] = r50[side] / (tan_limit * z_mean[side])
        angle[side] = math.degrees(math.atan2(r50[side], z_mean[side]))
        speed[side] = float(np.sum(m * vz[chosen] * np.sign(z[chosen])) / m.sum())
    disk = disk_mask(dx, dv, gm, jet_height)
    return JetCriteria(
        gas_mass=gas,
        outflow_fraction=(m_north + m_south) / gas if gas > 0 else math.nan,
        mass_north=m_north, mass_south=m_south,
        imbalance=abs(m_north - m_south) / mean_ns if mean_ns > 0 else math.nan,
        slab_mass=slab_mass, half_mass_radius=r50, mean_height=z_mean, collimation=collimation,
        half_angle_deg=angle, axial_speed=speed,
        keplerian_speed=math.sqrt(gm / inner_radius),
        disk_mass=float(mass[disk].sum()),
        initial_disk_mass=None if initial_disk_mass is None else float(initial_disk_mass),
        accreted_mass=None if accreted_mass is None else float(accreted_mass),
    )


#: the units of :func:`jet_criteria`'s results
LENGTH, VELOCITY, MASS = u.AU, u.km / u.s, u.solMass


def _value(quantity, unit, name):
    if not isinstance(quantity, u.Quantity):
        raise TypeError(f"jet_criteria: {name} must be an astropy Quantity in units of {unit.physical_type}, "
                        f"got {type(quantity).__name__}")
    try:
        return quantity.to_value(unit)
    except u.UnitConversionError:
        raise u.UnitConversionError(f"jet_criteria: {name} must be a {unit.physical_type}, got {quantity.unit}") \
            from None


def jet_criteria(position, velocity, mass, inner_radius, star_mass, jet_height, star_position=None,
                 star_velocity=None, initial_disk_mass=None, accreted_mass=None):
    """The criteria of one snapshot from astropy Quantities (results in solMass, AU and km/s).

    Parameters
    ----------
    position : Quantity [length], shape (N, 3)
    velocity : Quantity [velocity], shape (N, 3)
    mass : Quantity [mass], shape (N,)
    inner_radius : Quantity [length]
        ``R_in`` of the disk.
    star_mass : Quantity [mass]
        ``M`` of the star (for ``v_K(R_in)`` and the binding energy).
    jet_height : Quantity [length]
        Height below which bound gas is disk.
    star_position : Quantity [length], shape (3,), optional
    star_velocity : Quantity [velocity], shape (3,), optional
    initial_disk_mass, accreted_mass : Quantity [mass], optional

    Returns
    -------
    JetCriteria
        Masses in solMass, lengths in AU, speeds in km/s.
    """
    gm = float((const.G * _value(star_mass, MASS, "star_mass") * MASS).to_value(LENGTH * VELOCITY ** 2))
    return jet_criteria_code(
        _value(position, LENGTH, "position"), _value(velocity, VELOCITY, "velocity"), _value(mass, MASS, "mass"),
        float(_value(inner_radius, LENGTH, "inner_radius")), gm, float(_value(jet_height, LENGTH, "jet_height")),
        star_position=None if star_position is None else _value(star_position, LENGTH, "star_position"),
        star_velocity=None if star_velocity is None else _value(star_velocity, VELOCITY, "star_velocity"),
        initial_disk_mass=None if initial_disk_mass is None else float(_value(initial_disk_mass, MASS,
                                                                              "initial_disk_mass")),
        accreted_mass=None if accreted_mass is None else float(_value(accreted_mass, MASS, "accreted_mass")))

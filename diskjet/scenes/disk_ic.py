"""Initial conditions of a gas disk around a central mass (code units, plain numpy).

The disk has a power-law surface density ``Sigma ~ R^-p`` between ``r_in`` and
``r_out`` with total mass ``disk_mass``; a locally isothermal sound speed
``c_s = h0 v_K(R0) (R/R0)^-q`` (``h0`` is the aspect ratio H/R at R0); the
vertical profile is the isothermal Gaussian ``rho ~ exp(-z^2 / 2 H^2)`` with
``H = c_s / Omega_K``.  The azimuthal velocity balances gravity, the
centrifugal force and the pressure gradient at every (R, z)::

    v_phi^2 = G M R^2 / (R^2 + z^2)^(3/2) + c_s^2 dlnP/dlnR,
    dlnP/dlnR = -(p + q + 3/2) + (3/2 - q) z^2 / H^2

(with self-gravity, ``M`` is the central mass plus the disk mass inside R).

Particles are placed on a randomly shifted Halton sequence (bases 2, 3, 5 for
the radial mass fraction, the vertical Gaussian quantile and the azimuth), a
low-discrepancy set with far less shot noise in the surface density than
independent random draws, reproducible from ``seed``.
"""
import math

import numpy as np

_Z_MAX = 4.0  # vertical cut in units of H (the mass beyond is below 1e-4)


def radical_inverse(indices, base):
    """Van der Corput radical inverse of integer ``indices`` in ``base`` (values in [0, 1))."""
    indices = np.asarray(indices, dtype=np.int64).copy()
    result = np.zeros(indices.shape)
    scale = 1.0 / base
    while np.any(indices > 0):
        result += (indices % base) * scale
        indices //= base
        scale /= base
    return result


def halton(n, seed=0):
    """``n`` points of a Cranley-Patterson shifted 3D Halton sequence in [0, 1)^3."""
    rng = np.random.default_rng(seed)
    shift = rng.random(3)
    index = np.arange(1, n + 1)
    points = np.column_stack([radical_inverse(index, base) for base in (2, 3, 5)])
    return (points + shift) % 1.0


def _inverse_normal(u):
    # inverse CDF of a Gaussian truncated at +-_Z_MAX, by interpolation on a fine table
    x = np.linspace(-_Z_MAX, _Z_MAX, 40001)
    cdf = 0.5 * (1.0 + np.array([math.erf(v / math.sqrt(2.0)) for v in x]))
    cdf = (cdf - cdf[0]) / (cdf[-1] - cdf[0])
    return np.interp(u, cdf, x)


def enclosed_disk_mass(radius, r_in, r_out, disk_mass, p):
    """Disk mass inside cylindrical radius R for Sigma ~ R^-p (code units)."""
    radius = np.clip(radius, r_in, r_out)
    if abs(p - 2.0) < 1e-12:
        return disk_mass * np.log(radius / r_in) / math.log(r_out / r_in)
    a = 2.0 - p
    return disk_mass * (radius ** a - r_in ** a) / (r_out ** a - r_in ** a)


def sample_radii(fraction, r_in, r_out, p):
    """Radii whose enclosed-mass fractions are ``fraction`` (inverse CDF of Sigma ~ R^-p)."""
    if abs(p - 2.0) < 1e-12:
        return r_in * (r_out / r_in) ** fraction
    a = 2.0 - p
    return (r_in ** a + fraction * (r_out ** a - r_in ** a)) ** (1.0 / a)


def disk_particles(n, r_in, r_out, disk_mass, p, q, aspect_ratio, r0, gm_central, G=1.0, self_gravity=False,
                   seed=0):
    """Positions, velocities, masses and the sound-speed law of a disk in equilibrium.

    Parameters
    ----------
    n : int
        Number of gas particles.
    r_in, r_out, r0 : float
        Inner and outer edge and reference radius (code lengths).
    disk_mass : float
        Total gas mass (code masses).
    p, q : float
        Power-law indices of the surface density and of the sound speed.
    aspect_ratio : float
        H/R at r0.
    gm_central : float
        G times the central mass (code units).
    G : float
        Gravitational constant in code units.
    self_gravity : bool
        Include the enclosed disk mass in the rotation curve.
    seed : int
        Seed of the random shift of the Halton sequence.

    Returns
    -------
    dict
        ``position`` (n, 3), ``velocity`` (n, 3), ``mass`` (n,), ``sound_speed_r0``
        (c_s at r0), ``scale_height`` (H of each particle) in code units.
    """
    u = halton(n, seed)
    radius = sample_radii(u[:, 0], r_in, r_out, p)
    omega0 = math.sqrt(gm_central / r0 ** 3)
    c0 = aspect_ratio * omega0 * r0
    c_s = c0 * (radius / r0) ** (-q)
    omega = np.sqrt(gm_central / radius ** 3)
    height = c_s / omega
    z = height * _inverse_normal(u[:, 1])
    phi = 2.0 * math.pi * u[:, 2]
    position = np.column_stack([radius * np.cos(phi), radius * np.sin(phi), z])
    gm = gm_central + (G * enclosed_disk_mass(radius, r_in, r_out, disk_mass, p) if self_gravity else 0.0)
    gravity = gm * radius ** 2 / (radius ** 2 + z ** 2) ** 1.5
    dlnp = -(p + q + 1.5) + (1.5 - q) * (z / height) ** 2
    v_phi = np.sqrt(np.maximum(gravity + c_s ** 2 * dlnp, 0.0))
    velocity = np.column_stack([-v_phi * np.sin(phi), v_phi * np.cos(phi), np.zeros(n)])
    return {
        "position": position,
        "velocity": velocity,
        "mass": np.full(n, disk_mass / n),
        "sound_speed_r0": c0,
        "scale_height": height,
    }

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
import functools
import math

import numpy as np

_Z_MAX = 4.0  # vertical cut in units of H (the mass beyond is below 1e-4)
_FEW = 16  # up to this many indices the radical inverse loops in Python: faster than array passes
_BLOCK = 1 << 15  # indices per block of the radical inverse's array passes


def radical_inverse(indices, base):
    """Van der Corput radical inverse of integer ``indices`` in ``base`` (values in [0, 1))."""
    indices = np.asarray(indices, dtype=np.int64).copy()
    if indices.size <= _FEW:
        # a few points (a mass supply's, every step): the same sums, digit by digit, in plain floats
        out = np.zeros(indices.shape)
        for k, index in enumerate(indices.flat):
            index, value, scale = int(index), 0.0, 1.0 / base
            while index > 0:
                value += (index % base) * scale
                index //= base
                scale /= base
            out.flat[k] = value
        return out
    # the same sums digit by digit, a block of indices at a time (its passes stay in the cache; the digits a
    # block runs out of would add zeros)
    result = np.empty(indices.shape)
    flat, out = indices.reshape(-1), result.reshape(-1)
    digits = np.empty(min(_BLOCK, flat.size), dtype=np.int64)
    for first in range(0, flat.size, _BLOCK):
        block = flat[first:first + _BLOCK]
        value = np.zeros(block.size)
        digit = digits[:block.size]
        scale = 1.0 / base
        while block.max(initial=0) > 0:
            np.remainder(block, base, out=digit)
            value += digit * scale
            block //= base
            scale /= base
        out[first:first + block.size] = value
    return result


def halton(n, seed=0):
    """``n`` points of a Cranley-Patterson shifted 3D Halton sequence in [0, 1)^3."""
    return halton_points(np.arange(1, n + 1), seed)


def halton_points(index, seed=0):
    """The points ``index`` (int, from 1) of the shifted 3D Halton sequence of :func:`halton`, in [0, 1)^3."""
    rng = np.random.default_rng(seed)
    shift = rng.random(3)
    index = np.asarray(index)
    points = np.empty(index.shape + (3,))
    for k, base in enumerate((2, 3, 5)):
        np.add(radical_inverse(index, base), shift[k], out=points[..., k])
    # (x + shift) % 1 for x + shift in [0, 2): subtracting 1 from those past 1 is exact
    np.subtract(points, 1.0, out=points, where=points >= 1.0)
    return points


def inverse_normal(u):
    """Inverse CDF of a standard Gaussian cut at 4 sigma (``_Z_MAX``): heights, in scale heights, of quantiles ``u``.

    Parameters
    ----------
    u : numpy.ndarray
        Quantiles in [0, 1].

    Returns
    -------
    numpy.ndarray
        Heights (dimensionless, in units of the scale height), by interpolation on a fine table.
    """
    x, cdf = _normal_table()
    return np.interp(u, cdf, x)


@functools.lru_cache(maxsize=1)
def _normal_table():
    # heights and the cut Gaussian's CDF at them, once per process (a mass supply places particles every step)
    x = np.linspace(-_Z_MAX, _Z_MAX, 40001)
    cdf = 0.5 * (1.0 + np.array([math.erf(v / math.sqrt(2.0)) for v in x]))
    cdf = (cdf - cdf[0]) / (cdf[-1] - cdf[0])
    x.flags.writeable = cdf.flags.writeable = False
    return x, cdf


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


def _tapered_profile(r_in, r_out, p, q, aspect_ratio, r0, taper):
    """Radius grid, Sigma shape and dlnSigma/dlnR of a power law with logistic edges of width taper * H."""
    def scale_height(radius):
        return aspect_ratio * r0 * (radius / r0) ** (1.5 - q)

    w_in, w_out = taper * scale_height(r_in), taper * scale_height(r_out)
    # inside r_in - 3 w_in the logistic is below 5%: cut there, since the innermost gas sets the time step
    lower = max(r_in - 3.0 * w_in, 0.5 * r_in)
    grid = np.linspace(lower, r_out + 6.0 * w_out, 8001)
    x_in = np.clip((grid - r_in) / w_in, -700, 700)
    x_out = np.clip((grid - r_out) / w_out, -700, 700)
    shape = grid ** -p / ((1.0 + np.exp(-x_in)) * (1.0 + np.exp(x_out)))
    # d ln(logistic)/d ln R, analytically
    slope = -p + grid / w_in / (1.0 + np.exp(x_in)) - grid / w_out / (1.0 + np.exp(-x_out))
    return grid, shape, slope


def disk_particles(n, r_in, r_out, disk_mass, p, q, aspect_ratio, r0, gm_central, G=1.0, self_gravity=False,
                   seed=0, taper=0.0):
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
    taper : float
        Width of smooth (logistic) edges in units of the local scale height:
        ``Sigma ~ R^-p / ((1 + exp(-(R - r_in)/w_in)) (1 + exp((R - r_out)/w_out)))``,
        ``w = taper H(edge)``.  A sharp edge (0) is not in pressure balance and
        sends a rarefaction into the disk; smooth edges are, since the
        rotation below includes the local slope of Sigma.

    Returns
    -------
    dict
        ``position`` (n, 3), ``velocity`` (n, 3), ``mass`` (n,), ``sound_speed_r0``
        (c_s at r0), ``scale_height`` (H of each particle) and ``density`` (the
        profile's gas density at each particle) in code units.
    """
    placed = DiskPlacement(r_in, r_out, disk_mass, p, q, aspect_ratio, r0, gm_central, G=G,
                           self_gravity=self_gravity, taper=taper).place(halton(n, seed))
    return {
        "position": placed["position"],
        "velocity": placed["velocity"],
        "mass": np.full(n, disk_mass / n),
        "sound_speed_r0": placed["sound_speed_r0"],
        "scale_height": placed["scale_height"],
        "density": placed["density"],
    }


class DiskPlacement:
    """Where and how fast the gas of the disk of :func:`disk_particles` is, at points of the unit cube.

    The profile (with tapered edges, a table of the enclosed mass) is made
    once; :meth:`place` maps points ``(radial mass fraction, vertical
    quantile, azimuth)`` to positions and equilibrium velocities.  A mass
    supply places its particles on the same profile, a few at a time.
    The parameters are those of :func:`disk_particles` (code units).
    """

    def __init__(self, r_in, r_out, disk_mass, p, q, aspect_ratio, r0, gm_central, G=1.0, self_gravity=False,
                 taper=0.0):
        self.r_in, self.r_out, self.disk_mass, self.p, self.q = r_in, r_out, disk_mass, p, q
        self.aspect_ratio, self.r0, self.gm_central, self.G = aspect_ratio, r0, gm_central, G
        self.self_gravity, self.taper = self_gravity, taper
        if taper > 0.0:
            grid, shape, slope_grid = _tapered_profile(r_in, r_out, p, q, aspect_ratio, r0, taper)
            dm = 2.0 * math.pi * grid * shape
            cdf = np.concatenate([[0.0], np.cumsum(0.5 * (dm[1:] + dm[:-1]) * np.diff(grid))])
            self._sigma_grid = disk_mass * shape / cdf[-1]
            cdf /= cdf[-1]
            self._grid, self._slope_grid, self._cdf = grid, slope_grid, cdf

    @property
    def extent(self):
        """The largest cylindrical radius and height [code length] at which gas is placed."""
        r_max = self._grid[-1] if self.taper > 0.0 else self.r_out
        return r_max, _Z_MAX * self.aspect_ratio * self.r0 * (r_max / self.r0) ** (1.5 - self.q)

    def surface_density(self, radius):
        """Sigma at cylindrical ``radius`` [code length] (code mass per code area): the profile the gas follows.

        Zero outside the radii where gas is placed (a power law's edges take
        its edge values within round-off of them, where sampled radii fall).
        """
        radius = np.asarray(radius, dtype=np.float64)
        if self.taper > 0.0:
            return np.interp(radius, self._grid, self._sigma_grid, left=0.0, right=0.0)
        p, r_in, r_out = self.p, self.r_in, self.r_out
        if abs(p - 2.0) < 1e-12:
            norm = 2.0 * math.pi * math.log(r_out / r_in)
        else:
            norm = 2.0 * math.pi * (r_out ** (2.0 - p) - r_in ** (2.0 - p)) / (2.0 - p)
        inside = (radius >= r_in * (1.0 - 1e-12)) & (radius <= r_out * (1.0 + 1e-12))
        return np.where(inside, self.disk_mass * np.clip(radius, r_in, r_out) ** -p / norm, 0.0)

    def density(self, radius, z, height):
        """Gas density of the profile [code density]: ``Sigma / (sqrt(2 pi) H) exp(-z^2 / 2 H^2)``.

        ``radius``, ``z``, ``height`` in code lengths (``height``: the scale
        height at ``radius``, as :meth:`place` returns it).
        """
        return (self.surface_density(radius) / (math.sqrt(2.0 * math.pi) * height)
                * np.exp(-0.5 * (z / height) ** 2))

    def place(self, u):
        """Positions, velocities and scale heights of the gas at points ``u`` (k, 3) of the unit cube.

        Returns
        -------
        dict
            ``position`` (k, 3), ``velocity`` (k, 3), ``scale_height`` (k,), ``radius`` (k,),
            ``density`` (k,: the profile's, :meth:`density`) and ``sound_speed_r0`` (c_s at r0),
            code units.
        """
        n = u.shape[0]
        p, q, r0, gm_central = self.p, self.q, self.r0, self.gm_central
        if self.taper > 0.0:
            grid, cdf = self._grid, self._cdf
            radius = np.interp(u[:, 0], cdf, grid)
            slope = np.interp(radius, grid, self._slope_grid)
            enclosed = self.disk_mass * np.interp(radius, grid, cdf)
        else:
            radius = sample_radii(u[:, 0], self.r_in, self.r_out, p)
            slope = np.full(n, -float(p))
            enclosed = enclosed_disk_mass(radius, self.r_in, self.r_out, self.disk_mass, p)
        omega0 = math.sqrt(gm_central / r0 ** 3)
        c0 = self.aspect_ratio * omega0 * r0
        c_s = c0 * (radius / r0) ** (-q)
        omega = np.sqrt(gm_central / radius ** 3)
        height = c_s / omega
        z = height * inverse_normal(u[:, 1])
        phi = 2.0 * math.pi * u[:, 2]
        position = np.column_stack([radius * np.cos(phi), radius * np.sin(phi), z])
        gm = gm_central + (self.G * enclosed if self.self_gravity else 0.0)
        gravity = gm * radius ** 2 / (radius ** 2 + z ** 2) ** 1.5
        dlnp = slope - q - 1.5 + (1.5 - q) * (z / height) ** 2
        v_phi = np.sqrt(np.maximum(gravity + c_s ** 2 * dlnp, 0.0))
        velocity = np.column_stack([-v_phi * np.sin(phi), v_phi * np.cos(phi), np.zeros(n)])
        return {"position": position, "velocity": velocity, "scale_height": height, "radius": radius,
                "density": self.density(radius, z, height), "sound_speed_r0": c0}

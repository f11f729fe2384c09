"""SPH column-density maps: each particle's mass spread over the pixels with the projected kernel.

The projected (line-of-sight integrated) M4 cubic spline
``F(q) = integral W(sqrt(q^2 + s^2)) ds`` is tabulated once; a particle
deposits ``m F(|x - x_i| / h_i) / sum F`` on the pixels within ``2 h_i``, with
the sum over the pixels it touches, so the map holds the particles' mass
exactly (column density = deposited mass / pixel area).  Particles smaller
than a pixel fall into the pixel that holds them.  The deposit is linear in
the deposited quantity, so ``m v`` (signed) deposits the same way and the map
of ``m v`` over the map of ``m`` is the mass-weighted mean velocity along the
line of sight.

Inclined views (:func:`column_density_inclined`) turn the positions about the
x axis through a centre and project along the turned z axis.  The kernel is
spherical, so the positions alone are turned; 0 is the face-on view (x, y)
and pi/2 the edge-on view (x, z).
"""
import math

import numpy as np
from numba import njit

_TABLE_SIZE = 257


def _projected_cubic_table():
    q = np.linspace(0.0, 2.0, _TABLE_SIZE)
    s = np.linspace(0.0, 2.0, 2001)
    r = np.sqrt(q[:, None] ** 2 + s[None, :] ** 2)
    w = np.where(r < 1.0, 1.0 - 1.5 * r ** 2 + 0.75 * r ** 3,
                 np.where(r < 2.0, 0.25 * (2.0 - r) ** 3, 0.0))
    return 2.0 * np.trapezoid(w, s, axis=1)  # the overall normalisation cancels in the deposit


PROJECTED_CUBIC = _projected_cubic_table()


@njit(cache=True)
def _projected(q, table):
    if q >= 2.0:
        return 0.0
    x = q / 2.0 * (table.size - 1)
    k = int(x)
    if k >= table.size - 1:
        return table[table.size - 1]
    f = x - k
    return (1.0 - f) * table[k] + f * table[k + 1]


@njit(cache=True)
def deposit(u, v, weights, h, u_min, v_min, pixel, n_u, n_v, table):
    """Sum per pixel (array ``(k, n_v, n_u)``) of the ``k`` quantities ``weights`` (k, N) of particles at ``(u, v)``.

    Each particle spreads each of its values over the pixels within ``2 h``
    in proportion to the projected kernel there, the same footprint for every
    quantity (mass, and momenta for mean velocities), computed once.
    ``pixel`` is the pixel size [code length]; pixel ``(j, i)`` covers
    ``u_min + i pixel .. u_min + (i + 1) pixel`` and likewise in ``v``.
    """
    n_quantities = weights.shape[0]
    image = np.zeros((n_quantities, n_v, n_u))
    footprint = np.empty(n_v * n_u)  # one particle's kernel values on the map's pixels
    for p in range(u.size):
        support = 2.0 * h[p]
        i0 = int(math.floor((u[p] - support - u_min) / pixel))
        i1 = int(math.floor((u[p] + support - u_min) / pixel))
        j0 = int(math.floor((v[p] - support - v_min) / pixel))
        j1 = int(math.floor((v[p] + support - v_min) / pixel))
        if i1 < 0 or j1 < 0 or i0 >= n_u or j0 >= n_v:
            continue
        inv_h = 1.0 / h[p]
        total = 0.0
        stored = 0
        for j in range(j0, j1 + 1):
            dv = v_min + (j + 0.5) * pixel - v[p]
            inside_v = 0 <= j < n_v
            for i in range(i0, i1 + 1):
                du = u_min + (i + 0.5) * pixel - u[p]
                value = _projected(math.sqrt(du * du + dv * dv) * inv_h, table)
                total += value
                if inside_v and 0 <= i < n_u:
                    footprint[stored] = value
                    stored += 1
        if total <= 0.0:  # smaller than a pixel: all of it into the pixel that holds it
            i = int(math.floor((u[p] - u_min) / pixel))
            j = int(math.floor((v[p] - v_min) / pixel))
            if 0 <= i < n_u and 0 <= j < n_v:
                for q in range(n_quantities):
                    image[q, j, i] += weights[q, p]
            continue
        for q in range(n_quantities):
            share = weights[q, p] / total
            k = 0
            for j in range(max(j0, 0), min(j1, n_v - 1) + 1):
                for i in range(max(i0, 0), min(i1, n_u - 1) + 1):
                    image[q, j, i] += share * footprint[k]
                    k += 1
    return image


def column_density(position, mass, smoothing_length, axes=(0, 1), extent=None, n_pixels=256):
    """Column density map (mass per area, the input's units) of particles seen along the third axis.

    Parameters
    ----------
    position : array (N, 3)
    mass : array (N,), or (k, N)
        What each particle deposits: its mass, or ``k`` quantities (mass,
        momenta ...) on the same footprints.
    smoothing_length : array (N,)
        Same length unit as ``position``.
    axes : (int, int)
        Components on the horizontal and vertical image axes (0, 1: face-on; 0, 2: edge-on).
    extent : (u_min, u_max, v_min, v_max), optional
        Default: a square about the origin holding 98% of the particles.
    n_pixels : int
        Pixels along the horizontal axis.

    Returns
    -------
    image : array (n_v, n_u), or (k, n_v, n_u)
        Deposit per area (for a mass, the column density).
    extent : tuple
    """
    position = np.asarray(position, dtype=np.float64)
    u = np.ascontiguousarray(position[:, axes[0]])
    v = np.ascontiguousarray(position[:, axes[1]])
    if extent is None:
        half = float(np.quantile(np.maximum(np.abs(u), np.abs(v)), 0.98)) if u.size else 1.0
        extent = (-half, half, -half, half)
    u_min, u_max, v_min, v_max = (float(x) for x in extent)
    pixel = (u_max - u_min) / n_pixels
    n_v = max(int(round((v_max - v_min) / pixel)), 1)
    weights = np.asarray(mass, np.float64)
    stacked = np.ascontiguousarray(weights.reshape(-1, u.size))
    image = deposit(u, v, stacked, np.asarray(smoothing_length, np.float64), u_min, v_min, pixel, n_pixels, n_v,
                    PROJECTED_CUBIC)
    image = image[0] if weights.ndim == 1 else image
    return image / pixel ** 2, (u_min, u_min + n_pixels * pixel, v_min, v_min + n_v * pixel)


def view_rotation(inclination):
    """Rotation matrix (3, 3) from simulation axes to the axes of a view inclined by ``inclination``.

    ``inclination`` (radians) is the angle between the line of sight and the z
    axis, turned about the x axis: row 0 is the image's horizontal axis (x),
    row 1 its vertical axis (``y cos i + z sin i``) and row 2 the line of sight
    (``-y sin i + z cos i``, pointing at the viewer).  0 gives the face-on
    (x, y) view, pi/2 the edge-on (x, z) view with the north pole up.
    Apply it to positions about a centre and to velocities alike:
    ``(position - centre) @ view_rotation(i).T``.
    """
    c, s = math.cos(inclination), math.sin(inclination)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, s], [0.0, -s, c]])


def column_density_inclined(position, mass, smoothing_length, inclination, centre=(0.0, 0.0, 0.0), extent=None,
                            n_pixels=256):
    """Column density map of particles seen at ``inclination`` from the z axis (see :func:`view_rotation`).

    Parameters
    ----------
    position : array (N, 3)
    mass : array (N,), or (k, N)
        What each particle deposits (as in :func:`column_density`).
    smoothing_length : array (N,)
        Same length unit as ``position``.
    inclination : float
        Radians from face-on (0) to edge-on (pi/2), turned about the x axis.
    centre : array (3,)
        Point the view turns about (the star); the image coordinates are
        relative to it.
    extent, n_pixels
        As in :func:`column_density`, in the image's coordinates.

    Returns
    -------
    image : array (n_v, n_u), or (k, n_v, n_u)
        Mass (deposit) per area, the input's units.
    extent : tuple
    """
    relative = np.asarray(position, dtype=np.float64) - np.asarray(centre, dtype=np.float64)
    turned = relative @ view_rotation(float(inclination)).T
    return column_density(turned, mass, smoothing_length, axes=(0, 1), extent=extent, n_pixels=n_pixels)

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
def deposit_mass(u, v, mass, h, u_min, v_min, pixel, n_u, n_v, table):
    """Mass per pixel (array ``(n_v, n_u)``) of particles at plane coordinates ``(u, v)``.

    ``pixel`` is the pixel size (code length); pixel ``(j, i)`` covers
    ``u_min + i pixel .. u_min + (i + 1) pixel`` and likewise in ``v``.
    """
    image = np.zeros((n_v, n_u))
    for p in range(mass.size):
        support = 2.0 * h[p]
        i0 = int(math.floor((u[p] - support - u_min) / pixel))
        i1 = int(math.floor((u[p] + support - u_min) / pixel))
        j0 = int(math.floor((v[p] - support - v_min) / pixel))
        j1 = int(math.floor((v[p] + support - v_min) / pixel))
        if i1 < 0 or j1 < 0 or i0 >= n_u or j0 >= n_v:
            continue
        total = 0.0
        for j in range(j0, j1 + 1):
            for i in range(i0, i1 + 1):
                du = u_min + (i + 0.5) * pixel - u[p]
                dv = v_min + (j + 0.5) * pixel - v[p]
                total += _projected(math.sqrt(du * du + dv * dv) / h[p], table)
        if total <= 0.0:  # smaller than a pixel: all of it into the pixel that holds it
            i = int(math.floor((u[p] - u_min) / pixel))
            j = int(math.floor((v[p] - v_min) / pixel))
            if 0 <= i < n_u and 0 <= j < n_v:
                image[j, i] += mass[p]
            continue
        for j in range(max(j0, 0), min(j1, n_v - 1) + 1):
            for i in range(max(i0, 0), min(i1, n_u - 1) + 1):
                du = u_min + (i + 0.5) * pixel - u[p]
                dv = v_min + (j + 0.5) * pixel - v[p]
                image[j, i] += mass[p] * _projected(math.sqrt(du * du + dv * dv) / h[p], table) / total
    return image


def column_density(position, mass, smoothing_length, axes=(0, 1), extent=None, n_pixels=256):
    """Column density map (mass per area, the input's units) of particles seen along the third axis.

    Parameters
    ----------
    position : array (N, 3)
    mass, smoothing_length : arrays (N,)
        Same length unit as ``position``.
    axes : (int, int)
        Components on the horizontal and vertical image axes (0, 1: face-on; 0, 2: edge-on).
    extent : (u_min, u_max, v_min, v_max), optional
        Default: a square about the origin holding 98% of the particles.
    n_pixels : int
        Pixels along the horizontal axis.

    Returns
    -------
    image : array (n_v, n_u)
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
    image = deposit_mass(u, v, np.asarray(mass, np.float64), np.asarray(smoothing_length, np.float64), u_min, v_min,
                         pixel, n_pixels, n_v, PROJECTED_CUBIC)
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
    mass, smoothing_length : arrays (N,)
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
    image : array (n_v, n_u)
        Mass per area, the input's units.
    extent : tuple
    """
    relative = np.asarray(position, dtype=np.float64) - np.asarray(centre, dtype=np.float64)
    turned = relative @ view_rotation(float(inclination)).T
    return column_density(turned, mass, smoothing_length, axes=(0, 1), extent=extent, n_pixels=n_pixels)

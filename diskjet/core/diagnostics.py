"""Disk and jet sums over the particles in one compiled pass (code units).

The regions, relative to the centre of mass ``centre`` and velocity
``centre_velocity`` of the central object(s):

- jet north / south: ``z > jet_height`` (``z < -jet_height``) and moving away
  from the midplane (``z v_z > 0``);
- disk: bound to the centre (``v^2/2 - G M / r < 0``) and ``|z| <= jet_height``;
- other: the rest.

Independently of the regions, the *slab gas* of each hemisphere is the gas
moving away from the midplane (``z v_z > 0``) with ``slab_lower < |z| <
slab_upper``, where the jet's collimation is measured.

Velocities are split about the z axis through the centre into the cylindrical
radial ``v_R``, the axial ``v_z`` and the rotation ``v_phi``; the *poloidal*
speed is ``sqrt(v_R^2 + v_z^2)``, rotation excluded.

:func:`disk_jet_sums` returns a vector of sums indexed by the constants below,
the disk's surface-density profile (mass per annulus), the region of each
particle (:data:`DISK`, :data:`NORTH`, :data:`SOUTH`, :data:`OTHER`) and the
slab of each particle (:data:`NO_SLAB`, :data:`SLAB_NORTH`, :data:`SLAB_SOUTH`).
"""
import math

import numpy as np
from numba import njit

DISK, NORTH, SOUTH, OTHER = 0, 1, 2, 3
NO_SLAB, SLAB_NORTH, SLAB_SOUTH = 0, 1, 2

# indices of the sums
MASS_DISK, MASS_NORTH, MASS_SOUTH, MASS_OTHER = 0, 1, 2, 3
FLUX_NORTH, FLUX_SOUTH = 4, 5            # sum m v_out over the flux slabs about z = +-flux_height
POWER = 6                                # sum m (v_R^2 + v_z^2)/2 v_out over both flux slabs, where v_out > 0
JET_MASS_AXIAL = 7                       # sum over jet particles of m v_z sign(z)
JET_AXIAL_MAX = 8                        # largest v_z sign(z) of the jet particles (0 without any)
JET_MASS_ANGLE = 9                       # sum over jet particles of m * angle from the z axis
RING_MASS, RING_MASS_Z2 = 10, 11         # disk particles within 20% of R0: m and m (z/R)^2
DISK_LZ = 12                             # z angular momentum of the disk about the centre
KINETIC = 13                             # gas kinetic energy in the frame of the run
MOMENTUM_X, MOMENTUM_Y, MOMENTUM_Z = 14, 15, 16
LZ = 17                                  # gas z angular momentum about the origin
THERMAL = 18                             # sum m u
JET_MASS_POLOIDAL = 19                   # sum over jet particles of m sqrt(v_R^2 + v_z^2)
JET_MASS_UNBOUND = 20                    # jet mass with v^2/2 - G M / r + enthalpy > 0
SLAB_MASS_NORTH, SLAB_MASS_SOUTH = 21, 22            # slab gas mass
SLAB_MASS_HEIGHT_NORTH, SLAB_MASS_HEIGHT_SOUTH = 23, 24  # sum m |z| of the slab gas
N_SUMS = 25


@njit(cache=True)
def disk_jet_sums(position, velocity, mass, internal_energy, enthalpy, centre, centre_velocity, gm, jet_height,
                  flux_height, slab, slab_lower, slab_upper, reference_radius, radius_edges):
    """Sums (length :data:`N_SUMS`), annulus masses of the disk, regions and slabs of the particles.

    ``internal_energy`` and ``enthalpy`` are per unit mass (code units);
    ``slab`` is the thickness of the flux slabs about ``z = +-flux_height``;
    ``radius_edges`` must be increasing.  Returns ``(sums, annulus_mass,
    region, slab_side)`` with ``annulus_mass`` of length ``len(radius_edges) - 1``.
    """
    n = mass.size
    sums = np.zeros(N_SUMS)
    annulus_mass = np.zeros(radius_edges.size - 1)
    region = np.empty(n, dtype=np.int8)
    slab_side = np.zeros(n, dtype=np.int8)
    for i in range(n):
        m = mass[i]
        x = position[i, 0] - centre[0]
        y = position[i, 1] - centre[1]
        z = position[i, 2] - centre[2]
        vx = velocity[i, 0] - centre_velocity[0]
        vy = velocity[i, 1] - centre_velocity[1]
        vz = velocity[i, 2] - centre_velocity[2]
        r = math.sqrt(x * x + y * y + z * z)
        radius = math.sqrt(x * x + y * y)
        speed2 = vx * vx + vy * vy + vz * vz
        v_radial = (x * vx + y * vy) / radius if radius > 0.0 else 0.0
        poloidal2 = v_radial * v_radial + vz * vz
        potential = -gm / max(r, 1e-300)
        away = z * vz > 0.0
        if z > jet_height and away:
            kind = NORTH
        elif z < -jet_height and away:
            kind = SOUTH
        elif abs(z) <= jet_height and 0.5 * speed2 + potential < 0.0:
            kind = DISK
        else:
            kind = OTHER
        region[i] = kind
        sums[MASS_DISK + kind] += m
        v_out = vz if z >= 0.0 else -vz
        if abs(z - flux_height) < 0.5 * slab:
            sums[FLUX_NORTH] += m * v_out
            if v_out > 0.0:
                sums[POWER] += 0.5 * m * poloidal2 * v_out
        elif abs(z + flux_height) < 0.5 * slab:
            sums[FLUX_SOUTH] += m * v_out
            if v_out > 0.0:
                sums[POWER] += 0.5 * m * poloidal2 * v_out
        if away and slab_lower < abs(z) < slab_upper:
            side = SLAB_NORTH if z > 0.0 else SLAB_SOUTH
            slab_side[i] = side
            sums[SLAB_MASS_NORTH + side - SLAB_NORTH] += m
            sums[SLAB_MASS_HEIGHT_NORTH + side - SLAB_NORTH] += m * abs(z)
        if kind == NORTH or kind == SOUTH:
            sums[JET_MASS_AXIAL] += m * v_out
            sums[JET_AXIAL_MAX] = max(sums[JET_AXIAL_MAX], v_out)
            sums[JET_MASS_POLOIDAL] += m * math.sqrt(poloidal2)
            sums[JET_MASS_ANGLE] += m * math.atan2(radius, abs(z))
            if 0.5 * speed2 + potential + enthalpy[i] > 0.0:
                sums[JET_MASS_UNBOUND] += m
        elif kind == DISK:
            sums[DISK_LZ] += m * (x * vy - y * vx)
            if abs(radius / reference_radius - 1.0) < 0.2:
                ratio = z / max(radius, 1e-300)
                sums[RING_MASS] += m
                sums[RING_MASS_Z2] += m * ratio * ratio
            k = np.searchsorted(radius_edges, radius, side="right") - 1
            if 0 <= k < annulus_mass.size:
                annulus_mass[k] += m
        ux, uy, uz = velocity[i, 0], velocity[i, 1], velocity[i, 2]
        sums[KINETIC] += 0.5 * m * (ux * ux + uy * uy + uz * uz)
        sums[MOMENTUM_X] += m * ux
        sums[MOMENTUM_Y] += m * uy
        sums[MOMENTUM_Z] += m * uz
        sums[LZ] += m * (position[i, 0] * uy - position[i, 1] * ux)
        sums[THERMAL] += m * internal_energy[i]
    return sums, annulus_mass, region, slab_side

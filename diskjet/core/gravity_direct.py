"""Self-gravity by direct summation in code units, and the potential energy of a self-gravity pass.

Every function takes plain float64 arrays in code units and the code value of
``G``; the softened pair laws (and the grad-h term of adaptive softening) are
those of :mod:`diskjet.core.softening`.  The O(N^2) sum is exact: the reference
for the Barnes-Hut walk of :mod:`diskjet.core.gravity_tree`, and the method of
small sets.
"""
import math

from numba import njit, prange

from .softening import add_pair, grad_h_pair, self_potential, softened_pair


@njit(parallel=True, error_model="numpy", cache=True)
def direct_gravity(targets, pos, mass, soft, mode, eps, G, zeta_omega, acc, pot):
    """Exact O(N^2) self-gravity of the ``targets`` from all particles.

    Parameters
    ----------
    targets : int64 array
        Particles that receive forces.
    pos, mass : (N, 3), (N,) arrays
        Positions [length] and masses [mass].
    soft : (N,) array
        Smoothing length of each particle [length] (kernel modes; unused otherwise).
    mode : int
        Kernel id, ``PLUMMER`` or ``NEWTON``.
    eps : float
        Plummer length [length].
    G : float
        Gravitational constant in code units.
    zeta_omega : array
        ``zeta/Omega`` per particle for the grad-h term [length^3/mass]; size 0 turns it off.
    acc : (N, 3) array
        ``a`` is *added* for the targets [length/time^2].
    pot : (N,) array
        Overwritten with the specific potential of the targets (self term included
        in kernel modes when ``zeta_omega`` is given) [length^2/time^2].
    """
    n = pos.shape[0]
    correct = zeta_omega.size == n
    for t in prange(targets.size):
        i = targets[t]
        xi = pos[i, 0]
        yi = pos[i, 1]
        zi = pos[i, 2]
        h_i = soft[i] if mode >= 0 else 0.0
        zo_i = zeta_omega[i] if correct else 0.0
        sums = (0.0, 0.0, 0.0, 0.0)
        for j in range(n):
            dx = xi - pos[j, 0]
            dy = yi - pos[j, 1]
            dz = zi - pos[j, 2]
            r2 = dx * dx + dy * dy + dz * dz
            if r2 == 0.0:
                continue
            h_j = soft[j] if mode >= 0 else 0.0
            g, p = softened_pair(mode, r2, h_i, h_j, eps)
            m = mass[j]
            if correct:
                g += grad_h_pair(mode, math.sqrt(r2), h_i, h_j, zo_i, zeta_omega[j])
            sums = add_pair(sums, m, g, p, dx, dy, dz)
        ax, ay, az, phi = sums
        if correct:
            phi += mass[i] * self_potential(mode, h_i)
        acc[i, 0] += G * ax
        acc[i, 1] += G * ay
        acc[i, 2] += G * az
        pot[i] = G * phi


@njit(cache=True)
def potential_energy(mass, pot):
    """``1/2 sum_i m_i pot_i`` (energy, code units) of a specific potential from a self-gravity pass.

    A serial sum: one pass of two loads per particle, faster than waking threads, and reproducible.
    """
    e = 0.0
    for i in range(mass.size):
        e += mass[i] * pot[i]
    return 0.5 * e

"""Density and smoothing length, solved together per particle (Price 2012, sec. 2.4).

For each active particle ``i`` the pass finds ``h_i`` such that

    rho_i = sum_j m_j W(r_ij, h_i)    and    rho_i = m_i (h_fact / h_i)^3

by Newton-Raphson on ``f(h) = rho_sum(h) - m_i (h_fact/h)^3`` with a bisection
fallback, and returns the grad-h term

    Omega_i = 1 + h_i / (3 rho_i) sum_j m_j dW_ij(h_i)/dh_i

and the velocity divergence ``div v_i = -1/(Omega_i rho_i) sum_j m_j v_ij . grad_i W_ij(h_i)``
used by the viscosity switch.  Neighbours are gathered once into a per-chunk
buffer with a margin, so the Newton iterations reuse them.

Code units throughout.
"""
import numpy as np
from numba import njit, prange

from .kernels import kernel_dwdh, kernel_dwdr, kernel_w
from .tree import gather, min_image

#: relative margin of the neighbour cache radius over the current support radius
_CACHE_MARGIN = 1.15
#: particles per parallel chunk (one buffer allocation per chunk)
CHUNK = 64

STATUS_OK = 0
STATUS_NOT_CONVERGED = 1


@njit(inline="always", cache=True)
def _sums(kernel, h, support, idx, r2, nfound, mass):
    rho = 0.0
    drho_dh = 0.0
    rsup2 = (support * h) ** 2
    for k in range(nfound):
        if r2[k] < rsup2:
            r = np.sqrt(r2[k])
            m = mass[idx[k]]
            rho += m * kernel_w(kernel, r, h)
            drho_dh += m * kernel_dwdh(kernel, r, h)
    return rho, drho_dh


@njit(parallel=True, cache=True)
def density_pass(active, pos, vel, mass, h, kernel, support, h_fact, tolerance, max_iterations,
                 start, count, nxt, lower, upper, period,
                 rho, omega, div_v, n_neighbours, status):
    """Update ``h``, ``rho``, ``omega``, ``div_v`` and ``n_neighbours`` of the active particles in place.

    ``status[i]`` is set to ``STATUS_NOT_CONVERGED`` for a particle whose
    smoothing length could not be found; the caller raises with its id.
    """
    n_active = active.size
    n_chunks = (n_active + CHUNK - 1) // CHUNK
    for chunk in prange(n_chunks):
        cap = 256
        idx = np.empty(cap, dtype=np.int64)
        r2 = np.empty(cap)
        for a in range(chunk * CHUNK, min((chunk + 1) * CHUNK, n_active)):
            i = active[a]
            m_i = mass[i]
            hi = h[i]
            cache_radius = _CACHE_MARGIN * support * hi
            nfound = gather(i, cache_radius, pos, start, count, nxt, lower, upper, period, idx, r2)
            while nfound > cap:
                cap = 2 * nfound
                idx = np.empty(cap, dtype=np.int64)
                r2 = np.empty(cap)
                nfound = gather(i, cache_radius, pos, start, count, nxt, lower, upper, period, idx, r2)
            converged = False
            # Newton-Raphson with steps limited to a factor 2 either way
            for it in range(max_iterations):
                if support * hi > cache_radius:
                    cache_radius = _CACHE_MARGIN * support * hi
                    nfound = gather(i, cache_radius, pos, start, count, nxt, lower, upper, period, idx, r2)
                    while nfound > cap:
                        cap = 2 * nfound
                        idx = np.empty(cap, dtype=np.int64)
                        r2 = np.empty(cap)
                        nfound = gather(i, cache_radius, pos, start, count, nxt, lower, upper, period, idx, r2)
                rho_sum, drho_dh = _sums(kernel, hi, support, idx, r2, nfound, mass)
                rho_h = m_i * (h_fact / hi) ** 3
                f = rho_sum - rho_h
                df = drho_dh + 3.0 * rho_h / hi
                if df > 0.0:
                    h_new = hi - f / df
                else:
                    h_new = 2.0 * hi if f < 0.0 else 0.5 * hi
                h_new = min(max(h_new, 0.5 * hi), 2.0 * hi)
                if abs(h_new - hi) < tolerance * hi:
                    hi = h_new
                    converged = True
                    break
                hi = h_new
            if not converged:
                # bisection on f(h), which is negative for small h and positive for large h
                h_lo = hi
                h_hi = hi
                for expand in range(200):
                    rho_sum, drho_dh = _sums(kernel, h_lo, support, idx, r2, nfound, mass)
                    if rho_sum - m_i * (h_fact / h_lo) ** 3 < 0.0:
                        break
                    h_lo *= 0.5
                for expand in range(200):
                    if support * h_hi > cache_radius:
                        cache_radius = _CACHE_MARGIN * support * h_hi
                        nfound = gather(i, cache_radius, pos, start, count, nxt, lower, upper, period, idx, r2)
                        while nfound > cap:
                            cap = 2 * nfound
                            idx = np.empty(cap, dtype=np.int64)
                            r2 = np.empty(cap)
                            nfound = gather(i, cache_radius, pos, start, count, nxt, lower, upper, period, idx,
                                            r2)
                    rho_sum, drho_dh = _sums(kernel, h_hi, support, idx, r2, nfound, mass)
                    if rho_sum - m_i * (h_fact / h_hi) ** 3 > 0.0:
                        break
                    h_hi *= 2.0
                for bis in range(200):
                    hm = 0.5 * (h_lo + h_hi)
                    rho_sum, drho_dh = _sums(kernel, hm, support, idx, r2, nfound, mass)
                    if rho_sum - m_i * (h_fact / hm) ** 3 < 0.0:
                        h_lo = hm
                    else:
                        h_hi = hm
                    if h_hi - h_lo < tolerance * h_lo:
                        converged = True
                        break
                hi = 0.5 * (h_lo + h_hi)
            status[i] = 0 if converged else STATUS_NOT_CONVERGED
            # final sums at the converged h
            rsup = support * hi
            rsup2 = rsup * rsup
            rho_sum = 0.0
            drho_dh = 0.0
            dv = 0.0
            nn = 0
            for k in range(nfound):
                if r2[k] < rsup2:
                    j = idx[k]
                    r = np.sqrt(r2[k])
                    m = mass[j]
                    rho_sum += m * kernel_w(kernel, r, hi)
                    drho_dh += m * kernel_dwdh(kernel, r, hi)
                    nn += 1
                    if r > 0.0:
                        dx = min_image(pos[i, 0] - pos[j, 0], period[0])
                        dy = min_image(pos[i, 1] - pos[j, 1], period[1])
                        dz = min_image(pos[i, 2] - pos[j, 2], period[2])
                        vr = ((vel[i, 0] - vel[j, 0]) * dx + (vel[i, 1] - vel[j, 1]) * dy
                              + (vel[i, 2] - vel[j, 2]) * dz)
                        dv += m * vr * kernel_dwdr(kernel, r, hi) / r
            h[i] = hi
            rho[i] = rho_sum
            om = 1.0 + hi / (3.0 * rho_sum) * drho_dh
            omega[i] = om
            div_v[i] = -dv / (om * rho_sum)
            n_neighbours[i] = nn


@njit(cache=True)
def estimate_smoothing_length(mass, h_fact, start, count, nxt, lower, upper, out):
    """First guess of h from the tree's leaves: ``h_fact (m / rho_leaf)^(1/3)``.

    ``rho_leaf`` is the leaf's mass over the volume of its box (each side at
    least the mean spacing, so flat or single-particle leaves stay finite).
    The Newton iteration then only has to correct a factor of order unity.
    """
    n_nodes = start.size
    for node in range(n_nodes):
        if nxt[node] != node + 1:
            continue
        s = start[node]
        c = count[node]
        side = np.empty(3)
        for k in range(3):
            side[k] = upper[node, k] - lower[node, k]
        longest = max(side[0], max(side[1], side[2]))
        floor = longest / max(c, 1) ** (1.0 / 3.0)
        if floor == 0.0:
            floor = 1.0
        volume = 1.0
        for k in range(3):
            volume *= max(side[k], floor)
        m_leaf = 0.0
        for j in range(s, s + c):
            m_leaf += mass[j]
        rho_leaf = m_leaf / volume
        for j in range(s, s + c):
            out[j] = h_fact * (mass[j] / rho_leaf) ** (1.0 / 3.0)

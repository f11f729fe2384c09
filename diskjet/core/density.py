"""Density and smoothing length, solved together per particle (Price 2012, sec. 2.4).

For each active particle ``i`` the pass finds ``h_i`` such that

    rho_i = sum_j m_j W(r_ij, h_i)    and    rho_i = m_i (h_fact / h_i)^3

by Newton-Raphson on ``f(h) = rho_sum(h) - m_i (h_fact/h)^3`` with a bisection
fallback (it converges for every particle or reports it), and returns the grad-h term

    Omega_i = 1 + h_i / (3 rho_i) sum_j m_j dW_ij(h_i)/dh_i

and the velocity divergence ``div v_i = -1/(Omega_i rho_i) sum_j m_j v_ij . grad_i W_ij(h_i)``
used by the viscosity switch.  The tree is walked once per leaf: the walk
collects candidates for all particles of the leaf (with a margin on the
support radius), each particle filters its own neighbour list from them, and
the Newton iterations reuse that list.

Code units throughout.
"""
import numpy as np
from numba import njit, prange

from .kernels import shape
from .softening import dphi_dh_shape
from .ranges import run_ranges
from .tree import active_box, axis_period, candidate_buffers, gather, gather_leaf_grown, min_image, node_centre

#: relative margin of the neighbour cache radius over the current support radius
_CACHE_MARGIN = 1.05
#: leaves per parallel chunk (one set of buffers per chunk)
LEAF_CHUNK = 4
#: initial capacity of the per-leaf candidate buffers (they grow as needed)
LEAF_CANDIDATES = 512
# columns of the per-leaf candidate table of density_pass (mass and velocity of each candidate)
_C_MASS, _C_VX, _C_VY, _C_VZ = range(4)

STATUS_OK = 0
STATUS_NOT_CONVERGED = 1


@njit(cache=True)
def _sums(kernel, h, support, idx, r2, nfound, mass):
    # not inlined: the smoothing-length solve calls it at five places, and runs only where the leaf's
    # candidates do not hold the neighbours
    rho = 0.0
    drho_dh = 0.0
    rsup2 = (support * h) ** 2
    inv_h = 1.0 / h
    for k in range(nfound):
        if r2[k] < rsup2:
            m = mass[idx[k]]
            q = np.sqrt(r2[k]) * inv_h
            f, df = shape(kernel, q)
            rho += m * f
            drho_dh -= m * (3.0 * f + q * df)
    inv_h3 = inv_h * inv_h * inv_h
    return rho * inv_h3, drho_dh * inv_h3 * inv_h


@njit(inline="always", cache=True)
def _sums_and_divergence(i, kernel, h, support, idx, r2, nfound, mass, pos, vel, period):
    # density, dRho/dh, the divergence sum and the neighbour count in one loop
    rho = 0.0
    drho_dh = 0.0
    dv = 0.0
    nn = 0
    rsup2 = (support * h) ** 2
    inv_h = 1.0 / h
    for k in range(nfound):
        if r2[k] < rsup2:
            j = idx[k]
            m = mass[j]
            r = np.sqrt(r2[k])
            q = r * inv_h
            f, df = shape(kernel, q)
            rho += m * f
            drho_dh -= m * (3.0 * f + q * df)
            nn += 1
            if r > 0.0:
                dx = min_image(pos[i, 0] - pos[j, 0], axis_period(period, 0))
                dy = min_image(pos[i, 1] - pos[j, 1], axis_period(period, 1))
                dz = min_image(pos[i, 2] - pos[j, 2], axis_period(period, 2))
                vr = (vel[i, 0] - vel[j, 0]) * dx + (vel[i, 1] - vel[j, 1]) * dy + (vel[i, 2] - vel[j, 2]) * dz
                dv += m * vr * df / r
    # the kernel's powers of 1/h once per particle, not per pair
    inv_h3 = inv_h * inv_h * inv_h
    inv_h4 = inv_h3 * inv_h
    return rho * inv_h3, drho_dh * inv_h4, dv * inv_h4, nn


@njit(inline="always", cache=True)
def _sums_and_divergence_leaf(kernel, h, support, kidx, r2, nfound, xi, yi, zi, vxi, vyi, vzi, cand_dx, cand):
    # as _sums_and_divergence, for neighbours given as rows k of the leaf's candidate table (offsets from
    # the leaf centre, velocities and masses stored contiguously by the leaf's gather)
    rho = 0.0
    drho_dh = 0.0
    dv = 0.0
    nn = 0
    rsup2 = (support * h) ** 2
    inv_h = 1.0 / h
    for n in range(nfound):
        # no branch: every kernel shape is zero beyond its support, and df = 0 at r = 0 (i itself)
        k = kidx[n]
        m = cand[k, _C_MASS]
        r = np.sqrt(r2[n])
        q = r * inv_h
        f, df = shape(kernel, q)
        rho += m * f
        drho_dh -= m * (3.0 * f + q * df)
        nn += r2[n] < rsup2
        vr = ((vxi - cand[k, _C_VX]) * (xi - cand_dx[0, k]) + (vyi - cand[k, _C_VY]) * (yi - cand_dx[1, k])
              + (vzi - cand[k, _C_VZ]) * (zi - cand_dx[2, k]))
        dv += m * vr * df / max(r, 1e-300)
    inv_h3 = inv_h * inv_h * inv_h
    inv_h4 = inv_h3 * inv_h
    return rho * inv_h3, drho_dh * inv_h4, dv * inv_h4, nn


@njit(cache=True)
def _within(n_cand, cand_idx, d2, c2, idx, kidx, r2):
    # the candidates with d2 < c2 into idx (particle), kidx (row of the leaf's table) and r2; without a
    # branch: most candidates of a leaf are outside one particle's reach.  Not inlined by Numba: its counter,
    # inlined, reached _solve_h as a literal 0 as well as an int64, which compiled that twice (LLVM inlines it)
    nfound = 0
    for k in range(n_cand):
        idx[nfound] = cand_idx[k]
        kidx[nfound] = k
        r2[nfound] = d2[k]
        nfound += d2[k] < c2
    return nfound


@njit(inline="always", cache=True)
def _zeta_omega(soft_mode, h, rho, omega, r2, nfound, masses, rows):
    # zeta_i / Omega_i of adaptive kernel softening (Price & Monaghan 2007), zeta_i =
    # -h_i/(3 rho_i) sum_j m_j dphi(r_ij, h_i)/dh_i over the neighbours (i itself included);
    # neighbour n has mass masses[rows[n]] and squared distance r2[n]
    inv_h = 1.0 / h
    total = 0.0
    for n in range(nfound):
        total += masses[rows[n]] * dphi_dh_shape(soft_mode, np.sqrt(r2[n]) * inv_h)
    return -h / (3.0 * rho) * total * inv_h * inv_h / omega


@njit(inline="always", cache=True)
def _leaf_buffers(cap):
    # per-candidate work arrays of density_pass: neighbour ids, their rows of the leaf's table, squared
    # distances (of the neighbours, of every candidate) and the table itself
    return (np.empty(cap, dtype=np.int64), np.empty(cap, dtype=np.int64), np.empty(cap), np.empty(cap),
            np.empty((cap, 4)))


@njit(cache=True)
def _regather(i, radius, pos, tree, idx, r2):
    # per-particle search when a smoothing length outgrows the leaf's candidate list (tree: Tree.arrays)
    start, count, nxt, lower, upper, rmax, period = tree
    nfound = gather(i, radius, pos, start, count, nxt, lower, upper, period, idx, r2)
    if nfound > idx.size:
        idx = np.empty(2 * nfound, dtype=np.int64)
        r2 = np.empty(2 * nfound)
        nfound = gather(i, radius, pos, start, count, nxt, lower, upper, period, idx, r2)
    return nfound, idx, r2


@njit(cache=True)
def _solve_h(i, h_start, m_i, h_solve, pos, mass, tree, idx, r2, nfound, cache_radius):
    """Newton-Raphson (then bisection) for h_i.

    ``h_solve`` and ``tree`` are those of :func:`density_pass`.  Returns
    ``(h, converged, rho_sum, drho_dh, idx, r2, nfound)`` with the sums at the returned h.
    """
    kernel, support, h_fact, tolerance, max_iterations = h_solve
    hi = h_start
    for it in range(max_iterations):
        if support * hi > cache_radius:
            cache_radius = _CACHE_MARGIN * support * hi
            nfound, idx, r2 = _regather(i, cache_radius, pos, tree, idx, r2)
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
            # keep hi: the sums just computed belong to it
            return hi, True, rho_sum, drho_dh, idx, r2, nfound
        hi = h_new
    # bisection on f(h), negative for small h and positive for large h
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
            nfound, idx, r2 = _regather(i, cache_radius, pos, tree, idx, r2)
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
            break
    hm = 0.5 * (h_lo + h_hi)
    rho_sum, drho_dh = _sums(kernel, hm, support, idx, r2, nfound, mass)
    return hm, h_hi - h_lo < tolerance * h_lo, rho_sum, drho_dh, idx, r2, nfound


@njit(nogil=True, error_model="numpy", cache=True)
def density_leaves(first, last, leaves, active, some, want_zeta, pos, vel, mass, h, h_solve, tree, rho, omega, div_v,
                   n_neighbours, status, zeta_omega):
    """:func:`density_pass` for the leaves ``leaves[first:last]`` (one thread's chunk; the arguments are its own).

    ``some`` says whether ``active`` picks the particles (else every
    particle of the leaves is updated) and ``want_zeta`` whether
    ``zeta_omega`` is filled.  Compiled on its own and called by address from
    the pass's parallel loop (:mod:`diskjet.core.ranges`).
    """
    kernel, support, h_fact, tolerance, max_iterations = h_solve
    start, count, nxt, lower, upper, rmax, period = tree
    cap = LEAF_CANDIDATES
    cand_idx, cand_dx = candidate_buffers(cap)
    idx, kidx, r2, d2, cand = _leaf_buffers(cap)
    box = np.empty((2, 3))
    for li in range(first, last):
        leaf = leaves[li]
        reach = _CACHE_MARGIN * rmax[leaf]
        # the candidates within reach of the particles updated, not of the whole leaf (block steps); the
        # reach stays the leaf's, which bounds the smoothing-length solve on these candidates below (so the
        # radius active_box returns is not needed, and h stands in for the radii)
        active_box(leaf, active, pos, h, start, count, lower, upper, rmax, box)
        n_cand, cand_idx, cand_dx = gather_leaf_grown(leaf, reach, False, pos, h, start, count, nxt, lower, upper,
                                                      rmax, period, cand_idx, cand_dx, box)
        if cand_idx.size > cap:
            cap = cand_idx.size
            idx, kidx, r2, d2, cand = _leaf_buffers(cap)
        for k in range(n_cand):
            j = cand_idx[k]
            cand[k, _C_MASS] = mass[j]
            cand[k, _C_VX] = vel[j, 0]
            cand[k, _C_VY] = vel[j, 1]
            cand[k, _C_VZ] = vel[j, 2]
        cx, cy, cz = node_centre(lower, upper, leaf)
        for i in range(start[leaf], start[leaf] + count[leaf]):
            if some and not active[i]:
                continue
            hi = h[i]
            cache_radius = min(_CACHE_MARGIN * support * hi, reach)
            c2 = cache_radius * cache_radius
            xi = pos[i, 0] - cx
            yi = pos[i, 1] - cy
            zi = pos[i, 2] - cz
            if idx.size < n_cand:  # _solve_h regathered into shorter arrays for the last particle
                idx = np.empty(cap, dtype=np.int64)
                r2 = np.empty(cap)
            # distances first (a loop the compiler vectorises), then the compaction
            for k in range(n_cand):
                dx = xi - cand_dx[0, k]
                dy = yi - cand_dx[1, k]
                dz = zi - cand_dx[2, k]
                d2[k] = dx * dx + dy * dy + dz * dz
            nfound = _within(n_cand, cand_idx, d2, c2, idx, kidx, r2)
            # Newton-Raphson on the leaf's rows, which hold every neighbour while support * h stays inside
            # the cache radius (the predicted h usually converges at once, or after one step); one fused
            # loop per iterate gives the sums, the divergence and the neighbour count together
            converged = False
            leaf_rows = True  # the neighbours are rows kidx of the leaf's table
            for it in range(max_iterations):
                rho_sum, drho_dh, dv, nn = _sums_and_divergence_leaf(kernel, hi, support, kidx, r2, nfound,
                                                                     xi, yi, zi, vel[i, 0], vel[i, 1], vel[i, 2],
                                                                     cand_dx, cand)
                rho_h = mass[i] * (h_fact / hi) ** 3
                df = drho_dh + 3.0 * rho_h / hi
                if df > 0.0 and abs(rho_sum - rho_h) < tolerance * hi * df:
                    converged = True
                    break
                h_new = hi - (rho_sum - rho_h) / df if df > 0.0 else (2.0 * hi if rho_sum < rho_h else 0.5 * hi)
                h_new = min(max(h_new, 0.5 * hi), 2.0 * hi)
                if support * h_new > cache_radius:
                    if support * h_new > reach:
                        break  # beyond the leaf's candidates: the per-particle search below
                    cache_radius = min(_CACHE_MARGIN * support * h_new, reach)
                    c2 = cache_radius * cache_radius
                    nfound = _within(n_cand, cand_idx, d2, c2, idx, kidx, r2)
                hi = h_new
            if not converged:
                hi, converged, rho_sum, drho_dh, idx, r2, nfound = _solve_h(
                    i, hi, mass[i], h_solve, pos, mass, tree, idx, r2, nfound, cache_radius)
                rho_sum, drho_dh, dv, nn = _sums_and_divergence(i, kernel, hi, support, idx, r2, nfound, mass,
                                                                pos, vel, period)
                leaf_rows = False  # ... and now particles idx
            status[i] = 0 if converged else STATUS_NOT_CONVERGED
            h[i] = hi
            rho[i] = rho_sum
            om = 1.0 + hi / (3.0 * rho_sum) * drho_dh
            omega[i] = om
            if want_zeta:
                if leaf_rows:
                    zeta_omega[i] = _zeta_omega(kernel, hi, rho_sum, om, r2, nfound, cand[:, _C_MASS], kidx)
                else:
                    zeta_omega[i] = _zeta_omega(kernel, hi, rho_sum, om, r2, nfound, mass, idx)
            div_v[i] = -dv / (om * rho_sum)
            n_neighbours[i] = nn


def density_pass(leaves, active, pos, vel, mass, h, h_solve, tree, rho, omega, div_v, n_neighbours, status,
                 zeta_omega):
    """Update ``h``, ``rho``, ``omega``, ``div_v`` and ``n_neighbours`` of the particles in ``leaves`` in place.

    ``h_solve`` is ``(kernel, support, h_fact, tolerance, max_iterations)``:
    the kernel id of :mod:`diskjet.core.kernels`, its support in units of
    ``h``, the ``h_fact`` of ``rho = m (h_fact / h)^3``, the relative
    tolerance on ``h`` and the Newton iterations before the bisection.
    ``tree`` is :attr:`diskjet.core.tree.Tree.arrays`.
    ``active`` is a boolean array (N,) that picks the particles of those
    leaves to update (block time steps), or an empty array for all of them.
    The tree's ``rmax`` must hold the support radii of the current ``h``.
    ``status[i]`` is set to ``STATUS_NOT_CONVERGED`` for a particle whose
    smoothing length could not be found; the caller raises with its id.
    ``zeta_omega`` of size N also receives ``zeta_i / Omega_i`` of adaptive
    kernel softening with this kernel [length^3/mass] (self-gravity's grad-h
    term, from the same neighbours); size 0 skips it.
    """
    some = active.size == pos.shape[0]
    want_zeta = zeta_omega.size == pos.shape[0]
    args = (leaves, active, some, want_zeta, pos, vel, mass, h, h_solve, tree, rho, omega, div_v, n_neighbours,
            status, zeta_omega)
    run_ranges(_density_chunks, density_leaves, args)


@njit(parallel=True, cache=True)
def _density_chunks(leaf_range, leaves, active, some, want_zeta, pos, vel, mass, h, h_solve, tree, rho, omega, div_v,
                    n_neighbours, status, zeta_omega):
    n_chunks = (leaves.size + LEAF_CHUNK - 1) // LEAF_CHUNK
    for chunk in prange(n_chunks):
        first = np.int64(chunk) * LEAF_CHUNK
        leaf_range(first, min(first + LEAF_CHUNK, leaves.size), leaves, active, some, want_zeta, pos, vel, mass, h,
                   h_solve, tree, rho, omega, div_v, n_neighbours, status, zeta_omega)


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

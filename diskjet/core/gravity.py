"""Gravity in code units: softened pair forces, direct summation, a Barnes-Hut tree walk, sinks.

Every function takes plain float64 arrays in code units and the code value of
``G`` (1 unless the UnitSystem was given a time unit).

Softening
---------
A pair at separation ``r`` interacts through ``a_i = -G m_j g(r) r_ij`` (with
``r_ij = x_i - x_j``) and the potential ``G m_j phi(r)``.  The softening mode is
an integer: a kernel id of :mod:`diskjet.core.kernels` (softening by the SPH
kernel of smoothing length ``h``), ``PLUMMER`` (``g = (r^2 + eps^2)^(-3/2)``) or
``NEWTON`` (no softening).

Kernel softening (Price & Monaghan 2007) is the potential of the kernel's mass
distribution: with ``q = r / h`` and the enclosed mass fraction
``M(q) = 4 pi int_0^q sigma f(x) x^2 dx``,

    g = M(q) / (q^3 h^3),     phi = P(q) / h,     P(q) = -1/s - int_q^s M(x)/x^2 dx    (q < s),

and ``g = 1/r^3``, ``phi = -1/r`` beyond the support ``s`` (exactly Newtonian).
For the cubic spline (support 2h; Price & Monaghan 2007, eq. A1-A2)::

    q < 1:      g h^3 = 4/3 - 6/5 q^2 + 1/2 q^3
                P     = 2/3 q^2 - 3/10 q^4 + 1/10 q^5 - 7/5
    1 <= q < 2: g h^3 = 8/3 - 3 q + 6/5 q^2 - 1/6 q^3 - 1/(15 q^3)
                P     = 4/3 q^2 - q^3 + 3/10 q^4 - 1/30 q^5 - 8/5 + 1/(15 q)

The quintic and Wendland kernels follow from the same integrals (the
polynomials below were obtained symbolically from the kernels of
:mod:`diskjet.core.kernels`; the tests check them against numerical
quadrature of the kernel).  With particle-dependent ``h`` a pair uses the mean
of ``g`` and ``phi`` at ``h_i`` and ``h_j``, so forces are equal and opposite.

With adaptive ``h`` the equations of motion that conserve energy
(Price & Monaghan 2007, eq. 28) carry a grad-h term::

    a_i -= G/2 sum_j m_j [zeta_i/Omega_i F_ij(h_i) + zeta_j/Omega_j F_ij(h_j)] r_hat_ij,
    zeta_i = dh_i/drho_i sum_j m_j dphi(r_ij, h_i)/dh_i = -h_i/(3 rho_i) sum_j m_j dphi/dh,

where ``F = dW/dr`` and the sum for ``zeta`` includes ``j = i``; the conserved
potential energy then includes the self terms ``G/2 sum_i m_i^2 phi(0, h_i)``.

Tree
----
The Barnes-Hut walk (Barnes & Hut 1986) runs on the Morton octree of
:mod:`diskjet.core.tree`.  :func:`node_moments` adds node mass, centre of mass,
the traceless quadrupole ``Q_ab = sum m (3 d_a d_b - d^2 delta_ab)`` about it and
the node size (largest edge of its tight box).  Particles are walked in groups
(a node of at most ``group_size`` particles): a node is accepted for the whole
group when

- its size ``l`` and the distance ``d`` from its centre of mass to the group's box satisfy ``l < theta d``,
- its box does not touch the group's box (the group is never inside an accepted node), and
- its box is farther from the group's box than ``max(R_group, R_node)``, the largest
  softening reach on both sides (so every softened pair is summed exactly).

An accepted node contributes ``a = G [-M d/r^3 + Q d/r^5 - 5/2 (d.Q.d) d/r^7]``
and ``phi = -G [M/r + 1/2 (d.Q.d)/r^5]``; Plummer softening replaces ``r^2`` by
``r^2 + eps^2`` there, as REBOUND's tree does.  Opened leaves are summed directly.
Measuring the opening distance from the group's box rather than from each
particle is conservative (more accurate than the per-particle criterion at the
same theta) and lets one walk serve up to ``group_size`` particles.
"""
import math

import numpy as np
from numba import njit, prange

from .kernels import CUBIC, QUINTIC, WENDLAND_C2, WENDLAND_C4, kernel_dwdr
from .tree import gather_leaf

#: softening mode of a Plummer sphere ``(r^2 + eps^2)^(-1/2)``
PLUMMER = -1
#: no softening (point masses)
NEWTON = -2

#: particles per group of the tree walk (one walk serves them all)
GROUP_SIZE = 64
#: initial capacity of the interaction lists of a group (they grow as needed)
_LIST_CAPACITY = 2048


# ----------------------------------------------------------------- softening
@njit(inline="always", cache=True)
def _kernel_softening(kernel, q):
    """``(g h^3, P, D)`` of kernel softening at ``q = r/h < support``: force factor, potential, ``D = -(P + q P')``."""
    q2 = q * q
    if kernel == CUBIC:
        if q < 1.0:
            g = 4.0 / 3.0 - 1.2 * q2 + 0.5 * q2 * q
            p = q2 * (2.0 / 3.0 + q2 * (-0.3 + 0.1 * q)) - 1.4
            d = 1.4 + q2 * (-2.0 + q2 * (1.5 - 0.6 * q))
            return g, p, d
        q3 = q2 * q
        g = 8.0 / 3.0 - 3.0 * q + 1.2 * q2 - q3 / 6.0 - 1.0 / (15.0 * q3)
        p = q2 * (4.0 / 3.0 + q * (-1.0 + q * (0.3 - q / 30.0))) - 1.6 + 1.0 / (15.0 * q)
        d = 1.6 + q2 * (-4.0 + q * (4.0 + q * (-1.5 + 0.2 * q)))
        return g, p, d
    if kernel == QUINTIC:
        q3 = q2 * q
        q4 = q2 * q2
        if q < 1.0:
            g = 11.0 / 15.0 + q2 * (-0.4 + q2 * (1.0 / 7.0 - q / 24.0))
            p = -239.0 / 210.0 + q2 * (11.0 / 30.0 + q2 * (-0.1 + q2 * (1.0 / 42.0 - q / 168.0)))
            d = 239.0 / 210.0 + q2 * (-1.1 + q2 * (0.5 + q2 * (-1.0 / 6.0 + q / 21.0)))
            return g, p, d
        if q < 2.0:
            g = (17.0 / 30.0 + q * (5.0 / 8.0 + q * (-1.4 + q * (5.0 / 6.0 + q * (-3.0 / 14.0 + q / 48.0))))
                 + 1.0 / (336.0 * q3))
            p = (-473.0 / 420.0 + q2 * (17.0 / 60.0 + q * (5.0 / 24.0 + q * (-0.35 + q * (1.0 / 6.0
                 + q * (-1.0 / 28.0 + q / 336.0)))))) - 1.0 / (336.0 * q)
            d = 473.0 / 420.0 + q2 * (-0.85 + q * (-5.0 / 6.0 + q * (1.75 + q * (-1.0 + q * (0.25 - q / 42.0)))))
            return g, p, d
        g = (2.7 + q * (-27.0 / 8.0 + q * (1.8 + q * (-0.5 + q * (1.0 / 14.0 - q / 240.0)))))
        g -= 169.0 / (560.0 * q3)
        p = (-243.0 / 140.0 + q2 * (1.35 + q * (-9.0 / 8.0 + q * (0.45 + q * (-0.1 + q * (1.0 / 84.0
             - q / 1680.0)))))) + 169.0 / (560.0 * q)
        d = 243.0 / 140.0 + q2 * (-4.05 + q * (4.5 + q * (-2.25 + q * (0.6 + q * (-1.0 / 12.0 + q / 210.0)))))
        return g, p, d
    if kernel == WENDLAND_C2:
        g = 1.75 + q2 * (-21.0 / 8.0 + q * (35.0 / 16.0 + q * (-45.0 / 64.0 + q * 21.0 / 256.0)))
        p = -1.5 + q2 * (7.0 / 8.0 + q2 * (-21.0 / 32.0 + q * (7.0 / 16.0 + q * (-15.0 / 128.0
                                                                                   + q * 3.0 / 256.0))))
        d = 1.5 + q2 * (-21.0 / 8.0 + q2 * (105.0 / 32.0 + q * (-21.0 / 8.0 + q * (105.0 / 128.0
                                                                                     - q * 3.0 / 32.0))))
        return g, p, d
    # WENDLAND_C4
    g = 165.0 / 64.0 + q2 * (-231.0 / 64.0 + q2 * (2475.0 / 512.0 + q * (-1155.0 / 256.0 + q * (
        1925.0 / 1024.0 + q * (-99.0 / 256.0 + q * 525.0 / 16384.0)))))
    p = -55.0 / 32.0 + q2 * (165.0 / 128.0 + q2 * (-231.0 / 256.0 + q2 * (825.0 / 1024.0 + q * (
        -165.0 / 256.0 + q * (1925.0 / 8192.0 + q * (-11.0 / 256.0 + q * 105.0 / 32768.0))))))
    d = 55.0 / 32.0 + q2 * (-495.0 / 128.0 + q2 * (1155.0 / 256.0 + q2 * (-5775.0 / 1024.0 + q * (
        165.0 / 32.0 + q * (-17325.0 / 8192.0 + q * (55.0 / 128.0 - q * 1155.0 / 32768.0))))))
    return g, p, d


@njit(inline="always", cache=True)
def kernel_support(kernel):
    """Support radius in units of h of a kernel id (0 for Plummer and Newtonian modes)."""
    if kernel == QUINTIC:
        return 3.0
    if kernel == CUBIC or kernel == WENDLAND_C2 or kernel == WENDLAND_C4:
        return 2.0
    return 0.0


@njit(inline="always", cache=True)
def softened(mode, r, h):
    """Force factor ``g`` (``a = -G m g r_vec``) and potential ``phi`` (``Phi = G m phi``) of a pair.

    ``h`` is the kernel's smoothing length (kernel modes) or the Plummer
    length ``eps``; ``r > 0`` (length), returns (1/length^3, 1/length).
    """
    if mode == PLUMMER:
        inv = 1.0 / math.sqrt(r * r + h * h)
        return inv * inv * inv, -inv
    if mode == NEWTON:
        inv = 1.0 / r
        return inv * inv * inv, -inv
    q = r / h
    if q >= kernel_support(mode):
        inv = 1.0 / r
        return inv * inv * inv, -inv
    g, p, d = _kernel_softening(mode, q)
    return g / (h * h * h), p / h


@njit(inline="always", cache=True)
def softened_dphi_dh(mode, r, h):
    """``d phi / dh`` of kernel softening at separation ``r >= 0`` (1/length^2; 0 outside the support)."""
    q = r / h
    if mode < 0 or q >= kernel_support(mode):
        return 0.0
    g, p, d = _kernel_softening(mode, q)
    return d / (h * h)


@njit(inline="always", cache=True)
def self_potential(mode, h):
    """``phi(0, h)`` of kernel softening, the self term of a particle (1/length; 0 for other modes)."""
    if mode < 0:
        return 0.0
    g, p, d = _kernel_softening(mode, 0.0)
    return p / h


@njit(cache=True)
def softening_table(mode, q):
    """Dimensionless ``g h^3``, ``phi h`` and ``h^2 dphi/dh`` at an array of ``q = r/h`` (tests and plots)."""
    g = np.empty(q.size)
    p = np.empty(q.size)
    d = np.empty(q.size)
    for k in range(q.size):
        gk, pk = softened(mode, q[k], 1.0)
        g[k] = gk
        p[k] = pk
        d[k] = softened_dphi_dh(mode, q[k], 1.0)
    return g, p, d


@njit(inline="always", cache=True)
def _pair(mode, r2, h_i, h_j, eps):
    # force factor and potential of a softened pair (mean over both smoothing lengths)
    if mode == PLUMMER:
        inv = 1.0 / math.sqrt(r2 + eps * eps)
        return inv * inv * inv, -inv
    r = math.sqrt(r2)
    if mode == NEWTON:
        inv = 1.0 / r
        return inv * inv * inv, -inv
    s = kernel_support(mode)
    if r >= s * h_i and r >= s * h_j:
        inv = 1.0 / r
        return inv * inv * inv, -inv
    g_i, p_i = softened(mode, r, h_i)
    g_j, p_j = softened(mode, r, h_j)
    return 0.5 * (g_i + g_j), 0.5 * (p_i + p_j)


@njit(inline="always", cache=True)
def _grad_h_term(mode, r, h_i, h_j, zo_i, zo_j):
    # (zeta_i/Omega_i F(h_i) + zeta_j/Omega_j F(h_j)) / (2 r): multiplies -G m_j r_vec
    s = kernel_support(mode)
    f = 0.0
    if r < s * h_i:
        f += zo_i * kernel_dwdr(mode, r, h_i)
    if r < s * h_j:
        f += zo_j * kernel_dwdr(mode, r, h_j)
    return 0.5 * f / r


# ------------------------------------------------------------ direct summation
@njit(parallel=True, cache=True)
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
        ax = 0.0
        ay = 0.0
        az = 0.0
        phi = 0.0
        for j in range(n):
            dx = xi - pos[j, 0]
            dy = yi - pos[j, 1]
            dz = zi - pos[j, 2]
            r2 = dx * dx + dy * dy + dz * dz
            if r2 == 0.0:
                continue
            h_j = soft[j] if mode >= 0 else 0.0
            g, p = _pair(mode, r2, h_i, h_j, eps)
            m = mass[j]
            if correct:
                g += _grad_h_term(mode, math.sqrt(r2), h_i, h_j, zo_i, zeta_omega[j])
            ax -= m * g * dx
            ay -= m * g * dy
            az -= m * g * dz
            phi += m * p
        if correct:
            phi += mass[i] * self_potential(mode, h_i)
        acc[i, 0] += G * ax
        acc[i, 1] += G * ay
        acc[i, 2] += G * az
        pot[i] = G * phi


# ----------------------------------------------------------------- tree moments
@njit(parallel=True, cache=True)
def node_moments(pos, mass, start, count, nxt, lower, upper, leaves):
    """Mass, centre of mass, traceless quadrupole and size of every node, bottom-up.

    Returns ``(node_mass (n,), node_com (n, 3), node_quad (n, 6), node_size (n,))``;
    the quadrupole ``Q_ab = sum m (3 d_a d_b - d^2 delta_ab)`` about the centre
    of mass is stored as ``(xx, yy, zz, xy, xz, yz)``; the size is the largest
    edge of the node's tight box.  Code units.
    """
    n_nodes = start.size
    node_mass = np.empty(n_nodes)
    node_com = np.empty((n_nodes, 3))
    node_quad = np.empty((n_nodes, 6))
    node_size = np.empty(n_nodes)
    # leaves from their particles, in parallel
    for li in prange(leaves.size):
        node = leaves[li]
        s = start[node]
        e = s + count[node]
        m_tot = 0.0
        cx = 0.0
        cy = 0.0
        cz = 0.0
        for j in range(s, e):
            m = mass[j]
            m_tot += m
            cx += m * pos[j, 0]
            cy += m * pos[j, 1]
            cz += m * pos[j, 2]
        cx /= m_tot
        cy /= m_tot
        cz /= m_tot
        qxx = 0.0
        qyy = 0.0
        qzz = 0.0
        qxy = 0.0
        qxz = 0.0
        qyz = 0.0
        for j in range(s, e):
            m = mass[j]
            dx = pos[j, 0] - cx
            dy = pos[j, 1] - cy
            dz = pos[j, 2] - cz
            d2 = dx * dx + dy * dy + dz * dz
            qxx += m * (3.0 * dx * dx - d2)
            qyy += m * (3.0 * dy * dy - d2)
            qzz += m * (3.0 * dz * dz - d2)
            qxy += m * 3.0 * dx * dy
            qxz += m * 3.0 * dx * dz
            qyz += m * 3.0 * dy * dz
        node_mass[node] = m_tot
        node_com[node, 0] = cx
        node_com[node, 1] = cy
        node_com[node, 2] = cz
        node_quad[node, 0] = qxx
        node_quad[node, 1] = qyy
        node_quad[node, 2] = qzz
        node_quad[node, 3] = qxy
        node_quad[node, 4] = qxz
        node_quad[node, 5] = qyz
    # internal nodes from their children (children have larger ids: descending order)
    for node in range(n_nodes - 1, -1, -1):
        node_size[node] = max(upper[node, 0] - lower[node, 0],
                              max(upper[node, 1] - lower[node, 1], upper[node, 2] - lower[node, 2]))
        if nxt[node] == node + 1:
            continue
        m_tot = 0.0
        cx = 0.0
        cy = 0.0
        cz = 0.0
        c = node + 1
        while c < nxt[node]:
            m = node_mass[c]
            m_tot += m
            cx += m * node_com[c, 0]
            cy += m * node_com[c, 1]
            cz += m * node_com[c, 2]
            c = nxt[c]
        cx /= m_tot
        cy /= m_tot
        cz /= m_tot
        q = np.zeros(6)
        c = node + 1
        while c < nxt[node]:
            m = node_mass[c]
            dx = node_com[c, 0] - cx
            dy = node_com[c, 1] - cy
            dz = node_com[c, 2] - cz
            d2 = dx * dx + dy * dy + dz * dz
            q[0] += node_quad[c, 0] + m * (3.0 * dx * dx - d2)
            q[1] += node_quad[c, 1] + m * (3.0 * dy * dy - d2)
            q[2] += node_quad[c, 2] + m * (3.0 * dz * dz - d2)
            q[3] += node_quad[c, 3] + m * 3.0 * dx * dy
            q[4] += node_quad[c, 4] + m * 3.0 * dx * dz
            q[5] += node_quad[c, 5] + m * 3.0 * dy * dz
            c = nxt[c]
        node_mass[node] = m_tot
        node_com[node, 0] = cx
        node_com[node, 1] = cy
        node_com[node, 2] = cz
        for k in range(6):
            node_quad[node, k] = q[k]
    return node_mass, node_com, node_quad, node_size


@njit(cache=True)
def walk_groups(count, nxt, group_size):
    """Nodes that the tree walk treats as groups: the first node along each branch with at most ``group_size`` particles (or a leaf)."""
    n_nodes = count.size
    out = np.empty(n_nodes, dtype=np.int64)
    found = 0
    node = 0
    while node < n_nodes:
        if count[node] <= group_size or nxt[node] == node + 1:
            out[found] = node
            found += 1
            node = nxt[node]
        else:
            node += 1
    return out[:found].copy()


@njit(inline="always", cache=True)
def _point_box_distance2(x, y, z, lower, upper, node):
    d2 = 0.0
    for k in range(3):
        c = x if k == 0 else (y if k == 1 else z)
        if c < lower[node, k]:
            d = lower[node, k] - c
            d2 += d * d
        elif c > upper[node, k]:
            d = c - upper[node, k]
            d2 += d * d
    return d2


@njit(inline="always", cache=True)
def _box_box_distance2(lower, upper, a, b):
    d2 = 0.0
    for k in range(3):
        gap = max(lower[b, k] - upper[a, k], lower[a, k] - upper[b, k], 0.0)
        d2 += gap * gap
    return d2


@njit(cache=True)
def _grow_rows(a, size):
    # a larger copy of a (rows, capacity) list
    out = np.empty((a.shape[0], max(2 * a.shape[1], size)), dtype=a.dtype)
    out[:, :a.shape[1]] = a
    return out


@njit(cache=True)
def _grow(a, size):
    # a larger copy of a 1D list
    out = np.empty(max(2 * a.size, size), dtype=a.dtype)
    out[:a.size] = a
    return out


@njit(parallel=True, fastmath=True, cache=True)
def tree_gravity(groups, pos, mass, soft, mode, eps, G, theta, quadrupole, zeta_omega, min_reach,
                 start, count, nxt, lower, upper, rmax, node_mass, node_com, node_quad, node_size,
                 acc, pot):
    """Barnes-Hut self-gravity of all particles (monopole + quadrupole), walked per group.

    Parameters
    ----------
    groups : int64 array
        Group nodes (:func:`walk_groups`), covering every particle once.
    pos, mass, soft : arrays
        Positions [length], masses [mass], smoothing lengths [length] (kernel modes).
    mode : int
        Kernel id, ``PLUMMER`` or ``NEWTON``.
    eps : float
        Plummer length [length].
    G, theta : float
        Gravitational constant (code units) and opening angle.
    quadrupole : bool
        Include the quadrupole moments of accepted nodes.
    zeta_omega : array
        ``zeta/Omega`` per particle (grad-h term); size 0 turns it off.
    min_reach : float
        Softened interactions reach at least this far [length] (the tree's ``rmax``
        may come from another set of radii).
    start, count, nxt, lower, upper, rmax : tree arrays (:class:`diskjet.core.tree.Tree`)
    node_mass, node_com, node_quad, node_size : from :func:`node_moments`
    acc : (N, 3) array
        ``a`` is *added* [length/time^2].
    pot : (N,) array
        Overwritten with the specific potential [length^2/time^2].

    Returns
    -------
    interactions : int
        Number of particle-node plus particle-particle interactions evaluated.
    """
    n = pos.shape[0]
    n_nodes = start.size
    correct = zeta_omega.size == n
    theta2 = theta * theta
    eps2 = eps * eps if mode == PLUMMER else 0.0
    total = 0
    for gi in prange(groups.size):
        grp = groups[gi]
        node_cap = _LIST_CAPACITY
        part_cap = _LIST_CAPACITY
        nd = np.empty((10, node_cap))   # com x y z, mass, quadrupole xx yy zz xy xz yz
        pd = np.empty((6, part_cap))    # x y z, mass, h, zeta/omega
        pj = np.empty(part_cap, dtype=np.int64)
        n_list = 0
        p_list = 0
        reach_g = max(rmax[grp], min_reach)
        node = 0
        while node < n_nodes:
            open_it = True
            if node != grp:
                reach = max(reach_g, rmax[node])
                bb2 = _box_box_distance2(lower, upper, grp, node)
                if bb2 > reach * reach:
                    d2 = _point_box_distance2(node_com[node, 0], node_com[node, 1], node_com[node, 2],
                                              lower, upper, grp)
                    size = node_size[node]
                    if size * size < theta2 * d2:
                        open_it = False
            if not open_it:
                if n_list == node_cap:
                    nd = _grow_rows(nd, n_list + 1)
                    node_cap = nd.shape[1]
                nd[0, n_list] = node_com[node, 0]
                nd[1, n_list] = node_com[node, 1]
                nd[2, n_list] = node_com[node, 2]
                nd[3, n_list] = node_mass[node]
                for k in range(6):
                    nd[4 + k, n_list] = node_quad[node, k] if quadrupole else 0.0
                n_list += 1
                node = nxt[node]
            elif nxt[node] == node + 1 or node == grp:
                s = start[node]
                c = count[node]
                if p_list + c > part_cap:
                    pd = _grow_rows(pd, p_list + c)
                    pj = _grow(pj, p_list + c)
                    part_cap = pj.size
                for j in range(s, s + c):
                    pd[0, p_list] = pos[j, 0]
                    pd[1, p_list] = pos[j, 1]
                    pd[2, p_list] = pos[j, 2]
                    pd[3, p_list] = mass[j]
                    pd[4, p_list] = soft[j] if mode >= 0 else 0.0
                    pd[5, p_list] = zeta_omega[j] if correct else 0.0
                    pj[p_list] = j
                    p_list += 1
                node = nxt[node]
            else:
                node += 1
        s_g = start[grp]
        for i in range(s_g, s_g + count[grp]):
            xi = pos[i, 0]
            yi = pos[i, 1]
            zi = pos[i, 2]
            ax = 0.0
            ay = 0.0
            az = 0.0
            phi = 0.0
            for k in range(n_list):
                dx = xi - nd[0, k]
                dy = yi - nd[1, k]
                dz = zi - nd[2, k]
                r2 = dx * dx + dy * dy + dz * dz + eps2
                inv_r2 = 1.0 / r2
                inv_r = math.sqrt(inv_r2)
                inv_r3 = inv_r * inv_r2
                inv_r5 = inv_r3 * inv_r2
                qx = nd[4, k] * dx + nd[7, k] * dy + nd[8, k] * dz
                qy = nd[7, k] * dx + nd[5, k] * dy + nd[9, k] * dz
                qz = nd[8, k] * dx + nd[9, k] * dy + nd[6, k] * dz
                dqd = dx * qx + dy * qy + dz * qz
                radial = -nd[3, k] * inv_r3 - 2.5 * dqd * inv_r5 * inv_r2
                ax += radial * dx + qx * inv_r5
                ay += radial * dy + qy * inv_r5
                az += radial * dz + qz * inv_r5
                phi -= nd[3, k] * inv_r + 0.5 * dqd * inv_r5
            h_i = soft[i] if mode >= 0 else 0.0
            zo_i = zeta_omega[i] if correct else 0.0
            for k in range(p_list):
                dx = xi - pd[0, k]
                dy = yi - pd[1, k]
                dz = zi - pd[2, k]
                r2 = dx * dx + dy * dy + dz * dz
                if r2 == 0.0:
                    continue
                g, p = _pair(mode, r2, h_i, pd[4, k], eps)
                if correct:
                    g += _grad_h_term(mode, math.sqrt(r2), h_i, pd[4, k], zo_i, pd[5, k])
                m = pd[3, k]
                ax -= m * g * dx
                ay -= m * g * dy
                az -= m * g * dz
                phi += m * p
            if correct:
                phi += mass[i] * self_potential(mode, h_i)
            acc[i, 0] += G * ax
            acc[i, 1] += G * ay
            acc[i, 2] += G * az
            pot[i] = G * phi
        total += count[grp] * (n_list + p_list)
    return total


@njit(parallel=True, cache=True)
def softening_zeta(leaves, pos, mass, h, rho, omega, mode, start, count, nxt, lower, upper, rmax, period,
                   out):
    """``zeta_i / Omega_i`` of the grad-h term of adaptive kernel softening (Price & Monaghan 2007).

    ``zeta_i = -h_i/(3 rho_i) sum_j m_j dphi(r_ij, h_i)/dh_i`` with ``j = i``
    included; the tree's ``rmax`` must cover every particle's kernel support.
    Writes ``out`` [length^3/mass].
    """
    for li in prange(leaves.size):
        leaf = leaves[li]
        cap = 512
        cand_idx = np.empty(cap, dtype=np.int64)
        cand_dx = np.empty((3, cap))
        n_cand = gather_leaf(leaf, rmax[leaf], False, pos, start, count, nxt, lower, upper, rmax, period,
                             cand_idx, cand_dx)
        if n_cand > cap:
            cap = 2 * n_cand
            cand_idx = np.empty(cap, dtype=np.int64)
            cand_dx = np.empty((3, cap))
            n_cand = gather_leaf(leaf, rmax[leaf], False, pos, start, count, nxt, lower, upper, rmax, period, cand_idx,
                             cand_dx)
        cx = 0.5 * (lower[leaf, 0] + upper[leaf, 0])
        cy = 0.5 * (lower[leaf, 1] + upper[leaf, 1])
        cz = 0.5 * (lower[leaf, 2] + upper[leaf, 2])
        s = kernel_support(mode)
        for i in range(start[leaf], start[leaf] + count[leaf]):
            h_i = h[i]
            reach2 = (s * h_i) ** 2
            xi = pos[i, 0] - cx
            yi = pos[i, 1] - cy
            zi = pos[i, 2] - cz
            total = 0.0
            for k in range(n_cand):
                dx = xi - cand_dx[0, k]
                dy = yi - cand_dx[1, k]
                dz = zi - cand_dx[2, k]
                r2 = dx * dx + dy * dy + dz * dz
                if r2 < reach2:
                    total += mass[cand_idx[k]] * softened_dphi_dh(mode, math.sqrt(r2), h_i)
            out[i] = -h_i / (3.0 * rho[i]) * total / omega[i]


@njit(parallel=True, cache=True)
def potential_energy(mass, pot):
    """``1/2 sum_i m_i pot_i`` (energy, code units) of a specific potential from a self-gravity pass."""
    e = 0.0
    for i in prange(mass.size):
        e += mass[i] * pot[i]
    return 0.5 * e


# ------------------------------------------------------------------- sinks
@njit(parallel=True, cache=True)
def sink_gas_gravity(pos, mass, acc, sink_pos, sink_mass, sink_h, sink_moving, mode, G):
    """Pull of the sinks on the particles and the particles' pull on the sinks.

    Each sink ``s`` softens its pull with its own length ``sink_h[s]`` (the
    kernel's ``h`` in kernel modes).  The particles' acceleration is *added* to
    ``acc``; returns ``(sink_acc (S, 3), energy)``: the reflex acceleration of
    each sink (zero for sinks with ``sink_moving[s] == False``) and the
    sink-particle potential energy ``-G sum M_s m_i |phi|``.  Code units.
    """
    n = pos.shape[0]
    n_sinks = sink_mass.size
    n_chunks = min(n, 64)
    partial = np.zeros((max(n_chunks, 1), n_sinks, 4))
    per_chunk = (n + n_chunks - 1) // max(n_chunks, 1)
    for c in prange(n_chunks):
        lo = c * per_chunk
        hi = min(n, lo + per_chunk)
        for i in range(lo, hi):
            ax = 0.0
            ay = 0.0
            az = 0.0
            for s in range(n_sinks):
                dx = pos[i, 0] - sink_pos[s, 0]
                dy = pos[i, 1] - sink_pos[s, 1]
                dz = pos[i, 2] - sink_pos[s, 2]
                r2 = dx * dx + dy * dy + dz * dz
                if r2 == 0.0:
                    continue
                h = sink_h[s]
                if h > 0.0:
                    g, p = softened(mode, math.sqrt(r2), h)
                else:
                    g, p = softened(NEWTON, math.sqrt(r2), 1.0)
                f = G * sink_mass[s] * g
                ax -= f * dx
                ay -= f * dy
                az -= f * dz
                fm = G * mass[i] * g
                partial[c, s, 0] += fm * dx
                partial[c, s, 1] += fm * dy
                partial[c, s, 2] += fm * dz
                partial[c, s, 3] += G * sink_mass[s] * mass[i] * p
            acc[i, 0] += ax
            acc[i, 1] += ay
            acc[i, 2] += az
    sink_acc = np.zeros((n_sinks, 3))
    energy = 0.0
    for c in range(n_chunks):
        for s in range(n_sinks):
            if sink_moving[s]:
                for k in range(3):
                    sink_acc[s, k] += partial[c, s, k]
            energy += partial[c, s, 3]
    return sink_acc, energy


@njit(cache=True)
def sink_sink_gravity(sink_pos, sink_mass, sink_h, sink_moving, mode, G, sink_acc):
    """Mutual pull of the sinks (pair softening: the larger of the two lengths); adds to ``sink_acc``.

    Returns the sink-sink potential energy (code units).
    """
    n_sinks = sink_mass.size
    energy = 0.0
    for a in range(n_sinks):
        for b in range(a + 1, n_sinks):
            dx = sink_pos[a, 0] - sink_pos[b, 0]
            dy = sink_pos[a, 1] - sink_pos[b, 1]
            dz = sink_pos[a, 2] - sink_pos[b, 2]
            r2 = dx * dx + dy * dy + dz * dz
            h = max(sink_h[a], sink_h[b])
            if h > 0.0:
                g, p = softened(mode, math.sqrt(r2), h)
            else:
                g, p = softened(NEWTON, math.sqrt(r2), 1.0)
            energy += G * sink_mass[a] * sink_mass[b] * p
            if sink_moving[a]:
                sink_acc[a, 0] -= G * sink_mass[b] * g * dx
                sink_acc[a, 1] -= G * sink_mass[b] * g * dy
                sink_acc[a, 2] -= G * sink_mass[b] * g * dz
            if sink_moving[b]:
                sink_acc[b, 0] += G * sink_mass[a] * g * dx
                sink_acc[b, 1] += G * sink_mass[a] * g * dy
                sink_acc[b, 2] += G * sink_mass[a] * g * dz
    return energy


@njit(parallel=True, cache=True)
def accretion_targets(pos, vel, mass, sink_pos, sink_vel, sink_mass, sink_radius, G, target):
    """The sink each particle is accreted by (-1: none).

    A particle is accreted by sink ``s`` when it is inside ``sink_radius[s]``
    and bound to it, ``|v - v_s|^2 / 2 - G (M_s + m) / r < 0``; if several sinks
    qualify, the most bound one (lowest specific two-body energy) takes it.
    Writes ``target`` (int64) and returns the number of accreted particles.
    """
    n = pos.shape[0]
    n_sinks = sink_mass.size
    found = 0
    for i in prange(n):
        best = -1
        best_e = 0.0
        for s in range(n_sinks):
            ra = sink_radius[s]
            if ra <= 0.0:
                continue
            dx = pos[i, 0] - sink_pos[s, 0]
            dy = pos[i, 1] - sink_pos[s, 1]
            dz = pos[i, 2] - sink_pos[s, 2]
            r2 = dx * dx + dy * dy + dz * dz
            if r2 >= ra * ra:
                continue
            dvx = vel[i, 0] - sink_vel[s, 0]
            dvy = vel[i, 1] - sink_vel[s, 1]
            dvz = vel[i, 2] - sink_vel[s, 2]
            r = math.sqrt(r2)
            e = 0.5 * (dvx * dvx + dvy * dvy + dvz * dvz) - (G * (sink_mass[s] + mass[i]) / r if r > 0.0
                                                             else np.inf)
            if e < best_e:
                best_e = e
                best = s
        target[i] = best
        if best >= 0:
            found += 1
    return found


@njit(parallel=True, cache=True)
def sink_orbit_timestep(pos, sink_pos, sink_mass, sink_h, G, fraction):
    """Smallest ``fraction * 2 pi sqrt(r^3 / (G M_s))`` over particles and sinks (time, code units).

    ``r`` is at least the sink's softening length (inside it the orbital time
    does not shrink further).
    """
    n = pos.shape[0]
    n_sinks = sink_mass.size
    n_chunks = min(n, 64)
    best = np.full(max(n_chunks, 1), np.inf)
    per_chunk = (n + n_chunks - 1) // max(n_chunks, 1)
    for c in prange(n_chunks):
        lo = c * per_chunk
        hi = min(n, lo + per_chunk)
        dt_min = np.inf
        for i in range(lo, hi):
            for s in range(n_sinks):
                dx = pos[i, 0] - sink_pos[s, 0]
                dy = pos[i, 1] - sink_pos[s, 1]
                dz = pos[i, 2] - sink_pos[s, 2]
                r = max(math.sqrt(dx * dx + dy * dy + dz * dz), sink_h[s])
                if r > 0.0 and sink_mass[s] > 0.0:
                    dt = fraction * 2.0 * math.pi * math.sqrt(r * r * r / (G * sink_mass[s]))
                    if dt < dt_min:
                        dt_min = dt
        best[c] = dt_min
    return best.min()

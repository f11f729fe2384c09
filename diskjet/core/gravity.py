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
``r^2 + eps^2`` there.  Opened leaves are summed directly.  Measuring the
opening distance from the group's box rather than from each particle is
conservative (more accurate than the per-particle criterion at the same
theta) and lets one walk serve up to ``group_size`` particles.

Precision: the far field (accepted nodes) is summed in single precision,
about the group's centre in units of the root node's size and mass.  Its
error is that of the multipole expansion (1e-4 at theta = 0.5), far above
single-precision round-off (1e-7), and the vector units then process twice
as many interactions.  With kernel softening the particles of opened leaves
that lie beyond every kernel support of the group (about half of them in a
disk) are summed the same way, as point masses; those that may lie inside a
support are summed in double precision, Newtonian without branches and then
corrected by (softened - Newtonian) for the pairs inside a support.  Plummer
and Newtonian modes (gravity-only runs) sum opened leaves in double precision.
"""
import math

import numpy as np
from numba import njit, prange

from .kernels import CUBIC, QUINTIC, WENDLAND_C2, WENDLAND_C4, kernel_dwdr

#: softening mode of a Plummer sphere ``(r^2 + eps^2)^(-1/2)``
PLUMMER = -1
#: no softening (point masses)
NEWTON = -2

#: particles per group of the tree walk (one walk serves them all)
GROUP_SIZE = 128
#: initial capacity of the interaction lists of a group (they grow as needed)
_LIST_CAPACITY = 2048
#: groups per parallel chunk (one set of interaction-list buffers per chunk)
_GROUP_CHUNK = 8
#: floating-point licences of the tree walk's inner loops: reassociation lets the
#: sums vectorise; no assumption that values are finite (masked lanes may not be)
_FAST = {"reassoc", "contract", "arcp", "afn", "nsz"}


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
def _cubic_softening(q, inv_q):
    """``(g h^3, P)`` of cubic-spline softening at any ``q = r/h > 0`` (``inv_q = 1/q``; Newtonian beyond 2).

    The polynomials of :func:`_kernel_softening`, evaluated on both pieces
    and selected without branches: the tree walk calls this twice for every
    softened pair, whose q falls on either side of 1 at random.
    """
    qa = min(q, 1.0)
    qb = min(max(q, 1.0), 2.0)
    inv_qb = 1.0 if q < 1.0 else (inv_q if q < 2.0 else 0.5)
    qa2 = qa * qa
    qb2 = qb * qb
    inv_qb3 = inv_qb * inv_qb * inv_qb
    g_in = 4.0 / 3.0 - 1.2 * qa2 + 0.5 * qa2 * qa
    p_in = qa2 * (2.0 / 3.0 + qa2 * (-0.3 + 0.1 * qa)) - 1.4
    g_out = 8.0 / 3.0 - 3.0 * qb + 1.2 * qb2 - qb2 * qb / 6.0 - inv_qb3 / 15.0
    p_out = qb2 * (4.0 / 3.0 + qb * (-1.0 + qb * (0.3 - qb / 30.0))) - 1.6 + inv_qb / 15.0
    g = g_in if q < 1.0 else (g_out if q < 2.0 else inv_q * inv_q * inv_q)
    p = p_in if q < 1.0 else (p_out if q < 2.0 else -inv_q)
    return g, p


@njit(inline="always", cache=True)
def pair_softening(kernel, r, inv_r, inv_h_i, inv_h_j):
    """``(g, phi)`` of a kernel-softened pair at separation ``r > 0``, the mean over both smoothing lengths.

    (1/length^3, 1/length; Newtonian beyond both supports.)  The cubic spline
    is evaluated without branches (:func:`_cubic_softening`).
    """
    if kernel == CUBIC:
        g_i, p_i = _cubic_softening(r * inv_h_i, inv_r / inv_h_i)
        g_j, p_j = _cubic_softening(r * inv_h_j, inv_r / inv_h_j)
        g = 0.5 * (g_i * inv_h_i * inv_h_i * inv_h_i + g_j * inv_h_j * inv_h_j * inv_h_j)
        p = 0.5 * (p_i * inv_h_i + p_j * inv_h_j)
    else:
        g_i, p_i = softened(kernel, r, 1.0 / inv_h_i)
        g_j, p_j = softened(kernel, r, 1.0 / inv_h_j)
        g = 0.5 * (g_i + g_j)
        p = 0.5 * (p_i + p_j)
    return g, p


@njit(inline="always", cache=True)
def pair_softening_minus_newton(kernel, r, inv_r, inv_h_i, inv_h_j):
    """``(g - 1/r^3, phi + 1/r)`` of a kernel-softened pair (:func:`pair_softening`).

    What kernel softening changes of a Newtonian pair at separation ``r > 0``
    (1/length^3, 1/length; 0 beyond both supports).  The hydro force pass
    adds it for the pairs it visits, when the tree walk sums every pair as
    Newtonian (:func:`tree_gravity` with ``pairs_elsewhere``).
    """
    g, p = pair_softening(kernel, r, inv_r, inv_h_i, inv_h_j)
    return g - inv_r * inv_r * inv_r, p + inv_r


@njit(inline="always", cache=True)
def dphi_dh_shape(mode, q):
    """``D(q) = h^2 dphi/dh`` of kernel softening at any ``q >= 0`` (0 beyond the support).

    The cubic spline (the default kernel) is evaluated on both pieces and
    selected without branches; the density pass sums this over every
    neighbour for the grad-h term of adaptive softening.
    """
    if mode == CUBIC:
        qa = min(q, 1.0)
        qb = min(max(q, 1.0), 2.0)
        qa2 = qa * qa
        qb2 = qb * qb
        d_in = 1.4 + qa2 * (-2.0 + qa2 * (1.5 - 0.6 * qa))
        d_out = 1.6 + qb2 * (-4.0 + qb * (4.0 + qb * (-1.5 + 0.2 * qb)))
        return d_in if q < 1.0 else (d_out if q < 2.0 else 0.0)
    if mode < 0 or q >= kernel_support(mode):
        return 0.0
    g, p, d = _kernel_softening(mode, q)
    return d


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
    return dphi_dh_shape(mode, r / h) / (h * h)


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
        # scalars, not a small array: in a parallel function np.zeros becomes a parallel loop of its own,
        # launched once per node
        qxx = 0.0
        qyy = 0.0
        qzz = 0.0
        qxy = 0.0
        qxz = 0.0
        qyz = 0.0
        c = node + 1
        while c < nxt[node]:
            m = node_mass[c]
            dx = node_com[c, 0] - cx
            dy = node_com[c, 1] - cy
            dz = node_com[c, 2] - cz
            d2 = dx * dx + dy * dy + dz * dz
            qxx += node_quad[c, 0] + m * (3.0 * dx * dx - d2)
            qyy += node_quad[c, 1] + m * (3.0 * dy * dy - d2)
            qzz += node_quad[c, 2] + m * (3.0 * dz * dz - d2)
            qxy += node_quad[c, 3] + m * 3.0 * dx * dy
            qxz += node_quad[c, 4] + m * 3.0 * dx * dz
            qyz += node_quad[c, 5] + m * 3.0 * dy * dz
            c = nxt[c]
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
    return node_mass, node_com, node_quad, node_size


@njit(parallel=True, cache=True)
def pack_nodes(lower, upper, node_mass, node_com, node_quad, node_size, theta, quadrupole):
    """Node records for :func:`tree_gravity`.

    Returns ``node_box (n, 7)``: lower and upper corners and ``(size/theta)^2``,
    the squared distance beyond which the node is accepted; and
    ``node_data (n, 10)``: centre of mass, mass and quadrupole (zeros if
    ``quadrupole`` is False).  Code units.
    """
    n_nodes = node_mass.size
    node_box = np.empty((n_nodes, 7))
    node_data = np.empty((n_nodes, 10))
    for node in prange(n_nodes):
        for k in range(3):
            node_box[node, k] = lower[node, k]
            node_box[node, 3 + k] = upper[node, k]
            node_data[node, k] = node_com[node, k]
        node_box[node, 6] = (node_size[node] / theta) ** 2 if theta > 0.0 else np.inf
        node_data[node, 3] = node_mass[node]
        for k in range(6):
            node_data[node, 4 + k] = node_quad[node, k] if quadrupole else 0.0
    return node_box, node_data


@njit(cache=True)
def walk_groups(count, nxt, group_size):
    """Nodes the tree walk treats as groups.

    The first node along each branch with at most ``group_size`` particles
    (or a leaf); together they cover every particle once.
    """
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


@njit(fastmath=_FAST, error_model="numpy", cache=True)
def _walk_group(grp, reach_g, pos, mass, soft, mode, zeta_omega, start, count, nxt, rmax, node_box, node_data,
                scale_length, scale_mass, nd, pd):
    """Interaction lists of one group: accepted nodes into ``nd``, particles of opened leaves into ``pd``.

    ``nd`` (float32) holds centres of mass relative to the group's centre in
    units of ``scale_length``, masses in units of ``scale_mass`` and
    quadrupoles in ``scale_mass scale_length^2``: single precision is ample
    for the far field (its error is that of the multipole expansion, 1e-4)
    and doubles the width of the vector arithmetic.

    Returns ``(n_nodes_listed, n_particles_listed)``, or ``(-1, -1)`` when a
    list would overflow (the caller grows the buffers and walks again).  The
    lists are never reallocated inside the walk: a reassigned array in the
    loop would cost reference counting at every visited node.
    """
    n_nodes = start.size
    correct = zeta_omega.size == pos.shape[0]
    node_cap = nd.shape[1]
    part_cap = pd.shape[1]
    glx = node_box[grp, 0]
    gly = node_box[grp, 1]
    glz = node_box[grp, 2]
    gux = node_box[grp, 3]
    guy = node_box[grp, 4]
    guz = node_box[grp, 5]
    gcx = 0.5 * (glx + gux)
    gcy = 0.5 * (gly + guy)
    gcz = 0.5 * (glz + guz)
    inv_l = 1.0 / scale_length
    inv_m = 1.0 / scale_mass
    inv_ml2 = inv_m * inv_l * inv_l
    n_list = 0
    p_list = 0
    node = 0
    while node < n_nodes:
        # accept: boxes apart by more than the softening reach, and size < theta * (distance of the
        # centre of mass from the group's box); node_box[:, 6] holds (size / theta)^2
        gap_x = max(node_box[node, 0] - gux, glx - node_box[node, 3], 0.0)
        gap_y = max(node_box[node, 1] - guy, gly - node_box[node, 4], 0.0)
        gap_z = max(node_box[node, 2] - guz, glz - node_box[node, 5], 0.0)
        reach = max(reach_g, rmax[node])
        separated = gap_x * gap_x + gap_y * gap_y + gap_z * gap_z > reach * reach
        cx = node_data[node, 0]
        cy = node_data[node, 1]
        cz = node_data[node, 2]
        dx = max(glx - cx, cx - gux, 0.0)
        dy = max(gly - cy, cy - guy, 0.0)
        dz = max(glz - cz, cz - guz, 0.0)
        accept = separated and (dx * dx + dy * dy + dz * dz > node_box[node, 6])
        if n_list == node_cap:
            return -1, -1
        # far field in single precision, scaled to O(1) numbers about the group's centre
        nd[0, n_list] = np.float32((cx - gcx) * inv_l)
        nd[1, n_list] = np.float32((cy - gcy) * inv_l)
        nd[2, n_list] = np.float32((cz - gcz) * inv_l)
        nd[3, n_list] = np.float32(node_data[node, 3] * inv_m)
        for k in range(4, 10):
            q = node_data[node, k] * inv_ml2
            # below 1e-30 (in units of the root's M L^2) the term is nil, and in single precision it
            # would be subnormal, which the vector units process a hundred times slower
            nd[k, n_list] = np.float32(q) if abs(q) > 1e-30 else np.float32(0.0)
        n_list += 1 if accept else 0
        if (not accept) and (nxt[node] == node + 1 or node == grp):
            s = start[node]
            c = count[node]
            if p_list + c > part_cap:
                return -1, -1
            for j in range(s, s + c):
                pd[0, p_list] = pos[j, 0]
                pd[1, p_list] = pos[j, 1]
                pd[2, p_list] = pos[j, 2]
                pd[3, p_list] = mass[j]
                pd[4, p_list] = soft[j] if mode >= 0 else 0.0
                pd[5, p_list] = zeta_omega[j] if correct else 0.0
                p_list += 1
            node = nxt[node]
        else:
            node = nxt[node] if accept else node + 1
    return n_list, p_list


@njit(fastmath=_FAST, error_model="numpy", cache=True)
def _far_field(nd, n_list, xs, ys, zs, eps2):
    # monopole + quadrupole of the accepted nodes at one point, single precision (scaled units)
    fx = np.float32(0.0)
    fy = np.float32(0.0)
    fz = np.float32(0.0)
    fphi = np.float32(0.0)
    for k in range(n_list):
        dx = xs - nd[0, k]
        dy = ys - nd[1, k]
        dz = zs - nd[2, k]
        r2 = dx * dx + dy * dy + dz * dz + eps2
        inv_r = np.float32(1.0) / np.sqrt(r2)
        inv_r2 = inv_r * inv_r
        inv_r3 = inv_r * inv_r2
        inv_r5 = inv_r3 * inv_r2
        qx = nd[4, k] * dx + nd[7, k] * dy + nd[8, k] * dz
        qy = nd[7, k] * dx + nd[5, k] * dy + nd[9, k] * dz
        qz = nd[8, k] * dx + nd[9, k] * dy + nd[6, k] * dz
        dqd = dx * qx + dy * qy + dz * qz
        radial = -nd[3, k] * inv_r3 - np.float32(2.5) * dqd * inv_r5 * inv_r2
        fx += radial * dx + qx * inv_r5
        fy += radial * dy + qy * inv_r5
        fz += radial * dz + qz * inv_r5
        fphi -= nd[3, k] * inv_r + np.float32(0.5) * dqd * inv_r5
    return fx, fy, fz, fphi


@njit(fastmath=_FAST, error_model="numpy", cache=True)
def _far_particles(pf, n_far, xs, ys, zs):
    # point masses beyond every kernel support of the group, single precision (scaled units; r > 0)
    fx = np.float32(0.0)
    fy = np.float32(0.0)
    fz = np.float32(0.0)
    fphi = np.float32(0.0)
    for k in range(n_far):
        dx = xs - pf[0, k]
        dy = ys - pf[1, k]
        dz = zs - pf[2, k]
        inv_r = np.float32(1.0) / np.sqrt(dx * dx + dy * dy + dz * dz)
        m_inv_r = pf[3, k] * inv_r
        mg = m_inv_r * inv_r * inv_r
        fx -= mg * dx
        fy -= mg * dy
        fz -= mg * dz
        fphi -= m_inv_r
    return fx, fy, fz, fphi


@njit(inline="always", fastmath=_FAST, error_model="numpy", cache=True)
def _point_masses(xi, yi, zi, pts, n, eps2):
    # -sum m r/(r^2 + eps2)^(3/2) and -sum m/(r^2 + eps2)^(1/2) over the first n rows of pts (x y z m
    # in rows 0-3), double precision, without branches; a point at r = 0 (i itself) is masked out
    ax = 0.0
    ay = 0.0
    az = 0.0
    phi = 0.0
    for k in range(n):
        dx = xi - pts[0, k]
        dy = yi - pts[1, k]
        dz = zi - pts[2, k]
        r2 = dx * dx + dy * dy + dz * dz
        present = r2 > 0.0
        inv = 1.0 / math.sqrt(r2 + eps2 if present else 1.0)
        m = pts[3, k] if present else 0.0
        mg = m * inv * inv * inv
        ax -= mg * dx
        ay -= mg * dy
        az -= mg * dz
        phi -= m * inv
    return ax, ay, az, phi


@njit(fastmath=_FAST, error_model="numpy", cache=True)
def _group_forces(grp, n_list, p_list, pos, mass, soft, mode, eps, G, zeta_omega, reach_g, start, count,
                  node_box, scale_length, scale_mass, nd, pd, pn, pf, sel, near_r2, acc, pot, pairs_elsewhere,
                  pot_pairs):
    # forces on the particles of one group from its interaction lists
    correct = zeta_omega.size == pos.shape[0]
    eps2 = eps * eps if mode == PLUMMER else 0.0
    support = kernel_support(mode)
    gcx = 0.5 * (node_box[grp, 0] + node_box[grp, 3])
    gcy = 0.5 * (node_box[grp, 1] + node_box[grp, 4])
    gcz = 0.5 * (node_box[grp, 2] + node_box[grp, 5])
    inv_l = 1.0 / scale_length
    inv_m = 1.0 / scale_mass
    # kernel modes: the particles of the list that may fall inside the kernel support of a group
    # member, copied contiguously (x y z, m, h, zeta/omega, 1/h) so that each member scans them
    # without gathers; the others are point masses for every member, summed like the far field
    n_near = 0
    n_far = 0
    if mode >= 0:
        for k in range(p_list):
            reach = max(reach_g, support * pd[4, k])
            dx = max(node_box[grp, 0] - pd[0, k], pd[0, k] - node_box[grp, 3], 0.0)
            dy = max(node_box[grp, 1] - pd[1, k], pd[1, k] - node_box[grp, 4], 0.0)
            dz = max(node_box[grp, 2] - pd[2, k], pd[2, k] - node_box[grp, 5], 0.0)
            if dx * dx + dy * dy + dz * dz < reach * reach:
                for row in range(6):
                    pn[row, n_near] = pd[row, k]
                pn[6, n_near] = 1.0 / pd[4, k]
                n_near += 1
            else:
                pf[0, n_far] = np.float32((pd[0, k] - gcx) * inv_l)
                pf[1, n_far] = np.float32((pd[1, k] - gcy) * inv_l)
                pf[2, n_far] = np.float32((pd[2, k] - gcz) * inv_l)
                pf[3, n_far] = np.float32(pd[3, k] * inv_m)
                n_far += 1
    eps2_s = np.float32(eps2 * inv_l * inv_l)
    far_acc = G * scale_mass * inv_l * inv_l
    far_pot = G * scale_mass * inv_l
    s_g = start[grp]
    for i in range(s_g, s_g + count[grp]):
        xi = pos[i, 0]
        yi = pos[i, 1]
        zi = pos[i, 2]
        xs = np.float32((xi - gcx) * inv_l)
        ys = np.float32((yi - gcy) * inv_l)
        zs = np.float32((zi - gcz) * inv_l)
        fx, fy, fz, fphi = _far_field(nd, n_list, xs, ys, zs, eps2_s)
        ax = 0.0
        ay = 0.0
        az = 0.0
        phi = 0.0
        if mode < 0:
            # gravity-only modes: every opened leaf, Newtonian or Plummer
            ax, ay, az, phi = _point_masses(xi, yi, zi, pd, p_list, eps2)
        h_i = soft[i] if mode >= 0 else 0.0
        if mode >= 0:
            gx, gy, gz, gphi = _far_particles(pf, n_far, xs, ys, zs)
            fx += gx
            fy += gy
            fz += gz
            fphi += gphi
        if mode >= 0 and pairs_elsewhere:
            # every near particle Newtonian (double precision): the hydro force pass has added what
            # softening changes of the pairs inside a support, and their grad-h term
            ax, ay, az, phi = _point_masses(xi, yi, zi, pn, n_near, 0.0)
        elif mode >= 0:
            # the near ones: which pairs lie inside a kernel support (double precision, in a loop that
            # vectorises), ...
            zo_i = zeta_omega[i] if correct else 0.0
            for k in range(n_near):
                dx = xi - pn[0, k]
                dy = yi - pn[1, k]
                dz = zi - pn[2, k]
                r2 = dx * dx + dy * dy + dz * dz
                reach = support * max(h_i, pn[4, k])
                near_r2[k] = r2 if r2 < reach * reach else -1.0  # r2 = 0: the particle itself, inside
            # ... the others as point masses (double precision: close pairs, where single-precision round-off
            # would cost momentum conservation), masked without branches, ...
            for k in range(n_near):
                outside = near_r2[k] < 0.0
                dx = xi - pn[0, k]
                dy = yi - pn[1, k]
                dz = zi - pn[2, k]
                r2 = dx * dx + dy * dy + dz * dz
                inv = 1.0 / math.sqrt(r2 if outside else 1.0)
                m = pn[3, k] if outside else 0.0
                mg = m * inv * inv * inv
                ax -= mg * dx
                ay -= mg * dy
                az -= mg * dz
                phi -= m * inv
            # ... and the softened pairs, selected (without branches) and summed in double precision
            n_sel = 0
            for k in range(n_near):
                sel[n_sel] = k
                n_sel += 1 if near_r2[k] > 0.0 else 0
            inv_hi = 1.0 / h_i
            for t in range(n_sel):
                k = sel[t]
                dx = xi - pn[0, k]
                dy = yi - pn[1, k]
                dz = zi - pn[2, k]
                inv = 1.0 / math.sqrt(near_r2[k])
                r = near_r2[k] * inv
                g, p = pair_softening(mode, r, inv, inv_hi, pn[6, k])
                if correct:
                    g += _grad_h_term(mode, r, h_i, pn[4, k], zo_i, pn[5, k])
                m = pn[3, k]
                ax -= m * g * dx
                ay -= m * g * dy
                az -= m * g * dz
                phi += m * p
        if correct:
            phi += mass[i] * self_potential(mode, h_i)
        acc[i, 0] += G * ax + far_acc * fx
        acc[i, 1] += G * ay + far_acc * fy
        acc[i, 2] += G * az + far_acc * fz
        pot[i] = G * phi + far_pot * fphi + (pot_pairs[i] if pairs_elsewhere else 0.0)


@njit(parallel=True, cache=True)
def tree_gravity(groups, pos, mass, soft, mode, eps, G, zeta_omega, min_reach, start, count, nxt, rmax,
                 node_box, node_data, acc, pot, pot_pairs):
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
    G : float
        Gravitational constant (code units).
    zeta_omega : array
        ``zeta/Omega`` per particle (grad-h term); size 0 turns it off.
    min_reach : float
        Softened interactions reach at least this far [length] (the tree's ``rmax``
        may come from another set of radii).
    start, count, nxt, rmax : tree arrays (:class:`diskjet.core.tree.Tree`)
    node_box, node_data : from :func:`pack_nodes` (the opening angle and moments)
    acc : (N, 3) array
        ``a`` is *added* [length/time^2].
    pot : (N,) array
        Overwritten with the specific potential [length^2/time^2].
    pot_pairs : array
        Size N (kernel modes): the hydro force pass has already added what
        softening changes of every pair inside a kernel support (force and
        grad-h term, :func:`pair_softening_minus_newton`) and left that part
        of the potential here [length^2/time^2]; the walk then sums every
        pair as Newtonian and adds ``pot_pairs`` to ``pot``.  Size 0: the
        walk evaluates the softened pairs itself.

    Returns
    -------
    interactions : int
        Number of particle-node plus particle-particle interactions evaluated.
    """
    total = 0
    # units of the single-precision far field: the root's size and mass
    scale_length = max(node_box[0, 3] - node_box[0, 0], node_box[0, 4] - node_box[0, 1],
                       node_box[0, 5] - node_box[0, 2])
    if scale_length <= 0.0:
        scale_length = 1.0
    scale_mass = node_data[0, 3]
    pairs_elsewhere = mode >= 0 and pot_pairs.size == pos.shape[0]
    n_chunks = (groups.size + _GROUP_CHUNK - 1) // _GROUP_CHUNK
    for chunk in prange(n_chunks):
        # one set of list buffers per chunk of groups (allocating per group costs page faults)
        nd = np.empty((10, _LIST_CAPACITY), dtype=np.float32)   # com x y z, mass, quadrupole xx yy zz xy xz yz
        pd = np.empty((6, _LIST_CAPACITY))    # x y z, mass, h, zeta/omega
        pn = np.empty((7, _LIST_CAPACITY))    # the near ones of pd, and their 1/h
        sel = np.empty(_LIST_CAPACITY, dtype=np.int64)
        near_r2 = np.empty(_LIST_CAPACITY)
        pf = np.empty((4, _LIST_CAPACITY), dtype=np.float32)  # far ones of pd: x y z, mass (scaled)
        for gi in range(chunk * _GROUP_CHUNK, min((chunk + 1) * _GROUP_CHUNK, groups.size)):
            grp = groups[gi]
            reach_g = max(rmax[grp], min_reach)
            n_list, p_list = _walk_group(grp, reach_g, pos, mass, soft, mode, zeta_omega, start, count, nxt,
                                         rmax, node_box, node_data, scale_length, scale_mass, nd, pd)
            while n_list < 0:
                nd = np.empty((10, 2 * nd.shape[1]), dtype=np.float32)
                pd = np.empty((6, 2 * pd.shape[1]))
                pn = np.empty((7, pd.shape[1]))
                sel = np.empty(pd.shape[1], dtype=np.int64)
                near_r2 = np.empty(pd.shape[1])
                pf = np.empty((4, pd.shape[1]), dtype=np.float32)
                n_list, p_list = _walk_group(grp, reach_g, pos, mass, soft, mode, zeta_omega, start, count,
                                             nxt, rmax, node_box, node_data, scale_length, scale_mass, nd, pd)
            _group_forces(grp, n_list, p_list, pos, mass, soft, mode, eps, G, zeta_omega, reach_g, start, count,
                          node_box, scale_length, scale_mass, nd, pd, pn, pf, sel, near_r2, acc, pot,
                          pairs_elsewhere, pot_pairs)
            total += count[grp] * (n_list + p_list)
    return total


@njit(cache=True)
def potential_energy(mass, pot):
    """``1/2 sum_i m_i pot_i`` (energy, code units) of a specific potential from a self-gravity pass.

    A serial sum: one pass of two loads per particle, faster than waking threads, and reproducible.
    """
    e = 0.0
    for i in range(mass.size):
        e += mass[i] * pot[i]
    return 0.5 * e


# ------------------------------------------------------------------- sinks
#: below this many particles the sink passes run on one thread (waking threads costs more)
SERIAL_BELOW = 2048


@njit(inline="always", cache=True)
def _sink_gas_range(lo, hi, pos, mass, acc, update, sink_pos, sink_mass, sink_h, mode, G, partial):
    # particles lo..hi-1: pull of the sinks added to acc (rows with update set, or all if update is empty);
    # reflex sums and energy into partial (S, 4) from every particle
    n_sinks = sink_mass.size
    some = update.size == pos.shape[0]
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
            partial[s, 0] += fm * dx
            partial[s, 1] += fm * dy
            partial[s, 2] += fm * dz
            partial[s, 3] += G * sink_mass[s] * mass[i] * p
        if some and not update[i]:
            continue
        acc[i, 0] += ax
        acc[i, 1] += ay
        acc[i, 2] += az


@njit(parallel=True, cache=True)
def _sink_gas_parallel(pos, mass, acc, update, sink_pos, sink_mass, sink_h, mode, G, partial):
    n = pos.shape[0]
    n_chunks = partial.shape[0]
    per_chunk = (n + n_chunks - 1) // n_chunks
    for c in prange(n_chunks):
        _sink_gas_range(c * per_chunk, min(n, (c + 1) * per_chunk), pos, mass, acc, update, sink_pos, sink_mass,
                        sink_h, mode, G, partial[c])


@njit(cache=True)
def _sink_gas_serial(pos, mass, acc, update, sink_pos, sink_mass, sink_h, mode, G, partial):
    _sink_gas_range(0, pos.shape[0], pos, mass, acc, update, sink_pos, sink_mass, sink_h, mode, G, partial[0])


@njit(cache=True)
def _sink_reduce(partial, sink_moving):
    n_sinks = partial.shape[1]
    sink_acc = np.zeros((n_sinks, 3))
    energy = 0.0
    for c in range(partial.shape[0]):
        for s in range(n_sinks):
            if sink_moving[s]:
                for k in range(3):
                    sink_acc[s, k] += partial[c, s, k]
            energy += partial[c, s, 3]
    return sink_acc, energy


def sink_gas_gravity(pos, mass, acc, sink_pos, sink_mass, sink_h, sink_moving, mode, G, update=None):
    """Pull of the sinks on the particles and the particles' pull on the sinks.

    Each sink ``s`` softens its pull with its own length ``sink_h[s]`` (the
    kernel's ``h`` in kernel modes, the Plummer length otherwise; 0: point
    mass).  The particles' acceleration is *added* to ``acc``; returns
    ``(sink_acc (S, 3), energy)``: the reflex acceleration of each sink (zero
    where ``sink_moving[s]`` is False) and the sink-particle potential energy.
    The reflex sums are made per chunk of particles in a fixed order, so the
    result does not depend on the thread count.  ``update`` (a boolean (N,)
    array, block time steps) limits the particles whose ``acc`` changes; the
    reflex and the energy always come from every particle.  Code units.
    """
    n = pos.shape[0]
    update = _EVERY if update is None else update
    if n < SERIAL_BELOW:
        partial = np.zeros((1, sink_mass.size, 4))
        _sink_gas_serial(pos, mass, acc, update, sink_pos, sink_mass, sink_h, mode, G, partial)
    else:
        partial = np.zeros((64, sink_mass.size, 4))
        _sink_gas_parallel(pos, mass, acc, update, sink_pos, sink_mass, sink_h, mode, G, partial)
    return _sink_reduce(partial, sink_moving)


#: the "every particle" mask of :func:`sink_gas_gravity`
_EVERY = np.zeros(0, dtype=np.bool_)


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
    Writes ``target`` (int64) and returns the number of accreted particles;
    when it returns 0, ``target`` is left as it was (nothing to read).
    """
    n = pos.shape[0]
    n_sinks = sink_mass.size
    # almost always no particle is inside a sink's radius: a branch-free count finds that first
    inside = 0
    for s in range(n_sinks):
        ra = sink_radius[s]
        if ra <= 0.0:
            continue
        ra2 = ra * ra
        sx, sy, sz = sink_pos[s, 0], sink_pos[s, 1], sink_pos[s, 2]
        for i in range(n):
            dx = pos[i, 0] - sx
            dy = pos[i, 1] - sy
            dz = pos[i, 2] - sz
            inside += dx * dx + dy * dy + dz * dz < ra2
    if inside == 0:
        return 0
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


@njit(inline="always", cache=True)
def _orbit_range(lo, hi, pos, sink_pos, sink_mass, sink_h, G, fraction):
    dt_min = np.inf
    for i in range(lo, hi):
        for s in range(sink_mass.size):
            dx = pos[i, 0] - sink_pos[s, 0]
            dy = pos[i, 1] - sink_pos[s, 1]
            dz = pos[i, 2] - sink_pos[s, 2]
            r = max(math.sqrt(dx * dx + dy * dy + dz * dz), sink_h[s])
            if r > 0.0 and sink_mass[s] > 0.0:
                dt = fraction * 2.0 * math.pi * math.sqrt(r * r * r / (G * sink_mass[s]))
                if dt < dt_min:
                    dt_min = dt
    return dt_min


@njit(parallel=True, cache=True)
def _orbit_parallel(pos, sink_pos, sink_mass, sink_h, G, fraction, best):
    n = pos.shape[0]
    n_chunks = best.size
    per_chunk = (n + n_chunks - 1) // n_chunks
    for c in prange(n_chunks):
        best[c] = _orbit_range(c * per_chunk, min(n, (c + 1) * per_chunk), pos, sink_pos, sink_mass, sink_h, G,
                               fraction)


@njit(cache=True)
def _orbit_serial(pos, sink_pos, sink_mass, sink_h, G, fraction):
    return _orbit_range(0, pos.shape[0], pos, sink_pos, sink_mass, sink_h, G, fraction)


@njit(parallel=True, cache=True)
def sink_orbit_timestep_each(active, pos, sink_pos, sink_mass, sink_h, G, fraction, out):
    """``out[i] = min(out[i], fraction 2 pi sqrt(r^3 / (G M_s)))`` over the sinks, for the active particles.

    The per-particle form of :func:`sink_orbit_timestep` (block time steps); code units.
    """
    for a in prange(active.size):
        i = active[a]
        dt = _orbit_range(i, i + 1, pos, sink_pos, sink_mass, sink_h, G, fraction)
        if dt < out[i]:
            out[i] = dt


def sink_orbit_timestep(pos, sink_pos, sink_mass, sink_h, G, fraction):
    """Smallest ``fraction * 2 pi sqrt(r^3 / (G M_s))`` over particles and sinks (time, code units).

    ``r`` is at least ``sink_h[s]`` (inside a softened sink the orbital time
    does not shrink further).
    """
    if pos.shape[0] < SERIAL_BELOW:
        return _orbit_serial(pos, sink_pos, sink_mass, sink_h, G, fraction)
    best = np.empty(64)
    _orbit_parallel(pos, sink_pos, sink_mass, sink_h, G, fraction, best)
    return best.min()


@njit(parallel=True, cache=True)
def sink_pulls(active, pos, acc, sink_pos, sink_mass, sink_h, mode, G, pull):
    """Block steps: the pull of every sink on the active particles, kept per sink and added to ``acc``.

    ``pull[i, 3 s : 3 s + 3]`` is the acceleration of particle ``i`` towards
    sink ``s`` (code units); :func:`sink_reaction` gives each sink the
    opposite momentum whenever the particle is kicked, so the pair's momentum
    is kept exactly however differently the two are stepped.
    """
    n_sinks = sink_mass.size
    for a in prange(active.size):
        i = active[a]
        ax = 0.0
        ay = 0.0
        az = 0.0
        for s in range(n_sinks):
            dx = pos[i, 0] - sink_pos[s, 0]
            dy = pos[i, 1] - sink_pos[s, 1]
            dz = pos[i, 2] - sink_pos[s, 2]
            r2 = dx * dx + dy * dy + dz * dz
            f = 0.0
            if r2 > 0.0:
                h = sink_h[s]
                if h > 0.0:
                    g, p = softened(mode, math.sqrt(r2), h)
                else:
                    g, p = softened(NEWTON, math.sqrt(r2), 1.0)
                f = G * sink_mass[s] * g
            pull[i, 3 * s] = -f * dx
            pull[i, 3 * s + 1] = -f * dy
            pull[i, 3 * s + 2] = -f * dz
            ax -= f * dx
            ay -= f * dy
            az -= f * dz
        acc[i, 0] += ax
        acc[i, 1] += ay
        acc[i, 2] += az


@njit(cache=True)
def sink_reaction(group, mass, pull, sink_mass, sink_moving, dt_half, sink_vel):
    """Block steps: the particles ``group`` were kicked by ``dt_half``; give each moving sink the opposite momentum.

    ``sink_vel[s] -= sum_i m_i pull[i, s] dt_half / M_s`` (a serial sum in
    the order of ``group``, so the result does not depend on the thread count).
    ``dt_half`` (float64 array, code time) holds one half step for every
    particle (size 1) or one per particle of ``group``.
    """
    each = dt_half.size == group.size and group.size > 1
    for s in range(sink_mass.size):
        if not sink_moving[s] or sink_mass[s] <= 0.0:
            continue
        px = 0.0
        py = 0.0
        pz = 0.0
        for a in range(group.size):
            i = group[a]
            m = mass[i] * dt_half[a] if each else mass[i]
            px += m * pull[i, 3 * s]
            py += m * pull[i, 3 * s + 1]
            pz += m * pull[i, 3 * s + 2]
        scale = 1.0 / sink_mass[s] if each else dt_half[0] / sink_mass[s]
        sink_vel[s, 0] -= px * scale
        sink_vel[s, 1] -= py * scale
        sink_vel[s, 2] -= pz * scale

"""Softened pair gravity in code units: the softening modes, their force and potential laws.

Every function takes plain floats or float64 arrays in code units.  A pair at
separation ``r`` interacts through ``a_i = -G m_j g(r) r_ij`` (with
``r_ij = x_i - x_j``) and the potential ``G m_j phi(r)``.  The softening mode is
an integer: a kernel id of :mod:`diskjet.core.kernels` (softening by the SPH
kernel of smoothing length ``h``), ``PLUMMER`` (``g = (r^2 + eps^2)^(-3/2)``) or
``NEWTON`` (no softening).  The passes that sum these pairs are in
:mod:`diskjet.core.gravity_direct` (direct summation), :mod:`diskjet.core.gravity_tree`
(the Barnes-Hut walk) and :mod:`diskjet.core.sinks` (sink particles).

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
"""
import math

import numpy as np
from numba import njit

from .kernels import CUBIC, QUINTIC, WENDLAND_C2, WENDLAND_C4, kernel_dwdr

#: softening mode of a Plummer sphere ``(r^2 + eps^2)^(-1/2)``
PLUMMER = -1
#: no softening (point masses)
NEWTON = -2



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


@njit(cache=True)
def _kernel_softening_compiled(kernel, q):
    # _kernel_softening compiled once and called: inlined into Numba's IR at each of its call sites (every
    # pair law of every kernel) it cost most of the force and density passes' compilation
    return _kernel_softening(kernel, q)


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
    Newtonian (:func:`diskjet.core.gravity_tree.tree_gravity` with ``pot_pairs``).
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
    g, p, d = _kernel_softening_compiled(mode, q)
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
    g, p, d = _kernel_softening_compiled(mode, q)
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
def softened_pair(mode, r2, h_i, h_j, eps):
    """``(g, phi)`` of a pair at squared separation ``r2 > 0`` in any mode: the mean over both smoothing lengths.

    ``h_i``, ``h_j`` are the kernel's smoothing lengths (kernel modes) and
    ``eps`` the Plummer length [length]; returns (1/length^3, 1/length).
    """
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
def grad_h_pair(mode, r, h_i, h_j, zo_i, zo_j):
    """``(zeta_i/Omega_i F(h_i) + zeta_j/Omega_j F(h_j)) / (2 r)``, the grad-h term of a pair (1/length^3).

    It multiplies ``-G m_j r_ij`` like the force factor ``g``; ``zo`` is
    ``zeta/Omega`` of each particle [length^3/mass] and ``F = dW/dr``.
    """
    s = kernel_support(mode)
    f = 0.0
    if r < s * h_i:
        f += zo_i * kernel_dwdr(mode, r, h_i)
    if r < s * h_j:
        f += zo_j * kernel_dwdr(mode, r, h_j)
    return 0.5 * f / r


@njit(inline="always", cache=True)
def add_pair(sums, m, g, p, dx, dy, dz):
    """``(ax, ay, az, phi)`` of a particle with one more pair: ``a -= m g r_ij``, ``phi += m p``.

    ``m`` the partner's mass, ``(g, p)`` the pair's force factor and potential
    (:func:`softened_pair`), ``(dx, dy, dz) = r_ij``; per unit ``G``.
    """
    return sums[0] - m * g * dx, sums[1] - m * g * dy, sums[2] - m * g * dz, sums[3] + m * p

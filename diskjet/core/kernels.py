"""SPH smoothing kernels in 3D.

Every kernel is written as ``W(r, h) = sigma / h^3 * f(q)`` with ``q = r / h`` and
compact support ``q < SUPPORT[kernel]``.  The kernel is chosen by a small integer
(``CUBIC`` ...) so that one compiled pass serves every kernel; the branch is the
same for every pair and costs nothing measurable.

Kernels (3D normalisations):

- ``CUBIC``: M4 cubic spline (Monaghan & Lattanzio 1985), support 2h,
  ``f = 1 - 3/2 q^2 + 3/4 q^3`` (q < 1), ``1/4 (2 - q)^3`` (1 <= q < 2), sigma = 1/pi.
  (The seed proposal's eq. 1 prints the inner branch as ``1/2 (2-q)^3 - (1-q)^3``;
  the normalised form is ``1/4 (2-q)^3 - (1-q)^3``, which is what is used.)
- ``QUINTIC``: M6 quintic spline, support 3h,
  ``f = (3-q)^5 - 6 (2-q)^5 + 15 (1-q)^5`` (terms dropped where negative), sigma = 1/(120 pi).
- ``WENDLAND_C2``: ``(1 - q/2)^4 (1 + 2 q)``, support 2h, sigma = 21/(16 pi) (Dehnen & Aly 2012).
- ``WENDLAND_C4``: ``(1 - q/2)^6 (1 + 3 q + 35/12 q^2)``, support 2h, sigma = 495/(256 pi).

All functions take and return code-unit floats.
"""
import math

import numpy as np
from numba import njit

CUBIC = 0
QUINTIC = 1
WENDLAND_C2 = 2
WENDLAND_C4 = 3

#: kernel name -> integer id used by the compiled passes
KERNEL_IDS = {"cubic": CUBIC, "quintic": QUINTIC, "wendland_c2": WENDLAND_C2, "wendland_c4": WENDLAND_C4}

#: support radius in units of h, indexed by kernel id
SUPPORT = np.array([2.0, 3.0, 2.0, 2.0])

#: default h_fact (h = h_fact (m/rho)^(1/3)) per kernel; neighbour numbers
#: 4/3 pi (SUPPORT h_fact)^3 are about 58, 113, 92 and 137
DEFAULT_H_FACT = np.array([1.2, 1.0, 1.4, 1.6])

def neighbour_number(kernel, h_fact):
    """Expected number of neighbours inside the kernel support for a given h_fact (dimensionless)."""
    return 4.0 / 3.0 * math.pi * (SUPPORT[kernel] * h_fact) ** 3


@njit(cache=True)
def _cubic_shape(q):
    # 1/4 (2-q)_+^3 - (1-q)_+^3 without branches: whether a neighbour is inside q = 1 is a coin toss
    # for the branch predictor, and the pair loops evaluate this twice per pair
    t = max(2.0 - q, 0.0)
    s = max(1.0 - q, 0.0)
    return (0.25 * t * t * t - s * s * s) * (1.0 / math.pi), (3.0 * s * s - 0.75 * t * t) * (1.0 / math.pi)


@njit(cache=True)
def _quintic_shape(q):
    if q >= 3.0:
        return 0.0, 0.0
    s = 1.0 / (120.0 * math.pi)
    t3 = 3.0 - q
    f = t3 ** 5
    df = -5.0 * t3 ** 4
    if q < 2.0:
        t2 = 2.0 - q
        f -= 6.0 * t2 ** 5
        df += 30.0 * t2 ** 4
        if q < 1.0:
            t1 = 1.0 - q
            f += 15.0 * t1 ** 5
            df -= 75.0 * t1 ** 4
    return s * f, s * df


@njit(cache=True)
def _wendland_c2_shape(q):
    if q >= 2.0:
        return 0.0, 0.0
    s = 21.0 / (16.0 * math.pi)
    t = 1.0 - 0.5 * q
    t3 = t * t * t
    return s * t3 * t * (1.0 + 2.0 * q), s * (-5.0 * q) * t3


@njit(cache=True)
def _wendland_c4_shape(q):
    if q >= 2.0:
        return 0.0, 0.0
    s = 495.0 / (256.0 * math.pi)
    t = 1.0 - 0.5 * q
    t5 = t * t * t * t * t
    poly = 1.0 + 3.0 * q + 35.0 / 12.0 * q * q
    dpoly = 3.0 + 35.0 / 6.0 * q
    return s * t5 * t * poly, s * t5 * (-3.0 * poly + t * dpoly)


@njit(inline="always", cache=True)
def shape(kernel, q):
    """Normalised dimensionless kernel ``sigma f(q)`` and its derivative ``sigma df/dq``."""
    # each kernel is a function of its own, which LLVM inlines into the pair loops: with the four bodies
    # inlined into Numba's IR at every call site, the force and density passes compiled 10 s longer
    if kernel == CUBIC:
        return _cubic_shape(q)
    if kernel == QUINTIC:
        return _quintic_shape(q)
    if kernel == WENDLAND_C2:
        return _wendland_c2_shape(q)
    return _wendland_c4_shape(q)


@njit(inline="always", cache=True)
def kernel_w(kernel, r, h):
    """Kernel value ``W(r, h)`` (1/length^3)."""
    f, _ = shape(kernel, r / h)
    return f / (h * h * h)


@njit(inline="always", cache=True)
def kernel_dwdr(kernel, r, h):
    """Radial derivative ``dW/dr`` (1/length^4); the gradient is ``dW/dr * r_vec / r``."""
    _, df = shape(kernel, r / h)
    return df / (h * h * h * h)


@njit(inline="always", cache=True)
def kernel_dwdh(kernel, r, h):
    """Derivative with respect to the smoothing length ``dW/dh`` (1/length^4)."""
    q = r / h
    f, df = shape(kernel, q)
    return -(3.0 * f + q * df) / (h * h * h * h)


@njit(inline="always", cache=True)
def kernel_w_dwdh_dwdr(kernel, r, h):
    """``W``, ``dW/dh`` and ``dW/dr`` from one evaluation of the kernel shape."""
    q = r / h
    f, df = shape(kernel, q)
    inv_h3 = 1.0 / (h * h * h)
    inv_h4 = inv_h3 / h
    return f * inv_h3, -(3.0 * f + q * df) * inv_h4, df * inv_h4


@njit(cache=True)
def kernel_table(kernel, q):
    """Vectorised ``sigma f(q)`` and ``sigma df/dq`` over an array of q (for tests and plots)."""
    f = np.empty(q.size)
    df = np.empty(q.size)
    for k in range(q.size):
        f[k], df[k] = shape(kernel, q[k])
    return f, df

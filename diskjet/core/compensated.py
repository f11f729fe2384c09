"""Error-free transformations of floating-point sums and squares (dimensionless: any code-unit floats).

The magnetic push (:func:`diskjet.core.lorentz.rotate`) keeps a particle's
speed to round-off over any number of rotations by comparing squared speeds
to about 1e-32 relative: these give them as unevaluated sums ``hi + lo``.
"""
from numba import njit

__all__ = ["two_sum", "two_square", "norm2"]


@njit(cache=True)
def two_sum(a, b):
    """``a + b = s + e`` exactly (Knuth); returns ``(s, e)``."""
    s = a + b
    bb = s - a
    return s, (a - (s - bb)) + (b - bb)


@njit(cache=True)
def two_square(a):
    """``a * a = p + e`` exactly (Dekker's split; no fused multiply-add needed); returns ``(p, e)``."""
    p = a * a
    c = 134217729.0 * a
    hi = c - (c - a)
    lo = a - hi
    return p, ((hi * hi - p) + 2.0 * hi * lo) + lo * lo


@njit(cache=True)
def norm2(x, y, z):
    """``x^2 + y^2 + z^2`` as an unevaluated sum ``(hi, lo)``, to about 1e-32 relative."""
    h1, l1 = two_square(x)
    h2, l2 = two_square(y)
    h3, l3 = two_square(z)
    s, e1 = two_sum(h1, h2)
    s, e2 = two_sum(s, h3)
    return s, e1 + e2 + l1 + l2 + l3

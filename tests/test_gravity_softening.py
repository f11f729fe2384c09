"""Kernel-softened gravity (Price & Monaghan 2007) against quadrature of the SPH kernels themselves.

For every kernel of ``diskjet.core.kernels`` the force factor must be the
enclosed mass fraction ``M(q) = 4 pi int_0^q W x^2 dx`` over ``q^3``, the
potential its integral, and ``dphi/dh`` the derivative at fixed ``r``.  The
references are computed here by Gauss-Legendre quadrature of ``kernel_table``
(independent of the hand-written polynomials), piece by piece between the
kernel's breakpoints so the quadrature is exact to round-off.
"""
import numpy as np
import pytest

from diskjet.core import softening as g
from diskjet.core.kernels import CUBIC, KERNEL_IDS, QUINTIC, SUPPORT, kernel_table

BREAKS = {0: (0.0, 1.0, 2.0), 1: (0.0, 1.0, 2.0, 3.0), 2: (0.0, 2.0), 3: (0.0, 2.0)}
NODES, WEIGHTS = np.polynomial.legendre.leggauss(40)


def integrate(f, a, b, kernel):
    """int_a^b f(x) dx, split at the kernel's breakpoints (each piece a polynomial)."""
    cuts = [a] + [c for c in BREAKS[kernel] if a < c < b] + [b]
    total = 0.0
    for lo, hi in zip(cuts[:-1], cuts[1:]):
        x = 0.5 * (hi - lo) * NODES + 0.5 * (hi + lo)
        total += 0.5 * (hi - lo) * float(np.sum(WEIGHTS * f(x)))
    return total


def enclosed(kernel, q):
    return integrate(lambda x: 4 * np.pi * kernel_table(kernel, x)[0] * x ** 2, 0.0, q, kernel)


def potential(kernel, q):
    s = SUPPORT[kernel]
    # P(q) = -1/s - int_q^s M(x)/x^2 dx, with M itself by quadrature (nested, still exact for polynomials)
    return -1.0 / s - integrate(lambda xs: np.array([enclosed(kernel, x) / x ** 2 for x in xs]), q, s, kernel)


QS = np.array([0.05, 0.3, 0.7, 0.999, 1.0, 1.3, 1.77, 1.999, 2.2, 2.7, 2.999])


@pytest.mark.parametrize("name", list(KERNEL_IDS))
def test_force_factor_is_enclosed_mass(name):
    kernel = KERNEL_IDS[name]
    s = SUPPORT[kernel]
    assert enclosed(kernel, s) == pytest.approx(1.0, abs=1e-12)  # the kernel is normalised
    qs = QS[QS < s]
    gh3, _, _ = g.softening_table(kernel, qs)
    for q, value in zip(qs, gh3):
        assert value == pytest.approx(enclosed(kernel, q) / q ** 3, rel=1e-11), q


@pytest.mark.parametrize("name", list(KERNEL_IDS))
def test_potential_is_the_integral_of_the_force(name):
    kernel = KERNEL_IDS[name]
    s = SUPPORT[kernel]
    qs = QS[QS < s]
    _, ph, _ = g.softening_table(kernel, qs)
    for q, value in zip(qs, ph):
        assert value == pytest.approx(potential(kernel, q), rel=1e-10, abs=1e-12), q


@pytest.mark.parametrize("name", list(KERNEL_IDS))
def test_softening_is_newtonian_beyond_the_support_and_continuous(name):
    kernel = KERNEL_IDS[name]
    s = SUPPORT[kernel]
    outside = np.array([s, s * 1.5, 10.0])
    gh3, ph, dh = g.softening_table(kernel, outside)
    assert np.allclose(gh3, 1.0 / outside ** 3, rtol=1e-14)
    assert np.allclose(ph, -1.0 / outside, rtol=1e-14)
    assert np.all(dh == 0.0)
    # continuity across the breakpoints and at the support (to 1e-12 of the value)
    for c in BREAKS[kernel][1:]:
        below = g.softening_table(kernel, np.array([c * (1 - 1e-13)]))
        above = g.softening_table(kernel, np.array([c * (1 + 1e-13)]))
        for b, a in zip(below, above):
            assert b[0] == pytest.approx(a[0], rel=1e-10, abs=1e-12), (c, b, a)


@pytest.mark.parametrize("name", list(KERNEL_IDS))
def test_dphi_dh_matches_finite_differences(name):
    # dphi/dh at fixed r, from phi(r, h) = P(r/h)/h
    kernel = KERNEL_IDS[name]
    r = 0.77
    for h in (0.3, 0.5, 0.9, 2.0):
        step = 1e-4 * h  # truncation error ~1e-8 relative; a smaller step meets cancellation in P(q)
        plus = g.softening_table(kernel, np.array([r / (h + step)]))[1][0] / (h + step)
        minus = g.softening_table(kernel, np.array([r / (h - step)]))[1][0] / (h - step)
        exact = g.softening_table(kernel, np.array([r / h]))[2][0] / h ** 2
        # near the support dphi/dh is a small difference of O(phi/h) terms: tolerance on that scale
        scale = abs(g.softening_table(kernel, np.array([r / h]))[1][0]) / h ** 2
        assert exact == pytest.approx((plus - minus) / (2 * step), rel=1e-6, abs=1e-8 * scale), h


def test_self_potential_and_known_values():
    # phi(0) of the cubic spline is -7/5 h^-1 (Price & Monaghan 2007), quintic -239/210
    assert g.softening_table(CUBIC, np.array([0.0]))[1][0] == pytest.approx(-1.4, rel=1e-15)
    assert g.softening_table(QUINTIC, np.array([0.0]))[1][0] == pytest.approx(-239 / 210, rel=1e-15)
    # the centre of a softened mass: force factor g(0) = 4/3 pi rho(0) = 4/3 for the cubic spline
    assert g.softening_table(CUBIC, np.array([0.0]))[0][0] == pytest.approx(4.0 / 3.0)


def test_plummer_and_newton_modes():
    r = np.array([0.1, 1.0, 3.0])
    gp, pp, _ = g.softening_table(g.PLUMMER, r)  # eps = 1
    assert np.allclose(gp, (r ** 2 + 1) ** -1.5, rtol=1e-15)
    assert np.allclose(pp, -(r ** 2 + 1) ** -0.5, rtol=1e-15)
    gn, pn, _ = g.softening_table(g.NEWTON, r)
    assert np.allclose(gn, r ** -3.0) and np.allclose(pn, -1.0 / r)

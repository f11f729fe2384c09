"""Kernels: normalisation, compact support and derivatives against finite differences."""
import math

import numpy as np
import pytest

from diskjet.core import kernels


@pytest.mark.parametrize("name", list(kernels.KERNEL_IDS))
def test_normalised_to_one(name):
    k = kernels.KERNEL_IDS[name]
    q = np.linspace(0.0, kernels.SUPPORT[k], 400001)
    f, _ = kernels.kernel_table(k, q)
    # integral of 4 pi q^2 f dq; trapezoid error on this grid is ~1e-10
    assert np.trapezoid(4 * math.pi * q * q * f, q) == pytest.approx(1.0, abs=1e-8)


@pytest.mark.parametrize("name", list(kernels.KERNEL_IDS))
def test_compact_support_and_positive(name):
    k = kernels.KERNEL_IDS[name]
    q = np.linspace(0.0, kernels.SUPPORT[k] * 1.5, 3001)
    f, df = kernels.kernel_table(k, q)
    outside = q >= kernels.SUPPORT[k]
    assert np.all(f[outside] == 0.0) and np.all(df[outside] == 0.0)
    assert np.all(f[~outside] > 0.0)
    # monotonically decreasing profiles
    assert np.all(df[~outside][1:] <= 0.0)


@pytest.mark.parametrize("name", list(kernels.KERNEL_IDS))
def test_derivatives_match_finite_differences(name):
    k = kernels.KERNEL_IDS[name]
    rng = np.random.default_rng(0)
    for _ in range(200):
        h = 10 ** rng.uniform(-3, 3)
        r = rng.uniform(0.01, 0.99) * kernels.SUPPORT[k] * h
        eps_r = 1e-6 * h
        fd_r = (kernels.kernel_w(k, r + eps_r, h) - kernels.kernel_w(k, r - eps_r, h)) / (2 * eps_r)
        eps_h = 1e-6 * h
        fd_h = (kernels.kernel_w(k, r, h + eps_h) - kernels.kernel_w(k, r, h - eps_h)) / (2 * eps_h)
        scale = kernels.kernel_w(k, 0.0, h) / h  # typical size of a derivative
        # central differences: truncation ~ eps^2 W''' and round-off ~ 1e-16/eps, both < 1e-7 of the scale
        assert abs(kernels.kernel_dwdr(k, r, h) - fd_r) < 1e-6 * scale
        assert abs(kernels.kernel_dwdh(k, r, h) - fd_h) < 1e-6 * scale
        w, dwdh, dwdr = kernels.kernel_w_dwdh_dwdr(k, r, h)
        # the combined evaluation differs only by the order of the divisions
        np.testing.assert_allclose([w, dwdh, dwdr], [kernels.kernel_w(k, r, h), kernels.kernel_dwdh(k, r, h),
                                                     kernels.kernel_dwdr(k, r, h)], rtol=1e-13)


def test_cubic_spline_matches_monaghan_form():
    # sigma/h^3 [1/4 (2-q)^3 - (1-q)^3] for q < 1 and 1/4 (2-q)^3 for 1 <= q < 2, sigma = 1/pi
    q = np.linspace(0, 2, 101)[:-1]
    expected = np.where(q < 1, 0.25 * (2 - q) ** 3 - (1 - q) ** 3, 0.25 * (2 - q) ** 3) / math.pi
    f, _ = kernels.kernel_table(kernels.CUBIC, q)
    np.testing.assert_allclose(f, expected, rtol=1e-13, atol=1e-16)


def test_neighbour_numbers_of_defaults():
    assert kernels.neighbour_number(kernels.CUBIC, 1.2) == pytest.approx(57.9, abs=0.1)
    assert kernels.neighbour_number(kernels.QUINTIC, 1.0) == pytest.approx(113.1, abs=0.1)

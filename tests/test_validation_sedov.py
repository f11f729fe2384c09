"""Tests of the Sedov-Taylor blast-wave solution in diskjet.validation.sedov.

Reference values: xi_0 = 1.15167 (gamma = 5/3) and 1.033 (gamma = 1.4) for the
spherical blast wave (Sedov 1959; Kamm & Timmes 2007).  Kamm & Timmes (2007)
and the LANL ExactPack standard problems use gamma = 1.4 with blast energies
E = 0.851072 (spherical), 0.311357 (cylindrical) and 0.0673185 (planar), for
which the shock reaches r = 1, 0.75 and 0.5 at t = 1 with rho0 = 1.
"""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from diskjet.validation.sedov import (displacement_radius, sedov_constant, sedov_displacement, sedov_profile,
                                     sedov_radius)

CASES = [
    # gamma, energy, density, time
    (5.0 / 3.0, 1.0, 1.0, 1.0),
    (1.4, 1.0, 1.0, 1.0),
    (1.4, 2.5e3, 0.3, 0.07),
    (1.2, 7.0, 2.0, 3.0),
]


def _radial_grid(big_r, n=200001):
    """Fine uniform radial grid ending exactly on the shock."""
    return np.linspace(0.0, big_r, n)


def test_sedov_constant_gamma_5_3():
    assert sedov_constant(5.0 / 3.0) == pytest.approx(1.15167, rel=1e-4)


def test_sedov_constant_gamma_1_4():
    assert sedov_constant(1.4) == pytest.approx(1.033, rel=2e-3)
    assert sedov_constant(1.4, geometry=3) == sedov_constant(1.4)


def test_kamm_timmes_standard_problems():
    assert sedov_radius(0.851072, 1.0, 1.0, 1.4) == pytest.approx(1.0, rel=1e-5)
    xi_cyl = sedov_constant(1.4, geometry=2)
    assert xi_cyl * 0.311357**0.25 == pytest.approx(0.75, rel=1e-4)
    xi_planar = sedov_constant(1.4, geometry=1)
    assert xi_planar * 0.0673185 ** (1.0 / 3.0) == pytest.approx(0.5, rel=2e-4)


def test_sedov_radius_scaling():
    gamma = 1.4
    r1 = sedov_radius(1.0, 1.0, 1.0, gamma)
    assert r1 == pytest.approx(sedov_constant(gamma), rel=1e-14)
    assert sedov_radius(32.0, 1.0, 1.0, gamma) == pytest.approx(2.0 * r1, rel=1e-12)
    assert sedov_radius(1.0, 1.0 / 32.0, 1.0, gamma) == pytest.approx(2.0 * r1, rel=1e-12)
    assert sedov_radius(1.0, 1.0, 2.0**2.5, gamma) == pytest.approx(2.0 * r1, rel=1e-12)


def test_sedov_constant_increases_with_gamma():
    gammas = [1.1, 1.2, 1.3, 1.4, 1.5, 5.0 / 3.0, 1.9, 2.5, 3.0]
    xi = [sedov_constant(g) for g in gammas]
    assert np.all(np.diff(xi) > 0)


@pytest.mark.parametrize("gamma", [2.0, 7.0, 8.0, 1.0, 0.5])
def test_unsupported_gamma_rejected(gamma):
    with pytest.raises(ValueError):
        sedov_constant(gamma)


def test_invalid_geometry_rejected():
    with pytest.raises(ValueError):
        sedov_constant(1.4, geometry=4)


@pytest.mark.parametrize("gamma,energy,density,time", CASES)
def test_profile_energy_equals_blast_energy(gamma, energy, density, time):
    big_r = sedov_radius(energy, density, time, gamma)
    # uniform grid not aligned with the shock; the cold ambient gas carries no energy
    r = np.linspace(0.0, 1.3 * big_r, 260001)
    rho, v, p = sedov_profile(r, time, energy, density, gamma)
    e_density = 0.5 * rho * v**2 + p / (gamma - 1.0)
    e_total = np.trapezoid(4.0 * np.pi * r**2 * e_density, r)
    assert e_total == pytest.approx(energy, rel=1e-3)


@pytest.mark.parametrize("gamma", [5.0 / 3.0, 1.4])
def test_profile_energy_with_adaptive_quadrature(gamma):
    """Independent check of the energy integral with scipy's adaptive quadrature."""
    energy, density, time = 1.0, 1.0, 1.0
    big_r = sedov_radius(energy, density, time, gamma)

    def integrand(x):
        rho, v, p = sedov_profile(np.array([x]), time, energy, density, gamma)
        return 4.0 * np.pi * x**2 * (0.5 * rho[0] * v[0] ** 2 + p[0] / (gamma - 1.0))

    e_total, _ = quad(integrand, 0.0, big_r, limit=200, epsabs=0.0, epsrel=1e-9)
    assert e_total == pytest.approx(energy, rel=1e-7)


@pytest.mark.parametrize("gamma,energy,density,time", CASES)
def test_profile_mass_conservation(gamma, energy, density, time):
    big_r = sedov_radius(energy, density, time, gamma)
    r = _radial_grid(big_r)
    rho, _, _ = sedov_profile(r, time, energy, density, gamma)
    mass = np.trapezoid(4.0 * np.pi * r**2 * rho, r)
    assert mass == pytest.approx(4.0 / 3.0 * np.pi * big_r**3 * density, rel=1e-3)


@pytest.mark.parametrize("gamma,energy,density,time", CASES)
def test_post_shock_state_is_strong_shock_jump(gamma, energy, density, time):
    big_r = sedov_radius(energy, density, time, gamma)
    shock_speed = 2.0 * big_r / (5.0 * time)
    r = np.linspace(0.0, big_r, 10001)
    rho, v, p = sedov_profile(r, time, energy, density, gamma)

    # peak density at the shock
    assert np.argmax(rho) == r.size - 1
    assert rho[-1] == pytest.approx((gamma + 1.0) / (gamma - 1.0) * density, rel=1e-10)
    # strong-shock Rankine-Hugoniot conditions for shock speed dR/dt = 2R/(5t)
    assert v[-1] == pytest.approx(2.0 * shock_speed / (gamma + 1.0), rel=1e-10)
    assert p[-1] == pytest.approx(2.0 * density * shock_speed**2 / (gamma + 1.0), rel=1e-10)
    # and they follow from conservation across the shock (ambient state at rest, cold)
    assert rho[-1] * (v[-1] - shock_speed) == pytest.approx(-density * shock_speed, rel=1e-10)
    assert p[-1] + rho[-1] * (v[-1] - shock_speed) ** 2 == pytest.approx(density * shock_speed**2, rel=1e-10)


def test_shock_speed_matches_derivative_of_radius():
    gamma, energy, density, time = 1.4, 3.0, 0.5, 2.0
    dt = 1e-6 * time
    d_num = (sedov_radius(energy, density, time + dt, gamma) - sedov_radius(energy, density, time - dt, gamma)) / (2 * dt)
    assert d_num == pytest.approx(2.0 * sedov_radius(energy, density, time, gamma) / (5.0 * time), rel=1e-8)


def test_ambient_state_outside_the_shock():
    gamma, energy, density, time = 5.0 / 3.0, 1.0, 0.7, 0.5
    big_r = sedov_radius(energy, density, time, gamma)
    r = big_r * np.array([1.0 + 1e-12, 1.01, 2.0, 10.0])
    rho, v, p = sedov_profile(r, time, energy, density, gamma)
    np.testing.assert_array_equal(rho, density)
    np.testing.assert_array_equal(v, 0.0)
    np.testing.assert_array_equal(p, 0.0)


@pytest.mark.parametrize("gamma", [5.0 / 3.0, 1.4])
def test_central_behaviour(gamma):
    """Near the centre v = 2 r / (5 gamma t), the density vanishes and the pressure is finite."""
    energy, density, time = 1.0, 1.0, 1.0
    big_r = sedov_radius(energy, density, time, gamma)
    r = big_r * np.array([0.0, 1e-4, 1e-3])
    rho, v, p = sedov_profile(r, time, energy, density, gamma)
    np.testing.assert_allclose(v[1:], 2.0 * r[1:] / (5.0 * gamma * time), rtol=1e-6)
    assert rho[0] == 0.0 and np.all(rho[1:] < 1e-6 * density)
    assert v[0] == 0.0
    assert 0.0 < p[0] == pytest.approx(p[1], rel=1e-6)


@pytest.mark.parametrize("gamma", [5.0 / 3.0, 1.4, 1.2])
def test_profiles_are_monotone(gamma):
    big_r = sedov_radius(1.0, 1.0, 1.0, gamma)
    r = np.linspace(0.0, big_r, 5001)
    rho, v, p = sedov_profile(r, 1.0, 1.0, 1.0, gamma)
    # allow round-off in the nearly flat central pressure and density
    assert np.all(np.diff(rho) >= -1e-13 * rho[-1])
    assert np.all(np.diff(v) > 0.0)
    assert np.all(np.diff(p) >= -1e-13 * p[-1])


@pytest.mark.parametrize("gamma", [5.0 / 3.0, 1.4])
def test_profile_satisfies_spherical_euler_equations(gamma):
    """Finite-difference residuals of continuity, momentum and entropy equations vanish."""
    energy, density, time = 1.0, 1.0, 1.0
    big_r = sedov_radius(energy, density, time, gamma)
    r = big_r * np.linspace(0.3, 0.95, 27)
    h = 1e-5 * big_r
    k = 1e-5 * time

    def prof(rr, tt):
        return sedov_profile(rr, tt, energy, density, gamma)

    rho, v, p = prof(r, time)
    rho_rp, v_rp, p_rp = prof(r + h, time)
    rho_rm, v_rm, p_rm = prof(r - h, time)
    rho_tp, v_tp, p_tp = prof(r, time + k)
    rho_tm, v_tm, p_tm = prof(r, time - k)

    def d_r(fp, fm):
        return (fp - fm) / (2 * h)

    def d_t(fp, fm):
        return (fp - fm) / (2 * k)

    shock_speed = 0.4 * big_r / time
    rho_scale = (gamma + 1.0) / (gamma - 1.0) * density * shock_speed / big_r
    v_scale = shock_speed**2 / big_r

    flux_p = (r + h) ** 2 * rho_rp * v_rp
    flux_m = (r - h) ** 2 * rho_rm * v_rm
    continuity = d_t(rho_tp, rho_tm) + d_r(flux_p, flux_m) / r**2
    momentum = d_t(v_tp, v_tm) + v * d_r(v_rp, v_rm) + d_r(p_rp, p_rm) / rho

    def s_(pp, rr):
        return np.log(pp) - gamma * np.log(rr)

    entropy = d_t(s_(p_tp, rho_tp), s_(p_tm, rho_tm)) + v * d_r(s_(p_rp, rho_rp), s_(p_rm, rho_rm))

    np.testing.assert_allclose(continuity / rho_scale, 0.0, atol=1e-6)
    np.testing.assert_allclose(momentum / v_scale, 0.0, atol=1e-6)
    np.testing.assert_allclose(entropy * time, 0.0, atol=1e-6)


def test_self_similarity():
    """rho, v / (R/t), p / (rho0 R^2/t^2) depend on r / R only."""
    gamma, energy, density = 1.4, 1.0, 1.0
    lam = np.linspace(0.0, 1.0, 101)
    ref = None
    for time in (0.1, 1.0, 17.0):
        big_r = sedov_radius(energy, density, time, gamma)
        rho, v, p = sedov_profile(lam * big_r, time, energy, density, gamma)
        scaled = np.stack([rho, v * time / big_r, p * time**2 / (density * big_r**2)])
        if ref is None:
            ref = scaled
        else:
            np.testing.assert_allclose(scaled, ref, rtol=1e-9, atol=1e-13)


def test_profile_rejects_nonpositive_time():
    with pytest.raises(ValueError):
        sedov_profile(np.array([0.1]), 0.0, 1.0, 1.0, 1.4)


def test_profile_shape_follows_input():
    r = np.linspace(0.0, 2.0, 12).reshape(3, 4)
    out = sedov_profile(r, 1.0, 1.0, 1.0, 5.0 / 3.0)
    assert all(a.shape == (3, 4) for a in out)
    assert math.isclose(out[0][0, 0], 0.0, abs_tol=1e-300)


@pytest.mark.parametrize("gamma", [5.0 / 3.0, 1.4, 1.2])
def test_displacement_of_the_swept_gas(gamma):
    """The mass-weighted radial displacement against an independent integral on a radial grid.

    On a grid of 400001 radii (trapezoidal rule, second order: 1e-8 relative on
    this profile) each shell's radius before the blast follows from the mass
    inside it; the closed form's s-grid integral must agree to 1e-6, and the
    mass swept inside the shock must be the ambient mass of its sphere.
    """
    energy, density, time = 1.0, 1.3, 0.7
    big_r = sedov_radius(energy, density, time, gamma)
    r = np.linspace(0.0, big_r, 400001)
    rho, _, _ = sedov_profile(r, time, energy, density, gamma)
    dm = 4.0 * np.pi * r ** 2 * rho
    mass = np.concatenate([[0.0], np.cumsum(0.5 * (dm[1:] + dm[:-1]) * np.diff(r))])
    assert mass[-1] == pytest.approx(4.0 / 3.0 * np.pi * big_r ** 3 * density, rel=1e-6)
    r0 = np.cbrt(3.0 * mass / (4.0 * np.pi * density))
    integral = np.trapezoid((r - r0) * dm, r)
    assert sedov_displacement(big_r, density, gamma) == pytest.approx(integral, rel=1e-6)
    # a shock at R moves the gas by R^4: twice the radius, 16 times the displacement; and the inverse
    assert sedov_displacement(2 * big_r, density, gamma) == pytest.approx(16 * integral, rel=1e-6)
    assert displacement_radius(integral, density, gamma) == pytest.approx(big_r, rel=1e-6)


def test_displacement_radius_needs_gas_moved_outwards():
    with pytest.raises(ValueError, match="displacement must be positive"):
        displacement_radius(-1.0, 1.0, 5.0 / 3.0)

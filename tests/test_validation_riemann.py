"""Tests of the exact Riemann solver in diskjet.validation.riemann.

Reference values: E. F. Toro, "Riemann Solvers and Numerical Methods for Fluid
Dynamics", 3rd ed. (Springer 2009), Table 4.1 (initial data of tests 1-5,
gamma = 1.4) and Table 4.2 (exact star-region pressure, velocity and densities,
tabulated to 5-6 significant figures).  Note that the star velocity of test 5
in Table 4.2 is u* = 8.68975 (19.5975 is the left-state velocity of that test
and the star velocity of test 3).

The binned L1 error of the shock-tube benchmark (``binned_l1``) is tested on
the exact solution itself: a bin that holds a jump differs from its centre
value, so the measure has a floor of its own, first order in the bin width
(the jumps do not move with resolution, the bins that hold them shrink), and
second order where the solution is smooth; a simulation's error cannot be
measured below it.
"""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from diskjet.validation.riemann import binned_l1, exact_riemann, star_state

GAMMA = 1.4
SOD = (1.0, 0.0, 1.0, 0.125, 0.0, 0.1)

# Toro (2009) Table 4.1: (rho_L, u_L, p_L, rho_R, u_R, p_R)
TORO_TESTS = {
    1: (1.0, 0.0, 1.0, 0.125, 0.0, 0.1),
    2: (1.0, -2.0, 0.4, 1.0, 2.0, 0.4),
    3: (1.0, 0.0, 1000.0, 1.0, 0.0, 0.01),
    4: (1.0, 0.0, 0.01, 1.0, 0.0, 100.0),
    5: (5.99924, 19.5975, 460.894, 5.99242, -6.19633, 46.0950),
}

# Toro (2009) Table 4.2: p*, u*, rho*_L, rho*_R; each value with half a unit
# of its last tabulated digit as absolute tolerance.
TORO_STAR = {
    1: ((0.30313, 5e-6), (0.92745, 5e-6), (0.42632, 5e-6), (0.26557, 5e-6)),
    2: ((0.00189, 5e-6), (0.00000, 5e-6), (0.02185, 5e-6), (0.02185, 5e-6)),
    3: ((460.894, 5e-4), (19.5975, 5e-5), (0.57506, 5e-6), (5.99924, 5e-6)),
    4: ((46.0950, 5e-5), (-6.19633, 5e-6), (5.99242, 5e-6), (0.57511, 5e-6)),
    5: ((1691.64, 5e-3), (8.68975, 5e-6), (14.2823, 5e-5), (31.0426, 5e-5)),
}


def _sound_speed(rho, p, gamma=GAMMA):
    return math.sqrt(gamma * p / rho)


def _reference_star_pressure(rho_l, u_l, p_l, rho_r, u_r, p_r, gamma=GAMMA):
    """Independent root of Toro's pressure function with scipy's Brent method."""

    def f_k(p, rho, pk):
        if p > pk:
            a = 2.0 / ((gamma + 1.0) * rho)
            b = (gamma - 1.0) / (gamma + 1.0) * pk
            return (p - pk) * math.sqrt(a / (p + b))
        c = _sound_speed(rho, pk, gamma)
        return 2.0 * c / (gamma - 1.0) * ((p / pk) ** ((gamma - 1.0) / (2.0 * gamma)) - 1.0)

    def f(p):
        return f_k(p, rho_l, p_l) + f_k(p, rho_r, p_r) + (u_r - u_l)

    p_star = brentq(f, 1e-14, 100.0 * max(p_l, p_r), xtol=1e-15, rtol=1e-14, maxiter=500)
    u_star = 0.5 * (u_l + u_r) + 0.5 * (f_k(p_star, rho_r, p_r) - f_k(p_star, rho_l, p_l))
    return p_star, u_star


@pytest.mark.parametrize("test", sorted(TORO_TESTS))
def test_star_state_matches_toro_table_4_2(test):
    data = TORO_TESTS[test]
    (p_ref, p_tol), (u_ref, u_tol), _, _ = TORO_STAR[test]
    p_star, u_star = star_state(*data, GAMMA)
    # rel=1e-5 absorbs the rounding of the tabulated initial data of test 5.
    assert p_star == pytest.approx(p_ref, rel=1e-5, abs=p_tol)
    assert u_star == pytest.approx(u_ref, rel=1e-5, abs=u_tol)


def test_sod_star_state_five_digits():
    p_star, u_star = star_state(*SOD, GAMMA)
    assert round(p_star, 5) == 0.30313
    assert round(u_star, 5) == 0.92745


@pytest.mark.parametrize("test", sorted(TORO_TESTS))
def test_star_densities_match_toro_table_4_2(test):
    data = TORO_TESTS[test]
    _, _, (rl_ref, rl_tol), (rr_ref, rr_tol) = TORO_STAR[test]
    _, u_star = star_state(*data, GAMMA)
    rho, u, p = exact_riemann(np.array([u_star - 1e-9, u_star + 1e-9]), 1.0, *data, GAMMA)
    assert rho[0] == pytest.approx(rl_ref, rel=1e-5, abs=rl_tol)
    assert rho[1] == pytest.approx(rr_ref, rel=1e-5, abs=rr_tol)
    # pressure and velocity are continuous across the contact
    assert p[0] == pytest.approx(p[1], rel=1e-12)
    assert u[0] == pytest.approx(u[1], rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("test", sorted(TORO_TESTS))
def test_star_state_agrees_with_independent_root(test):
    data = TORO_TESTS[test]
    p_star, u_star = star_state(*data, GAMMA)
    p_ref, u_ref = _reference_star_pressure(*data)
    assert p_star == pytest.approx(p_ref, rel=1e-10)
    assert u_star == pytest.approx(u_ref, rel=1e-10, abs=1e-10)


def test_sod_profile_waves_at_t_0_2():
    t, x0 = 0.2, 0.3
    p_star, u_star = star_state(*SOD, GAMMA)
    c_l = _sound_speed(1.0, 1.0)
    c_star_l = c_l * (p_star / 1.0) ** ((GAMMA - 1.0) / (2.0 * GAMMA))
    x_head = x0 - c_l * t
    x_tail = x0 + (u_star - c_star_l) * t
    x_contact = x0 + u_star * t
    x_shock = x0 + 1.75216 * t  # Sod right-shock speed
    eps = 1e-4

    probe = np.array(
        [
            x_head - eps,  # undisturbed left
            x_tail + eps,  # left star plateau
            x_contact - eps,
            x_contact + eps,  # right star plateau
            x_shock - eps,
            x_shock + eps,  # undisturbed right
        ]
    )
    rho, u, p = exact_riemann(probe, t, *SOD, GAMMA, x0=x0)
    np.testing.assert_allclose(rho[0], 1.0)
    np.testing.assert_allclose(rho[1:3], 0.42632, atol=5e-6)
    np.testing.assert_allclose(rho[3:5], 0.26557, atol=5e-6)
    np.testing.assert_allclose(rho[5], 0.125)
    np.testing.assert_allclose(u[1:5], u_star, rtol=1e-12)
    np.testing.assert_allclose(p[1:5], p_star, rtol=1e-12)
    np.testing.assert_allclose([u[0], u[5]], 0.0)
    np.testing.assert_allclose([p[0], p[5]], [1.0, 0.1])

    # the shock sits within eps of x0 + 1.75216 t: the jump is resolved there
    x = np.linspace(x_shock - 10 * eps, x_shock + 10 * eps, 2001)
    rho_fine, _, _ = exact_riemann(x, t, *SOD, GAMMA, x0=x0)
    x_jump = x[np.argmax(rho_fine < 0.2)]
    assert abs(x_jump - x_shock) <= 5e-6 * t + 2 * (x[1] - x[0])

    # rarefaction head: first point where the density starts to drop
    x = np.linspace(x_head - 10 * eps, x_head + 10 * eps, 2001)
    rho_fine, _, _ = exact_riemann(x, t, *SOD, GAMMA, x0=x0)
    x_drop = x[np.argmax(rho_fine < 1.0)]
    assert abs(x_drop - x_head) <= 2 * (x[1] - x[0])


def test_sod_shock_obeys_rankine_hugoniot():
    t = 0.2
    rho, u, p = exact_riemann(np.array([1.75 * t - 1e-3, 1.76 * t]), t, *SOD, GAMMA)
    s = 1.75216
    # mass and momentum fluxes in the shock frame are continuous
    m1, m2 = rho[0] * (u[0] - s), rho[1] * (u[1] - s)
    assert m1 == pytest.approx(m2, rel=1e-5)
    assert p[0] + rho[0] * (u[0] - s) ** 2 == pytest.approx(p[1] + rho[1] * (u[1] - s) ** 2, rel=1e-5)


def test_rarefaction_fan_is_a_simple_wave():
    t = 0.2
    p_star, u_star = star_state(*SOD, GAMMA)
    c_l = _sound_speed(1.0, 1.0)
    c_star_l = c_l * p_star ** ((GAMMA - 1.0) / (2.0 * GAMMA))
    x = np.linspace(-c_l * t, (u_star - c_star_l) * t, 101)[1:-1]
    rho, u, p = exact_riemann(x, t, *SOD, GAMMA)
    c = np.sqrt(GAMMA * p / rho)
    # left-facing characteristics through the origin: u - c = x / t
    np.testing.assert_allclose(u - c, x / t, rtol=1e-12, atol=1e-12)
    # isentropic, and the Riemann invariant u + 2c/(gamma - 1) is that of the left state
    np.testing.assert_allclose(p / rho**GAMMA, 1.0, rtol=1e-12)
    np.testing.assert_allclose(u + 2.0 * c / (GAMMA - 1.0), 2.0 * c_l / (GAMMA - 1.0), rtol=1e-12)


def test_sod_mass_conservation():
    x = np.linspace(-1.0, 1.0, 400001)
    rho0, _, _ = exact_riemann(x, 0.0, *SOD, GAMMA)
    rho, _, _ = exact_riemann(x, 0.2, *SOD, GAMMA)
    m0 = np.trapezoid(rho0, x)
    m1 = np.trapezoid(rho, x)
    assert m0 == pytest.approx(1.125, rel=1e-4)
    assert m1 == pytest.approx(m0, rel=1e-3)


@pytest.mark.parametrize("test", sorted(TORO_TESTS))
def test_conservation_of_mass_momentum_energy(test):
    """Integrals over a box wider than the waves change only through boundary fluxes."""
    data = TORO_TESTS[test]
    rho_l, u_l, p_l, rho_r, u_r, p_r = data
    t = 0.01
    x = np.linspace(-4.0, 4.0, 800001)
    rho, u, p = exact_riemann(x, t, *data, GAMMA)
    en = p / (GAMMA - 1.0) + 0.5 * rho * u**2

    def total_energy(rho_, u_, p_):
        return p_ / (GAMMA - 1.0) + 0.5 * rho_ * u_**2

    e_l, e_r = total_energy(rho_l, u_l, p_l), total_energy(rho_r, u_r, p_r)
    half = 4.0
    mass0 = half * (rho_l + rho_r)
    mom0 = half * (rho_l * u_l + rho_r * u_r)
    en0 = half * (e_l + e_r)
    # fluxes through x = -4 (in) and x = +4 (out)
    mass_exp = mass0 + t * (rho_l * u_l - rho_r * u_r)
    mom_exp = mom0 + t * ((rho_l * u_l**2 + p_l) - (rho_r * u_r**2 + p_r))
    en_exp = en0 + t * ((e_l + p_l) * u_l - (e_r + p_r) * u_r)
    assert np.trapezoid(rho, x) == pytest.approx(mass_exp, rel=1e-4)
    assert np.trapezoid(rho * u, x) == pytest.approx(mom_exp, rel=1e-4, abs=1e-4 * mass0)
    assert np.trapezoid(en, x) == pytest.approx(en_exp, rel=1e-4)


@pytest.mark.parametrize("test", [1, 3, 5])
def test_mirror_symmetry(test):
    rho_l, u_l, p_l, rho_r, u_r, p_r = TORO_TESTS[test]
    t, x0 = 0.012, 0.1
    # irregular sample points that avoid the discontinuities
    x = x0 + np.sort(np.random.default_rng(1).uniform(-0.7, 0.7, 5001))
    rho, u, p = exact_riemann(x, t, rho_l, u_l, p_l, rho_r, u_r, p_r, GAMMA, x0=x0)
    rho_m, u_m, p_m = exact_riemann(-x, t, rho_r, -u_r, p_r, rho_l, -u_l, p_l, GAMMA, x0=-x0)
    np.testing.assert_allclose(rho_m, rho, rtol=1e-12)
    np.testing.assert_allclose(u_m, -u, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(p_m, p, rtol=1e-12)

    p_star, u_star = star_state(rho_l, u_l, p_l, rho_r, u_r, p_r, GAMMA)
    p_star_m, u_star_m = star_state(rho_r, -u_r, p_r, rho_l, -u_l, p_l, GAMMA)
    assert p_star_m == pytest.approx(p_star, rel=1e-12)
    assert u_star_m == pytest.approx(-u_star, rel=1e-12)


def test_initial_states_at_t_zero():
    x = np.array([-1.0, -1e-12, 0.0, 0.5])
    rho, u, p = exact_riemann(x, 0.0, 1.0, 0.3, 2.0, 0.5, -0.1, 0.7, GAMMA)
    np.testing.assert_array_equal(rho, [1.0, 1.0, 0.5, 0.5])
    np.testing.assert_array_equal(u, [0.3, 0.3, -0.1, -0.1])
    np.testing.assert_array_equal(p, [2.0, 2.0, 0.7, 0.7])


def test_output_shape_follows_input():
    x = np.linspace(-0.5, 0.5, 12).reshape(3, 4)
    out = exact_riemann(x, 0.1, *SOD, GAMMA)
    assert all(a.shape == (3, 4) for a in out)


def test_two_rarefaction_problem_is_exact_on_first_guess():
    """Toro test 2 is a symmetric double rarefaction: u* = 0, p* from the closed form."""
    data = TORO_TESTS[2]
    p_star, u_star = star_state(*data, GAMMA)
    c = _sound_speed(1.0, 0.4)
    z = (GAMMA - 1.0) / (2.0 * GAMMA)
    p_closed = 0.4 * ((c - 0.5 * (GAMMA - 1.0) * 2.0) / c) ** (1.0 / z)
    assert p_star == pytest.approx(p_closed, rel=1e-12)
    assert u_star == pytest.approx(0.0, abs=1e-14)


@pytest.mark.parametrize(
    "states",
    [
        (1.0, -5.0, 0.4, 1.0, 5.0, 0.4),  # Toro test-2 gas pulled apart too fast
        (1.0, -4.0, 0.4, 1.0, 4.0, 0.4),
        (1.0, -10.0, 1.0, 0.125, 10.0, 0.1),
    ],
)
def test_vacuum_generation_raises(states):
    rho_l, u_l, p_l, rho_r, u_r, p_r = states
    assert 2.0 * (_sound_speed(rho_l, p_l) + _sound_speed(rho_r, p_r)) / (GAMMA - 1.0) <= u_r - u_l
    with pytest.raises(ValueError, match="pressure positivity"):
        star_state(*states, GAMMA)
    with pytest.raises(ValueError, match="pressure positivity"):
        exact_riemann(np.linspace(-1, 1, 5), 0.1, *states, GAMMA)


@pytest.mark.parametrize(
    "states",
    [
        (0.0, 0.0, 1.0, 0.125, 0.0, 0.1),
        (1.0, 0.0, -1.0, 0.125, 0.0, 0.1),
        (1.0, 0.0, 1.0, 0.125, 0.0, 0.0),
    ],
)
def test_nonpositive_states_rejected(states):
    with pytest.raises(ValueError):
        star_state(*states, GAMMA)


def test_other_gamma_strong_shock_limit():
    """A very strong right shock approaches the density ratio (gamma+1)/(gamma-1)."""
    gamma = 5.0 / 3.0
    data = (1.0, 0.0, 1e10, 1.0, 0.0, 1.0)
    p_star, u_star = star_state(*data, gamma)
    rho, _, _ = exact_riemann(np.array([u_star * (1.0 + 1e-6)]), 1.0, *data, gamma)
    assert rho[0] == pytest.approx((gamma + 1.0) / (gamma - 1.0), rel=1e-3)
    p_ref, u_ref = _reference_star_pressure(*data, gamma=gamma)
    assert p_star == pytest.approx(p_ref, rel=1e-10)


def _bin_means_by_quadrature(edges, t):
    """Exact bin averages of the Sod density, integrating piece by piece between the waves (scipy quad)."""
    from scipy.integrate import quad

    p_star, u_star = star_state(*SOD, GAMMA)
    c_l = _sound_speed(1.0, 1.0)
    c_star = c_l * p_star ** ((GAMMA - 1.0) / (2.0 * GAMMA))
    waves = [-c_l * t, (u_star - c_star) * t, u_star * t, 1.75216 * t]

    def rho(x):
        return exact_riemann(np.array([x]), t, *SOD, GAMMA)[0][0]

    return np.array([quad(rho, a, b, points=[w for w in waves if a < w < b] or None, limit=200)[0] / (b - a)
                     for a, b in zip(edges[:-1], edges[1:])])


def test_binned_l1_of_the_exact_solution_is_its_floor():
    """The measure of the benchmark, applied to the exact solution itself: what it cannot resolve.

    Each bin's mean is compared with the exact value at the bin centre, so a
    bin that holds a jump contributes up to half the jump: the floor is at most
    sum |jumps| w / (4 reach) (0.0019 in density for the 0.01 bins over
    |x| < 0.4; first order in the bin width w), and the smooth rarefaction adds
    O(w^2).  The measure of densely sampled exact profiles must equal the
    floor computed from exact bin averages (quadrature), to the sampling's
    accuracy.
    """
    t = 0.2
    x = np.linspace(-0.5, 0.5, 2_000_001)
    exact = exact_riemann(x, t, *SOD, GAMMA)
    floor = binned_l1(x, exact, t, SOD, GAMMA)
    edges = -0.4 + 0.01 * np.arange(81)
    centres = 0.5 * (edges[1:] + edges[:-1])
    by_quadrature = np.mean(np.abs(_bin_means_by_quadrature(edges, t) - exact_riemann(centres, t, *SOD, GAMMA)[0]))
    # the dense sampling puts 2500 points in a bin: its mean is the bin average to about 1/2500 of a jump
    assert floor[0] == pytest.approx(by_quadrature, rel=1e-3)
    jumps = (0.42632 - 0.26557) + (0.26557 - 0.125)  # contact and shock
    for width in (0.02, 0.01, 0.005):
        rho_floor = binned_l1(x, exact, t, SOD, GAMMA, bin_width=width)[0]
        assert rho_floor <= jumps * width / (4 * 0.4) + 2 * width ** 2
    assert floor[0] < 0.0097 / 5  # far below the benchmark's targets


def test_binned_l1_leaves_out_empty_bins_and_checks_its_bins():
    # three planes of particles in 80 bins: only their three bins count
    x = np.repeat([-0.305, 0.0, 0.305], 4)
    rho = np.full(x.size, 1.0)
    exact = exact_riemann(np.array([-0.305, 0.005, 0.305]), 0.2, *SOD, GAMMA)[0]
    # x = 0 lies on a bin edge: it belongs to the bin [0, 0.01), compared at its centre 0.005
    assert binned_l1(x, (rho,), 0.2, SOD, GAMMA) == (pytest.approx(np.mean(np.abs(1.0 - exact)), rel=1e-12),)
    with pytest.raises(ValueError, match="reach"):
        binned_l1(x, (rho,), 0.2, SOD, GAMMA, bin_width=0.03)

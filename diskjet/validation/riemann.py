"""Exact solution of the Riemann problem for the 1D Euler equations of an ideal gas.

The initial data are two constant states separated by a discontinuity at ``x0``::

    (rho, u, p) = (rho_l, u_l, p_l)  for x < x0,
    (rho, u, p) = (rho_r, u_r, p_r)  for x >= x0,

with the equation of state ``p = (gamma - 1) rho e``.  All quantities are plain
floats (or numpy arrays for positions) in any consistent system of units; the
solver is written in dimensionless code units and never converts anything.

Method (Toro 2009, "Riemann Solvers and Numerical Methods for Fluid Dynamics",
3rd ed., chapter 4):

* The star-region pressure ``p*`` is the root of the pressure function

      f(p) = f_L(p) + f_R(p) + (u_r - u_l) = 0,

  where, for K = L, R, with sound speed ``c_K = sqrt(gamma p_K / rho_K)``,

      f_K(p) = (p - p_K) sqrt(A_K / (p + B_K))                 if p > p_K (shock),
      f_K(p) = 2 c_K / (gamma - 1) [(p / p_K)^z - 1]           if p <= p_K (rarefaction),

  ``A_K = 2 / ((gamma + 1) rho_K)``, ``B_K = (gamma - 1) / (gamma + 1) p_K`` and
  ``z = (gamma - 1) / (2 gamma)``  (Toro eqs. 4.6-4.8).  ``f`` is monotone
  increasing and concave, so the root is unique.  It is found by Newton-Raphson
  started from the two-rarefaction approximation (Toro eq. 4.46)

      p_TR = [(c_L + c_R - (gamma - 1)/2 (u_r - u_l)) / (c_L / p_L^z + c_R / p_R^z)]^(1/z),

  safeguarded by a bracketing interval (a bisection step replaces any Newton
  step that leaves the bracket).  Iterations stop when the relative change
  ``2 |p_new - p_old| / (p_new + p_old)`` falls below ``tol``.

* The star velocity is ``u* = (u_l + u_r)/2 + (f_R(p*) - f_L(p*))/2`` (Toro eq. 4.9).

* A positive ``p*`` exists only if the pressure positivity condition
  (Toro eq. 4.40)

      (Delta u)_crit = 2 c_L / (gamma - 1) + 2 c_R / (gamma - 1) > u_r - u_l

  holds; otherwise the two rarefactions separate the gas by a vacuum, which is
  not handled here (``ValueError``).

* The solution is self-similar in ``S = (x - x0) / t`` and is sampled
  following Toro section 4.5: shock densities from the Rankine-Hugoniot
  relations, rarefaction densities from the isentropic law, and inside a fan

      c = 2/(gamma + 1) [c_L + (gamma - 1)/2 (u_l - S)],   u = 2/(gamma + 1) [c_L + (gamma - 1)/2 u_l + S],
      rho = rho_l (c / c_L)^(2/(gamma - 1)),               p = p_l (c / c_L)^(2 gamma/(gamma - 1))

  (and the mirror formulas for a right-facing fan).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["star_state", "exact_riemann", "binned_l1"]


def _check_states(rho_l, p_l, rho_r, p_r, gamma):
    if not gamma > 1.0:
        raise ValueError(f"gamma must exceed 1, got {gamma!r}")
    for name, val in (("rho_l", rho_l), ("p_l", p_l), ("rho_r", rho_r), ("p_r", p_r)):
        if not (np.isfinite(val) and val > 0.0):
            raise ValueError(f"{name} must be finite and positive, got {val!r}")


def _pressure_branch(p, rho_k, p_k, c_k, gamma):
    """Value and derivative of Toro's f_K(p) for one side of the discontinuity."""
    if p > p_k:
        a_k = 2.0 / ((gamma + 1.0) * rho_k)
        b_k = (gamma - 1.0) / (gamma + 1.0) * p_k
        q = math.sqrt(a_k / (p + b_k))
        f = (p - p_k) * q
        df = q * (1.0 - 0.5 * (p - p_k) / (p + b_k))
    else:
        z = (gamma - 1.0) / (2.0 * gamma)
        pr = p / p_k
        f = 2.0 * c_k / (gamma - 1.0) * (pr**z - 1.0)
        df = pr ** (-(gamma + 1.0) / (2.0 * gamma)) / (rho_k * c_k) if p > 0.0 else math.inf
    return f, df


def star_state(rho_l, u_l, p_l, rho_r, u_r, p_r, gamma, tol=1e-12):
    """Pressure and velocity ``(p*, u*)`` of the star region of the exact Riemann problem.

    Parameters
    ----------
    rho_l, u_l, p_l : float
        Density, velocity and pressure of the left state (code units).
    rho_r, u_r, p_r : float
        Density, velocity and pressure of the right state (same units).
    gamma : float
        Adiabatic index of the ideal gas (> 1).
    tol : float
        Relative convergence tolerance on ``p*`` of the Newton-Raphson iteration
        on Toro's pressure function, started from the two-rarefaction guess.

    Returns
    -------
    (p_star, u_star) : tuple of float

    Raises
    ------
    ValueError
        For non-positive densities or pressures, ``gamma <= 1``, or initial
        states that generate a vacuum, i.e. that violate the pressure
        positivity condition ``2 (c_l + c_r) / (gamma - 1) > u_r - u_l``.
    """
    rho_l, u_l, p_l = float(rho_l), float(u_l), float(p_l)
    rho_r, u_r, p_r = float(rho_r), float(u_r), float(p_r)
    gamma = float(gamma)
    _check_states(rho_l, p_l, rho_r, p_r, gamma)

    c_l = math.sqrt(gamma * p_l / rho_l)
    c_r = math.sqrt(gamma * p_r / rho_r)
    du = u_r - u_l
    du_crit = 2.0 * (c_l + c_r) / (gamma - 1.0)
    if not du_crit > du:
        raise ValueError(
            "initial states generate vacuum: the pressure positivity condition "
            f"2 (c_l + c_r) / (gamma - 1) > u_r - u_l is violated ({du_crit:.6g} <= {du:.6g})"
        )

    def f_and_df(p):
        fl, dfl = _pressure_branch(p, rho_l, p_l, c_l, gamma)
        fr, dfr = _pressure_branch(p, rho_r, p_r, c_r, gamma)
        return fl + fr + du, dfl + dfr, fl, fr

    # Two-rarefaction initial guess (exact when both waves are rarefactions).
    z = (gamma - 1.0) / (2.0 * gamma)
    p = ((c_l + c_r - 0.5 * (gamma - 1.0) * du) / (c_l / p_l**z + c_r / p_r**z)) ** (1.0 / z)

    # Bracket: f(0) = du - du_crit < 0; expand the upper end until f > 0.
    lo, hi = 0.0, max(p, p_l, p_r)
    while f_and_df(hi)[0] <= 0.0:
        lo, hi = hi, 2.0 * hi
    if not lo < p < hi:
        p = 0.5 * (lo + hi)

    for _ in range(200):
        f, df, _, _ = f_and_df(p)
        if f == 0.0:
            break
        if f < 0.0:
            lo = p
        else:
            hi = p
        p_new = p - f / df if np.isfinite(df) and df > 0.0 else 0.5 * (lo + hi)
        if not lo < p_new < hi:
            p_new = 0.5 * (lo + hi)
        change = 2.0 * abs(p_new - p) / (p_new + p)
        p = p_new
        if change < tol:
            break
    else:
        raise RuntimeError("Newton-Raphson iteration for the star pressure did not converge")

    _, _, fl, fr = f_and_df(p)
    u = 0.5 * (u_l + u_r) + 0.5 * (fr - fl)
    return p, u


def exact_riemann(x, t, rho_l, u_l, p_l, rho_r, u_r, p_r, gamma, x0=0.0):
    """Exact density, velocity and pressure of the Riemann problem at positions ``x`` and time ``t``.

    Parameters
    ----------
    x : array_like
        Positions at which to sample the solution (code units).
    t : float
        Time since the discontinuity was released (same unit system); ``t >= 0``.
        At ``t == 0`` the initial states are returned (left for ``x < x0``).
    rho_l, u_l, p_l, rho_r, u_r, p_r : float
        Left and right initial states.
    gamma : float
        Adiabatic index of the ideal gas.
    x0 : float
        Initial position of the discontinuity.

    Returns
    -------
    (rho, u, p) : tuple of ndarray
        Arrays with the shape of ``x``.  The full wave pattern is sampled:
        left/right shocks or rarefaction fans and the contact discontinuity.
        Points exactly on a discontinuity take the value on its left.
    """
    x = np.asarray(x, dtype=float)
    t = float(t)
    if t < 0.0:
        raise ValueError(f"time must be non-negative, got {t!r}")
    gamma = float(gamma)
    _check_states(rho_l, p_l, rho_r, p_r, gamma)

    if t == 0.0:
        left = x < x0
        rho = np.where(left, rho_l, rho_r).astype(float)
        u = np.where(left, u_l, u_r).astype(float)
        p = np.where(left, p_l, p_r).astype(float)
        return rho, u, p

    p_s, u_s = star_state(rho_l, u_l, p_l, rho_r, u_r, p_r, gamma)
    s = (x - x0) / t

    g1 = (gamma - 1.0) / (2.0 * gamma)
    g2 = (gamma + 1.0) / (2.0 * gamma)
    g6 = (gamma - 1.0) / (gamma + 1.0)
    c_l = math.sqrt(gamma * p_l / rho_l)
    c_r = math.sqrt(gamma * p_r / rho_r)

    rho = np.empty_like(s)
    u = np.empty_like(s)
    p = np.empty_like(s)

    left = s <= u_s
    right = ~left

    # ----- left of the contact -----
    if p_s > p_l:  # left shock
        sl = u_l - c_l * math.sqrt(g2 * p_s / p_l + g1)
        rho_sl = rho_l * (p_s / p_l + g6) / (g6 * p_s / p_l + 1.0)
        m_out = left & (s <= sl)
        m_star = left & ~m_out
        m_fan = np.zeros_like(left)
    else:  # left rarefaction
        rho_sl = rho_l * (p_s / p_l) ** (1.0 / gamma)
        c_sl = c_l * (p_s / p_l) ** g1
        head, tail = u_l - c_l, u_s - c_sl
        m_out = left & (s <= head)
        m_star = left & (s > tail)
        m_fan = left & ~m_out & ~m_star
    rho[m_out], u[m_out], p[m_out] = rho_l, u_l, p_l
    rho[m_star], u[m_star], p[m_star] = rho_sl, u_s, p_s
    if m_fan.any():
        sf = s[m_fan]
        c = 2.0 / (gamma + 1.0) * (c_l + 0.5 * (gamma - 1.0) * (u_l - sf))
        u[m_fan] = 2.0 / (gamma + 1.0) * (c_l + 0.5 * (gamma - 1.0) * u_l + sf)
        rho[m_fan] = rho_l * (c / c_l) ** (2.0 / (gamma - 1.0))
        p[m_fan] = p_l * (c / c_l) ** (2.0 * gamma / (gamma - 1.0))

    # ----- right of the contact -----
    if p_s > p_r:  # right shock
        sr = u_r + c_r * math.sqrt(g2 * p_s / p_r + g1)
        rho_sr = rho_r * (p_s / p_r + g6) / (g6 * p_s / p_r + 1.0)
        m_out = right & (s > sr)
        m_star = right & ~m_out
        m_fan = np.zeros_like(right)
    else:  # right rarefaction
        rho_sr = rho_r * (p_s / p_r) ** (1.0 / gamma)
        c_sr = c_r * (p_s / p_r) ** g1
        head, tail = u_r + c_r, u_s + c_sr
        m_out = right & (s > head)
        m_star = right & (s <= tail)
        m_fan = right & ~m_out & ~m_star
    rho[m_out], u[m_out], p[m_out] = rho_r, u_r, p_r
    rho[m_star], u[m_star], p[m_star] = rho_sr, u_s, p_s
    if m_fan.any():
        sf = s[m_fan]
        c = 2.0 / (gamma + 1.0) * (c_r - 0.5 * (gamma - 1.0) * (u_r - sf))
        u[m_fan] = 2.0 / (gamma + 1.0) * (-c_r + 0.5 * (gamma - 1.0) * u_r + sf)
        rho[m_fan] = rho_r * (c / c_r) ** (2.0 / (gamma - 1.0))
        p[m_fan] = p_r * (c / c_r) ** (2.0 * gamma / (gamma - 1.0))

    return rho, u, p


def binned_l1(x, values, t, states, gamma, x0=0.0, bin_width=0.01, reach=0.4):
    """L1 errors of particle profiles against the exact solution, in bins along the tube.

    The particles with ``|x - x0| < reach`` are binned in bins of width
    ``bin_width`` starting at ``x0 - reach``; in each bin that holds a
    particle, the mean of the particles' values is compared with the exact
    solution at the bin's centre, and the L1 error is the mean of the absolute
    differences over those bins.  Empty bins (a lattice's planes can be further
    apart than a bin) are left out.  Comparing with the centre value puts a
    floor under the error where a bin holds a discontinuity: with the bins of
    Sod's problem (0.01 over 0.8) it is about 0.001 in density
    (``tests/test_validation_riemann.py``), first order in ``bin_width``.

    Parameters
    ----------
    x : numpy.ndarray
        Particle positions along the tube (code units of the states).
    values : sequence of numpy.ndarray
        Density, velocity and pressure of the particles (any of the three may
        be left out from the end: one, two or three arrays).
    t : float
        Time of the state.
    states : tuple
        ``(rho_l, u_l, p_l, rho_r, u_r, p_r)`` of the initial discontinuity.
    gamma : float
        Adiabatic index.
    x0 : float
        Position of the initial discontinuity.
    bin_width, reach : float
        Width of a bin and half-width of the binned region (lengths).

    Returns
    -------
    tuple of float
        One L1 error per array of ``values``, in its units.
    """
    x = np.asarray(x, dtype=float)
    n_bins = int(round(2.0 * reach / bin_width))
    if n_bins < 1 or abs(n_bins * bin_width - 2.0 * reach) > 1e-9 * reach:
        raise ValueError(f"reach ({reach}) must be a whole number of half bins (bin_width {bin_width})")
    edges = x0 - reach + bin_width * np.arange(n_bins + 1)
    centres = 0.5 * (edges[1:] + edges[:-1])
    inside = np.abs(x - x0) < reach
    index = np.clip(np.searchsorted(edges, x[inside], side="right") - 1, 0, n_bins - 1)
    counts = np.bincount(index, minlength=n_bins)
    filled = counts > 0
    exact = exact_riemann(centres[filled], t, *states, gamma, x0=x0)
    errors = []
    for value, ref in zip(values, exact):
        mean = np.bincount(index, np.asarray(value, dtype=float)[inside], minlength=n_bins)[filled] / counts[filled]
        errors.append(float(np.mean(np.abs(mean - ref))))
    return tuple(errors)

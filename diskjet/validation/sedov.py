r"""Sedov-Taylor point-explosion solution for an ideal gas in a uniform, cold medium.

An energy ``E`` is released at ``r = 0`` and ``t = 0`` in a gas of uniform
density ``rho0`` and zero pressure, with adiabatic index ``gamma``.  The flow is
self-similar; in ``j`` dimensions (j = 1 planar, 2 cylindrical, 3 spherical)
the shock radius is

    R(t) = xi_0 (E t^2 / rho0)^(1/(j+2)),        dR/dt = 2 R / ((j + 2) t).

All quantities are plain floats in any consistent system of units (code
units); nothing is converted.  The public profile functions are for the 3D
spherical case; :func:`sedov_constant` also covers j = 1 and 2.

Closed-form parametric solution
-------------------------------
Following Sedov (1959) in the form of Kamm & Timmes (2007, "On efficient
generation of numerically robust Sedov solutions", standard case, uniform
ambient density ``w = 0``), the solution is written in terms of the parameter
``V = u t / r``, which runs from ``V_0 = 2 / ((j+2) gamma)`` at the centre to
``V_2 = 4 / ((j+2)(gamma+1))`` at the shock.  With

    a = (j+2)(gamma+1)/4,          b = (gamma+1)/(gamma-1),
    c = (j+2) gamma / 2,           e = (2 + j(gamma-1)) / 2,
    d = (j+2)(gamma+1) / [(j+2)(gamma+1) - 2(2 + j(gamma-1))],

    alpha_0 = 2/(j+2),
    alpha_2 = -(gamma-1) / (2(gamma-1) + j),
    alpha_1 = (j+2) gamma / (2 + j(gamma-1)) * [2 j (2-gamma) / (gamma (j+2)^2) - alpha_2],
    alpha_3 = j / (2(gamma-1) + j),
    alpha_4 = (j+2) j / (j (2-gamma)) * alpha_1,
    alpha_5 = -2 j / (j (2-gamma)),

    x1 = a V,   x2 = b (c V - 1),   x3 = d (1 - e V),   x4 = b (1 - c V / gamma),

the similarity variable and the scaled flow variables are

    lambda = r / R        = x1^(-alpha_0) x2^(-alpha_2) x3^(-alpha_1),
    f      = u / u_2      = x1 lambda,
    g      = rho / rho_2  = x2^(alpha_3) x3^(alpha_4) x4^(alpha_5),
    h      = p / p_2      = x1^(alpha_0 j) x3^(alpha_4 - 2 alpha_1) x4^(1 + alpha_5),

where the immediate post-shock state is given by the strong-shock
Rankine-Hugoniot conditions for shock speed ``D = dR/dt``:

    rho_2 = rho0 (gamma+1)/(gamma-1),   u_2 = 2 D / (gamma+1),   p_2 = 2 rho0 D^2 / (gamma+1).

At the shock (V = V_2) all of x1..x4 equal one, so lambda = f = g = h = 1.
The formulas are singular where ``j (2 - gamma) = 0`` (gamma = 2 for j >= 1)
and where the denominator of ``d`` vanishes (gamma = 7 for j = 3); these
values of gamma are rejected, as is gamma > 7 for j = 3, where the solution
has an evacuated centre and the standard parametrisation no longer applies.

Energy integral
---------------
The total (kinetic plus thermal) energy inside the shock,

    E = sigma_j \int_0^R [rho u^2/2 + p/(gamma-1)] r^(j-1) dr,
    sigma_j = 1, 2 pi, 4 pi for j = 1, 2, 3,

(for j = 1, as in Kamm & Timmes, ``E`` is the energy per unit area on one
side of the symmetry plane),

becomes, after inserting the scaled variables and ``D = alpha_0 R / t``,

    E = rho0 R^(j+2) / t^2 * alpha,
    alpha = 2 sigma_j alpha_0^2 / (gamma^2 - 1) * J,   J = \int_0^1 (g f^2 + h) lambda^(j-1) dlambda,

so that ``xi_0 = alpha^(-1/(j+2))``.  ``J`` is evaluated as an integral over
the parameter ``s`` defined by ``V = V_0 + (V_2 - V_0) s^q`` with
``q = 1/|alpha_2|``: near the centre ``x2`` vanishes like ``s^q`` and lambda
grows like ``s``, so the integrand is smooth in ``s`` and Gauss-Legendre
quadrature converges rapidly.

Profiles at arbitrary radii are obtained by tabulating lambda(s) on a fine
grid of ``s``, interpolating ``s`` at the requested ``lambda = r / R`` with
``numpy.interp`` and polishing the result with a few Newton steps on
``lambda(s) = r / R``; ``f``, ``g`` and ``h`` are then evaluated from the
closed-form expressions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

__all__ = ["sedov_constant", "sedov_radius", "sedov_profile", "sedov_displacement", "displacement_radius"]

_SIGMA = {1: 1.0, 2: 2.0 * math.pi, 3: 4.0 * math.pi}
_N_QUAD = 400
_N_TABLE = 4001
#: points of the uniform grid in s of the displacement integral (trapezoidal rule on a smooth integrand)
_N_DISPLACEMENT = 20001


@dataclass(frozen=True)
class _Coefficients:
    j: int
    gamma: float
    a: float
    b: float
    c: float
    d: float
    e: float
    alpha0: float
    alpha1: float
    alpha2: float
    alpha3: float
    alpha4: float
    alpha5: float
    v0: float
    v2: float
    q: float


@lru_cache(maxsize=64)
def _coefficients(gamma: float, j: int) -> _Coefficients:
    if j not in _SIGMA:
        raise ValueError(f"geometry must be 1, 2 or 3, got {j!r}")
    gamma = float(gamma)
    if not (np.isfinite(gamma) and gamma > 1.0):
        raise ValueError(f"gamma must exceed 1, got {gamma!r}")
    jf = float(j)
    n = jf + 2.0
    denom_d = n * (gamma + 1.0) - 2.0 * (2.0 + jf * (gamma - 1.0))
    denom_4 = jf * (2.0 - gamma)
    if abs(denom_4) < 1e-8 or abs(denom_d) < 1e-8:
        raise ValueError(
            f"gamma = {gamma} is a singular case of the standard Sedov parametrisation for geometry {j}"
        )
    if denom_d < 0.0:
        raise ValueError(
            f"gamma = {gamma} gives a Sedov solution with an evacuated centre for geometry {j}, "
            "which is not covered by the standard parametrisation"
        )
    a = n * (gamma + 1.0) / 4.0
    b = (gamma + 1.0) / (gamma - 1.0)
    c = n * gamma / 2.0
    d = n * (gamma + 1.0) / denom_d
    e = (2.0 + jf * (gamma - 1.0)) / 2.0
    alpha0 = 2.0 / n
    alpha2 = -(gamma - 1.0) / (2.0 * (gamma - 1.0) + jf)
    alpha1 = n * gamma / (2.0 + jf * (gamma - 1.0)) * (
        2.0 * jf * (2.0 - gamma) / (gamma * n**2) - alpha2
    )
    alpha3 = jf / (2.0 * (gamma - 1.0) + jf)
    alpha4 = n * jf / denom_4 * alpha1
    alpha5 = -2.0 * jf / denom_4
    v0 = 2.0 / (n * gamma)
    v2 = 4.0 / (n * (gamma + 1.0))
    q = 1.0 / abs(alpha2)
    return _Coefficients(j, gamma, a, b, c, d, e, alpha0, alpha1, alpha2, alpha3, alpha4, alpha5, v0, v2, q)


def _similarity(s, k: _Coefficients):
    """lambda, f, g, h and dlambda/ds at parameter values ``s`` in [0, 1]."""
    s = np.asarray(s, dtype=float)
    dv = k.v2 - k.v0
    v = k.v0 + dv * s**k.q
    x1 = k.a * v
    # x2 = b (c V - 1) = b c (V - V0), written so that it is exact near the centre.
    x2 = k.b * k.c * dv * s**k.q
    x3 = k.d * (1.0 - k.e * v)
    x4 = k.b * (1.0 - k.c * v / k.gamma)
    # x2^(-alpha2) = (b c dv)^(|alpha2|) * s exactly, since q |alpha2| = 1.
    lam = x1 ** (-k.alpha0) * (k.b * k.c * dv) ** (-k.alpha2) * s * x3 ** (-k.alpha1)
    f = x1 * lam
    with np.errstate(divide="ignore"):
        g = x2**k.alpha3 * x3**k.alpha4 * x4**k.alpha5
    h = x1 ** (k.alpha0 * k.j) * x3 ** (k.alpha4 - 2.0 * k.alpha1) * x4 ** (1.0 + k.alpha5)
    # dlambda/ds = lambda * [dln(lambda)/dV * dV/ds] with the x2 factor handled exactly.
    dlnlam_dv_rest = -k.alpha0 * k.a / x1 + k.alpha1 * k.d * k.e / x3
    dv_ds = dv * k.q * s ** (k.q - 1.0)
    dlam_ds = x1 ** (-k.alpha0) * (k.b * k.c * dv) ** (-k.alpha2) * x3 ** (-k.alpha1) * (
        1.0 + s * dlnlam_dv_rest * dv_ds
    )
    return lam, f, g, h, dlam_ds


def _energy_coefficient(k: _Coefficients) -> float:
    """alpha in E = alpha rho0 R^(j+2) / t^2."""
    nodes, weights = np.polynomial.legendre.leggauss(_N_QUAD)
    s = 0.5 * (nodes + 1.0)
    w = 0.5 * weights
    lam, f, g, h, dlam_ds = _similarity(s, k)
    integrand = (g * f**2 + h) * lam ** (k.j - 1) * dlam_ds
    big_j = float(np.sum(w * integrand))
    return 2.0 * _SIGMA[k.j] * k.alpha0**2 / (k.gamma**2 - 1.0) * big_j


def sedov_constant(gamma, geometry=3):
    """Dimensionless constant ``xi_0`` of the Sedov-Taylor blast wave.

    The shock radius is ``R = xi_0 (E t^2 / rho0)^(1/(j+2))`` with ``j = geometry``:
    1 planar (``E`` the energy per unit area on one side of the symmetry plane,
    as in Kamm & Timmes 2007), 2 cylindrical (``E`` per unit length) or
    3 spherical, ``R = xi_0 (E t^2 / rho0)^(1/5)``.  In 3D ``xi_0 = 1.15167``
    for gamma = 5/3 and ``1.033`` for gamma = 1.4.

    The value is computed from the energy integral of the closed-form
    self-similar solution (Gauss-Legendre quadrature), not tabulated.
    """
    return _xi0(float(gamma), int(geometry))


@lru_cache(maxsize=64)
def _xi0(gamma: float, j: int) -> float:
    k = _coefficients(gamma, j)
    return _energy_coefficient(k) ** (-1.0 / (k.j + 2.0))


def sedov_radius(energy, density, time, gamma):
    """Shock radius ``R = xi_0 (E t^2 / rho0)^(1/5)`` of the 3D spherical blast wave.

    ``energy``, ``density`` (ambient) and ``time`` are plain floats in any
    consistent unit system; the result is in the corresponding length unit.
    """
    energy, density, time = float(energy), float(density), float(time)
    if not energy > 0.0 or not density > 0.0:
        raise ValueError("energy and density must be positive")
    if time < 0.0:
        raise ValueError("time must be non-negative")
    return sedov_constant(gamma, 3) * (energy * time**2 / density) ** 0.2


@lru_cache(maxsize=16)
def _lambda_table(k: _Coefficients):
    s_tab = np.linspace(0.0, 1.0, _N_TABLE)
    lam_tab = _similarity(s_tab, k)[0]
    # lambda is monotone in s; enforce it against round-off before interpolating.
    lam_tab = np.maximum.accumulate(lam_tab)
    lam_tab[-1] = 1.0
    s_tab.flags.writeable = False
    lam_tab.flags.writeable = False
    return s_tab, lam_tab


def _invert_lambda(target, k: _Coefficients):
    """Parameter s in [0, 1] with lambda(s) = target, for target in [0, 1]."""
    s_tab, lam_tab = _lambda_table(k)
    s = np.interp(target, lam_tab, s_tab)
    for _ in range(4):
        lam, _, _, _, dlam = _similarity(s, k)
        s = np.clip(s - (lam - target) / dlam, 0.0, 1.0)
    return s


def sedov_profile(r, time, energy, density, gamma):
    """Density, radial velocity and pressure of the 3D spherical Sedov-Taylor solution.

    Parameters
    ----------
    r : array_like
        Radii (code units, consistent with the other arguments); only their
        absolute values are used.
    time : float
        Time since the explosion (> 0).
    energy : float
        Explosion energy.
    density : float
        Uniform ambient density; the ambient pressure is zero.
    gamma : float
        Adiabatic index.

    Returns
    -------
    (rho, v, p) : tuple of ndarray
        Arrays with the shape of ``r``.  For ``r <= R`` the self-similar
        solution, with the strong-shock state ``rho = (gamma+1)/(gamma-1) rho0``,
        ``v = 2 D/(gamma+1)``, ``p = 2 rho0 D^2/(gamma+1)`` at ``r = R``
        (``D = dR/dt = 2R/(5t)``); for ``r > R`` the ambient state
        ``(rho0, 0, 0)``.
    """
    r = np.abs(np.asarray(r, dtype=float))
    time = float(time)
    if not time > 0.0:
        raise ValueError("time must be positive")
    density = float(density)
    k = _coefficients(float(gamma), 3)
    big_r = sedov_radius(energy, density, time, gamma)
    shock_speed = 0.4 * big_r / time
    gamma = k.gamma
    rho2 = density * (gamma + 1.0) / (gamma - 1.0)
    u2 = 2.0 * shock_speed / (gamma + 1.0)
    p2 = 2.0 * density * shock_speed**2 / (gamma + 1.0)

    rho = np.full(r.shape, density)
    v = np.zeros(r.shape)
    p = np.zeros(r.shape)
    inside = r <= big_r
    if np.any(inside):
        lam_target = r[inside] / big_r
        s = _invert_lambda(lam_target, k)
        _, _, g, h, _ = _similarity(s, k)
        # f = x1 lambda; use the requested lambda for the velocity.
        x1 = k.a * (k.v0 + (k.v2 - k.v0) * s**k.q)
        rho[inside] = rho2 * g
        v[inside] = u2 * x1 * lam_target
        p[inside] = p2 * h
    return rho, v, p


@lru_cache(maxsize=16)
def _displacement_coefficient(gamma: float) -> float:
    """c in ``integral (r - r0) dm = 4 pi rho0 c R^4`` (3D), and the mass fraction swept inside R (should be 1)."""
    k = _coefficients(gamma, 3)
    s = np.linspace(0.0, 1.0, _N_DISPLACEMENT)
    lam, _, g, _, dlam_ds = _similarity(s, k)
    compression = (gamma + 1.0) / (gamma - 1.0) * g  # rho / rho0
    dmass = 3.0 * compression * lam**2 * dlam_ds  # d(lambda0^3)/ds: mass conservation
    mass = np.concatenate([[0.0], np.cumsum(0.5 * (dmass[1:] + dmass[:-1]) * np.diff(s))])
    lam0 = np.cbrt(mass / mass[-1])  # the last value is 1 to the quadrature's accuracy
    integrand = (lam - lam0) * dmass / 3.0
    return float(np.sum(0.5 * (integrand[1:] + integrand[:-1]) * np.diff(s))), float(mass[-1])


def sedov_displacement(radius, density, gamma):
    """Mass-weighted radial displacement ``integral (r - r0) dm`` of the gas swept by a 3D Sedov-Taylor blast.

    Each shell of gas, at ``r0`` before the explosion, sits at ``r`` inside the
    shock of radius ``R``, with the mass inside ``r`` equal to that inside
    ``r0`` before (the flow is spherical and shells do not cross); gas beyond
    ``R`` has not moved.  The integral is ``4 pi rho0 c R^4`` with ``c`` from
    the self-similar profile (0.0532 for gamma = 5/3, 0.0617 for 1.4).  For
    SPH particles it is ``sum m_i (|x_i| - |x_i(0)|)``: it uses the particles'
    positions only, not their smoothed densities, and a shock spread over a
    few smoothing lengths moves as much mass across a radius as a sharp one,
    so it measures where the shock is without the kernel's bias.

    Parameters
    ----------
    radius : float
        Shock radius ``R`` (code units, consistent with ``density``).
    density : float
        Uniform ambient density ``rho0``.
    gamma : float
        Adiabatic index.

    Returns
    -------
    float
        ``integral (r - r0) dm`` [mass length].
    """
    c, _ = _displacement_coefficient(float(gamma))
    return 4.0 * math.pi * float(density) * c * float(radius) ** 4


def displacement_radius(displacement, density, gamma):
    """Shock radius of the Sedov-Taylor blast whose swept gas has the given displacement (:func:`sedov_displacement`).

    Parameters
    ----------
    displacement : float
        ``integral (r - r0) dm`` of the gas [mass length] (positive).
    density : float
        Uniform ambient density ``rho0``.
    gamma : float
        Adiabatic index.

    Returns
    -------
    float
        ``R = (displacement / (4 pi rho0 c))^(1/4)`` [length].
    """
    if not displacement > 0.0:
        raise ValueError(f"displacement must be positive (the blast moves gas outwards), got {displacement!r}")
    c, _ = _displacement_coefficient(float(gamma))
    return (float(displacement) / (4.0 * math.pi * float(density) * c)) ** 0.25

"""The spreading viscous ring (Lynden-Bell & Pringle 1974; Pringle 1981, eq. 3.13).

A ring of mass ``m`` at radius ``R0`` in a Keplerian potential with a constant
kinematic viscosity ``nu`` spreads as::

    Sigma(x, tau) = m / (pi R0^2) tau^-1 x^(-1/4) exp(-(1 + x^2) / tau) I_1/4(2 x / tau),
    x = R / R0,   tau = 12 nu t / R0^2,

with the radial velocity ``v_R = -3 / (Sigma sqrt(R)) d/dR (nu Sigma sqrt(R))``.
A Shakura-Sunyaev disk has constant ``nu = alpha c_s H`` when
``c_s^2 ~ Omega``, i.e. ``c_s ~ R^(-3/4)``: ``nu = alpha (H/R)_0^2 R0^2 Omega0``.
Any consistent units (the functions take plain floats or arrays).
"""
import numpy as np


def surface_density(radius, tau, ring_mass=1.0, ring_radius=1.0):
    """Sigma(R) of the ring at dimensionless time ``tau`` (> 0)."""
    from scipy.special import ive  # here, not at import: scipy.special takes 0.1-0.2 s to import, for every run

    x = np.asarray(radius, dtype=np.float64) / ring_radius
    z = 2.0 * x / tau
    # I_1/4(z) e^-(1+x^2)/tau = ive(1/4, z) e^-(1-x)^2/tau: no overflow at small tau
    with np.errstate(divide="ignore", invalid="ignore"):
        sigma = ring_mass / (np.pi * ring_radius ** 2) / tau * x ** -0.25 * np.exp(-(1.0 - x) ** 2 / tau) \
            * ive(0.25, z)
    return np.where(x > 0, sigma, 0.0)


def radial_velocity(radius, tau, viscosity, ring_radius=1.0):
    """v_R(R) of the ring (same units as ``viscosity / radius``), by differentiating Sigma analytically-numerically."""
    radius = np.asarray(radius, dtype=np.float64)
    step = 1e-5 * ring_radius
    def flux(r):
        return viscosity * surface_density(r, tau, 1.0, ring_radius) * np.sqrt(r)
    derivative = (flux(radius + step) - flux(np.maximum(radius - step, 1e-300))) / (2.0 * step)
    sigma = surface_density(radius, tau, 1.0, ring_radius)
    with np.errstate(divide="ignore", invalid="ignore"):
        v = -3.0 * derivative / (sigma * np.sqrt(radius))
    return np.where(sigma > 1e-300, v, 0.0)


def dimensionless_time(time, viscosity, ring_radius=1.0):
    """tau = 12 nu t / R0^2."""
    return 12.0 * viscosity * time / ring_radius ** 2


def l1_error(radius_edges, annulus_mass, tau, ring_mass=1.0, ring_radius=1.0):
    """L1 error of a binned surface density against the analytic one, relative to the ring mass.

    ``sum |m_k - m_k,exact|`` over the bins divided by the total mass, with the
    exact bin masses integrated on a fine grid (so the binning is not an error).
    """
    edges = np.asarray(radius_edges, dtype=np.float64)
    exact = np.empty(edges.size - 1)
    for k in range(exact.size):
        r = np.linspace(edges[k], edges[k + 1], 65)
        exact[k] = np.trapezoid(2.0 * np.pi * r * surface_density(r, tau, ring_mass, ring_radius), r)
    return float(np.abs(np.asarray(annulus_mass) - exact).sum() / ring_mass), exact

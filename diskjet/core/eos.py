"""Equations of state: pressure and sound speed from density, energy and position.

The EOS is chosen by a small integer and a parameter vector (code units):

- ``ISOTHERMAL``: ``P = c_s^2 rho``; params ``(c_s,)``.
- ``LOCALLY_ISOTHERMAL``: ``c_s(R) = c_s0 (R / R0)^(-q)`` with ``R`` the cylindrical
  radius about ``centre``; params ``(c_s0, R0, q, x_c, y_c)``.
- ``ADIABATIC``: ideal gas, ``P = (gamma - 1) rho u``, ``c_s = sqrt(gamma P / rho)``;
  params ``(gamma,)``.
- ``POLYTROPIC``: ``P = K rho^gamma``; params ``(K, gamma)``.

Only ``ADIABATIC`` evolves the internal energy.
"""
import math

from numba import njit, prange

ISOTHERMAL = 0
LOCALLY_ISOTHERMAL = 1
ADIABATIC = 2
POLYTROPIC = 3


@njit(parallel=True, cache=True)
def eos_pass(active, kind, params, pos, rho, u, pressure, sound_speed):
    """Fill ``pressure`` and ``sound_speed`` of the active particles."""
    for a in prange(active.size):
        i = active[a]
        if kind == ISOTHERMAL:
            c = params[0]
            pressure[i] = c * c * rho[i]
            sound_speed[i] = c
        elif kind == LOCALLY_ISOTHERMAL:
            dx = pos[i, 0] - params[3]
            dy = pos[i, 1] - params[4]
            radius = math.sqrt(dx * dx + dy * dy)
            c = params[0] * (radius / params[1]) ** (-params[2])
            pressure[i] = c * c * rho[i]
            sound_speed[i] = c
        elif kind == ADIABATIC:
            gamma = params[0]
            p = (gamma - 1.0) * rho[i] * u[i]
            pressure[i] = p
            sound_speed[i] = math.sqrt(gamma * max(p, 0.0) / rho[i])
        else:
            p = params[0] * rho[i] ** params[1]
            pressure[i] = p
            sound_speed[i] = math.sqrt(params[1] * p / rho[i])

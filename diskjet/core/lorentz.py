"""Lorentz push: background magnetic fields and the rotation of charged particles' velocities (code units).

The magnetic acceleration ``a_mag = (q/m) v x B = v x omega_c`` (with
``omega_c = (q/m) B``, a code frequency) does no work, so it is applied as a
rotation of the velocity about the local field rather than as a force.  Each
half kick of the leapfrog is Strang split::

    v += a dt_half / 2;   v = R(omega_c, dt_half) v;   v += a dt_half / 2

where ``a`` is every other acceleration (gravity, pressure ...).  The split is
symmetric, so the whole kick-drift-kick step stays second order and
time-reversible, and in a pure magnetic field the speed is kept to round-off
for any step.

Two rotation angles are offered for ``R``: the exact one, ``|omega_c| dt_half``
(the gyration phase is exact in a uniform field), and the Boris one,
``2 atan(|omega_c| dt_half / 2)`` (the phase lags, but the drift of a particle
under a constant force across a uniform field is exact for any step).

Fields are described by a list of preset components (``kinds``, one row of
``params`` each, all in code units) evaluated inside the compiled loops; a
field of the user's own (a Numba function of position) is added through
:func:`custom_kernels`, which compiles the same loops around it.
"""
import math

import numpy as np
from numba import njit, prange

#: preset component ids (the rows of ``params`` are described in :func:`preset_field`)
UNIFORM = 0
TOROIDAL = 1
VERTICAL = 2
DIPOLE = 3
SPLIT_MONOPOLE = 4

#: vertical profiles of the toroidal component
PROFILE_TANH = 0
PROFILE_SIGN = 1
PROFILE_CONSTANT = 2

#: rotation angles
EXACT = 0
BORIS = 1

#: number of parameters in one component row
N_PARAMS = 8


@njit(cache=True)
def _sign(x):
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return 0.0


@njit(cache=True)
def preset_field(x, y, z, kinds, params):
    """Sum of the preset field components at one point (code units).

    Parameters
    ----------
    x, y, z : float
        Position [code length].
    kinds : int64 array (n_components,)
        Component ids (UNIFORM, TOROIDAL, VERTICAL, DIPOLE, SPLIT_MONOPOLE).
    params : float64 array (n_components, N_PARAMS)
        One row per component, [code magnetic field] and [code length]:

        - UNIFORM: ``Bx, By, Bz``
        - TOROIDAL: ``B0, R0, p, z0, profile, R_in`` with
          ``B_phi = B0 (R/R0)^-p f(z)``; ``f = tanh(z/z0)``, ``sign(z)`` or 1;
          for ``R < R_in`` (``R_in > 0``) the amplitude falls linearly to 0 on the axis.
        - VERTICAL: ``B0, R0, p, R_in`` with ``B_z = B0 (R/R0)^-p``, constant
          inside ``R_in``.
        - DIPOLE: ``mu, r_in`` with ``B = mu (3 z r / r^5 - z_hat / r^3)``
          (``mu = B_pole R0^3 / 2``), uniform ``2 mu / r_in^3 z_hat`` inside ``r_in``.
        - SPLIT_MONOPOLE: ``B0, R0, r_in, z0`` with
          ``B = B0 (R0/r)^2 g(z) r_hat``, ``g = sign(z)`` (``z0 = 0``) or
          ``tanh(z/z0)``; inside ``r_in`` the amplitude falls linearly to 0.

    Returns
    -------
    (float, float, float)
        ``Bx, By, Bz`` [code magnetic field]; 0 on a singular point (the axis of
        a toroidal field, the centre of a dipole or monopole) when no inner
        radius is set.
    """
    bx = 0.0
    by = 0.0
    bz = 0.0
    for c in range(kinds.size):
        k = kinds[c]
        p = params[c]
        if k == UNIFORM:
            bx += p[0]
            by += p[1]
            bz += p[2]
        elif k == TOROIDAL:
            R = math.sqrt(x * x + y * y)
            if R == 0.0:
                continue
            r_in = p[5]
            if R >= r_in:
                amp = p[0] * (R / p[1]) ** (-p[2])
            else:
                amp = p[0] * (r_in / p[1]) ** (-p[2]) * (R / r_in)
            profile = p[4]
            if profile == PROFILE_TANH:
                amp *= math.tanh(z / p[3])
            elif profile == PROFILE_SIGN:
                amp *= _sign(z)
            # phi_hat = (-y, x, 0) / R
            bx -= amp * y / R
            by += amp * x / R
        elif k == VERTICAL:
            if p[2] == 0.0:
                bz += p[0]
            else:
                R = math.sqrt(x * x + y * y)
                bz += p[0] * (max(R, p[3]) / p[1]) ** (-p[2])
        elif k == DIPOLE:
            r2 = x * x + y * y + z * z
            r_in = p[1]
            if r2 < r_in * r_in:
                bz += 2.0 * p[0] / (r_in * r_in * r_in)
            elif r2 > 0.0:
                r = math.sqrt(r2)
                inv3 = 1.0 / (r2 * r)
                s = 3.0 * p[0] * z * inv3 / r2
                bx += s * x
                by += s * y
                bz += s * z - p[0] * inv3
        elif k == SPLIT_MONOPOLE:
            r2 = x * x + y * y + z * z
            if r2 == 0.0:
                continue
            r = math.sqrt(r2)
            r_in = p[2]
            if r >= r_in:
                amp = p[0] * p[1] * p[1] / r2
            else:
                amp = p[0] * (p[1] / r_in) ** 2 * (r / r_in)
            if p[3] > 0.0:
                amp *= math.tanh(z / p[3])
            else:
                amp *= _sign(z)
            bx += amp * x / r
            by += amp * y / r
            bz += amp * z / r
    return bx, by, bz


@njit(cache=True)
def _no_custom(x, y, z, kinds, params, scales):
    return preset_field(x, y, z, kinds, params)


@njit(cache=True)
def rotate(vx, vy, vz, wx, wy, wz, dt, scheme):
    """Velocity after ``dt`` of ``dv/dt = v x w`` (``w = omega_c``, a code frequency).

    ``v`` turns about ``w_hat`` by the angle ``-|w| dt`` (exact) or
    ``-2 atan(|w| dt / 2)`` (Boris), by Rodrigues' formula on the component
    perpendicular to ``w``; the parallel component is untouched.  The rotated
    perpendicular component is rescaled to its original length, so the speed
    is kept to one rounding per call and does not drift systematically.
    """
    w = math.sqrt(wx * wx + wy * wy + wz * wz)
    if w == 0.0:
        return vx, vy, vz
    nx = wx / w
    ny = wy / w
    nz = wz / w
    par = vx * nx + vy * ny + vz * nz
    px = vx - par * nx
    py = vy - par * ny
    pz = vz - par * nz
    p2 = px * px + py * py + pz * pz
    if p2 == 0.0:
        return vx, vy, vz
    if scheme == BORIS:
        angle = 2.0 * math.atan(0.5 * w * dt)
    else:
        angle = w * dt
    c = math.cos(angle)
    s = -math.sin(angle)  # v x w turns v the negative way about w_hat
    # n x p
    cx = ny * pz - nz * py
    cy = nz * px - nx * pz
    cz = nx * py - ny * px
    qx = c * px + s * cx
    qy = c * py + s * cy
    qz = c * pz + s * cz
    q2 = qx * qx + qy * qy + qz * qz
    scale = math.sqrt(p2 / q2)
    # adding the parallel part back last keeps a field-aligned component bit for bit
    return par * nx + qx * scale, par * ny + qy * scale, par * nz + qz * scale


@njit(cache=True)
def _kick_one(i, vel, acc, qm, dt_half, bx, by, bz, scheme):
    q = qm[i]
    h = 0.5 * dt_half
    vx = vel[i, 0] + acc[i, 0] * h
    vy = vel[i, 1] + acc[i, 1] * h
    vz = vel[i, 2] + acc[i, 2] * h
    vx, vy, vz = rotate(vx, vy, vz, q * bx, q * by, q * bz, dt_half, scheme)
    vel[i, 0] = vx + acc[i, 0] * h
    vel[i, 1] = vy + acc[i, 1] * h
    vel[i, 2] = vz + acc[i, 2] * h


@njit(parallel=True, cache=True)
def magnetic_half_kick(active, pos, vel, acc, qm, dt_half, kinds, params, scheme):
    """Half kick of the active particles with the magnetic rotation in its middle.

    Charged particles (``qm != 0``) get ``v += a dt_half/2; rotate(dt_half);
    v += a dt_half/2`` with the field at their position; neutral ones get the
    plain kick ``v += a dt_half`` (bit for bit the Simulation's own kick).

    Parameters
    ----------
    active : int64 array
        Indices of the particles to kick.
    pos, vel, acc : float64 arrays (N, 3)
        Positions [code length], velocities (updated) [code velocity],
        non-magnetic accelerations [code acceleration].
    qm : float64 array (N,)
        Charge-to-mass ratios [code charge-to-mass].
    dt_half : float
        Half step [code time].
    kinds, params : arrays
        Preset field components (see :func:`preset_field`).
    scheme : int
        EXACT or BORIS rotation angle.
    """
    for a in prange(active.size):
        i = active[a]
        if qm[i] == 0.0:
            for k in range(3):
                vel[i, k] += acc[i, k] * dt_half
            continue
        bx, by, bz = preset_field(pos[i, 0], pos[i, 1], pos[i, 2], kinds, params)
        _kick_one(i, vel, acc, qm, dt_half, bx, by, bz, scheme)


@njit(parallel=True, cache=True)
def max_gyrofrequency(active, pos, qm, kinds, params):
    """Largest ``|omega_c| = |q/m| |B|`` over the active charged particles [code frequency]."""
    largest = 0.0
    for a in prange(active.size):
        i = active[a]
        q = qm[i]
        if q == 0.0:
            continue
        bx, by, bz = preset_field(pos[i, 0], pos[i, 1], pos[i, 2], kinds, params)
        largest = max(largest, abs(q) * math.sqrt(bx * bx + by * by + bz * bz))
    return largest


@njit(parallel=True, cache=True)
def field_values(pos, kinds, params, out):
    """``out[i] = B(pos[i])`` [code magnetic field] for the preset components."""
    for i in prange(pos.shape[0]):
        bx, by, bz = preset_field(pos[i, 0], pos[i, 1], pos[i, 2], kinds, params)
        out[i, 0] = bx
        out[i, 1] = by
        out[i, 2] = bz


@njit(cache=True)
def any_charged(qm):
    """Whether any charge-to-mass ratio is non-zero (stops at the first one)."""
    for i in range(qm.size):
        if qm[i] != 0.0:
            return True
    return False


class Kernels:
    """The compiled loops for one field: ``half_kick``, ``max_gyrofrequency`` and ``field_values``.

    All take ``(..., kinds, params, scales)``; ``scales`` (n_custom, 2) holds,
    for each user function, the factor from code length to its length unit and
    the factor from its field unit to the code field.
    """

    def __init__(self, half_kick, max_gyrofrequency, field_values):
        self.half_kick = half_kick
        self.max_gyrofrequency = max_gyrofrequency
        self.field_values = field_values


def _preset_half_kick(active, pos, vel, acc, qm, dt_half, kinds, params, scales, scheme):
    magnetic_half_kick(active, pos, vel, acc, qm, dt_half, kinds, params, scheme)


def _preset_max(active, pos, qm, kinds, params, scales):
    return max_gyrofrequency(active, pos, qm, kinds, params)


def _preset_values(pos, kinds, params, scales, out):
    field_values(pos, kinds, params, out)


#: the cached loops of preset-only fields
PRESET_KERNELS = Kernels(_preset_half_kick, _preset_max, _preset_values)

_CUSTOM_CACHE = {}


def _chain(functions):
    """A compiled ``f(x, y, z, kinds, params, scales)``: presets plus each user function, scaled."""
    total = _no_custom
    for j, function in enumerate(functions):
        total = _add_custom(total, function, j)
    return total


def _add_custom(head, function, j):
    @njit
    def total(x, y, z, kinds, params, scales):
        bx, by, bz = head(x, y, z, kinds, params, scales)
        ls = scales[j, 0]
        fs = scales[j, 1]
        cx, cy, cz = function(x * ls, y * ls, z * ls)
        return bx + fs * cx, by + fs * cy, bz + fs * cz

    return total


def custom_kernels(functions):
    """Compile the push loops around a field that includes user Numba functions.

    Parameters
    ----------
    functions : tuple of numba dispatchers
        Each is ``f(x, y, z) -> (Bx, By, Bz)``; compiled once per tuple of
        functions (kept for the session, not cached on disk).

    Returns
    -------
    Kernels
    """
    key = tuple(id(f) for f in functions)
    found = _CUSTOM_CACHE.get(key)
    if found is not None:
        return found[1]
    field_at = _chain(functions)

    @njit(parallel=True)
    def half_kick(active, pos, vel, acc, qm, dt_half, kinds, params, scales, scheme):
        for a in prange(active.size):
            i = active[a]
            if qm[i] == 0.0:
                for k in range(3):
                    vel[i, k] += acc[i, k] * dt_half
                continue
            bx, by, bz = field_at(pos[i, 0], pos[i, 1], pos[i, 2], kinds, params, scales)
            _kick_one(i, vel, acc, qm, dt_half, bx, by, bz, scheme)

    @njit(parallel=True)
    def largest(active, pos, qm, kinds, params, scales):
        top = 0.0
        for a in prange(active.size):
            i = active[a]
            q = qm[i]
            if q == 0.0:
                continue
            bx, by, bz = field_at(pos[i, 0], pos[i, 1], pos[i, 2], kinds, params, scales)
            top = max(top, abs(q) * math.sqrt(bx * bx + by * by + bz * bz))
        return top

    @njit(parallel=True)
    def values(pos, kinds, params, scales, out):
        for i in prange(pos.shape[0]):
            bx, by, bz = field_at(pos[i, 0], pos[i, 1], pos[i, 2], kinds, params, scales)
            out[i, 0] = bx
            out[i, 1] = by
            out[i, 2] = bz

    kernels = Kernels(half_kick, largest, values)
    _CUSTOM_CACHE[key] = (functions, kernels)  # the functions are kept so their ids stay unique
    return kernels


def empty_components():
    """Component arrays of a field with no preset part."""
    return np.zeros(0, dtype=np.int64), np.zeros((0, N_PARAMS))

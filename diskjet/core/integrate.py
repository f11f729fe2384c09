"""Leapfrog pieces: kicks, drifts, predictions and the viscosity switch (code units)."""
import math

import numpy as np
from numba import njit, prange


@njit(parallel=True, cache=True)
def kick(active, vel, acc, dt):
    """``v += a dt`` for the active particles."""
    for a in prange(active.size):
        i = active[a]
        for k in range(3):
            vel[i, k] += acc[i, k] * dt


@njit(parallel=True, cache=True)
def kick_scalar(active, value, rate, dt):
    """``value += rate dt`` for the active particles (internal energy)."""
    for a in prange(active.size):
        i = active[a]
        value[i] += rate[i] * dt


@njit(parallel=True, cache=True)
def kick_each(active, vel, acc, dt):
    """``v += a dt_a`` for the active particles, each with its own ``dt[a]`` (block steps)."""
    for a in prange(active.size):
        i = active[a]
        for k in range(3):
            vel[i, k] += acc[i, k] * dt[a]


@njit(parallel=True, cache=True)
def kick_scalar_each(active, value, rate, dt):
    """``value += rate dt_a`` for the active particles, each with its own ``dt[a]`` (block steps)."""
    for a in prange(active.size):
        i = active[a]
        value[i] += rate[i] * dt[a]


@njit(parallel=True, cache=True)
def predict(active, base, rate, dt, out):
    """``out = base + rate dt`` (vectors or scalars): the predicted velocity or energy."""
    for a in prange(active.size):
        i = active[a]
        out[i] = base[i] + rate[i] * dt


@njit(parallel=True, cache=True)
def drift(pos, vel, dt, lower, period):
    """``x += v dt`` for all particles, wrapped into the box on periodic axes."""
    n = pos.shape[0]
    for i in prange(n):
        for k in range(3):
            x = pos[i, k] + vel[i, k] * dt
            L = period[k]
            if L > 0.0:
                x = lower[k] + (x - lower[k]) % L
            pos[i, k] = x


@njit(parallel=True, cache=True)
def count_outside(pos, centre, radius):
    """Number of positions farther than ``radius`` from ``centre`` (a scan without temporaries)."""
    r2 = radius * radius
    n = 0
    for i in prange(pos.shape[0]):
        dx = pos[i, 0] - centre[0]
        dy = pos[i, 1] - centre[1]
        dz = pos[i, 2] - centre[2]
        n += dx * dx + dy * dy + dz * dz > r2
    return n


@njit(parallel=True, cache=True)
def support_radius(h, support, out):
    """``out = support * h``."""
    for i in prange(h.size):
        out[i] = support * h[i]


@njit(cache=True)
def support_radius_rows(rows, h, support, out):
    """``out = support * h`` of the particles ``rows`` (those whose ``h`` a block substep changed)."""
    for a in range(rows.size):
        i = rows[a]
        out[i] = support * h[i]


@njit(parallel=True, cache=True)
def viscosity_switch(active, alpha, div_v, h, sound_speed, alpha_min, alpha_max, decay, dt):
    """Morris & Monaghan (1997) switch, integrated implicitly so alpha stays in [alpha_min, alpha_max].

    ``d alpha/dt = -(alpha - alpha_min)/tau + max(-div v, 0) (alpha_max - alpha)``,
    ``tau = h / (decay c_s)``.
    """
    for a in prange(active.size):
        i = active[a]
        inv_tau = decay * sound_speed[i] / h[i]
        source = max(-div_v[i], 0.0)
        alpha[i] = (alpha[i] + dt * (alpha_min * inv_tau + source * alpha_max)) / (1.0 + dt * (inv_tau + source))


@njit(parallel=True, cache=True)
def shakura_sunyaev_alpha(active, alpha, position, h, sound_speed, centre, gm, alpha_ss):
    """``alpha_i = 10 alpha_ss H_i / h_i`` with ``H_i = c_s,i / Omega_K,i``, ``Omega_K = sqrt(G M / r^3)``.

    With all pairs viscous this is the shear viscosity ``nu = alpha_ss c_s H``
    (Lodato & Price 2010, eq. for the cubic spline: ``nu = alpha h c_s / 10``).
    """
    for a in prange(active.size):
        i = active[a]
        dx = position[i, 0] - centre[0]
        dy = position[i, 1] - centre[1]
        dz = position[i, 2] - centre[2]
        r = np.sqrt(dx * dx + dy * dy + dz * dz)
        omega = np.sqrt(gm / max(r, 1e-300) ** 3)
        alpha[i] = 10.0 * alpha_ss * sound_speed[i] / (omega * h[i])


@njit(parallel=True, cache=True)
def hydro_timestep(active, h, vsig_max, courant, out):
    """Courant time step ``C h / v_sig`` of the active particles (inf where v_sig is 0)."""
    for a in prange(active.size):
        i = active[a]
        v = vsig_max[i]
        out[i] = courant * h[i] / v if v > 0.0 else np.inf


@njit(parallel=True, cache=True)
def force_timestep(active, length, acc, factor, out):
    """``out = min(out, C_f sqrt(length / |a|))`` of the active particles."""
    for a in prange(active.size):
        i = active[a]
        amag = math.sqrt(acc[i, 0] ** 2 + acc[i, 1] ** 2 + acc[i, 2] ** 2)
        if amag > 0.0:
            dt = factor * math.sqrt(length[i] / amag)
            if dt < out[i]:
                out[i] = dt


@njit(parallel=True, cache=True)
def permute_rows(values, order, scratch):
    """Reorder the rows of an (N, k) array in place: ``values[:m] = values[order]``, a row at a time.

    ``order`` holds m <= N rows; ``scratch`` is an (m, k) work array (float64; the fastest way, but k m
    values of work space).
    """
    n = order.size
    width = values.shape[1]
    for i in prange(n):
        for k in range(width):
            scratch[i, k] = values[order[i], k]
    for i in prange(n):
        for k in range(width):
            values[i, k] = scratch[i, k]


@njit(parallel=True, cache=True)
def permute_columns(values, order, scratch):
    """Reorder the rows of an (N, k) array in place: ``values[:m] = values[order]``, a column at a time.

    ``order`` holds m <= N rows; ``scratch`` is an (m,) work array: a vector needs m values of work
    space, not 3 m (about twice the time of :func:`permute_rows`).
    """
    n = order.size
    for k in range(values.shape[1]):
        for i in prange(n):
            scratch[i] = values[order[i], k]
        for i in prange(n):
            values[i, k] = scratch[i]


@njit(parallel=True, cache=True)
def permute_scalar(values, order, scratch):
    """Reorder an (N,) array in place: ``values[:m] = values[order]`` (``order``: m <= N rows, ``scratch``: (m,))."""
    n = order.size
    for i in prange(n):
        scratch[i] = values[order[i]]
    for i in prange(n):
        values[i] = scratch[i]


@njit(cache=True)
def drop_rows(flat, removed, width):
    """Move the rows that follow each removed row up over it, in place, in an array of ``width`` values a row.

    ``flat``: the array's values, one after the other (a C-contiguous array's
    ``reshape(-1)``); ``removed``: the removed rows, sorted, at least one.  The
    first ``N - removed.size`` rows then hold the others in their order.
    Callers pass any 8-byte array viewed as int64 (a bit copy), so one
    compiled version serves every dtype.  Serial: the copies overlap.
    """
    n = flat.size // width
    write = removed[0] * width
    for r in range(removed.size):
        stop = removed[r + 1] if r + 1 < removed.size else n
        for j in range((removed[r] + 1) * width, stop * width):
            flat[write] = flat[j]
            write += 1


@njit(parallel=True, cache=True)
def predict_smoothing_length(h, div_v, dt):
    """``h *= exp(div_v dt / 3)`` (continuity equation): the Newton iteration then starts close to its root."""
    for i in prange(h.size):
        h[i] *= math.exp(div_v[i] * dt / 3.0)

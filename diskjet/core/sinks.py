"""Sink particles in code units: their pull on the particles and on each other, accretion, orbit steps.

Every function takes plain float64 arrays in code units and the code value of
``G``.  A sink ``s`` softens its pull with its own length ``sink_h[s]`` by the
pair laws of :mod:`diskjet.core.softening` (0: a point mass).  With block time
steps each particle's pull towards each sink is kept (:func:`sink_pulls`) so
that the sinks receive the opposite momentum whenever the particle is kicked
(:func:`sink_reaction`).
"""
import math

import numpy as np
from numba import njit, prange

from .softening import NEWTON, softened

#: below this many particles the sink passes run on one thread (waking threads costs more)
SERIAL_BELOW = 2048


@njit(inline="always", cache=True)
def _offset(pos, i, sink_pos, s):
    # x_i - x_s and its squared length
    dx = pos[i, 0] - sink_pos[s, 0]
    dy = pos[i, 1] - sink_pos[s, 1]
    dz = pos[i, 2] - sink_pos[s, 2]
    return dx, dy, dz, dx * dx + dy * dy + dz * dz


@njit(inline="always", cache=True)
def _sink_softened(mode, r2, h):
    # (g, phi) at squared distance r2 > 0 from a sink softened by h (0: a point mass)
    if h > 0.0:
        return softened(mode, math.sqrt(r2), h)
    return softened(NEWTON, math.sqrt(r2), 1.0)


@njit(inline="always", cache=True)
def _sink_gas_range(lo, hi, pos, mass, acc, update, sink_pos, sink_mass, sink_h, mode, G, partial):
    # particles lo..hi-1: pull of the sinks added to acc (rows with update set, or all if update is empty);
    # reflex sums and energy into partial (S, 4) from every particle
    n_sinks = sink_mass.size
    some = update.size == pos.shape[0]
    for i in range(lo, hi):
        ax = 0.0
        ay = 0.0
        az = 0.0
        for s in range(n_sinks):
            dx, dy, dz, r2 = _offset(pos, i, sink_pos, s)
            if r2 == 0.0:
                continue
            g, p = _sink_softened(mode, r2, sink_h[s])
            f = G * sink_mass[s] * g
            ax -= f * dx
            ay -= f * dy
            az -= f * dz
            fm = G * mass[i] * g
            partial[s, 0] += fm * dx
            partial[s, 1] += fm * dy
            partial[s, 2] += fm * dz
            partial[s, 3] += G * sink_mass[s] * mass[i] * p
        if some and not update[i]:
            continue
        acc[i, 0] += ax
        acc[i, 1] += ay
        acc[i, 2] += az


@njit(parallel=True, cache=True)
def _sink_gas_parallel(pos, mass, acc, update, sink_pos, sink_mass, sink_h, mode, G, partial):
    n = pos.shape[0]
    n_chunks = partial.shape[0]
    per_chunk = (n + n_chunks - 1) // n_chunks
    for c in prange(n_chunks):
        _sink_gas_range(c * per_chunk, min(n, (c + 1) * per_chunk), pos, mass, acc, update, sink_pos, sink_mass,
                        sink_h, mode, G, partial[c])


@njit(cache=True)
def _sink_gas_serial(pos, mass, acc, update, sink_pos, sink_mass, sink_h, mode, G, partial):
    _sink_gas_range(0, pos.shape[0], pos, mass, acc, update, sink_pos, sink_mass, sink_h, mode, G, partial[0])


@njit(cache=True)
def _sink_reduce(partial, sink_moving):
    n_sinks = partial.shape[1]
    sink_acc = np.zeros((n_sinks, 3))
    energy = 0.0
    for c in range(partial.shape[0]):
        for s in range(n_sinks):
            if sink_moving[s]:
                for k in range(3):
                    sink_acc[s, k] += partial[c, s, k]
            energy += partial[c, s, 3]
    return sink_acc, energy


def sink_gas_gravity(pos, mass, acc, sink_pos, sink_mass, sink_h, sink_moving, mode, G, update=None):
    """Pull of the sinks on the particles and the particles' pull on the sinks.

    Each sink ``s`` softens its pull with its own length ``sink_h[s]`` (the
    kernel's ``h`` in kernel modes, the Plummer length otherwise; 0: point
    mass).  The particles' acceleration is *added* to ``acc``; returns
    ``(sink_acc (S, 3), energy)``: the reflex acceleration of each sink (zero
    where ``sink_moving[s]`` is False) and the sink-particle potential energy.
    The reflex sums are made per chunk of particles in a fixed order, so the
    result does not depend on the thread count.  ``update`` (a boolean (N,)
    array, block time steps) limits the particles whose ``acc`` changes; the
    reflex and the energy always come from every particle.  Code units.
    """
    n = pos.shape[0]
    update = _EVERY if update is None else update
    if n < SERIAL_BELOW:
        partial = np.zeros((1, sink_mass.size, 4))
        _sink_gas_serial(pos, mass, acc, update, sink_pos, sink_mass, sink_h, mode, G, partial)
    else:
        partial = np.zeros((64, sink_mass.size, 4))
        _sink_gas_parallel(pos, mass, acc, update, sink_pos, sink_mass, sink_h, mode, G, partial)
    return _sink_reduce(partial, sink_moving)


#: the "every particle" mask of :func:`sink_gas_gravity`
_EVERY = np.zeros(0, dtype=np.bool_)


@njit(cache=True)
def sink_sink_gravity(sink_pos, sink_mass, sink_h, sink_moving, mode, G, sink_acc):
    """Mutual pull of the sinks (pair softening: the larger of the two lengths); adds to ``sink_acc``.

    Returns the sink-sink potential energy (code units).
    """
    n_sinks = sink_mass.size
    energy = 0.0
    for a in range(n_sinks):
        for b in range(a + 1, n_sinks):
            dx, dy, dz, r2 = _offset(sink_pos, a, sink_pos, b)
            g, p = _sink_softened(mode, r2, max(sink_h[a], sink_h[b]))
            energy += G * sink_mass[a] * sink_mass[b] * p
            if sink_moving[a]:
                sink_acc[a, 0] -= G * sink_mass[b] * g * dx
                sink_acc[a, 1] -= G * sink_mass[b] * g * dy
                sink_acc[a, 2] -= G * sink_mass[b] * g * dz
            if sink_moving[b]:
                sink_acc[b, 0] += G * sink_mass[a] * g * dx
                sink_acc[b, 1] += G * sink_mass[a] * g * dy
                sink_acc[b, 2] += G * sink_mass[a] * g * dz
    return energy


#: the particles are scanned for accretion in this many chunks of rows (fixed: the rows found, in order, do not
#: depend on the threads)
ACCRETION_CHUNKS = 64


@njit(inline="always", cache=True)
def _inside_count(pos, first, last, sink_pos, sink_radius):
    # how many of the rows first ... last-1 are inside an accretion radius (each counted once per sink)
    inside = 0
    for s in range(sink_radius.size):
        ra = sink_radius[s]
        if ra <= 0.0:
            continue
        ra2 = ra * ra
        sx, sy, sz = sink_pos[s, 0], sink_pos[s, 1], sink_pos[s, 2]
        for i in range(first, last):  # no branch: vectorised
            dx = pos[i, 0] - sx
            dy = pos[i, 1] - sy
            dz = pos[i, 2] - sz
            inside += dx * dx + dy * dy + dz * dz < ra2
    return inside


@njit(parallel=True, cache=True)
def accretion_targets(pos, vel, mass, sink_pos, sink_vel, sink_mass, sink_radius, G):
    """The particles accreted: ``(rows, sinks)``, their rows (int64, ascending) and the sink that takes each.

    A particle is accreted by sink ``s`` when it is inside ``sink_radius[s]``
    and bound to it, ``|v - v_s|^2 / 2 - G (M_s + m) / r < 0``; if several sinks
    qualify, the most bound one (lowest specific two-body energy) takes it.
    Almost always no particle is inside a radius: a branch-free count per
    chunk of rows finds that first; then only the chunks with particles
    inside are read again, and nothing of size N is written.
    """
    n = pos.shape[0]
    n_chunks = ACCRETION_CHUNKS if n >= SERIAL_BELOW else 1
    per_chunk = (n + n_chunks - 1) // n_chunks
    counts = np.zeros(n_chunks, dtype=np.int64)
    for c in prange(n_chunks):
        counts[c] = _inside_count(pos, c * per_chunk, min(n, (c + 1) * per_chunk), sink_pos, sink_radius)
    offsets = np.zeros(n_chunks + 1, dtype=np.int64)
    for c in range(n_chunks):
        offsets[c + 1] = offsets[c] + counts[c]
    rows = np.empty(offsets[n_chunks], dtype=np.int64)
    sinks = np.full(offsets[n_chunks], -1, dtype=np.int64)
    for c in prange(n_chunks):
        if counts[c] == 0:
            continue
        k = offsets[c]
        for i in range(c * per_chunk, min(n, (c + 1) * per_chunk)):
            best = -1
            best_e = 0.0
            inside = False
            for s in range(sink_radius.size):
                ra = sink_radius[s]
                if ra <= 0.0:
                    continue
                dx, dy, dz, r2 = _offset(pos, i, sink_pos, s)
                if r2 >= ra * ra:
                    continue
                inside = True
                dvx = vel[i, 0] - sink_vel[s, 0]
                dvy = vel[i, 1] - sink_vel[s, 1]
                dvz = vel[i, 2] - sink_vel[s, 2]
                r = math.sqrt(r2)
                e = 0.5 * (dvx * dvx + dvy * dvy + dvz * dvz) - (G * (sink_mass[s] + mass[i]) / r if r > 0.0
                                                                 else np.inf)
                if e < best_e:
                    best_e = e
                    best = s
            if inside:  # (a row inside two radii was counted twice: the slots left over keep the sink -1)
                rows[k] = i
                sinks[k] = best
                k += 1
    taken = sinks >= 0
    return rows[taken], sinks[taken]


@njit(inline="always", cache=True)
def _orbit_range(lo, hi, pos, sink_pos, sink_mass, sink_h, G, fraction):
    dt_min = np.inf
    for i in range(lo, hi):
        for s in range(sink_mass.size):
            dx, dy, dz, r2 = _offset(pos, i, sink_pos, s)
            r = max(math.sqrt(r2), sink_h[s])
            if r > 0.0 and sink_mass[s] > 0.0:
                dt = fraction * 2.0 * math.pi * math.sqrt(r * r * r / (G * sink_mass[s]))
                if dt < dt_min:
                    dt_min = dt
    return dt_min


@njit(parallel=True, cache=True)
def _orbit_parallel(pos, sink_pos, sink_mass, sink_h, G, fraction, best):
    n = pos.shape[0]
    n_chunks = best.size
    per_chunk = (n + n_chunks - 1) // n_chunks
    for c in prange(n_chunks):
        best[c] = _orbit_range(c * per_chunk, min(n, (c + 1) * per_chunk), pos, sink_pos, sink_mass, sink_h, G,
                               fraction)


@njit(cache=True)
def _orbit_serial(pos, sink_pos, sink_mass, sink_h, G, fraction):
    return _orbit_range(0, pos.shape[0], pos, sink_pos, sink_mass, sink_h, G, fraction)


@njit(parallel=True, cache=True)
def sink_orbit_timestep_each(active, pos, sink_pos, sink_mass, sink_h, G, fraction, out):
    """``out[i] = min(out[i], fraction 2 pi sqrt(r^3 / (G M_s)))`` over the sinks, for the active particles.

    The per-particle form of :func:`sink_orbit_timestep` (block time steps); code units.
    """
    for a in prange(active.size):
        i = active[a]
        dt = _orbit_range(i, i + 1, pos, sink_pos, sink_mass, sink_h, G, fraction)
        if dt < out[i]:
            out[i] = dt


def sink_orbit_timestep(pos, sink_pos, sink_mass, sink_h, G, fraction):
    """Smallest ``fraction * 2 pi sqrt(r^3 / (G M_s))`` over particles and sinks (time, code units).

    ``r`` is at least ``sink_h[s]`` (inside a softened sink the orbital time
    does not shrink further).
    """
    if pos.shape[0] < SERIAL_BELOW:
        return _orbit_serial(pos, sink_pos, sink_mass, sink_h, G, fraction)
    best = np.empty(64)
    _orbit_parallel(pos, sink_pos, sink_mass, sink_h, G, fraction, best)
    return best.min()


@njit(parallel=True, cache=True)
def sink_pulls(active, pos, acc, sink_pos, sink_mass, sink_h, mode, G, pull):
    """Block steps: the pull of every sink on the active particles, kept per sink and added to ``acc``.

    ``pull[i, 3 s : 3 s + 3]`` is the acceleration of particle ``i`` towards
    sink ``s`` (code units); :func:`sink_reaction` gives each sink the
    opposite momentum whenever the particle is kicked, so the pair's momentum
    is kept exactly however differently the two are stepped.
    """
    n_sinks = sink_mass.size
    for a in prange(active.size):
        i = active[a]
        ax = 0.0
        ay = 0.0
        az = 0.0
        for s in range(n_sinks):
            dx, dy, dz, r2 = _offset(pos, i, sink_pos, s)
            f = 0.0
            if r2 > 0.0:
                g, p = _sink_softened(mode, r2, sink_h[s])
                f = G * sink_mass[s] * g
            pull[i, 3 * s] = -f * dx
            pull[i, 3 * s + 1] = -f * dy
            pull[i, 3 * s + 2] = -f * dz
            ax -= f * dx
            ay -= f * dy
            az -= f * dz
        acc[i, 0] += ax
        acc[i, 1] += ay
        acc[i, 2] += az


@njit(cache=True)
def sink_reaction(group, mass, pull, sink_mass, sink_moving, dt_half, sink_vel):
    """Block steps: the particles ``group`` were kicked by ``dt_half``; give each moving sink the opposite momentum.

    ``sink_vel[s] -= sum_i m_i pull[i, s] dt_half / M_s`` (a serial sum in
    the order of ``group``, so the result does not depend on the thread count).
    ``dt_half`` (float64 array, code time) holds one half step for every
    particle (size 1) or one per particle of ``group``.
    """
    each = dt_half.size == group.size and group.size > 1
    for s in range(sink_mass.size):
        if not sink_moving[s] or sink_mass[s] <= 0.0:
            continue
        px = 0.0
        py = 0.0
        pz = 0.0
        for a in range(group.size):
            i = group[a]
            m = mass[i] * dt_half[a] if each else mass[i]
            px += m * pull[i, 3 * s]
            py += m * pull[i, 3 * s + 1]
            pz += m * pull[i, 3 * s + 2]
        scale = 1.0 / sink_mass[s] if each else dt_half[0] / sink_mass[s]
        sink_vel[s, 0] -= px * scale
        sink_vel[s, 1] -= py * scale
        sink_vel[s, 2] -= pz * scale

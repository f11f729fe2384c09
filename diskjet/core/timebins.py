"""Block (hierarchical) time steps: bins on an integer time line, predictions and the step limiter.

A *cycle* of length ``dt_top`` (code time) is cut into ``T = 2**(L - 1)``
ticks, ``L`` the number of levels.  A particle in bin ``b`` (0 <= b < L) takes
steps of ``T >> b`` ticks, i.e. ``dt_top / 2**b``; each particle's current
step runs from ``tick_start`` to ``tick_end`` (int64).  The bin of a desired
step ``dt`` is the smallest ``b`` with ``dt_top / 2**b <= dt (1 + STEP_TOLERANCE)``,
so a step is never longer than the particle's criteria allow (but for round-off)
and ``dt_j <= 2**D dt_i`` implies ``b_j >= b_i - D`` for any ``dt_top``: the
limiter keeps holding when the next cycle is shortened to land on an output time.

The limiter (Saitoh & Makino 2009) asks every particle to be in a bin at most
``D`` (default 2) levels above the largest bin among the particles whose
kernels overlap its own.  It walks the neighbour tree once per
leaf, pruned by the largest bin in each node, and compares particle pairs only
in the leaves whose bins ask for more (the neighbours of ``j`` being the
particles within ``max(R_i, R_j)``, as in the force pass); an inactive particle
that fails it is *woken*: its step is cut to end at the next step of the
particles that triggered it.

Code units throughout; all passes are compiled ``prange`` loops except the
bottom-up node maxima (a few operations per node).  The limiter's loop over
the leaves to raise calls :func:`raise_leaves` by address
(:mod:`diskjet.core.ranges`), so that its code is compiled once.
"""
import math

import numpy as np
from numba import njit, prange

from .ranges import run_ranges
from .tree import axis_period, box_box_distance2, box_distance2, box_node_distance2, min_image

#: largest number of levels (ticks are int64 and the cycle has 2**(L-1) of them)
MAX_LEVELS = 40

#: a desired step this close below a bin's length (relative) takes that bin: a cycle that lands on a row is the
#: difference of two row times, which rounds differently from a step doubled by the growth limit, and a step
#: that misses its bin by one ulp would take half of it
STEP_TOLERANCE = 1e-12


@njit(inline="always", cache=True)
def bin_of(dt, dt_top, n_levels):
    """Smallest bin ``b`` in ``[0, n_levels)`` with ``dt_top / 2**b <= dt (1 + STEP_TOLERANCE)`` (``n_levels - 1``
    if none)."""
    dt = dt * (1.0 + STEP_TOLERANCE)
    if not dt < dt_top:  # also catches inf
        return 0
    if not dt > 0.0:
        return n_levels - 1
    b = int(math.ceil(math.log2(dt_top / dt)))
    b = min(max(b, 0), n_levels - 1)
    # log2 may be off by one ulp: make the choice exact with powers of two
    while b < n_levels - 1 and math.ldexp(dt_top, -b) > dt:
        b += 1
    while b > 0 and math.ldexp(dt_top, -(b - 1)) <= dt:
        b -= 1
    return b


@njit(parallel=True, cache=True)
def start_cycle(dt_desired, dt_top, n_levels, bins, tick_start, tick_end):
    """Bins of every particle at the start of a cycle; every step starts at tick 0."""
    top = np.int64(1) << np.int64(n_levels - 1)
    for i in prange(dt_desired.size):
        b = bin_of(dt_desired[i], dt_top, n_levels)
        bins[i] = b
        tick_start[i] = 0
        tick_end[i] = top >> np.int64(b)


@njit(parallel=True, cache=True)
def next_bins(active, dt_desired, dt_top, n_levels, now, bins):
    """Bins of the active particles for their next step, which starts at tick ``now``.

    A longer step is allowed only where ``now`` is one of its boundaries
    (the bins stay nested); a shorter one always is.
    """
    top = np.int64(1) << np.int64(n_levels - 1)
    for a in prange(active.size):
        i = active[a]
        b = bin_of(dt_desired[i], dt_top, n_levels)
        while b < n_levels - 1 and now % (top >> np.int64(b)) != 0:
            b += 1
        bins[i] = b


@njit(parallel=True, cache=True)
def start_steps(active, now, n_levels, bins, tick_start, tick_end):
    """The active particles start a step of their bin at tick ``now``."""
    top = np.int64(1) << np.int64(n_levels - 1)
    for a in prange(active.size):
        i = active[a]
        tick_start[i] = now
        tick_end[i] = now + (top >> np.int64(bins[i]))


@njit(parallel=True, cache=True)
def limit_growth(active, dt, tick_start, tick_end, tick, growth, max_step):
    """``dt <= min(max_step, growth x the step just finished)`` for the active particles (``growth <= 0``: no limit)."""
    for a in prange(active.size):
        i = active[a]
        d = min(dt[i], max_step)
        if growth > 0.0:
            d = min(d, growth * (tick_end[i] - tick_start[i]) * tick)
        dt[i] = d


@njit(parallel=True, cache=True)
def cap_desired(dt, bins, dt_top):
    """``dt = min(dt, dt_top / 2**bin)``: the desired steps keep the limiter's bins for any later ``dt_top``."""
    for i in prange(dt.size):
        dt[i] = min(dt[i], math.ldexp(dt_top, -bins[i]))


@njit(parallel=True, cache=True)
def predict_particles(idx, now, tick, support, h, rho, div_v, tick_predicted, radius, tick_start, tick_end, velocity,
                      energy):
    """Bring the particles ``idx`` to tick ``now``: what an active particle reads of its neighbours.

    ``velocity`` is ``(vel, acc, vel_out)`` (velocity [length/time],
    acceleration [length/time^2], predicted velocity, written) and ``energy``
    is ``(energy_on, u, du_dt, u_out)`` (whether there is an energy equation,
    specific internal energy [length^2/time^2], its rate, predicted energy,
    written; the arrays are read only with ``energy_on``); ``tick`` is the
    code time of one tick.

    - ``h *= exp(div_v dt / 3)`` and ``rho`` with it (continuity, ``rho h^3``
      kept), ``dt`` the time since ``tick_predicted``, which is set to ``now``;
      ``div_v`` is constant between a particle's density updates, so a particle
      brought forward once over several substeps is where it would be after
      one prediction per substep;
    - ``radius = support * h``;
    - ``vel_out = vel + acc (now - start - (end - start)/2) tick``: ``vel`` is
      the half-kicked velocity of the particle's current step, so for a
      particle whose step ends at ``now`` this is the KDK prediction
      ``v_1/2 + a dt/2``, for the others the velocity at ``now`` to first
      order; ``u_out`` from ``u`` and ``du_dt`` alike (only with ``energy_on``,
      an energy equation).
    """
    vel, acc, vel_out = velocity
    energy_on, u, du_dt, u_out = energy
    for a in prange(idx.size):
        i = idx[a]
        d = div_v[i] * ((now - tick_predicted[i]) * tick)
        if d != 0.0:
            e = math.exp(d / 3.0)
            h[i] *= e
            rho[i] /= e * e * e
        tick_predicted[i] = now
        radius[i] = support * h[i]
        f = ((now - tick_start[i]) - 0.5 * (tick_end[i] - tick_start[i])) * tick
        for k in range(3):
            vel_out[i, k] = vel[i, k] + acc[i, k] * f
        if energy_on:
            u_out[i] = u[i] + du_dt[i] * f


@njit(cache=True)
def flagged_particles(leaves, flags, start, count):
    """The particles (int64, ascending) of the leaves with ``flags`` set."""
    total = 0
    for li in range(leaves.size):
        if flags[leaves[li]]:
            total += count[leaves[li]]
    out = np.empty(total, dtype=np.int64)
    k = 0
    for li in range(leaves.size):
        leaf = leaves[li]
        if flags[leaf]:
            for i in range(start[leaf], start[leaf] + count[leaf]):
                out[k] = i
                k += 1
    return out


@njit(parallel=True, cache=True)
def viscosity_switch(active, alpha, div_v, h, sound_speed, alpha_min, alpha_max, decay, tick_start, tick_end, tick):
    """Morris & Monaghan switch (as :func:`diskjet.core.integrate.viscosity_switch`) over each particle's own step."""
    for a in prange(active.size):
        i = active[a]
        dt = (tick_end[i] - tick_start[i]) * tick
        inv_tau = decay * sound_speed[i] / h[i]
        source = max(-div_v[i], 0.0)
        alpha[i] = (alpha[i] + dt * (alpha_min * inv_tau + source * alpha_max)) / (1.0 + dt * (inv_tau + source))


@njit(cache=True)
def extremes(values):
    """Smallest and largest entry of a non-empty 1D array, in one pass."""
    low = values[0]
    high = values[0]
    for a in range(1, values.size):
        low = min(low, values[a])
        high = max(high, values[a])
    return low, high


@njit(cache=True)
def active_leaves(leaves, start, count, mask):
    """The leaves that hold at least one particle with ``mask`` set."""
    out = np.empty(leaves.size, dtype=np.int64)
    found = 0
    for li in range(leaves.size):
        leaf = leaves[li]
        for i in range(start[leaf], start[leaf] + count[leaf]):
            if mask[i]:
                out[found] = leaf
                found += 1
                break
    return out[:found].copy()


@njit(cache=True)
def leaves_holding(leaves, start, count, rows):
    """The leaves that hold at least one of the particles ``rows`` (as :func:`active_leaves`, without a mask).

    ``rows`` must be sorted, and ``leaves`` in tree order (their particle
    ranges follow each other and cover every particle), so one merge of the
    two finds them: the work grows with ``rows`` and the leaves, not with N.
    """
    out = np.empty(min(leaves.size, rows.size), dtype=np.int64)
    found = 0
    li = 0
    for a in range(rows.size):
        i = rows[a]
        while start[leaves[li]] + count[leaves[li]] <= i:
            li += 1
        if found == 0 or out[found - 1] != leaves[li]:
            out[found] = leaves[li]
            found += 1
    return out[:found].copy()


@njit(parallel=True, cache=True)
def _node_bin_range(bins, mask, start, count, nxt):
    # per node: the largest bin of the particles with mask set (-1: none) and the smallest bin of all;
    # the leaves (every particle) in parallel, then the other nodes bottom-up (children follow their parent)
    n_nodes = start.size
    node_max = np.empty(n_nodes, dtype=np.int64)
    node_min = np.empty(n_nodes, dtype=np.int64)
    for node in prange(n_nodes):
        if nxt[node] != node + 1:
            continue
        b = -1
        low = bins[start[node]]
        for j in range(start[node], start[node] + count[node]):
            low = min(low, bins[j])
            if mask[j]:
                b = max(b, bins[j])
        node_max[node] = b
        node_min[node] = low
    for node in range(n_nodes - 1, -1, -1):
        if nxt[node] == node + 1:
            continue
        c = node + 1
        b = node_max[c]
        low = node_min[c]
        while c < nxt[node]:
            b = max(b, node_max[c])
            low = min(low, node_min[c])
            c = nxt[c]
        node_max[node] = b
        node_min[node] = low
    return node_max, node_min


#: source leaves taken together by a walk (consecutive in tree order, so near each other): the walk prunes with
#: their common box, and tests each of them only at the leaves it reaches
WALK_GROUP = 8

#: leaves per call of the limiter's range function from its parallel loop
LIMITER_CHUNK = 16

#: "asks for no bin" (lower than any bin a source asks of its neighbours)
NO_BIN = np.iinfo(np.int64).min


@njit(cache=True)
def _source_groups(sources, levels_apart, node_max, lower, upper, rmax):
    # per group of WALK_GROUP consecutive sources: the box around them, their largest radius and the highest
    # bin that one of them asks of its neighbours (with bin ranges; a source with no masked particle asks for
    # none, and a group with none asks for NO_BIN)
    bins = node_max.size > 0
    n_groups = (sources.size + WALK_GROUP - 1) // WALK_GROUP
    box = np.empty((n_groups, 6))
    radius = np.zeros(n_groups)
    required = np.full(n_groups, NO_BIN if bins else 0, dtype=np.int64)
    for g in range(n_groups):
        for k in range(3):
            box[g, k] = np.inf
            box[g, 3 + k] = -np.inf
        for a in range(g * WALK_GROUP, min((g + 1) * WALK_GROUP, sources.size)):
            s = sources[a]
            if bins and node_max[s] < 0:
                continue
            for k in range(3):
                box[g, k] = min(box[g, k], lower[s, k])
                box[g, 3 + k] = max(box[g, 3 + k], upper[s, k])
            radius[g] = max(radius[g], rmax[s])
            if bins:
                required[g] = max(required[g], node_max[s] - levels_apart)
    return box, radius, required


@njit(cache=True)
def _flag_reached(g, sources, margin, levels_apart, node_max, node_min, nxt, lower, upper, rmax, period, bins, box,
                  radius, group_required, flags):
    # one group's walk of reached_leaves: flags the leaves it reaches
    n_nodes = nxt.size
    lx, ly, lz, ux, uy, uz = box[g, 0], box[g, 1], box[g, 2], box[g, 3], box[g, 4], box[g, 5]
    r_group = radius[g]
    node = 0
    while node < n_nodes:
        reach = margin * max(r_group, rmax[node])
        if ((not bins or node_min[node] < group_required[g])
                and box_node_distance2(lx, ly, lz, ux, uy, uz, lower, upper, node, period) < reach * reach):
            if nxt[node] == node + 1:
                for a in range(g * WALK_GROUP, min((g + 1) * WALK_GROUP, sources.size)):
                    source = sources[a]
                    if bins and (node_max[source] < 0 or node_min[node] >= node_max[source] - levels_apart):
                        continue
                    reach = margin * max(rmax[source], rmax[node])
                    if box_box_distance2(lower, upper, source, node, period) < reach * reach:
                        flags[node] = True
                        break
                node = nxt[node]
            else:
                node += 1
        else:
            node = nxt[node]


@njit(parallel=True, cache=True)
def reached_leaves(sources, margin, levels_apart, node_max, node_min, nxt, lower, upper, rmax, period):
    """Flags (one per node) of the leaves within ``margin * max(rmax[source], rmax[leaf])`` of a leaf in ``sources``.

    Without bin ranges (``node_max``, ``node_min`` empty) these are the leaves
    that a pass over ``sources`` may read: the force pass's symmetric reach
    and, with ``margin`` above the density pass's cache margin, the density
    pass's too.  With the bin ranges of :func:`_node_bin_range` a leaf is
    flagged only where it also holds a bin more than ``levels_apart`` below
    the largest bin of the source's particles with the mask set (sources with
    none are skipped): the leaves in which the limiter may raise a bin.

    ``sources`` in tree order walk the tree in groups of :data:`WALK_GROUP`
    (one walk per group, pruned with the group's box, its largest radius and
    the highest bin it asks for; each source tested where the walk reaches a
    leaf): the same flags as one walk per source.  The walks only ever set
    flags, so they run in any order.
    """
    flags = np.zeros(nxt.size, dtype=np.bool_)
    n_nodes = nxt.size
    bins = node_max.size == n_nodes
    box, radius, group_required = _source_groups(sources, levels_apart, node_max, lower, upper, rmax)
    for g in prange(radius.size):
        if bins and group_required[g] == NO_BIN:
            continue  # no source of the group asks for a bin (tested here: a call passes many arrays)
        # the walk in a function of its own (with a signed index): the parallel loop's body stays small to compile
        _flag_reached(np.int64(g), sources, margin, levels_apart, node_max, node_min, nxt, lower, upper, rmax,
                      period, bins, box, radius, group_required, flags)
    return flags


@njit(inline="always", cache=True)
def _raise_needs(s, c, node, required, need, given, mask, levels_apart, pos, radius, tree):
    # the bins that the sources (mask) of leaf ``node`` ask of the particles s .. s + c - 1 within reach
    # (tree: Tree.arrays)
    start, count, nxt, lower, upper, rmax, period = tree
    for k in range(c):
        j = s + k
        if required <= need[k]:
            continue
        r = max(radius[j], rmax[node])
        if box_distance2(pos[j, 0], pos[j, 1], pos[j, 2], lower, upper, node, period) >= r * r:
            continue
        for i in range(start[node], start[node] + count[node]):
            b = given[i] - levels_apart
            if b <= need[k] or not mask[i]:
                continue
            dx = min_image(pos[i, 0] - pos[j, 0], axis_period(period, 0))
            dy = min_image(pos[i, 1] - pos[j, 1], axis_period(period, 1))
            dz = min_image(pos[i, 2] - pos[j, 2], axis_period(period, 2))
            reach_ij = max(radius[j], radius[i])
            if dx * dx + dy * dy + dz * dz < reach_ij * reach_ij:
                need[k] = b


@njit(cache=True)
def _raise_leaf(leaf, levels_apart, node_min, node_max, given, sources, group_box, group_radius, group_required, mask,
                now, n_levels, top, pos, radius, tree, bins, tick_end, woken_end):
    # the limiter's work on one leaf that may need raising (its own function: the parallel loop's body stays
    # small to compile); returns the number of particles woken
    start, count, nxt, lower, upper, rmax, period = tree
    n_nodes = start.size
    woken = 0
    s = start[leaf]
    c = count[leaf]
    low = node_min[leaf]
    need = np.empty(c, dtype=np.int64)
    for k in range(c):
        need[k] = given[s + k]
    if sources.size:
        # the source leaves tested directly (cheaper than a walk from the root), in groups first
        for g in range(group_radius.size):
            reach = max(rmax[leaf], group_radius[g])
            if (group_required[g] <= low or box_node_distance2(group_box[g, 0], group_box[g, 1], group_box[g, 2],
                                                               group_box[g, 3], group_box[g, 4], group_box[g, 5],
                                                               lower, upper, leaf, period) >= reach * reach):
                continue
            for a in range(g * WALK_GROUP, min((g + 1) * WALK_GROUP, sources.size)):
                node = sources[a]
                required = node_max[node] - levels_apart
                reach = max(rmax[leaf], rmax[node])
                if required > low and box_box_distance2(lower, upper, leaf, node, period) < reach * reach:
                    _raise_needs(s, c, node, required, need, given, mask, levels_apart, pos, radius, tree)
    else:
        node = 0
        while node < n_nodes:
            required = node_max[node] - levels_apart
            reach = max(rmax[leaf], rmax[node])
            if required > low and box_box_distance2(lower, upper, leaf, node, period) < reach * reach:
                if nxt[node] == node + 1:
                    _raise_needs(s, c, node, required, need, given, mask, levels_apart, pos, radius, tree)
                    node = nxt[node]
                else:
                    node += 1
            else:
                node = nxt[node]
    for k in range(c):
        j = s + k
        if need[k] <= given[j]:
            continue
        if mask[j]:
            bins[j] = need[k]  # a shorter step always fits the current tick
            continue
        bins[j] = need[k]
        step = top >> np.int64(min(need[k] + levels_apart, n_levels - 1))
        end = (now // step + 1) * step
        if end < tick_end[j]:
            woken_end[j] = tick_end[j]
            tick_end[j] = end
            woken += 1
    return woken


def limiter(leaves, mask, now, n_levels, levels_apart, pos, radius, tree, bins, tick_start, tick_end, woken_end,
            within_reach, sources):
    """Saitoh & Makino (2009) limiter: no particle more than ``levels_apart`` bins above a neighbour's.

    The particles that start a step now are the sources: a neighbour of one of
    them whose bin is more than ``levels_apart`` below its new bin is raised
    (woken if it is inside a step).  Only they change bins, so between two of
    a particle's steps the condition can break only by motion, and the
    particle's next step start (at least as soon as its neighbours' in lower
    bins) restores it.

    Parameters
    ----------
    leaves : int64 array
        Every leaf of the tree.
    mask : bool array (N,)
        The particles that start a new step at tick ``now`` (their ``bins``
        hold the new choice and are raised in place where needed).
    now, n_levels, levels_apart : int
        Current tick, number of levels, largest allowed difference of bins.
    pos, radius : arrays
        Positions [length] and support radii [length] (the tree's ``rmax`` is built from them).
    tree : tuple
        :attr:`diskjet.core.tree.Tree.arrays`.
    bins, tick_start, tick_end : int64 arrays (N,)
        Updated: an inactive particle that must wake gets the required bin
        and a step that ends at the next step of the bin that woke it.
    woken_end : int64 array (N,)
        ``-1`` on entry; set to the previous ``tick_end`` of each woken particle (the others are left at ``-1``).
    within_reach : bool array (nodes,) or (0,)
        Flags of a superset of the leaves within reach of the sources (the
        leaves that the substep's passes read, :func:`reached_leaves`), or empty:
        the limiter then finds them itself.
    sources : int64 array
        The leaves that hold a particle with ``mask`` set, each tested
        directly against every leaf to raise, or empty: the tree is walked
        from each such leaf instead.  With ``within_reach`` as well, the
        limiter reads only the particles of the flagged leaves (which hold
        the sources): its work is then independent of N.

    Returns
    -------
    int
        Number of particles woken.
    """
    reached, node_min, node_max, given, highest, groups = _limiter_setup(leaves, mask, levels_apart, tree, bins,
                                                                        within_reach, sources)
    group_box, group_radius, group_required = groups
    top = np.int64(1) << np.int64(n_levels - 1)
    return run_ranges(_limiter_loop, raise_leaves,
                      (leaves, reached, highest, levels_apart, node_min, node_max, given, sources, group_box,
                       group_radius, group_required, mask, now, n_levels, top, pos, radius, tree, bins, tick_end,
                       woken_end))


@njit(parallel=True, cache=True)
def _limiter_setup(leaves, mask, levels_apart, tree, bins, within_reach, sources):
    # the limiter's bin ranges per node, the leaves within reach of a source, the bins as they were and the
    # sources' groups: (reached, node_min, node_max, given, highest, (group_box, group_radius, group_required))
    start, count, nxt, lower, upper, rmax, period = tree
    n_nodes = start.size
    # the pass reads the bins as they were (``given``) and writes the raised ones: no cascade within a pass, and
    # no dependence on the order in which the threads take the leaves
    if within_reach.size == n_nodes and sources.size:
        # the sources and the leaves within their reach are known: bin ranges and bins as they were only
        # there (the sources' largest masked bin, the reached leaves' smallest bin), no pass over every particle
        reached = within_reach
        node_max = np.empty(n_nodes, dtype=np.int64)
        node_min = np.empty(n_nodes, dtype=np.int64)
        given = np.empty(bins.size, dtype=np.int64)
        for a in range(sources.size):
            node = sources[a]
            b = -1
            for j in range(start[node], start[node] + count[node]):
                given[j] = bins[j]  # (a source's leaf is among the flagged ones too)
                if mask[j]:
                    b = max(b, bins[j])
            node_max[node] = b
        for li in prange(leaves.size):
            leaf = leaves[li]
            if not reached[leaf]:
                continue
            low = bins[start[leaf]]
            for j in range(start[leaf], start[leaf] + count[leaf]):
                given[j] = bins[j]
                low = min(low, bins[j])
            node_min[leaf] = low
        highest = -1
        for a in range(sources.size):
            highest = max(highest, node_max[sources[a]])
    else:
        node_max, node_min = _node_bin_range(bins, mask, start, count, nxt)
        highest = node_max[0]
        # most leaves are far from every source, or hold no bin low enough: found first, and skipped below
        if within_reach.size == n_nodes:
            reached = within_reach
        else:
            reached = reached_leaves(leaves, 1.0, levels_apart, node_max, node_min, nxt, lower, upper, rmax,
                                     period)
        given = bins.copy()
    groups = _source_groups(sources, levels_apart, node_max, lower, upper, rmax)
    return reached, node_min, node_max, given, highest, groups


@njit(parallel=True, cache=True)
def _limiter_loop(leaf_range, leaves, reached, highest, levels_apart, node_min, node_max, given, sources, group_box,
                  group_radius, group_required, mask, now, n_levels, top, pos, radius, tree, bins, tick_end,
                  woken_end):
    n_chunks = (leaves.size + LIMITER_CHUNK - 1) // LIMITER_CHUNK
    total = 0
    for chunk in prange(n_chunks):
        first = np.int64(chunk) * LIMITER_CHUNK
        total += leaf_range(first, min(first + LIMITER_CHUNK, leaves.size), leaves, reached, highest, levels_apart,
                            node_min, node_max, given, sources, group_box, group_radius, group_required, mask,
                            now, n_levels, top, pos, radius, tree, bins, tick_end, woken_end)
    return total


@njit(nogil=True, cache=True)
def raise_leaves(first, last, leaves, reached, highest, levels_apart, node_min, node_max, given, sources, group_box,
                 group_radius, group_required, mask, now, n_levels, top, pos, radius, tree, bins, tick_end,
                 woken_end):
    """The limiter's raises in the leaves ``leaves[first:last]``; returns the particles woken there.

    One thread's chunk of :func:`limiter` (the other arguments are those it
    prepared), compiled on its own and called by address from its parallel
    loop (:mod:`diskjet.core.ranges`).
    """
    total = 0
    for li in range(first, last):
        leaf = leaves[li]
        # most leaves are skipped: tested here, since a call passes its many arrays at a cost (their reference
        # counts), which every leaf paid when the test was inside the call
        if reached[leaf] and highest - levels_apart > node_min[leaf]:
            total += _raise_leaf(leaf, levels_apart, node_min, node_max, given, sources, group_box, group_radius,
                                 group_required, mask, now, n_levels, top, pos, radius, tree, bins, tick_end,
                                 woken_end)
    return total


@njit(parallel=True, cache=True)
def shift_woken(idx, pos, vel, vel_before, tick_start, now, tick, lower, period):
    """Drift the woken particles ``idx`` by ``(v - v_before)(now - tick_start) tick``.

    A woken particle has drifted since its step started with the velocity of
    its first (longer) opening kick; with the kick redone for the shorter step
    this moves it to where that shorter step's drift would have taken it, so
    its step is an exact kick-drift-kick of the new length.  Periodic axes wrap.
    """
    for a in prange(idx.size):
        i = idx[a]
        dt = (now - tick_start[i]) * tick
        for k in range(3):
            x = pos[i, k] + (vel[i, k] - vel_before[a, k]) * dt
            L = period[k]
            if L > 0.0:
                x = lower[k] + (x - lower[k]) % L
            pos[i, k] = x

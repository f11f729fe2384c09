"""A Morton-ordered octree for neighbour search (and, later, gravity).

Particles are sorted along the Morton (Z-order) curve; every node of the tree
is then a contiguous range ``[start, start + count)`` of the sorted particles.
Nodes are stored in depth-first pre-order, so a walk needs no stack: from node
``i`` one goes to ``i + 1`` to open it and to ``next[i]`` to skip its subtree.
Chains of nodes with a single child are collapsed (a node always has two or
more children), which keeps the tree shallow for strongly clustered sets: the
number of nodes is below ``2 N / leaf_size + 1`` in practice and never above
``2 N``.

Each node holds the tight bounding box of its particles and the largest
kernel support radius in it, which the symmetric (``max(R_i, R_j)``) force
search needs.

Periodic boxes: ``period[k] > 0`` makes axis ``k`` periodic with that period;
all distances then use the minimum image.  Positions must already be wrapped
into the box.
"""
import numpy as np
from numba import njit, prange
from numba.core import types
from numba.extending import overload

#: bits per axis in a Morton key (3 * 21 = 63 bits)
MORTON_BITS = 21
#: largest number of particles in a leaf; neighbour searches walk the tree once
#: per leaf, so leaves of a few tens of particles amortise the walk best
LEAF_SIZE = 32


@njit(inline="always", cache=True)
def _spread_bits(v):
    # insert two zero bits between each of the 21 low bits of v
    v = v & np.uint64(0x1FFFFF)
    v = (v | (v << np.uint64(32))) & np.uint64(0x1F00000000FFFF)
    v = (v | (v << np.uint64(16))) & np.uint64(0x1F0000FF0000FF)
    v = (v | (v << np.uint64(8))) & np.uint64(0x100F00F00F00F00F)
    v = (v | (v << np.uint64(4))) & np.uint64(0x10C30C30C30C30C3)
    v = (v | (v << np.uint64(2))) & np.uint64(0x1249249249249249)
    return v


@njit(parallel=True, cache=True)
def morton_keys(pos, lower, size):
    """Morton keys (uint64) of positions inside the cube ``[lower, lower + size)``."""
    n = pos.shape[0]
    keys = np.empty(n, dtype=np.uint64)
    scale = (2.0 ** MORTON_BITS) / size
    top = 2 ** MORTON_BITS - 1
    for i in prange(n):
        key = np.uint64(0)
        for k in range(3):
            c = int((pos[i, k] - lower[k]) * scale)
            c = min(max(c, 0), top)
            key |= _spread_bits(np.uint64(c)) << np.uint64(k)
        keys[i] = key
    return keys


@njit(cache=True)
def _lower_bound(keys, lo, hi, value):
    # first index in [lo, hi) with keys[index] >= value
    while lo < hi:
        mid = (lo + hi) >> 1
        if keys[mid] < value:
            lo = mid + 1
        else:
            hi = mid
    return lo


@njit(cache=True)
def _highest_bit(x):
    b = 0
    while x > np.uint64(1):
        x >>= np.uint64(1)
        b += 1
    return b


@njit(cache=True)
def _grown(array, size):
    # a longer copy of array (its first array.size values); a loop, which compiles in a fraction of the
    # time of a slice's assignment
    out = np.empty(size, dtype=array.dtype)
    for k in range(array.size):
        out[k] = array[k]
    return out


@njit(cache=True)
def build_nodes(keys, leaf_size):
    """Node ranges of the octree over sorted Morton keys.

    Returns ``(start, count, next)``, one entry per node in depth-first
    pre-order.  The work arrays start at four times the usual node count
    (``2 N / leaf_size``) and double when a strongly clustered set needs more
    (never beyond the bound ``2 N + 1``), so a build of N particles does not
    hold 2N + 1 entries of each.
    """
    n = keys.size
    cap = min(2 * n + 1, 4 * (n // leaf_size) + 64)
    start = np.empty(cap, dtype=np.int64)
    count = np.empty(cap, dtype=np.int64)
    parent = np.empty(cap, dtype=np.int64)
    stack_s = np.empty(64 * 8 + 8, dtype=np.int64)
    stack_e = np.empty(64 * 8 + 8, dtype=np.int64)
    stack_p = np.empty(64 * 8 + 8, dtype=np.int64)
    top = 0
    stack_s[0] = 0
    stack_e[0] = n
    stack_p[0] = -1
    top = 1
    n_nodes = 0
    child_s = np.empty(8, dtype=np.int64)
    child_e = np.empty(8, dtype=np.int64)
    while top > 0:
        top -= 1
        s = stack_s[top]
        e = stack_e[top]
        node = n_nodes
        if node == cap:
            cap = min(2 * n + 1, 2 * cap)
            start, count, parent = _grown(start, cap), _grown(count, cap), _grown(parent, cap)
        n_nodes += 1
        start[node] = s
        count[node] = e - s
        parent[node] = stack_p[top]
        if e - s <= leaf_size:
            continue
        diff = keys[s] ^ keys[e - 1]
        if diff == np.uint64(0):
            continue  # identical keys: cannot be split further
        group = _highest_bit(diff) // 3
        shift = np.uint64(3 * group)
        prefix = (keys[s] >> (shift + np.uint64(3))) << (shift + np.uint64(3))
        nchild = 0
        lo = s
        for octant in range(8):
            upper = prefix + (np.uint64(octant + 1) << shift)
            hi = _lower_bound(keys, lo, e, upper) if octant < 7 else e
            if hi > lo:
                child_s[nchild] = lo
                child_e[nchild] = hi
                nchild += 1
            lo = hi
        # push in reverse so the first child is popped (and numbered) first
        for c in range(nchild - 1, -1, -1):
            stack_s[top] = child_s[c]
            stack_e[top] = child_e[c]
            stack_p[top] = node
            top += 1
    size = np.ones(n_nodes, dtype=np.int64)
    for node in range(n_nodes - 1, 0, -1):
        size[parent[node]] += size[node]
    nxt = np.empty(n_nodes, dtype=np.int64)
    for node in range(n_nodes):
        nxt[node] = node + size[node]
    return start[:n_nodes].copy(), count[:n_nodes].copy(), nxt


@njit(cache=True)
def drop_node_rows(start, count, nxt, removed):
    """Take the sorted rows ``removed`` out of every node's particle range, in place.

    The rows after each removed one move up by one (as
    :meth:`diskjet.Simulation.remove_particles` moves them).  Returns False,
    changing nothing, where a leaf would be left empty.
    """
    for node in range(start.size):
        if nxt[node] == node + 1:
            lo = np.searchsorted(removed, start[node])
            hi = np.searchsorted(removed, start[node] + count[node])
            if hi - lo == count[node]:
                return False
    for node in range(start.size):
        lo = np.searchsorted(removed, start[node])
        hi = np.searchsorted(removed, start[node] + count[node])
        start[node] -= lo
        count[node] -= hi - lo
    return True


@njit(cache=True)
def node_radii(support_radius, start, count, nxt, rmax, leaf_flags):
    """The largest support radius of every node, bottom-up, into ``rmax`` (as :func:`node_bounds` gives it).

    ``leaf_flags`` (bool, one per node) picks the leaves whose particles' radii
    changed: the others keep their ``rmax`` (block steps change a few); an
    empty array recomputes every leaf.  Every other node is recomputed from
    its children.
    """
    every_leaf = leaf_flags.size != start.size
    for node in range(start.size - 1, -1, -1):
        if nxt[node] == node + 1:  # leaf
            if not (every_leaf or leaf_flags[node]):
                continue
            s = start[node]
            r = support_radius[s]
            for j in range(s + 1, s + count[node]):
                if support_radius[j] > r:
                    r = support_radius[j]
            rmax[node] = r
        else:
            c = node + 1
            r = rmax[c]
            c = nxt[c]
            while c < nxt[node]:
                if rmax[c] > r:
                    r = rmax[c]
                c = nxt[c]
            rmax[node] = r


@njit(parallel=True, cache=True)
def node_bounds(pos, support_radius, start, count, nxt):
    """Tight bounding boxes and the largest support radius of every node (leaves in parallel, then bottom-up)."""
    n_nodes = start.size
    lower = np.empty((n_nodes, 3))
    upper = np.empty((n_nodes, 3))
    rmax = np.empty(n_nodes)
    # the leaves hold every particle: their scans are the O(N) part, and independent
    for node in prange(n_nodes):
        if nxt[node] != node + 1:
            continue
        s = start[node]
        # the running extremes in locals (registers), not in the output rows
        lx, ly, lz = pos[s, 0], pos[s, 1], pos[s, 2]
        ux, uy, uz = lx, ly, lz
        r = support_radius[s]
        for j in range(s + 1, s + count[node]):
            x, y, z = pos[j, 0], pos[j, 1], pos[j, 2]
            lx, ux = min(lx, x), max(ux, x)
            ly, uy = min(ly, y), max(uy, y)
            lz, uz = min(lz, z), max(uz, z)
            r = max(r, support_radius[j])
        lower[node, 0], lower[node, 1], lower[node, 2] = lx, ly, lz
        upper[node, 0], upper[node, 1], upper[node, 2] = ux, uy, uz
        rmax[node] = r
    for node in range(n_nodes - 1, -1, -1):
        if nxt[node] == node + 1:
            continue
        # the children's extremes in locals too: through the output rows each child costs a load and a store per
        # axis, since the compiler cannot tell that the rows do not alias
        c = node + 1
        lx, ly, lz = lower[c, 0], lower[c, 1], lower[c, 2]
        ux, uy, uz = upper[c, 0], upper[c, 1], upper[c, 2]
        r = rmax[c]
        c = nxt[c]
        end = nxt[node]
        while c < end:
            lx = lower[c, 0] if lower[c, 0] < lx else lx
            ly = lower[c, 1] if lower[c, 1] < ly else ly
            lz = lower[c, 2] if lower[c, 2] < lz else lz
            ux = upper[c, 0] if upper[c, 0] > ux else ux
            uy = upper[c, 1] if upper[c, 1] > uy else uy
            uz = upper[c, 2] if upper[c, 2] > uz else uz
            r = rmax[c] if rmax[c] > r else r
            c = nxt[c]
        lower[node, 0], lower[node, 1], lower[node, 2] = lx, ly, lz
        upper[node, 0], upper[node, 1], upper[node, 2] = ux, uy, uz
        rmax[node] = r
    return lower, upper, rmax


def axis_period(period, k):
    """The period of axis ``k`` [code length]; 0.0 (not periodic) where ``period`` is None.

    :attr:`Tree.arrays` carries ``period`` None for a box with no periodic
    axis, so that the compiled walks of such a box are specialised without
    the periodic images (a function of the walks compiles for the type of
    ``period``).
    """
    return 0.0 if period is None else period[k]


@overload(axis_period, inline="always")
def _axis_period_compiled(period, k):
    if isinstance(period, types.NoneType):
        return lambda period, k: 0.0
    return lambda period, k: period[k]


@njit(inline="always", cache=True)
def box_distance2(x, y, z, lower, upper, node, period):
    """Squared distance from a point to a node's box (minimum image on periodic axes)."""
    d2 = 0.0
    for k in range(3):
        c = x if k == 0 else (y if k == 1 else z)
        lo = lower[node, k]
        hi = upper[node, k]
        d = 0.0
        if c < lo:
            d = lo - c
        elif c > hi:
            d = c - hi
        L = axis_period(period, k)
        if L > 0.0 and d > 0.0:
            # the image of the point on the other side of the box may be closer
            if c < lo:
                d = min(d, max(c + L - hi, 0.0))
            else:
                d = min(d, max(lo - (c - L), 0.0))
        d2 += d * d
    return d2


@njit(inline="always", cache=True)
def min_image(dx, L):
    """Minimum-image separation along an axis with period L (L <= 0: not periodic)."""
    if L > 0.0:
        if dx > 0.5 * L:
            dx -= L
        elif dx < -0.5 * L:
            dx += L
    return dx


@njit(inline="always", cache=True)
def _walk_point(i, radius_i, symmetric, pos, support_radius, start, count, nxt, lower, upper, rmax, period,
                out_idx, out_r2):
    # indices j (and squared distances) with |r_ij| < radius_i, or < max(radius_i, support_radius[j]) if
    # symmetric (support_radius and rmax are read only then); returns the number found
    x = pos[i, 0]
    y = pos[i, 1]
    z = pos[i, 2]
    cap = out_idx.size
    found = 0
    n_nodes = start.size
    node = 0
    while node < n_nodes:
        reach = max(radius_i, rmax[node]) if symmetric else radius_i
        if box_distance2(x, y, z, lower, upper, node, period) < reach * reach:
            if nxt[node] == node + 1:
                for j in range(start[node], start[node] + count[node]):
                    dx = min_image(pos[j, 0] - x, axis_period(period, 0))
                    dy = min_image(pos[j, 1] - y, axis_period(period, 1))
                    dz = min_image(pos[j, 2] - z, axis_period(period, 2))
                    r2 = dx * dx + dy * dy + dz * dz
                    rj = max(radius_i, support_radius[j]) if symmetric else radius_i
                    if r2 < rj * rj:
                        if found < cap:
                            out_idx[found] = j
                            out_r2[found] = r2
                        found += 1
                node = nxt[node]
            else:
                node += 1
        else:
            node = nxt[node]
    return found


@njit(cache=True)
def gather(i, radius, pos, start, count, nxt, lower, upper, period, out_idx, out_r2):
    """Indices j (and squared distances) with ``|r_ij| < radius``, particle i included.

    Writes at most ``out_idx.size`` entries and returns the total number found, so
    a caller whose buffer was too small can grow it and call again.
    """
    # out_r2 stands in for the radii the symmetric search alone reads
    return _walk_point(i, radius, False, pos, out_r2, start, count, nxt, lower, upper, out_r2, period,
                       out_idx, out_r2)


@njit(cache=True)
def gather_symmetric(i, radius_i, pos, support_radius, start, count, nxt, lower, upper, rmax, period,
                     out_idx, out_r2):
    """Indices j with ``|r_ij| < max(R_i, R_j)``, where R is each particle's support radius."""
    return _walk_point(i, radius_i, True, pos, support_radius, start, count, nxt, lower, upper, rmax, period,
                       out_idx, out_r2)


@njit(inline="always", cache=True)
def box_node_distance2(lx, ly, lz, ux, uy, uz, lower, upper, node, period):
    """Squared distance between the box ``(lx, ly, lz) - (ux, uy, uz)`` and a node's box [code length^2].

    Minimum image on periodic axes.
    """
    d2 = 0.0
    for k in range(3):
        lo = lx if k == 0 else (ly if k == 1 else lz)
        hi = ux if k == 0 else (uy if k == 1 else uz)
        gap = max(lower[node, k] - hi, lo - upper[node, k], 0.0)
        L = axis_period(period, k)
        if L > 0.0 and gap > 0.0:
            gap = min(gap, max(lower[node, k] - L - hi, lo - (upper[node, k] - L), 0.0),
                      max(lower[node, k] + L - hi, lo - (upper[node, k] + L), 0.0))
        d2 += gap * gap
    return d2


@njit(inline="always", cache=True)
def box_box_distance2(lower, upper, a, b, period):
    """Squared distance between the boxes of nodes a and b (minimum image on periodic axes)."""
    return box_node_distance2(lower[a, 0], lower[a, 1], lower[a, 2], upper[a, 0], upper[a, 1], upper[a, 2], lower,
                              upper, b, period)


@njit(inline="always", cache=True)
def node_centre(lower, upper, node):
    """Centre ``(x, y, z)`` of a node's box (code length)."""
    return (0.5 * (lower[node, 0] + upper[node, 0]), 0.5 * (lower[node, 1] + upper[node, 1]),
            0.5 * (lower[node, 2] + upper[node, 2]))


@njit(cache=True)
def gather_leaf(leaf, reach, symmetric, pos, radius, start, count, nxt, lower, upper, rmax, period,
                out_idx, out_dx, box):
    """Candidate neighbours of the particles of one leaf that lie in ``box``, found in one walk.

    A particle j is a candidate when it lies within ``reach`` of ``box``
    (within ``max(reach, radius[j])`` if ``symmetric``, ``radius`` being each
    particle's support radius); ``box`` (2, 3) holds the lower and upper
    corners of a box inside the leaf's (:func:`active_box`: the leaf's own box,
    or that of the particles a block step updates) [code length].  For each
    candidate the minimum-image offset ``x_j - centre`` from the leaf's centre
    is stored in ``out_dx[:, k]`` (axis first, so the per-particle scans run
    over contiguous memory), so a particle i of the leaf gets ``r_ij =
    (x_i - centre) - out_dx[:, k]``.  Candidates come in the order of the walk,
    so those of a smaller box are the same ones in the same order less the
    others.  Writes at most ``out_idx.size`` candidates and returns how many
    there are.
    """
    cap = out_idx.size
    cx, cy, cz = node_centre(lower, upper, leaf)
    hx = 0.5 * (upper[leaf, 0] - lower[leaf, 0])
    hy = 0.5 * (upper[leaf, 1] - lower[leaf, 1])
    hz = 0.5 * (upper[leaf, 2] - lower[leaf, 2])
    if period is not None:  # (a branch that an open box, period None, compiles without)
        if _thin_axes(hx, hy, hz, max(reach, rmax[0]) if symmetric else reach, period):
            return _gather_leaf_images(leaf, reach, symmetric, pos, radius, start, count, nxt, lower, upper, rmax,
                                       period, out_idx, out_dx)
    # the box's centre relative to the leaf's (zero for the leaf's own box) and its half sides
    sx = 0.5 * (box[0, 0] + box[1, 0]) - cx
    sy = 0.5 * (box[0, 1] + box[1, 1]) - cy
    sz = 0.5 * (box[0, 2] + box[1, 2]) - cz
    bx = 0.5 * (box[1, 0] - box[0, 0])
    by = 0.5 * (box[1, 1] - box[0, 1])
    bz = 0.5 * (box[1, 2] - box[0, 2])
    found = 0
    n_nodes = start.size
    node = 0
    while node < n_nodes:
        r = max(reach, rmax[node]) if symmetric else reach
        if box_node_distance2(box[0, 0], box[0, 1], box[0, 2], box[1, 0], box[1, 1], box[1, 2], lower, upper, node,
                              period) < r * r:
            if nxt[node] == node + 1:
                for j in range(start[node], start[node] + count[node]):
                    dx = min_image(pos[j, 0] - cx, axis_period(period, 0))
                    dy = min_image(pos[j, 1] - cy, axis_period(period, 1))
                    dz = min_image(pos[j, 2] - cz, axis_period(period, 2))
                    # distance from j to the box
                    gx = max(abs(dx - sx) - bx, 0.0)
                    gy = max(abs(dy - sy) - by, 0.0)
                    gz = max(abs(dz - sz) - bz, 0.0)
                    rj = max(reach, radius[j]) if symmetric else reach
                    if gx * gx + gy * gy + gz * gz < rj * rj:
                        if found < cap:
                            out_idx[found] = j
                            out_dx[0, found] = dx
                            out_dx[1, found] = dy
                            out_dx[2, found] = dz
                        found += 1
                node = nxt[node]
            else:
                node += 1
        else:
            node = nxt[node]
    return found


@njit(inline="always", cache=True)
def active_box(leaf, active, pos, radius, start, count, lower, upper, rmax, box):
    """The box of a leaf's particles that a pass updates into ``box`` (2, 3); their largest support radius.

    ``active`` (N,) bool picks them (block steps); empty: every particle of
    the leaf, whose box and ``rmax`` the tree holds.  A leaf none of whose
    particles is picked gets the leaf's box.  [code length]
    """
    if active.size == 0:
        for k in range(3):
            box[0, k] = lower[leaf, k]
            box[1, k] = upper[leaf, k]
        return rmax[leaf]
    for k in range(3):
        box[0, k] = np.inf
        box[1, k] = -np.inf
    largest = 0.0
    picked = 0
    for i in range(start[leaf], start[leaf] + count[leaf]):
        if active[i]:
            picked += 1
            largest = max(largest, radius[i])
            for k in range(3):
                box[0, k] = min(box[0, k], pos[i, k])
                box[1, k] = max(box[1, k], pos[i, k])
    if picked == 0 or picked == count[leaf]:
        for k in range(3):
            box[0, k] = lower[leaf, k]
            box[1, k] = upper[leaf, k]
        return rmax[leaf]
    return min(largest, rmax[leaf])


@njit(inline="always", cache=True)
def _thin_axes(hx, hy, hz, reach, period):
    # whether a periodic axis is so short that two images of one candidate can lie within reach of the leaf
    # (half the period below the reach plus half the leaf): bit k set for axis k
    thin = 0
    half = (hx, hy, hz)
    for k in range(3):
        if period[k] > 0.0 and reach + half[k] >= 0.5 * period[k]:
            thin |= 1 << k
    return thin


@njit(cache=True)
def _gather_leaf_images(leaf, reach, symmetric, pos, radius, start, count, nxt, lower, upper, rmax, period,
                        out_idx, out_dx):
    # gather_leaf for a leaf across which a periodic axis is short: the minimum image of a candidate as seen
    # from the leaf's centre need not be the one a particle at the leaf's edge sees, so each candidate is
    # listed once per image within reach of the leaf's box (both images of a thin axis when the candidate lies
    # near half a period from the centre).  A particle's pairs then take the image within its own reach: with
    # every support radius below half the period there is only one.
    cap = out_idx.size
    centre = node_centre(lower, upper, leaf)
    half = (0.5 * (upper[leaf, 0] - lower[leaf, 0]), 0.5 * (upper[leaf, 1] - lower[leaf, 1]),
            0.5 * (upper[leaf, 2] - lower[leaf, 2]))
    thin = _thin_axes(half[0], half[1], half[2], max(reach, rmax[0]) if symmetric else reach, period)
    base = np.empty(3)
    other = np.empty(3)
    offset = np.empty(3)
    found = 0
    n_nodes = start.size
    node = 0
    while node < n_nodes:
        r = max(reach, rmax[node]) if symmetric else reach
        if box_box_distance2(lower, upper, leaf, node, period) < r * r:
            if nxt[node] == node + 1:
                for j in range(start[node], start[node] + count[node]):
                    rj = max(reach, radius[j]) if symmetric else reach
                    alternatives = 0
                    for k in range(3):
                        base[k] = min_image(pos[j, k] - centre[k], period[k])
                        other[k] = base[k]
                        if thin & (1 << k) and abs(base[k]) > 0.5 * period[k] - half[k]:
                            other[k] = base[k] - period[k] if base[k] > 0.0 else base[k] + period[k]
                            alternatives |= 1 << k
                    for combination in range(8):
                        if combination & ~alternatives:
                            continue
                        g2 = 0.0
                        for k in range(3):
                            offset[k] = other[k] if combination & (1 << k) else base[k]
                            g = max(abs(offset[k]) - half[k], 0.0)
                            g2 += g * g
                        if g2 < rj * rj:
                            if found < cap:
                                out_idx[found] = j
                                out_dx[0, found] = offset[0]
                                out_dx[1, found] = offset[1]
                                out_dx[2, found] = offset[2]
                            found += 1
                node = nxt[node]
            else:
                node += 1
        else:
            node = nxt[node]
    return found


@njit(inline="always", cache=True)
def candidate_buffers(cap):
    """Empty ``(cand_idx, cand_dx)`` for ``cap`` candidates of :func:`gather_leaf` (int64 (cap,), float64 (3, cap))."""
    return np.empty(cap, dtype=np.int64), np.empty((3, cap))


@njit(inline="always", cache=True)
def gather_leaf_grown(leaf, reach, symmetric, pos, radius, start, count, nxt, lower, upper, rmax, period,
                      cand_idx, cand_dx, box):
    """:func:`gather_leaf` into buffers that hold every candidate: ``(n_cand, cand_idx, cand_dx)``.

    The buffers given are returned when they were large enough; otherwise
    new ones for twice the candidates found (so that the next leaves of a
    chunk rarely need more), and the caller grows its own per-candidate
    arrays to ``cand_idx.size`` as well.
    """
    n_cand = gather_leaf(leaf, reach, symmetric, pos, radius, start, count, nxt, lower, upper, rmax, period,
                         cand_idx, cand_dx, box)
    if n_cand > cand_idx.size:
        cand_idx, cand_dx = candidate_buffers(2 * n_cand)
        n_cand = gather_leaf(leaf, reach, symmetric, pos, radius, start, count, nxt, lower, upper, rmax, period,
                             cand_idx, cand_dx, box)
    return n_cand, cand_idx, cand_dx


_NO_FLAGS = np.zeros(0, dtype=np.bool_)  # "every leaf" for node_radii


class Tree:
    """Octree over particles that are already in Morton order.

    Build it with :func:`sort_order` (the permutation that puts a particle set
    in Morton order) and then ``Tree(sorted_positions, support_radius, ...)``.
    Attributes are plain arrays (code units): ``start``, ``count``, ``next``,
    ``lower``, ``upper`` (node boxes), ``rmax`` (largest support radius) and
    ``period`` (3,).
    """

    def __init__(self, pos, support_radius, period, leaf_size=LEAF_SIZE, keys=None):
        self.period = np.asarray(period, dtype=np.float64)
        #: what the compiled walks get: ``period``, or None where no axis is periodic (see :func:`axis_period`)
        self.walk_period = self.period if np.any(self.period > 0.0) else None
        if keys is None:
            keys = morton_keys(pos, *bounding_cube(pos))
        self.start, self.count, self.next = build_nodes(keys, leaf_size)
        self.lower, self.upper, self.rmax = node_bounds(pos, support_radius, self.start, self.count, self.next)
        self.n_nodes = self.start.size
        #: leaf node ids, in Morton order
        self.leaves = np.nonzero(self.next == np.arange(1, self.n_nodes + 1))[0].astype(np.int64)

    def refit(self, pos, support_radius):
        """Recompute node boxes after particles moved, keeping the topology (code units)."""
        self.lower, self.upper, self.rmax = node_bounds(pos, support_radius, self.start, self.count, self.next)

    def drop_rows(self, removed):
        """Take the particles of the sorted rows ``removed`` (int64) out, keeping the topology and the boxes.

        For a state whose rows after each removed one moved up by one: the
        boxes and largest radii still bound the particles left, as they did
        before.  Returns False, changing nothing, where a leaf would be left
        empty (build a new tree then).
        """
        return drop_node_rows(self.start, self.count, self.next, removed)

    def update_radii(self, support_radius, leaf_flags=None):
        """Recompute the nodes' largest support radii in place after ``h`` changed and no particle moved.

        ``leaf_flags``: node flags of the only leaves whose particles' radii changed (None: any of them).
        """
        node_radii(support_radius, self.start, self.count, self.next, self.rmax,
                   _NO_FLAGS if leaf_flags is None else leaf_flags)

    @property
    def arrays(self):
        """The tree as the one argument a compiled pass takes.

        Returns
        -------
        tuple
            ``(start, count, next, lower, upper, rmax, period)``: node particle
            ranges (int64), next-sibling links (int64), node boxes [length]
            (n_nodes, 3), largest support radius [length] and periods
            [length] (3,), or None where no axis is periodic (the passes
            then compile without the periodic images; :func:`axis_period`
            reads either).  The tuple holds the current array objects (made at
            each call, so it follows :meth:`refit`, which assigns new boxes,
            and :meth:`update_radii`, which writes ``rmax`` in place).
        """
        return self.start, self.count, self.next, self.lower, self.upper, self.rmax, self.walk_period


@njit(cache=True)
def _extremes(pos):
    # per-axis minimum and maximum in one pass (numpy's axis-0 reductions of an (N, 3) array take ~50x longer)
    lower = pos[0].copy()
    upper = pos[0].copy()
    for i in range(1, pos.shape[0]):
        for k in range(3):
            lower[k] = min(lower[k], pos[i, k])
            upper[k] = max(upper[k], pos[i, k])
    return lower, upper


def bounding_cube(pos):
    """Lower corner and edge of a cube that contains all positions (code units)."""
    if pos.shape[0] == 0:
        raise ValueError("bounding_cube needs at least one position")
    lower, upper = _extremes(pos)
    size = float((upper - lower).max())
    size = size * (1.0 + 1e-9) + 1e-300
    return lower, size


def sort_order(pos):
    """Permutation that puts particles in Morton order, and the sorted keys."""
    keys = morton_keys(pos, *bounding_cube(pos))
    # 'stable' is a merge sort that is fast on the nearly sorted keys of a
    # particle set that was sorted at the previous step
    order = np.argsort(keys, kind="stable")
    return order, keys[order]


def morton_order(pos):
    """Like :func:`sort_order`, with None for the permutation where the particles are in Morton order already.

    A stable sort of keys that are already in order is the identity, so the
    caller can skip permuting its arrays.
    """
    keys = morton_keys(pos, *bounding_cube(pos))
    if keys.size < 2 or bool(np.all(keys[1:] >= keys[:-1])):
        return None, keys
    order = np.argsort(keys, kind="stable")
    return order, keys[order]

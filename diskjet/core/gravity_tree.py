"""Barnes-Hut self-gravity in code units: node moments and the tree walk, per group of particles.

Every function takes plain float64 arrays in code units and the code value of
``G`` (1 unless the UnitSystem was given a time unit); the softened pair laws
are those of :mod:`diskjet.core.softening`.

The Barnes-Hut walk (Barnes & Hut 1986) runs on the Morton octree of
:mod:`diskjet.core.tree`.  :func:`node_moments` adds node mass, centre of mass,
the traceless quadrupole ``Q_ab = sum m (3 d_a d_b - d^2 delta_ab)`` about it and
the node size (largest edge of its tight box).  Particles are walked in groups
(a node of at most ``group_size`` particles): a node is accepted for the whole
group when

- its size ``l`` and the distance ``d`` from its centre of mass to the group's box satisfy ``l < theta d``,
- its box does not touch the group's box (the group is never inside an accepted node), and
- its box is farther from the group's box than ``max(R_group, R_node)``, the largest
  softening reach on both sides (so every softened pair is summed exactly).

An accepted node contributes ``a = G [-M d/r^3 + Q d/r^5 - 5/2 (d.Q.d) d/r^7]``
and ``phi = -G [M/r + 1/2 (d.Q.d)/r^5]``; Plummer softening replaces ``r^2`` by
``r^2 + eps^2`` there.  Opened leaves are summed directly.  Measuring the
opening distance from the group's box rather than from each particle is
conservative (more accurate than the per-particle criterion at the same
theta) and lets one walk serve up to ``group_size`` particles.

Precision: the far field (accepted nodes) is summed in single precision,
about the group's centre in units of the root node's size and mass.  Its
error is that of the multipole expansion (1e-4 at theta = 0.5), far above
single-precision round-off (1e-7), and the vector units then process twice
as many interactions.  With kernel softening the particles of opened leaves
that lie beyond every kernel support of the group (about half of them in a
disk) are summed the same way, as point masses; those that may lie inside a
support are summed in double precision, Newtonian without branches and then
corrected by (softened - Newtonian) for the pairs inside a support.  Plummer
and Newtonian modes (gravity-only runs) sum opened leaves in double precision.
"""
import math

import numpy as np
from numba import njit, prange

from .softening import PLUMMER, add_pair, grad_h_pair, kernel_support, pair_softening, self_potential

#: particles per group of the tree walk (one walk serves them all)
GROUP_SIZE = 128
#: initial capacity of the interaction lists of a group (they grow as needed)
_LIST_CAPACITY = 2048
#: groups per parallel chunk (one set of interaction-list buffers per chunk)
_GROUP_CHUNK = 8
#: floating-point licences of the tree walk's inner loops: reassociation lets the
#: sums vectorise; no assumption that values are finite (masked lanes may not be)
_FAST = {"reassoc", "contract", "arcp", "afn", "nsz"}


# ----------------------------------------------------------------- tree moments
#: no quadrupole yet (xx, yy, zz, xy, xz, yz)
_NO_QUADRUPOLE = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@njit(inline="always", cache=True)
def _add_mass(moment, m, x, y, z):
    # (mass, m x, m y, m z) of a set of points with one more
    return moment[0] + m, moment[1] + m * x, moment[2] + m * y, moment[3] + m * z


@njit(inline="always", cache=True)
def _centre_of_mass(moment):
    m_tot = moment[0]
    return m_tot, moment[1] / m_tot, moment[2] / m_tot, moment[3] / m_tot


@njit(inline="always", cache=True)
def _point_quadrupole(m, dx, dy, dz):
    # m (3 d_a d_b - d^2 delta_ab) of a point mass m at offset d from the centre of mass
    d2 = dx * dx + dy * dy + dz * dz
    return (m * (3.0 * dx * dx - d2), m * (3.0 * dy * dy - d2), m * (3.0 * dz * dz - d2),
            m * 3.0 * dx * dy, m * 3.0 * dx * dz, m * 3.0 * dy * dz)


@njit(inline="always", cache=True)
def _sum6(a, b):
    # two quadrupoles (6-tuples) added component by component
    return a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3], a[4] + b[4], a[5] + b[5]


@njit(inline="always", cache=True)
def _store_moments(node, m_tot, cx, cy, cz, quad, node_mass, node_com, node_quad):
    node_mass[node] = m_tot
    node_com[node, 0] = cx
    node_com[node, 1] = cy
    node_com[node, 2] = cz
    for k in range(6):
        node_quad[node, k] = quad[k]


@njit(parallel=True, cache=True)
def node_moments(pos, mass, start, count, nxt, lower, upper, leaves):
    """Mass, centre of mass, traceless quadrupole and size of every node, bottom-up.

    Returns ``(node_mass (n,), node_com (n, 3), node_quad (n, 6), node_size (n,))``;
    the quadrupole ``Q_ab = sum m (3 d_a d_b - d^2 delta_ab)`` about the centre
    of mass is stored as ``(xx, yy, zz, xy, xz, yz)``; the size is the largest
    edge of the node's tight box.  Code units.
    """
    n_nodes = start.size
    node_mass = np.empty(n_nodes)
    node_com = np.empty((n_nodes, 3))
    node_quad = np.empty((n_nodes, 6))
    node_size = np.empty(n_nodes)
    # running sums in tuples (registers), not small arrays: in a parallel function np.zeros becomes a
    # parallel loop of its own, launched once per node.  Leaves from their particles, in parallel:
    for li in prange(leaves.size):
        node = leaves[li]
        s = start[node]
        e = s + count[node]
        moment = (0.0, 0.0, 0.0, 0.0)
        for j in range(s, e):
            moment = _add_mass(moment, mass[j], pos[j, 0], pos[j, 1], pos[j, 2])
        m_tot, cx, cy, cz = _centre_of_mass(moment)
        quad = _NO_QUADRUPOLE
        for j in range(s, e):
            quad = _sum6(quad, _point_quadrupole(mass[j], pos[j, 0] - cx, pos[j, 1] - cy, pos[j, 2] - cz))
        _store_moments(node, m_tot, cx, cy, cz, quad, node_mass, node_com, node_quad)
    # internal nodes from their children (children have larger ids: descending order)
    for node in range(n_nodes - 1, -1, -1):
        node_size[node] = max(upper[node, 0] - lower[node, 0],
                              max(upper[node, 1] - lower[node, 1], upper[node, 2] - lower[node, 2]))
        if nxt[node] == node + 1:
            continue
        moment = (0.0, 0.0, 0.0, 0.0)
        c = node + 1
        while c < nxt[node]:
            moment = _add_mass(moment, node_mass[c], node_com[c, 0], node_com[c, 1], node_com[c, 2])
            c = nxt[c]
        m_tot, cx, cy, cz = _centre_of_mass(moment)
        quad = _NO_QUADRUPOLE
        c = node + 1
        while c < nxt[node]:
            # a child: its own quadrupole about its centre of mass, shifted to the node's
            own = (node_quad[c, 0], node_quad[c, 1], node_quad[c, 2], node_quad[c, 3], node_quad[c, 4],
                   node_quad[c, 5])
            shift = _point_quadrupole(node_mass[c], node_com[c, 0] - cx, node_com[c, 1] - cy, node_com[c, 2] - cz)
            quad = _sum6(quad, _sum6(own, shift))
            c = nxt[c]
        _store_moments(node, m_tot, cx, cy, cz, quad, node_mass, node_com, node_quad)
    return node_mass, node_com, node_quad, node_size


@njit(parallel=True, cache=True)
def pack_nodes(lower, upper, node_mass, node_com, node_quad, node_size, theta, quadrupole):
    """Node records for :func:`tree_gravity`.

    Returns ``node_box (n, 7)``: lower and upper corners and ``(size/theta)^2``,
    the squared distance beyond which the node is accepted; and
    ``node_data (n, 10)``: centre of mass, mass and quadrupole (zeros if
    ``quadrupole`` is False).  Code units.
    """
    n_nodes = node_mass.size
    node_box = np.empty((n_nodes, 7))
    node_data = np.empty((n_nodes, 10))
    for node in prange(n_nodes):
        for k in range(3):
            node_box[node, k] = lower[node, k]
            node_box[node, 3 + k] = upper[node, k]
            node_data[node, k] = node_com[node, k]
        node_box[node, 6] = (node_size[node] / theta) ** 2 if theta > 0.0 else np.inf
        node_data[node, 3] = node_mass[node]
        for k in range(6):
            node_data[node, 4 + k] = node_quad[node, k] if quadrupole else 0.0
    return node_box, node_data


@njit(cache=True)
def walk_groups(count, nxt, group_size):
    """Nodes the tree walk treats as groups.

    The first node along each branch with at most ``group_size`` particles
    (or a leaf); together they cover every particle once.
    """
    n_nodes = count.size
    out = np.empty(n_nodes, dtype=np.int64)
    found = 0
    node = 0
    while node < n_nodes:
        if count[node] <= group_size or nxt[node] == node + 1:
            out[found] = node
            found += 1
            node = nxt[node]
        else:
            node += 1
    return out[:found].copy()


@njit(fastmath=_FAST, error_model="numpy", cache=True)
def _walk_group(grp, reach_g, particles, mode, tree, node_box, node_data, far_scale, nd, pd):
    """Interaction lists of one group: accepted nodes into ``nd``, particles of opened leaves into ``pd``.

    ``particles`` is ``(pos, mass, soft, zeta_omega)`` of :func:`tree_gravity`,
    ``tree`` is :attr:`diskjet.core.tree.Tree.arrays` and ``far_scale`` is
    ``(scale_length, scale_mass)``, the units of the single-precision lists.
    ``nd`` (float32) holds centres of mass relative to the group's centre in
    units of ``scale_length``, masses in units of ``scale_mass`` and
    quadrupoles in ``scale_mass scale_length^2``: single precision is ample
    for the far field (its error is that of the multipole expansion, 1e-4)
    and doubles the width of the vector arithmetic.

    Returns ``(n_nodes_listed, n_particles_listed)``, or ``(-1, -1)`` when a
    list would overflow (the caller grows the buffers and walks again).  The
    lists are never reallocated inside the walk: a reassigned array in the
    loop would cost reference counting at every visited node.
    """
    pos, mass, soft, zeta_omega = particles
    start, count, nxt, lower, upper, rmax, period = tree
    scale_length, scale_mass = far_scale
    n_nodes = start.size
    correct = zeta_omega.size == pos.shape[0]
    node_cap = nd.shape[1]
    part_cap = pd.shape[1]
    glx = node_box[grp, 0]
    gly = node_box[grp, 1]
    glz = node_box[grp, 2]
    gux = node_box[grp, 3]
    guy = node_box[grp, 4]
    guz = node_box[grp, 5]
    gcx = 0.5 * (glx + gux)
    gcy = 0.5 * (gly + guy)
    gcz = 0.5 * (glz + guz)
    inv_l = 1.0 / scale_length
    inv_m = 1.0 / scale_mass
    inv_ml2 = inv_m * inv_l * inv_l
    n_list = 0
    p_list = 0
    node = 0
    while node < n_nodes:
        # accept: boxes apart by more than the softening reach, and size < theta * (distance of the
        # centre of mass from the group's box); node_box[:, 6] holds (size / theta)^2
        gap_x = max(node_box[node, 0] - gux, glx - node_box[node, 3], 0.0)
        gap_y = max(node_box[node, 1] - guy, gly - node_box[node, 4], 0.0)
        gap_z = max(node_box[node, 2] - guz, glz - node_box[node, 5], 0.0)
        reach = max(reach_g, rmax[node])
        separated = gap_x * gap_x + gap_y * gap_y + gap_z * gap_z > reach * reach
        cx = node_data[node, 0]
        cy = node_data[node, 1]
        cz = node_data[node, 2]
        dx = max(glx - cx, cx - gux, 0.0)
        dy = max(gly - cy, cy - guy, 0.0)
        dz = max(glz - cz, cz - guz, 0.0)
        accept = separated and (dx * dx + dy * dy + dz * dz > node_box[node, 6])
        if n_list == node_cap:
            return -1, -1
        # far field in single precision, scaled to O(1) numbers about the group's centre
        nd[0, n_list] = np.float32((cx - gcx) * inv_l)
        nd[1, n_list] = np.float32((cy - gcy) * inv_l)
        nd[2, n_list] = np.float32((cz - gcz) * inv_l)
        nd[3, n_list] = np.float32(node_data[node, 3] * inv_m)
        for k in range(4, 10):
            q = node_data[node, k] * inv_ml2
            # below 1e-30 (in units of the root's M L^2) the term is nil, and in single precision it
            # would be subnormal, which the vector units process a hundred times slower
            nd[k, n_list] = np.float32(q) if abs(q) > 1e-30 else np.float32(0.0)
        n_list += 1 if accept else 0
        if (not accept) and (nxt[node] == node + 1 or node == grp):
            s = start[node]
            c = count[node]
            if p_list + c > part_cap:
                return -1, -1
            for j in range(s, s + c):
                pd[0, p_list] = pos[j, 0]
                pd[1, p_list] = pos[j, 1]
                pd[2, p_list] = pos[j, 2]
                pd[3, p_list] = mass[j]
                pd[4, p_list] = soft[j] if mode >= 0 else 0.0
                pd[5, p_list] = zeta_omega[j] if correct else 0.0
                p_list += 1
            node = nxt[node]
        else:
            node = nxt[node] if accept else node + 1
    return n_list, p_list


@njit(fastmath=_FAST, error_model="numpy", cache=True)
def _far_field(nd, n_list, xs, ys, zs, eps2):
    # monopole + quadrupole of the accepted nodes at one point, single precision (scaled units)
    fx = np.float32(0.0)
    fy = np.float32(0.0)
    fz = np.float32(0.0)
    fphi = np.float32(0.0)
    for k in range(n_list):
        dx = xs - nd[0, k]
        dy = ys - nd[1, k]
        dz = zs - nd[2, k]
        r2 = dx * dx + dy * dy + dz * dz + eps2
        inv_r = np.float32(1.0) / np.sqrt(r2)
        inv_r2 = inv_r * inv_r
        inv_r3 = inv_r * inv_r2
        inv_r5 = inv_r3 * inv_r2
        qx = nd[4, k] * dx + nd[7, k] * dy + nd[8, k] * dz
        qy = nd[7, k] * dx + nd[5, k] * dy + nd[9, k] * dz
        qz = nd[8, k] * dx + nd[9, k] * dy + nd[6, k] * dz
        dqd = dx * qx + dy * qy + dz * qz
        radial = -nd[3, k] * inv_r3 - np.float32(2.5) * dqd * inv_r5 * inv_r2
        fx += radial * dx + qx * inv_r5
        fy += radial * dy + qy * inv_r5
        fz += radial * dz + qz * inv_r5
        fphi -= nd[3, k] * inv_r + np.float32(0.5) * dqd * inv_r5
    return fx, fy, fz, fphi


@njit(fastmath=_FAST, error_model="numpy", cache=True)
def _far_particles(pf, n_far, xs, ys, zs):
    # point masses beyond every kernel support of the group, single precision (scaled units; r > 0)
    fx = np.float32(0.0)
    fy = np.float32(0.0)
    fz = np.float32(0.0)
    fphi = np.float32(0.0)
    for k in range(n_far):
        dx = xs - pf[0, k]
        dy = ys - pf[1, k]
        dz = zs - pf[2, k]
        inv_r = np.float32(1.0) / np.sqrt(dx * dx + dy * dy + dz * dz)
        m_inv_r = pf[3, k] * inv_r
        mg = m_inv_r * inv_r * inv_r
        fx -= mg * dx
        fy -= mg * dy
        fz -= mg * dz
        fphi -= m_inv_r
    return fx, fy, fz, fphi


@njit(inline="always", fastmath=_FAST, error_model="numpy", cache=True)
def _point_masses(xi, yi, zi, pts, n, eps2):
    # -sum m r/(r^2 + eps2)^(3/2) and -sum m/(r^2 + eps2)^(1/2) over the first n rows of pts (x y z m
    # in rows 0-3), double precision, without branches; a point at r = 0 (i itself) is masked out
    ax = 0.0
    ay = 0.0
    az = 0.0
    phi = 0.0
    for k in range(n):
        dx = xi - pts[0, k]
        dy = yi - pts[1, k]
        dz = zi - pts[2, k]
        r2 = dx * dx + dy * dy + dz * dz
        present = r2 > 0.0
        inv = 1.0 / math.sqrt(r2 + eps2 if present else 1.0)
        m = pts[3, k] if present else 0.0
        mg = m * inv * inv * inv
        ax -= mg * dx
        ay -= mg * dy
        az -= mg * dz
        phi -= m * inv
    return ax, ay, az, phi


@njit(fastmath=_FAST, error_model="numpy", cache=True)
def _group_forces(grp, n_list, p_list, particles, law, reach_g, tree, node_box, far_scale, lists, out,
                  pairs_elsewhere, pot_pairs):
    # forces on the particles of one group from its interaction lists; particles, tree and far_scale as in
    # _walk_group, law = (mode, eps, G), lists = (nd, pd, pn, pf, sel, near_r2) (tree_gravity's buffers),
    # out = (acc, pot)
    pos, mass, soft, zeta_omega = particles
    mode, eps, G = law
    start, count, nxt, lower, upper, rmax, period = tree
    scale_length, scale_mass = far_scale
    nd, pd, pn, pf, sel, near_r2 = lists
    acc, pot = out
    correct = zeta_omega.size == pos.shape[0]
    eps2 = eps * eps if mode == PLUMMER else 0.0
    support = kernel_support(mode)
    gcx = 0.5 * (node_box[grp, 0] + node_box[grp, 3])
    gcy = 0.5 * (node_box[grp, 1] + node_box[grp, 4])
    gcz = 0.5 * (node_box[grp, 2] + node_box[grp, 5])
    inv_l = 1.0 / scale_length
    inv_m = 1.0 / scale_mass
    # kernel modes: the particles of the list that may fall inside the kernel support of a group
    # member, copied contiguously (x y z, m, h, zeta/omega, 1/h) so that each member scans them
    # without gathers; the others are point masses for every member, summed like the far field
    n_near = 0
    n_far = 0
    if mode >= 0:
        for k in range(p_list):
            reach = max(reach_g, support * pd[4, k])
            dx = max(node_box[grp, 0] - pd[0, k], pd[0, k] - node_box[grp, 3], 0.0)
            dy = max(node_box[grp, 1] - pd[1, k], pd[1, k] - node_box[grp, 4], 0.0)
            dz = max(node_box[grp, 2] - pd[2, k], pd[2, k] - node_box[grp, 5], 0.0)
            if dx * dx + dy * dy + dz * dz < reach * reach:
                for row in range(6):
                    pn[row, n_near] = pd[row, k]
                pn[6, n_near] = 1.0 / pd[4, k]
                n_near += 1
            else:
                pf[0, n_far] = np.float32((pd[0, k] - gcx) * inv_l)
                pf[1, n_far] = np.float32((pd[1, k] - gcy) * inv_l)
                pf[2, n_far] = np.float32((pd[2, k] - gcz) * inv_l)
                pf[3, n_far] = np.float32(pd[3, k] * inv_m)
                n_far += 1
    eps2_s = np.float32(eps2 * inv_l * inv_l)
    far_acc = G * scale_mass * inv_l * inv_l
    far_pot = G * scale_mass * inv_l
    s_g = start[grp]
    for i in range(s_g, s_g + count[grp]):
        xi = pos[i, 0]
        yi = pos[i, 1]
        zi = pos[i, 2]
        xs = np.float32((xi - gcx) * inv_l)
        ys = np.float32((yi - gcy) * inv_l)
        zs = np.float32((zi - gcz) * inv_l)
        fx, fy, fz, fphi = _far_field(nd, n_list, xs, ys, zs, eps2_s)
        ax = 0.0
        ay = 0.0
        az = 0.0
        phi = 0.0
        if mode < 0:
            # gravity-only modes: every opened leaf, Newtonian or Plummer
            ax, ay, az, phi = _point_masses(xi, yi, zi, pd, p_list, eps2)
        h_i = soft[i] if mode >= 0 else 0.0
        if mode >= 0:
            gx, gy, gz, gphi = _far_particles(pf, n_far, xs, ys, zs)
            fx += gx
            fy += gy
            fz += gz
            fphi += gphi
        if mode >= 0 and pairs_elsewhere:
            # every near particle Newtonian (double precision): the hydro force pass has added what
            # softening changes of the pairs inside a support, and their grad-h term
            ax, ay, az, phi = _point_masses(xi, yi, zi, pn, n_near, 0.0)
        elif mode >= 0:
            # the near ones: which pairs lie inside a kernel support (double precision, in a loop that
            # vectorises), ...
            zo_i = zeta_omega[i] if correct else 0.0
            for k in range(n_near):
                dx = xi - pn[0, k]
                dy = yi - pn[1, k]
                dz = zi - pn[2, k]
                r2 = dx * dx + dy * dy + dz * dz
                reach = support * max(h_i, pn[4, k])
                near_r2[k] = r2 if r2 < reach * reach else -1.0  # r2 = 0: the particle itself, inside
            # ... the others as point masses (double precision: close pairs, where single-precision round-off
            # would cost momentum conservation), masked without branches, ...
            for k in range(n_near):
                outside = near_r2[k] < 0.0
                dx = xi - pn[0, k]
                dy = yi - pn[1, k]
                dz = zi - pn[2, k]
                r2 = dx * dx + dy * dy + dz * dz
                inv = 1.0 / math.sqrt(r2 if outside else 1.0)
                m = pn[3, k] if outside else 0.0
                mg = m * inv * inv * inv
                ax -= mg * dx
                ay -= mg * dy
                az -= mg * dz
                phi -= m * inv
            # ... and the softened pairs, selected (without branches) and summed in double precision
            n_sel = 0
            for k in range(n_near):
                sel[n_sel] = k
                n_sel += 1 if near_r2[k] > 0.0 else 0
            inv_hi = 1.0 / h_i
            sums = (ax, ay, az, phi)
            for t in range(n_sel):
                k = sel[t]
                dx = xi - pn[0, k]
                dy = yi - pn[1, k]
                dz = zi - pn[2, k]
                inv = 1.0 / math.sqrt(near_r2[k])
                r = near_r2[k] * inv
                g, p = pair_softening(mode, r, inv, inv_hi, pn[6, k])
                if correct:
                    g += grad_h_pair(mode, r, h_i, pn[4, k], zo_i, pn[5, k])
                sums = add_pair(sums, pn[3, k], g, p, dx, dy, dz)
            ax, ay, az, phi = sums
        if correct:
            phi += mass[i] * self_potential(mode, h_i)
        acc[i, 0] += G * ax + far_acc * fx
        acc[i, 1] += G * ay + far_acc * fy
        acc[i, 2] += G * az + far_acc * fz
        pot[i] = G * phi + far_pot * fphi + (pot_pairs[i] if pairs_elsewhere else 0.0)


@njit(parallel=True, cache=True)
def tree_gravity(groups, pos, mass, soft, mode, eps, G, zeta_omega, min_reach, tree, node_box, node_data, acc, pot,
                 pot_pairs):
    """Barnes-Hut self-gravity of all particles (monopole + quadrupole), walked per group.

    Parameters
    ----------
    groups : int64 array
        Group nodes (:func:`walk_groups`), covering every particle once.
    pos, mass, soft : arrays
        Positions [length], masses [mass], smoothing lengths [length] (kernel modes).
    mode : int
        Kernel id, ``PLUMMER`` or ``NEWTON``.
    eps : float
        Plummer length [length].
    G : float
        Gravitational constant (code units).
    zeta_omega : array
        ``zeta/Omega`` per particle (grad-h term); size 0 turns it off.
    min_reach : float
        Softened interactions reach at least this far [length] (the tree's ``rmax``
        may come from another set of radii).
    tree : tuple
        :attr:`diskjet.core.tree.Tree.arrays` (its ``start``, ``count``, ``next`` and ``rmax`` are read).
    node_box, node_data : from :func:`pack_nodes` (the opening angle and moments)
    acc : (N, 3) array
        ``a`` is *added* [length/time^2].
    pot : (N,) array
        Overwritten with the specific potential [length^2/time^2].
    pot_pairs : array
        Size N (kernel modes): the hydro force pass has already added what
        softening changes of every pair inside a kernel support (force and
        grad-h term, :func:`diskjet.core.softening.pair_softening_minus_newton`) and left that part
        of the potential here [length^2/time^2]; the walk then sums every
        pair as Newtonian and adds ``pot_pairs`` to ``pot``.  Size 0: the
        walk evaluates the softened pairs itself.

    Returns
    -------
    interactions : int
        Number of particle-node plus particle-particle interactions evaluated.
    """
    start, count, nxt, lower, upper, rmax, period = tree
    particles = (pos, mass, soft, zeta_omega)
    law = (mode, eps, G)
    out = (acc, pot)
    total = 0
    # units of the single-precision far field: the root's size and mass
    scale_length = max(node_box[0, 3] - node_box[0, 0], node_box[0, 4] - node_box[0, 1],
                       node_box[0, 5] - node_box[0, 2])
    if scale_length <= 0.0:
        scale_length = 1.0
    scale_mass = node_data[0, 3]
    far_scale = (scale_length, scale_mass)
    pairs_elsewhere = mode >= 0 and pot_pairs.size == pos.shape[0]
    n_chunks = (groups.size + _GROUP_CHUNK - 1) // _GROUP_CHUNK
    for chunk in prange(n_chunks):
        # one set of list buffers per chunk of groups (allocating per group costs page faults)
        nd = np.empty((10, _LIST_CAPACITY), dtype=np.float32)   # com x y z, mass, quadrupole xx yy zz xy xz yz
        pd = np.empty((6, _LIST_CAPACITY))    # x y z, mass, h, zeta/omega
        pn = np.empty((7, _LIST_CAPACITY))    # the near ones of pd, and their 1/h
        sel = np.empty(_LIST_CAPACITY, dtype=np.int64)
        near_r2 = np.empty(_LIST_CAPACITY)
        pf = np.empty((4, _LIST_CAPACITY), dtype=np.float32)  # far ones of pd: x y z, mass (scaled)
        for gi in range(chunk * _GROUP_CHUNK, min((chunk + 1) * _GROUP_CHUNK, groups.size)):
            grp = groups[gi]
            reach_g = max(rmax[grp], min_reach)
            n_list, p_list = _walk_group(grp, reach_g, particles, mode, tree, node_box, node_data, far_scale, nd, pd)
            while n_list < 0:
                nd = np.empty((10, 2 * nd.shape[1]), dtype=np.float32)
                pd = np.empty((6, 2 * pd.shape[1]))
                pn = np.empty((7, pd.shape[1]))
                sel = np.empty(pd.shape[1], dtype=np.int64)
                near_r2 = np.empty(pd.shape[1])
                pf = np.empty((4, pd.shape[1]), dtype=np.float32)
                n_list, p_list = _walk_group(grp, reach_g, particles, mode, tree, node_box, node_data, far_scale,
                                             nd, pd)
            _group_forces(grp, n_list, p_list, particles, law, reach_g, tree, node_box, far_scale,
                          (nd, pd, pn, pf, sel, near_r2), out, pairs_elsewhere, pot_pairs)
            total += count[grp] * (n_list + p_list)
    return total


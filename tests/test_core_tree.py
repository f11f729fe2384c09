"""Tree neighbour search against brute force (exact equality of neighbour sets)."""
import numpy as np
import pytest

from diskjet.core import tree


def brute_force(pos, i, radius, period):
    d = pos - pos[i]
    for k in range(3):
        if period[k] > 0:
            d[:, k] -= period[k] * np.round(d[:, k] / period[k])
    r2 = (d ** 2).sum(axis=1)
    return set(np.nonzero(r2 < radius ** 2)[0])


def brute_force_symmetric(pos, i, radii, period):
    d = pos - pos[i]
    for k in range(3):
        if period[k] > 0:
            d[:, k] -= period[k] * np.round(d[:, k] / period[k])
    r2 = (d ** 2).sum(axis=1)
    reach = np.maximum(radii[i], radii)
    return set(np.nonzero(r2 < reach ** 2)[0])


def clustered_disk(n, rng):
    """Disk-like set: Sigma ~ 1/R from R = 0.01 to 1, thin, so density spans > 1000:1."""
    radius = 0.01 * (100.0 ** rng.random(n))
    phi = rng.random(n) * 2 * np.pi
    z = 0.05 * radius * rng.standard_normal(n)
    return np.column_stack([radius * np.cos(phi), radius * np.sin(phi), z])


def sorted_tree(pos, radii, period, leaf_size=16):
    order, keys = tree.sort_order(pos)
    pos = np.ascontiguousarray(pos[order])
    radii = np.ascontiguousarray(radii[order])
    return pos, radii, tree.Tree(pos, radii, period, leaf_size=leaf_size, keys=keys)


@pytest.mark.parametrize("kind", ["uniform", "clustered"])
@pytest.mark.parametrize("leaf_size", [1, 16])
def test_gather_equals_brute_force(kind, leaf_size):
    rng = np.random.default_rng(42)
    n = 3000
    pos = rng.random((n, 3)) if kind == "uniform" else clustered_disk(n, rng)
    period = np.zeros(3)
    if kind == "uniform":
        radii = 0.05 + 0.1 * rng.random(n)
    else:
        # adaptive radii that follow the local spacing, as smoothing lengths do
        r = np.hypot(pos[:, 0], pos[:, 1])
        radii = 0.2 * r * (1 + rng.random(n))
    pos, radii, t = sorted_tree(pos, radii, period, leaf_size)
    idx = np.empty(n, dtype=np.int64)
    r2 = np.empty(n)
    for i in rng.choice(n, 300, replace=False):
        nf = tree.gather(i, radii[i], pos, t.start, t.count, t.next, t.lower, t.upper, t.period, idx, r2)
        assert set(idx[:nf]) == brute_force(pos, i, radii[i], period)
        nf = tree.gather_symmetric(i, radii[i], pos, radii, t.start, t.count, t.next, t.lower, t.upper,
                                   t.rmax, t.period, idx, r2)
        assert set(idx[:nf]) == brute_force_symmetric(pos, i, radii, period)


def test_clustered_set_has_large_density_contrast():
    rng = np.random.default_rng(1)
    pos = clustered_disk(20000, rng)
    r = np.hypot(pos[:, 0], pos[:, 1])
    # number density ~ Sigma / H ~ R^-1 / R  -> R^-2 over a factor 100 in R
    inner = (r < 0.02).sum() / (np.pi * (0.02 ** 2 - 0.01 ** 2) * 0.05 * 0.015)
    outer = (r > 0.5).sum() / (np.pi * (1 - 0.25) * 0.05 * 0.75)
    assert inner / outer > 1000


def test_periodic_minimum_image():
    rng = np.random.default_rng(3)
    n = 2000
    period = np.array([1.0, 0.5, 0.0])
    pos = rng.random((n, 3)) * np.array([1.0, 0.5, 2.0])
    radii = 0.03 + 0.1 * rng.random(n)
    pos, radii, t = sorted_tree(pos, radii, period)
    idx = np.empty(n, dtype=np.int64)
    r2 = np.empty(n)
    for i in range(0, n, 7):
        nf = tree.gather(i, radii[i], pos, t.start, t.count, t.next, t.lower, t.upper, t.period, idx, r2)
        assert set(idx[:nf]) == brute_force(pos, i, radii[i], period)
        nf = tree.gather_symmetric(i, radii[i], pos, radii, t.start, t.count, t.next, t.lower, t.upper,
                                   t.rmax, t.period, idx, r2)
        assert set(idx[:nf]) == brute_force_symmetric(pos, i, radii, period)


@pytest.mark.parametrize("symmetric", [False, True])
def test_leaf_gather_in_a_thin_periodic_box(symmetric):
    """Leaves as wide as a short periodic axis: each particle still finds every neighbour, at its minimum image.

    The box is 0.25 across y and z against support radii up to 0.12, so a leaf's
    half-extent plus the reach exceeds half the period and the gather lists a
    candidate once per image (``tree.gather_leaf``); a particle's pairs are the
    candidates within its reach, and each neighbour must be there exactly once,
    at the distance of the minimum image (exact sets, distances to round-off).
    """
    rng = np.random.default_rng(11)
    n = 3000
    period = np.array([2.0, 0.25, 0.25])
    pos = rng.random((n, 3)) * period
    radii = 0.06 + 0.06 * rng.random(n)
    pos, radii, t = sorted_tree(pos, radii, period, leaf_size=32)
    leaves = np.nonzero(t.next == np.arange(1, t.n_nodes + 1))[0]
    half_extent = 0.5 * (t.upper[leaves] - t.lower[leaves]).max(axis=0)
    assert radii.max() + half_extent[1] >= 0.5 * period[1]  # the old condition on a leaf fails here
    idx = np.empty(4 * n, dtype=np.int64)
    dx = np.empty((3, 4 * n))
    for leaf in leaves[::5]:
        reach = t.rmax[leaf]
        box = np.array([t.lower[leaf], t.upper[leaf]])
        found = tree.gather_leaf(leaf, reach, symmetric, pos, radii, t.start, t.count, t.next, t.lower, t.upper,
                                 t.rmax, t.period, idx, dx, box)
        centre = 0.5 * (t.lower[leaf] + t.upper[leaf])
        for i in range(t.start[leaf], t.start[leaf] + t.count[leaf]):
            offsets = (pos[i] - centre)[:, None] - dx[:, :found]
            r2 = (offsets ** 2).sum(axis=0)
            limit = np.maximum(radii[i], radii[idx[:found]]) if symmetric else np.full(found, reach)
            inside = r2 < limit ** 2
            expected = brute_force_symmetric(pos, i, radii, period) if symmetric else brute_force(pos, i, reach,
                                                                                                  period)
            assert sorted(idx[:found][inside]) == sorted(expected)
            d = pos[idx[:found][inside]] - pos[i]
            d -= period * np.round(d / period)
            assert np.allclose(r2[inside], (d ** 2).sum(axis=1), rtol=1e-12, atol=1e-15)


def test_buffer_overflow_reports_true_count():
    rng = np.random.default_rng(5)
    pos = rng.random((500, 3))
    radii = np.full(500, 10.0)
    pos, radii, t = sorted_tree(pos, radii, np.zeros(3))
    idx = np.empty(10, dtype=np.int64)
    r2 = np.empty(10)
    assert tree.gather(0, 10.0, pos, t.start, t.count, t.next, t.lower, t.upper, t.period, idx, r2) == 500


def test_tree_structure_covers_every_particle_once():
    rng = np.random.default_rng(7)
    pos = clustered_disk(5000, rng)
    pos, radii, t = sorted_tree(pos, np.full(5000, 0.01), np.zeros(3))
    leaves = [n for n in range(t.n_nodes) if t.next[n] == n + 1]
    covered = np.concatenate([np.arange(t.start[n], t.start[n] + t.count[n]) for n in leaves])
    assert np.array_equal(np.sort(covered), np.arange(5000))
    assert t.n_nodes <= 2 * 5000
    # every particle lies inside its leaf's box
    for n in leaves[::10]:
        p = pos[t.start[n]:t.start[n] + t.count[n]]
        assert np.all(p >= t.lower[n]) and np.all(p <= t.upper[n])


def test_identical_keys_do_not_loop_forever():
    pos = np.zeros((40, 3))
    pos[:, 0] = np.arange(40) * 1e-12  # closer than the key resolution
    pos[-1] = 1.0
    _, _, t = sorted_tree(pos, np.full(40, 0.1), np.zeros(3))
    assert t.count[0] == 40


def test_radii_of_flagged_leaves_equal_a_full_update():
    # block steps change the support radii of a few leaves' particles and update only those leaves' rmax
    rng = np.random.default_rng(8)
    pos = rng.random((5000, 3))
    order, keys = tree.sort_order(pos)
    pos = pos[order]
    radius = rng.uniform(0.01, 0.05, size=5000)
    t = tree.Tree(pos, radius, np.zeros(3), keys=keys)
    flags = np.zeros(t.next.size, dtype=np.bool_)
    chosen = rng.choice(t.leaves, size=12, replace=False)
    flags[chosen] = True
    for leaf in chosen:  # larger and smaller radii, so that the maximum of some ancestors moves both ways
        rows = slice(t.start[leaf], t.start[leaf] + t.count[leaf])
        radius[rows] *= rng.choice([0.5, 3.0])
    partial = t.rmax.copy()
    tree.node_radii(radius, t.start, t.count, t.next, partial, flags)
    full = t.rmax.copy()
    tree.node_radii(radius, t.start, t.count, t.next, full, np.zeros(0, dtype=np.bool_))
    assert np.array_equal(partial, full) and not np.array_equal(full, t.rmax)


def test_open_box_walks_get_no_period():
    """A tree with no periodic axis hands its passes ``period`` None (walks specialised without images)."""
    rng = np.random.default_rng(3)
    pos = rng.random((200, 3))
    _, _, open_tree = sorted_tree(pos, np.full(200, 0.1), np.zeros(3))
    _, _, box_tree = sorted_tree(pos, np.full(200, 0.1), np.array([1.0, 0.0, 0.0]))
    assert open_tree.walk_period is None and open_tree.arrays[6] is None
    assert np.array_equal(open_tree.period, np.zeros(3))  # what the rest of the code reads stays an array
    assert box_tree.arrays[6] is box_tree.period
    assert tree.axis_period(None, 1) == 0.0 and tree.axis_period(np.array([1.0, 2.0, 3.0]), 1) == 2.0


@pytest.mark.parametrize("symmetric", [False, True])
def test_open_box_gather_equals_the_zero_period_one(symmetric):
    """``period`` None and ``period`` zeros are the same open box: the same candidates, to the bit."""
    rng = np.random.default_rng(8)
    n = 3000
    pos, radii, t = sorted_tree(clustered_disk(n, rng), 0.02 + 0.05 * rng.random(n), np.zeros(3), leaf_size=32)
    idx = [np.empty(n, dtype=np.int64), np.empty(n, dtype=np.int64)]
    dx = [np.empty((3, n)), np.empty((3, n))]
    for leaf in t.leaves[::7]:
        box = np.array([t.lower[leaf], t.upper[leaf]])
        found = [tree.gather_leaf(leaf, t.rmax[leaf], symmetric, pos, radii, t.start, t.count, t.next, t.lower,
                                  t.upper, t.rmax, period, idx[k], dx[k], box)
                 for k, period in enumerate((None, np.zeros(3)))]
        assert found[0] == found[1] > 0
        assert np.array_equal(idx[0][:found[0]], idx[1][:found[1]])
        assert np.array_equal(dx[0][:, :found[0]], dx[1][:, :found[1]])
    r2 = [np.empty(n), np.empty(n)]
    for i in rng.choice(n, 100, replace=False):  # the per-particle walk of the density pass's fallback
        counts = [tree.gather(i, radii[i], pos, t.start, t.count, t.next, t.lower, t.upper, period, idx[k], r2[k])
                  for k, period in enumerate((None, np.zeros(3)))]
        assert counts[0] == counts[1]
        assert np.array_equal(idx[0][:counts[0]], idx[1][:counts[1]])
        assert np.array_equal(r2[0][:counts[0]], r2[1][:counts[1]])


def test_open_box_gather_compiles_without_the_images(tmp_path):
    """The periodic images' walk (``_gather_leaf_images``) is not compiled for an open box: a fresh process with
    an empty cache compiles ``gather_leaf`` for ``period`` None and leaves it uncompiled."""
    import os
    import subprocess
    import sys

    script = (
        "import numpy as np\n"
        "from diskjet.core import tree\n"
        "pos = np.random.default_rng(1).random((100, 3))\n"
        "order, keys = tree.sort_order(pos)\n"
        "pos = np.ascontiguousarray(pos[order])\n"
        "radii = np.full(100, 0.2)\n"
        "t = tree.Tree(pos, radii, np.zeros(3), keys=keys)\n"
        "leaf = t.leaves[0]\n"
        "box = np.array([t.lower[leaf], t.upper[leaf]])\n"
        "found = tree.gather_leaf(leaf, 0.2, False, pos, radii, *t.arrays, np.empty(100, dtype=np.int64),\n"
        "                         np.empty((3, 100)), box)\n"
        "assert found > 0\n"
        "print(len(tree._gather_leaf_images.signatures))\n")
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    done = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "0"

"""Self-gravity kernels: direct summation against a numpy oracle, the tree against direct summation.

The tree's force errors are measured against exact direct summation for a
uniform sphere, a Plummer sphere and a thin disk.  Measured on this machine
(N = 1e4, quadrupoles, all particles; relative error |a_tree - a_direct| / |a_direct|):

    distribution     theta   median     99th pct   momentum drift |sum m a| / sum m |a|
    uniform sphere   0.3     4.4e-05    3.7e-04    1.8e-06
                     0.5     3.0e-04    1.7e-03    7.8e-06
                     0.7     9.3e-04    8.5e-03    3.2e-05
    Plummer sphere   0.3     2.8e-05    2.0e-04    5.0e-06
                     0.5     1.3e-04    1.4e-03    2.6e-05
                     0.7     5.9e-04    3.9e-03    1.7e-05
    thin disk        0.3     4.1e-05    2.5e-04    2.7e-06
                     0.5     2.5e-04    1.7e-03    1.3e-05
                     0.7     1.0e-03    6.7e-03    5.8e-05

At N = 1e5 (3000 random particles; the slow test), theta = 0.3 / 0.5 / 0.7:

    uniform sphere   median 3.5e-05 / 2.4e-04 / 8.3e-04   99th pct 4.1e-04 / 1.4e-03 / 9.1e-03
    Plummer sphere   median 2.4e-05 / 1.4e-04 / 6.2e-04   99th pct 1.2e-04 / 6.3e-04 / 2.5e-03
    thin disk        median 4.8e-05 / 3.3e-04 / 1.4e-03   99th pct 2.1e-04 / 1.5e-03 / 6.0e-03

with momentum drifts 5e-7 to 1.2e-4.  The default run checks the Plummer sphere
at N = 1e5, theta = 0.5 (2000 particles: median 1.3e-4, 99th percentile 5.9e-4).
(the exact values are printed by the tests with ``pytest -s``).
"""
import math

import numpy as np
import pytest

from diskjet.core import gravity_direct, softening
from diskjet.core import gravity_tree as g
from diskjet.core.kernels import CUBIC
from diskjet.core.tree import Tree, sort_order
from diskjet.scenes.plummer import plummer_sphere


# ----------------------------------------------------------------- particle sets
def uniform_sphere(n, rng):
    r = rng.random(n) ** (1.0 / 3.0)
    d = rng.normal(size=(n, 3))
    return r[:, None] * d / np.linalg.norm(d, axis=1)[:, None]


def plummer(n, rng):
    return plummer_sphere(n, rng, truncation=20.0)[0]


def thin_disk(n, rng):
    """Mestel-like disk, Sigma ~ 1/R from R = 0.05 to 1, aspect ratio 0.02."""
    radius = 0.05 + 0.95 * rng.random(n)
    phi = 2.0 * math.pi * rng.random(n)
    z = 0.02 * radius * rng.normal(size=n)
    return np.column_stack([radius * np.cos(phi), radius * np.sin(phi), z])


DISTRIBUTIONS = {"uniform sphere": uniform_sphere, "Plummer sphere": plummer, "thin disk": thin_disk}


def sorted_set(pos):
    order, keys = sort_order(pos)
    return np.ascontiguousarray(pos[order]), keys


def tree_forces(pos, mass, keys, theta, quadrupole=True, mode=softening.NEWTON, eps=0.0, soft=None, leaf_size=16):
    n = pos.shape[0]
    soft = np.zeros(n) if soft is None else soft
    radius = softening.kernel_support(mode) * soft if mode >= 0 else np.zeros(n)
    tree = Tree(pos, radius, np.zeros(3), leaf_size=leaf_size, keys=keys)
    moments = g.node_moments(pos, mass, tree.start, tree.count, tree.next, tree.lower, tree.upper, tree.leaves)
    node_box, node_data = g.pack_nodes(tree.lower, tree.upper, *moments, theta, quadrupole)
    groups = g.walk_groups(tree.count, tree.next, g.GROUP_SIZE)
    acc = np.zeros((n, 3))
    pot = np.zeros(n)
    interactions = g.tree_gravity(groups, pos, mass, soft, mode, eps, 1.0, np.zeros(0), 0.0, tree.arrays,
                                  node_box, node_data, acc, pot, np.zeros(0))
    return acc, pot, interactions


def direct_forces(pos, mass, targets=None, mode=softening.NEWTON, eps=0.0, soft=None):
    n = pos.shape[0]
    targets = np.arange(n, dtype=np.int64) if targets is None else targets
    soft = np.zeros(n) if soft is None else soft
    acc = np.zeros((n, 3))
    pot = np.zeros(n)
    gravity_direct.direct_gravity(targets, pos, mass, soft, mode, eps, 1.0, np.zeros(0), acc, pot)
    return acc, pot


def relative_errors(a, ref):
    return np.linalg.norm(a - ref, axis=1) / np.linalg.norm(ref, axis=1)


# ----------------------------------------------------------- direct summation
def numpy_oracle(pos, mass, eps=0.0, h=None):
    """O(N^2) numpy sums: Newtonian/Plummer, or cubic-spline softening written from Price & Monaghan (2007)."""
    d = pos[:, None, :] - pos[None, :, :]
    with np.errstate(invalid="ignore", divide="ignore"):
        return _oracle(d, mass, eps, h)


def _oracle(d, mass, eps, h):
    r = np.sqrt((d ** 2).sum(axis=2))
    np.fill_diagonal(r, np.inf)
    if h is None:
        s = np.sqrt(r ** 2 + eps ** 2)
        gfac = 1.0 / s ** 3
        phi = -1.0 / s
    else:
        def cubic(rr, hh):
            q = rr / hh
            gq = np.where(q < 1, 4 / 3 - 6 / 5 * q ** 2 + q ** 3 / 2,
                          np.where(q < 2, 8 / 3 - 3 * q + 6 / 5 * q ** 2 - q ** 3 / 6 - 1 / (15 * q ** 3),
                                   1 / np.maximum(q, 1e-300) ** 3)) / hh ** 3
            pq = np.where(q < 1, 2 / 3 * q ** 2 - 3 / 10 * q ** 4 + q ** 5 / 10 - 7 / 5,
                          np.where(q < 2, 4 / 3 * q ** 2 - q ** 3 + 3 / 10 * q ** 4 - q ** 5 / 30 - 8 / 5
                                   + 1 / (15 * q), -1 / q)) / hh
            return gq, pq
        gi, pi_ = cubic(r, h[:, None])
        gj, pj = cubic(r, h[None, :])
        gfac = 0.5 * (gi + gj)
        phi = 0.5 * (pi_ + pj)
        gfac[~np.isfinite(r)] = 0.0
        phi[~np.isfinite(r)] = 0.0
    gfac[~np.isfinite(r)] = 0.0
    phi[~np.isfinite(r)] = 0.0
    acc = -(mass[None, :, None] * gfac[:, :, None] * d).sum(axis=1)
    pot = (mass[None, :] * phi).sum(axis=1)
    return acc, pot


@pytest.mark.parametrize("case", ["newton", "plummer", "cubic"])
def test_direct_summation_matches_numpy_oracle(case):
    # the oracle is written independently (formulas of the paper); agreement to round-off
    rng = np.random.default_rng(3)
    n = 300
    pos = rng.normal(size=(n, 3))
    mass = rng.random(n) + 0.5
    eps = 0.05 if case == "plummer" else 0.0
    h = (0.2 + 0.3 * rng.random(n)) if case == "cubic" else None
    mode = {"newton": softening.NEWTON, "plummer": softening.PLUMMER, "cubic": CUBIC}[case]
    acc, pot = direct_forces(pos, mass, mode=mode, eps=eps, soft=h)
    acc_ref, pot_ref = numpy_oracle(pos, mass, eps=eps, h=h)
    assert np.allclose(acc, acc_ref, rtol=1e-12, atol=1e-12 * np.abs(acc_ref).max())
    assert np.allclose(pot, pot_ref, rtol=1e-12, atol=1e-12 * np.abs(pot_ref).max())
    # equal and opposite pair forces: total momentum change at round-off
    assert np.abs((mass[:, None] * acc).sum(axis=0)).max() < 1e-12 * (mass[:, None] * np.abs(acc)).sum()


def test_tree_with_theta_zero_is_direct_summation():
    # theta = 0 accepts no node: the walk then sums every pair (kernel-softened, variable h); the pairs inside a
    # kernel support in double precision, the point masses beyond it in single precision like the far field,
    # so agreement to single-precision round-off (6e-8 per term; 1e-7 in the median once 3000 terms with
    # cancelling directions are summed)
    rng = np.random.default_rng(4)
    pos, keys = sorted_set(plummer(3000, rng))
    n = pos.shape[0]
    mass = np.full(n, 1.0 / n)
    h = 0.02 * (1.0 + rng.random(n))
    acc, pot, _ = tree_forces(pos, mass, keys, 0.0, mode=CUBIC, soft=h)
    acc_ref, pot_ref = direct_forces(pos, mass, mode=CUBIC, soft=h)
    error = np.linalg.norm(acc - acc_ref, axis=1) / np.linalg.norm(acc_ref, axis=1)
    assert np.median(error) < 5e-7 and error.max() < 1e-5, (np.median(error), error.max())
    assert np.abs(pot - pot_ref).max() < 1e-6 * np.abs(pot_ref).max()
    # and the softened pairs in double precision: with a support covering the whole set every pair is softened
    wide = np.full(n, 20.0)
    acc, pot, _ = tree_forces(pos, mass, keys, 0.0, mode=CUBIC, soft=wide)
    acc_ref, pot_ref = direct_forces(pos, mass, mode=CUBIC, soft=wide)
    assert np.abs(acc - acc_ref).max() < 1e-12 * np.abs(acc_ref).max()
    assert np.abs(pot - pot_ref).max() < 1e-12 * np.abs(pot_ref).max()


# ------------------------------------------------------------ tree accuracy
def _error_table(n, thetas, rng, targets=None):
    rows = []
    for name, make in DISTRIBUTIONS.items():
        pos, keys = sorted_set(make(n, rng))
        mass = np.full(pos.shape[0], 1.0 / pos.shape[0])
        sel = np.arange(pos.shape[0]) if targets is None else np.sort(
            rng.choice(pos.shape[0], targets, replace=False)).astype(np.int64)
        ref, _ = direct_forces(pos, mass, targets=sel)
        for theta in thetas:
            acc, _, inter = tree_forces(pos, mass, keys, theta)
            err = relative_errors(acc[sel], ref[sel])
            drift = np.linalg.norm((mass[:, None] * acc).sum(axis=0)) / (mass * np.linalg.norm(acc, axis=1)).sum()
            rows.append((name, theta, float(np.median(err)), float(np.percentile(err, 99)), drift,
                         inter / pos.shape[0]))
    print(f"\nN = {n}: distribution, theta, median, 99th percentile, momentum drift, interactions/particle")
    for row in rows:
        print(f"  {row[0]:15s} {row[1]:.1f}  {row[2]:.2e}  {row[3]:.2e}  {row[4]:.1e}  {row[5]:.0f}")
    return rows


def _check_error_table(rows):
    for name in DISTRIBUTIONS:
        mine = [r for r in rows if r[0] == name]
        medians = [r[2] for r in mine]
        p99 = {r[1]: r[3] for r in mine}
        # the error grows with theta (a broken acceptance test would not show this order)
        assert medians == sorted(medians), (name, medians)
        # the target: 99th percentile below 1% at theta = 0.5 (measured 0.14-0.17%)
        assert p99[0.5] < 0.01, (name, p99)
        # momentum drift from the tree's asymmetry stays a small fraction of the force scale
        assert max(r[4] for r in mine) < 1e-3, (name, [r[4] for r in mine])


def test_tree_force_errors_n1e4():
    rows = _error_table(10_000, (0.3, 0.5, 0.7), np.random.default_rng(5))
    _check_error_table(rows)


def test_tree_force_errors_plummer_n1e5_theta_half():
    # N = 1e5, theta = 0.5, errors measured on 2000 random particles against exact sums
    rng = np.random.default_rng(6)
    pos, keys = sorted_set(plummer(100_000, rng))
    n = pos.shape[0]
    mass = np.full(n, 1.0 / n)
    sel = np.sort(rng.choice(n, 2000, replace=False)).astype(np.int64)
    ref, _ = direct_forces(pos, mass, targets=sel)
    acc, _, _ = tree_forces(pos, mass, keys, 0.5)
    err = relative_errors(acc[sel], ref[sel])
    print(f"\nPlummer N=1e5 theta=0.5: median {np.median(err):.2e}, 99th percentile {np.percentile(err, 99):.2e}")
    assert np.percentile(err, 99) < 0.01


@pytest.mark.slow
def test_tree_force_errors_n1e5_all():
    rows = _error_table(100_000, (0.3, 0.5, 0.7), np.random.default_rng(7), targets=3000)
    _check_error_table(rows)


def test_quadrupole_improves_the_tree():
    # monopole-only nodes at the same theta are clearly less accurate: the quadrupole terms are right
    rng = np.random.default_rng(8)
    pos, keys = sorted_set(plummer(10_000, rng))
    mass = np.full(pos.shape[0], 1.0 / pos.shape[0])
    ref, _ = direct_forces(pos, mass)
    with_q, _, _ = tree_forces(pos, mass, keys, 0.7, quadrupole=True)
    without_q, _, _ = tree_forces(pos, mass, keys, 0.7, quadrupole=False)
    p99_q = np.percentile(relative_errors(with_q, ref), 99)
    p99_m = np.percentile(relative_errors(without_q, ref), 99)
    assert p99_q < 0.5 * p99_m, (p99_q, p99_m)


def test_tree_potential_and_plummer_softening():
    # the potential of the walk and Plummer-softened multipoles follow the direct sums
    rng = np.random.default_rng(9)
    pos, keys = sorted_set(plummer(10_000, rng))
    mass = np.full(pos.shape[0], 1.0 / pos.shape[0])
    ref, pot_ref = direct_forces(pos, mass, mode=softening.PLUMMER, eps=0.01)
    acc, pot, _ = tree_forces(pos, mass, keys, 0.5, mode=softening.PLUMMER, eps=0.01)
    assert np.percentile(relative_errors(acc, ref), 99) < 0.01
    assert np.percentile(np.abs(pot - pot_ref) / np.abs(pot_ref), 99) < 1e-3
    # potential energy of the virialised Plummer sphere: W = -3 pi/32 G M^2/a (softening lowers it slightly)
    energy = gravity_direct.potential_energy(mass, pot_ref)
    assert abs(energy / (-3.0 * math.pi / 32.0) - 1.0) < 0.03


def test_node_moments_match_numpy():
    rng = np.random.default_rng(10)
    pos, keys = sorted_set(uniform_sphere(2000, rng))
    mass = rng.random(pos.shape[0]) + 0.1
    tree = Tree(pos, np.zeros(pos.shape[0]), np.zeros(3), leaf_size=16, keys=keys)
    m, com, quad, size = g.node_moments(pos, mass, tree.start, tree.count, tree.next, tree.lower, tree.upper,
                                        tree.leaves)
    for node in (0, 1, tree.n_nodes // 2, tree.n_nodes - 1):
        sl = slice(tree.start[node], tree.start[node] + tree.count[node])
        mm = mass[sl]
        c = (mm[:, None] * pos[sl]).sum(axis=0) / mm.sum()
        d = pos[sl] - c
        q = 3 * np.einsum("i,ij,ik->jk", mm, d, d) - np.eye(3) * (mm * (d ** 2).sum(axis=1)).sum()
        assert m[node] == pytest.approx(mm.sum(), rel=1e-13)
        assert np.allclose(com[node], c, rtol=1e-12, atol=1e-14)
        assert np.allclose(quad[node], [q[0, 0], q[1, 1], q[2, 2], q[0, 1], q[0, 2], q[1, 2]], rtol=1e-9,
                           atol=1e-12 * np.abs(q).max())
        assert size[node] == pytest.approx((tree.upper[node] - tree.lower[node]).max())


def test_momentum_drift_of_a_tree_run():
    # the tree's forces are not pairwise symmetric: the total momentum drifts (direct summation: round-off)
    import numba

    threads = numba.get_num_threads()
    numba.set_num_threads(1)  # 3000 bodies: a second thread costs more to wake per pass than it saves
    try:
        drifts = _momentum_drifts()
    finally:
        numba.set_num_threads(threads)
    print(f"\nmomentum drift |P - P0| / sum m|v| over 100 steps, N = 3000: tree {drifts['tree']:.1e}, "
          f"direct {drifts['direct']:.1e}")
    # direct summation: pairwise forces, momentum to round-off; the tree: measured 1.1e-4
    assert drifts["direct"] < 1e-13
    assert drifts["tree"] < 1e-3


def _momentum_drifts():
    from diskjet.scenes import load_scene

    drifts = {}
    for method in ("tree", "direct"):
        sim = load_scene("plummer", overrides=["n_particles=3000", f'method="{method}"', "theta=0.5"]).build()
        s = sim.state
        scale = float(np.sum(s["mass"] * np.linalg.norm(s["velocity"], axis=1)))
        p0 = (s["mass"][:, None] * s["velocity"]).sum(axis=0)
        sim.evolve(0.5 * sim.units.unit("time"), dt=0.005 * sim.units.unit("time"))  # half a crossing time
        s = sim.state
        drifts[method] = float(np.linalg.norm((s["mass"][:, None] * s["velocity"]).sum(axis=0) - p0) / scale)
    return drifts

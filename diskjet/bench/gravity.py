"""Tree gravity: force error against opening angle and time, diskjet and REBOUND, tree and direct summation.

The problem is a Plummer sphere (G = M = a = 1, cut at 20 a, equal masses, no
softening).  One diskjet force evaluation is the complete work of a step:
Morton sort, tree build, node moments and the walk.  REBOUND's is one leapfrog
step with a negligible dt (its accelerations belong to the same positions),
with its Barnes-Hut tree (``gravity = "tree"``, ``opening_angle2 = theta^2``)
or direct summation (``gravity = "basic"``).  The error is the relative force
error ``|a - a_direct| / |a_direct|`` on up to 1000 random particles against
diskjet's exact direct summation.  REBOUND's PyPI wheel runs on one thread.

``benchmarks/bench_gravity.py`` (the table of ``docs/performance/gravity.md``)
uses the same functions.
"""
import time

import numpy as np

from .common import (Section, family, Table, fastest_within, legend, loglog, new_figure, numba_threads,
                     save_figure)

__all__ = ["diskjet_forces", "direct_reference", "direct_forces", "rebound_forces", "errors", "compare",
           "benchmark"]


def diskjet_forces(pos, mass, theta):
    """One full tree force evaluation of diskjet (G = 1, no softening).

    Parameters
    ----------
    pos : numpy.ndarray (N, 3)
        Positions [code length].
    mass : numpy.ndarray (N,)
        Masses [code mass].
    theta : float
        Opening angle [1].

    Returns
    -------
    acc : numpy.ndarray (N, 3)
        Accelerations in the input order [code acceleration].
    seconds : float
        Wall time of the evaluation [s].
    interactions : int
        Particle-node plus particle-particle interactions.
    """
    from ..core import gravity_tree as g
    from ..core.softening import NEWTON
    from ..core.tree import Tree, sort_order
    from ..physics.self_gravity import GRAVITY_LEAF_SIZE

    started = time.perf_counter()
    order, keys = sort_order(pos)
    p = np.ascontiguousarray(pos[order])
    m = np.ascontiguousarray(mass[order])
    n = p.shape[0]
    tree = Tree(p, np.zeros(n), np.zeros(3), leaf_size=GRAVITY_LEAF_SIZE, keys=keys)
    moments = g.node_moments(p, m, tree.start, tree.count, tree.next, tree.lower, tree.upper, tree.leaves)
    node_box, node_data = g.pack_nodes(tree.lower, tree.upper, *moments, theta, True)
    groups = g.walk_groups(tree.count, tree.next, g.GROUP_SIZE)
    acc = np.zeros((n, 3))
    pot = np.zeros(n)
    interactions = g.tree_gravity(groups, p, m, np.zeros(1), NEWTON, 0.0, 1.0, np.zeros(0), 0.0, tree.arrays,
                                  node_box, node_data, acc, pot, np.zeros(0))
    seconds = time.perf_counter() - started
    out = np.empty_like(acc)
    out[order] = acc
    return out, seconds, interactions


def direct_reference(pos, mass, targets):
    """Exact accelerations of the particles ``targets`` by direct summation (G = 1, no softening).

    Parameters
    ----------
    pos : numpy.ndarray (N, 3)
        Positions [code length].
    mass : numpy.ndarray (N,)
        Masses [code mass].
    targets : numpy.ndarray of int64
        Indices of the particles to compute.

    Returns
    -------
    numpy.ndarray (len(targets), 3)
        Accelerations [code acceleration].
    """
    from ..core.gravity_direct import direct_gravity
    from ..core.softening import NEWTON

    acc = np.zeros_like(pos)
    pot = np.zeros(pos.shape[0])
    direct_gravity(targets, pos, mass, np.zeros(1), NEWTON, 0.0, 1.0, np.zeros(0), acc, pot)
    return acc[targets]


def direct_forces(pos, mass):
    """Direct summation over all pairs with diskjet's kernel: accelerations and wall time.

    Parameters
    ----------
    pos : numpy.ndarray (N, 3)
        Positions [code length].
    mass : numpy.ndarray (N,)
        Masses [code mass].

    Returns
    -------
    acc : numpy.ndarray (N, 3)
        Accelerations [code acceleration].
    seconds : float
        Wall time [s].
    """
    started = time.perf_counter()
    acc = direct_reference(pos, mass, np.arange(pos.shape[0], dtype=np.int64))
    return acc, time.perf_counter() - started


def rebound_forces(pos, mass, theta, targets, method="tree"):
    """REBOUND's accelerations of ``targets`` and the wall time of one step.

    Parameters
    ----------
    pos : numpy.ndarray (N, 3)
        Positions [code length].
    mass : numpy.ndarray (N,)
        Masses [code mass].
    theta : float
        Opening angle of the tree [1] (ignored by direct summation).
    targets : numpy.ndarray of int
        Particles whose accelerations are returned.
    method : {"tree", "direct"}
        REBOUND's ``gravity = "tree"`` or ``"basic"``.

    Returns
    -------
    acc : numpy.ndarray (len(targets), 3)
        Accelerations [code acceleration].
    seconds : float
        Wall time of the step [s].
    """
    import rebound

    sim = rebound.Simulation()
    sim.gravity = "tree" if method == "tree" else "basic"
    sim.integrator = "leapfrog"
    sim.dt = 1e-12  # the half drifts do not move the particles measurably
    if method == "tree":
        sim.boundary = "open"
        sim.opening_angle2 = theta ** 2
        sim.root_size = 2.05 * float(np.abs(pos).max())
    for _ in range(pos.shape[0]):
        sim.add(m=0.0)
    sim.set_serialized_particle_data(m=np.ascontiguousarray(mass), xyz=np.ascontiguousarray(pos),
                                     vxvyvz=np.zeros_like(pos))
    started = time.perf_counter()
    sim.steps(1)
    seconds = time.perf_counter() - started
    particles = sim.particles
    acc = np.array([[particles[int(i)].ax, particles[int(i)].ay, particles[int(i)].az] for i in targets])
    return acc, seconds


def errors(acc, ref):
    """Median and 99th percentile of the relative force error ``|acc - ref| / |ref|``.

    Parameters
    ----------
    acc, ref : numpy.ndarray (M, 3)
        Accelerations and exact accelerations [any acceleration unit, the same].

    Returns
    -------
    (float, float)
        Median and 99th-percentile error [1].
    """
    e = np.linalg.norm(acc - ref, axis=1) / np.linalg.norm(ref, axis=1)
    return float(np.median(e)), float(np.percentile(e, 99))


def compare(n, thetas, thread_counts, repeats, rebound_max_n, direct_max_n, rng):
    """Tree and direct gravity of diskjet and REBOUND on one Plummer sphere of ``n`` particles.

    Parameters
    ----------
    n : int
        Particles.
    thetas : sequence of float
        Opening angles [1].
    thread_counts : sequence of int
        Numba threads of diskjet's timings.
    repeats : int
        Timings per case (the fastest is kept; REBOUND's tree once at N > 2e4, it is slow).
    rebound_max_n, direct_max_n : int
        Largest N run with REBOUND's tree, and with direct summation.
    rng : numpy.random.Generator

    Returns
    -------
    list of dict
        One row per code, method, theta and thread count: ``code``, ``method``,
        ``n``, ``theta``, ``threads``, ``seconds`` [s], ``rate`` [particle-forces/s],
        ``median``, ``p99`` [1], ``interactions`` [per particle].
    """
    from ..scenes.plummer import plummer_sphere

    pos, _ = plummer_sphere(n, rng)
    mass = np.full(n, 1.0 / n)
    targets = np.sort(rng.choice(n, min(1000, n), replace=False)).astype(np.int64)
    ref = direct_reference(pos, mass, targets)
    rows = []

    def add(code, method, theta, threads, seconds, acc, interactions=float("nan")):
        med, p99 = errors(acc, ref)
        rows.append({"code": code, "method": method, "n": n, "theta": theta, "threads": threads,
                     "seconds": seconds, "rate": n / seconds, "median": med, "p99": p99,
                     "interactions": interactions})

    for theta in thetas:
        for threads in thread_counts:
            with numba_threads(threads) as used:
                best, acc, count = np.inf, None, 0
                for _ in range(max(1, repeats)):
                    acc, seconds, count = diskjet_forces(pos, mass, theta)
                    best = min(best, seconds)
            add("diskjet", "tree", theta, used, best, acc[targets], count / n)
        if n <= rebound_max_n:
            best = np.inf
            for _ in range(max(1, repeats if n <= 20_000 else 1)):
                racc, seconds = rebound_forces(pos, mass, theta, targets)
                best = min(best, seconds)
            add("REBOUND", "tree", theta, 1, best, racc)
    if n <= direct_max_n:
        for threads in thread_counts:
            with numba_threads(threads) as used:
                best = np.inf
                for _ in range(max(1, repeats)):
                    acc, seconds = direct_forces(pos, mass)
                    best = min(best, seconds)
            add("diskjet", "direct", float("nan"), used, best, acc[targets], n - 1.0)
        racc, seconds = rebound_forces(pos, mass, 0.0, targets, method="direct")
        add("REBOUND", "direct", float("nan"), 1, seconds, racc, n - 1.0)
    return rows


@family
def benchmark(config, outdir, log=print):
    """The tree-gravity family: force error against theta and time, diskjet and REBOUND."""
    import rebound

    from ..scenes.plummer import plummer_sphere

    rng = np.random.default_rng(1)
    small, _ = plummer_sphere(2000, rng)
    diskjet_forces(small, np.full(2000, 1 / 2000), 0.5)  # compile or load outside the timings
    direct_reference(small, np.full(2000, 1 / 2000), np.arange(10, dtype=np.int64))
    rows = []
    for n in config.gravity_sizes:
        new = compare(int(n), config.thetas, config.threads, config.repeats, config.rebound_max_n,
                      config.direct_max_n, rng)
        for row in new:
            log(f"gravity N={row['n']} {row['code']} {row['method']} theta={row['theta']:.1f} "
                f"threads={row['threads']}: {row['seconds']:.3g} s, p99 {row['p99']:.1e}")
        rows += new
    table = Table("Gravity of a Plummer sphere: time per force evaluation against force error",
                  ["code", "method", "N", "theta", "threads", "wall time [s]", "particle-forces/s",
                   "median error [1]", "99th pct error [1]", "interactions/particle"])
    for r in rows:
        table.add(r["code"], r["method"], r["n"], "-" if r["method"] == "direct" else f"{r['theta']:.1f}",
                  r["threads"], f"{r['seconds']:.3g}", f"{r['rate']:.3g}", f"{r['median']:.1e}", f"{r['p99']:.1e}",
                  "-" if not np.isfinite(r["interactions"]) else f"{r['interactions']:.0f}")
    table.notes.append(f"Fastest of {config.repeats} timings (REBOUND's tree: one timing above N = 20,000). "
                       f"REBOUND {rebound.__version__} on one thread. Direct summation errors are against "
                       "diskjet's own direct sum (round-off only).")
    comparison = Table("Tree gravity: diskjet against REBOUND's tree at equal or smaller force error",
                       ["N", "REBOUND theta", "REBOUND 99th pct error [1]", "REBOUND wall time [s]", "diskjet theta",
                        "threads", "diskjet 99th pct error [1]", "diskjet wall time [s]",
                        "time ratio REBOUND/diskjet"])
    ratios = {}
    for n in config.gravity_sizes:
        for peer in [r for r in rows if r["code"] == "REBOUND" and r["method"] == "tree" and r["n"] == n]:
            for threads in sorted({r["threads"] for r in rows}):
                mine = [dict(r, error=r["p99"]) for r in rows if r["code"] == "diskjet" and r["method"] == "tree"
                        and r["n"] == n and r["threads"] == threads]
                match = fastest_within(mine, peer["p99"])
                if match is None:
                    comparison.add(n, f"{peer['theta']:.1f}", f"{peer['p99']:.1e}", f"{peer['seconds']:.3g}",
                                   "-", threads, "none as accurate", "-", "-")
                    continue
                ratio = peer["seconds"] / match["seconds"]
                ratios.setdefault((n, threads), []).append(ratio)
                comparison.add(n, f"{peer['theta']:.1f}", f"{peer['p99']:.1e}", f"{peer['seconds']:.3g}",
                               f"{match['theta']:.1f}", threads, f"{match['p99']:.1e}", f"{match['seconds']:.3g}",
                               f"{ratio:.1f}")
    comparison.notes.append("For each REBOUND theta, the fastest diskjet evaluation whose 99th-percentile error is "
                            "at most REBOUND's.")

    fig, (ax,) = new_figure(width=6.0)
    for (code, threads) in sorted({(r["code"], r["threads"]) for r in rows}):
        for n in config.gravity_sizes:
            sel = [r for r in rows if (r["code"], r["method"], r["threads"], r["n"]) == (code, "tree", threads, n)]
            loglog(ax, [r["p99"] for r in sel], [r["seconds"] for r in sel], "o-" if code == "diskjet" else "s--",
                   label=f"{code} tree, N={n:.0e}, {threads} thread(s)")
    # direct summation has no truncation error: a level line at its time
    for k, r in enumerate(r for r in rows if r["method"] == "direct"):
        ax.axhline(r["seconds"], ls=":", color=f"C{k % 10}", alpha=0.6,
                   label=f"{r['code']} direct, N={r['n']:.0e}, {r['threads']} thread(s)")
    ax.set_xlabel("99th percentile relative force error [1]")
    ax.set_ylabel("wall time per force evaluation [s]")
    ax.set_title("Plummer sphere: tree (theta varies); dotted: direct summation")
    legend(ax, fontsize=6)
    figure = save_figure(fig, outdir / "work_precision_gravity.png")
    text = ("Plummer sphere (G = M = a = 1, no softening). diskjet's evaluation includes the Morton sort, tree "
            "build and node moments; REBOUND's is one leapfrog step. Errors against exact direct summation on up "
            "to 1000 random particles.")
    results = {"rows": rows, "rebound_ratio": [{"n": k[0], "threads": k[1], "ratio": min(v)}
                                               for k, v in ratios.items()]}
    return Section("gravity", "Tree gravity", text, [table, comparison], [figure], results)

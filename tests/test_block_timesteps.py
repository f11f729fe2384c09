"""Block (hierarchical) time steps against the global step, which stays the reference.

Tolerances are stated with each test; the numbers measured when they were set
are in the comments.  Particle-update counts are deterministic, so they are
asserted; wall-clock times are not (see benchmarks/bench_timesteps.py).
"""
import astropy.units as u
import numpy as np
import pytest
from scipy.spatial import cKDTree

import diskjet
from diskjet.core import timebins
from diskjet.core.tree import Tree, sort_order
from diskjet.diagnostics import disk_row
from diskjet.scenes import load_scene
from diskjet.validation.riemann import exact_riemann

# on the disk scene's seed model (static toroidal field, former infall and sink), on which the tolerances were set
# the wide disk these tests were measured on: the seed model's toroidal field held at the origin, with the
# leapfrog (the Kepler drift, now the default about the star, is compared with block steps in test_kepler_drift.py)
WIDE_DISK = ['field_model="toroidal"', 'field_centre="origin"', "infall_rotation=0.5", 'accretion_radius="0.3 AU"',
             'outer_radius="30 AU"', 'inner_radius="1 AU"', 'infall_outer_radius="40 AU"', 'escape_radius="100 AU"',
             "run.integrator=leapfrog"]


def build(name, overrides, block, **timestepping):
    """A scene's Simulation with global or block steps (``[run] block``)."""
    return load_scene(name, overrides=list(overrides) + [f"run.block={'true' if block else 'false'}"]
                      + [f"run.{key}={value}" for key, value in timestepping.items()]).build()


def sorted_state(sim, name):
    return sim.state[name][np.argsort(sim.state["ids"])]


# ------------------------------------------------------------------ the bins
@pytest.mark.parametrize("levels", [1, 4, 12])
def test_bins_are_the_longest_power_of_two_fraction_within_the_criterion(levels):
    rng = np.random.default_rng(3)
    dt_top = 2.5
    desired = dt_top * 10.0 ** rng.uniform(-4, 0.5, 2000)
    bins = np.empty(desired.size, dtype=np.int64)
    start = np.empty_like(bins)
    end = np.empty_like(bins)
    timebins.start_cycle(desired, dt_top, levels, bins, start, end)
    step = dt_top / 2.0 ** bins
    inside = bins < levels - 1
    # never longer than the criterion (but for round-off, unless the shortest bin is reached), and not halved
    # needlessly
    assert np.all((step <= desired * (1 + timebins.STEP_TOLERANCE)) | ~inside)
    assert np.all((2.0 * step > desired) | (bins == 0))
    assert np.all(end == (1 << (levels - 1)) >> bins) and np.all(start == 0)


def test_a_step_a_rounding_below_its_bin_takes_it():
    # a cycle that lands on a row is a difference of row times; a step doubled by the growth limit may miss its
    # length by an ulp, and would take half of it without the tolerance
    dt_top = 0.3184
    desired = np.array([np.nextafter(dt_top, 0.0), dt_top * (1 - 1e-13), 0.5 * dt_top * (1 - 3e-16),
                        dt_top * (1 - 1e-9), 0.5 * dt_top * (1 - 1e-9)])
    bins = np.empty(desired.size, dtype=np.int64)
    timebins.start_cycle(desired, dt_top, 12, bins, np.empty_like(bins), np.empty_like(bins))
    assert bins.tolist() == [0, 0, 1, 1, 2]
    assert np.all(dt_top / 2.0 ** bins <= desired * (1 + timebins.STEP_TOLERANCE))


def test_a_longer_step_starts_only_on_its_own_boundary():
    # at tick 6 of a 16-tick cycle a step of 4 ticks would straddle its bin boundary: the particle takes 2
    desired = np.array([10.0, 10.0, 10.0])
    bins = np.array([4, 4, 4])
    timebins.next_bins(np.array([0, 1, 2]), desired, 10.0 * 16 / 4, 5, 6, bins)
    assert np.all(bins == 3)  # 2 ticks (6 is a multiple of 2, not of 4)
    timebins.next_bins(np.array([0]), desired, 10.0 * 16 / 4, 5, 8, bins)
    assert bins[0] == 2  # at tick 8 the 4-tick step fits


def test_limiter_wakes_the_neighbours_of_a_short_step():
    # a lattice of particles in bin 0, one in bin 6: its neighbours (within max(R_i, R_j)) may be at most
    # two bins lower; particles farther away keep their step
    g = np.arange(10) * 0.1
    pos = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3).astype(np.float64)
    order, keys = sort_order(pos)
    pos = pos[order]
    radius = np.full(len(pos), 0.25)
    tree = Tree(pos, radius, np.zeros(3), keys=keys)
    n = len(pos)
    levels = 8
    bins = np.zeros(n, dtype=np.int64)
    start = np.zeros(n, dtype=np.int64)
    end = np.full(n, 1 << (levels - 1), dtype=np.int64)
    centre = int(np.argmin(np.linalg.norm(pos - 0.45, axis=1)))
    bins[centre] = 6
    active = np.zeros(n, dtype=np.bool_)
    active[centre] = True
    now = 6
    near = np.linalg.norm(pos - pos[centre], axis=1) < 0.25
    near[centre] = False
    # the leaves within reach found by the limiter itself, or given as the leaves that the substep read; the
    # sources found by walks, or given as a list of leaves
    active_leaves = timebins.active_leaves(tree.leaves, tree.start, tree.count, active)
    no_bins = np.zeros(0, dtype=np.int64)
    read = timebins.reached_leaves(active_leaves, 1.1, 0, no_bins, no_bins, tree.next, tree.lower, tree.upper,
                                   tree.rmax, tree.period)
    assert 0 < read[tree.leaves].sum() < tree.leaves.size
    no_flags, no_leaves = np.zeros(0, dtype=np.bool_), np.zeros(0, dtype=np.int64)
    for within_reach, sources in ((no_flags, no_leaves), (read, no_leaves), (read, active_leaves),
                                  (no_flags, active_leaves)):
        b, s, e = bins.copy(), start.copy(), end.copy()
        woken_end = np.full(n, -1, dtype=np.int64)
        woken = timebins.limiter(tree.leaves, active, now, levels, 2, pos, radius, tree.arrays, b, s, e, woken_end,
                                 within_reach, sources)
        assert woken == near.sum() > 0
        assert np.all(b[near] == 4) and np.all(b[~near & (np.arange(n) != centre)] == 0)
        # a woken step ends at the next step of bin 6 (2 ticks): tick 8; the others keep theirs
        assert np.all(e[near] == 8) and np.all(woken_end[near] == 1 << (levels - 1))
        assert np.all(e[~near] == 1 << (levels - 1)) and np.all(woken_end[~near] == -1)


def test_leaves_holding_rows_are_the_active_leaves():
    # the merge of sorted rows with the leaves (block steps) against the scan of a mask, on random subsets
    rng = np.random.default_rng(5)
    pos = rng.random((3000, 3))
    order, keys = sort_order(pos)
    tree = Tree(pos[order], np.full(3000, 0.05), np.zeros(3), keys=keys)
    for size in (0, 1, 7, 100, 3000):
        mask = np.zeros(3000, dtype=np.bool_)
        mask[rng.choice(3000, size=size, replace=False)] = True
        expected = timebins.active_leaves(tree.leaves, tree.start, tree.count, mask)
        found = timebins.leaves_holding(tree.leaves, tree.start, tree.count, np.flatnonzero(mask))
        assert np.array_equal(found, expected) and found.size <= size


def test_reached_leaves_are_every_leaf_within_reach_of_a_source():
    # the grouped walks against a test of every (source, leaf) pair, with and without bin ranges
    rng = np.random.default_rng(6)
    pos = rng.random((4000, 3)) ** 2  # dense in one corner, sparse elsewhere
    order, keys = sort_order(pos)
    pos = pos[order]
    radius = rng.uniform(0.01, 0.08, size=4000)
    tree = Tree(pos, radius, np.zeros(3), keys=keys)
    leaves = tree.leaves
    bins = rng.integers(0, 8, size=4000)
    no_bins = np.zeros(0, dtype=np.int64)
    for size in (1, 5, 40, leaves.size):
        sources = np.sort(rng.choice(leaves, size=size, replace=False))
        mask = np.zeros(4000, dtype=np.bool_)
        for leaf in sources:
            mask[tree.start[leaf]] = True
        node_max, node_min = timebins._node_bin_range(bins, mask, tree.start, tree.count, tree.next)
        for margin, apart, ranges in ((1.1, 0, False), (1.0, 2, True)):
            flags = timebins.reached_leaves(sources, margin, apart, node_max if ranges else no_bins,
                                            node_min if ranges else no_bins, tree.next, tree.lower, tree.upper,
                                            tree.rmax, tree.period)
            expected = np.zeros(tree.next.size, dtype=np.bool_)
            for leaf in leaves:
                for source in sources:
                    if ranges and (node_max[source] < 0 or node_min[leaf] >= node_max[source] - apart):
                        continue
                    gap = np.maximum(np.maximum(tree.lower[leaf] - tree.upper[source],
                                                tree.lower[source] - tree.upper[leaf]), 0.0)
                    reach = margin * max(tree.rmax[source], tree.rmax[leaf])
                    if gap @ gap < reach * reach:
                        expected[leaf] = True
                        break
            assert np.array_equal(flags, expected), (size, ranges)
            assert 0 < flags.sum()


@pytest.mark.parametrize("centre", ["origin", "central_mass"])
def test_one_kick_for_every_step_length_equals_one_per_length(monkeypatch, centre):
    # the wide charged disk has particles of several step lengths in most substeps: kicking them in one pass, each
    # with its own half step, gives the bits of one kick per step length with the field at the origin; the star's
    # reaction to the kicks is then summed in another order, which changes its velocity by round-off (measured
    # 6e-20 of 3e-5 code velocities), and a field carried by the star passes that on to the gas as the electric
    # field -v_* x B: 105 of 4500 velocity components a unit in the last place apart (4e-17 of 1), the rest equal
    import diskjet.integrators.block as blocksteps

    overrides = WIDE_DISK + ["n_particles=1500", 'run.t_end="0.3 yr"', f'field_centre="{centre}"']
    t_end = load_scene("accretion_disk", overrides=overrides).t_end
    each = build("accretion_disk", overrides, block=True)
    each.evolve(t_end)
    monkeypatch.setattr(blocksteps, "_piece_kicks_each", lambda piece: False)
    grouped = build("accretion_disk", overrides, block=True)
    grouped.evolve(t_end)
    assert each.integrator._kicks_each and not grouped.integrator._kicks_each
    assert each.particle_updates == grouped.particle_updates and each.integrator.woken == grouped.integrator.woken
    for name in ("position", "velocity", "smoothing_length", "density"):
        if centre == "origin":
            assert np.array_equal(sorted_state(each, name), sorted_state(grouped, name)), name
        else:
            np.testing.assert_allclose(sorted_state(each, name), sorted_state(grouped, name), rtol=1e-13,
                                       atol=1e-15, err_msg=name)


def test_one_bin_is_the_global_leapfrog_bit_for_bit():
    overrides = ["n_x=24", 'run.t_end="0.03 s"']
    ref = build("shock_tube", overrides, block=False)
    one = build("shock_tube", overrides, block=True, max_levels=1)
    ref.evolve(load_scene("shock_tube", overrides=overrides).t_end)
    one.evolve(load_scene("shock_tube", overrides=overrides).t_end)
    assert one.steps_taken == ref.steps_taken and one.particle_updates == ref.particle_updates
    for name in ("position", "velocity", "internal_energy", "density", "smoothing_length"):
        assert np.array_equal(sorted_state(one, name), sorted_state(ref, name)), name


def test_block_and_fixed_steps_are_refused_together():
    with pytest.raises(ValueError, match="fixed_step"):
        diskjet.TimeStepping(block=True, fixed_step=1 * u.s)
    with pytest.raises(ValueError, match="max_levels must be at most 40"):
        diskjet.TimeStepping(block=True, max_levels=41)


# ---------------------------------------------------------------- gravity
def kepler_totals(sim):
    """Energy and z angular momentum of particles plus sinks (code units)."""
    s = sim.state
    cm = sim.central_mass
    energy = (0.5 * float(np.sum(s["mass"][:, None] * s["velocity"] ** 2)) + cm.kinetic_energy_code()
              + sum(piece.potential_energy(sim) for piece in sim.pieces))
    lz = float(np.sum(s["mass"] * np.cross(s["position"], s["velocity"])[:, 2])) + cm.angular_momentum_code()[2]
    return energy, lz


def kepler_errors(overrides, block, rows=10):
    scene = load_scene("kepler", overrides=overrides)
    sim = build("kepler", overrides, block)
    sim.initialise()
    e0, l0 = kepler_totals(sim)
    worst_e = worst_l = 0.0
    for k in range(1, rows + 1):
        sim.evolve(scene.t_end * k / rows)
        e, lz = kepler_totals(sim)
        worst_e = max(worst_e, abs((e - e0) / e0))
        worst_l = max(worst_l, abs((lz - l0) / l0))
    return worst_e, worst_l, sim


def test_kepler_disk_of_test_particles_conserves_energy_and_angular_momentum():
    # 60 test particles from 1 to 30 AU (e = 0.1): eight bins.  Measured max |dE/E|: global 4.6e-4, block
    # 4.5e-4; |dL/L|: 5e-16 and 1e-15.  Tolerance: the block error within 1.5x the global one, L to 1e-12
    overrides = ["n_particles=60", 'particle_mass="1e-9 solMass"', 'outer_semi_major_axis="30 AU"',
                 "eccentricity=0.1", 'run.t_end="20 yr"']
    e_global, l_global, ref = kepler_errors(overrides, block=False)
    e_block, l_block, sim = kepler_errors(overrides, block=True)
    assert e_block < 1.5 * e_global and e_block < 1e-3
    assert l_block < 1e-12 and l_global < 1e-12
    assert np.unique(sim.state["time_bin"]).size >= 6
    assert sim.particle_updates < 0.4 * ref.particle_updates  # measured 0.28


def test_sink_and_massive_bodies_keep_momentum_and_energy():
    # six Jupiter-mass bodies from 1 to 10 AU around a moving star: the star takes the opposite momentum of
    # each kick its pull gives a body, so angular momentum is kept to round-off.  Measured max |dE/E|:
    # global 2.2e-4, block 4.5e-4 (bins that change along the eccentric orbits are not time-symmetric);
    # tolerance 1e-3 and 3x the global error
    overrides = ["n_particles=6", 'particle_mass="1e-3 solMass"', 'outer_semi_major_axis="10 AU"',
                 "eccentricity=0.05", 'run.t_end="30 yr"']
    e_global, _, _ = kepler_errors(overrides, block=False)
    e_block, l_block, sim = kepler_errors(overrides, block=True)
    assert l_block < 1e-12
    assert e_block < 1e-3 and e_block < 3 * e_global
    momentum = (sim.state["mass"][:, None] * sim.state["velocity"]).sum(axis=0) + sim.central_mass.momentum_code()
    assert np.abs(momentum).max() < 1e-15


def test_evrard_collapse_with_block_steps_keeps_energy_and_momentum():
    # tree self-gravity with hydro through the bounce (1000 particles, t = 1.3 in G = M = R = 1 units).
    # Block kicks are not pairwise: an active particle feels an inactive one that is kicked back only over
    # its own, longer step, so the two impulses differ by the integration error and momentum is kept to that
    # order, not to round-off as with the global step.  Measured: max |dE/E| global 2.1e-4,
    # block 9.7e-4; max |P| / sum(m |v|) global 7.9e-10, block 6.9e-5; block updates 0.77 of the global ones
    # (the collapse is nearly homologous, so the bins spread little).
    # Tolerances: the energy bound of 1%, and momentum to 1e-3 (the order of that integration error)
    results = {}
    for block in (False, True):
        sim = build("evrard", ["n_particles=1000"], block)
        sim.initialise()
        E = sim.units.unit("energy")
        T = sim.units.unit("time")
        energies, momenta = [], []
        while True:
            energies.append(sum(x.to_value(E) for x in (sim.kinetic_energy, sim.thermal_energy,
                                                         sim.potential_energy)))
            mv = sim.state["mass"][:, None] * sim.state["velocity"]
            momenta.append(np.linalg.norm(mv.sum(axis=0)) / max(np.linalg.norm(mv, axis=1).sum(), 1e-300))
            if sim.time_code >= 1.3 - 1e-9:
                break
            sim.evolve((sim.time_code + 0.05) * T)
        results[block] = (max(abs(e - energies[0]) for e in energies) / abs(energies[0]), max(momenta), sim)
    (e_global, p_global, ref), (e_block, p_block, sim) = results[False], results[True]
    print(f"\nEvrard block steps: |dE/E| global {e_global:.2e} block {e_block:.2e}; momentum global "
          f"{p_global:.2e} block {p_block:.2e}; updates {sim.particle_updates / ref.particle_updates:.3f}")
    assert e_block < 0.01 and e_global < 0.01
    assert p_global < 1e-8 and p_block < 1e-3
    assert sim.particle_updates < ref.particle_updates
    assert np.unique(sim.state["time_bin"]).size >= 2


# ------------------------------------------------------------------ hydro
def sod_profiles(block, n_x=32):
    scene = load_scene("shock_tube", overrides=[f"n_x={n_x}"])
    sim = build("shock_tube", [f"n_x={n_x}"], block)
    sim.initialise()
    e0 = float(sim.total_energy.to_value(u.erg))
    sim.evolve(scene.t_end)
    p = sim.particles
    x = p.position[:, 0].to_value(u.cm)
    sel = np.abs(x) < 0.5
    edges = np.linspace(-0.5, 0.5, n_x // 2 + 1)
    index = np.digitize(x[sel], edges) - 1
    counts = np.maximum(np.bincount(index, minlength=n_x // 2), 1)
    values = (p.density.to_value(u.g / u.cm ** 3), p.velocity[:, 0].to_value(u.cm / u.s), p.pressure.to_value(u.Ba))
    exact = exact_riemann(x[sel], 0.2, 1.0, 0.0, 1.0, 0.125, 0.0, 0.1, 1.4)
    binned = [np.bincount(index, v[sel], minlength=n_x // 2) / counts for v in values]
    errors = [float(np.mean(np.abs(np.bincount(index, v[sel] - r, minlength=n_x // 2) / counts)))
              for v, r in zip(values, exact)]
    drift = float(sim.total_energy.to_value(u.erg)) / e0 - 1.0
    return binned, errors, drift, sim


def test_shock_tube_block_matches_global():
    # measured: binned profiles (rho, v, P) differ by at most 1e-4, 2.2e-3, 2e-4 (values of order 0.1-1);
    # L1 errors against the exact solution 0.0182 0.0388 0.0211 (global) and 0.0182 0.0386 0.0211 (block);
    # energy drift -1.2e-5 and 2e-6.  Tolerances: 0.02 on the profiles, L1 within 10%, drift 2e-4
    (ref, ref_err, ref_drift, ref_sim), (blk, blk_err, blk_drift, blk_sim) = sod_profiles(False), sod_profiles(True)
    for r, b in zip(ref, blk):
        assert np.max(np.abs(b - r)) < 0.02
    for r, b in zip(ref_err, blk_err):
        assert b < 1.1 * r
    assert abs(blk_drift) < 2e-4 and abs(ref_drift) < 2e-4
    assert blk_sim.particle_updates < 1.25 * ref_sim.particle_updates  # measured 1.15: one bin, aligned 0.8 low


def test_sedov_block_matches_global_and_wakes_the_gas_ahead_of_the_shock():
    # n_side 16: shock radius in the same 0.0125 cm bin, peak density 1.348 (global) and 1.351 (block);
    # energy 0.9991 and 1.0013 erg.  Tolerances: radius one bin, peak 2%, energy 3e-3
    results = {}
    for block in (False, True):
        scene = load_scene("sedov", overrides=["n_side=16"])
        sim = build("sedov", ["n_side=16"], block)
        sim.evolve(scene.t_end)
        p = sim.particles
        r = np.sqrt((p.position.to_value(u.cm) ** 2).sum(axis=1))
        rho = p.density.to_value(u.g / u.cm ** 3)
        edges = np.linspace(0, 0.5, 41)
        index = np.digitize(r, edges) - 1
        profile = np.bincount(index, rho, minlength=41)[:40] / np.maximum(np.bincount(index, minlength=41)[:40], 1)
        k = int(np.argmax(profile))
        results[block] = (0.5 * (edges[k] + edges[k + 1]), profile[k], float(sim.total_energy / (1 * u.erg)), sim)
    (r0, peak0, e0, ref), (r1, peak1, e1, sim) = results[False], results[True]
    assert abs(r1 - r0) <= 0.0125 + 1e-12
    assert peak1 == pytest.approx(peak0, rel=0.02)
    assert e1 == pytest.approx(1.0, abs=3e-3) and e0 == pytest.approx(1.0, abs=3e-3)
    assert sim.integrator.woken > 0  # the limiter woke gas the blast reached
    assert sim.particle_updates < 0.6 * ref.particle_updates  # measured 0.42


def test_limiter_holds_between_neighbours_at_every_synchronisation():
    # after each cycle the desired steps of any two neighbours (|r_ij| < max(R_i, R_j)) differ by at most 4x
    scene = load_scene("sedov", overrides=["n_side=12"])
    sim = build("sedov", ["n_side=12"], True)
    worst = []  # largest ratio of the desired steps of two neighbours, after each cycle

    def check(s):
        pos = s.state["position"] - s.box_lower
        radius = s.state["support_radius"]
        dt = s.state["dt_desired"]
        pairs = cKDTree(pos, boxsize=s.period).query_pairs(float(radius.max()), output_type="ndarray")
        d = pos[pairs[:, 0]] - pos[pairs[:, 1]]
        d -= s.period * np.round(d / s.period)
        close = np.linalg.norm(d, axis=1) < np.maximum(radius[pairs[:, 0]], radius[pairs[:, 1]])
        i, j = pairs[close, 0], pairs[close, 1]
        worst.append(float(np.max(np.maximum(dt[i] / dt[j], dt[j] / dt[i]))))

    for k in range(1, 7):
        sim.evolve(scene.t_end * k / 6, callback=check)
    assert len(worst) >= 6 and max(worst) <= 4.0 * (1 + 1e-12)
    assert max(worst) > 2.0  # the blast made neighbours differ, so the limit was needed


# ----------------------------------------------------------- disk and runs
def _global_and_block_disk_rows(overrides):
    """The disk's diagnostics row at the end of a global-step and of a block-step run: ((row, sim), (row, sim))."""
    scene = load_scene("accretion_disk", overrides=overrides)
    out = []
    for block in (False, True):
        sim = build("accretion_disk", overrides, block)
        sim.initialise()
        state = {}
        disk_row(sim, scene.parameters, state)
        sim.evolve(scene.t_end)
        out.append((disk_row(sim, scene.parameters, state), sim))
    return out


def test_wide_disk_block_steps_agree_with_global_for_fewer_updates():
    # R_out / R_in = 30, 2000 particles, 0.4 yr.  Measured: 7.1x fewer particle updates, masses equal,
    # L_z to 2e-8 and the total energy to 4e-6; tolerances 2 particle masses and 1e-4
    overrides = WIDE_DISK + ["n_particles=2000", 'run.t_end="0.4 yr"']
    (ref, ref_sim), (blk, sim) = _global_and_block_disk_rows(overrides)
    particle = float(sim.state["mass"][0])
    for key in ("mass_disk", "mass_jet_north", "mass_jet_south", "mass_other", "mass_accreted", "mass_escaped"):
        assert abs(blk[key] - ref[key]) <= 2 * particle + 1e-15, key
    for key in ("angular_momentum_z", "energy_total"):
        assert blk[key] == pytest.approx(ref[key], rel=1e-4), key
    assert sim.particle_updates < 0.25 * ref_sim.particle_updates
    assert np.unique(sim.state["time_bin"]).size >= 5


def test_restart_with_block_steps_is_bitwise_identical(tmp_path):
    # the disk exercises every piece: sink (accretion), charged gas in a field, open boundary, viscosity
    overrides = WIDE_DISK + ["n_particles=600", 'run.t_end="0.3 yr"', "run.block=true", "run.n_snapshots=3"]
    scene = load_scene("accretion_disk", overrides=overrides)
    sim = scene.build()
    sim.evolve(scene.t_end / 3)
    sim.save_checkpoint(tmp_path / "c.npz", scene_text=scene.resolved_text())
    restored = diskjet.from_checkpoint(tmp_path / "c.npz")
    sim.evolve(scene.t_end)
    restored.evolve(scene.t_end)
    assert restored.steps_taken == sim.steps_taken and restored.particle_updates == sim.particle_updates
    assert set(restored.state) == set(sim.state)
    for name in sim.state:
        assert np.array_equal(sim.state[name], restored.state[name]), name
    for key, value in sim.central_mass.checkpoint_state(sim).items():
        assert np.array_equal(value, restored.central_mass.checkpoint_state(restored)[key]), key
    # a checkpoint written before the prediction ticks were kept (they restart at 0 with every cycle)
    older = diskjet.from_checkpoint(tmp_path / "c.npz")
    del older.state["tick_predicted"]
    older.evolve(scene.t_end)
    for name in sim.state:
        assert np.array_equal(sim.state[name], older.state[name]), name
    # a global-step simulation does not take a block-step checkpoint
    other = load_scene("accretion_disk", overrides=overrides[:-2] + ["run.block=false", "run.n_snapshots=3"]).build()
    with pytest.raises(ValueError, match="block time steps"):
        other.load_checkpoint(tmp_path / "c.npz")


def test_particles_that_no_active_one_reads_are_not_needed(monkeypatch):
    # each substep brings forward only the particles within READ_MARGIN of the passes' reach; bringing every
    # particle forward changes the result only by round-off (exp(a) exp(b) against exp(a + b) in the
    # predicted h; measured 2e-14 relative over 56 substeps).  Particles read but not brought forward change
    # it by far more: with half the reach (READ_MARGIN = 0.5) by 3e-8 in h and in the velocities.
    from diskjet.integrators import block as blocksteps

    overrides = WIDE_DISK + ["n_particles=800", 'run.t_end="0.5 yr"', "run.block=true"]
    scene = load_scene("accretion_disk", overrides=overrides)
    some = scene.build()
    some.evolve(scene.t_end)
    monkeypatch.setattr(blocksteps, "READ_MARGIN", 1e30)  # every leaf is within reach
    every = load_scene("accretion_disk", overrides=overrides).build()
    every.evolve(scene.t_end)
    assert every.particle_updates == some.particle_updates
    for name in ("position", "velocity", "density", "smoothing_length"):
        a, b = sorted_state(some, name), sorted_state(every, name)
        assert np.max(np.abs(a - b)) <= 1e-12 * np.max(np.abs(b)), name


@pytest.mark.slow
def test_wide_disk_at_full_resolution_agrees_with_global():
    # the benchmark's disk (10^4 particles, R_out/R_in = 30) over 2 yr.  Measured: 14.1x fewer updates,
    # L_z to 1.9e-6, total energy to 1.8e-5, disk, accreted and escaped mass to 3 particles, each jet
    # (2414 particles) to 12-14 particles (0.6%), jet speed to 5.2e-3.  The jets' share is the drift error
    # of the outer disk's gas, which block steps take at the gyration step C_g = 0.3 allows (0.2% in the
    # drift speed) while the global step, set by the inner disk, is far shorter; with C_g = 0.1 the jets
    # agree to 3 particles and the jet speed to 5e-4.  Tolerances: 1% of each jet, 3 particles, 1e-5, 3e-4, 1e-2
    overrides = WIDE_DISK + ['run.t_end="2 yr"']
    (ref, ref_sim), (blk, sim) = _global_and_block_disk_rows(overrides)
    particle = float(sim.state["mass"][0])
    for key in ("mass_disk", "mass_accreted", "mass_escaped"):
        assert abs(blk[key] - ref[key]) <= 3 * particle + 1e-15, key
    for key in ("mass_jet_north", "mass_jet_south"):
        assert blk[key] == pytest.approx(ref[key], rel=1e-2), key
    assert blk["angular_momentum_z"] == pytest.approx(ref["angular_momentum_z"], rel=1e-5)
    assert blk["energy_total"] == pytest.approx(ref["energy_total"], rel=3e-4)
    assert blk["jet_speed_mean"] == pytest.approx(ref["jet_speed_mean"], rel=1e-2)
    assert sim.particle_updates < 0.1 * ref_sim.particle_updates


@pytest.mark.slow
def test_sedov_at_higher_resolution_block_matches_global():
    # n_side 24: shock radius within one bin, peak density within 2%, energy within 3e-3
    results = {}
    for block in (False, True):
        scene = load_scene("sedov", overrides=["n_side=24"])
        sim = build("sedov", ["n_side=24"], block)
        sim.evolve(scene.t_end)
        r = np.sqrt((sim.particles.position.to_value(u.cm) ** 2).sum(axis=1))
        rho = sim.particles.density.to_value(u.g / u.cm ** 3)
        edges = np.linspace(0, 0.5, 41)
        index = np.digitize(r, edges) - 1
        profile = np.bincount(index, rho, minlength=41)[:40] / np.maximum(np.bincount(index, minlength=41)[:40], 1)
        k = int(np.argmax(profile))
        results[block] = (edges[k], profile[k], float(sim.total_energy / (1 * u.erg)))
    assert abs(results[True][0] - results[False][0]) <= 0.0125 + 1e-12
    assert results[True][1] == pytest.approx(results[False][1], rel=0.02)
    assert results[True][2] == pytest.approx(1.0, abs=3e-3)

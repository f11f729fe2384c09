"""Rows of the state moved and taken away: ``Simulation.reorder`` and ``Simulation.remove_particles``.

The Morton reorder permutes whole rows through an (N, 3) work array in
small runs, and a column at a time through N values (a third of the memory)
in large ones; removal moves the runs between the removed rows, in place
(those after a split up, those before it down: the fewer rows).
Either way every state array after the operation must equal numpy's indexing
of the array before, to the bit.  Block steps build the tree after a removal
on the survivors' last sort: the forces must be those of a sorted state.
"""
import numpy as np
import pytest

import diskjet
import diskjet.simulation
import diskjet.state
from diskjet.core import integrate as core_integrate
from diskjet.core.tree import Tree, morton_order, sort_order
from diskjet.physics.base import PhysicsPiece
from diskjet.scenes import load_scene

from helpers import gas


@pytest.mark.parametrize("width", [1, 3, 6])
def test_row_and_column_permutations_equal_fancy_indexing(width):
    rng = np.random.default_rng(7)
    values = rng.standard_normal((1000, width))
    order = rng.permutation(1000)
    expected = values[order]
    by_rows, by_columns = values.copy(), values.copy()
    core_integrate.permute_rows(by_rows, order, np.empty((1000, width)))
    core_integrate.permute_columns(by_columns, order, np.empty(1000))
    assert np.array_equal(by_rows, expected) and np.array_equal(by_columns, expected)


@pytest.mark.parametrize("row_bytes", [diskjet.simulation.ROW_PERMUTATION_BYTES, 0])
def test_reorder_permutes_every_state_array(monkeypatch, row_bytes):
    monkeypatch.setattr(diskjet.simulation, "ROW_PERMUTATION_BYTES", row_bytes)
    sim = load_scene("uniform_box", overrides=["n_side=6", "jitter=0.3"]).build()
    sim.step()
    s = sim.state
    # a shuffle first, so that the reorder has work to do on every array (int64 ids, float64 rows and values)
    shuffle = np.random.default_rng(3).permutation(sim.n)
    for name in list(s):
        s[name][:] = s[name][shuffle]
    before = {name: s[name].copy() for name in s}
    order, _ = sort_order(s["position"])
    sim.reorder()
    for name, values in before.items():
        assert np.array_equal(s[name], values[order]), name


@pytest.mark.parametrize("n_removed", [0, 1, 5, 200])
def test_removed_particles_leave_every_state_array(n_removed):
    sim = load_scene("uniform_box", overrides=["n_side=8", "jitter=0.3"]).build()
    sim.step()
    sim.sort_keys = None  # a state no reorder keeps sorted: the others keep their order
    s = sim.state
    remove = np.zeros(sim.n, dtype=bool)
    remove[np.random.default_rng(n_removed).choice(sim.n, n_removed, replace=False)] = True
    remove[-1] = n_removed > 0  # the last row too: the final run is empty
    before = {name: s[name].copy() for name in s}
    sim.remove_particles(remove)
    assert sim.n == remove.size - remove.sum()
    for name, values in before.items():
        assert s[name].flags.c_contiguous and np.array_equal(s[name], values[~remove]), name
    sim.step()  # the next step runs on the smaller state


def test_drop_rows_equals_deleting_them_and_moves_the_fewer_rows():
    # any rows of any width and dtype, through the runs moved either way (up to FEW_ROWS) and the compiled loop
    rng = np.random.default_rng(4)
    for trial in range(400):
        n = int(rng.integers(2, 120))
        removed = np.sort(rng.choice(n, int(rng.integers(1, min(n, 2 * diskjet.state.FEW_ROWS))),
                                     replace=False)).astype(np.int64)
        for values in (rng.standard_normal((n, 3)), rng.standard_normal(n), rng.integers(0, 9, (n, 2))):
            expected = np.delete(values, removed, axis=0)
            kept = diskjet.state.drop_rows(values, removed)
            assert kept.flags.c_contiguous and np.shares_memory(kept, values)
            assert np.array_equal(kept, expected)
    # one row near either end: one row moves, up over it or down over it (the view then starts a row on)
    for row, first in ((97, 0), (2, 1)):
        values = np.arange(100.0)
        kept = diskjet.state.drop_rows(values, np.array([row]))
        assert np.array_equal(kept, np.delete(np.arange(100.0), row))
        assert kept.__array_interface__["data"][0] == values.__array_interface__["data"][0] + 8 * first
        assert np.count_nonzero(values != np.arange(100.0)) == 2  # two rows rewritten, the rest untouched


@pytest.mark.parametrize("rows", [[3, 3], [5, 2], [-1], [512]])
def test_remove_rows_refuses_rows_out_of_order_or_range_and_changes_nothing(rows):
    sim = load_scene("uniform_box", overrides=["n_side=8"]).build()  # 512 particles
    before = {name: values.copy() for name, values in sim.state.items()}
    with pytest.raises(ValueError, match=r"remove_rows needs rows in 0 \.\. 511, ascending and each once"):
        sim.remove_rows(np.array(rows, dtype=np.int64))
    assert sim.n == 512 and all(np.array_equal(sim.state[name], values) for name, values in before.items())


@pytest.mark.parametrize("n_removed", [1, 5, 200])
def test_removal_from_a_sorted_state_keeps_the_order_and_the_survivors_keys(n_removed):
    sim = load_scene("uniform_box", overrides=["n_side=8", "jitter=0.3"]).build()
    sim.step()
    assert sim.sort_keys is not None  # the hydro pass sorted it
    s = sim.state
    # particles moved since the sort: the survivors' Morton order is not their order
    s["position"][:] += 0.02 * np.random.default_rng(11).standard_normal(s["position"].shape)
    remove = np.zeros(sim.n, dtype=bool)
    remove[np.random.default_rng(n_removed).choice(sim.n, n_removed, replace=False)] = True
    before = {name: s[name][~remove].copy() for name in s}
    keys_before = sim.sort_keys[~remove]
    arrays = dict(s)
    sim.remove_particles(remove)
    assert sim.n == remove.size - remove.sum()
    for name, values in before.items():
        assert s[name].flags.c_contiguous and np.array_equal(s[name], values), name
        assert np.shares_memory(s[name], arrays[name]), name  # in place: a view of the array
    assert np.array_equal(sim.sort_keys, keys_before)
    order, keys = sort_order(before["position"])
    assert not np.array_equal(order, np.arange(order.size))
    assert np.array_equal(sim.reorder(), keys)  # the next sort: as if the survivors were sorted afresh
    for name, values in before.items():
        assert np.array_equal(s[name], values[order]), name
    sim.step()  # the next step runs on the smaller state (its arrays views of the old ones)


def test_a_tree_without_rows_holds_the_particles_left_in_each_node():
    rng = np.random.default_rng(9)
    pos = rng.standard_normal((3000, 3))
    order, keys = sort_order(pos)
    pos = pos[order]
    tree = Tree(pos, np.full(3000, 0.1), np.zeros(3), keys=keys)
    # a row from each of 40 leaves of two or more particles: none left empty
    leaves = rng.choice(tree.leaves[tree.count[tree.leaves] >= 2], 40, replace=False)
    removed = np.sort(tree.start[leaves] + rng.integers(0, tree.count[leaves]))
    before = [(int(a), int(c)) for a, c in zip(tree.start, tree.count)]
    kept = np.delete(np.arange(3000), removed)  # the old row of each row left
    lower, upper = tree.lower.copy(), tree.upper.copy()
    assert tree.drop_rows(removed)
    for node, (first, size) in enumerate(before):
        rows = kept[tree.start[node]:tree.start[node] + tree.count[node]]
        assert np.array_equal(rows, np.setdiff1d(np.arange(first, first + size), removed)), node
    left = pos[kept]  # the boxes as they were still hold every particle left
    for leaf in tree.leaves:
        inside = left[tree.start[leaf]:tree.start[leaf] + tree.count[leaf]]
        assert np.all(inside >= lower[leaf]) and np.all(inside <= upper[leaf])
    # a leaf emptied: nothing changes, and the caller builds a new tree
    leaf = tree.leaves[5]
    start, count = tree.start.copy(), tree.count.copy()
    emptied = np.arange(tree.start[leaf], tree.start[leaf] + tree.count[leaf])
    assert not tree.drop_rows(emptied)
    assert np.array_equal(tree.start, start) and np.array_equal(tree.count, count)


class Skimmer(PhysicsPiece):
    """Takes away the particles of given ids, a few after every drift (block steps: inside the cycles)."""

    profile_name = "skim"

    def __init__(self, batches, resort=False):
        super().__init__()
        self.batches = list(batches)
        self.resort = resort
        self.events = 0

    def after_drift(self, sim):
        if not self.batches:
            return
        remove = np.isin(sim.state["ids"], self.batches.pop(0))
        if remove.any():
            self.events += 1
            sim.remove_particles(remove)
            if self.resort:
                sim.sort_keys = None  # the survivors' order forgotten: the next tree sorts them again


def skimmed_blob(resort):
    """A block-step run of a hot Gaussian blob from which a Skimmer takes 3 particles after each drift."""
    rng = np.random.default_rng(21)
    position = rng.standard_normal((1500, 3))
    skimmer = Skimmer(rng.choice(1500, (40, 3), replace=False), resort)
    sim = diskjet.Simulation(gas(position, internal_energy=0.5, mass=1.0 / 1500),
                             hydro=diskjet.Hydro(eos=diskjet.Adiabatic()),
                             timestepping=diskjet.TimeStepping(block=True, max_levels=6), pieces=[skimmer])
    sim.initialise()
    sorts = []
    sort = sim.reorder

    def counted():
        sorts.append(sim.time_code)
        return sort()

    sim.reorder = counted
    for _ in range(2):
        sim.step()
    return sim, skimmer, len(sorts)


def test_block_steps_after_a_removal_walk_the_survivors_last_order_with_the_same_forces():
    sim, skimmer, sorts = skimmed_blob(resort=False)
    again, resorted, sorts_again = skimmed_blob(resort=True)
    assert skimmer.events == resorted.events >= 10  # removals inside the cycles (several substeps each)
    assert sorts < sorts_again  # no sort after a removal: the tree is built on the survivors' last keys
    assert sim.tree.count[0] == sim.n  # the tree of the last substep holds every particle left
    assert sim.n == again.n and sim.steps_taken == again.steps_taken
    by_id, again_by_id = np.argsort(sim.state["ids"]), np.argsort(again.state["ids"])
    assert np.array_equal(sim.state["ids"][by_id], again.state["ids"][again_by_id])
    # the same pairs summed in another order: round-off, at most 6e-13 relative after the 12 substeps
    # (velocities; 5e-14 positions, 1e-15 densities); a neighbour lost or counted twice would be 1e-3 and more
    for name in ("position", "velocity", "internal_energy", "smoothing_length", "density"):
        values, other = sim.state[name][by_id], again.state[name][again_by_id]
        assert np.allclose(values, other, rtol=1e-10, atol=1e-14 * np.abs(other).max()), name


def test_morton_order_is_none_for_sorted_keys_else_the_stable_sort():
    rng = np.random.default_rng(5)
    pos = rng.standard_normal((500, 3))
    pos[7] = pos[3]  # equal keys: the stable sort keeps their order
    order, keys = sort_order(pos)
    again, same = morton_order(pos)
    assert np.array_equal(again, order) and np.array_equal(same, keys)
    in_order, sorted_keys = morton_order(pos[order])
    assert in_order is None and np.array_equal(sorted_keys, keys)

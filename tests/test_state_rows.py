"""Rows of the state moved and taken away: ``Simulation.reorder`` and ``Simulation.remove_particles``.

The Morton reorder permutes whole rows through an (N, 3) work array in
small runs, and a column at a time through N values (a third of the memory)
in large ones; removal copies the runs between a few removed rows, or takes
the rows kept when there are many.  Either way every state array after the
operation must equal numpy's indexing of the array before, to the bit.
"""
import numpy as np
import pytest

import diskjet.simulation
from diskjet.core import integrate as core_integrate
from diskjet.core.tree import morton_order, sort_order
from diskjet.scenes import load_scene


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


@pytest.mark.parametrize("row_bytes", [diskjet.simulation.ROW_PERMUTATION_BYTES, 0])
@pytest.mark.parametrize("n_removed", [1, 5, 200])
def test_removal_from_a_sorted_state_equals_removal_then_reorder(monkeypatch, row_bytes, n_removed):
    monkeypatch.setattr(diskjet.simulation, "ROW_PERMUTATION_BYTES", row_bytes)
    sim = load_scene("uniform_box", overrides=["n_side=8", "jitter=0.3"]).build()
    sim.step()
    assert sim.sort_keys is not None  # the hydro pass sorted it
    s = sim.state
    # particles moved since the sort: the survivors' Morton order is not their order
    s["position"][:] += 0.02 * np.random.default_rng(11).standard_normal(s["position"].shape)
    remove = np.zeros(sim.n, dtype=bool)
    remove[np.random.default_rng(n_removed).choice(sim.n, n_removed, replace=False)] = True
    before = {name: s[name][~remove].copy() for name in s}
    order, keys = sort_order(before["position"])
    assert not np.array_equal(order, np.arange(order.size))
    sim.remove_particles(remove)
    assert sim.n == remove.size - remove.sum()
    for name, values in before.items():
        assert s[name].flags.c_contiguous and np.array_equal(s[name], values[order]), name
    assert np.array_equal(sim.sort_keys, keys)
    after = {name: s[name].copy() for name in s}
    assert np.array_equal(sim.reorder(), keys)  # already in order: nothing moves
    for name, values in after.items():
        assert np.array_equal(s[name], values), name
    sim.step()  # the next step runs on the smaller state (its arrays views of the first rows)


def test_morton_order_is_none_for_sorted_keys_else_the_stable_sort():
    rng = np.random.default_rng(5)
    pos = rng.standard_normal((500, 3))
    pos[7] = pos[3]  # equal keys: the stable sort keeps their order
    order, keys = sort_order(pos)
    again, same = morton_order(pos)
    assert np.array_equal(again, order) and np.array_equal(same, keys)
    in_order, sorted_keys = morton_order(pos[order])
    assert in_order is None and np.array_equal(sorted_keys, keys)

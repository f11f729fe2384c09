"""Property-based tests: the scene parser, the tree and the kernels hold their invariants for any input.

Kept quick (``max_examples`` small, no deadline): each property costs well
under a second once the compiled functions are loaded.
"""
import math
import os
import tomllib

import astropy.units as u
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from diskjet.core import kernels, tree
from diskjet.scenes import SCENES, scene_from_document
from diskjet.scenes.registry import RENAMED_RUN_KEYS, RUN_PARAMETERS, TOP_LEVEL_KEYS

# DISKJET_HYPOTHESIS_EXAMPLES=2000 searches deeper (docs/reliability.md)
QUICK = settings(max_examples=int(os.environ.get("DISKJET_HYPOTHESIS_EXAMPLES", 40)), deadline=None,
                 suppress_health_check=[HealthCheck.too_slow])

# ------------------------------------------------------------------ scene parser
finite = st.floats(allow_nan=False, allow_infinity=False, width=64)


@st.composite
def disk_documents(draw):
    """Valid accretion-disk scene documents with random values."""
    # the radii come together: the ionised inner disk (1.6 inner_radius by default) must lie beyond the
    # accretion radius (0.5 AU) and within outer_radius, which the scene checks when it is loaded
    r_in = draw(st.floats(0.35, 10.0))
    radii = {"inner_radius": f"{r_in!r} AU", "outer_radius": f"{r_in * draw(st.floats(1.7, 20.0))!r} AU"}
    params = {
        "aspect_ratio": draw(st.floats(1e-3, 0.5)),
        "magnetisation": draw(finite.filter(lambda x: abs(x) < 1e6)),
        "field_strength": f"{draw(st.floats(-100, 100))!r} mG",
        "n_particles": draw(st.integers(100, 10 ** 6)),
        "seed": draw(st.integers(-(2 ** 31), 2 ** 31)),
        "alpha_ss": draw(st.floats(0.0, 1.0)),
    }
    keys = draw(st.lists(st.sampled_from(sorted(params)), unique=True))
    run = {"t_end": f"{draw(st.floats(1e-6, 1e6))!r} yr", "n_snapshots": draw(st.integers(1, 1000))}
    chosen = {k: params[k] for k in keys}
    if draw(st.booleans()):
        chosen.update(radii)
    return {"scene": "accretion_disk", "title": draw(st.text(max_size=20)), "parameters": chosen, "run": run}


@QUICK
@given(disk_documents())
def test_resolved_scene_text_parses_back_to_the_same_scene(document):
    first = scene_from_document(document)
    text = first.resolved_text()
    again = scene_from_document(tomllib.loads(text))
    assert again.resolved_text() == text
    assert again.title == first.title
    for table in ("parameters", "run"):
        for name, value in getattr(first, table).items():
            other = getattr(again, table)[name]
            if isinstance(value, u.Quantity):  # the same number in the same unit, not only an equal quantity
                assert other.unit == value.unit and np.array_equal(other.value, value.value), name
            else:
                assert other == value, name


def _bad_value(draw, parameter):
    # a value of the wrong kind for the declared parameter
    kind = parameter.kind
    if kind == "integer":
        return draw(st.one_of(st.text(min_size=1), st.floats(0.1, 0.9), st.booleans()))
    if kind == "number":
        return draw(st.one_of(st.text(min_size=1), st.booleans(), st.just(math.nan), st.just(math.inf)))
    if kind == "boolean":
        return draw(st.one_of(st.integers(), st.text()))
    if kind == "choice":
        return draw(st.text(min_size=1).filter(lambda t: t not in parameter.choices))
    if kind == "string":
        return draw(st.integers())
    # a physical kind: a plain number, or a quantity of another kind
    return draw(st.one_of(finite, st.sampled_from(["1 kg s", "3 furlongs", "abc", "1 AU/kg"])))


@st.composite
def bad_parameters(draw):
    name = draw(st.sampled_from(sorted(SCENES)))
    spec = SCENES[name]
    candidates = [p for p in spec.parameters if p.kind != "vector"]
    parameter = draw(st.sampled_from(candidates))
    value = _bad_value(draw, parameter)
    return name, parameter, value


@QUICK
@given(bad_parameters())
def test_a_wrong_value_is_refused_naming_the_parameter(case):
    name, parameter, value = case
    with pytest.raises(ValueError) as info:
        scene_from_document({"scene": name, "parameters": {parameter.name: value}})
    assert parameter.name in str(info.value)


@QUICK
@given(st.sampled_from(sorted(SCENES)), st.text(min_size=1, max_size=12).filter(str.isidentifier))
def test_unknown_keys_are_refused_by_name(name, key):
    declared = {p.name for p in SCENES[name].parameters}
    if key not in declared:
        with pytest.raises(ValueError, match="no parameter"):
            scene_from_document({"scene": name, "parameters": {key: 1}})
    if key not in {p.name for p in RUN_PARAMETERS} | set(RENAMED_RUN_KEYS):
        with pytest.raises(ValueError, match="no parameter"):
            scene_from_document({"scene": name, "run": {key: 1}})
    if key not in TOP_LEVEL_KEYS:
        with pytest.raises(ValueError, match="unknown key"):
            scene_from_document({"scene": name, key: 1})


toml_values = st.recursive(
    st.one_of(st.booleans(), st.integers(-10 ** 6, 10 ** 6), st.floats(), st.text(max_size=10),
              st.sampled_from(["1 AU", "-1 AU", "1 kg", "nan AU", "0 G", "1e300 solMass", ""])),
    lambda children: st.one_of(st.lists(children, max_size=3),
                               st.dictionaries(st.text(max_size=8), children, max_size=3)),
    max_leaves=8)


@st.composite
def junk_documents(draw):
    keys = st.one_of(st.sampled_from(TOP_LEVEL_KEYS), st.text(max_size=8))
    document = draw(st.dictionaries(keys, toml_values, max_size=4))
    if draw(st.booleans()):
        document["scene"] = draw(st.sampled_from(sorted(SCENES)))
    for table in ("parameters", "run", "units"):
        if draw(st.booleans()):
            name = document.get("scene")
            spec = SCENES.get(name if isinstance(name, str) else "", SCENES["accretion_disk"])
            names = [p.name for p in spec.parameters] if table == "parameters" else (
                [p.name for p in RUN_PARAMETERS] if table == "run" else ["length", "mass", "time"])
            document[table] = draw(st.dictionaries(st.sampled_from(names), toml_values, max_size=3))
    return document


@QUICK
@given(junk_documents())
def test_any_document_is_accepted_or_refused_with_a_value_error(document):
    # a scene document is either valid or refused with ValueError (never TypeError, KeyError, a crash ...)
    try:
        scene_from_document(document)
    except ValueError as error:
        assert str(error)


# ------------------------------------------------------------------ tree
@st.composite
def point_sets(draw):
    n = draw(st.integers(1, 400))
    seed = draw(st.integers(0, 2 ** 32 - 1))
    rng = np.random.default_rng(seed)
    shape = draw(st.sampled_from(["uniform", "clustered", "flat", "duplicates"]))
    if shape == "uniform":
        pos = rng.random((n, 3))
    elif shape == "clustered":
        pos = rng.standard_normal((n, 3)) * 10.0 ** rng.uniform(-6, 0, (n, 1))
    elif shape == "flat":
        pos = np.column_stack([rng.random(n), rng.random(n), np.zeros(n)])
    else:
        pos = rng.random((max(1, n // 4), 3))[rng.integers(0, max(1, n // 4), n)]
    scale = 10.0 ** draw(st.integers(-8, 8))
    return pos * scale + draw(hnp.arrays(np.float64, 3, elements=st.floats(-1e3, 1e3))) * scale


@QUICK
@given(point_sets(), st.integers(1, 40))
def test_tree_nodes_partition_and_bound_the_particles(pos, leaf_size):
    order, keys = tree.sort_order(pos)
    pos = np.ascontiguousarray(pos[order])
    radii = np.full(len(pos), 0.0)
    t = tree.Tree(pos, radii, np.zeros(3), leaf_size=leaf_size, keys=keys)
    n = len(pos)
    assert t.start[0] == 0 and t.count[0] == n and t.next[0] == t.n_nodes
    # the leaves, in order, cover 0..n-1 exactly once
    covered = np.concatenate([np.arange(t.start[k], t.start[k] + t.count[k]) for k in t.leaves])
    assert np.array_equal(covered, np.arange(n))
    for k in range(t.n_nodes):
        members = pos[t.start[k]:t.start[k] + t.count[k]]
        assert np.all(members >= t.lower[k]) and np.all(members <= t.upper[k])
        if t.next[k] == k + 1:  # a leaf: small, or keys that cannot be split
            assert t.count[k] <= leaf_size or keys[t.start[k]] == keys[t.start[k] + t.count[k] - 1]
        else:  # children tile the parent's range
            child, end = k + 1, t.start[k]
            while child < t.next[k]:
                assert t.start[child] == end
                end += t.count[child]
                child = t.next[child]
            assert end == t.start[k] + t.count[k]


@QUICK
@given(point_sets(), st.floats(0.0, 0.5), st.booleans())
def test_tree_gather_equals_brute_force(pos, reach, periodic):
    span = float(np.ptp(pos, axis=0).max()) or 1.0
    period = np.zeros(3)
    if periodic:
        lower = pos.min(axis=0)
        period = np.full(3, span * 1.01)
        pos = lower + (pos - lower) % period
        reach = min(reach, 0.45)
    order, keys = tree.sort_order(pos)
    pos = np.ascontiguousarray(pos[order])
    radius = reach * span
    t = tree.Tree(pos, np.full(len(pos), radius), period, leaf_size=8, keys=keys)
    idx = np.empty(len(pos), dtype=np.int64)
    r2 = np.empty(len(pos))
    for i in np.unique(np.linspace(0, len(pos) - 1, 5).astype(int)):
        found = tree.gather(i, radius, pos, t.start, t.count, t.next, t.lower, t.upper, t.period, idx, r2)
        d = pos - pos[i]
        for k in range(3):
            if period[k] > 0:
                d[:, k] -= period[k] * np.round(d[:, k] / period[k])
        dist2 = (d ** 2).sum(axis=1)
        expected = set(np.nonzero(dist2 < radius ** 2)[0])
        got = set(idx[:found])
        # pairs within round-off of the radius may fall either way
        edge = set(np.nonzero(np.abs(dist2 - radius ** 2) <= 1e-12 * max(radius ** 2, 1e-300))[0])
        assert got - edge == expected - edge


# ------------------------------------------------------------------ kernels
kernel_ids = st.sampled_from(sorted(kernels.KERNEL_IDS.values()))


@QUICK
@given(kernel_ids, st.floats(0.0, 4.0), st.floats(0.0, 4.0), st.floats(1e-6, 1e6))
def test_kernel_positive_compact_monotone_and_scale_free(kernel, q1, q2, h):
    support = kernels.SUPPORT[kernel]
    lo, hi = min(q1, q2), max(q1, q2)
    w_lo, w_hi = kernels.kernel_w(kernel, lo * h, h), kernels.kernel_w(kernel, hi * h, h)
    assert w_lo >= 0.0 and w_hi >= 0.0
    assert w_lo >= w_hi * (1 - 1e-12)
    if hi >= support:
        assert w_hi == 0.0 and kernels.kernel_dwdr(kernel, hi * h, h) == 0.0
    # W(r, h) = W(r/h, 1) / h^3
    assert math.isclose(w_lo * h ** 3, kernels.kernel_w(kernel, lo, 1.0), rel_tol=1e-12, abs_tol=1e-300)


@QUICK
@given(kernel_ids, st.floats(0.0, 3.0), st.floats(1e-4, 1e4))
def test_kernel_h_derivative_identity(kernel, q, h):
    # dW/dh = -(3 W + r dW/dr) / h for any W = f(r/h) / h^3
    r = q * h
    w, dwdh, dwdr = kernels.kernel_w_dwdh_dwdr(kernel, r, h)
    scale = kernels.kernel_w(kernel, 0.0, h) / h
    assert abs(dwdh + (3.0 * w + r * dwdr) / h) <= 1e-12 * scale

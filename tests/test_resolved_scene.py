"""The resolved scene file holds the whole scene: reading it back gives the same scene, and the same run.

``Scene.resolved_text()`` is the ``scene.toml`` of a run's output directory,
the ``scene_resolved`` attribute of its files and the scene of its
checkpoints.  It must hold every parameter (defaults included), the units and
every ``[run]`` setting, so that a change of a default later cannot change
what the file repeats.  "The same" here is exact: the same number in the same
unit, the same code-unit floats, the same bits of a run.
"""
import tomllib

import astropy.units as u
import numpy as np
import pytest

from diskjet.io.snapshots import open_snapshots
from diskjet.parameters import PLAIN_KINDS, to_code_values
from diskjet.run import run_scene
from diskjet.scenes import RUN_PARAMETERS, SCENES, load_scene, make_scene


def assert_same_value(a, b, name):
    if isinstance(a, u.Quantity):  # the same number in the same unit, not only an equal quantity
        assert isinstance(b, u.Quantity) and b.unit == a.unit and b.unit.to_string() == a.unit.to_string(), name
        assert np.array_equal(a.value, b.value), name
    else:
        assert type(a) is type(b) and a == b, name


def assert_same_scene(first, again):
    assert again.name == first.name and again.title == first.title
    assert again.parameters.keys() == first.parameters.keys() and again.run.keys() == first.run.keys()
    for name in first.parameters:
        assert_same_value(first.parameters[name], again.parameters[name], f"parameters.{name}")
    for name in first.run:
        assert_same_value(first.run[name], again.run[name], f"run.{name}")
    assert again.units.to_dict() == first.units.to_dict() and again.units.G == first.units.G
    for kind in ("length", "mass", "time", "velocity", "density", "magnetic_field", "charge_to_mass"):
        assert again.units.unit(kind).to_string() == first.units.unit(kind).to_string(), kind
    # and the builder sees the same code-unit floats
    code_first = vars(to_code_values(first.spec.parameters, first.parameters, first.units))
    code_again = vars(to_code_values(again.spec.parameters, again.parameters, again.units))
    assert code_first.keys() == code_again.keys()
    for name, value in code_first.items():  # vector parameters (star_velocity) are arrays
        assert np.array_equal(np.asarray(value, dtype=object), np.asarray(code_again[name], dtype=object)), name


def written(scene, tmp_path):
    path = tmp_path / "scene.toml"
    path.write_text(scene.resolved_text(), encoding="utf-8")
    return path


@pytest.mark.parametrize("name", sorted(SCENES))
def test_every_built_in_scene_is_written_in_full_and_reads_back_the_same(name, tmp_path):
    scene = load_scene(name)
    document = tomllib.loads(scene.resolved_text())
    # every parameter, [run] setting and base unit is in the file, not only what was given (nothing here)
    assert set(document["parameters"]) == {p.name for p in SCENES[name].parameters
                                          if scene.parameters[p.name] is not None}
    assert set(document["run"]) == {p.name for p in RUN_PARAMETERS if scene.run[p.name] is not None}
    assert {"length", "mass", "magnetic_field"} <= set(document["units"])
    assert ("time" in document["units"]) == (not scene.units.time_from_G)
    for p in SCENES[name].parameters:  # quantities as quantity strings, as a scene file holds them
        if p.kind not in PLAIN_KINDS and scene.parameters[p.name] is not None:
            assert isinstance(document["parameters"][p.name], str), p.name
    again = load_scene(written(scene, tmp_path))
    assert_same_scene(scene, again)
    assert again.resolved_text() == scene.resolved_text()


def test_given_values_units_and_overrides_are_kept_exactly(tmp_path):
    scene = make_scene("accretion_disk", disk_mass=0.1 / 3 * u.solMass, field_strength=-2.5e-4 * u.G,
                       inner_radius=(1 / 3) * u.AU, t_end=0.7 * u.yr, title="a disk \U0001F680",
                       units={"length": "10 AU", "mass": "0.5 solMass", "magnetic_field": "1 mG"},
                       run={"block": True, "limiter_levels": 3, "max_step": 1e-3 * u.yr, "threads": 1})
    again = load_scene(written(scene, tmp_path))
    assert_same_scene(scene, again)
    assert again.parameters["field_strength"].unit == u.G and again.run["threads"] == 1
    # --set overrides are folded in, and an explicit time unit (G != 1) is kept
    scene = load_scene("sedov", overrides=["n_side=8", 'run.t_end="0.01 s"', 'units.time="2 s"', "run.courant=0.2"])
    again = load_scene(written(scene, tmp_path))
    assert_same_scene(scene, again)
    assert again.run["courant"] == 0.2 and not again.units.time_from_G


def test_a_run_from_the_written_scene_file_repeats_the_run(tmp_path):
    # a tiny shock tube: the run of OUTDIR/scene.toml, with no overrides, gives the same bits
    overrides = ["n_x=12", "n_yz=16", 'run.t_end="0.02 s"', "run.n_snapshots=2", "gamma=1.6", 'left_pressure="2 Ba"']
    first = run_scene(load_scene("shock_tube", overrides=overrides), tmp_path / "first", progress=False,
                      handle_signals=False)
    again = run_scene(load_scene(tmp_path / "first" / "scene.toml"), tmp_path / "again", progress=False,
                      handle_signals=False)
    assert first.simulation.steps_taken == again.simulation.steps_taken > 0
    a, b = open_snapshots(first.snapshots), open_snapshots(again.snapshots)
    assert a.sizes == b.sizes and a.sizes["snapshot"] == 3
    for name in list(a.data_vars) + ["time"]:
        assert np.array_equal(a[name].values, b[name].values, equal_nan=True), name
    assert a.attrs["scene_resolved"] == (tmp_path / "first" / "scene.toml").read_text(encoding="utf-8")


def test_a_checkpoint_with_its_scene_rebuilds_the_simulation(tmp_path):
    # the checkpoint holds the resolved scene: the rebuilt simulation continues to the same bits
    from diskjet import from_checkpoint

    scene = load_scene("shock_tube", overrides=["n_x=12", "n_yz=16", "gamma=1.6"])
    sim = scene.build()
    sim.step()
    sim.save_checkpoint(tmp_path / "c.npz", scene_text=scene.resolved_text())
    restored = from_checkpoint(tmp_path / "c.npz")
    for s in (sim, restored):
        s.step()
        s.step()
    assert restored.steps_taken == sim.steps_taken == 3
    for name, values in sim.state.items():
        assert np.array_equal(values, restored.state[name], equal_nan=True), name
    sim.save_checkpoint(tmp_path / "bare.npz")
    with pytest.raises(ValueError, match="holds no scene"):
        from_checkpoint(tmp_path / "bare.npz")

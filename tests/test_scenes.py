"""Scene files: validation, suggestions for typos, overrides, defaults documented."""
import astropy.units as u
import numpy as np
import pytest

from diskjet.parameters import PLAIN_KINDS, Parameter, Piece, resolve, to_code_values
from diskjet.scenes import SCENES, RUN_PARAMETERS, load_scene
import diskjet


def write(tmp_path, text):
    path = tmp_path / "scene.toml"
    path.write_text(text)
    return path


def test_scene_file_round_trip(tmp_path):
    path = write(tmp_path, '''
scene = "shock_tube"
title = "my Sod"
[parameters]
left_density = "2 g/cm3"
n_x = 16
[run]
t_end = "0.05 s"
n_snapshots = 3
''')
    scene = load_scene(path)
    assert scene.title == "my Sod" and scene.parameters["n_x"] == 16
    assert scene.parameters["left_density"] == 2 * u.g / u.cm ** 3
    assert scene.t_end == 0.05 * u.s and scene.run["n_snapshots"] == 3
    assert "left_density" in scene.text
    sim = scene.build()
    assert sim.n > 0


def test_unknown_key_suggests_the_closest(tmp_path):
    path = write(tmp_path, 'scene = "shock_tube"\n[parameters]\nleft_densty = "1 g/cm3"\n')
    with pytest.raises(ValueError, match="left_densty.*did you mean 'left_density'"):
        load_scene(path)
    with pytest.raises(ValueError, match="did you mean 'parameters'"):
        load_scene(write(tmp_path, 'scene = "shock_tube"\n[paramters]\nn_x = 3\n'))
    with pytest.raises(ValueError, match="did you mean 'shock_tube'"):
        load_scene(write(tmp_path, 'scene = "shocktube"\n'))


def test_wrong_unit_names_the_parameter(tmp_path):
    path = write(tmp_path, 'scene = "shock_tube"\n[parameters]\nhalf_length = "3 g"\n')
    with pytest.raises(diskjet.UnitError, match="half_length must be a length"):
        load_scene(path)
    with pytest.raises(ValueError, match="n_x must be at least 4"):
        load_scene("shock_tube", overrides=["n_x=2"])
    with pytest.raises(ValueError, match="not valid TOML"):
        load_scene(write(tmp_path, 'scene = "shock_tube"\n[parameters\n'))


def test_overrides_reach_parameters_and_run():
    scene = load_scene("sedov", overrides=["n_side=8", 'run.t_end="0.01 s"', 'energy="2 erg"'])
    assert scene.parameters["n_side"] == 8 and scene.t_end == 0.01 * u.s
    assert scene.parameters["energy"] == 2 * u.erg
    with pytest.raises(ValueError, match="did you mean 'n_side'"):
        load_scene("sedov", overrides=["nside=8"])


def test_every_declared_parameter_is_documented():
    for spec in SCENES.values():
        assert spec.doc
        for p in spec.parameters:
            assert p.doc, (spec.name, p.name)
            p.default_value()  # every default parses
    for p in RUN_PARAMETERS:
        assert p.doc


def test_piece_parameters_are_validated():
    class Demo(Piece):
        parameters = (Parameter("radius", "length", "1 AU", doc="a radius", minimum=0, strict=True),)

    assert Demo().radius == 1 * u.AU
    with pytest.raises(ValueError, match="Demo has no parameter 'radios'; did you mean 'radius'"):
        Demo(radios=1 * u.AU)
    with pytest.raises(ValueError, match="greater than 0"):
        Demo(radius=-1 * u.AU)
    with pytest.raises(diskjet.UnitError, match="radius"):
        Demo(radius=3 * u.M_sun)
    assert resolve(Demo.parameters, {}, "Demo") == {"radius": 1 * u.AU}


def test_run_table_declares_the_timestepping_parameters_once():
    # the same declarations (names, defaults, bounds) as diskjet.TimeStepping: one place for both
    run = {p.name: p for p in RUN_PARAMETERS}
    for p in diskjet.TimeStepping.parameters:
        assert run[p.name] is p
    scene = load_scene("shock_tube", overrides=["run.limiter_levels=3", "growth=1.5", 'run.min_step="1e-9 s"',
                                                "run.collapse_factor=50", "run.force=0.2", "run.block=true"])
    timestepping = scene.timestepping()
    assert (timestepping.limiter_levels, timestepping.growth, timestepping.collapse_factor) == (3, 1.5, 50.0)
    assert timestepping.min_step == 1e-9 * u.s and timestepping.force == 0.2 and timestepping.block
    # the defaults of a scene are those of TimeStepping()
    assert repr(load_scene("shock_tube").timestepping()) == repr(diskjet.TimeStepping())


@pytest.mark.parametrize("old, new, value", [("force_factor", "force", 0.125), ("block_steps", "block", True)])
def test_former_run_keys_are_read_with_a_warning_naming_the_new_one(tmp_path, old, new, value):
    text = f'scene = "shock_tube"\n[run]\n{old} = {str(value).lower()}\n'
    with pytest.warns(FutureWarning, match=f"{old} is now called {new}"):
        scene = load_scene(write(tmp_path, text))
    assert scene.run[new] == value and old not in scene.run
    assert getattr(scene.timestepping(), new) == value
    for override in (f"run.{old}={str(value).lower()}", f"{old}={str(value).lower()}"):
        with pytest.warns(FutureWarning, match=f"--set .*{old} is now called {new}"):
            assert load_scene("shock_tube", overrides=[override]).run[new] == value
    with pytest.raises(ValueError, match=f"both {old} .* and {new}"):
        load_scene(write(tmp_path, text + f"{new} = {str(value).lower()}\n"))


def test_former_run_keys_in_a_sweep_file_are_read_with_a_warning():
    from diskjet.sweep import parse_sweep

    with pytest.warns(FutureWarning, match="force_factor is now called force"):
        sweep = parse_sweep({"scene": "shock_tube", "set": {"n_x": 8},
                             "vary": {"run.force_factor": {"values": [0.1, 0.2]}}})
    assert sweep.parameters[0].key == "run.force"
    assert [sweep.scene(run).run["force"] for run in sweep.runs] == [0.1, 0.2]


def test_run_settings_that_exclude_each_other_fail_when_the_scene_is_read():
    with pytest.raises(ValueError, match=r"\[run\].*fixed_step.*choose one"):
        load_scene("shock_tube", overrides=["run.block=true", 'run.fixed_step="1e-3 s"'])


@pytest.mark.parametrize("name", sorted(SCENES))
def test_one_call_converts_every_value_of_a_scene_to_code_units(name):
    # the same numbers, to the bit, as one units.to_code per value with the declared kind and name
    scene = load_scene(name)
    code = to_code_values(scene.spec.parameters, scene.parameters, scene.units)
    assert set(vars(code)) == {p.name for p in scene.spec.parameters}
    for p in scene.spec.parameters:
        value = scene.parameters[p.name]
        if p.kind in PLAIN_KINDS or value is None:
            assert getattr(code, p.name) is value, p.name
        else:
            expected = scene.units.to_code(value, p.kind, p.name)
            if np.ndim(expected):  # a vector parameter (star_velocity): a float64 array
                assert np.array_equal(getattr(code, p.name), expected), p.name
            else:
                assert type(getattr(code, p.name)) is float and getattr(code, p.name) == expected, p.name


def test_code_values_name_the_parameter_of_a_wrong_dimension():
    declared = (Parameter("inner_radius", "length", "1 AU"),)
    with pytest.raises(diskjet.UnitError, match="inner_radius must be a length"):
        to_code_values(declared, {"inner_radius": 1 * u.solMass}, diskjet.UnitSystem(u.AU, u.solMass))

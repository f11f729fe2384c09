"""Scene files: validation, suggestions for typos, overrides, defaults documented."""
import astropy.units as u
import pytest

from diskjet.parameters import Parameter, Piece, resolve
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

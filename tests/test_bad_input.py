"""Bad input is refused with a message that names the parameter and what was expected; nothing on disk changes.

Three entries: scene files and ``--set`` through the ``diskjet`` command, the
Python API (pieces, Particles, Simulation), and the output directory.  Each
CLI case checks the exit status (2), the message, and that the output
directory was neither created nor changed.
"""
import os
import sys
import warnings
from pathlib import Path

import astropy.units as u
import numpy as np
import pytest

import diskjet
from diskjet.cli import main
from diskjet.run import run_scene
from diskjet.scenes import load_scene
from diskjet.units import UnitError

sys.path.insert(0, str(Path(__file__).parent))
from helpers import CGS  # noqa: E402

DISK = 'scene = "accretion_disk"\n'

#: id -> (scene file text, fragments the message must contain)
SCENE_FILES = {
    "wrong-unit": (DISK + '[parameters]\ninner_radius = "1 kg"\n', ["inner_radius", "must be a length", "kg"]),
    "plain-number-for-quantity": (DISK + "[parameters]\ninner_radius = 1\n",
                                  ["inner_radius", "units of length", "plain number 1"]),
    "plain-number-t_end": (DISK + "[run]\nt_end = 5\n", ["run.t_end", "units of time"]),
    "unparsable-unit": (DISK + '[parameters]\ninner_radius = "1 furlongs"\n', ["inner_radius", "cannot parse"]),
    "unit-without-number": (DISK + '[parameters]\ninner_radius = "AU"\n', ["inner_radius", "number and a unit"]),
    "negative": (DISK + '[parameters]\ndisk_mass = "-0.01 solMass"\n', ["disk_mass", "greater than 0"]),
    "zero": (DISK + '[parameters]\nstar_mass = "0 solMass"\n', ["star_mass", "greater than 0"]),
    "negative-t_end": (DISK + '[run]\nt_end = "-1 yr"\n', ["run.t_end", "greater than 0"]),
    "nan-number": (DISK + "[parameters]\naspect_ratio = nan\n", ["aspect_ratio", "finite number"]),
    "inf-number": (DISK + "[parameters]\naspect_ratio = inf\n", ["aspect_ratio", "finite number"]),
    "nan-quantity": (DISK + '[parameters]\ndisk_mass = "nan solMass"\n', ["disk_mass", "non-finite"]),
    "inf-quantity": (DISK + '[parameters]\nouter_radius = "inf AU"\n', ["outer_radius", "non-finite"]),
    "nan-courant": ('scene = "sedov"\n[run]\ncourant = nan\n', ["run.courant", "finite number"]),
    "r_in-above-r_out": (DISK + '[parameters]\ninner_radius = "5 AU"\n', ["inner_radius", "below outer_radius"]),
    "r_in-equal-r_out": (DISK + '[parameters]\ninner_radius = "4 AU"\n', ["inner_radius", "below outer_radius"]),
    "too-few-particles-for-kernel": ('scene = "uniform_box"\n[parameters]\nn_side = 3\n',
                                     ["needs at least 58 particles", "got 27"]),
    "kernel-wider-than-box": ('scene = "uniform_box"\n[parameters]\nn_side = 4\n', ["periodic box"]),
    "aspect-ratio-one": (DISK + "[parameters]\naspect_ratio = 1.0\n", ["aspect_ratio", "(1.0)", "below 1"]),
    "aspect-ratio-five": (DISK + "[parameters]\naspect_ratio = 5\n", ["aspect_ratio", "(5", "below 1"]),
    "jet-slabs-reversed": (DISK + '[parameters]\njet_slab_lower = "30 AU"\n',
                           ["jet_slab_lower", "30", "must be below jet_slab_upper", "20"]),
    "jet-slabs-empty": (DISK + '[parameters]\njet_slab_lower = "20 AU"\n',
                        ["jet_slab_lower", "must be below jet_slab_upper"]),
    "jet-slabs-at-escape-radius": (DISK + '[parameters]\njet_slab_lower = "40 AU"\njet_slab_upper = "50 AU"\n',
                                   ["jet_slab_lower", "40", "must be below escape_radius"]),
    "jet-slabs-beyond-escape-radius": (DISK + '[parameters]\nescape_radius = "8 AU"\n',
                                       ["jet_slab_lower", "10", "must be below escape_radius", "8"]),
    "zero-accretion-window": (DISK + '[parameters]\naccretion_window = "0 yr"\n',
                              ["accretion_window", "greater than 0"]),
    "negative-accretion-window": (DISK + '[parameters]\naccretion_window = "-0.5 yr"\n',
                                  ["accretion_window", "greater than 0"]),
    "accretion-window-not-a-time": (DISK + '[parameters]\naccretion_window = "5"\n',
                                    ["accretion_window", "time"]),
    "below-declared-minimum": (DISK + "[parameters]\nn_particles = 10\n", ["n_particles", "at least 100"]),
    "misspelt-top-level-key": ('scen = "accretion_disk"\n', ["'scen'", "did you mean 'scene'"]),
    "misspelt-table": (DISK + '[paramters]\ninner_radius = "1 AU"\n', ["'paramters'", "did you mean 'parameters'"]),
    "misspelt-parameter": (DISK + '[parameters]\ninner_raduis = "1 AU"\n', ["'inner_raduis'", "'inner_radius'"]),
    "misspelt-run-key": (DISK + '[run]\nt_ned = "1 yr"\n', ["'t_ned'", "did you mean 't_end'"]),
    "misspelt-unit-key": (DISK + '[units]\nlenght = "1 AU"\n', ["'lenght'", "did you mean 'length'"]),
    "unknown-scene": ('scene = "acretion_disk"\n', ["unknown scene", "did you mean 'accretion_disk'"]),
    "no-scene": ('title = "x"\n', ["must name its scene"]),
    "empty-file": ("", ["must name its scene"]),
    "wrong-unit-system": (DISK + '[units]\nlength = "1 kg"\n', ["length", "must be a length"]),
    "string-for-integer": (DISK + '[parameters]\nn_particles = "many"\n', ["n_particles", "must be an integer"]),
    "float-for-integer": (DISK + "[parameters]\nn_particles = 1.5\n", ["n_particles", "must be an integer"]),
    "string-for-seed": (DISK + '[parameters]\nseed = "1"\n', ["seed", "must be an integer"]),
    "boolean-for-quantity": (DISK + "[parameters]\nfield_strength = true\n", ["field_strength", "magnetic field"]),
    "length-for-field": (DISK + '[parameters]\nfield_strength = "1 AU"\n', ["field_strength", "magnetic field"]),
    "list-for-quantity": (DISK + '[parameters]\ninner_radius = ["1 AU"]\n', ["inner_radius", "got list"]),
    "table-for-quantity": (DISK + "[parameters.inner_radius]\nvalue = 1\n", ["inner_radius", "got dict"]),
    "date-for-quantity": (DISK + "[parameters]\ninner_radius = 1979-05-27\n", ["inner_radius", "got date"]),
    "scalar-for-table": (DISK + "parameters = 5\n", ["[parameters] must be a table"]),
    "number-for-scene-name": ("scene = 3\n", ["scene must be the name", "got 3"]),
    "number-for-title": ('scene = "sedov"\ntitle = 5\n', ["title must be a string"]),
    "unknown-choice": ('scene = "sedov"\n[parameters]\nkernel = "wendland"\n', ["kernel", "did you mean"]),
    "zero-threads": ('scene = "sedov"\n[run]\nthreads = 0\n', ["run.threads", "at least 1"]),
    "zero-snapshots": ('scene = "sedov"\n[run]\nn_snapshots = 0\n', ["run.n_snapshots", "at least 1"]),
    "unbound-orbit": ('scene = "kepler"\n[parameters]\neccentricity = 1.0\n', ["eccentricity", "below 1"]),
    "field-anchored-outside-the-disk": (DISK + '[parameters]\nionised_radius = "5 AU"\n',
                                        ["ionised_radius (5.0 AU)", "beyond outer_radius (4.0 AU)",
                                         "anchored outside the disk"]),
    "field-anchored-inside-the-sink": (DISK + '[parameters]\naccretion_radius = "1.2 AU"\nionised_radius = "1.1 AU"\n',
                                       ["ionised_radius (1.1 AU)", "beyond accretion_radius (1.2 AU)"]),
    "two-component-star-velocity": (DISK + '[parameters]\nstar_velocity = "[1.0, 2.0] km / s"\n',
                                    ["star_velocity", "three components", "[1. 2.] km / s"]),
    "length-for-star-velocity": (DISK + '[parameters]\nstar_velocity = "[1.0, 0.0, 0.0] AU"\n',
                                 ["star_velocity", "must be a velocity"]),
    "unknown-field-centre": (DISK + '[parameters]\nfield_centre = "star"\n',
                             ["field_centre", "'central_mass'", "'origin'", "'star'"]),
    "malformed-toml-value": ("scene = \n", ["not valid TOML", "line 1"]),
    "malformed-toml-table": (DISK + "[parameters\n", ["not valid TOML", "line 2"]),
    "duplicate-key": (DISK + DISK, ["not valid TOML"]),
}


def run_cli(args, capsys):
    status = main(args)
    return status, capsys.readouterr().err


@pytest.mark.parametrize("case", list(SCENE_FILES))
def test_bad_scene_file(tmp_path, capsys, case):
    text, fragments = SCENE_FILES[case]
    scene = tmp_path / "scene.toml"
    scene.write_text(text)
    out = tmp_path / "out"
    status, err = run_cli(["run", str(scene), "-o", str(out), "-q"], capsys)
    assert status == 2, err
    for fragment in fragments:
        assert fragment in err, (fragment, err)
    assert "Traceback" not in err and not out.exists()


#: id -> (--set arguments, fragments)
OVERRIDES = {
    "no-equals-sign": (["n_side"], ["key=value", "'n_side'"]),
    "unknown-table": (["paramters.n_side=8"], ["unknown table", "'paramters'"]),
    "unknown-name": (["n_sid=8"], ["'n_sid'", "did you mean 'n_side'"]),
    "plain-number-for-time": (["run.t_end=1"], ["run.t_end", "units of time"]),
    "wrong-unit": (['run.t_end="1 cm"'], ["run.t_end", "must be a time"]),
}


@pytest.mark.parametrize("case", list(OVERRIDES))
def test_bad_override(tmp_path, capsys, case):
    sets, fragments = OVERRIDES[case]
    out = tmp_path / "out"
    status, err = run_cli(["run", "sedov", "-o", str(out), "-q"] + sum([["--set", s] for s in sets], []), capsys)
    assert status == 2, err
    for fragment in fragments:
        assert fragment in err, (fragment, err)
    assert not out.exists()


def test_a_disk_thicker_than_it_is_wide_is_refused_before_the_run(tmp_path, capsys):
    # aspect_ratio = 5 used to run 108 steps and fail with NaNs
    out = tmp_path / "out"
    status, err = run_cli(["run", "accretion_disk", "-o", str(out), "-q", "--set", "aspect_ratio=5"], capsys)
    assert status == 2, err
    assert "aspect_ratio (5" in err and "below 1" in err and "Traceback" not in err
    assert not out.exists()


def test_a_thick_disk_is_warned_about_and_a_thin_one_is_not():
    with pytest.warns(UserWarning, match=r"aspect_ratio \(0.6\) makes a thick disk: pressure carries 99%"):
        load_scene("accretion_disk", overrides=["aspect_ratio=0.6"])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_scene("accretion_disk", overrides=["aspect_ratio=0.3"])
        load_scene("accretion_disk", overrides=['escape_radius="20 AU"'])  # slabs up to the escape radius


def test_jet_slabs_beyond_the_escape_radius_are_warned_about():
    with pytest.warns(UserWarning, match=r"jet_slab_upper \(50.0 AU\) lies beyond escape_radius \(40.0 AU\)"):
        load_scene("accretion_disk", overrides=['jet_slab_upper="50 AU"'])


def test_missing_scene_file(tmp_path, capsys):
    status, err = run_cli(["run", str(tmp_path / "nowhere.toml"), "-o", str(tmp_path / "out")], capsys)
    assert status == 2 and "does not exist" in err and "nowhere.toml" in err
    assert not (tmp_path / "out").exists()


def test_unreadable_scene_file(tmp_path, capsys):
    folder = tmp_path / "folder.toml"  # a directory where a file is expected: unreadable for every user
    folder.mkdir()
    status, err = run_cli(["run", str(folder), "-o", str(tmp_path / "out")], capsys)
    assert status == 2 and "cannot be read" in err and "folder.toml" in err


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0, reason="file modes do not bind root")
def test_scene_file_without_read_permission(tmp_path, capsys):
    scene = tmp_path / "secret.toml"
    scene.write_text('scene = "sedov"\n')
    scene.chmod(0)
    status, err = run_cli(["run", str(scene), "-o", str(tmp_path / "out")], capsys)
    assert status == 2 and "cannot be read" in err


def test_scene_file_that_is_not_text(tmp_path, capsys):
    scene = tmp_path / "binary.toml"
    scene.write_bytes(b"scene = \"sedov\"\n\xff\xfe\x00")
    status, err = run_cli(["run", str(scene), "-o", str(tmp_path / "out")], capsys)
    assert status == 2 and "not UTF-8" in err


def test_output_below_a_file(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    status, err = run_cli(["run", "sedov", "-o", str(blocker / "out"), "-q", "--set", "n_side=8"], capsys)
    assert status == 2 and "not a directory" in err
    assert blocker.read_text() == "not a directory"


def test_output_that_is_a_file(tmp_path, capsys):
    target = tmp_path / "out"
    target.write_text("keep me")
    status, err = run_cli(["run", "sedov", "-o", str(target), "-q", "--set", "n_side=8"], capsys)
    assert status == 2 and "not a directory" in err and target.read_text() == "keep me"


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0, reason="file modes do not bind root")
def test_unwritable_output_directory(tmp_path, capsys):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o555)
    try:
        status, err = run_cli(["run", "sedov", "-o", str(locked / "out"), "-q", "--set", "n_side=8"], capsys)
    finally:
        locked.chmod(0o755)
    assert status == 2 and "not writable" in err and not (locked / "out").exists()


@pytest.mark.skipif(not Path("/proc/self").exists(), reason="needs Linux /proc")
def test_output_directory_that_cannot_be_created(tmp_path, capsys):
    # /proc takes no new directories, not even from root: the run is refused before anything is written
    status, err = run_cli(["run", "sedov", "-o", "/proc/diskjet-output", "-q", "--set", "n_side=8"], capsys)
    assert status == 2 and "cannot write the output directory" in err


@pytest.mark.parametrize("name", ["snapshots.nc", "diagnostics.nc", "checkpoint.npz"])
def test_directory_of_another_run_is_refused(tmp_path, capsys, name):
    out = tmp_path / "run"
    out.mkdir()
    (out / name).write_bytes(b"precious")
    (out / "scene.toml").write_text("old scene")
    status, err = run_cli(["run", "sedov", "-o", str(out), "-q", "--set", "n_side=8"], capsys)
    assert status == 2 and "holds another run" in err and name in err and "--overwrite" in err
    assert (out / name).read_bytes() == b"precious" and (out / "scene.toml").read_text() == "old scene"
    assert sorted(p.name for p in out.iterdir()) == sorted([name, "scene.toml"])


def test_overwrite_replaces_every_file_of_the_old_run(tmp_path, capsys):
    out = tmp_path / "run"
    out.mkdir()
    for name in ("diagnostics.nc", "failure.json"):
        (out / name).write_text("stale")
    status, err = run_cli(["run", "sedov", "-o", str(out), "-q", "--overwrite", "--set", "n_side=8",
                           "--set", "run.n_snapshots=1", "--set", 'run.t_end="0.001 s"'], capsys)
    assert status == 0, err
    # sedov writes no diagnostics: the stale files of the previous run are gone
    assert not (out / "diagnostics.nc").exists() and not (out / "failure.json").exists()


def test_restart_with_scene_arguments_or_without_a_run(tmp_path, capsys):
    status, err = run_cli(["run", "sedov", "--restart", str(tmp_path)], capsys)
    assert status == 2 and "--restart OUTDIR continues a run" in err
    status, err = run_cli(["run", "--restart", str(tmp_path / "none")], capsys)
    assert status == 2 and "does not exist" in err


# ------------------------------------------------------------------ Python API
def small_particles(**given):
    pos = np.random.default_rng(0).random((100, 3))
    values = dict(position=pos * u.cm, velocity=np.zeros((100, 3)) * u.cm / u.s, mass=1 * u.g)
    values.update(given)
    return diskjet.Particles(**values, units=CGS)


def twins(*pairs):
    """small_particles' positions [cm] with the rows of each pair at one position (signed zeros: -0.0 == 0.0)."""
    pos = np.random.default_rng(0).random((100, 3))
    for a, b in pairs:
        pos[b] = pos[a]
    pos[40] = pos[41] = (0.5, 0.0, 0.25)
    pos[41, 1] = -0.0
    return pos * u.cm


def isothermal():
    return diskjet.Hydro(eos=diskjet.Isothermal(sound_speed=1 * u.cm / u.s))


#: id -> (callable, exception type, fragments)
API = {
    "particles-plain-position": (lambda: small_particles(position=np.zeros((100, 3))), UnitError,
                                 ["position", "units of length"]),
    "particles-wrong-velocity-unit": (lambda: small_particles(velocity=np.zeros((100, 3)) * u.kg), UnitError,
                                      ["velocity must be a velocity", "shape (100, 3)"]),
    "particles-wrong-shape": (lambda: small_particles(position=np.zeros((100, 2)) * u.cm), ValueError,
                              ["position", "(N, 3)"]),
    "particles-nan-position": (lambda: small_particles(position=np.full((100, 3), np.nan) * u.cm), ValueError,
                               ["position is not finite"]),
    "particles-negative-mass": (lambda: small_particles(mass=-1 * u.g), ValueError, ["mass must be positive"]),
    "particles-zero-mass": (lambda: small_particles(mass=0 * u.g), ValueError, ["mass must be positive"]),
    "particles-shared-position": (lambda: small_particles(position=twins((70, 3), (12, 90))), ValueError,
                                  ["particles 3 and 70 (and 2 more pairs) share the position", "distinct positions"]),
    "particles-signed-zero-twins": (lambda: small_particles(position=twins()), ValueError,
                                    ["particles 40 and 41 (and 0 more pairs) share the position"]),
    "particles-mass-shape": (lambda: small_particles(mass=np.ones(7) * u.g), ValueError, ["mass", "(100,)"]),
    "simulation-not-particles": (lambda: diskjet.Simulation({"position": 1}), TypeError, ["diskjet.Particles"]),
    "simulation-hydro-type": (lambda: diskjet.Simulation(small_particles(), hydro="sph"), TypeError,
                              ["hydro must be diskjet.Hydro"]),
    "simulation-negative-energy": (lambda: diskjet.Simulation(
        small_particles(internal_energy=-1 * u.erg / u.g), units=CGS,
        hydro=diskjet.Hydro(eos=diskjet.Adiabatic())), ValueError, ["internal_energy must be non-negative"]),
    "simulation-too-few-for-quintic": (lambda: diskjet.Simulation(small_particles(), hydro=diskjet.Hydro(
        eos=diskjet.Isothermal(sound_speed=1 * u.cm / u.s), kernel="quintic")), ValueError,
        ["quintic", "needs at least 114 particles", "got 100"]),
    "eos-plain-number": (lambda: diskjet.Isothermal(sound_speed=1), UnitError,
                         ["Isothermal.sound_speed", "units of velocity"]),
    "eos-negative": (lambda: diskjet.Isothermal(sound_speed=-1 * u.km / u.s), ValueError,
                     ["Isothermal.sound_speed", "greater than 0"]),
    "eos-nan": (lambda: diskjet.Isothermal(sound_speed=np.nan * u.km / u.s), UnitError,
                ["Isothermal.sound_speed", "non-finite"]),
    "eos-inf": (lambda: diskjet.Isothermal(sound_speed=np.inf * u.km / u.s), UnitError,
                ["Isothermal.sound_speed", "non-finite"]),
    "eos-missing": (lambda: diskjet.Isothermal(), ValueError, ["Isothermal.sound_speed is required"]),
    "eos-misspelt": (lambda: diskjet.Isothermal(sound_sped=1 * u.km / u.s), ValueError,
                     ["'sound_sped'", "did you mean 'sound_speed'"]),
    "viscosity-string": (lambda: diskjet.ArtificialViscosity(alpha="big"), ValueError,
                         ["ArtificialViscosity.alpha must be a number"]),
    "kernel-unknown": (lambda: diskjet.Hydro(eos=diskjet.Isothermal(sound_speed=1 * u.km / u.s), kernel="gauss"),
                       ValueError, ["Hydro.kernel must be one of"]),
    "timestepping-negative": (lambda: diskjet.TimeStepping(courant=-1), ValueError,
                              ["TimeStepping.courant", "greater than 0"]),
    "timestepping-nan": (lambda: diskjet.TimeStepping(courant=float("nan")), ValueError,
                         ["TimeStepping.courant", "finite"]),
    "timestepping-wrong-unit": (lambda: diskjet.TimeStepping(max_step=1 * u.m), UnitError,
                                ["TimeStepping.max_step must be a time"]),
    "box-inverted": (lambda: diskjet.PeriodicBox(lower=[0, 0, 0] * u.AU, upper=[1, 1, -1] * u.AU), ValueError,
                     ["upper must exceed lower"]),
    "box-plain-numbers": (lambda: diskjet.PeriodicBox(lower=[0, 0, 0], upper=[1, 1, 1]), UnitError,
                          ["PeriodicBox.lower", "units of length"]),
    "lorentz-not-a-field": (lambda: diskjet.Lorentz("x"), TypeError, ["Lorentz.field must be a magnetic field"]),
    "central-mass-missing": (lambda: diskjet.CentralMass(), ValueError, ["CentralMass needs", "mass="]),
    "central-mass-negative": (lambda: diskjet.CentralMass(mass=-1 * u.M_sun), ValueError,
                              ["CentralMass.mass", "greater than 0"]),
    "escape-radius-negative": (lambda: diskjet.OpenBoundary(escape_radius=-1 * u.AU), ValueError,
                               ["escape_radius", "greater than 0"]),
    "unit-system-wrong": (lambda: diskjet.UnitSystem(length=u.kg, mass=u.M_sun), UnitError,
                          ["UnitSystem length must be a length"]),
    "unit-system-plain": (lambda: diskjet.UnitSystem(length=1, mass=u.M_sun), UnitError,
                          ["UnitSystem length", "plain number 1"]),
    "field-plain-numbers": (lambda: diskjet.UniformField(B=[0, 0, 1]), UnitError,
                            ["UniformField.B", "magnetic field"]),
    "load-scene-unknown": (lambda: load_scene("sedv"), ValueError, ["'sedv'", "did you mean 'sedov'"]),
    "load-scene-bad-override": (lambda: load_scene("sedov", overrides=["n_side"]), ValueError, ["key=value"]),
}


@pytest.mark.parametrize("case", list(API))
def test_bad_python_input(case):
    make, error, fragments = API[case]
    with pytest.raises(error) as info:
        make()
    for fragment in fragments:
        assert fragment in str(info.value), (fragment, str(info.value))


def kepler_sim():
    return load_scene("kepler").build()


@pytest.mark.parametrize("call, fragments", [
    (lambda sim: sim.evolve(5), ["t_end", "units of time"]),
    (lambda sim: sim.evolve(5 * u.kg), ["t_end must be a time"]),
    (lambda sim: sim.evolve(np.nan * u.yr), ["t_end", "non-finite"]),
    (lambda sim: sim.evolve(1 * u.yr, dt=0 * u.yr), ["dt must be a positive time"]),
    (lambda sim: sim.step(-1 * u.yr), ["dt must be a positive time"]),
], ids=["evolve-plain-number", "evolve-wrong-unit", "evolve-nan", "evolve-zero-step", "step-negative"])
def test_bad_arguments_leave_the_simulation_untouched(call, fragments):
    sim = kepler_sim()
    sim.step()
    before = {k: v.copy() for k, v in sim.state.items()}
    time_before = sim.time_code
    with pytest.raises(ValueError) as info:  # UnitError is a ValueError
        call(sim)
    for fragment in fragments:
        assert fragment in str(info.value)
    assert sim.time_code == time_before
    for name, values in before.items():
        assert np.array_equal(sim.state[name], values)


def test_run_scene_refuses_existing_run_and_leaves_it(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "checkpoint.npz").write_bytes(b"old")
    with pytest.raises(FileExistsError, match="holds another run"):
        run_scene(load_scene("sedov", overrides=["n_side=8"]), out, progress=False)
    assert (out / "checkpoint.npz").read_bytes() == b"old"

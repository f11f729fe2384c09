"""Runs that start from a Phantom dump: ``initial_conditions`` in a scene file, ``diskjet run --from-phantom``.

Equilibrium: the dump (``tests/data/phantom/disc_ic_1e4``, Phantom's own
disc set-up: 10,000 particles from 1 to 150 au, H/R = 0.05 at 10 au,
alpha_SS = 0.005) runs with the field off for one orbit at 10 au (31.6 yr,
block steps, one thread: about 10 s), and so does the scene's own disk with
the same parameters.  Over 3-48 au (four factor-two bins) both must keep

- the surface density: L1 change below 5%;
- the particles' radii: mass-weighted mean of (R(t) - R(0)) / R(0) within 0.8%;
- no net radial flow: mass-weighted mean v_R / c_s within 0.07;
- the thickness: rms z/R within 15% of its start.

Measured (the runs are deterministic): from the dump 3.0%, +0.35%, +0.018,
-5.8%; the scene's own disk 2.5%, +0.28%, +0.038, -11%.  What sets them is
resolution: at 10 au the dump has 126 particles between 9 and 11 au and
h/H = 3.3 (the scene's disk is alike), so particle noise moves gas by ~1 au an
orbit (rms v_R ~ 0.7 c_s; the surface-density change is that noise, 1.9% for
the dump at 31.6 instead of 31.62 yr) and the vertically unresolved disk
settles.  The bounds fail for a disc read wrongly: velocities 1% too slow give
-1.3% in radius and -0.12 in v_R / c_s (tested below); 1% too fast gave +2.1%
and +0.19, a sound speed 22% too high (polyk taken for RK2) +18% in thickness.
"""
import json
import shutil
import warnings
from pathlib import Path

import astropy.units as u
import numpy as np
import pytest

sarracen = pytest.importorskip("sarracen", reason='the phantom extra is not installed: pip install -e ".[phantom]"')

import diskjet  # noqa: E402
from diskjet.cli import main  # noqa: E402
from diskjet.io.phantom import read_phantom  # noqa: E402
from diskjet.io.snapshots import open_snapshots, read_snapshot  # noqa: E402

from helpers import one_thread  # noqa: E402,F401  (fixture)

DUMP = Path(__file__).parent / "data" / "phantom" / "disc_ic_1e4"
EDGES = np.array([3.0, 6.0, 12.0, 24.0, 48.0])  # au
ORBIT_AT_10_AU = 10.0 ** 1.5  # yr, around one solar mass


def quiet_run(out, **source):
    """One orbit at 10 au with the field off; the scene's other choices as for the dump."""
    scene = diskjet.make_scene("accretion_disk", field_strength=0 * u.G, alpha_ss=0.005, escape_radius=400 * u.AU,
                               inner_radius=1 * u.AU, outer_radius=150 * u.AU, t_end=ORBIT_AT_10_AU * u.yr,
                               run={"n_snapshots": 1, "block": True, "threads": 1}, **source)
    return diskjet.run_scene(scene, out, progress=False).snapshots


def equilibrium(path):
    """Sigma L1 change, mean fractional radius change, mean v_R / c_s and the change of rms z/R over 3-48 au."""
    ds = open_snapshots(path)
    first, last = read_snapshot(path, 0), read_snapshot(path, -1)

    def profile(snap):
        pos = snap["position"].to_value(u.AU)
        radius = np.hypot(pos[:, 0], pos[:, 1])
        mass = snap["mass"].to_value(u.solMass)
        sigma = np.histogram(radius, EDGES, weights=mass)[0] / (np.pi * np.diff(EDGES ** 2))
        inside = (radius > EDGES[0]) & (radius < EDGES[-1])
        aspect = np.sqrt(np.average((pos[inside, 2] / radius[inside]) ** 2, weights=mass[inside]))
        return sigma, aspect, radius, inside, mass

    sigma0, aspect0, _, _, _ = profile(first)
    sigma1, aspect1, radius1, inside1, mass1 = profile(last)
    change = np.abs(sigma1 - sigma0).sum() / sigma0.sum()
    # radii of the same particles (by id) at the start and the end
    start = ds.position.values[0]
    end = ds.position.values[-1]
    kept = np.isfinite(end).all(axis=1)
    r0 = np.hypot(start[kept, 0], start[kept, 1])
    r1 = np.hypot(end[kept, 0], end[kept, 1])
    ring = (r0 > EDGES[0]) & (r0 < EDGES[-1])
    drift = float(np.mean((r1[ring] - r0[ring]) / r0[ring]))
    pos = last["position"].to_value(u.AU)
    vel = last["velocity"].to_value(u.km / u.s)
    v_r = (pos[:, 0] * vel[:, 0] + pos[:, 1] * vel[:, 1]) / radius1
    c_s = np.sqrt(last["pressure"].to_value(u.Ba) / last["density"].to_value(u.g / u.cm ** 3)) / 1e5
    inflow = float(np.average((v_r / c_s)[inside1], weights=mass1[inside1]))
    return change, drift, inflow, aspect1 / aspect0 - 1.0


def assert_in_equilibrium(numbers, label):
    change, drift, inflow, thickening = numbers
    print(f"{label}: Sigma L1 change {change:.4f}, mean dR/R {drift:+.5f}, mean v_R/c_s {inflow:+.4f}, "
          f"rms z/R change {thickening:+.4f}")
    assert change < 0.05, f"{label}: surface density changed by {change:.3f}"
    assert abs(drift) < 0.008, f"{label}: the gas moved by {drift:+.4f} of its radius"
    assert abs(inflow) < 0.07, f"{label}: net radial flow {inflow:+.3f} c_s"
    assert abs(thickening) < 0.15, f"{label}: the disc's thickness changed by {thickening:+.3f}"


def test_a_run_from_the_dump_stays_in_equilibrium(tmp_path):
    assert_in_equilibrium(equilibrium(quiet_run(tmp_path / "dump", initial_conditions=str(DUMP))), "Phantom dump")


def test_the_scene_disk_with_the_dump_parameters_stays_in_equilibrium(tmp_path):
    own = dict(n_particles=10000, infall_fraction=0, disk_mass=0.05 * u.solMass, accretion_radius=1 * u.AU,
               reference_radius=10 * u.AU, aspect_ratio=0.05, surface_density_index=1.0, sound_speed_index=0.25)
    assert_in_equilibrium(equilibrium(quiet_run(tmp_path / "scene", **own)), "scene's own disk")


def test_a_disc_read_one_percent_too_slow_fails_the_bounds(tmp_path):
    gas, sinks = sarracen.read_phantom(str(DUMP))
    for name in ("vx", "vy"):
        gas[name] = gas[name] * 0.99
    slow = tmp_path / "slow_dump"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sarracen.write_phantom(str(slow), gas, sinks)
    change, drift, inflow, _ = equilibrium(quiet_run(tmp_path / "slow", initial_conditions=str(slow)))
    print(f"1% too slow: mean dR/R {drift:+.5f}, mean v_R/c_s {inflow:+.4f}")
    assert drift < -0.008 and inflow < -0.07


# ------------------------------------------------------------------ the command line and scene files
def test_from_phantom_runs_the_disk_scene_on_the_dump(tmp_path, capsys):
    out = tmp_path / "run"
    status = main(["run", "--from-phantom", str(DUMP), "-o", str(out), "-q", "--no-plots",
                   "--set", 'run.t_end="0.02 yr"', "--set", "run.n_snapshots=1",
                   "--set", 'field_model="toroidal"'])
    assert status == 0, capsys.readouterr().err
    ds = open_snapshots(out / "snapshots.nc")
    assert ds.sizes["particle"] == 10000
    # the scene's field and charges on the dump's gas: the toroidal model charges all the gas, with its default
    # magnetisation 2 at R0 = 1 au in B0 = -1 mG
    qm = ds.charge_to_mass.values[0]
    dump = read_phantom(DUMP)
    expected = diskjet.charge_to_mass_for_magnetisation(2.0, dump.star_mass, 1 * u.AU, 1 * u.mG)
    # float32 in the snapshot: the value to half a float32 unit in the last place (6e-8)
    np.testing.assert_allclose(qm, expected.to_value(ds.charge_to_mass.attrs["units"]), rtol=6e-8)
    run = diskjet.open_run(out)
    assert run.mass_central.values[0] == pytest.approx(dump.star_mass.to_value(u.solMass), rel=1e-12)
    assert run.mass_total.values[0] == pytest.approx(dump.particles.mass.sum().to_value(u.solMass), rel=1e-12)
    # the resolved scene names the dump by its absolute path, and the radii the gas spans
    text = (out / "scene.toml").read_text()
    assert f"initial_conditions = {json.dumps(str(DUMP.resolve()))}" in text
    distance = np.linalg.norm(dump.particles.position.to_value(u.AU), axis=1)
    assert diskjet.load_scene(out / "scene.toml").parameters["escape_radius"].to_value(u.AU) == pytest.approx(
        2 * distance.max(), rel=1e-12)
    # the run continues from its checkpoint (the dump is read again to rebuild the scene)
    assert main(["run", "--restart", str(out), "-q", "--no-plots"]) == 0
    # the default (hourglass) model charges only the ionised inner disk, within 1.6 inner radii
    inner = diskjet.load_scene("accretion_disk", overrides=[f'initial_conditions="{DUMP}"', 'escape_radius="400 AU"'])
    charged = inner.build().particles
    radius = np.hypot(*charged.position.to_value(u.AU)[:, :2].T)
    assert np.all((charged.charge_to_mass.value != 0) == (radius < 1.6))


def test_a_scene_file_puts_field_charges_and_boundary_on_the_dump(tmp_path, monkeypatch):
    shutil.copy(DUMP, tmp_path / "disc_00000")
    monkeypatch.chdir(tmp_path)
    scene_file = tmp_path / "jet.toml"
    scene_file.write_text('scene = "accretion_disk"\n[parameters]\ninitial_conditions = "disc_00000"\n'
                          'escape_radius = "400 AU"\nfield_strength = "-2 mG"\nreference_radius = "10 AU"\n'
                          'field_model = "toroidal"\npoloidal_field_strength = "0.1 mG"\n')
    sim = diskjet.load_scene(scene_file).build()
    dump = read_phantom(DUMP)
    assert sim.n == 10000 and sim.field is not None
    assert sim.central_mass.sinks.mass.to_value(u.g) == pytest.approx(dump.sinks[0].mass.to_value(u.g), rel=1e-15)
    assert sim.central_mass.sinks.accretion_radius.to_value(u.cm)[0] == pytest.approx(1.496e13, rel=1e-15)
    assert isinstance(sim.hydro.eos, diskjet.LocallyIsothermal)
    assert sim.hydro.eos.sound_speed == dump.eos.sound_speed and sim.hydro.h_fact == 1.2
    assert np.all(sim.particles.charge_to_mass == sim.particles.charge_to_mass[0])
    assert sim.boundary.escape_radius == 400 * u.AU
    np.testing.assert_allclose(sim.particles.position.to_value(u.cm), dump.particles.position.to_value(u.cm),
                               rtol=1e-15)


def test_bad_phantom_runs_are_refused(tmp_path, capsys):
    # the scene's default escape radius (40 au) would remove most of the disc at the first step
    scene_file = tmp_path / "close.toml"
    scene_file.write_text(f'scene = "accretion_disk"\n[parameters]\ninitial_conditions = "{DUMP}"\n')
    assert main(["run", str(scene_file), "-o", str(tmp_path / "a"), "-q", "--no-plots"]) == 2
    err = capsys.readouterr().err
    assert "escape_radius (40.0 AU) is inside the gas" in err and "set escape_radius above" in err
    assert not (tmp_path / "a").exists()
    assert main(["run", "kepler", "--from-phantom", str(DUMP), "-o", str(tmp_path / "b")]) == 2
    assert "give no scene" in capsys.readouterr().err
    not_a_dump = tmp_path / "notes.txt"
    not_a_dump.write_text("a disc, honestly\n")
    assert main(["run", "--from-phantom", str(not_a_dump), "-o", str(tmp_path / "c"), "-q"]) == 2
    assert "notes.txt' is not a Phantom dump" in capsys.readouterr().err

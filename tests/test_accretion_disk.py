"""The disk-and-jet scene: its default jet meets the criteria of a collimated, fast jet from a surviving disk; the
seed proposal's toroidal model gives a bipolar fountain with the field on, none with it off or flipped; exact mass
bookkeeping; diagnostics files that survive SIGKILL."""
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import astropy.units as u
import numpy as np
import pytest

from diskjet.cli import main
from helpers import load_closed

SMALL = ["n_particles=3000", "run.n_snapshots=2", 'run.t_end="2 yr"']
#: the seed proposal's model, one setting away from the default: the toroidal field alone, every particle charged
#: (its fountain stays below the default flux planes at 5 au: it is measured at 1 au, where it rises)
SEED = ['field_model="toroidal"', 'flux_height="1 AU"', 'flux_slab="0.1 AU"']
#: the default jet at a test's size (N = 2000 to the default 4 yr)
JET = ["n_particles=2000", 'run.t_end="4 yr"']


def run_disk(tmp_path, name, extra=(), scene="accretion_disk"):
    out = tmp_path / name
    args = ["run", str(scene), "-o", str(out), "-q"]
    for o in SMALL + list(extra):
        args += ["--set", o]
    assert main(args) == 0
    ds = load_closed(out / "diagnostics.nc", decode_timedelta=False)
    ds.attrs["outdir"] = str(out)  # in memory only: where the run's files are
    return ds


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("disk")
    return {
        "jet": run_disk(tmp, "jet", JET),
        "default": run_disk(tmp, "default", SEED),
        "flipped": run_disk(tmp, "flipped", SEED + ['field_strength="1 mG"']),
        "off": run_disk(tmp, "off", SEED + ['field_strength="0 G"']),
        "negative_charge": run_disk(tmp, "negative_charge", SEED + ["magnetisation=-2.0"]),
        "collimated": run_disk(tmp, "collimated", COLLIMATED, scene=COLLIMATED_SCENE),
        "uncollimated": run_disk(tmp, "uncollimated", COLLIMATED + ['field_strength="-1 mG"'], scene=COLLIMATED_SCENE),
    }


#: the scene file of the examples: the rotating hourglass field added, and the toroidal field of the sign that
#: pushes rising gas to the axis
COLLIMATED_SCENE = Path(__file__).resolve().parents[1] / "examples" / "collimated_jet.toml"
COLLIMATED = ["n_particles=2000", 'run.t_end="4 yr"']


def jet_criteria_of(ds):
    """The criteria of :mod:`diskjet.jet_metrics` of a run's last snapshot, about the origin.

    As ``benchmarks.bench_jet`` measures them, but with the star taken at the origin: it moves by about
    1e-4 au in these runs, 1e-5 of the slab's heights.
    """
    import diskjet
    from diskjet.io.snapshots import read_snapshot
    from diskjet.jet_metrics import jet_criteria
    from diskjet.scenes import load_scene

    out = Path(ds.attrs["outdir"])
    values = load_scene(out / "scene.toml").parameters
    common = dict(inner_radius=values["inner_radius"], star_mass=values["star_mass"],
                  jet_height=values["jet_height"])
    first, last = (read_snapshot(out / "snapshots.nc", k) for k in (0, -1))
    initial = jet_criteria(first["position"], first["velocity"], first["mass"], **common)
    accreted = diskjet.open_run(out).diskjet.quantity("mass_accreted")[-1]
    return jet_criteria(last["position"], last["velocity"], last["mass"], **common,
                        initial_disk_mass=initial.disk_mass * u.solMass, accreted_mass=accreted)


def test_default_jet_is_substantial_balanced_collimated_fast_and_from_a_disk_that_accretes(runs):
    result = jet_criteria_of(runs["jet"])
    # measured at N = 2000 (N = 10^4 in parentheses): outflow 15% (14%) of the gas, north and south 11% apart
    # (0.2%), R_50 / (tan 15 deg <|z|>) 0.74, 0.69 (0.77, 0.80), axial speed 1.57, 1.63 v_K(R_in) (1.57, 1.56),
    # disk kept 67% (81%), accreted 3.2e-3 solMass (1.0e-3)
    assert result.outflow_fraction > 0.08
    # N = 2000 puts about 110 particles in each jet: the balance is loose here, within 10% at N = 10^4
    assert result.imbalance < 0.25
    for side in ("north", "south"):
        assert result.collimation[side] < 0.9
        assert result.axial_speed_ratio[side] > 1.3
    assert result.disk_kept > 0.55
    assert result.accreted_mass > 0
    # the diagnostics measure the same jet at the same time: their slabs are 10-20 au = 10-20 R_in, about the star
    # (1e-4 au from the origin, where jet_criteria_of puts it: 1e-3); measured 11.3 and 10.5 deg
    ds = runs["jet"]
    for side in ("north", "south"):
        angle = float(ds[f"jet_opening_angle_{side}"][-1])
        assert angle == pytest.approx(result.half_angle_deg[side], rel=1e-3), side
    assert float(ds.jet_opening_angle[-1]) < 15.0
    # its gas rises at 1.58 v_K(R_in) (47.0 km/s along the axis; 47.2 km/s poloidal), all of it unbound (measured
    # 100%), through the star's accretion of 4e-4 solMass/yr over the last 0.5 yr
    v_k = result.keplerian_speed
    assert float(ds.jet_speed_mean[-1]) > 1.3 * v_k
    assert float(ds.jet_speed_mean[-1]) <= float(ds.jet_poloidal_speed[-1])  # v_z sign(z) <= sqrt(v_R^2 + v_z^2)
    assert float(ds.jet_unbound_fraction[-1]) > 0.9
    assert float(ds.accretion_rate[-1]) > 0 and np.isfinite(float(ds.mass_loading[-1]))
    # the seed proposal's fountain at 2 yr has no fast, collimated gas at 10-20 R_in
    seed = jet_criteria_of(runs["default"])
    assert not (seed.passes()["fast"] and seed.passes()["collimated"])


def test_bipolar_jet_forms(runs):
    ds = runs["default"]
    north, south = ds.mass_jet_north.values, ds.mass_jet_south.values
    disk0 = ds.mass_disk.values[0]
    # both jets grow to more than 2% of the gas mass (measured about 9% each at 2 yr with 3000 particles)
    assert north[-1] > 0.02 * disk0 and south[-1] > 0.02 * disk0
    assert north[-1] > north[1] and south[-1] > south[1]
    # antisymmetric field: north and south within a factor 2 of each other
    assert 0.5 < north[-1] / south[-1] < 2.0
    # collimation: the jet material's mean angle from the axis is stated and below 90 degrees
    assert 0 < ds.jet_mean_angle.values[-1] < 85
    assert ds.jet_mean_angle.attrs["units"] == ds.jet_opening_angle.attrs["units"] == "deg"


def test_rotating_poloidal_field_launches_a_fast_collimated_bipolar_jet(runs):
    ds = runs["collimated"]
    north, south = ds.mass_jet_north.values, ds.mass_jet_south.values
    half = len(north) // 2
    # both jets grow, and stay balanced (measured north / south = 0.99 at 4 yr)
    assert north[-1] > north[half] > 0 and south[-1] > south[half] > 0
    assert 0.5 < north[-1] / south[-1] < 2.0
    angle = ds.jet_mean_angle.values
    # collimated: the mass-weighted angle of the jet material from the axis falls as the jet rises along the
    # field lines that turn vertical; measured 65.5, 53.0, 43.1, 33.6 deg at 1-4 yr (N = 2000; 33.4 at N = 3000,
    # 19-24 deg at 6 yr), against 74 deg for the toroidal field alone
    assert angle[-1] < 40.0
    assert angle[-1] < angle[half] - 10.0
    # the field did work: all the jet's gas is unbound (Bernoulli parameter > 0), against none of the fountain that
    # the toroidal field alone, which does no work, lifts (measured 100% and 0%); it rises along the axis at
    # 18.0 km/s, ten times the fountain's 1.8 km/s (the 42.9 km/s once measured as abs(v) was mostly rotation)
    assert float(ds.jet_unbound_fraction[-1]) > 0.9
    assert float(runs["default"].jet_unbound_fraction[-1]) < 0.05
    speed = ds.jet_speed_mean.diskjet.quantity()[-1]
    assert speed > 14 * u.km / u.s
    assert runs["default"].jet_speed_mean.diskjet.quantity()[-1] < 5 * u.km / u.s
    # measured at 4 yr: the half-mass angle at 10-20 au 20.4 deg (north 20.4, south 20.4), below the mean angle
    assert float(ds.jet_opening_angle[-1]) < angle[-1] - 5.0
    # with the toroidal field's sign flipped (q B0 < 0) it turns the rising gas away from the axis: measured 52.7
    assert runs["uncollimated"].jet_mean_angle.values[-1] > angle[-1] + 10.0


def test_flipping_the_field_switches_outflow_to_inflow(runs):
    default = runs["default"].mass_jet_north.values[-1] + runs["default"].mass_jet_south.values[-1]
    flipped = runs["flipped"].mass_jet_north.values[-1] + runs["flipped"].mass_jet_south.values[-1]
    # q B0 > 0 pushes the sub-Keplerian gas onto the plane: no jet
    assert flipped < 0.05 * default
    # and the net mass flux through the planes |z| = jet height turns from outwards to inwards
    # (measured: +1.1e-3 and -1.5e-4 solMass/yr averaged over the rows)
    assert mean_plane_flux(runs["default"]) > 0
    assert mean_plane_flux(runs["flipped"]) < 0


def mean_plane_flux(ds):
    return float((ds.outflow_rate_north + ds.outflow_rate_south).mean())


def test_flipping_the_charge_switches_outflow_to_inflow(runs):
    default = runs["default"].mass_jet_north.values[-1] + runs["default"].mass_jet_south.values[-1]
    flipped = runs["negative_charge"].mass_jet_north.values[-1] + runs["negative_charge"].mass_jet_south.values[-1]
    assert flipped < 0.05 * default
    assert mean_plane_flux(runs["negative_charge"]) < 0
    # q v x B depends on the product q B only: flipping q is flipping B0, to the last bit
    for name in ("mass_disk", "mass_jet_north", "mass_jet_south", "outflow_rate_north", "surface_density"):
        np.testing.assert_array_equal(runs["negative_charge"][name].values, runs["flipped"][name].values)


def test_no_field_no_jet(runs):
    off = runs["off"]
    total = off.mass_disk.values[0]
    jet_off = (off.mass_jet_north.values + off.mass_jet_south.values).max()
    jet_on = runs["default"].mass_jet_north.values[-1] + runs["default"].mass_jet_south.values[-1]
    # the noise level: splashes of the infall ring, under 0.5% of the gas (measured 8 particles of 3000)
    assert jet_off < 5e-3 * total
    assert jet_off < 0.05 * jet_on


#: a drift of the whole system, star, disk and infall ring, across the axis and along it: 0.95 au each way by 1.5 yr
DRIFT = "[3.0, 0.0, 3.0] km / s"


def drifting_jet(centre):
    """The default scene drifting at :data:`DRIFT` for 1.5 yr (N = 2000), its outflow measured about the star.

    Returns the star's position [au], the outflow's fraction of the gas and its northern and southern masses
    [solMass] (``|z - z_*| > 2 R_in`` moving away from the star's plane, :func:`diskjet.jet_metrics.outflow_mask`),
    and each jet's axis: the distance in x-y of its mass-weighted mean position from the star and from the origin
    [au].
    """
    from diskjet.jet_metrics import outflow_mask
    from diskjet.scenes import load_scene

    scene = load_scene("accretion_disk", overrides=["n_particles=2000", f'star_velocity="{DRIFT}"',
                                                    f'field_centre="{centre}"'])
    sim = scene.build()
    sim.evolve(1.5 * u.yr)
    x = sim.particles.position.to_value(u.AU)
    v = sim.particles.velocity.to_value(u.km / u.s)
    m = sim.particles.mass.to_value(u.solMass)
    star = sim.central_mass.sinks.position[0].to_value(u.AU)
    outflow = outflow_mask(x, v, 1.0, star_position=star,
                           star_velocity=sim.central_mass.sinks.velocity[0].to_value(u.km / u.s))
    out = {"star": star, "fraction": m[outflow].sum() / m.sum()}
    for side, sign in (("north", 1.0), ("south", -1.0)):
        chosen = outflow & (sign * (x[:, 2] - star[2]) > 0)
        out[side] = m[chosen].sum()
        axis = (m[chosen, None] * x[chosen, :2]).sum(axis=0) / m[chosen].sum() if np.any(chosen) else np.full(2, np.nan)
        out[f"{side}_from_star"] = float(np.hypot(*(axis - star[:2])))
        out[f"{side}_from_origin"] = float(np.hypot(*axis))
    out["imbalance"] = abs(out["north"] - out["south"]) / (0.5 * (out["north"] + out["south"]))
    return out


def test_the_jet_of_a_drifting_star_stays_on_the_star_and_balanced():
    followed = drifting_jet("central_mass")
    # the system has drifted 0.95 au across the axis and 0.95 au along it
    assert followed["star"][0] > 0.9 and followed["star"][2] > 0.9
    # the jet is launched by 1.5 yr: measured 6.4% of the gas in the outflow (2% at 1 yr, 9% at 2 yr)
    assert followed["fraction"] > 0.03
    # balanced about the star: north and south 6.5% apart (4.9% for the system at rest; N = 2000 puts about 60
    # particles in each jet, so the test allows 25%)
    assert followed["imbalance"] < 0.25
    # and on the star's axis: the jets' mean x-y positions 0.35 and 0.13 au from the star, 1.28 and 0.83 au from the
    # origin (0.27 and 0.10 au from the star at rest, where the jets' gas scatters about its axis)
    for side in ("north", "south"):
        assert followed[f"{side}_from_star"] < 0.5
        assert followed[f"{side}_from_origin"] > followed[f"{side}_from_star"] + 0.4
    # the field held at the origin, which the drifting disk leaves behind: its midplane is then 0.95 au below the
    # disk's, and the gas is launched on the northern side (measured imbalance 1.91: 1.8e-3 solMass north, 4e-5
    # south), on an axis 0.81 au from the star's (0.14 au from the origin)
    left_behind = drifting_jet("origin")
    assert left_behind["imbalance"] > 1.0
    assert left_behind["north_from_star"] > 0.5


def test_mass_bookkeeping_is_exact(runs):
    for ds in runs.values():
        total = (ds.mass_disk + ds.mass_jet_north + ds.mass_jet_south + ds.mass_other + ds.mass_accreted
                 + ds.mass_escaped).values
        np.testing.assert_allclose(total, total[0], rtol=1e-12)
        np.testing.assert_allclose(ds.mass_total.values, ds.mass_total.values[0], rtol=1e-12)


def test_every_variable_has_units_astropy_parses(runs):
    ds = runs["default"]
    for name in list(ds.data_vars) + list(ds.coords):
        u.Unit(ds[name].attrs["units"])
        assert ds[name].attrs.get("long_name")
    assert ds.surface_density.dims == ("time", "radius")
    assert ds.attrs["Conventions"] == "CF-1.10"


def test_diagnostics_survive_sigkill(tmp_path):
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "diskjet.cli", "run", "accretion_disk", "-o", str(out), "-q",
           "--set", "n_particles=2000", "--set", "run.n_snapshots=20", "--set", 'run.t_end="20 yr"']
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    path = out / "diagnostics.nc"
    deadline = time.time() + 240
    rows = 0
    try:
        while time.time() < deadline:
            time.sleep(2)
            if path.exists():
                # read a copy: HDF5 locks the file the run is writing
                copy = tmp_path / "copy.nc"
                shutil.copyfile(path, copy)
                try:
                    rows = load_closed(copy, decode_timedelta=False).sizes["time"]
                except (OSError, ValueError):
                    rows = 0
                if rows >= 4:
                    break
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    assert rows >= 4
    ds = load_closed(path, decode_timedelta=False)
    assert ds.sizes["time"] >= rows
    # every row written before the kill is complete
    assert np.all(np.isfinite(ds.mass_disk.values))


def test_open_run_gives_quantities(runs):
    import diskjet

    ds = diskjet.open_run(runs["default"].attrs["outdir"])
    mass = ds.diskjet.quantity("mass_disk")
    assert mass.unit == u.solMass and mass.shape == (ds.sizes["time"],)
    assert ds.mass_jet_north.diskjet.quantity().unit == u.solMass
    assert ds.diskjet.time.unit == u.yr
    assert ds.momentum.dims == ("time", "axis") and list(ds.axis.values) == ["x", "y", "z"]
    # the variable names are the file format
    for name in ("mass_disk", "mass_jet_north", "mass_jet_south", "mass_accreted", "mass_escaped", "mass_total",
                 "outflow_rate_north", "outflow_rate_south", "jet_speed_mean", "jet_speed_max", "jet_power",
                 "jet_opening_angle", "jet_opening_angle_north", "jet_opening_angle_south", "jet_mean_angle",
                 "jet_poloidal_speed", "jet_unbound_fraction", "mass_loading", "accretion_rate", "angular_momentum_z",
                 "energy_kinetic", "energy_thermal",
                 "energy_potential", "energy_total", "energy_error", "momentum", "aspect_ratio",
                 "surface_density", "dt_min", "dt_max", "n_steps", "wall_time", "particle_updates_per_second"):
        assert name in ds, name
    assert float(ds.dt_min[1:].min()) > 0 and np.all(ds.dt_min[1:] <= ds.dt_max[1:])
    assert np.all(np.diff(ds.n_steps.values) > 0)
    # unit spellings that UDUNITS reads as well
    assert ds.radius.attrs["units"] == "au" and ds.jet_speed_mean.attrs["units"] == "km s-1"
    with pytest.raises(ValueError, match="no variable 'mass_jets'"):
        ds.diskjet.quantity("mass_jets")
    with pytest.raises(FileNotFoundError, match="holds no diagnostics.nc"):
        diskjet.open_run(runs["default"].attrs["outdir"] + "/..")


def test_run_writes_figures_and_plot_command_remakes_them(runs, tmp_path):
    from PIL import Image

    out = runs["default"].attrs["outdir"]
    for name in ("column_density.png", "inclined.png", "timeseries.png", "surface_density.png"):
        path = os.path.join(out, name)
        with Image.open(path) as image:
            assert image.size[0] > 400 and image.size[1] > 300
    os.remove(os.path.join(out, "timeseries.png"))
    assert main(["plot", out, "--animate", "--pixels", "64"]) == 0
    assert os.path.exists(os.path.join(out, "timeseries.png"))
    for movie in ("edge_on.gif", "inclined.gif"):
        with Image.open(os.path.join(out, movie)) as gif:
            assert gif.n_frames == 3  # the initial snapshot and two outputs
    assert main(["plot", str(tmp_path)]) == 2  # not a run directory: a message, no traceback

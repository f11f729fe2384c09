"""The jet diagnostics of diagnostics.nc on particle sets whose answers are known, and on a real short run.

The constructed sets are in code units with G M = 1, jet planes at |z| = 1, flux slabs 0.1 thick and
opening-angle slabs 10 < |z| < 20 (the default disk's, in units of R_in).
"""
import math
import warnings

import numpy as np
import pytest

from diskjet.diagnostics import disk_jet_row, record_window, window_rates
from helpers import load_closed

GM = 1.0
JET_HEIGHT = 1.0
FLUX_SLAB = 0.1
SLABS = (10.0, 20.0)
EDGES = np.linspace(0.5, 6.0, 12)


def row_of(pos, vel, mass, enthalpy=None, centre=(0.0, 0.0, 0.0), centre_velocity=(0.0, 0.0, 0.0)):
    row, _ = disk_jet_row(np.ascontiguousarray(pos, dtype=np.float64), np.ascontiguousarray(vel, dtype=np.float64),
                          np.asarray(mass, dtype=np.float64), None, enthalpy, np.asarray(centre, np.float64),
                          np.asarray(centre_velocity, np.float64), GM, JET_HEIGHT, (JET_HEIGHT, FLUX_SLAB), SLABS, EDGES, 1.0)
    return row


def cone(n, half_angle_deg, poloidal_speed, spin, sign, z_range=SLABS, seed=0):
    """Particles on the cone R = |z| tan(theta), moving along it at ``poloidal_speed`` and rotating at ``spin``.

    Evenly spaced heights: the mass-weighted median of R is tan(theta) times the mean height, so that
    atan(R_50 / <|z|>) is theta to round-off.  Each particle has v_R = v_p sin(theta), v_z sign(z) =
    v_p cos(theta) and v_phi = spin.
    """
    rng = np.random.default_rng(seed)
    theta = math.radians(half_angle_deg)
    z = np.linspace(z_range[0], z_range[1], n + 2)[1:-1]
    radius = z * math.tan(theta)
    phi = rng.uniform(0.0, 2.0 * math.pi, n)
    cos, sin = np.cos(phi), np.sin(phi)
    v_r, v_z = poloidal_speed * math.sin(theta), poloidal_speed * math.cos(theta)
    pos = np.column_stack([radius * cos, radius * sin, sign * z])
    vel = np.column_stack([v_r * cos - spin * sin, v_r * sin + spin * cos, np.full(n, sign * v_z)])
    return pos, vel


def stack(*parts):
    return np.vstack([p[0] for p in parts]), np.vstack([p[1] for p in parts])


def test_axial_and_poloidal_speeds_exclude_rotation():
    # a bipolar cone at 10 deg moving along its lines at 1.2 and spinning at 3: |v| = 3.23, but the axial speed is
    # 1.2 cos(10 deg) and the poloidal speed 1.2 for every particle (exact up to round-off, 1e-13)
    pos, vel = stack(cone(501, 10.0, 1.2, 3.0, 1.0, seed=1), cone(501, 10.0, 1.2, 3.0, -1.0, seed=2))
    row = row_of(pos, vel, np.full(pos.shape[0], 1e-6))
    axial = 1.2 * math.cos(math.radians(10.0))
    assert row["jet_speed_mean"] == pytest.approx(axial, rel=1e-13)
    assert row["jet_speed_max"] == pytest.approx(axial, rel=1e-13)
    assert row["jet_poloidal_speed"] == pytest.approx(1.2, rel=1e-13)
    assert math.hypot(1.2, 3.0) > 2.5 * row["jet_speed_mean"]  # what the speed with rotation would have been


def test_opening_angle_is_the_half_mass_angle_of_the_slab_gas_per_hemisphere():
    # north a cone of 8 deg, south one of 12 deg, both in the slabs 10 < |z| < 20, and below the slabs (3 < |z| < 8)
    # wide cones of 40 deg that are jet gas but not slab gas; falling gas in the slab is not slab gas either
    north, south = cone(401, 8.0, 1.0, 0.5, 1.0, seed=1), cone(401, 12.0, 1.0, 0.5, -1.0, seed=2)
    low = stack(cone(300, 40.0, 1.0, 0.5, 1.0, z_range=(3.0, 8.0), seed=3),
                cone(300, 40.0, 1.0, 0.5, -1.0, z_range=(3.0, 8.0), seed=4))
    falling = cone(300, 60.0, -1.0, 0.0, 1.0, seed=5)
    pos, vel = stack(north, south, low, falling)
    row = row_of(pos, vel, np.full(pos.shape[0], 2e-6))
    # evenly spaced heights: R_50 = tan(theta) <|z|> to round-off (1e-12)
    assert math.degrees(row["jet_opening_angle_north"]) == pytest.approx(8.0, rel=1e-12)
    assert math.degrees(row["jet_opening_angle_south"]) == pytest.approx(12.0, rel=1e-12)
    # both slabs together: the median radius of the union lies between those of the two cones (all at <|z|> = 15)
    both = math.degrees(row["jet_opening_angle"])
    assert 8.0 < both < 12.0
    # the all-height mass-weighted angle counts the wide low cones: (401 * 8 + 401 * 12 + 600 * 40) / 1402 deg
    expected_mean = (401 * 8.0 + 401 * 12.0 + 600 * 40.0) / 1402
    assert math.degrees(row["jet_mean_angle"]) == pytest.approx(expected_mean, rel=1e-12)


def test_opening_angle_of_both_slabs_of_a_symmetric_jet():
    pos, vel = stack(cone(400, 10.0, 1.0, 2.0, 1.0, seed=1), cone(400, 10.0, 1.0, 2.0, -1.0, seed=2))
    row = row_of(pos, vel, np.full(pos.shape[0], 1e-6))
    for name in ("jet_opening_angle", "jet_opening_angle_north", "jet_opening_angle_south"):
        assert math.degrees(row[name]) == pytest.approx(10.0, rel=1e-12), name


def test_empty_slabs_and_no_jet():
    # gas rising below the slabs only: jet gas, but no slab gas; then no jet gas at all
    pos, vel = cone(100, 20.0, 1.0, 0.0, 1.0, z_range=(2.0, 5.0))
    row = row_of(pos, vel, np.full(100, 1e-6))
    assert math.isnan(row["jet_opening_angle"]) and math.isnan(row["jet_opening_angle_north"])
    assert row["jet_speed_mean"] > 0
    ring = np.column_stack([np.cos(np.arange(10.0)), np.sin(np.arange(10.0)), np.zeros(10)]) * 2.0
    spin = np.column_stack([-ring[:, 1], ring[:, 0], np.zeros(10)]) * (GM / 2.0 ** 3) ** 0.5
    row = row_of(ring, spin, np.full(10, 1e-6))
    assert row["jet_speed_mean"] == row["jet_speed_max"] == row["jet_poloidal_speed"] == 0.0
    assert math.isnan(row["jet_unbound_fraction"]) and math.isnan(row["jet_mean_angle"])


def test_jet_power_is_the_poloidal_energy_flux_of_the_outflow():
    # 40 particles of mass 2e-6 in the northern flux slab rising at v_z = 0.7 with v_R = 0.3 and v_phi = 2, and 25
    # in the southern one falling back at 0.4: the power counts only the rising ones and not their rotation,
    # sum m (v_R^2 + v_z^2)/2 v_z / flux_slab; the outflow rate is the net flux of both
    rng = np.random.default_rng(7)
    n_up, n_down, m = 40, 25, 2e-6
    phi = rng.uniform(0, 2 * math.pi, n_up + n_down)
    radius = rng.uniform(0.5, 2.0, n_up + n_down)
    z = np.concatenate([JET_HEIGHT + rng.uniform(-0.04, 0.04, n_up), -JET_HEIGHT + rng.uniform(-0.04, 0.04, n_down)])
    pos = np.column_stack([radius * np.cos(phi), radius * np.sin(phi), z])
    v_r = np.where(np.arange(n_up + n_down) < n_up, 0.3, 0.0)
    v_z = np.concatenate([np.full(n_up, 0.7), np.full(n_down, 0.4)])  # z < 0 and v_z > 0: falling back
    vel = np.column_stack([v_r * np.cos(phi) - 2.0 * np.sin(phi), v_r * np.sin(phi) + 2.0 * np.cos(phi), v_z])
    row = row_of(pos, vel, np.full(n_up + n_down, m))
    power = n_up * m * (0.3 ** 2 + 0.7 ** 2) / 2 * 0.7 / FLUX_SLAB
    # sums of equal terms: round-off 1e-14
    assert row["jet_power"] == pytest.approx(power, rel=1e-13)
    assert row["outflow_rate_north"] == pytest.approx(n_up * m * 0.7 / FLUX_SLAB, rel=1e-13)
    assert row["outflow_rate_south"] == pytest.approx(-n_down * m * 0.4 / FLUX_SLAB, rel=1e-13)


def test_unbound_fraction_counts_enthalpy_and_rotation_and_weighs_by_mass():
    # jet gas at r = 5 (G M / r = 0.2), rising at v_z = 0.5 (v^2/2 = 0.125): bound with h = 0.05
    # (Bernoulli -0.025), unbound with h = 0.1 (+0.025); rising at 0.3 but spinning at 0.6 (v^2/2 = 0.225): unbound
    # with h = 0.  Masses 1, 2 and 4 per particle: the unbound fraction is (10 * 2 + 10 * 4) / 70 = 6/7 exactly
    n = 10
    phi = np.linspace(0, 2 * math.pi, n, endpoint=False)
    z = 4.0
    radius = 3.0  # r = 5
    base = np.column_stack([radius * np.cos(phi), radius * np.sin(phi), np.full(n, z)])
    pos = np.vstack([base, base * [1, 1, -1], base])
    spin = np.column_stack([-0.6 * np.sin(phi), 0.6 * np.cos(phi), np.full(n, 0.3)])
    vel = np.vstack([np.tile([0.0, 0.0, 0.5], (n, 1)), np.tile([0.0, 0.0, -0.5], (n, 1)), spin])
    enthalpy = np.concatenate([np.full(n, 0.05), np.full(n, 0.1), np.zeros(n)])
    mass = np.concatenate([np.full(n, 1.0), np.full(n, 2.0), np.full(n, 4.0)]) * 1e-7
    row = row_of(pos, vel, mass, enthalpy)
    assert row["jet_unbound_fraction"] == pytest.approx(6.0 / 7.0, rel=1e-14)
    # without the enthalpy the middle group is bound too
    assert row_of(pos, vel, mass)["jet_unbound_fraction"] == pytest.approx(4.0 / 7.0, rel=1e-14)


def test_everything_is_measured_from_the_centre():
    # the jet of the first test about a star at (3, -2, 5) moving at (0.1, 0.2, -0.3): the same numbers
    pos, vel = stack(cone(301, 10.0, 1.2, 3.0, 1.0, seed=1), cone(301, 10.0, 1.2, 3.0, -1.0, seed=2))
    mass = np.full(pos.shape[0], 1e-6)
    centre, moving = np.array([3.0, -2.0, 5.0]), np.array([0.1, 0.2, -0.3])
    at_rest = row_of(pos, vel, mass)
    moved = row_of(pos + centre, vel + moving, mass, centre=centre, centre_velocity=moving)
    for name in ("jet_speed_mean", "jet_poloidal_speed", "jet_opening_angle", "jet_opening_angle_north",
                 "jet_mean_angle", "mass_jet_north", "mass_jet_south"):
        # shifting by O(1) loses the last few bits of positions of O(10): 1e-12
        assert moved[name] == pytest.approx(at_rest[name], rel=1e-12), name


def accretion_history(times, accreted, outflow, window):
    history, rates = [], []
    for t, a, f in zip(times, accreted, outflow):
        record_window(history, t, a, f, window)
        rates.append(window_rates(history, window))
        # the window keeps only the rows it needs: those within it and at most one before
        assert len(history) <= window / 0.1 + 3
    return np.array(rates)


def test_accretion_rate_is_averaged_over_the_window():
    # rows every 0.1 (as k / 10), accreted mass t^2 and outflow rate t: over the rows from s to t the rate is
    # (t^2 - s^2) / (t - s) = t + s and the trapezoid rule gives the mean outflow (t + s) / 2 exactly
    times = np.arange(11) / 10
    rates = accretion_history(times, times ** 2, times, 0.3)
    assert np.isnan(rates[0]).all()  # a single row: no rate
    start = np.maximum(times - 0.3, 0.0)
    # s is a row 0.3 back, or the first row: round-off only (1e-12)
    np.testing.assert_allclose(rates[1:, 0], (times + start)[1:], rtol=1e-12)
    np.testing.assert_allclose(rates[1:, 1], 0.5 * (times + start)[1:], rtol=1e-12)


def test_a_window_shorter_than_a_row_interval_uses_the_previous_row():
    times = np.arange(11) / 10
    rates = accretion_history(times, times ** 2, np.ones(11), 0.05)
    np.testing.assert_allclose(rates[1:, 0], (2 * times - 0.1)[1:], rtol=1e-12)
    np.testing.assert_allclose(rates[1:, 1], 1.0, rtol=1e-14)


#: a short real run whose diagnostics have something to measure: jet planes at 0.05 au put the disk's rising
#: surface gas into the "jet", slabs at 0.1-0.2 au hold it, and a non-rotating infall ring just outside a small disk
#: (0.6-1 au) reaches the star from 0.15 yr on
SMALL_DISK = ["n_particles=400", 'inner_radius="0.6 AU"', 'outer_radius="1 AU"', 'infall_outer_radius="1.3 AU"',
              "infall_rotation=0.0", 'run.t_end="0.25 yr"']
REAL = SMALL_DISK + ["run.n_snapshots=2", "run.diagnostics_per_snapshot=5", 'jet_height="0.05 AU"',
                     'flux_height="0.05 AU"', 'flux_slab="0.02 AU"', 'jet_slab_lower="0.1 AU"', 'jet_slab_upper="0.2 AU"',
                     'accretion_window="0.06 yr"']


@pytest.fixture(scope="module")
def real_run(tmp_path_factory):
    from diskjet.cli import main

    out = tmp_path_factory.mktemp("jet_diagnostics") / "run"
    assert main(["run", "accretion_disk", "-o", str(out), "-q", "--no-plots"] + sum([["--set", o] for o in REAL],
                                                                                   [])) == 0
    return out


def test_jet_speed_of_a_run_is_that_of_its_snapshot(real_run):
    # the last row and the last snapshot are of the same state; the star's position and velocity come from the
    # checkpoint written at that output.  The row is computed from the state, the rest from the snapshot's float32
    # values (each rounded by up to 6e-8 of itself): means and maxima agree to 1e-6
    import astropy.constants as const
    import astropy.units as u

    import diskjet
    from diskjet.io.snapshots import read_snapshot
    from diskjet.jet_metrics import jet_criteria_code

    snap = read_snapshot(real_run / "snapshots.nc", -1)
    ds = load_closed(real_run / "diagnostics.nc", decode_timedelta=False)
    assert float(ds.time[-1]) == pytest.approx(snap["time"].to_value(u.yr), rel=1e-14)
    sim = diskjet.from_checkpoint(real_run / "checkpoint.npz")
    star = sim.central_mass
    centre = sim.units.to_physical(star.position_code[0], "length").to_value(u.AU)
    moving = sim.units.to_physical(star.velocity_code[0], "velocity").to_value(u.km / u.s)
    pos = snap["position"].to_value(u.AU) - centre
    vel = snap["velocity"].to_value(u.km / u.s) - moving
    mass = snap["mass"].to_value(u.solMass)
    z, v_z = pos[:, 2], vel[:, 2]
    jet = (np.abs(z) > 0.05) & (z * v_z > 0)
    assert jet.sum() > 20  # the premise: surface gas above 0.05 au
    axial = v_z[jet] * np.sign(z[jet])
    assert float(ds.jet_speed_mean[-1]) == pytest.approx(np.sum(mass[jet] * axial) / mass[jet].sum(), rel=1e-6)
    assert float(ds.jet_speed_max[-1]) == pytest.approx(axial.max(), rel=1e-6)
    v_r = (pos[jet, 0] * vel[jet, 0] + pos[jet, 1] * vel[jet, 1]) / np.hypot(pos[jet, 0], pos[jet, 1])
    poloidal = np.sum(mass[jet] * np.hypot(v_r, v_z[jet])) / mass[jet].sum()
    assert float(ds.jet_poloidal_speed[-1]) == pytest.approx(poloidal, rel=1e-6)
    # the slabs' half angles are those of diskjet.jet_metrics with its slab 10-20 R_in put at 0.1-0.2 au
    gm = float((const.G * sim.units.to_physical(star.mass_code[0], "mass")).to_value(u.AU * (u.km / u.s) ** 2))
    criteria = jet_criteria_code(pos, vel, mass, 0.01, gm, 0.05)
    for side in ("north", "south"):
        assert criteria.slab_mass[side] > 0  # the premise
        assert float(ds[f"jet_opening_angle_{side}"][-1]) == pytest.approx(criteria.half_angle_deg[side], rel=1e-6)


def test_accretion_rate_and_mass_loading_follow_from_the_rows_of_the_window(real_run):
    # recomputed from the file's own columns: the rows within 0.06 yr before each (at least the previous one)
    ds = load_closed(real_run / "diagnostics.nc", decode_timedelta=False)
    time, accreted = ds.time.values, ds.mass_accreted.values
    outflow = (ds.outflow_rate_north + ds.outflow_rate_south).values
    assert accreted[-1] > accreted[-2] > accreted[-3] > 0  # the premise: it accretes, and goes on accreting
    assert np.isnan(ds.accretion_rate.values[0]) and np.isnan(ds.mass_loading.values[0])
    for k in range(1, time.size):
        first = min(int(np.argmax(time >= time[k] - 0.06 * (1 + 1e-9))), k - 1)
        span = time[k] - time[first]
        rate = (accreted[k] - accreted[first]) / span
        mean_outflow = np.trapezoid(outflow[first:k + 1], time[first:k + 1]) / span
        # file units (solMass, yr) against the code units of the run (solMass, yr / 2 pi): round-off, 1e-10
        assert float(ds.accretion_rate[k]) == pytest.approx(rate, rel=1e-10, abs=1e-300), k
        if rate > 0:
            assert float(ds.mass_loading[k]) == pytest.approx(mean_outflow / rate, rel=1e-10), k
        else:
            assert np.isnan(ds.mass_loading.values[k]), k


def test_a_row_of_a_simulation_without_densities_is_refused():
    # before the first force evaluation the density is zero and P / rho of the enthalpy undefined: the row says
    # what to do instead of writing a Bernoulli parameter of NaN
    from diskjet.diagnostics import disk_row
    from diskjet.scenes import load_scene

    scene = load_scene("accretion_disk", overrides=["n_particles=600"])
    sim = scene.build()
    with pytest.raises(ValueError, match=r"sim\.initialise\(\)"):
        disk_row(sim, scene.parameters, {})
    sim.initialise()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no 0 / 0 in the enthalpy
        row = disk_row(sim, scene.parameters, {})
    assert math.isfinite(row["mass_total"]) and math.isfinite(row["energy_kinetic"])

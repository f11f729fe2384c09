"""diskjet's leapfrog gravity against REBOUND (IAS15 as the reference unless said otherwise).

Measured on this machine (one Numba thread; position differences are the
largest over bodies at the end of the run):

- Kepler, M = 1 Msun sink + 1e-3 Msun body, 100 orbits at a = 1 AU, fixed steps:
  e = 0:   64 / 128 / 256 steps per orbit -> |dx| = 1.68 / 0.495 / 0.125 AU, max |dE/E| = 5.1e-5 / 8.6e-6 / 1.9e-6
  e = 0.5: 256 / 512 / 1024 steps per orbit -> |dx| = 1.19 / 0.303 / 0.076 AU, max |dE/E| = 1.7e-3 / 4.1e-4 / 1.0e-4
  (second order: each halving of dt divides both by 4); |dL/L| ~ 1e-14 (leapfrog conserves L exactly).
  Over 1000 orbits the largest |dE/E| of each quarter of the run is the same to 3 digits (no drift).
- Sun, Jupiter, Saturn for 1000 yr, dt = 0.02 / 0.01 yr: largest |dx| 0.121 / 0.030 AU, max |dE/E|
  4.6e-6 / 1.1e-6 (an oscillation with the Jupiter-Saturn exchange, bounded over 5000 yr), |dL/L| 1e-14,
  eccentricities of Jupiter and Saturn within 4e-5 of IAS15's.
- 1000-body Plummer sphere, softening 0.01 a, 3 crossing times, dt = 0.002: max |dE/E| 1.1e-6;
  Lagrangian radii (10-90% of the mass) equal to REBOUND's to 1e-4 a (leapfrog at dt/2 in the default
  run, IAS15 in the slow one).
"""
import math

import astropy.units as u
import numba
import numpy as np
import pytest

import diskjet
from diskjet.cli import main as cli_main
from diskjet.scenes import load_scene
from diskjet.scenes.plummer import plummer_sphere
from diskjet.validation.rebound import compare_with_rebound, summary_table


@pytest.fixture(autouse=True)
def one_thread():
    # a few bodies per pass: one thread is faster than waking a second one for every pass
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(before)


def kepler_run(eccentricity, steps_per_orbit, orbits, outputs=None):
    # the leapfrog's own convergence: with a central mass the default is the Kepler drift, exact for this
    # orbit (tests/test_kepler_drift.py checks it against the same references)
    scene = load_scene("kepler", overrides=[f"eccentricity={eccentricity}", "run.integrator=leapfrog"])
    sim = scene.build()
    period = 2 * math.pi * math.sqrt(1.0 / (1.0 + 1e-3))  # code units: a = 1, G (M + m) = 1.001
    T = sim.units.unit("time")
    ds = compare_with_rebound(sim, orbits * period * T, n_outputs=outputs or orbits, dt=period / steps_per_orbit * T)
    return ds


@pytest.mark.parametrize("eccentricity,steps", [(0.0, (128, 256)), (0.5, (512, 1024))])
def test_kepler_orbit_100_orbits_against_ias15(eccentricity, steps):
    runs = [kepler_run(eccentricity, n, 100) for n in steps]
    dx = [float(ds.position_difference[-1].max()) for ds in runs]
    de = [float(np.abs(ds.energy_error_diskjet).max()) for ds in runs]
    print(f"\ne = {eccentricity}: steps/orbit {steps}: |dx| after 100 orbits {dx} AU, max |dE/E| {de}")
    # IAS15 itself conserves energy to round-off: it is a valid reference
    assert all(float(np.abs(ds.energy_error_rebound).max()) < 1e-12 for ds in runs)
    # second order: halving dt divides the phase error and the energy error by 4 (measured 3.96, 4.0);
    # the circular orbit's energy error is a slow oscillation whose period also shrinks with dt, so
    # its largest value over 100 orbits falls by 4.6 instead of 4.0
    assert 3.5 < dx[0] / dx[1] < 4.5
    assert 3.5 < de[0] / de[1] < 5.0
    # stated accuracy of the finer run (measured 0.125 AU / 0.076 AU after 100 orbits)
    assert dx[1] < (0.15 if eccentricity == 0.0 else 0.1)
    # leapfrog with central forces conserves angular momentum to round-off
    assert all(float(ds.angular_momentum_error_diskjet.max()) < 1e-12 for ds in runs)
    # the bodies are sink + particle in both codes
    assert list(runs[0].body_id.values) == [-1, 0]
    assert runs[0].position_difference.attrs["units"] == "AU"


@pytest.mark.parametrize("eccentricity,steps", [(0.0, 128), (0.5, 256)])
def test_kepler_energy_error_is_bounded_over_1000_orbits(eccentricity, steps):
    # a symplectic integrator has no secular drift: every quarter of the run reaches the same largest error
    ds = kepler_run(eccentricity, steps, 1000)
    de = np.abs(ds.energy_error_diskjet.values)
    quarters = [de[k * de.size // 4:(k + 1) * de.size // 4].max() for k in range(4)]
    print(f"\ne = {eccentricity}, {steps} steps/orbit: largest |dE/E| per 250 orbits {quarters}")
    assert max(quarters) < 1.05 * min(quarters)


def sun_jupiter_saturn():
    """Heliocentric orbital elements of Jupiter and Saturn (J2000, ecliptic), as Cartesian states."""
    import rebound

    rsim = rebound.Simulation()
    rsim.add(m=1.0)
    rsim.add(m=9.547919e-4, a=5.20336, e=0.04839, inc=math.radians(1.3053), Omega=math.radians(100.556),
             omega=math.radians(274.2), M=math.radians(19.65))
    rsim.add(m=2.858860e-4, a=9.53707, e=0.05415, inc=math.radians(2.4845), Omega=math.radians(113.715),
             omega=math.radians(338.7), M=math.radians(317.51))
    rsim.move_to_com()
    xyz = np.zeros((3, 3))
    v = np.zeros((3, 3))
    rsim.serialize_particle_data(xyz=xyz, vxvyvz=v)
    return np.array([p.m for p in rsim.particles]), xyz, v


def eccentricities(positions, velocities, masses):
    mu = masses[0] + masses[1:]
    r = positions[1:] - positions[0]
    v = velocities[1:] - velocities[0]
    h = np.cross(r, v)
    e_vec = np.cross(v, h) / mu[:, None] - r / np.linalg.norm(r, axis=1)[:, None]
    return np.linalg.norm(e_vec, axis=1)


def sjs_run(dt_years, t_end_years=1000.0, outputs=50):
    units = diskjet.UnitSystem(length=u.AU, mass=u.M_sun)
    masses, xyz, v = sun_jupiter_saturn()
    sun = diskjet.CentralMass(mass=masses[0] * u.M_sun, position=xyz[0] * u.AU,
                              velocity=v[0] * units.unit("velocity"))
    planets = diskjet.Particles(position=xyz[1:] * u.AU, velocity=v[1:] * units.unit("velocity"),
                                mass=masses[1:] * u.M_sun, units=units)
    # the planets pull on each other (self-gravity, point masses) and on the Sun
    sim = diskjet.Simulation(planets, units=units, central_mass=sun,
                             self_gravity=diskjet.SelfGravity(method="direct", softening=0 * u.AU))
    ds = compare_with_rebound(sim, t_end_years * u.yr, n_outputs=outputs, dt=dt_years * u.yr)
    s = sim.state
    order = np.argsort(s["ids"])
    e_dj = eccentricities(np.vstack([sun.position_code, s["position"][order]]), np.vstack([sun.velocity_code, s["velocity"][order]]),
                          masses)
    return ds, sim, masses, e_dj


def test_sun_jupiter_saturn_1000_years():
    runs = [sjs_run(dt) for dt in (0.02, 0.01)]
    dx = [float(ds.position_difference.isel(time=-1).max()) for ds, *_ in runs]
    de = [float(np.abs(ds.energy_error_diskjet).max()) for ds, *_ in runs]
    ds, sim, masses, e_dj = runs[0]
    e_rb = eccentricities(*_rebound_final(sim), masses)
    print(f"\nSun-Jupiter-Saturn, 1000 yr, dt = 0.02 / 0.01 yr: largest |dx| {dx} AU, max |dE/E| {de}, "
          f"|dL/L| {float(ds.angular_momentum_error_diskjet.max()):.1e}; e_J, e_S diskjet {e_dj}, IAS15 {e_rb}")
    print(summary_table(ds, rows=6))
    # the energy error oscillates with the Jupiter-Saturn exchange (period ~1500 yr, see the slow test)
    # between -4e-7 and 4.7e-6 at dt = 0.02 yr; second order in dt
    assert de[0] < 1e-5
    assert 3.5 < de[0] / de[1] < 4.5
    # phase error after 84 Jupiter orbits: 0.12 AU at dt = 0.02 yr, second order
    assert dx[0] < 0.2 and 3.5 < dx[0] / dx[1] < 4.5
    assert float(ds.angular_momentum_error_diskjet.max()) < 1e-12
    # the secular exchange of eccentricity between Jupiter and Saturn is IAS15's
    assert np.abs(e_dj - e_rb).max() < 1e-4


@pytest.mark.slow
def test_sun_jupiter_saturn_energy_error_is_bounded_over_5000_years():
    ds, *_ = sjs_run(0.02, t_end_years=5000.0, outputs=50)
    de = ds.energy_error_diskjet.values
    halves = [np.abs(de[:26]).max(), np.abs(de[25:]).max()]
    assert max(halves) < 1e-5 and halves[1] < 1.2 * halves[0]


def _rebound_final(sim):
    # the REBOUND state at the end (the Dataset stores distances only): IAS15 alone to the same time
    import rebound

    m, xyz, v = sun_jupiter_saturn()
    rsim = rebound.Simulation()
    rsim.integrator = "ias15"
    for mk, xk, vk in zip(m, xyz, v):
        rsim.add(m=mk, x=xk[0], y=xk[1], z=xk[2], vx=vk[0], vy=vk[1], vz=vk[2])
    rsim.integrate(sim.time_code, exact_finish_time=1)
    x = np.zeros((3, 3))
    w = np.zeros((3, 3))
    rsim.serialize_particle_data(xyz=x, vxvyvz=w)
    return x, w


def plummer_simulation(n=1000, seed=3):
    units = diskjet.UnitSystem(length=u.pc, mass=u.M_sun)
    pos, vel = plummer_sphere(n, np.random.default_rng(seed))
    particles = diskjet.Particles(position=pos * u.pc, velocity=vel * units.unit("velocity"), mass=1.0 / n * u.M_sun,
                                  units=units)
    # G = M = a = 1: the crossing time sqrt(a^3 / (G M)) is one code time unit
    gravity = diskjet.SelfGravity(method="direct", softening=0.01 * u.pc)
    return diskjet.Simulation(particles, units=units, self_gravity=gravity), units


def _check_plummer(ds, tolerance_radii):
    lag_dj = ds.lagrangian_radius_diskjet.values
    lag_rb = ds.lagrangian_radius_rebound.values
    de = float(np.abs(ds.energy_error_diskjet).max())
    print(f"\nPlummer N=1000: max |dE/E| diskjet {de:.2e}, REBOUND {float(np.abs(ds.energy_error_rebound).max()):.2e}; "
          f"Lagrangian radii (10..90%) start {lag_dj[0].round(3)}, end diskjet {lag_dj[-1].round(4)}, "
          f"end REBOUND {lag_rb[-1].round(4)}")
    assert de < 1e-5  # measured 1.4e-6 with dt = 0.002 crossing times
    # the same statistics in both codes (chaos makes the individual orbits diverge, not the radii)
    assert np.abs(lag_dj - lag_rb).max() < tolerance_radii * lag_rb.max()
    # and the cluster stays in equilibrium: radii within 10% of the start (discreteness noise at N = 1000)
    assert np.abs(lag_dj[-1] / lag_dj[0] - 1.0).max() < 0.1
    # energies of the two codes agree (same softened potential)
    assert float(ds.energy_diskjet[0]) == pytest.approx(float(ds.energy_rebound[0]), rel=1e-12)


def test_plummer_1000_statistics_against_rebound_leapfrog():
    # REBOUND's own leapfrog at half the step (an independent code, fast); IAS15 in the slow test below
    sim, units = plummer_simulation()
    T = units.unit("time")
    ds = compare_with_rebound(sim, 3.0 * T, n_outputs=6, dt=0.002 * T, integrator="leapfrog", rebound_dt=0.001 * T)
    _check_plummer(ds, tolerance_radii=0.02)


@pytest.mark.slow
def test_plummer_1000_statistics_against_ias15():
    # about 2.5 minutes: IAS15 takes ~0.08 s per step with 1000 bodies
    sim, units = plummer_simulation()
    T = units.unit("time")
    ds = compare_with_rebound(sim, 3.0 * T, n_outputs=6, dt=0.002 * T)
    _check_plummer(ds, tolerance_radii=0.02)


def test_validate_gravity_command_prints_a_table(capsys, tmp_path):
    out = tmp_path / "kepler.nc"
    status = cli_main(["validate-gravity", "kepler", "--set", 'run.t_end="10 yr"', "--set",
                       'run.fixed_step="0.005 yr"', "--outputs", "4", "-o", str(out)])
    text = capsys.readouterr().out
    assert status == 0
    assert "max |dx| [AU]" in text and "REBOUND 5." in text and "2000 diskjet steps" in text
    import xarray as xr

    ds = xr.open_dataset(out)
    assert ds.energy_error_diskjet.attrs["units"] == "1" and ds.time.attrs["units"] == "yr"
    assert float(ds.time[-1]) == pytest.approx(10.0)
    ds.close()


def test_comparison_refuses_what_rebound_cannot_reproduce():
    units = diskjet.UnitSystem(length=u.AU, mass=u.M_sun)
    p = diskjet.Particles(position=[[1.0, 0, 0], [2, 0, 0]] * u.AU, velocity=np.zeros((2, 3)) * units.unit("velocity"),
                          mass=1e-3 * u.M_sun, units=units)
    # Plummer self-gravity plus a point-mass sink: REBOUND has one softening for all pairs
    sim = diskjet.Simulation(p, units=units, central_mass=diskjet.CentralMass(mass=1 * u.M_sun),
                             self_gravity=diskjet.SelfGravity(method="direct", softening=0.1 * u.AU))
    with pytest.raises(ValueError, match="one Plummer length"):
        compare_with_rebound(sim, 1 * u.yr)
    # accretion removes bodies that REBOUND would keep
    sim = diskjet.Simulation(p, units=units, central_mass=diskjet.CentralMass(mass=1 * u.M_sun,
                                                                              accretion_radius=3 * u.AU))
    with pytest.raises(ValueError, match="removed"):
        compare_with_rebound(sim, 1 * u.yr, dt=0.01 * u.yr)


def test_plummer_scene_starts_in_virial_equilibrium():
    # 2K/|W| = 1 for the sampled distribution function (within the sampling noise of 1000 bodies, ~5%)
    sim = load_scene("plummer", overrides=["n_particles=1000"]).build()
    kinetic = sim.kinetic_energy
    potential = sim.potential_energy
    assert float((2 * kinetic / abs(potential)).to_value("")) == pytest.approx(1.0, abs=0.1)
    # W = -3 pi/32 G M^2/a for the untruncated sphere (softening 0.01 a and sampling: a few per cent)
    G_M2_a = sim.units.to_physical(1000.0 ** 2 * sim.units.G, "energy")  # M = 1000 Msun, a = 1 pc = 1 code length
    assert float((potential / G_M2_a).to_value("")) == pytest.approx(-3 * math.pi / 32, rel=0.05)

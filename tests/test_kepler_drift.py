"""The Kepler drift and the integrators built on it (``TimeStepping(integrator="kepler")``).

The solver (diskjet.core.kepler) is checked against the classical solutions
of Kepler's equation (elliptic, hyperbolic, parabolic: Barker's equation, and
radial orbits) and against REBOUND's IAS15 near the parabola; the
integrators against the targets they are built for, at the default settings:

- a test particle on an e = 0.5 orbit about a fixed CentralMass, and the
  ``kepler`` scene (e = 0.5, moving and fixed sink), 100 orbits: |dE/E| and
  the distance from the exact position stay at round-off (1e-14 and 1e-11 AU
  measured; the targets are 1e-4 and 0.01 AU, which the leapfrog misses:
  7e-2 and 0.7-2 AU);
- Sun-Jupiter-Saturn (the Sun a sink, the planets particles with direct
  self-gravity, no softening) after 10 Jupiter orbits: Jupiter 2.7e-4 AU from
  IAS15 (5e-5 of its semi-major axis; the leapfrog: 38%);
- momentum and angular momentum to round-off with a moving centre, and with
  accretion onto it;
- charged particles: the kick stays the magnetic rotation, so about a fixed
  sink in a pure magnetic field the energy is kept to round-off;
- block steps, a softened centre, checkpoints and bad settings.
"""
import math

import astropy.units as u
import numpy as np
import pytest

import diskjet
from diskjet.core.kepler import drift_about_centre, drift_about_fixed
from diskjet.scenes import load_scene
from helpers import one_thread  # noqa: F401 (one_thread applies to every test here)

UNITS = diskjet.UnitSystem(length=u.AU, mass=u.M_sun)  # G = 1
RNG = np.random.default_rng(20260101)


def drifted(pos, vel, mu, dt):
    pos = np.array(pos, dtype=float, ndmin=2)
    vel = np.array(vel, dtype=float, ndmin=2)
    drift_about_fixed(pos, vel, np.zeros(3), mu, dt)
    return pos, vel


def random_frame():
    """An orthonormal frame (P, Q, W) of random orientation."""
    q, _ = np.linalg.qr(RNG.normal(size=(3, 3)))
    return q[:, 0], q[:, 1], q[:, 2]


# ------------------------------------------------------------------------------ the solver
def conic_state(p, e, anomaly, mu, frame):
    """Position and velocity at true anomaly ``anomaly`` on the conic of semi-latus rectum p and eccentricity e."""
    P, Q, _ = frame
    r = p / (1 + e * math.cos(anomaly))
    h = math.sqrt(mu * p)
    pos = r * (math.cos(anomaly) * P + math.sin(anomaly) * Q)
    vel = mu / h * (-math.sin(anomaly) * P + (e + math.cos(anomaly)) * Q)
    return pos, vel


def true_anomaly_after(p, e, anomaly, mu, t):
    """The true anomaly a time t later, from Kepler's equation (elliptic or hyperbolic) or Barker's (parabolic)."""
    if e < 1:
        a = p / (1 - e * e)
        E = 2 * math.atan(math.sqrt((1 - e) / (1 + e)) * math.tan(anomaly / 2))
        M = E - e * math.sin(E) + math.sqrt(mu / a ** 3) * t
        E = M
        for _ in range(100):
            E -= (E - e * math.sin(E) - M) / (1 - e * math.cos(E))
        return 2 * math.atan2(math.sqrt(1 + e) * math.sin(E / 2), math.sqrt(1 - e) * math.cos(E / 2))
    if e > 1:
        a = p / (e * e - 1)
        H = 2 * math.atanh(math.sqrt((e - 1) / (e + 1)) * math.tan(anomaly / 2))
        M = e * math.sinh(H) - H + math.sqrt(mu / a ** 3) * t
        H = math.asinh(M / e)
        for _ in range(200):
            H -= (e * math.sinh(H) - H - M) / (e * math.cosh(H) - 1)
        return 2 * math.atan(math.sqrt((e + 1) / (e - 1)) * math.tanh(H / 2))
    # Barker: tan(f/2) + tan^3(f/2)/3 = 2 sqrt(mu / p^3) t + const, a cubic with one real root
    D = math.tan(anomaly / 2)
    B = D + D ** 3 / 3 + 2 * math.sqrt(mu / p ** 3) * t
    s = np.cbrt(1.5 * B + math.sqrt(2.25 * B * B + 1))
    return 2 * math.atan(s - 1 / s)


@pytest.mark.parametrize("kind", ["elliptic", "hyperbolic", "parabolic"])
def test_solver_matches_the_classical_solutions(kind):
    # steps from 1e-6 of the local dynamical time to 30 periods, forwards and backwards; the classical
    # solution loses digits near apocentre of the most eccentric ellipses (E - e sin E), so the bound is 1e-9
    worst = 0.0
    for trial in range(60):
        mu = RNG.uniform(0.5, 2.0)
        p = RNG.uniform(0.2, 3.0)
        e = {"elliptic": RNG.uniform(0.0, 0.99), "hyperbolic": RNG.uniform(1.01, 5.0), "parabolic": 1.0}[kind]
        limit = math.acos(-1 / e) if e >= 1 else math.pi
        f0 = RNG.uniform(-0.9, 0.9) * limit
        frame = random_frame()
        pos, vel = conic_state(p, e, f0, mu, frame)
        scale = math.sqrt(p ** 3 / mu)
        t = scale * RNG.choice([1e-6, 1e-2, 0.3, 3.0, 30.0, 200.0]) * RNG.uniform(0.5, 1.0) * RNG.choice([-1, 1])
        f1 = true_anomaly_after(p, e, f0, mu, t)
        want_pos, want_vel = conic_state(p, e, f1, mu, frame)
        got_pos, got_vel = drifted(pos, vel, mu, t)
        worst = max(worst, np.linalg.norm(got_pos[0] - want_pos) / np.linalg.norm(want_pos),
                    np.linalg.norm(got_vel[0] - want_vel) / np.linalg.norm(want_vel))
    assert worst < 1e-9, worst


def test_solver_near_the_parabola_against_ias15():
    # e = 1 +- 1e-9 .. 1e-4, bound and unbound, where the Stumpff series carries the solution
    import rebound

    worst = 0.0
    for trial in range(24):
        r0 = RNG.normal(size=3)
        direction = np.cross(r0, RNG.normal(size=3))
        direction /= np.linalg.norm(direction)
        speed = math.sqrt(2 / np.linalg.norm(r0)) * (1 + RNG.choice([-1, 1]) * 10 ** RNG.uniform(-9, -4))
        v0 = speed * (0.6 * direction + 0.8 * r0 / np.linalg.norm(r0))
        t = RNG.uniform(0.1, 20.0)
        got, _ = drifted(r0, v0, 1.0, t)
        sim = rebound.Simulation()
        sim.add(m=1.0)
        sim.add(m=0.0, x=r0[0], y=r0[1], z=r0[2], vx=v0[0], vy=v0[1], vz=v0[2])
        sim.integrate(t, exact_finish_time=1)
        want = np.array(sim.particles[1].xyz) - np.array(sim.particles[0].xyz)
        worst = max(worst, np.linalg.norm(got[0] - want) / np.linalg.norm(want))
    assert worst < 1e-11, worst  # IAS15's own error is ~1e-15 per orbit


def test_radial_orbit_follows_the_radial_kepler_solution():
    # a body thrown straight out: r = a (1 - cos E), t = sqrt(a^3/mu) (E - sin E), up to its return near the centre
    mu, a = 1.0, 1.0
    direction = np.array([1.0, 2.0, -2.0]) / 3.0
    E0 = 0.3
    r0 = a * (1 - math.cos(E0))
    v0 = math.sqrt(mu * (2 / r0 - 1 / a))
    t0 = math.sqrt(a ** 3 / mu) * (E0 - math.sin(E0))
    for E1 in (0.5, 2.0, math.pi, 5.0, 6.0):
        t = math.sqrt(a ** 3 / mu) * (E1 - math.sin(E1)) - t0
        pos, vel = drifted(r0 * direction, v0 * direction, mu, t)
        assert np.linalg.norm(pos[0] - a * (1 - math.cos(E1)) * direction) < 1e-12
        energy = 0.5 * vel[0] @ vel[0] - mu / np.linalg.norm(pos[0])
        assert abs(energy + mu / (2 * a)) < 1e-12


def test_drifts_compose_and_reverse():
    # the flow of a Hamiltonian: two drifts are one, and a drift backwards undoes one (to round-off)
    pos = RNG.normal(size=(200, 3))
    vel = RNG.normal(size=(200, 3)) * 0.8  # bound and unbound orbits
    one, one_v = pos.copy(), vel.copy()
    drift_about_fixed(one, one_v, np.zeros(3), 1.0, 0.7)
    drift_about_fixed(one, one_v, np.zeros(3), 1.0, 0.5)
    both, both_v = pos.copy(), vel.copy()
    drift_about_fixed(both, both_v, np.zeros(3), 1.0, 1.2)
    scale = np.linalg.norm(both, axis=1)[:, None]
    assert np.abs((one - both) / scale).max() < 1e-11
    drift_about_fixed(both, both_v, np.zeros(3), 1.0, -1.2)
    assert np.abs(both - pos).max() < 1e-11 * np.abs(pos).max()
    assert np.abs(both_v - vel).max() < 1e-11 * np.abs(vel).max()


def test_short_steps_are_solved_as_kepler_increments_solves_them():
    # the drift solves a block's short steps in vectorised loops (short_step_increments, then
    # second_iteration_increments) and the rest with kepler_increments; each must give what kepler_increments gives
    # for each body, to the bit.  A disc's near-circular orbits at steps of 1e-4 to 1e-2 of their period take the
    # short paths; unbound orbits, long and backward steps and a body at the centre do not
    from diskjet.core.kepler import (BLOCK, SECOND_TRY, kepler_increments, second_iteration_increments,
                                     short_step_increments)

    n = 3 * BLOCK + 17  # several blocks and a partial one
    radius = RNG.uniform(1.0, 150.0, n)
    phi = RNG.uniform(0.0, 2.0 * math.pi, n)
    circular = np.sqrt(1.0 / radius) * RNG.uniform(0.97, 1.03, n)
    disc = np.stack([radius * np.cos(phi), radius * np.sin(phi), 0.05 * radius * RNG.normal(size=n)], axis=1)
    disc_v = np.stack([-circular * np.sin(phi), circular * np.cos(phi), 0.01 * circular * RNG.normal(size=n)], axis=1)
    mixed = RNG.normal(size=(n, 3)) * RNG.lognormal(0.0, 1.0, (n, 1))
    mixed_v = RNG.normal(size=(n, 3)) * RNG.lognormal(0.0, 1.0, (n, 1))
    mixed[:3] = 0.0  # at the centre
    mixed_v[3:6] = 0.0  # radial, from rest
    mixed_v[6:9] = mixed[6:9] * 0.3  # radial, moving out
    cases = [(disc, disc_v, dt) for dt in (2e-3, 0.05, 1.0)] + [(mixed, mixed_v, dt) for dt in (1e-5, 0.05, 3.0, -0.05)]
    for pos, vel, dt in cases:
        drifted_pos, drifted_vel = pos.copy(), vel.copy()
        drift_about_fixed(drifted_pos, drifted_vel, np.zeros(3), 1.0, dt)
        expected = np.array([kepler_increments(*pos[i], *vel[i], 1.0, dt) for i in range(n)])
        assert np.array_equal(drifted_pos, pos + expected[:, :3])
        assert np.array_equal(drifted_vel, vel + expected[:, 3:])
    # the short path is taken where it should be, and what it finds is kepler_increments' answer: the disc's
    # near-circular orbits at a step of 0.03 (at most 0.03 of their radian) in one Halley step; three eccentric
    # orbits (e = 0.6, pericentre at 1, away from it), where the third-order guess misses by more, in two
    block, block_v = disc[:BLOCK].copy(), disc_v[:BLOCK].copy()
    e, anomaly = 0.6, np.array([-1.2, 0.9, 0.3])
    radius = (1.0 + e) / (1.0 + e * np.cos(anomaly))
    block[:3] = np.stack([radius * np.cos(anomaly), radius * np.sin(anomaly), 0.0 * anomaly], axis=1)
    block_v[:3] = np.stack([-np.sin(anomaly), e + np.cos(anomaly), 0.0 * anomaly], axis=1) / math.sqrt(1.0 + e)
    dt = 0.03
    work = np.empty((14, BLOCK))
    work[0:3] = block.T
    work[3:6] = block_v.T
    work[6] = 1.0
    short_step_increments(work, dt, BLOCK)
    found = np.flatnonzero(work[13] == 1.0)
    assert found.size == BLOCK - 3 and found[0] == 3  # all but the eccentric ones
    assert np.all(work[13, :3] == SECOND_TRY)  # marked for a second step
    expected = np.array([kepler_increments(*block[i], *block_v[i], 1.0, dt) for i in range(BLOCK)])
    assert np.array_equal(work[7:13, found].T, expected[found])
    before = work[7:14].copy()
    second_iteration_increments(work, dt, BLOCK)
    assert np.array_equal(work[7:14, found], before[:, found])  # the columns solved already are left alone
    assert np.all(work[13] == 1.0)  # and the second iteration solves the eccentric ones
    assert np.array_equal(work[7:13].T, expected)
    work[0:3] = mixed[:BLOCK].T
    work[3:6] = mixed_v[:BLOCK].T
    short_step_increments(work, 1e-5, BLOCK)
    assert 0 < np.count_nonzero(work[13] == 1.0) < BLOCK  # the unbound orbits need the full solve
    assert np.all(work[13, :3] == 0.0)  # at the centre: the straight line of kepler_increments
    found = np.flatnonzero(work[13] == 1.0)
    expected = np.array([kepler_increments(*mixed[i], *mixed_v[i], 1.0, 1e-5) for i in found])
    assert np.array_equal(work[7:13, found].T, expected)


def test_one_halley_step_solves_a_near_circular_step_up_to_the_stumpff_series_limit():
    # the third-order Taylor guess of the universal anomaly: a circular orbit's step of up to 0.09 of its radian
    # (the short series ends at 0.1) is solved by the first Halley step (with the second-order guess a step of 0.05
    # of a radian took two, and its block a second pass)
    from diskjet.core.kepler import BLOCK, SECOND_TRY, kepler_increments, short_step_increments

    radius = np.linspace(1.0, 2.0, BLOCK)
    phi = np.linspace(0.0, 2.0 * math.pi, BLOCK, endpoint=False)
    work = np.zeros((14, BLOCK))
    work[0], work[1] = radius * np.cos(phi), radius * np.sin(phi)
    work[3], work[4] = -np.sin(phi) / np.sqrt(radius), np.cos(phi) / np.sqrt(radius)
    work[6] = 1.0
    short_step_increments(work, 0.09, BLOCK)  # 0.09 rad at radius 1, 0.032 at 2
    assert np.all(work[13] == 1.0)
    expected = np.array([kepler_increments(*work[0:6, k], 1.0, 0.09) for k in range(BLOCK)])
    assert np.array_equal(work[7:13].T, expected)
    short_step_increments(work, 0.2, BLOCK)  # beyond the series' limit at the inner edge: the full solve there
    assert work[13, 0] == 0.0 and work[13, -1] == 1.0 and not np.any(work[13] == SECOND_TRY)


@pytest.mark.parametrize("dt", [1e-3, 0.05, 2.0])
def test_moving_centre_kepler_step_is_each_bodys_kepler_increments(dt):
    # the moving centre's Kepler step (the first jump, the orbit of mu_b, back to u) of every body, whichever path
    # solves it (short steps, second iterations near the inner edge, long steps that skip the short path), is
    # what kepler_increments gives for that body, and the chunk's sums are those of the rows in order
    from diskjet.core.kepler import _kepler_heliocentric, kepler_increments

    n = 1000  # one chunk (below the serial threshold), several blocks
    radius = np.sort(RNG.uniform(0.3, 150.0, n))[::-1]  # the inner edge last: blocks that miss follow ones that do not
    phi = RNG.uniform(0.0, 2.0 * math.pi, n)
    speed = np.sqrt(1.0 / radius) * RNG.uniform(0.9, 1.1, n)
    pos = np.stack([radius * np.cos(phi), radius * np.sin(phi), 0.05 * radius * RNG.normal(size=n)], axis=1)
    vel = np.stack([-speed * np.sin(phi), speed * np.cos(phi), 0.02 * speed * RNG.normal(size=n)], axis=1)
    mass = RNG.uniform(0.5, 1.5, n) * 1e-6
    centre, v_cm, jump = np.array([0.01, -0.02, 0.003]), np.array([1e-4, 2e-4, -1e-4]), np.array([3e-5, -1e-5, 2e-5])
    m_c, G = 1.0, 1.0
    got_pos, got_vel, partial = pos.copy(), vel.copy(), np.zeros((1, 9))
    _kepler_heliocentric(got_pos, got_vel, mass, centre, v_cm, jump, m_c, G, dt, True, partial)
    half = 0.5 * dt
    own = mass * (1.0 / m_c)
    u = vel - v_cm
    q = pos - centre + half * (jump - own[:, None] * u)
    scale = 1.0 + own
    w = u * scale[:, None]
    inv_scale = 1.0 / scale
    sums = np.zeros(9)
    for i in range(n):
        increments = kepler_increments(*q[i], *w[i], G * m_c * scale[i], dt)
        new_q = q[i] + np.array(increments[:3])
        new_u = (w[i] + np.array(increments[3:])) * inv_scale[i]
        assert np.array_equal(got_pos[i], new_q) and np.array_equal(got_vel[i], new_u), i
        for k in range(3):
            sums[k] += mass[i] * new_u[k]
            sums[3 + k] += mass[i] * new_q[k]
            sums[6 + k] += mass[i] * mass[i] * new_u[k]
    assert np.array_equal(partial[0], sums)


def test_a_lone_body_about_a_moving_centre_is_the_two_body_problem():
    # the reduced-mass form: one body of a tenth of the centre's mass, any step, the exact relative orbit
    # (mu = G (M + m)), the centre of mass in uniform motion, the momentum unchanged
    pos = np.array([[1.0, 0.2, 0.1]])
    vel = np.array([[0.1, 1.1, 0.05]])
    mass = np.array([0.1])
    sink_pos = np.array([[0.05, -0.02, 0.0]])
    sink_vel = np.array([[0.3, -0.1, 0.02]])
    sink_mass = np.array([1.0])
    p0 = mass[0] * vel[0] + sink_vel[0]
    x_cm0 = (mass[0] * pos[0] + sink_pos[0]) / 1.1
    rel_pos, rel_vel = drifted(pos[0] - sink_pos[0], vel[0] - sink_vel[0], 1.1, 7.3)
    drift_about_centre(pos, vel, mass, sink_pos, sink_vel, sink_mass, np.array([True]), 0, 1.0, 7.3)
    assert np.allclose(pos[0] - sink_pos[0], rel_pos[0], rtol=0, atol=1e-13)
    assert np.allclose(vel[0] - sink_vel[0], rel_vel[0], rtol=0, atol=1e-13)
    assert np.allclose(mass[0] * vel[0] + sink_vel[0], p0, rtol=0, atol=1e-15)
    assert np.allclose((mass[0] * pos[0] + sink_pos[0]) / 1.1, x_cm0 + p0 / 1.1 * 7.3, rtol=0, atol=1e-13)


# ------------------------------------------------------------------------- the integrators
def energy_of(sim):
    """Kinetic plus point-mass potential energy of the sinks and particles (code units)."""
    cm, s = sim.central_mass, sim.state
    m = np.concatenate([cm.mass_code, s["mass"]])
    x = np.concatenate([cm.position_code, s["position"]])
    v = np.concatenate([cm.velocity_code, s["velocity"]])
    d = np.linalg.norm(x[:, None] - x[None], axis=2)
    pairs = np.triu_indices(m.size, 1)
    return 0.5 * float(np.sum(m[:, None] * v ** 2)) - float(np.sum(m[pairs[0]] * m[pairs[1]] / d[pairs]))


def orbit_run(sim, period, orbits=100, samples=100):
    """Relative energy errors at ``samples`` times over ``orbits`` periods, and the body's final relative state."""
    unit = sim.units.unit("time")
    e0 = energy_of(sim)
    errors = []
    for k in range(1, samples + 1):
        sim.evolve(orbits * period * k / samples * unit)
        errors.append(abs(energy_of(sim) / e0 - 1))
    return np.array(errors)


def exact_after(sim, rel_pos, rel_vel, mu):
    """Where the exact relative orbit puts the body after the simulation's time (code units)."""
    pos, _ = drifted(rel_pos, rel_vel, mu, sim.time_code)
    return pos[0]


def test_particle_about_a_fixed_central_mass_keeps_its_orbit_at_the_defaults():
    # e = 0.5, a = 1 AU, 1 M_sun, default steps (orbit_fraction 0.02): the leapfrog loses 7% of |E| in 100
    # orbits and ends 0.7 AU from the exact position; the Kepler drift keeps both at round-off
    e = 0.5
    vp = math.sqrt((1 + e) / (1 - e))
    runs = {}
    for integrator in ("default", "leapfrog"):
        p = diskjet.Particles(position=[[1 - e, 0, 0]] * u.AU, velocity=[[0, vp, 0]] * UNITS.unit("velocity"),
                              mass=1e-10 * u.M_sun, units=UNITS)
        stepping = diskjet.TimeStepping() if integrator == "default" else diskjet.TimeStepping(integrator=integrator)
        sim = diskjet.Simulation(p, units=UNITS, central_mass=diskjet.CentralMass(mass=1 * u.M_sun, fixed=True),
                                 timestepping=stepping)
        assert sim.integrator.name == ("kepler" if integrator == "default" else "global")
        errors = orbit_run(sim, 2 * math.pi)
        miss = np.linalg.norm(sim.state["position"][0] - exact_after(sim, [1 - e, 0, 0], [0, vp, 0], 1.0))
        runs[integrator] = errors, miss
        print(f"\n{integrator}: max |dE/E| {errors.max():.2e}, final distance from the exact orbit {miss:.2e} AU")
    errors, miss = runs["default"]  # the default about a central mass is the Kepler drift
    assert errors.max() < 1e-12  # the target is 1e-4 with no secular growth: round-off has none to show
    assert miss < 1e-8  # target 0.01 AU
    errors, miss = runs["leapfrog"]
    assert errors.max() > 1e-3 and miss > 0.1  # what the target asks the default settings to fix


@pytest.mark.parametrize("fixed", [False, True])
@pytest.mark.parametrize("block", [False, True])
def test_kepler_scene_e05_100_orbits(fixed, block):
    scene = load_scene("kepler", overrides=["eccentricity=0.5", f"fixed_sink={str(fixed).lower()}",
                                            "run.integrator=kepler", f"run.block={str(block).lower()}"])
    sim = scene.build()
    cm, s = sim.central_mass, sim.state
    rel_pos = s["position"][0] - cm.position_code[0]
    rel_vel = s["velocity"][0] - cm.velocity_code[0]
    mu = 1.0 if fixed else 1.001
    period = 2 * math.pi * math.sqrt(1.0 / 1.001)
    errors = orbit_run(sim, period)
    miss = np.linalg.norm(s["position"][0] - cm.position_code[0] - exact_after(sim, rel_pos, rel_vel, mu))
    print(f"\nfixed {fixed}, block {block}: {sim.steps_taken} steps, max |dE/E| {errors.max():.2e}, "
          f"distance from the exact orbit {miss:.2e} AU")
    assert errors.max() < 1e-12  # target 1e-4, no secular growth
    assert miss < 1e-8  # target 0.01 AU


def sun_jupiter_saturn_sim(**timestepping):
    from test_gravity_rebound import sun_jupiter_saturn

    masses, xyz, v = sun_jupiter_saturn()
    sun = diskjet.CentralMass(mass=masses[0] * u.M_sun, position=xyz[0] * u.AU,
                              velocity=v[0] * UNITS.unit("velocity"))
    planets = diskjet.Particles(position=xyz[1:] * u.AU, velocity=v[1:] * UNITS.unit("velocity"),
                                mass=masses[1:] * u.M_sun, units=UNITS)
    return diskjet.Simulation(planets, units=UNITS, central_mass=sun,
                              self_gravity=diskjet.SelfGravity(method="direct", softening=0 * u.AU),
                              timestepping=diskjet.TimeStepping(integrator="kepler", **timestepping))


@pytest.mark.parametrize("block", [False, True])
def test_sun_jupiter_saturn_10_jupiter_orbits_against_ias15(block):
    # default steps (50 per Jupiter orbit): Jupiter 2.7e-4 AU (global) / 1.3e-4 AU (block) from IAS15, Saturn
    # 5.6e-4 / 1.8e-3 AU; the leapfrog at the same steps: 2.0 AU (38% of a_J); the target is 1% of a_J
    from diskjet.validation.rebound import compare_with_rebound

    a_jupiter = 5.20336
    period = 2 * math.pi * math.sqrt(a_jupiter ** 3 / (1 + 9.547919e-4))
    sim = sun_jupiter_saturn_sim(block=block)
    ds = compare_with_rebound(sim, 10 * period * UNITS.unit("time"), n_outputs=10)
    dx = ds.position_difference.isel(time=-1).values
    print(f"\nblock {block}: {sim.steps_taken} steps, |dx| Sun, Jupiter, Saturn {dx} AU, "
          f"max |dE/E| {float(np.abs(ds.energy_error_diskjet).max()):.1e}")
    assert dx.max() < 1e-3 * a_jupiter
    assert float(np.abs(ds.energy_error_diskjet).max()) < 2e-6
    # the drift and the pair kicks keep L exactly; block steps kick the planets' mutual pull with each one's own
    # step (Jupiter and Saturn sit in different bins), which does not (1e-6 measured)
    assert float(ds.angular_momentum_error_diskjet.max()) < (1e-5 if block else 1e-12)


@pytest.mark.parametrize("block", [False, True])
def test_jupiter_as_a_second_sink_against_ias15(block):
    # Jupiter a sink of its own, Saturn a particle: the pull between the centre and Jupiter is the drift's, the
    # Jupiter-Saturn pull and Jupiter's reflex are kicked; 10 Jupiter orbits at the default steps
    from diskjet.validation.rebound import compare_with_rebound
    from test_gravity_rebound import sun_jupiter_saturn

    masses, xyz, v = sun_jupiter_saturn()
    sinks = [diskjet.Sink(mass=m * u.M_sun, position=x * u.AU, velocity=w * UNITS.unit("velocity"))
             for m, x, w in zip(masses[:2], xyz[:2], v[:2])]
    saturn = diskjet.Particles(position=xyz[2:] * u.AU, velocity=v[2:] * UNITS.unit("velocity"),
                               mass=masses[2:] * u.M_sun, units=UNITS)
    sim = diskjet.Simulation(saturn, units=UNITS, central_mass=diskjet.CentralMass(sinks=sinks),
                             timestepping=diskjet.TimeStepping(integrator="kepler", block=block))
    assert sim.central_mass.centre == 0
    period = 2 * math.pi * math.sqrt(5.20336 ** 3 / (1 + 9.547919e-4))
    ds = compare_with_rebound(sim, 10 * period * UNITS.unit("time"), n_outputs=5)
    dx = ds.position_difference.isel(time=-1).values
    print(f"\nblock {block}: |dx| Sun, Jupiter, Saturn {dx} AU")
    assert dx.max() < 1e-3 * 5.20336  # as with Jupiter a particle (3e-4 AU measured)
    assert float(ds.angular_momentum_error_diskjet.max()) < (1e-5 if block else 1e-12)


def test_drift_does_not_depend_on_the_threads():
    # the sums of the moving centre's drift are made per chunk of rows in a fixed order
    import numba

    rng = np.random.default_rng(7)
    n = 5000  # above the serial threshold: 64 chunks
    pos = rng.normal(size=(n, 3))
    vel = rng.normal(size=(n, 3)) * 0.7
    mass = rng.uniform(0.5, 1.5, n) * 1e-6
    results = []
    for threads in (1, min(2, numba.config.NUMBA_NUM_THREADS)):
        numba.set_num_threads(threads)
        arrays = [pos.copy(), vel.copy(), mass, np.zeros((1, 3)), np.array([[0.01, 0.0, 0.0]]), np.ones(1)]
        drift_about_centre(*arrays, np.array([True]), 0, 1.0, 0.3)
        results.append(arrays)
    numba.set_num_threads(1)
    for a, b in zip(*results):
        assert np.array_equal(a, b)


def test_moving_centre_keeps_momentum_and_angular_momentum():
    # eight heavy bodies (1e-3 of the sink each) on inclined eccentric orbits pull the sink about: the drift
    # keeps the total momentum (zero) and angular momentum to round-off, the kicks have nothing to add
    scene = load_scene("kepler", overrides=["n_particles=8", "eccentricity=0.3", "outer_semi_major_axis=\"4 AU\"",
                                            "max_inclination=0.5", "run.integrator=kepler"])
    sim = scene.build()
    cm, s = sim.central_mass, sim.state

    def totals():
        p = cm.mass_code[0] * cm.velocity_code[0] + (s["mass"][:, None] * s["velocity"]).sum(axis=0)
        L = cm.mass_code[0] * np.cross(cm.position_code[0], cm.velocity_code[0]) + (
            s["mass"][:, None] * np.cross(s["position"], s["velocity"])).sum(axis=0)
        return p, L

    p0, L0 = totals()
    sim.evolve(30 * 2 * math.pi * sim.units.unit("time"))  # 30 orbits at 1 AU (G = 1)
    p1, L1 = totals()
    scale = cm.mass_code[0] * 1.0  # sink mass times the orbital speed at 1 AU
    assert np.abs(p1 - p0).max() < 1e-15 * scale
    assert np.linalg.norm(L1 - L0) < 1e-13 * np.linalg.norm(L0)


@pytest.mark.parametrize("block", [False, True])
def test_accretion_onto_a_moving_centre_keeps_the_totals(block):
    # a body from apocentre plunging to 0.05 AU inside a 0.1 AU accretion radius is accreted; another stays;
    # mass, momentum and angular momentum of sinks plus particles are kept to round-off
    e_plunge = 0.95
    pos = [[1 + e_plunge, 0, 0], [0, 2.0, 0]]
    vel = [[0, math.sqrt((1 - e_plunge) / (1 + e_plunge)), 0], [-math.sqrt(0.5), 0, 0]]
    p = diskjet.Particles(position=pos * u.AU, velocity=vel * UNITS.unit("velocity"), mass=1e-3 * u.M_sun,
                          units=UNITS)
    sink = diskjet.CentralMass(mass=1 * u.M_sun, accretion_radius=0.1 * u.AU)
    sim = diskjet.Simulation(p, units=UNITS, central_mass=sink,
                             timestepping=diskjet.TimeStepping(integrator="kepler", block=block))

    def totals():
        cm, s = sim.central_mass, sim.state
        m = cm.mass_code.sum() + s["mass"].sum()
        mom = (cm.mass_code[:, None] * cm.velocity_code).sum(axis=0) + (s["mass"][:, None] * s["velocity"]).sum(0)
        L = cm.angular_momentum_code() + (s["mass"][:, None] * np.cross(s["position"], s["velocity"])).sum(0)
        return m, mom, L

    m0, p0, L0 = totals()
    sim.evolve(2 * math.pi * UNITS.unit("time"))  # pericentre of the plunging orbit at half a period
    m1, p1, L1 = totals()
    assert sim.n == 1 and int(sim.central_mass.accreted_number[0]) == 1
    assert abs(m1 - m0) < 1e-15
    assert np.abs(p1 - p0).max() < 1e-15
    assert np.abs(L1 - L0).max() < 1e-15


def charged_orbit(integrator, block=False, gyration_factor=0.1):
    """A charged particle on the circular orbit about a fixed 1 M_sun sink in a uniform field B_z.

    With omega_c = (q/m) B = Omega_K at 1 AU, the circular speed balances gravity and the outward Lorentz
    force: Omega^2 + omega_c Omega = Omega_K^2, Omega = (sqrt(5) - 1)/2 in code units.
    """
    omega = (math.sqrt(5.0) - 1.0) / 2.0
    p = diskjet.Particles(position=[[1.0, 0, 0]] * u.AU, velocity=[[0, omega, 0]] * UNITS.unit("velocity"),
                          mass=1e-10 * u.M_sun, charge_to_mass=[1.0] * UNITS.unit("charge_to_mass"), units=UNITS)
    field = diskjet.Lorentz(diskjet.UniformField(B=[0, 0, 1.0] * UNITS.unit("magnetic_field")),
                            gyration_factor=gyration_factor)
    sim = diskjet.Simulation(p, units=UNITS, field=field,
                             central_mass=diskjet.CentralMass(mass=1 * u.M_sun, fixed=True),
                             timestepping=diskjet.TimeStepping(integrator=integrator, block=block))
    return sim, omega


@pytest.mark.parametrize("block", [False, True])
def test_charged_particle_kick_stays_the_magnetic_rotation(block):
    # the kick is the rotation only (the centre's pull is the drift's): it keeps |v| at fixed x, the drift keeps
    # the Kepler energy, so E = v^2/2 - GM/r is kept to round-off (3e-15; the leapfrog, which kicks gravity too: 1.2e-6)
    sim, omega = charged_orbit("kepler", block)
    period = 2 * math.pi / omega

    def energy():
        return 0.5 * float(sim.state["velocity"][0] @ sim.state["velocity"][0]) - 1 / np.linalg.norm(
            sim.state["position"][0])

    e0 = energy()
    radii = []
    for k in range(1, 41):
        sim.evolve(20 * period * k / 40 * UNITS.unit("time"))
        radii.append(np.linalg.norm(sim.state["position"][0]))
        assert abs(energy() / e0 - 1) < 1e-13
    x = sim.state["position"][0]
    phase = math.atan2(x[1], x[0])  # 20 whole orbits: 0 for the exact orbit
    print(f"\nblock {block}: {sim.steps_taken} steps, max |r - 1| {np.abs(np.array(radii) - 1).max():.1e} AU, "
          f"phase error {phase:.3f} rad after 20 orbits")
    # at C_g = 0.1 the gyration phase error of the default step: |r - 1| 7.6e-4 / 4.9e-4 AU, phase -0.106 / -0.069
    assert np.abs(np.array(radii) - 1).max() < 1.5e-3
    assert abs(phase) < 0.15


def test_charged_particle_converges_at_second_order():
    phases = []
    for factor in (0.1, 0.05):
        sim, omega = charged_orbit("kepler", gyration_factor=factor)
        sim.evolve(10 * 2 * math.pi / omega * UNITS.unit("time"))
        x = sim.state["position"][0]
        phases.append(abs(math.atan2(x[1], x[0])))
    assert 3.5 < phases[0] / phases[1] < 4.5, phases


def test_softened_centre_converges_to_the_softened_orbit():
    # a body deep inside the kernel support of a softened fixed sink (0.4 AU; the orbit stays near 0.15 AU):
    # the kick carries the softened pull less the point mass's, so the run converges at second order to the
    # softened orbit that the leapfrog at a tiny step gives; there the split is the wrong one (the drift bends
    # the path round a point mass that is not there and the kick undoes it): 0.089 / 0.023 AU at dt = 0.02 /
    # 0.01, a hundred times the leapfrog's 8e-4 / 2e-4 AU (see docs/physics.md)
    def run(integrator, dt):
        p = diskjet.Particles(position=[[0.15, 0, 0]] * u.AU, velocity=[[0, 1.6, 0.2]] * UNITS.unit("velocity"),
                              mass=1e-10 * u.M_sun, units=UNITS)
        sink = diskjet.CentralMass(mass=1 * u.M_sun, softening_length=0.4 * u.AU, fixed=True)
        sim = diskjet.Simulation(p, units=UNITS, central_mass=sink,
                                 timestepping=diskjet.TimeStepping(integrator=integrator))
        sim.evolve(3.0 * UNITS.unit("time"), dt=dt * UNITS.unit("time"))
        return sim.state["position"][0].copy()

    reference = run("leapfrog", 1e-4)
    errors = [np.linalg.norm(run("kepler", dt) - reference) for dt in (0.02, 0.01)]
    assert errors[0] < 0.12
    assert 3.5 < errors[0] / errors[1] < 4.5, errors


@pytest.mark.parametrize("block", [False, True])
def test_softened_moving_centre_keeps_momentum(block):
    # the centre takes the reaction of the softened difference it pulls with (block steps: with each
    # particle's own step, kick_reaction)
    rng = np.random.default_rng(4)
    r = rng.uniform(0.1, 0.5, 12)
    phi = rng.uniform(0, 2 * math.pi, 12)
    pos = np.column_stack([r * np.cos(phi), r * np.sin(phi), 0.05 * rng.normal(size=12)])
    vel = np.column_stack([-np.sin(phi), np.cos(phi), np.zeros(12)]) * 1.2
    p = diskjet.Particles(position=pos * u.AU, velocity=vel * UNITS.unit("velocity"), mass=1e-3 * u.M_sun,
                          units=UNITS)
    sink = diskjet.CentralMass(mass=1 * u.M_sun, softening_length=0.3 * u.AU)
    sim = diskjet.Simulation(p, units=UNITS, central_mass=sink,
                             timestepping=diskjet.TimeStepping(integrator="kepler", block=block))

    def momentum():
        cm, s = sim.central_mass, sim.state
        return cm.mass_code[0] * cm.velocity_code[0] + (s["mass"][:, None] * s["velocity"]).sum(axis=0)

    p0 = momentum()
    sim.evolve(2.0 * UNITS.unit("time"))
    assert np.abs(momentum() - p0).max() < 1e-15


def test_block_steps_keep_every_orbit():
    # test particles from 0.5 to 20 AU in bins of their own about a fixed sink: exact drifts, nothing to kick
    n = 40
    a = np.geomspace(0.5, 20, n)
    phi = np.linspace(0, 2 * math.pi, n, endpoint=False)
    e = 0.3
    pos = (a * (1 - e))[:, None] * np.column_stack([np.cos(phi), np.sin(phi), np.zeros(n)])
    speed = np.sqrt((1 + e) / (a * (1 - e)))
    vel = speed[:, None] * np.column_stack([-np.sin(phi), np.cos(phi), np.zeros(n)])
    p = diskjet.Particles(position=pos * u.AU, velocity=vel * UNITS.unit("velocity"), mass=1e-10 * u.M_sun,
                          units=UNITS)
    sim = diskjet.Simulation(p, units=UNITS, central_mass=diskjet.CentralMass(mass=1 * u.M_sun, fixed=True),
                             timestepping=diskjet.TimeStepping(integrator="kepler", block=True))
    order = np.argsort(sim.state["ids"])
    sim.evolve(20 * UNITS.unit("time"))
    s = sim.state
    back = np.argsort(s["ids"])
    energy = 0.5 * np.sum(s["velocity"][back] ** 2, axis=1) - 1 / np.linalg.norm(s["position"][back], axis=1)
    want = np.array([drifted(pos[k], vel[k], 1.0, sim.time_code)[0][0] for k in order])
    assert sim.integrator.name == "kepler_block" and sim.steps_taken > 20  # several bins in use
    assert np.abs(energy / (-1 / (2 * a)) - 1).max() < 1e-13
    assert np.abs(s["position"][back] - want).max() < 1e-11


@pytest.mark.parametrize("block", [False, True])
def test_neutral_disk_keeps_momentum(block):
    # SPH and viscosity kicks are pairwise and the sink's pull is the drift's: gas plus sink keep momentum to
    # round-off with global steps (3e-16 of sum m|v|); block steps kick a pair of different bins with each one's
    # own step, which does not keep it exactly with either drift (leapfrog 1.8e-7, Kepler 4.6e-8)
    scene = load_scene("accretion_disk", overrides=["n_particles=400", 'field_strength="0 G"',
                                                    "run.integrator=kepler", f"run.block={str(block).lower()}"])
    sim = scene.build()
    cm = sim.central_mass

    def momentum():
        s = sim.state
        return cm.momentum_code() + (s["mass"][:, None] * s["velocity"]).sum(axis=0)

    p0 = momentum()
    sim.evolve(0.05 * u.yr)
    scale = float(np.sum(sim.state["mass"] * np.linalg.norm(sim.state["velocity"], axis=1)))
    assert np.abs(momentum() - p0).max() < (1e-6 if block else 1e-14) * scale


def test_the_split_stays_with_its_simulation():
    # a CentralMass used by a Kepler run and then by a leapfrog run: the second is the plain leapfrog
    def build(integrator, sink):
        p = diskjet.Particles(position=[[1.0, 0, 0]] * u.AU, velocity=[[0, 1.0, 0]] * UNITS.unit("velocity"),
                              mass=1e-3 * u.M_sun, units=UNITS)
        return diskjet.Simulation(p, units=UNITS, central_mass=sink,
                                  timestepping=diskjet.TimeStepping(integrator=integrator))

    shared = diskjet.CentralMass(mass=1 * u.M_sun)
    build("kepler", shared).evolve(1 * UNITS.unit("time"))
    again = build("leapfrog", shared)
    fresh = build("leapfrog", diskjet.CentralMass(mass=1 * u.M_sun))
    for sim in (again, fresh):
        sim.evolve(3 * UNITS.unit("time"))
    assert shared.centre is None
    assert np.array_equal(again.state["position"], fresh.state["position"])


@pytest.mark.parametrize("block", [False, True])
def test_restart_is_bitwise_identical(tmp_path, block):
    scene = load_scene("kepler", overrides=["n_particles=3", "eccentricity=0.4", "outer_semi_major_axis=\"3 AU\"",
                                            "run.integrator=kepler", f"run.block={str(block).lower()}"])
    sim = scene.build()
    sim.evolve(2 * u.yr)
    sim.save_checkpoint(tmp_path / "c.npz", scene_text=scene.resolved_text())
    restored = diskjet.from_checkpoint(tmp_path / "c.npz")
    assert restored.integrator.name == sim.integrator.name
    sim.evolve(5 * u.yr)
    restored.evolve(5 * u.yr)
    for name in sim.state:
        assert np.array_equal(sim.state[name], restored.state[name]), name
    assert np.array_equal(sim.central_mass.position_code, restored.central_mass.position_code)


# ---------------------------------------------------------------------------------- bad input
def test_kepler_needs_a_central_mass():
    p = diskjet.Particles(position=[[1.0, 0, 0]] * u.AU, velocity=[[0, 1.0, 0]] * UNITS.unit("velocity"),
                          mass=1 * u.M_sun, units=UNITS)
    with pytest.raises(ValueError, match=r"integrator='kepler'.*CentralMass"):
        diskjet.Simulation(p, units=UNITS, timestepping=diskjet.TimeStepping(integrator="kepler"),
                           self_gravity=diskjet.SelfGravity(method="direct", softening=0 * u.AU))


def test_bad_settings_name_the_parameter():
    with pytest.raises(ValueError, match="kepler_orbit_fraction"):
        diskjet.TimeStepping(integrator="leapfrog", kepler_orbit_fraction=0.1)
    # "auto" is the leapfrog without a central mass, where the fraction has no orbit to apply to
    with pytest.raises(ValueError, match="kepler_orbit_fraction.*CentralMass"):
        diskjet.Simulation(diskjet.Particles(position=[[1.0, 0, 0]] * u.AU, velocity=[[0, 1.0, 0]] * u.km / u.s,
                                             mass=[1e-9] * u.solMass),
                           timestepping=diskjet.TimeStepping(kepler_orbit_fraction=0.1))
    with pytest.raises(ValueError, match="integrator"):
        diskjet.TimeStepping(integrator="rk4")
    with pytest.raises(ValueError, match="kepler_orbit_fraction"):
        diskjet.TimeStepping(integrator="kepler", kepler_orbit_fraction=-0.1)
    with pytest.raises(ValueError, match="integrator"):
        load_scene("kepler", overrides=["run.integrator=whfast"])


def test_relaxed_orbit_fraction_applies_to_the_centre_only():
    # kepler_orbit_fraction sets the orbit criterion about the centre: 0.1 of Jupiter's period (Jupiter
    # closest), the default 0.02 of it
    steps = {}
    for fraction in (None, 0.1):
        sim = sun_jupiter_saturn_sim(kepler_orbit_fraction=fraction)
        sim.initialise()
        steps[fraction] = float(sim.integrator.next_step())
    r = np.linalg.norm(sim.state["position"] - sim.central_mass.position_code[0], axis=1).min()
    period = 2 * math.pi * math.sqrt(r ** 3 / float(sim.central_mass.mass_code[0]))
    assert steps[None] == pytest.approx(0.02 * period, rel=1e-12)
    assert steps[0.1] == pytest.approx(0.1 * period, rel=1e-12)

"""Gyration of charged particles: period, Larmor radius, speed, motion along B, sense of rotation, stability.

All runs use Simulation(hydro=None) in code units of an AU / solar-mass
system; a field of ``w`` code units on a particle of q/m = 1 code unit gyrates
at ``|omega_c| = w`` per code time.
"""
import astropy.units as u
import numpy as np
import pytest

import diskjet
from diskjet.physics.fields import DEFAULT_GYRATION_FACTOR
from helpers import Pull, one_thread  # noqa: F401 (one_thread applies to every test here)

UNITS = diskjet.UnitSystem(u.AU, u.M_sun)
EPS = np.finfo(float).eps


def code(kind):
    return UNITS.unit(kind)


def make(pos, vel, qm, field, gyration_factor=DEFAULT_GYRATION_FACTOR, rotation="exact", fixed=None, pull=None):
    pos = np.atleast_2d(np.asarray(pos, float))
    vel = np.atleast_2d(np.asarray(vel, float))
    qm = np.broadcast_to(np.asarray(qm, float), (len(pos),))
    p = diskjet.Particles(position=pos * code("length"), velocity=vel * code("velocity"), mass=1e-10 * code("mass"),
                          charge_to_mass=qm * code("charge_to_mass"), units=UNITS)
    ts = diskjet.TimeStepping(fixed_step=fixed * code("time")) if fixed else None
    piece = diskjet.Lorentz(field, gyration_factor=gyration_factor, rotation=rotation)
    return diskjet.Simulation(p, units=UNITS, field=piece, central_mass=pull, timestepping=ts)


def uniform(b):
    return diskjet.UniformField(B=np.asarray(b, float) * code("magnetic_field"))


def circle_fit(xy):
    """Centre and radius of the least-squares circle through points (N, 2)."""
    x, y = xy[:, 0], xy[:, 1]
    c, *_ = np.linalg.lstsq(np.c_[2 * x, 2 * y, np.ones_like(x)], x * x + y * y, rcond=None)
    return c[:2], np.sqrt(c[2] + c[0] ** 2 + c[1] ** 2)


def run_recording(sim, t_end):
    positions = []
    sim.evolve(t_end=t_end * code("time"), callback=lambda s: positions.append(s.state["position"].copy()))
    return np.array(positions)


W, V_PERP, V_PAR = 3.0, 2.0, 0.7
PERIOD = 2 * np.pi / W


# ------------------------------------------------------------------------------ period and radius
def test_period_is_exact_with_the_default_step():
    # the exact rotation turns v by |omega_c| dt per step, whatever dt: after one period (63 default
    # steps and a shortened last one) v is back to its start to round-off, and at any time its phase
    # is -|omega_c| t (q > 0 turns clockwise about B)
    sim = make([0.5, 0.2, 0.0], [V_PERP, 0, V_PAR], 1.0, uniform([0, 0, W]))
    assert sim.timestep.to_value(code("time")) == pytest.approx(DEFAULT_GYRATION_FACTOR / W, rel=1e-14)
    sim.evolve(t_end=0.37 * PERIOD * code("time"))
    v = sim.state["velocity"][0]
    phase = np.arctan2(v[1], v[0])
    assert abs(np.angle(np.exp(1j * (phase + W * sim.time_code)))) < 1e-13
    sim.evolve(t_end=PERIOD * code("time"))
    assert sim.steps_taken == 64
    # 128 rotations, each exact to a rounding of its angle
    np.testing.assert_allclose(sim.state["velocity"][0], [V_PERP, 0, V_PAR], rtol=0, atol=1e-13 * V_PERP)


@pytest.mark.parametrize("steps_per_period", [63, 126, 252])
def test_larmor_radius(steps_per_period):
    # positions at the step ends lie on the circle through the chords of the leapfrog drift,
    # radius (v/w) (theta/2) / sin(theta/2) with theta = w dt: 1 + theta^2/24 times v_perp/|omega_c|
    dt = PERIOD / steps_per_period
    theta = W * dt
    sim = make([0.5, 0.2, 0.0], [V_PERP, 0, V_PAR], 1.0, uniform([0, 0, W]), fixed=dt)
    x = run_recording(sim, PERIOD)[:, 0]
    centre, radius = circle_fit(x[:, :2])
    larmor = V_PERP / W
    assert radius / (larmor * (theta / 2) / np.sin(theta / 2)) - 1 == pytest.approx(0, abs=1e-12)
    error = radius / larmor - 1
    assert error == pytest.approx(theta ** 2 / 24, rel=1e-3)          # second order in dt
    assert error < 1e-3                                                 # 0.1% at (and below) the default step
    # the guiding centre of a q > 0 particle starting at x0 with v = +x lies at x0 - r y (right-hand rule)
    np.testing.assert_allclose(centre, [0.5, 0.2 - radius], atol=1e-12)


def test_boris_rotation_lags_in_phase_as_second_order():
    # Boris turns by 2 atan(w dt / 4) per half kick: the phase after n steps is known exactly, and its error
    # against the true gyration falls as dt^2
    errors = []
    for steps in (50, 100, 200):
        dt = PERIOD / steps
        sim = make([0, 0, 0], [V_PERP, 0, 0], 1.0, uniform([0, 0, W]), rotation="boris", fixed=dt)
        sim.evolve(t_end=PERIOD * code("time"))
        v = sim.state["velocity"][0]
        turned = np.angle(np.exp(-1j * np.arctan2(v[1], v[0])))  # clockwise angle turned past one period
        expected = np.angle(np.exp(1j * steps * 4 * np.arctan(W * dt / 4)))
        assert turned == pytest.approx(expected, abs=1e-12)
        assert np.linalg.norm(v) == pytest.approx(V_PERP, rel=1e-15)
        errors.append(abs(turned))
    np.testing.assert_allclose(np.array(errors[:-1]) / errors[1:], 4.0, rtol=0.01)


# ------------------------------------------------------------------------------- speed
def _speed_run(n_gyrations, gyration_factor, rotation="exact"):
    # particles of both signs and several pitch angles in a uniform field, a helical field plus a
    # dipole (gradients, curvature, field reversals): the magnetic force does no work
    rng = np.random.default_rng(3)
    n = 24
    pos = rng.normal(size=(n, 3))
    vel = rng.normal(size=(n, 3))
    qm = rng.uniform(0.3, 1.0, n) * np.where(np.arange(n) % 2, 1, -1)
    field = (diskjet.HelicalField(B_phi=30 * code("magnetic_field"), B_z=10 * code("magnetic_field"),
                                  reference_radius=1 * u.AU, scale_height=0.3 * u.AU, inner_radius=0.1 * u.AU)
             + diskjet.DipoleField(B0=20 * code("magnetic_field"), reference_radius=1 * u.AU,
                                   inner_radius=0.3 * u.AU)
             + uniform([1.0, 2.0, 3.0]))
    sim = make(pos, vel, qm, field, gyration_factor=gyration_factor, rotation=rotation)
    speed0 = np.linalg.norm(sim.state["velocity"], axis=1)
    w_max = sim.field.max_gyrofrequency(sim)
    sim.evolve(t_end=n_gyrations * 2 * np.pi / w_max * code("time"))
    return np.abs(np.linalg.norm(sim.state["velocity"], axis=1) / speed0 - 1).max(), sim


@pytest.mark.parametrize("rotation", ["exact", "boris"])
def test_speed_conserved_over_1e4_gyrations(rotation):
    # 1e4 gyrations of the fastest particle with a long step (2 rad per step; 3e4 steps)
    error, sim = _speed_run(1e4, 2.0, rotation)
    assert sim.steps_taken > 2e4
    # required: 1e-12; the rotation makes up its own round-off, so the error stays at a few ulp
    assert error < 1e-14


def test_speed_conserved_at_the_default_step():
    # 1e3 gyrations at the default step, 6e4 steps: the round-off is made up at each rotation, so it
    # does not grow with the number of steps
    error, sim = _speed_run(1e3, DEFAULT_GYRATION_FACTOR)
    assert error < 1e-14   # without the make-up of the round-off it would be about 1e-13 here


@pytest.mark.slow
def test_speed_conserved_over_1e4_gyrations_at_the_default_step():
    error, sim = _speed_run(1e4, DEFAULT_GYRATION_FACTOR)
    assert sim.steps_taken > 4e5  # the fastest gyration slows as the particles move: 4.3e5 steps
    assert error < 1e-14


# ------------------------------------------------------------------------------- along B
def test_motion_along_b_is_untouched():
    # field along z: v_z is kept bit for bit and z advances at v_z
    sim = make([[0.5, 0.2, 0.1], [1, 1, 1]], [[V_PERP, 0, V_PAR], [0, 0, -1.3]], [1.0, -2.0], uniform([0, 0, W]))
    x0 = sim.state["position"].copy()
    sim.evolve(t_end=10 * PERIOD * code("time"))
    v = sim.state["velocity"]
    assert v[0, 2] == V_PAR and np.array_equal(v[1], [0, 0, -1.3])
    np.testing.assert_allclose(sim.state["position"][:, 2], x0[:, 2] + np.array([V_PAR, -1.3]) * sim.time_code,
                               rtol=1e-13)
    np.testing.assert_array_equal(sim.state["position"][1, :2], [1, 1])
    # an oblique uniform field: the component along B is kept to round-off (its rounding, about 1e-16 of
    # |v| per rotation, adds up over the 2.7e4 rotations to a few 1e-14)
    b = np.array([0.3, -1.1, 2.0])
    b_hat = b / np.linalg.norm(b)
    rng = np.random.default_rng(5)
    vel = rng.normal(size=(8, 3))
    sim = make(rng.normal(size=(8, 3)), vel, rng.uniform(-2, 2, 8), uniform(b))
    sim.evolve(t_end=300 * code("time"))
    assert sim.steps_taken > 1e4
    np.testing.assert_allclose(sim.state["velocity"] @ b_hat, vel @ b_hat, rtol=0, atol=3e-13)


# ------------------------------------------------------------------------- sense of rotation
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_rotation_follows_the_right_hand_rule(sign):
    # F = q v x B: the first change of v is along q v x B, of size |q/m| |v| |B| dt
    rng = np.random.default_rng(7)
    b = rng.normal(size=3)
    v = np.cross(b, rng.normal(size=3))  # perpendicular to B
    dt = 1e-6
    sim = make([0, 0, 0], v, sign * 2.0, uniform(b), fixed=dt)
    sim.step()
    dv = sim.state["velocity"][0] - v
    expected = sign * 2.0 * np.cross(v, b) * dt
    np.testing.assert_allclose(dv, expected, rtol=1e-5)
    # and the gyration about B is clockwise (seen from the tip of B) for q > 0, anticlockwise for q < 0
    sim = make([0, 0, 0], [V_PERP, 0, 0], sign * 1.0, uniform([0, 0, W]))
    x = run_recording(sim, 0.5 * PERIOD)[:, 0]
    centre, _ = circle_fit(x[:, :2])
    rel = x[:, :2] - centre
    step = np.diff(rel, axis=0)
    turning = np.sign(rel[:-1, 0] * step[:, 1] - rel[:-1, 1] * step[:, 0])
    assert np.all(turning == -sign)


# ------------------------------------------------------------------------ without the step criterion
@pytest.mark.parametrize("rotation", ["exact", "boris"])
def test_stable_without_the_gyration_step(rotation):
    # gravity of a point mass plus an oblique uniform field, with a fixed step and no gyration criterion:
    # one particle per rotation angle, from resolved (0.1 rad per step) to far from it (2 pi, 4 pi, 60 rad),
    # including the angles where a plain exact split would resonate.  The energy v^2/2 - 1/r is an invariant
    # of the exact motion (B does no work); here it must stay bounded and every particle bound.
    dt = 0.02
    b = np.array([0.3, 0.0, 1.0])
    theta = np.array([0.1, 0.6, 2 * np.pi, 6.26, 4 * np.pi, 20.0, 60.0])
    qm = theta / (np.linalg.norm(b) * dt)
    n = len(theta)
    phase = np.arange(n) * 2 * np.pi / n
    pos = np.c_[np.cos(phase), np.sin(phase), 0.1 * np.ones(n)]
    vel = 0.9 * np.c_[-np.sin(phase), np.cos(phase), np.zeros(n)] + [0.1, 0, 0.05]
    sim = make(pos, vel, qm, uniform(b), gyration_factor=None, rotation=rotation, fixed=dt, pull=Pull(gm=1.0))

    def energy():
        x, v = sim.state["position"], sim.state["velocity"]
        return 0.5 * np.sum(v * v, axis=1) - 1.0 / np.linalg.norm(x, axis=1)

    e0 = energy()
    errors = []
    sim.evolve(t_end=150 * code("time"), callback=lambda s: errors.append(np.abs(energy() / e0 - 1)))
    errors = np.array(errors)
    third = len(errors) // 3
    assert np.all(energy() < 0)
    assert errors.max() < 0.35
    # no secular growth: the late errors are no larger than the early ones
    assert np.all(errors[-third:].max(axis=0) < 1.2 * errors[:third].max(axis=0) + 1e-4)
    # the resolved particle keeps its energy to second order
    assert errors[:, 0].max() < 1e-3

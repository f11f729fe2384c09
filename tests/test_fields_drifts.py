"""Drifts of charged particles against guiding-centre theory, and the order of the combined scheme.

Guiding-centre theory (omega_c = (q/m) B, a signed vector frequency):

- force drift      v_d = (F/m) x omega_c / |omega_c|^2
- grad-B drift     v_d = (v_perp^2 / 2) (omega_c x grad|omega_c|) / |omega_c|^3
- in a toroidal field around a central mass, F is gravity plus the
  centrifugal force of the motion along the (curved) field lines, so
  sub-Keplerian particles drift vertically and a Keplerian one does not.

Each check has omega_c at least 100 times the other frequencies (orbital,
vertical, drift), so the theory's corrections are below 1e-4.  Gravity and
constant forces come from a test-only piece through the ``accelerate`` hook.
All runs: Simulation(hydro=None), AU / solar-mass code units (G = 1).
"""
import astropy.units as u
import numpy as np
import pytest

import diskjet
from diskjet.physics.fields import DEFAULT_GYRATION_FACTOR
from helpers import Pull, one_thread  # noqa: F401 (one_thread applies to every test here)

UNITS = diskjet.UnitSystem(u.AU, u.M_sun)


def code(kind):
    return UNITS.unit(kind)


def make(pos, vel, qm, field, pull=None, gyration_factor=DEFAULT_GYRATION_FACTOR, rotation="exact", fixed=None):
    pos = np.atleast_2d(np.asarray(pos, float))
    vel = np.atleast_2d(np.asarray(vel, float))
    qm = np.broadcast_to(np.asarray(qm, float), (len(pos),))
    p = diskjet.Particles(position=pos * code("length"), velocity=vel * code("velocity"), mass=1e-10 * code("mass"),
                          charge_to_mass=qm * code("charge_to_mass"), units=UNITS)
    ts = diskjet.TimeStepping(fixed_step=fixed * code("time")) if fixed else None
    piece = diskjet.Lorentz(field, gyration_factor=gyration_factor, rotation=rotation)
    return diskjet.Simulation(p, units=UNITS, field=piece, central_mass=pull, timestepping=ts)


def omega_c(sim, field):
    """Signed gyration vector (q/m) B at the particles [code frequency] (from the public evaluate)."""
    b = field.evaluate(sim.state["position"] * u.AU, units=UNITS).to_value(code("magnetic_field"))
    return sim.state["charge_to_mass"][:, None] * np.atleast_2d(b)


def guiding_centre(sim, field):
    """``x + (v x omega_c) / |omega_c|^2``: exact for a uniform field, O(r_L^2 / L) otherwise."""
    w = omega_c(sim, field)
    return sim.state["position"] + np.cross(sim.state["velocity"], w) / np.sum(w * w, axis=1)[:, None]


def cylinder(phi):
    """Unit vectors R_hat, phi_hat at azimuths phi (N, 3)."""
    zero = np.zeros_like(phi)
    return np.c_[np.cos(phi), np.sin(phi), zero], np.c_[-np.sin(phi), np.cos(phi), zero]


# -------------------------------------------------------------------------- force (E x B-like) drift
def _force_drift(rotation, gyration_factor, fixed=None, n_gyrations=50):
    # a uniform oblique field, a constant force F/m = g (with a component along B too), particles of
    # both signs starting at rest; |omega_c| = 100 and 150 for |F/m| = 1.1
    b = np.array([0.2, -0.3, 1.0])
    b *= 100.0 / np.linalg.norm(b)
    g = np.array([1.0, 0.3, 0.2])
    qm = np.array([1.0, -1.0, 1.5])
    field = diskjet.UniformField(B=b * code("magnetic_field"))
    sim = make(np.eye(3), np.zeros((3, 3)), qm, field, pull=Pull(force=g), gyration_factor=gyration_factor,
               rotation=rotation, fixed=fixed)
    w = qm[:, None] * b
    expected = np.cross(g, w) / np.sum(w * w, axis=1)[:, None]
    g0 = guiding_centre(sim, field)
    t_end = n_gyrations * 2 * np.pi / 100.0
    sim.evolve(t_end=t_end * code("time"))
    moved = guiding_centre(sim, field) - g0
    b_hat = b / np.linalg.norm(b)
    across = moved - np.outer(moved @ b_hat, b_hat)
    # along B the force accelerates freely: s = g_par t^2 / 2, exact for the leapfrog
    np.testing.assert_allclose(moved @ b_hat, 0.5 * (g @ b_hat) * t_end ** 2, rtol=1e-9)
    return across / t_end, expected, np.linalg.norm(w, axis=1)


def test_force_drift_at_the_default_step():
    measured, expected, w = _force_drift("exact", DEFAULT_GYRATION_FACTOR)
    # 1% is the requirement; the split kick-rotate-kick drifts at (theta/4) / tan(theta/4) of the
    # theory (theta = |omega_c| dt = C_g), which the measurement reproduces to 1e-6
    np.testing.assert_allclose(measured, expected, rtol=1e-2)
    theta = DEFAULT_GYRATION_FACTOR * w / w.max()
    factor = (theta / 4) / np.tan(theta / 4)
    np.testing.assert_allclose(measured, expected * factor[:, None], rtol=1e-6, atol=1e-9)


def test_boris_force_drift_is_exact_for_long_steps():
    # Boris keeps the force drift for any step (here 3 rad of gyration per step, no step criterion); over
    # 300 gyrations the guiding-centre estimate at the ends (off by about v_d dt) matters below 0.1%
    measured, expected, w = _force_drift("boris", None, fixed=3.0 / 150.0, n_gyrations=300)
    np.testing.assert_allclose(measured, expected, rtol=2e-3)


def test_unresolved_exact_rotation_still_drifts_the_right_way():
    # with no step criterion and 3 rad of gyration per step the exact angle saturates (Boris-like):
    # the drift stays within 2% of the theory instead of reversing
    measured, expected, w = _force_drift("exact", None, fixed=3.0 / 150.0, n_gyrations=300)
    np.testing.assert_allclose(measured, expected, rtol=2.5e-2)


# ----------------------------------------------------------------------------------- grad-B drift
def test_grad_b_drift():
    # B_z = B0 (R / R0)^-1: |B| falls outward with scale length R; r_L = 0.01 R, |omega_c| = 1000 at R = 1.
    # Particles of both signs, gyration centred on R = 1; theory v = -v_perp^2 p / (2 omega R) phi_hat
    w0, p, r_larmor = 1000.0, 1.0, 0.01
    v_perp = r_larmor * w0
    field = diskjet.VerticalField(B0=w0 * code("magnetic_field"), reference_radius=1 * u.AU, power_law_index=p,
                                  inner_radius=0.01 * u.AU)
    qm = np.array([1.0, -1.0])
    phi = np.array([0.0, np.pi])
    r_hat, phi_hat = cylinder(phi)
    # x_gc = x + (v x omega_c)/|omega_c|^2 at R = 1, with v along phi_hat
    pos = r_hat - np.sign(qm)[:, None] * r_larmor * r_hat
    vel = v_perp * phi_hat
    sim = make(pos, vel, qm, field)
    g0 = guiding_centre(sim, field)
    t_end = 200 * 2 * np.pi / w0
    sim.evolve(t_end=t_end * code("time"))
    g1 = guiding_centre(sim, field)
    turned = np.angle(np.exp(1j * (np.arctan2(g1[:, 1], g1[:, 0]) - np.arctan2(g0[:, 1], g0[:, 0]))))
    measured = turned * np.hypot(g0[:, 0], g0[:, 1]) / t_end
    expected = -v_perp ** 2 * p / (2 * qm * w0 * 1.0)
    assert np.all(np.sign(measured) == -np.sign(qm))   # q > 0 drifts clockwise about +z, q < 0 the other way
    np.testing.assert_allclose(measured, expected, rtol=1e-2)
    # no radial drift: the guiding centre stays on R = 1 (to r_L^2 / R)
    np.testing.assert_allclose(np.hypot(g1[:, 0], g1[:, 1]), 1.0, atol=2 * r_larmor ** 2)


# --------------------------------------------------------------------- the jet: vertical drift in B_phi
def _toroidal_drift(qm_sign, profile):
    # central mass GM = 1, B_phi = B0 (R/R0)^-1 f(z) with f = tanh(z / 0.05) or sign(z); particles at R = 1,
    # z = +-0.2 with v_phi = ratio x the local circular speed sqrt(G M R^2 / r^3); |omega_c| = 1000 Omega_K.
    # Each starts on its guiding centre (v = v_phi phi_hat + v_d) so that it barely gyrates.
    field = diskjet.ToroidalField(B0=1 * code("magnetic_field"), reference_radius=1 * u.AU, scale_height=0.05 * u.AU,
                                  profile=profile)
    qm = qm_sign * 1000.0
    z = np.array([0.2, -0.2, 0.2, -0.2, 0.2])
    ratio = np.array([0.8, 0.8, 1.0, 1.0, 1.1])
    phi = np.arange(5) * 1.2
    r_hat, phi_hat = cylinder(phi)
    z_hat = np.array([0.0, 0.0, 1.0])
    pos = r_hat + z[:, None] * z_hat
    r = np.sqrt(1 + z ** 2)
    v_phi = ratio * np.sqrt(1 / r ** 3)
    # net force in the frame moving along the field line: gravity + centrifugal
    force = (v_phi ** 2 - 1 / r ** 3)[:, None] * r_hat - (z / r ** 3)[:, None] * z_hat
    w = qm * field.evaluate(pos * u.AU, units=UNITS).to_value(code("magnetic_field"))
    v_drift = np.cross(force, w) / np.sum(w * w, axis=1)[:, None]
    sim = make(pos, v_phi[:, None] * phi_hat + v_drift, qm, field, pull=Pull(gm=1.0))
    g0 = guiding_centre(sim, field)
    t_end = 0.3   # 50 gyrations, 1/20 of an orbit
    sim.evolve(t_end=t_end * code("time"))
    g1 = guiding_centre(sim, field)
    v_z = (g1[:, 2] - g0[:, 2]) / t_end
    v_R = (np.hypot(g1[:, 0], g1[:, 1]) - np.hypot(g0[:, 0], g0[:, 1])) / t_end
    return v_z, v_R, v_drift[:, 2], np.sum(v_drift * r_hat, axis=1)


@pytest.mark.parametrize("profile", ["tanh", "sign"])
def test_sub_keplerian_particles_drift_out_of_the_plane_on_both_sides(profile):
    # q B0 < 0: the field drives sub-Keplerian gas away from the midplane above and below (a bipolar jet)
    v_z, v_R, theory_z, theory_R = _toroidal_drift(-1.0, profile)
    sub, sub_below, circ, circ_below, sup = range(5)
    assert v_z[sub] > 0 and v_z[sub_below] < 0
    np.testing.assert_allclose(v_z[[sub, sub_below, sup]], theory_z[[sub, sub_below, sup]], rtol=1e-2)
    assert v_z[sup] < 0   # super-Keplerian gas drifts the other way
    # mirror symmetry of the antisymmetric field: the two sides drift oppositely by the same amount
    assert v_z[sub_below] == pytest.approx(-v_z[sub], rel=1e-6)
    # a particle at the local circular speed has no vertical drift (F_R = 0)
    assert np.all(np.abs(v_z[[circ, circ_below]]) < 1e-2 * abs(v_z[sub]))
    # the vertical pull of gravity gives the radial drift -F_z x omega_c / |omega_c|^2
    np.testing.assert_allclose(v_R, theory_R, rtol=1e-2)


def test_the_drift_direction_follows_the_sign_of_q_b():
    # q B0 > 0: the same particles drift towards the midplane on both sides
    v_z, _, theory_z, _ = _toroidal_drift(+1.0, "tanh")
    assert v_z[0] < 0 and v_z[1] > 0
    np.testing.assert_allclose(v_z[:2], theory_z[:2], rtol=1e-2)


def _midplane_orbits(gyration_factor, t_end):
    # a field of one sign across the plane (profile "constant"), B_phi = (R/R0)^-1, |omega_c| = 100 at R = 1:
    # a Keplerian particle in the midplane moves along B (v x B = 0) on an exact circular orbit; a neighbour
    # at 0.9 v_K drifts vertically at F_R / omega_c = (0.81 - 1) / (-100)
    field = diskjet.ToroidalField(B0=1 * code("magnetic_field"), reference_radius=1 * u.AU, profile="constant")
    phi = np.array([0.0, 2.0])
    r_hat, phi_hat = cylinder(phi)
    sim = make(r_hat, np.array([1.0, 0.9])[:, None] * phi_hat, -100.0, field, pull=Pull(gm=1.0),
               gyration_factor=gyration_factor)
    sim.evolve(t_end=t_end * code("time"))
    return sim.state["position"]


def test_keplerian_particle_in_a_toroidal_field_does_not_drift():
    x = _midplane_orbits(DEFAULT_GYRATION_FACTOR, 2 * np.pi)
    kepler, sub = x[0], x[1]
    assert sub[2] == pytest.approx(0.0019 * 2 * np.pi, rel=2e-2)
    assert abs(kepler[2]) < 1e-2 * abs(sub[2])
    assert np.hypot(kepler[0], kepler[1]) == pytest.approx(1.0, abs=1e-5)
    # what little it moves is the discretisation: it falls as the step squared
    small = [abs(_midplane_orbits(c, 1.0)[0, 2]) for c in (0.1, 0.05)]
    assert small[0] / small[1] == pytest.approx(4.0, rel=0.1)


# --------------------------------------------------------------------------------- convergence
GM = 1.0
B_PHI, B_Z, R0, Z0 = 2.0, 1.0, 1.0, 0.2
B_POLE, R_DIPOLE, R_CORE = 1.0, 1.0, 0.2


def _field_by_hand(x):
    """Helical (B_phi = B_PHI (R/R0)^-1 tanh(z/Z0), B_z = B_Z) plus a dipole, code units, numpy."""
    R = np.hypot(x[0], x[1])
    b_phi = B_PHI * (R / R0) ** -1 * np.tanh(x[2] / Z0)
    b = np.array([-b_phi * x[1] / R, b_phi * x[0] / R, B_Z])
    r = np.linalg.norm(x)
    mu = 0.5 * B_POLE * R_DIPOLE ** 3
    if r >= R_CORE:
        b += mu * (3 * x[2] * x / r ** 5 - np.array([0, 0, 1.0]) / r ** 3)
    else:
        b += [0, 0, 2 * mu / R_CORE ** 3]
    return b


def _orbit(steps, qm=3.0, t_end=2.0):
    field = (diskjet.HelicalField(B_phi=B_PHI * code("magnetic_field"), B_z=B_Z * code("magnetic_field"),
                                  reference_radius=R0 * u.AU, scale_height=Z0 * u.AU)
             + diskjet.DipoleField(B0=B_POLE * code("magnetic_field"), reference_radius=R_DIPOLE * u.AU,
                                   inner_radius=R_CORE * u.AU))
    sim = make([1.0, 0.0, 0.1], [0.1, 0.9, 0.05], qm, field, pull=Pull(gm=GM), gyration_factor=None,
               fixed=t_end / steps)
    sim.evolve(t_end=t_end * code("time"))
    return sim.state["position"][0].copy(), sim


def test_orbit_error_falls_as_dt_squared():
    # an eccentric orbit through a helical field plus a dipole, |omega_c| about 3-8 Omega: the error of the
    # position after 2 time units against an independent high-order solution (scipy DOP853 on the
    # hand-written field) falls by 4 per halving of dt
    solve_ivp = pytest.importorskip("scipy.integrate").solve_ivp
    qm = 3.0

    def rhs(t, y):
        x, v = y[:3], y[3:]
        return np.r_[v, -GM * x / np.linalg.norm(x) ** 3 + qm * np.cross(v, _field_by_hand(x))]

    reference = solve_ivp(rhs, (0, 2.0), [1.0, 0.0, 0.1, 0.1, 0.9, 0.05], method="DOP853", rtol=1e-12,
                          atol=1e-14).y[:3, -1]
    errors = []
    for steps in (100, 200, 400, 800):
        x, sim = _orbit(steps, qm)
        errors.append(np.linalg.norm(x - reference))
    errors = np.array(errors)
    np.testing.assert_allclose(errors[:-1] / errors[1:], 4.0, rtol=0.05)
    assert errors[0] < 1e-3


def test_orbit_self_convergence_is_second_order():
    # the same check without an external solver: successive differences fall by 4 per halving
    x = [_orbit(steps)[0] for steps in (100, 200, 400, 800)]
    differences = np.array([np.linalg.norm(a - b) for a, b in zip(x[:-1], x[1:])])
    np.testing.assert_allclose(differences[:-1] / differences[1:], 4.0, rtol=0.05)

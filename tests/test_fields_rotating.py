"""Rotating field lines: the electric field E = -(Omega_F z_hat x r) x B, against invariants and analytic motion.

A charged particle in an axisymmetric, static (in the lab) field with a
potential Phi has two exact invariants (per unit mass), whatever the field
strength:

- energy            v^2/2 + Phi + (q/m) V(psi),   V = integral of Omega_F dpsi
- canonical L_z     R v_phi + (q/m) psi

where psi is the poloidal flux function (B_pol = grad psi x phi_hat / R).
For the HourglassField psi = B0 R_f^2 / 2 with R_f the footpoint radius, so
with Keplerian footpoints (Omega_F = sqrt(GM / R_f^3)) V = 2 B0 sqrt(GM R_f).
The kinetic plus potential energy alone is not conserved: the field does work.

In the limit of a strong field a particle is a bead on its (rotating) field
line.  On a straight line at angle theta from the rotation axis and without
gravity, a bead starting at rest in the rotating frame slides out as
s(t) = s0 cosh(Omega sin(theta) t).  With gravity and Keplerian footpoints it
is flung out only if the line leans more than 30 degrees from the vertical
(Blandford & Payne 1982).  Code units AU, solar mass, G = 1.
"""
import astropy.units as u
import numpy as np
import pytest

import diskjet
from helpers import Pull, one_thread  # noqa: F401 (one_thread applies to every test here)

UNITS = diskjet.UnitSystem(u.AU, u.M_sun)


def code(kind):
    return UNITS.unit(kind)


def make(pos, vel, qm, field, gm=0.0, fixed=None, block=False, gyration_factor=0.1):
    pos = np.atleast_2d(np.asarray(pos, float))
    vel = np.atleast_2d(np.asarray(vel, float))
    p = diskjet.Particles(position=pos * code("length"), velocity=vel * code("velocity"), mass=1e-10 * code("mass"),
                          charge_to_mass=np.full(len(pos), qm) * code("charge_to_mass"), units=UNITS)
    ts = None
    if fixed:
        ts = diskjet.TimeStepping(fixed_step=fixed * code("time"))
    elif block:
        ts = diskjet.TimeStepping(block=True)
    return diskjet.Simulation(p, units=UNITS, field=diskjet.Lorentz(field, gyration_factor=gyration_factor),
                              central_mass=Pull(gm=gm) if gm else None,
                              timestepping=ts)


def hourglass(z0=0.5, flare=1.0, profile="sheet", b0=1.0, r_in=0.2):
    return diskjet.HourglassField(B0=b0 * code("magnetic_field"), scale_height=z0 * code("length"), flare=flare,
                                  profile=profile, keplerian_mass=1 * u.M_sun, inner_radius=r_in * code("length"))


def footpoint(x, z0, flare, profile):
    t = np.tanh(np.abs(x[:, 2]) / z0)
    return np.hypot(x[:, 0], x[:, 1]) / (1 + flare * (t * t if profile == "smooth" else t))


def invariants(sim, qm, z0, flare, profile, b0=1.0, gm=1.0):
    """Energy with the electric potential, canonical L_z, and kinetic + gravitational energy alone (each (N,))."""
    x, v = sim.state["position"], sim.state["velocity"]
    rf = footpoint(x, z0, flare, profile)
    mechanical = 0.5 * np.sum(v * v, axis=1) - gm / np.linalg.norm(x, axis=1)
    energy = mechanical + qm * 2 * b0 * np.sqrt(gm * rf)
    canonical = x[:, 0] * v[:, 1] - x[:, 1] * v[:, 0] + qm * b0 * rf ** 2 / 2
    return energy, canonical, mechanical


def _launch(profile, fixed):
    # a particle on a line of footpoint ~1 au, where it leans out 60 degrees or more: flung out and up
    # (the sheet's lines lean most at the midplane, the smooth ones at 0.66 z0)
    qm, z0, flare = 20.0, 0.5, 1.0
    z = 0.05 if profile == "sheet" else 0.3
    sim = make([1.0, 0.0, z], [0.0, 1.0, 0.0], qm, hourglass(z0, flare, profile), gm=1.0, fixed=fixed)
    e0, l0, m0 = invariants(sim, qm, z0, flare, profile)
    worst_e = worst_l = 0.0
    for t in np.linspace(0.5, 12.0, 24):
        sim.evolve(t_end=t * code("time"))
        e, ell, m = invariants(sim, qm, z0, flare, profile)
        worst_e = max(worst_e, float(np.max(np.abs(e - e0))))
        worst_l = max(worst_l, float(np.max(np.abs(ell - l0))))
    return worst_e, worst_l, float(m[0] - m0[0]), sim.state["position"][0].copy()


@pytest.mark.parametrize("profile", ["sheet", "smooth"])
def test_rotating_field_keeps_its_two_invariants_at_second_order_while_it_does_work(profile):
    coarse = _launch(profile, 2e-3)
    fine = _launch(profile, 1e-3)
    work = fine[2]
    # the field unbinds the particle (E_mech from -0.5 to about +2) and lifts it far above the plane
    assert work > 1.0
    assert fine[3][2] > 5.0
    # worst errors over the run at dt = 1e-3, measured: energy 2.3e-5 (sheet) and 6.8e-6 (smooth) of the work,
    # canonical L_z 4.5e-5 and 1.2e-5 (its value is ~1-4); halving dt divides both by 4.00: the leapfrog's
    # O(dt^2), with no secular drift.  The bounds leave a factor of 2.
    assert fine[0] / work < 5e-5
    assert fine[1] < 1e-4
    for k in (0, 1):
        assert 3.8 < coarse[k] / fine[k] < 4.2


def _bead(qm):
    # split monopole lines are straight and radial; at theta = 60 deg from the axis, a bead at rest in the
    # frame rotating at Omega = 1 moves as r = cosh(sin(theta) t) (no gravity), until r = 3
    theta, spin = np.radians(60.0), 1.0
    field = diskjet.RotatingField(diskjet.SplitMonopoleField(B0=1 * code("magnetic_field"),
                                                             reference_radius=1 * code("length")),
                                  angular_velocity=spin / code("time"))
    sim = make([np.sin(theta), 0.0, np.cos(theta)], [0.0, spin * np.sin(theta), 0.0], qm, field)
    t_end = np.arccosh(3.0) / (spin * np.sin(theta))
    radius_error = angle_error = jacobi_error = 0.0
    for t in np.linspace(0.05, 1.0, 20) * t_end:
        sim.evolve(t_end=t * code("time"))
        x, v = sim.state["position"][0], sim.state["velocity"][0]
        r = np.linalg.norm(x)
        radius_error = max(radius_error, abs(r / np.cosh(spin * np.sin(theta) * t) - 1))
        angle_error = max(angle_error, abs(np.arccos(x[2] / r) - theta))
        # E - Omega L_z, the invariant of a rigidly rotating field: -0.375 at the start
        jacobi_error = max(jacobi_error, abs(0.5 * v @ v - spin * (x[0] * v[1] - x[1] * v[0]) + 0.375))
    return radius_error, angle_error, jacobi_error, 0.5 * v @ v


def test_bead_on_a_rotating_straight_field_line_slides_out_as_cosh():
    weak = _bead(1000.0)
    strong = _bead(4000.0)
    # the bead is the guiding-centre limit: the departures are O(Omega / omega_c) (omega_c = qm / r^2), measured
    # 2.4e-3 in r and 6.9e-3 rad in angle at qm = 1000, and 4.0x smaller at qm = 4000
    assert strong[0] < 1.5e-3 and strong[1] < 3e-3
    for k in (0, 1):
        assert 3.5 < weak[k] / strong[k] < 4.5
    # the invariant is kept to round-off (the push is an exact rotation in the frame of the field line) while
    # the kinetic energy grows 17-fold (0.375 -> 6.3)
    assert weak[2] < 1e-12 and strong[2] < 1e-12
    assert strong[3] > 6.0


@pytest.mark.parametrize("lean, flung", [(25.0, False), (35.0, True)])
def test_keplerian_field_lines_fling_gas_out_only_when_they_lean_more_than_30_degrees(lean, flung):
    # footpoint R_f = 1 on a line leaving the midplane at `lean` degrees (tan = k R_f / z0), starting just above
    # the plane in corotation; omega_c = 100 Omega_K ties it to the line
    z0, qm = 1.0, 100.0
    flare = np.tan(np.radians(lean)) * z0
    field = hourglass(z0, flare, r_in=0.2)
    z = 0.01
    radius = 1.0 + flare * np.tanh(z / z0)
    sim = make([radius, 0.0, z], [0.0, radius, 0.0], qm, field, gm=1.0)
    heights = []
    for t in np.linspace(1.0, 19.0, 19):  # 3 orbits at R_f
        sim.evolve(t_end=t * code("time"))
        heights.append(abs(sim.state["position"][0, 2]))
    if flung:
        # growth rate sqrt(3 sin^2 - cos^2) Omega_K = 0.56 at 35 deg: 0.01 -> beyond 1 au within the 3 orbits
        # (measured 6.5 au; 11 au at 40 deg)
        assert max(heights) > 1.0
    else:
        # a stable oscillation along the line about the footpoint, of the starting amplitude (measured 0.0094;
        # 0.0098 at 20 deg)
        assert max(heights) < 0.03


def test_keplerian_disk_in_a_field_that_rotates_with_it_feels_no_force():
    # circular orbits in the midplane move with their field lines (u = v): no force, while the same field
    # at rest pushes them off their orbits
    radii = np.array([0.7, 1.0, 1.6, 2.5])
    pos = np.c_[radii, np.zeros(4), np.zeros(4)]
    vel = np.c_[np.zeros(4), radii ** -0.5, np.zeros(4)]
    still = diskjet.HourglassField(B0=1 * code("magnetic_field"), scale_height=0.5 * code("length"))
    change = {}
    for name, field, qm in (("neutral", still, 0.0), ("rotating", hourglass(), 20.0), ("still", still, 20.0)):
        sim = make(pos, vel, qm, field, gm=1.0, fixed=5e-3)
        worst = 0.0
        for t in np.linspace(0.5, 12.0, 24):
            sim.evolve(t_end=t * code("time"))
            radius = np.hypot(sim.state["position"][:, 0], sim.state["position"][:, 1])
            worst = max(worst, float(np.max(np.abs(radius / radii - 1))))
        change[name] = worst
    # measured: neutral 3.6e-5 (the leapfrog's own O(dt^2) radius wobble), rotating 1.0e-5 (also O(dt^2): the
    # field acts only on the wobble's velocity), static field 0.16
    assert change["rotating"] < change["neutral"] < 1e-4
    assert change["still"] > 0.1


def test_block_steps_in_a_rotating_field_keep_the_invariants_at_second_order_and_agree_with_global_steps():
    qm, z0, flare = 20.0, 0.5, 1.0
    radii = np.array([0.6, 1.0, 1.8, 3.0])
    pos = np.c_[radii, np.zeros(4), np.full(4, 0.05)]
    vel = np.c_[np.zeros(4), radii ** -0.5, np.zeros(4)]
    errors, ends = {}, {}
    for block in (False, True):
        for factor in (0.1, 0.05):
            sim = make(pos, vel, qm, hourglass(z0, flare), gm=1.0, block=block, gyration_factor=factor)
            e0, l0, _ = invariants(sim, qm, z0, flare, "sheet")
            sim.evolve(t_end=6.0 * code("time"))
            e, ell, _ = invariants(sim, qm, z0, flare, "sheet")
            errors[block, factor] = np.max(np.abs(e - e0)), np.max(np.abs(ell - l0))
            ends[block, factor] = sim.state["position"].copy()
    # the four particles are flung 1-5 au up (the field does work 0.5-2.9, the energies are 29-66); measured
    # worst invariant errors with block steps 2.7e-3 / 1.3e-3 at C_g = 0.1 (global: 2.5e-4 / 1.1e-3, the
    # global step being everyone's smallest), and 4.0x / 4.0x smaller at C_g = 0.05
    for k in (0, 1):
        assert errors[True, 0.05][k] < 1e-3
        assert 3.5 < errors[True, 0.1][k] / errors[True, 0.05][k] < 4.5
    # and the trajectories converge to the same one: block - global 2.5e-3 at C_g = 0.1, 6.3e-4 at 0.05
    apart = [np.max(np.abs(ends[True, f] - ends[False, f])) for f in (0.1, 0.05)]
    assert apart[1] < 1e-3 and apart[0] / apart[1] > 3.5


def test_drift_velocity_is_the_field_line_velocity_across_the_field():
    field = diskjet.RotatingField(diskjet.DipoleField(B0=1 * u.G, reference_radius=0.1 * u.AU),
                                  angular_velocity=2 / u.yr)
    points = np.random.default_rng(3).uniform(-2, 2, (50, 3)) * u.AU
    drift = field.drift_velocity(points).to_value(u.AU / u.yr)
    b = field.evaluate(points).to_value(u.G)
    x = points.to_value(u.AU)
    corotation = 2.0 * np.c_[-x[:, 1], x[:, 0], np.zeros(50)]
    np.testing.assert_allclose(np.sum(drift * b, axis=1), 0, atol=1e-12)
    # drift = the part of Omega z_hat x r across B
    across = corotation - (np.sum(corotation * b, axis=1) / np.sum(b * b, axis=1))[:, None] * b
    np.testing.assert_allclose(drift, across, rtol=1e-10, atol=1e-12)
    assert np.all(diskjet.DipoleField(B0=1 * u.G, reference_radius=0.1 * u.AU).drift_velocity(points).value == 0)


def test_rotating_fields_refuse_what_no_rotation_of_field_lines_makes():
    B = 1 * u.mG
    with pytest.raises(ValueError, match="not both"):
        diskjet.HourglassField(B0=B, scale_height=1 * u.AU, angular_velocity=1 / u.yr, keplerian_mass=1 * u.M_sun,
                               inner_radius=0.1 * u.AU)
    with pytest.raises(ValueError, match="inner_radius is required"):
        diskjet.HourglassField(B0=B, scale_height=1 * u.AU, keplerian_mass=1 * u.M_sun)
    with pytest.raises(ValueError, match="along z"):
        diskjet.RotatingField(diskjet.UniformField(B=[1, 0, 1] * u.mG), angular_velocity=1 / u.yr)
    with pytest.raises(ValueError, match="rotates already"):
        diskjet.RotatingField(diskjet.HourglassField(B0=B, scale_height=1 * u.AU, angular_velocity=1 / u.yr),
                              angular_velocity=1 / u.yr)
    with pytest.raises(diskjet.UnitError, match="angular_velocity"):
        diskjet.RotatingField(diskjet.VerticalField(B0=B), angular_velocity=1 * u.AU)
    spinning = diskjet.RotatingField(diskjet.VerticalField(B0=B), angular_velocity=1 / u.yr)
    with pytest.raises(ValueError, match="rotate together"):
        (spinning + diskjet.DipoleField(B0=B, reference_radius=1 * u.AU)).rotation_code(UNITS)
    # a toroidal part carries no electric field and may be added to a rotating one
    both = spinning + diskjet.ToroidalField(B0=B, reference_radius=1 * u.AU, scale_height=0.1 * u.AU)
    assert both.rotation_code(UNITS) is not None

"""Self-gravity of SPH gas: the softened force is the gradient of the softened energy, and the Evrard collapse.

The Evrard (1988) test: a cold gas sphere with rho ~ 1/r (M = R = G = 1,
u = 0.05, gamma = 5/3) collapses, bounces and sends out a shock.  Measured on
this machine (one Numba thread), energies in G M^2 / R, times in sqrt(R^3 / (G M)):

    N       t of max thermal   E_th max   t of min potential   E_pot min   max |dE/E| through the run
    1088    1.20               1.28       1.15                 -1.98       2.1e-4   (t <= 1.3, 4 s)
    2808    1.10               1.35       1.10                 -2.11       2.0e-4   (t <= 1.5)
    10336   1.10               1.49       1.05                 -2.25       2.1e-4   (t <= 3, 9 min, slow)

The peak values grow with resolution (the centre is compressed further);
the tests check the shape and the energy conservation, not digitised
published curves.
"""
import astropy.units as u
import numba
import numpy as np
import pytest

import diskjet
from diskjet.physics.base import ForceRequest
from diskjet.scenes import load_scene


@pytest.fixture
def one_thread():
    # at these sizes a second thread costs more to wake for each pass than it saves
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(before)


def gas_ball(n, grad_h, method, seed=2):
    units = diskjet.UnitSystem(length=u.pc, mass=u.M_sun)
    pos = np.random.default_rng(seed).normal(size=(n, 3)) * 0.5
    particles = diskjet.Particles(position=pos * u.pc, velocity=np.zeros((n, 3)) * units.unit("velocity"),
                                  mass=1.0 / n * u.M_sun, units=units)
    # pressure forces 1e-16 of gravity: the test sees gravity alone, through every pass that computes it
    hydro = diskjet.Hydro(eos=diskjet.Isothermal(sound_speed=1e-8 * units.unit("velocity")), h_tolerance=1e-12)
    gravity = diskjet.SelfGravity(method=method, grad_h=grad_h, theta=0.0)
    return diskjet.Simulation(particles, units=units, hydro=hydro, self_gravity=gravity)


def gravity_and_energy(sim):
    """Recompute h (density pass) and the forces at the current positions; the potential energy.

    The gas is at rest with a negligible sound speed, so the acceleration is that of gravity (with
    the tree, the hydro force pass adds the softened part of the pairs inside a kernel support).
    """
    s = sim.state
    sim.compute_forces(ForceRequest(s["velocity"], sim.hydro.passes.no_energy))
    return sim.self_gravity.potential_energy(sim)


@pytest.mark.parametrize("method", ["direct", "tree"])
def test_softened_force_is_minus_the_gradient_of_the_softened_energy(one_thread, method):
    # move one particle, let every h follow (density pass), difference the potential energy:
    # with the grad-h term (Price & Monaghan 2007) the force is exactly -dPhi/dx
    def check(grad_h):
        sim = gas_ball(400, grad_h, method)
        s = sim.state
        gravity_and_energy(sim)
        probe = 7
        row = int(np.nonzero(s["ids"] == probe)[0][0])
        acc = s["acceleration"][row].copy()
        m = s["mass"][row]
        step = 1e-4 * s["smoothing_length"][row]
        numeric = np.zeros(3)
        for axis in range(3):
            values = []
            for sign in (1.0, -1.0):
                row = int(np.nonzero(s["ids"] == probe)[0][0])  # particles are re-sorted every evaluation
                s["position"][row, axis] += sign * step
                values.append(gravity_and_energy(sim))
                row = int(np.nonzero(s["ids"] == probe)[0][0])
                s["position"][row, axis] -= sign * step
            numeric[axis] = -(values[0] - values[1]) / (2 * step) / m
        return np.abs(acc - numeric).max() / np.abs(numeric).max()

    with_term = check(True)
    without = check(False)
    # measured 1.7e-8 (finite-difference error) with the term; 4% off without it.  The tree sums the point masses
    # beyond every kernel support of a group in single precision (as its far field), a round-off of 1e-7 in the
    # potential energy that the difference over 1e-4 h amplifies: measured 2e-5 there
    assert with_term < (1e-6 if method == "direct" else 1e-4), with_term
    assert without > 1e-3, without


def run_evrard(n, t_end, interval=0.05):
    scene = load_scene("evrard", overrides=[f"n_particles={n}"])
    sim = scene.build()
    sim.initialise()
    T = sim.units.unit("time")
    E = sim.units.unit("energy")

    def energies():
        return [sim.kinetic_energy.to_value(E), sim.thermal_energy.to_value(E), sim.potential_energy.to_value(E)]

    rows = [[0.0] + energies()]
    while sim.time_code < t_end - 1e-9:
        sim.evolve((sim.time_code + interval) * T)
        rows.append([sim.time_code] + energies())
    rows = np.array(rows)
    print(f"\nEvrard N = {sim.n}, {sim.steps_taken} steps: t, E_kin, E_th, E_pot, E_tot")
    for row in rows[::2]:
        print("  " + "  ".join(f"{x:8.4f}" for x in row) + f"  {row[1:].sum():8.5f}")
    return sim, rows


def check_evrard_shape(rows):
    t, kinetic, thermal, potential = rows.T
    total = kinetic + thermal + potential
    # start: at rest, u = 0.05, W = -2/3 G M^2/R less a little softening (measured -0.660 at N = 2808)
    assert kinetic[0] == 0.0 and thermal[0] == pytest.approx(0.05, rel=1e-12)
    assert potential[0] == pytest.approx(-2.0 / 3.0, rel=0.03)
    # maximum compression near t = 1.1: thermal energy peaks and the potential is deepest there
    assert 0.95 <= t[np.argmax(thermal)] <= 1.3
    assert 0.95 <= t[np.argmin(potential)] <= 1.3
    assert abs(t[np.argmax(thermal)] - t[np.argmin(potential)]) <= 0.15
    # the infall is fastest before the bounce; the shock converts it into heat (published: E_th ~ 1.2-1.4)
    assert t[np.argmax(kinetic)] < t[np.argmax(thermal)]
    assert 1.0 < thermal.max() < 1.6 and -2.4 < potential.min() < -1.8
    # total energy conserved through the bounce (issue: better than 1-2%; measured 2e-4)
    assert np.abs(total - total[0]).max() < 0.01 * abs(total[0])


def test_evrard_collapse_through_the_bounce(one_thread):
    sim, rows = run_evrard(1000, 1.3)
    check_evrard_shape(rows)


@pytest.mark.slow
def test_evrard_collapse_n1e4_to_t3(one_thread):
    sim, rows = run_evrard(10_000, 3.0, interval=0.1)
    # measured (N = 10336, one thread, ~9 minutes): thermal peak 1.49 at t = 1.10, potential minimum
    # -2.25 at t = 1.05, kinetic peak 0.376 at t = 0.85, max |dE/E| 2.1e-4 up to t = 3
    check_evrard_shape(rows)


def test_self_gravity_reuses_the_hydro_tree_and_matches_direct(one_thread):
    # with hydro on, the tree walk runs on the hydro tree (leaves of 32) with node moments added
    ball_tree = gas_ball(2000, True, "tree")
    ball_tree.self_gravity.theta = 0.5
    ball_direct = gas_ball(2000, True, "direct")
    for sim in (ball_tree, ball_direct):
        gravity_and_energy(sim)
    a_tree = ball_tree.state["acceleration"][np.argsort(ball_tree.state["ids"])]
    a_direct = ball_direct.state["acceleration"][np.argsort(ball_direct.state["ids"])]
    err = np.linalg.norm(a_tree - a_direct, axis=1) / np.linalg.norm(a_direct, axis=1)
    assert np.percentile(err, 99) < 0.01
    # fewer interactions than direct summation (at N = 2000 the saving is modest: 2.8e6 against 4.0e6)
    assert ball_tree.self_gravity.interactions < 0.8 * 2000 * 1999


def test_softened_pairs_added_by_the_hydro_pass_equal_the_walk_evaluating_them(one_thread):
    # with adaptive softening on the tree the hydro force pass adds what softening changes of the pairs
    # inside a kernel support, and the walk sums every pair as Newtonian; the walk can also evaluate those
    # pairs itself: both give the same forces and potential (round-off: (softened - Newtonian) of the
    # closest pairs is subtracted from their Newtonian sum, measured 2.6e-12 of the gravity at worst)
    ball = gas_ball(2000, True, "tree")
    ball.self_gravity.theta = 0.5
    ball.state["velocity"][:] = np.random.default_rng(5).normal(size=(2000, 3))  # viscosity and du/dt too
    s = ball.state
    gravity = ball.self_gravity
    ball.compute_forces(ForceRequest(s["velocity"], ball.hydro.passes.no_energy))
    folded, energy = s["acceleration"].copy(), gravity.potential_energy(ball)
    gravity._pairs_in_hydro = False  # private: this test is about the fold of the pairs into the hydro pass
    ball.compute_forces(ForceRequest(s["velocity"], ball.hydro.passes.no_energy))
    walked = s["acceleration"].copy()
    scale = np.linalg.norm(walked, axis=1)
    assert np.max(np.linalg.norm(folded - walked, axis=1) / scale) < 1e-10
    assert abs((gravity.potential_energy(ball) - energy) / energy) < 1e-12

"""3D Sod shock tube against the exact Riemann solution: the error falls with resolution at the order measured.

The error is :func:`diskjet.validation.riemann.binned_l1` (bins of 0.01 cm over
``|x| < 0.4 cm``, each bin's mean against the exact solution at the bin
centre), the measure of ``docs/performance/shocks.md`` and of the benchmark.

Expected order.  SPH spreads the shock and the contact over a few smoothing
lengths, so the L1 error of a discontinuous solution falls at first order at
best.  The set-up's discontinuity starts with a pressure blip at the contact
whose waves run with the rarefaction and shrink more slowly than h, so the
measured order from spacing 1/64 to 1/128 is 0.8 (cubic, the scene's h_fact 1.3:
L1 0.0133 to 0.0077; quintic 0.0137 to 0.0071, order 0.96), and from 1/128 to 1/256
0.6 with the cubic kernel (0.0051).  Before the hcp lattice the fcc lattice's 7% error of
the pressure gradient in the stretched rarefaction (an error that does not
depend on resolution) held the order at 0.3, and the conductivity, which
diffuses heat through the rarefaction, cost the rest.  At the cubic kernel's
general h_fact 1.2 the error stalls beyond 1/128 (0.0068 at 1/256): its
gradient on the stretched hcp lattice swings by +-1.2% with the stretch, a fan
distortion that does not shrink (1.3: +-1%; the quintic's swing is 0.1%).  The
tests ask for an order of at least 0.6 up to 1/128 (the measured 0.8 with room
for the scatter of two points), for the errors within 10% of those measured,
and for the benchmark's targets: at most 0.0097 at 1/128 and 0.006 at 1/256.
"""
import math

import astropy.units as u
import numpy as np
import pytest

from diskjet.cli import main
from diskjet.scenes import load_scene
from diskjet.scenes.shock_tube import minimum_n_yz
from diskjet.validation.riemann import binned_l1

SOD = (1.0, 0.0, 1.0, 0.125, 0.0, 0.1)


def sod_run(n_x, *overrides):
    """L1 errors of density, velocity and pressure at t = 0.2 s, and the simulation."""
    scene = load_scene("shock_tube", overrides=[f"n_x={n_x}", *overrides])
    sim = scene.build()
    sim.evolve(scene.t_end)
    p = sim.particles
    errors = binned_l1(p.position[:, 0].to_value(u.cm), (p.density.to_value(u.g / u.cm ** 3),
                       p.velocity[:, 0].to_value(u.cm / u.s), p.pressure.to_value(u.Ba)), 0.2, SOD, 1.4)
    return errors, sim


def order(coarse, fine, ratio=2.0):
    return math.log(coarse / fine) / math.log(ratio)


def test_sod_error_falls_at_low_resolution():
    # spacings 1/16 and 1/32 (N = 2592 and 5184, a few seconds); measured L1(rho) 0.0434 and 0.0200, order 1.1;
    # the planes lie further apart than a bin here, so the bins sample the profile unevenly: 10% on each
    (coarse, _, _), _ = sod_run(16)
    (fine, _, _), sim = sod_run(32)
    assert sim.n == 5184
    assert coarse == pytest.approx(0.0434, rel=0.1) and fine == pytest.approx(0.0200, rel=0.1)
    assert order(coarse, fine) >= 0.6


@pytest.mark.slow
@pytest.mark.parametrize("kernel, measured", [("cubic", (0.0133, 0.0077)), ("quintic", (0.0137, 0.0071))])
def test_sod_error_order_and_target(kernel, measured):
    # the benchmark's target: L1(rho) <= 0.0097 at spacing 1/128 (Phantom's error there), with either kernel
    (coarse, _, _), _ = sod_run(64, f'kernel="{kernel}"')
    (fine, _, pressure), _ = sod_run(128, f'kernel="{kernel}"')
    assert coarse == pytest.approx(measured[0], rel=0.1) and fine == pytest.approx(measured[1], rel=0.1)
    assert fine <= 0.0097
    assert order(coarse, fine) >= 0.6


@pytest.mark.slow
def test_sod_cubic_error_at_spacing_1_256():
    # the benchmark's second target: L1(rho) <= 0.006 at spacing 1/256 (N = 41472, about a minute on 2 threads);
    # measured 0.0051 with the scene's h_fact 1.3 for the cubic kernel, 0.0068 at its general 1.2
    (fine, _, _), sim = sod_run(256)
    assert sim.n == 41472
    assert fine == pytest.approx(0.0051, rel=0.1)
    assert fine <= 0.006


def test_sod_star_state_and_units():
    _, sim = sod_run(64)
    p = sim.particles
    assert p.density.unit == u.g / u.cm ** 3 and sim.time.unit == u.s
    x = p.position[:, 0].to_value(u.cm)
    plateau = (x > 0.22) & (x < 0.32)  # between contact (0.185) and shock (0.35)
    # exact: p* = 0.30313, u* = 0.92745; the post-shock lattice rings at this resolution (the velocity by +-20%
    # from one 0.02-cm bin to the next), so the plateau's median pressure (measured -2.6%) and its mean
    # velocity (measured -3.9%; -1.2% with the cubic kernel's general h_fact 1.2, +0.0% at n_x = 128): 3% and 5%
    assert np.median(p.pressure.to_value(u.Ba)[plateau]) == pytest.approx(0.30313, rel=0.03)
    assert np.mean(p.velocity[:, 0].to_value(u.cm / u.s)[plateau]) == pytest.approx(0.92745, rel=0.05)
    shock = x[(p.density.to_value(u.g / u.cm ** 3) > 0.2) & (x > 0.2) & (x < 0.6)].max()
    assert shock == pytest.approx(0.2 * 1.75216, abs=0.02)


@pytest.mark.parametrize("kernel", ["cubic", "quintic", "wendland_c4"])
@pytest.mark.parametrize("lattice", ["hcp", "fcc"])
def test_cross_section_holds_the_kernel_support(kernel, lattice):
    # the default cross-section is wider than twice the largest support radius of the run on both periodic axes
    # (the lighter state's here), at any resolution: the run's own check stays quiet for the first steps
    for n_x in (12, 40):
        scene = load_scene("shock_tube", overrides=[f"n_x={n_x}", f'kernel="{kernel}"', f'lattice="{lattice}"'])
        assert scene.parameters["n_yz"] >= minimum_n_yz(scene.parameters)
        sim = scene.build()
        for _ in range(3):
            sim.step()
        assert 2.0 * sim.state["support_radius"].max() < sim.period[1:].min()


def test_quintic_at_spacing_1_128_runs():
    # the quintic kernel stopped at its third step at n_x = 128 when the cross-section was 10 fcc cells (period
    # 0.12 cm): it is sized to the kernel now (16 rows, N = 36864)
    scene = load_scene("shock_tube", overrides=["n_x=128", 'kernel="quintic"'])
    sim = scene.build()
    for _ in range(5):
        sim.step()
    assert sim.n == 36864 and sim.steps_taken == 5


def test_fewest_rows_that_hold_the_kernel_run():
    # n_yz = 14 holds the quintic kernel (the default takes 16, for equal masses on both sides): the light side's
    # 8 rows on a lattice squeezed into the cross-section are denser, their kernels narrower
    scene = load_scene("shock_tube", overrides=["n_x=24", 'kernel="quintic"', "n_yz=14"])
    sim = scene.build()
    for _ in range(3):
        sim.step()
    assert 2.0 * sim.state["support_radius"].max() < sim.period[1:].min()


def test_too_narrow_cross_section_is_refused_before_the_run(tmp_path, capsys):
    out = tmp_path / "narrow"
    assert main(["run", "shock_tube", "-o", str(out), "-q", "--set", "n_yz=8", "--set", 'kernel="quintic"']) == 2
    message = capsys.readouterr().err
    assert "n_yz = 8" in message and "n_yz >= 14" in message and "quintic" in message
    assert not out.exists()
    with pytest.raises(ValueError, match="n_yz = 13.*even.*n_yz = 14"):
        load_scene("shock_tube", overrides=["n_yz=13"])

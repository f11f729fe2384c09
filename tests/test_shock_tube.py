"""3D Sod shock tube against the exact Riemann solution, at three resolutions."""
import astropy.units as u
import numpy as np
import pytest

from diskjet.scenes import load_scene
from diskjet.validation.riemann import exact_riemann


def sod_l1_errors(n_x):
    """L1 errors of density, velocity and pressure at t = 0.2, binned along x over |x| < 0.5.

    Bins are as wide as the light side's particle spacing; each bin compares the
    mean of the particles with the mean of the exact solution at the same particles.
    """
    scene = load_scene("shock_tube", overrides=[f"n_x={n_x}"])
    sim = scene.build()
    sim.evolve(scene.t_end)
    p = sim.particles
    x = p.position[:, 0].to_value(u.cm)
    sel = np.abs(x) < 0.5
    exact = exact_riemann(x[sel], 0.2, 1.0, 0.0, 1.0, 0.125, 0.0, 0.1, 1.4)
    values = (p.density.to_value(u.g / u.cm ** 3), p.velocity[:, 0].to_value(u.cm / u.s),
              p.pressure.to_value(u.Ba))
    n_bins = n_x // 2
    index = np.digitize(x[sel], np.linspace(-0.5, 0.5, n_bins + 1)) - 1
    counts = np.bincount(index, minlength=n_bins)
    filled = counts > 0
    errors = []
    for value, ref in zip(values, exact):
        diff = np.bincount(index, value[sel] - ref, minlength=n_bins)[filled] / counts[filled]
        errors.append(float(np.mean(np.abs(diff))))
    return errors, sim


def test_sod_errors_fall_with_resolution():
    results = {n: sod_l1_errors(n)[0] for n in (32, 64, 128)}
    # measured (rho, v, P): 32: 0.018 0.039 0.021; 64: 0.012 0.023 0.011; 128: 0.010 0.016 0.008
    for k in range(3):
        assert results[32][k] > results[64][k] > results[128][k], results
    assert results[128][0] < 0.012 and results[128][2] < 0.010, results


def test_sod_star_state_and_units():
    errors, sim = sod_l1_errors(64)
    p = sim.particles
    assert p.density.unit == u.g / u.cm ** 3 and sim.time.unit == u.s
    x = p.position[:, 0].to_value(u.cm)
    plateau = (x > 0.22) & (x < 0.32)  # between contact (0.185) and shock (0.35)
    # exact: p* = 0.30313, u* = 0.92745; SPH plateaus are noisy at this resolution: 5% and 8%
    assert np.median(p.pressure.to_value(u.Ba)[plateau]) == pytest.approx(0.30313, rel=0.05)
    assert np.median(p.velocity[:, 0].to_value(u.cm / u.s)[plateau]) == pytest.approx(0.92745, rel=0.08)
    shock = x[(p.density.to_value(u.g / u.cm ** 3) > 0.2) & (x > 0.2) & (x < 0.6)].max()
    assert shock == pytest.approx(0.2 * 1.75216, abs=0.03)

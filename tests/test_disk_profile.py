"""The disk's analytic profile, and the first smoothing lengths the disk scene takes from it.

``DiskPlacement.surface_density`` must hold the disk's mass (a power law, or
tapered edges), and ``density`` is its Gaussian vertical structure.  The
``accretion_disk`` scene gives each particle ``h = h_fact (m / rho)^(1/3)``
of that density, so the first density pass starts next to its root.
"""
import math

import numpy as np
import pytest

from diskjet.scenes import load_scene
from diskjet.scenes.disk_ic import DiskPlacement

from helpers import one_thread  # noqa: F401  (autouse)


@pytest.mark.parametrize("p, taper", [(1.0, 0.0), (2.0, 0.0), (1.0, 0.5), (0.5, 2.0)])
def test_surface_density_holds_the_disk_mass(p, taper):
    placement = DiskPlacement(1.0, 100.0, 0.05, p, 0.25, 0.05, 10.0, 1.0, taper=taper)
    r_max, _ = placement.extent
    radius = np.geomspace(0.5, r_max, 200001)
    sigma = placement.surface_density(radius)
    mass = np.trapezoid(2.0 * math.pi * radius * sigma, radius)
    # the trapezoid rule on 2e5 log-spaced points: 1e-8; the tapered table's own 8001 points: 1e-6
    assert mass == pytest.approx(0.05, rel=1e-5)


def test_density_is_the_surface_density_spread_over_a_gaussian_of_the_scale_height():
    placement = DiskPlacement(1.0, 100.0, 0.05, 1.0, 0.25, 0.05, 10.0, 1.0)
    height = 0.3
    z = np.linspace(-8 * height, 8 * height, 4001)
    column = np.trapezoid(placement.density(np.full(z.size, 7.0), z, height), z)
    assert column == pytest.approx(float(placement.surface_density(7.0)), rel=1e-9)


def test_the_scene_starts_each_particle_near_the_smoothing_length_the_density_pass_finds():
    sim = load_scene("diskjet/bench/phantom_disc.toml", overrides=["n_particles=5000"]).build()
    s = sim.state
    assert "smoothing_length" in s  # given by the scene: no estimate from the tree's leaves
    guess = s["smoothing_length"][np.argsort(s["ids"])].copy()
    sim.initialise()
    ratio = s["smoothing_length"][np.argsort(s["ids"])] / guess
    # measured at N = 5000: median 1.019, 1-99% 0.56-1.72 (few neighbours across the disc's height there:
    # 0.79-1.09 at 3e5); the leaves' estimate it replaces: median 1.17, 1-99% 0.63-7.7
    assert abs(np.median(ratio) - 1.0) < 0.05
    low, high = np.percentile(ratio, [1, 99])
    assert 0.5 < low and high < 2.0

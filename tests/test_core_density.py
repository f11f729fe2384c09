"""Density and smoothing length: compiled pass against the O(N^2) oracle, on random and clustered sets."""
import numpy as np
import pytest

import diskjet
from diskjet.core.kernels import KERNEL_IDS

from helpers import CGS, gas, periodic_box
from reference_sph import density as reference_density
from test_core_tree import clustered_disk


def _settle(sim):
    sim.initialise()
    return sim.state


@pytest.mark.parametrize("kernel", ["cubic", "quintic", "wendland_c2"])
def test_density_matches_reference_periodic(kernel):
    rng = np.random.default_rng(1)
    pos = rng.random((1500, 3))
    sim = diskjet.Simulation(gas(pos, mass=rng.uniform(0.5, 1.5, 1500) / 1500), units=CGS,
                             hydro=diskjet.Hydro(eos=diskjet.Isothermal(sound_speed="1 cm/s"), kernel=kernel,
                                                 h_tolerance=1e-10),
                             boundary=periodic_box())
    s = _settle(sim)
    rho, omega = reference_density(s["position"], s["mass"], s["smoothing_length"], KERNEL_IDS[kernel],
                                   sim.period)
    np.testing.assert_allclose(s["density"], rho, rtol=1e-12)
    np.testing.assert_allclose(s["omega"], omega, rtol=1e-12)
    # the smoothing length satisfies h = h_fact (m / rho)^(1/3) to the iteration tolerance
    h_fact = sim.hydro.h_fact
    np.testing.assert_allclose(s["smoothing_length"], h_fact * (s["mass"] / s["density"]) ** (1 / 3), rtol=1e-8)


def test_density_converges_on_clustered_disk_and_outlier():
    rng = np.random.default_rng(2)
    pos = clustered_disk(3000, rng)
    pos = np.vstack([pos, [[30.0, 0.0, 0.0]]])  # one particle far outside the disk
    sim = diskjet.Simulation(gas(pos, mass=1e-3), units=CGS,
                             hydro=diskjet.Hydro(eos=diskjet.Isothermal(sound_speed="1 cm/s"), h_tolerance=1e-8))
    s = _settle(sim)
    assert np.all(s["status"] == 0)
    rho, omega = reference_density(s["position"], s["mass"], s["smoothing_length"], 0, np.zeros(3))
    np.testing.assert_allclose(s["density"], rho, rtol=1e-10)
    np.testing.assert_allclose(s["smoothing_length"], 1.2 * (s["mass"] / s["density"]) ** (1 / 3), rtol=1e-6)
    # a density contrast of more than 1000 is resolved
    assert s["density"][:-1].max() / np.median(s["density"][:-1]) > 100
    assert s["density"].max() / s["density"].min() > 1e3


def test_uniform_lattice_density_and_neighbours():
    n = 12
    g = (np.arange(n) + 0.5) / n
    pos = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    sim = diskjet.Simulation(gas(pos, mass=1.0 / n ** 3), units=CGS,
                             hydro=diskjet.Hydro(eos=diskjet.Isothermal(sound_speed="1 cm/s")),
                             boundary=periodic_box())
    s = _settle(sim)
    # a lattice of unit density: SPH density within 1% (the kernel-sum error of a cubic lattice)
    np.testing.assert_allclose(s["density"], 1.0, rtol=1e-2)
    assert np.ptp(s["density"]) < 1e-10
    assert 50 <= s["n_neighbours"].mean() <= 66  # about 58 for h_fact = 1.2


def test_velocity_divergence_of_linear_flow():
    rng = np.random.default_rng(4)
    n = 14
    g = (np.arange(n) + 0.5) / n
    pos = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    pos += 0.05 / n * rng.standard_normal(pos.shape)
    vel = 0.3 * (pos - 0.5)  # div v = 0.9 everywhere
    sim = diskjet.Simulation(gas(pos, vel, mass=1.0 / n ** 3), units=CGS,
                             hydro=diskjet.Hydro(eos=diskjet.Isothermal(sound_speed="1 cm/s")))
    s = _settle(sim)
    r = np.abs(s["position"] - 0.5).max(axis=1)
    inner = r < 0.25  # away from the free surface
    # SPH estimate of a linear field's divergence is exact up to the kernel-sum error (a few %)
    np.testing.assert_allclose(s["div_v"][inner], 0.9, rtol=0.05)

"""Density contrast 1e6 (a dense clump in a hot medium) and particle pairing at high neighbour numbers.

Pass criteria:

- Clump: the run completes; total energy to 1e-4; every clump particle stays
  within 1.5 initial clump radii; the clump's median density stays within a
  factor 2 of its initial value (physically it should barely change: the
  clump is in pressure equilibrium and its own sound-crossing time is ~5 time
  units, far beyond the run).
- Pairing: with the Wendland C2 kernel at about 200 neighbours a noisy
  isothermal box keeps every nearest-neighbour distance above half the mean
  spacing; the cubic spline at the same neighbour number is the control and
  must pair (over 10% of particles closer than 0.3 spacings).
"""
import numpy as np
import pytest

from conftest import SIZES
from diskjet.core.kernels import KERNEL_IDS, neighbour_number
from scenarios import conserved, dense_clump, drift, nearest_neighbour_distance, noisy_box

CLUMP_XFAIL = pytest.mark.xfail(strict=True, reason=(
    "standard SPH with equal masses at a 1e6 density contrast: the hot medium particles next to the clump have "
    "smoothing lengths ~20 clump radii, so their pressure term acts on every clump particle as a confining "
    "volume force; the clump is crushed (median density x13, radius x0.44 by t = 0.3 at 2000 clump particles). "
    "A fix needs a pressure-entropy/pressure-energy formulation or unequal particle masses."))


@pytest.mark.parametrize("size", [pytest.param("short", id="short"),
                                  pytest.param("full", id="full", marks=[pytest.mark.stress, CLUMP_XFAIL])])
def test_dense_clump_in_hot_medium(size, stress_report):
    n_side, n_clump, t_end = {"short": (12, 500, 0.1), "full": (16, 2000, 0.3)}[size]
    sim, ids, radius, centre = dense_clump(n_side, 1e6, n_clump)
    clump = np.isin(sim.state["ids"], ids)
    rho0 = float(np.median(sim.state["density"][clump]))
    contrast = rho0 / float(np.median(sim.state["density"][~clump]))
    before = conserved(sim)
    sim.evolve(t_end * sim.units.unit("time"))
    after = conserved(sim)
    s = sim.state
    clump = np.isin(s["ids"], ids)
    spread = float(np.sqrt(((s["position"][clump] - centre) ** 2).sum(axis=1)).max() / radius)
    ratio = float(np.median(s["density"][clump]) / rho0)
    stress_report(n=sim.n, steps=sim.steps_taken, contrast=contrast, energy_drift=drift(before, after, "energy"),
                  clump_density_ratio=ratio, clump_extent=spread)
    assert contrast > 5e5
    assert drift(before, after, "energy") < 1e-4
    assert spread < 1.5
    assert 0.5 < ratio < 2.0


@pytest.mark.parametrize("size", SIZES)
def test_wendland_kernel_does_not_pair_at_200_neighbours(size, stress_report):
    n_side, t_end = {"short": (12, 2.0), "full": (16, 5.0)}[size]  # two and five sound-crossing times
    h_fact = 1.82  # 4/3 pi (2 h_fact)^3 = 202 neighbours for both kernels (support 2h)
    found = {}
    for kernel in ("wendland_c2", "cubic"):
        sim = noisy_box(n_side, kernel, h_fact)
        sim.evolve(t_end * sim.units.unit("time"))
        distance = nearest_neighbour_distance(sim) * n_side  # in mean spacings
        found[kernel] = (float(distance.min()), float(np.mean(distance < 0.3)))
    stress_report(neighbours=neighbour_number(KERNEL_IDS["wendland_c2"], h_fact),
                  wendland_min_distance=found["wendland_c2"][0], wendland_paired=found["wendland_c2"][1],
                  cubic_min_distance=found["cubic"][0], cubic_paired=found["cubic"][1])
    assert found["wendland_c2"][0] > 0.5
    assert found["cubic"][1] > 0.10  # the control pairs: the measurement can see pairing

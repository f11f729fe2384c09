"""Strong shocks: a Sedov blast at an energy contrast of 1e6, the Noh problem, cold streams colliding at Mach 100.

Pass criteria (all: the run completes with no guard failure):

- Sedov, E_blast / E_thermal(ambient) = 1e6: total energy to 2e-3, the
  density peak within 5% of the Sedov radius at t = 0.05 s.
- Noh (3D, gamma = 5/3, t = 0.6): total energy to 1e-3; the shock, the
  steepest drop of the density profile, within 3 post-shock smoothing
  lengths of R = t/3 = 0.2 (SPH spreads a shock over the kernel: measured
  0.30, 0.28, 0.24 at 2k, 6k and 29k particles); the post-shock density
  (0.3-0.8 R) above 25% of the exact 64 at the short resolution and 50% at
  the full one (SPH approaches 64 only slowly with N: 19, 25, 38).
- Streams at Mach 100: total energy to 1e-3 and momentum to 1e-12; in the
  shocked layer the density within 15% of 4, the specific internal energy
  within 10% of v^2/2 and the bulk speed below 10% of the stream speed.
"""
import numpy as np
import pytest

from conftest import SIZES
from diskjet.scenes import load_scene
from diskjet.validation.sedov import sedov_radius
from scenarios import colliding_streams, conserved, drift, noh_sphere


def radial_profile(sim, values, r_max, bins):
    r = np.sqrt((sim.state["position"] ** 2).sum(axis=1))
    edges = np.linspace(0.0, r_max, bins + 1)
    index = np.digitize(r, edges) - 1
    counts = np.bincount(index, minlength=bins + 1)[:bins]
    profile = np.bincount(index, values, minlength=bins + 1)[:bins] / np.maximum(counts, 1)
    return 0.5 * (edges[1:] + edges[:-1]), profile


@pytest.mark.parametrize("size", SIZES)
def test_sedov_blast_at_energy_contrast_1e6(size, stress_report):
    n_side = {"short": 16, "full": 32}[size]
    p_ambient = 2.0 / 3.0 * 1.0 / 1e6  # (gamma - 1) E / (1e6 V): E = 1 erg in the 1 cm3 box
    scene = load_scene("sedov", overrides=[f"n_side={n_side}", f'ambient_pressure="{p_ambient!r} Ba"'])
    sim = scene.build()
    u_contrast = float(sim.state["internal_energy"].max() / (p_ambient / (2.0 / 3.0)))
    before = conserved(sim)
    sim.evolve(scene.t_end)
    after = conserved(sim)
    centres, profile = radial_profile(sim, sim.state["density"], 0.5, 40)
    radius = float(centres[np.argmax(profile)])
    exact = sedov_radius(1.0, 1.0, 0.05, 5.0 / 3.0)
    stress_report(n=sim.n, steps=sim.steps_taken, peak_u_contrast=u_contrast, energy_drift=drift(before, after, "energy"),
                  shock_radius=radius, exact_radius=exact, peak_density=float(profile.max()))
    assert drift(before, after, "energy") < 2e-3
    assert radius == pytest.approx(exact, rel=0.05)


@pytest.mark.parametrize("size", SIZES)
def test_noh_implosion(size, stress_report):
    cells, floor = {"short": (10, 0.25), "full": (24, 0.5)}[size]
    t_end = 0.6
    sim = noh_sphere(cells)
    before = conserved(sim)
    sim.evolve(t_end * sim.units.unit("time"))
    after = conserved(sim)
    exact = t_end / 3.0
    centres, profile = radial_profile(sim, sim.state["density"], 0.5, 25)
    # between the nearly empty bins at the centre and the sphere's free edge (at 1 - t)
    outside = (centres > 0.5 * exact) & (centres < 0.8 * (1.0 - t_end))
    shock = float(0.5 * (centres[outside][:-1] + centres[outside][1:])[np.argmin(np.diff(profile[outside]))])
    r = np.sqrt((sim.state["position"] ** 2).sum(axis=1))
    inside = (r > 0.3 * exact) & (r < 0.8 * exact)
    post = float(np.median(sim.state["density"][inside]))
    h_post = float(np.median(sim.state["smoothing_length"][inside]))
    stress_report(n=sim.n, steps=sim.steps_taken, energy_drift=drift(before, after, "energy"), shock_radius=shock,
                  exact_radius=exact, h_post_shock=h_post, post_shock_density=post, exact_density=64.0)
    assert drift(before, after, "energy") < 1e-3
    assert abs(shock - exact) < 3.0 * h_post
    assert post > floor * 64.0


@pytest.mark.parametrize("size", SIZES)
def test_cold_streams_collide_at_mach_100(size, stress_report):
    n_x, n_yz = {"short": (32, 10), "full": (96, 12)}[size]
    t_end = 0.3
    sim = colliding_streams(n_x, mach=100.0, n_yz=n_yz)
    before = conserved(sim)
    mass = float(sim.state["mass"].sum())
    sim.evolve(t_end * sim.units.unit("time"))
    after = conserved(sim)
    s = sim.state
    layer = np.abs(s["position"][:, 0] - 0.5) < 0.5 * t_end / 3.0  # inside the shocked layer (half width t/3)
    rho = float(np.median(s["density"][layer]))
    energy = float(np.median(s["internal_energy"][layer]))
    bulk = float(np.median(np.abs(s["velocity"][layer, 0])))
    momentum = float(np.abs(after["momentum"]).max() / mass)
    stress_report(n=sim.n, steps=sim.steps_taken, energy_drift=drift(before, after, "energy"), momentum=momentum,
                  shocked_density=rho, shocked_u=energy, bulk_speed=bulk)
    assert drift(before, after, "energy") < 1e-3
    assert momentum < 1e-12
    assert rho == pytest.approx(4.0, rel=0.15)
    assert energy == pytest.approx(0.5, rel=0.10)
    assert bulk < 0.1

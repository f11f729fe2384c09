"""3D Sedov-Taylor blast: shock radius and peak density against the similarity solution.

The shock radius is measured from the gas the blast has moved: the
mass-weighted radial displacement ``sum m (|x| - |x(0)|)`` of the particles
against ``4 pi rho0 c R^4`` of the exact solution
(:func:`diskjet.validation.sedov.displacement_radius`; gamma = 5/3, for which
``xi_0 = 1.15167`` and ``c = 0.0532``).  It reads positions only, so the
kernel's smoothing of the density does not bias it, and a shock spread over a
few smoothing lengths moves as much mass across a radius as a sharp one.  The
peak of the binned density, the former measure, sits about a smoothing length
behind the shock and is quantised by its bins (0.0125 cm, 3.6% of R).

Expected convergence: the displacement radius is within 1% of the exact one
from ``n_side = 16`` on (measured -0.83%, -0.21%, -0.03% at 16, 24, 32,
against -1.1%, -4.7%, -1.1% for the peak of the binned density); what is left
is the blast's start from energy spread over a smoothing length, whose offset
in time fades as the blast grows and the smoothing length shrinks.  The peak density converges slowly
towards the strong-shock value (gamma + 1)/(gamma - 1) = 4: SPH spreads the
shock over a few smoothing lengths, so the peak of a shell thinner than that
rises roughly as the resolution.
"""
import astropy.units as u
import numpy as np
import pytest

from diskjet.scenes import load_scene
from diskjet.validation.sedov import displacement_radius, sedov_radius


def blast(n_side):
    """Displacement radius, peak of the binned density and the simulation at the scene's end time."""
    scene = load_scene("sedov", overrides=[f"n_side={n_side}"])
    sim = scene.build()
    start = np.empty(sim.n)
    start[sim.state["ids"]] = np.linalg.norm(sim.state["position"], axis=1)
    sim.evolve(scene.t_end)
    p = sim.particles
    r = np.linalg.norm(p.position.to_value(u.cm), axis=1)
    moved = float(np.sum(p.mass.to_value(u.g) * (r - start[sim.state["ids"]])))
    radius = displacement_radius(moved, 1.0, 5.0 / 3.0)
    rho = p.density.to_value(u.g / u.cm ** 3)
    edges = np.linspace(0, 0.5, 41)
    index = np.digitize(r, edges) - 1
    counts = np.bincount(index, minlength=41)[:40]
    profile = np.bincount(index, rho, minlength=41)[:40] / np.maximum(counts, 1)
    return radius, profile.max(), sim


def test_sedov_radius_and_peak_density():
    radius_exact = sedov_radius(1.0, 1.0, 0.05, 5.0 / 3.0)  # 1.15167 (E t^2 / rho)^(1/5) = 0.3475 cm
    errors, peaks = [], []
    for n_side in (16, 24, 32):
        radius, peak, sim = blast(n_side)
        errors.append(radius / radius_exact - 1.0)
        peaks.append(peak)
        assert float(sim.total_energy / (1 * u.erg)) == pytest.approx(1.0, rel=5e-3)
    # the target: within 1% at n_side = 32 (measured -0.03%); within 1% at the coarser ones too (-0.83%
    # at 16, the deterministic result of the lattice set-up, so the margin is what it is)
    assert all(abs(e) < 0.01 for e in errors), errors
    # measured peaks 1.35, 1.73, 2.03: rising towards (gamma+1)/(gamma-1) = 4 with resolution
    assert peaks[0] < peaks[1] < peaks[2] < 4.0

"""3D Sedov-Taylor blast: shock radius and peak density against the similarity solution."""
import astropy.units as u
import numpy as np
import pytest

from diskjet.scenes import load_scene
from diskjet.validation.sedov import sedov_radius


def blast_profile(n_side):
    scene = load_scene("sedov", overrides=[f"n_side={n_side}"])
    sim = scene.build()
    sim.evolve(scene.t_end)
    p = sim.particles
    r = np.sqrt((p.position.to_value(u.cm) ** 2).sum(axis=1))
    rho = p.density.to_value(u.g / u.cm ** 3)
    edges = np.linspace(0, 0.5, 41)
    index = np.digitize(r, edges) - 1
    counts = np.bincount(index, minlength=41)[:40]
    profile = np.bincount(index, rho, minlength=41)[:40] / np.maximum(counts, 1)
    centres = 0.5 * (edges[1:] + edges[:-1])
    k = int(np.argmax(profile))
    return centres[k], profile[k], sim


def test_sedov_radius_and_peak_density():
    radius_exact = sedov_radius(1.0, 1.0, 0.05, 5.0 / 3.0)  # 1.15167 (E t^2 / rho)^(1/5) = 0.3475 cm
    peaks = []
    for n_side in (16, 24, 32):
        radius, peak, sim = blast_profile(n_side)
        # the density peak sits at the shock; 5% as the issue asks
        assert radius == pytest.approx(radius_exact, rel=0.05), (n_side, radius)
        peaks.append(peak)
        assert float(sim.total_energy / (1 * u.erg)) == pytest.approx(1.0, rel=5e-3)
    # measured peaks 1.35, 1.73, 2.03: rising towards (gamma+1)/(gamma-1) = 4 with resolution
    assert peaks[0] < peaks[1] < peaks[2] < 4.0

"""Without a field the viscous disk of the accretion-disk scene stays in equilibrium.

The scene with ``field_strength = 0`` and no infall ring: over ``N_ORBITS``
orbits at R0 the surface density between 1.5 R_in and 0.7 R_out (1.5-2.8 au,
four bins) and the disk's aspect ratio there must stay put.  The viscous
evolution over this time is negligible (``t_visc = R^2/nu = 1 / (alpha (H/R)^2
Omega) ~ 2000 yr`` at 2 au for alpha_ss = 0.01), so any change is numerical.

What limits it is the vertical resolution: with h ~ H at the midplane
(N = 5000) particle noise thickens the disk by ~12% in 10 orbits; at N =
20,000 (h ~ 0.75 H) by 6%.  Measured, tapered edges, seed 1:

- N = 5000, 4 orbits (default test): surface density change 1.8% (L1, four
  bins), H/R 0.0968 -> 0.1017 (+5.0%);
- N = 20,000, 10 orbits (slow test): surface density change 3.3%, H/R 0.0966
  -> 0.1024 (+6.0%).

Tolerances are the issue's: 5% in the surface density, 10% in H/R.
"""
import numpy as np
import pytest

from diskjet.cli import main
from diskjet.io.snapshots import open_snapshots, read_snapshot

EDGES = np.linspace(1.5, 2.8, 5)  # au: 1.5 R_in to 0.7 R_out, R_in = 1 au, R_out = 4 au


def profile(path, index):
    snap = read_snapshot(path, index)
    pos = snap["position"].to_value("au")
    radius = np.hypot(pos[:, 0], pos[:, 1])
    mass = snap["mass"].to_value("solMass")
    annulus_mass, _ = np.histogram(radius, EDGES, weights=mass)
    sigma = annulus_mass / (np.pi * np.diff(EDGES ** 2))
    inside = (radius > EDGES[0]) & (radius < EDGES[-1])
    aspect = np.sqrt(np.average((pos[inside, 2] / radius[inside]) ** 2, weights=mass[inside]))
    return sigma, aspect


def quiet_disk(tmp_path, n, orbits):
    out = tmp_path / f"disk{n}"
    args = ["run", "accretion_disk", "-o", str(out), "-q", "--no-plots"]
    for item in (f"n_particles={n}", "infall_fraction=0", 'field_strength="0 G"', f'run.t_end="{orbits} yr"',
                 "run.n_snapshots=2"):
        args += ["--set", item]
    assert main(args) == 0
    path = out / "snapshots.nc"
    first, last = profile(path, 0), profile(path, -1)
    change = np.abs(last[0] - first[0]).sum() / first[0].sum()
    growth = last[1] / first[1] - 1.0
    n_snapshots = open_snapshots(path).sizes["snapshot"]
    return change, growth, first[1], last[1], n_snapshots


def test_quiet_disk_stays_in_equilibrium(tmp_path):
    # 1 au orbits in 1 yr around 1 solar mass: t_end in yr is the number of orbits at R0
    change, growth, before, after, _ = quiet_disk(tmp_path, 5000, 4)
    assert change < 0.05, f"surface density changed by {change:.3f}"
    assert abs(growth) < 0.10, f"H/R went from {before:.4f} to {after:.4f}"


@pytest.mark.slow
def test_ten_orbits_at_high_resolution(tmp_path):
    change, growth, before, after, _ = quiet_disk(tmp_path, 20000, 10)
    print(f"N = 20000, 10 orbits: surface density change {change:.4f}, H/R {before:.4f} -> {after:.4f}")
    assert change < 0.05
    assert abs(growth) < 0.10

"""The disk viscosity against the spreading ring of Lynden-Bell & Pringle (1974).

The ``viscous_ring`` scene starts from the analytic profile at tau0 = 0.016
(with its viscous inflow) and evolves with the Shakura-Sunyaev switch of the
artificial viscosity (alpha_ss = 0.1, H/R = 0.1 at R0, c_s ~ R^-3/4 so that
nu is constant).  After 0.5 yr (tau = 0.054, the ring's width more than
doubled from sqrt(tau0)) the binned surface density is compared with the
analytic one.

Measured (seed 1): L1 = 0.117 at N = 2000 and 0.057 at N = 8000 (the error
halves for 4x the particles: sampling noise, ~N^-1/2); the best-fitting tau is
16% above the analytic one at N = 2000 and 5% above at N = 8000, i.e. the
viscosity approaches ``alpha_ss c_s H`` with resolution (at N = 16,000 and
tau = 0.091 the L1 error is 0.042 and the fitted tau 8% high).  Tolerances: L1 below 0.16 and 0.08, falling by at least
1.5x, and the fitted tau within 15% at N = 8000.
"""
import numpy as np
import pytest

from diskjet.cli import main
from diskjet.io.snapshots import read_snapshot
from diskjet.scenes import load_scene
from diskjet.scenes.viscous_ring import ring_viscosity
from diskjet.validation import viscous_ring as analytic

T_END = "0.5 yr"
EDGES = np.linspace(0.3, 1.7, 29)  # in units of R0 = 1 au


def evolve(tmp_path, n):
    sets = [f"n_particles={n}", "run.n_snapshots=1", f'run.t_end="{T_END}"']
    args = ["run", "viscous_ring", "-o", str(tmp_path / f"ring{n}"), "-q", "--no-plots"]
    for s in sets:
        args += ["--set", s]
    assert main(args) == 0
    scene = load_scene("viscous_ring", overrides=sets)
    units = scene.units
    snap = read_snapshot(tmp_path / f"ring{n}" / "snapshots.nc", -1)
    time = units.to_code(snap["time"], "time", "time")
    tau = scene.parameters["initial_tau"] + analytic.dimensionless_time(time, ring_viscosity(scene.parameters,
                                                                                             units))
    pos = snap["position"].to_value("au")
    radius = np.hypot(pos[:, 0], pos[:, 1])
    annulus_mass, _ = np.histogram(radius, EDGES, weights=snap["mass"].to_value("solMass"))
    ring_mass = scene.parameters["ring_mass"].to_value("solMass")
    error, _ = analytic.l1_error(EDGES, annulus_mass, tau, ring_mass)
    taus = np.linspace(0.5 * tau, 1.5 * tau, 201)
    best = taus[np.argmin([analytic.l1_error(EDGES, annulus_mass, t, ring_mass)[0] for t in taus])]
    return error, tau, best


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("ring")
    return {n: evolve(tmp, n) for n in (2000, 8000)}


def test_analytic_solution_is_normalised_and_spreads():
    r = np.linspace(1e-4, 4, 40001)
    for tau in (0.01, 0.05, 0.2):
        mass = np.trapezoid(2 * np.pi * r * analytic.surface_density(r, tau), r)
        np.testing.assert_allclose(mass, 1.0, rtol=2e-3)  # the part inside 1e-4 R0 and beyond 4 R0 is smaller
    # inner part flows in, outer part out (angular momentum goes outwards)
    v = analytic.radial_velocity(np.array([0.8, 1.2]), 0.05, 1e-3)
    assert v[0] < 0 < v[1]


def test_ring_spreads_like_the_analytic_solution(results):
    coarse, fine = results[2000][0], results[8000][0]
    assert coarse < 0.16
    assert fine < 0.08
    assert fine < coarse / 1.5


def test_viscosity_matches_alpha_ss(results):
    error, tau, best = results[8000]
    # tau ~ nu t: the best-fitting tau measures the effective viscosity
    assert abs(best / tau - 1) < 0.15

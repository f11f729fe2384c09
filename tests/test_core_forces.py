"""Hydro forces: oracle comparison and pairwise conservation of momentum and energy."""
import numpy as np
import pytest

import diskjet

from helpers import CGS, gas, periodic_box
from reference_sph import pressure_acceleration


def random_gas(n=1500, seed=3, vscale=1.0):
    rng = np.random.default_rng(seed)
    pos = rng.random((n, 3))
    vel = vscale * rng.standard_normal((n, 3))
    u = rng.uniform(0.5, 2.0, n)
    return gas(pos, vel, mass=rng.uniform(0.5, 1.5, n) / n, internal_energy=u)


def test_pressure_force_matches_reference():
    hydro = diskjet.Hydro(eos=diskjet.Adiabatic(gamma=5 / 3), h_tolerance=1e-10)
    sim = diskjet.Simulation(random_gas(), units=CGS, hydro=hydro, boundary=periodic_box())
    sim.initialise()
    s = sim.state
    a = pressure_acceleration(s["position"], s["mass"], s["smoothing_length"], s["density"], s["omega"],
                              s["pressure"], 0, sim.period)
    scale = np.abs(a).max()
    np.testing.assert_allclose(s["acceleration"], a, atol=1e-11 * scale)


@pytest.mark.parametrize("conductivity", [False, True])
def test_pairwise_conservation_with_viscosity_and_conductivity(conductivity):
    hydro = diskjet.Hydro(eos=diskjet.Adiabatic(gamma=1.4), viscosity=diskjet.ArtificialViscosity(switch=None),
                          conductivity=diskjet.ArtificialConductivity() if conductivity else None)
    sim = diskjet.Simulation(random_gas(), units=CGS, hydro=hydro, boundary=periodic_box())
    sim.initialise()
    s = sim.state
    m = s["mass"][:, None]
    force = (m * s["acceleration"]).sum(axis=0)
    scale = (m * np.abs(s["acceleration"])).sum()
    # total force vanishes to round-off (pairs are antisymmetric)
    assert np.all(np.abs(force) < 1e-13 * scale)
    # dE/dt = sum m v.a + sum m du/dt vanishes to round-off (evaluated with the same velocities)
    power = float((m * s["velocity"] * s["acceleration"]).sum())
    heating = float((s["mass"] * s["du_dt"]).sum())
    assert abs(power + heating) < 1e-12 * (abs(power) + abs(heating))


def test_viscous_heating_is_non_negative_per_particle():
    # without pressure work (isolated AV contribution) the viscous heating of each particle is >= 0
    hydro_on = diskjet.Hydro(eos=diskjet.Adiabatic(gamma=1.4), viscosity=diskjet.ArtificialViscosity(switch=None))
    hydro_off = diskjet.Hydro(eos=diskjet.Adiabatic(gamma=1.4))
    rates = []
    for hydro in (hydro_on, hydro_off):
        sim = diskjet.Simulation(random_gas(seed=9), units=CGS, hydro=hydro, boundary=periodic_box())
        sim.initialise()
        order = np.argsort(sim.state["ids"])
        rates.append(sim.state["du_dt"][order])
    assert np.all(rates[0] - rates[1] >= -1e-12 * np.abs(rates[1]).max())


def test_switched_off_terms_allocate_nothing():
    iso = diskjet.Simulation(random_gas(), units=CGS, hydro=diskjet.Hydro(eos=diskjet.Isothermal(sound_speed="1 cm/s")),
                             boundary=periodic_box())
    assert "du_dt" not in iso.state and "alpha" not in iso.state and "internal_energy_predicted" not in iso.state
    const = diskjet.Simulation(random_gas(), units=CGS,
                               hydro=diskjet.Hydro(eos=diskjet.Adiabatic(),
                                                   viscosity=diskjet.ArtificialViscosity(switch=None)),
                               boundary=periodic_box())
    assert "alpha" not in const.state and "du_dt" in const.state
    nohydro = diskjet.Simulation(random_gas(), units=CGS, timestepping=diskjet.TimeStepping(max_step="0.1 s"))
    assert set(nohydro.state) == {"position", "velocity", "mass", "ids", "internal_energy", "acceleration"}
    nohydro.evolve("1 s")
    assert nohydro.tree is None


def _passes_of(sim, mask):
    """The density and force passes of ``sim``'s state over the leaves that hold ``mask`` (all: None), on copies."""
    from diskjet.core import density as core_density
    from diskjet.core import forces as core_forces
    from diskjet.core import timebins as core_timebins

    s = sim.state
    tree = sim.tree
    passes = sim.hydro.passes
    if mask is None:
        leaves, picks = tree.leaves, np.zeros(0, dtype=np.bool_)
    else:
        leaves = core_timebins.leaves_holding(tree.leaves, tree.start, tree.count, np.flatnonzero(mask))
        picks = mask
    h = s["smoothing_length"].copy()
    h *= 1.0 + 0.02 * np.sin(np.arange(h.size))  # a solve that starts away from the answer
    found = {name: s[name].copy() for name in ("density", "omega", "div_v", "n_neighbours", "status")}
    h_solve = (passes.hydro.kernel_id, passes.hydro.support, passes.hydro.h_fact, passes.hydro.h_tolerance, 30)
    core_density.density_pass(leaves, picks, s["position"], s["velocity"], s["mass"], h, h_solve, tree.arrays,
                              found["density"], found["omega"], found["div_v"], found["n_neighbours"],
                              found["status"], passes.no_zeta)
    acc = np.zeros_like(s["acceleration"])
    du_dt = np.zeros(s["position"].shape[0])
    vsig = np.zeros(s["position"].shape[0])
    gas_arrays = (s["density"], s["omega"], s["pressure"], s["sound_speed"], s["internal_energy"],
                  s.get("alpha", passes.no_alpha))
    core_forces.hydro_force_pass(leaves, picks, s["position"], s["velocity"], s["mass"], s["smoothing_length"],
                                 s["support_radius"], gas_arrays, passes.hydro_constants, tree.arrays,
                                 (acc, du_dt, vsig), (0.0, passes.no_zeta, passes.no_zeta))
    return dict(found, smoothing_length=h, acceleration=acc, du_dt=du_dt, vsig_max=vsig)


@pytest.mark.parametrize("layout", ["periodic", "clustered"])
def test_passes_over_a_few_particles_of_each_leaf_match_the_full_passes_to_the_bit(layout):
    """A block step's passes gather the candidates of the updated particles' box, not the leaf's; same values.

    The candidates of the smaller box are those of the leaf's box, in the same
    order, less some that none of the updated particles reaches, so every sum
    is the same to the last bit (compared with the pass over every particle).
    """
    from test_core_tree import clustered_disk

    rng = np.random.default_rng(21)
    n = 3000
    if layout == "periodic":
        pos, boundary = rng.random((n, 3)), periodic_box()
    else:
        pos, boundary = clustered_disk(n, rng), None
    particles = gas(pos, 0.3 * rng.standard_normal((n, 3)), mass=rng.uniform(0.5, 1.5, n) / n,
                    internal_energy=rng.uniform(0.5, 2.0, n))
    hydro = diskjet.Hydro(eos=diskjet.Adiabatic(gamma=5 / 3), viscosity=diskjet.ArtificialViscosity(switch=None),
                          conductivity=diskjet.ArtificialConductivity())
    sim = diskjet.Simulation(particles, units=CGS, hydro=hydro, boundary=boundary)
    sim.initialise()
    every = _passes_of(sim, None)
    for fraction in (0.02, 0.2, 0.7):
        mask = rng.random(n) < fraction
        few = _passes_of(sim, mask)
        for name, values in few.items():
            np.testing.assert_array_equal(values[mask], every[name][mask], err_msg=f"{name}, {fraction:.0%} updated")

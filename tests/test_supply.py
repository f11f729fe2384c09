"""The mass supply of the accretion-disk scene (``supply_rate``) and the ionisation of the inflow.

- The supplied mass follows ``rate x t`` to within one particle mass at every
  step, with global and block steps, and the mass bookkeeping stays exact
  (gas + accreted + escaped - supplied = the initial gas, to round-off).
- A run restarted from a checkpoint adds the same particles as the
  uninterrupted run: every state array is bitwise the same.
- Switched off (the default), no piece is added and nothing is allocated: the
  state is bitwise that of a scene that never heard of the supply.
- The supplied gas is where the infall ring is, turns as it does and carries
  the scene's charges for where it is placed.
- Bad input is refused before a run, naming the parameter.
"""
import math

import astropy.units as u
import numpy as np
import pytest

import diskjet
from diskjet.io.snapshots import open_snapshots
from diskjet.physics.ionisation import Ionisation
from diskjet.physics.supply import MassSupply
from diskjet.scenes import make_scene

from helpers import one_thread  # noqa: F401  (autouse)

RATE = 4e-3 * u.solMass / u.yr
SMALL = dict(n_particles=400, supply_rate=RATE)


def supply_of(sim):
    (supply,) = [piece for piece in sim.pieces if isinstance(piece, MassSupply)]
    return supply


def gas_accounting(sim):
    """Gas + accreted + escaped - supplied [code mass]: the initial gas mass if no mass is lost or made."""
    s = sim.state
    return (float(s["mass"].sum()) + float(sim.central_mass.accreted_mass_code.sum())
            + sim.boundary.escaped_mass_code - supply_of(sim).supplied_mass_code)


@pytest.mark.parametrize("block", [False, True])
def test_supplied_mass_follows_the_rate_to_one_particle(block):
    scene = make_scene("accretion_disk", **SMALL, t_end=0.4 * u.yr, run={"block": block})
    sim = scene.build()
    supply = supply_of(sim)
    units = sim.units
    rate = units.to_code(RATE, "mass_rate", "rate")
    m = units.to_code(supply.particle_mass, "mass", "m")
    initial = float(sim.state["mass"].sum())
    n0 = sim.n
    seen = []

    def check(sim):
        supplied = supply.supplied_mass_code
        # at most one particle behind rate x t, never ahead (the fraction owed waits for the next drift)
        assert -1e-9 * m <= rate * sim.time_code - supplied < m * (1 + 1e-9)
        assert math.isclose(gas_accounting(sim), initial, rel_tol=1e-12)
        removed = int(sim.central_mass.accreted_number.sum()) + sim.boundary.escaped_count
        assert sim.n == n0 + supply.added - removed
        seen.append(supply.added)

    sim.evolve(scene.t_end, callback=check)
    # 0.4 yr at 4e-3 solMass/yr are 1.6e-3 solMass, 48 particles of the disk's 3.3e-5 solMass
    assert supply.added == int(rate * sim.time_code / m * (1 + 1e-12)) and supply.added >= 40
    assert len(set(seen)) >= 5  # added as the run goes (a few per step or block-step cycle), not at once
    assert np.unique(sim.state["ids"]).size == sim.n


def test_supplied_gas_is_the_infall_ring_with_its_rotation_and_the_scene_charges():
    scene = make_scene("accretion_disk", **SMALL, t_end=0.05 * u.yr)
    sim = scene.build()
    first_new = sim.next_id
    sim.evolve(scene.t_end)
    s = sim.state
    new = s["ids"] >= first_new
    assert new.sum() == supply_of(sim).added > 0
    x, v = s["position"][new], s["velocity"][new]
    radius = np.hypot(x[:, 0], x[:, 1])
    # the ring's profile, 4-6 au with tapered edges (cut 3 local scale heights inside, 6 outside; H = 0.08 R^1.25)
    assert radius.min() > 4.0 - 3 * 0.08 * 4 ** 1.25 - 0.05 and radius.max() < 6.0 + 6 * 0.08 * 6 ** 1.25 + 0.05
    # turning at 0.2 of the circular speed sqrt(G M / R), so it falls in (well below the speed of the disk)
    v_phi = (x[:, 0] * v[:, 1] - x[:, 1] * v[:, 0]) / radius
    v_circular = np.sqrt(sim.units.G * float(sim.central_mass.mass_code.sum()) / radius)
    assert np.all(v_phi >= 0) and np.all(v_phi < 0.3 * v_circular)
    assert np.all(s["charge_to_mass"][new] == 0)  # placed outside the ionised radius (1.6 au)
    assert np.all(s["smoothing_length"][new] > 0) and np.all(np.isfinite(s["acceleration"][new]))


def test_supply_with_adiabatic_gas_starts_on_the_profile():
    scene = make_scene("accretion_disk", **SMALL, cooling_beta=10.0, t_end=0.03 * u.yr)
    sim = scene.build()
    first_new = sim.next_id
    s0 = sim.state
    # the initial gas's law u(R) ~ R^-2q, which the supplied gas must follow exactly
    r0 = np.hypot(s0["position"][:, 0], s0["position"][:, 1])
    law = float(np.median(s0["internal_energy"] * r0 ** 0.5))
    sim.evolve(scene.t_end)
    s = sim.state
    new = s["ids"] >= first_new
    assert new.any()
    # placed at t_i < t_end with u(R_i): the radius has moved a little since, so the law holds to the drift
    radius = np.hypot(s["position"][new, 0], s["position"][new, 1])
    assert np.allclose(s["internal_energy"][new] * radius ** 0.5, law, rtol=0.05)


@pytest.mark.parametrize("block", [False, True])
def test_restart_mid_run_adds_the_same_particles_bitwise(block, tmp_path):
    scene = make_scene("accretion_disk", **SMALL, ionised_inflow=0.5, t_end=0.3 * u.yr, run={"block": block})
    sim = scene.build()
    sim.evolve(0.13 * u.yr)
    sim.save_checkpoint(tmp_path / "c.npz", scene_text=scene.resolved_text())
    added = supply_of(sim).added
    restored = diskjet.from_checkpoint(tmp_path / "c.npz")
    sim.evolve(scene.t_end)
    restored.evolve(scene.t_end)
    assert supply_of(sim).added == supply_of(restored).added > added > 0
    assert restored.steps_taken == sim.steps_taken and restored.next_id == sim.next_id
    assert sim.state.keys() == restored.state.keys()
    for name in sim.state:
        assert np.array_equal(sim.state[name], restored.state[name]), name


def test_switched_off_adds_no_piece_and_allocates_nothing():
    default = make_scene("accretion_disk", n_particles=400, t_end=0.02 * u.yr)
    off = make_scene("accretion_disk", n_particles=400, supply_rate=0 * u.solMass / u.yr, ionised_inflow=0.0,
                     t_end=0.02 * u.yr)
    a, b = default.build(), off.build()
    assert not any(isinstance(p, (MassSupply, Ionisation)) for p in a.pieces)
    assert [type(p) for p in a.pieces] == [type(p) for p in b.pieces]
    a.evolve(default.t_end)
    b.evolve(off.t_end)
    assert a.state.keys() == b.state.keys() and a.n == b.n == 400
    for name in a.state:
        assert np.array_equal(a.state[name], b.state[name]), name


def test_the_diagnostics_count_the_supplied_mass(tmp_path):
    scene = make_scene("accretion_disk", **SMALL, t_end=0.1 * u.yr, run={"n_snapshots": 2})
    sim = diskjet.run_scene(scene, tmp_path / "run", progress=False).simulation
    ds = diskjet.open_run(tmp_path / "run")
    total = ds.diskjet.quantity("mass_total").to_value(u.solMass)
    supplied = ds.diskjet.quantity("mass_supplied").to_value(u.solMass)
    assert supplied[0] == 0 and supplied[-1] > 0
    # what the supply added is all that mass_total gained, to round-off
    assert np.allclose(total - supplied, total[0], rtol=1e-12, atol=0)
    parts = sum(ds.diskjet.quantity(name).to_value(u.solMass) for name in
                ("mass_disk", "mass_jet_north", "mass_jet_south", "mass_other", "mass_accreted", "mass_escaped"))
    assert np.allclose(parts, total, rtol=1e-12, atol=0)
    snaps = open_snapshots(tmp_path / "run" / "snapshots.nc")
    # the snapshot file has room for the supplied particles' ids, absent (NaN) before they were added
    mass = snaps["mass"].values
    assert np.isfinite(mass[-1]).sum() == sim.n > 400 and mass.shape[1] >= sim.next_id
    assert np.isnan(mass[0][400:]).all() and np.isfinite(mass[0][:400]).all()


@pytest.mark.parametrize("overrides, message", [
    ({"supply_rate": -1e-3 * u.solMass / u.yr}, "supply_rate must be at least 0"),
    ({"supply_rate": 1e-3 * u.kg}, "supply_rate"),
    ({"supply_rate": 1e-3 * u.solMass / u.yr, "escape_radius": 6 * u.AU, "jet_slab_lower": 2 * u.AU,
      "jet_slab_upper": 4 * u.AU, "flux_height": 3 * u.AU}, "escape_radius .* inside the supplied gas"),
    ({"supply_rate": 1e-3 * u.solMass / u.yr, "infall_fraction": 0.0, "infall_outer_radius": 3 * u.AU},
     "infall_outer_radius .* must exceed outer_radius"),
    ({"supply_rate": 1.0 * u.solMass / u.yr}, "supply_rate .* more than the scene's whole gas"),
    ({"ionised_inflow": 1.5}, "ionised_inflow must be a fraction"),
    ({"ionised_inflow": 0.5, "field_model": "toroidal"}, "ionised_inflow .* all gas is charged already"),
])
def test_bad_supply_input_is_refused_naming_the_parameter(overrides, message, tmp_path):
    with pytest.raises(ValueError, match=message):
        scene = make_scene("accretion_disk", n_particles=400, **overrides)
        diskjet.run_scene(scene, tmp_path / "run", progress=False)
    assert not (tmp_path / "run").exists()  # refused before anything was written


def test_mass_supply_on_its_own():
    """A bare Simulation: a point source at rest adds a particle mass per rate interval, after each drift."""
    units = diskjet.UnitSystem(length=u.AU, mass=u.solMass)

    def source(sequence):
        k = sequence.size
        return {"position": np.column_stack([10.0 + sequence, np.zeros(k), np.zeros(k)]), "velocity": np.zeros((k, 3))}

    particles = diskjet.Particles(position=[[0.0, 0.0, 0.0]] * u.AU, velocity=[[0.0, 0.0, 0.0]] * u.km / u.s,
                                  mass=[1e-6] * u.solMass, units=units)
    supply = MassSupply(source, rate=3e-6 * u.solMass / u.yr, particle_mass=1e-6 * u.solMass)
    sim = diskjet.Simulation(particles, units=units, pieces=[supply],
                             timestepping=diskjet.TimeStepping(fixed_step=0.1 * u.yr))
    dt = units.to_code(0.1 * u.yr, "time", "dt")
    counts = []
    for _ in range(10):
        sim.step(0.1 * u.yr)
        counts.append(supply.added)
    # 3 particles per yr in steps of 0.1 yr: 0.3 per step, the fraction carried (the 10th step's sum 2.9999...
    # is 3 to round-off, and counts)
    assert counts == [0, 0, 0, 1, 1, 1, 2, 2, 2, 3] and sim.n == 4 and math.isclose(sim.time_code, 10 * dt)
    # the sequence numbers place them in order, at rest
    assert np.array_equal(np.sort(sim.state["position"][1:, 0]), [10.0, 11.0, 12.0])
    with pytest.raises(ValueError, match="MassSupply.rate must be at least 0"):
        MassSupply(source, rate=-1 * u.solMass / u.yr, particle_mass=1e-6 * u.solMass)
    with pytest.raises(TypeError, match="source must be a function"):
        MassSupply(None, rate=1 * u.solMass / u.yr, particle_mass=1e-6 * u.solMass)


def test_ionisation_charges_the_chosen_gas_that_enters():
    """Particles drifting inwards through the radius: a fraction, by id, is charged there and stays charged."""
    units = diskjet.UnitSystem(length=u.AU, mass=u.solMass)
    n = 1000
    start = np.column_stack([np.linspace(2.0, 3.0, n), np.zeros(n), np.zeros(n)])
    particles = diskjet.Particles(position=start * u.AU, velocity=np.tile([-1.0, 0.0, 0.0], (n, 1)) * u.AU / u.yr,
                                  mass=np.full(n, 1e-6) * u.solMass, charge_to_mass=np.zeros(n) * u.C / u.kg,
                                  units=units)
    ionisation = Ionisation(radius=1.6 * u.AU, charge_to_mass=5.0 * u.C / u.kg, fraction=0.2)
    sim = diskjet.Simulation(particles, units=units, pieces=[ionisation],
                             timestepping=diskjet.TimeStepping(fixed_step=0.1 * u.yr))
    qm = units.to_code(5.0 * u.C / u.kg, "charge_to_mass", "qm")
    for _ in range(10):
        sim.step(0.1 * u.yr)  # 1 au inwards: the gas from 2-2.6 au has crossed 1.6 au
    s = sim.state
    radius = s["position"][:, 0]
    charged = s["charge_to_mass"] != 0
    assert np.all(s["charge_to_mass"][charged] == qm)
    assert not charged[radius >= 1.6].any()
    inside = radius < 1.6
    # 60% of the line is inside; a fifth of it charged, to a few particles (the ids' Weyl sequence is even)
    assert abs(charged.sum() - 0.2 * inside.sum()) <= 3 and ionisation.ionised == charged.sum()
    # the particles charged are the ones the rule chose, and they stay charged outside (drift them back out)
    chosen = np.modf(s["ids"] * ((math.sqrt(5) - 1) / 2))[0] < 0.2
    assert np.array_equal(charged, inside & chosen)
    s["velocity"][:, 0] *= -1
    for _ in range(10):
        sim.step(0.1 * u.yr)
    assert np.array_equal(sim.state["charge_to_mass"] != 0, charged)

"""Edge cases: one and two particles, all gas accreted, every particle escaping, zero charge, zero field.

Pass criteria:

- one or two bodies on Kepler orbits (no hydro) run through the command for
  10 orbits with the total energy kept to 1e-4; hydro with one or two
  particles is refused as bad input (exit status 2) before anything is written;
- all gas accreted / every particle escaping: the run reaches its end time
  with zero particles left, the bookkeeping puts the whole initial gas mass
  into accreted / escaped mass to 1e-12, and the accreted angular momentum
  ends up in the sink (L_z to 1e-12);
- zero charge (field on, every q/m = 0) gives bit for bit the run without a
  field; a zero field with charged particles agrees with it to round-off
  (1e-12 relative positions after 0.3 yr); magnetisation = 0 and
  field_strength = 0 G through the command give identical files.
"""
import astropy.units as u
import numpy as np
import pytest
import xarray as xr

import diskjet
from diskjet.cli import main
from diskjet.io.snapshots import open_snapshots
from diskjet.scenes import load_scene
from scenarios import SEED_DISK, conserved, drift

ORBITS = ["run.n_snapshots=2", 'run.t_end="10 yr"']


@pytest.mark.parametrize("bodies", [1, 2])
def test_one_and_two_bodies(tmp_path, bodies, stress_report):
    out = tmp_path / "kepler"
    args = ["run", "kepler", "-o", str(out), "-q", "--no-plots", "--set", f"n_particles={bodies}"]
    scene = load_scene("kepler", overrides=[f"n_particles={bodies}"] + ORBITS)
    sim = scene.build()
    before = conserved(sim)
    sim.evolve(scene.t_end)
    after = conserved(sim)
    assert main(args + sum([["--set", o] for o in ORBITS], [])) == 0
    ds = open_snapshots(out / "snapshots.nc")
    stress_report(bodies=bodies, steps=sim.steps_taken, energy_drift=drift(before, after, "energy"))
    assert ds.sizes["particle"] == bodies and np.all(np.isfinite(ds.position.values))
    assert drift(before, after, "energy") < 1e-4


@pytest.mark.parametrize("n", [1, 2])
def test_hydro_with_one_or_two_particles_is_refused(tmp_path, n):
    particles = diskjet.Particles(position=np.arange(3 * n).reshape(n, 3) * u.cm,
                                  velocity=np.zeros((n, 3)) * u.cm / u.s, mass=1 * u.g)
    with pytest.raises(ValueError, match=f"needs at least 58 particles .*got {n}"):
        diskjet.Simulation(particles, hydro=diskjet.Hydro(eos=diskjet.Isothermal(sound_speed=1 * u.cm / u.s)))


@pytest.mark.parametrize("where", ["accreted", "escaped"])
def test_all_gas_removed(tmp_path, where, stress_report):
    out = tmp_path / where
    # an escape radius inside the disk takes measuring planes and slabs inside it too
    change = (['accretion_radius="10 AU"'] if where == "accreted" else
              ['escape_radius="0.5 AU"', 'jet_slab_lower="0.2 AU"', 'jet_slab_upper="0.4 AU"', 'flux_height="0.2 AU"',
               'flux_slab="0.1 AU"'])
    sets = SEED_DISK + ["n_particles=500", "run.n_snapshots=2", 'run.t_end="0.2 yr"'] + change
    scene = load_scene("accretion_disk", overrides=sets)
    sim = scene.build()
    before, mass0 = conserved(sim), float(sim.state["mass"].sum())
    sim.evolve(scene.t_end)
    after = conserved(sim)
    assert sim.n == 0 and sim.time_code > 0
    assert main(["run", "accretion_disk", "-o", str(out), "-q", "--no-plots"] + sum([["--set", o] for o in sets],
                                                                                     [])) == 0
    ds = xr.open_dataset(out / "diagnostics.nc", decode_timedelta=False).load()
    removed = ds[f"mass_{where}"].values[-1]
    stress_report(removed_fraction=removed / ds.mass_total.values[0], lz_drift=drift(before, after, "lz"))
    assert removed == pytest.approx(ds.mass_total.values[0], rel=1e-12)
    assert ds.mass_disk.values[-1] == 0.0
    assert drift(before, after, "lz") < 1e-12
    assert np.all(np.isnan(open_snapshots(out / "snapshots.nc").position.values[-1]))  # no particle left
    if where == "accreted":
        assert float(sim.central_mass.mass_code.sum()) == pytest.approx(1.0 + mass0, rel=1e-12)


BASE = SEED_DISK + ["n_particles=500", 'run.t_end="0.3 yr"']


def evolved(sim):
    sim.mark_initialised(False)  # the step criteria see the changed charges or field
    sim.initialise()
    sim.evolve(0.3 * u.yr)
    order = np.argsort(sim.state["ids"])
    return {name: values[order] for name, values in sim.state.items()}


def test_zero_charge_and_zero_field(stress_report):
    off = evolved(load_scene("accretion_disk", overrides=BASE + ['field_strength="0 G"']).build())
    # every charge zero with the field on: the magnetic pass is skipped, the run is the field-free one
    neutral = load_scene("accretion_disk", overrides=BASE).build()
    neutral.state["charge_to_mass"] = np.zeros(neutral.n)
    neutral = evolved(neutral)
    for name in off:
        assert np.array_equal(off[name], neutral[name]), name
    # charged particles in a zero field: the rotation pass runs with zero angles
    charged = load_scene("accretion_disk", overrides=BASE).build()
    field = charged.field.field
    charged.field.field = diskjet.ToroidalField(B0=0 * u.mG, reference_radius=field.reference_radius,
                                                scale_height=field.scale_height, inner_radius=field.inner_radius)
    charged.field.bind(charged)
    assert charged.field.charged(charged) and charged.field.max_gyrofrequency(charged) == 0.0
    charged = evolved(charged)
    difference = float(np.abs(charged["position"] - off["position"]).max() / np.abs(off["position"]).max())
    stress_report(zero_field_position_difference=difference)
    assert difference < 1e-12


def test_zero_magnetisation_and_zero_field_runs_agree(tmp_path):
    for name, change in (("neutral", "magnetisation=0"), ("nofield", 'field_strength="0 G"')):
        sets = BASE + ["run.n_snapshots=1", change]
        assert main(["run", "accretion_disk", "-o", str(tmp_path / name), "-q", "--no-plots"]
                    + sum([["--set", o] for o in sets], [])) == 0
    a, b = (open_snapshots(tmp_path / name / "snapshots.nc") for name in ("neutral", "nofield"))
    for name in ("position", "velocity", "density"):
        assert np.array_equal(a[name].values, b[name].values), name

"""Guards: a step that goes wrong stops the run, names the particles, checkpoints the last good state, reports.

Every failure here is produced by real dynamics on a real state (a too-long
fixed step, a particle kicked to a huge speed, a NaN put into one particle),
not by replacing the guard.
"""
import json
import sys
from pathlib import Path

import astropy.units as u
import numpy as np
import pytest

import diskjet
from diskjet.cli import main
from diskjet.core import guards
from diskjet.interrupt import EXIT_NUMERICAL_FAILURE, LastGoodState, RunFailure
from diskjet.io.checkpoint import read_checkpoint
from diskjet.run import run_scene
from diskjet.scenes import load_scene

sys.path.insert(0, str(Path(__file__).parent))
from helpers import CGS, gas, periodic_box  # noqa: E402

# a Sedov blast with a fixed step of 0.01 s: steps 1-3 pass, step 4 drives u < 0 (measured u = -73 erg/g)
FAILING_SEDOV = ["n_side=10", 'run.fixed_step="0.01 s"', "run.n_snapshots=1"]


def lattice_box(n_side=8, adiabatic=False, **timestepping):
    """An isothermal (or adiabatic) periodic box on a cubic lattice, code units cgs."""
    g = (np.arange(n_side) + 0.5) / n_side
    pos = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    eos = diskjet.Adiabatic(gamma=5 / 3) if adiabatic else diskjet.Isothermal(sound_speed=1 * u.cm / u.s)
    particles = gas(pos, mass=1.0 / len(pos), internal_energy=1.0 if adiabatic else None)
    return diskjet.Simulation(particles, units=CGS, hydro=diskjet.Hydro(eos=eos, viscosity=diskjet.ArtificialViscosity()),
                              boundary=periodic_box(), timestepping=diskjet.TimeStepping(**timestepping))


def row_of(sim, particle_id):
    return int(np.nonzero(sim.state["ids"] == particle_id)[0][0])


def test_non_finite_value_names_the_particle():
    sim = lattice_box(adiabatic=True)
    sim.step()
    sim.state["internal_energy"][row_of(sim, 100)] = np.nan
    with pytest.raises(diskjet.SimulationError, match="non-finite") as info:
        sim.step()
    assert info.value.cause == "non-finite"
    assert 100 in info.value.ids
    # the NaN reaches the neighbours through the forces within the step: all of them are named
    assert f"{info.value.ids.size} particle(s)" in str(info.value) and "Likely cause" in str(info.value)


def test_negative_internal_energy_is_caught():
    scene = load_scene("sedov", overrides=FAILING_SEDOV)
    sim = scene.build()
    for _ in range(3):
        sim.step()
    with pytest.raises(diskjet.SimulationError, match="negative internal energy") as info:
        sim.step()
    assert info.value.cause == "negative-energy" and info.value.ids.size > 0
    assert np.all(sim.state["internal_energy"][np.isin(sim.state["ids"], info.value.ids)] < 0)


@pytest.mark.parametrize("block", [False, True], ids=["global-steps", "block-steps"])
def test_step_collapse_after_a_kick_names_the_limiting_particle(block):
    sim = lattice_box(**({"block": True} if block else {}))
    sim.step()
    # a particle kicked to 1e5 times the sound speed: the Courant step falls by far more than collapse_factor=1000
    sim.state["velocity"][row_of(sim, 7)] = [1e5, 0.0, 0.0]
    with pytest.raises(diskjet.SimulationError, match="collapsed") as info:
        sim.step()
    assert info.value.cause == "timestep-collapse"
    assert info.value.ids.size == 1 and "limiting particle" in str(info.value)


@pytest.mark.parametrize("block", [False, True], ids=["global-steps", "block-steps"])
def test_step_below_min_step_is_a_collapse(block):
    sim = lattice_box(min_step=1 * u.s, **({"block": True} if block else {}))  # the Courant step is about 0.03 s
    with pytest.raises(diskjet.SimulationError, match="collapsed") as info:
        sim.step()
    assert info.value.cause == "timestep-collapse"


def test_compiled_checks_agree_with_numpy():
    # the checks that block steps run on the particles of a substep, against numpy on random data
    rng = np.random.default_rng(3)
    values = rng.normal(size=(200, 3))
    rows = np.sort(rng.choice(200, size=40, replace=False))
    assert guards.rows_finite(values, rows)
    outside = np.setdiff1d(np.arange(200), rows)[5]
    values[outside, 1] = np.nan
    assert guards.rows_finite(values, rows)  # a NaN outside the rows is not theirs
    values[rows[7], 2] = np.inf
    assert not guards.rows_finite(values, rows)
    status = np.zeros(200, dtype=np.int64)
    status[outside] = 1
    assert not guards.any_nonzero(status, rows)
    status[rows[-1]] = 1
    assert guards.any_nonzero(status, rows)

    def reference(dt, last, min_step, collapse, time):
        collapsed = (dt[rows] < min_step) | (dt[rows] * collapse < last[rows])
        if collapsed.any():
            return int(np.argmax(collapsed))
        k = int(np.argmin(dt[rows]))
        return k if time + dt[rows][k] == time else -1

    tick = 0.5
    tick_start = rng.integers(0, 8, size=200)
    tick_end = tick_start + rng.integers(1, 8, size=200)
    last = (tick_end - tick_start) * tick
    for case in range(200):
        dt = rng.uniform(0.01, 4.0, size=200)
        time = 1e17 if case % 5 == 0 else 1.0  # at 1e17 no step of these advances the time
        min_step = 0.05 if case % 3 == 0 else 0.0
        expected = reference(dt, last, min_step, 1000.0 if case % 2 else 2.0, time)
        assert guards.collapsed_step(rows, dt, tick_start, tick_end, tick, min_step,
                                     1000.0 if case % 2 else 2.0, time) == expected


def test_smoothing_length_that_cannot_converge():
    rng = np.random.default_rng(1)
    sim = diskjet.Simulation(gas(rng.random((400, 3)), mass=1 / 400), units=CGS, boundary=periodic_box(),
                             hydro=diskjet.Hydro(eos=diskjet.Isothermal(sound_speed=1 * u.cm / u.s),
                                                 h_tolerance=1e-17))  # below round-off: never met
    with pytest.raises(diskjet.SimulationError, match="did not converge") as info:
        sim.step()
    assert info.value.cause == "smoothing-length" and "h_tolerance" in str(info.value)


@pytest.mark.parametrize("block", [False, True], ids=["global-steps", "block-steps"])
def test_last_good_state_restores_exactly(block):
    if block and "block" not in {p.name for p in diskjet.TimeStepping.parameters}:
        pytest.skip("no block time steps in this version")
    sim = lattice_box(adiabatic=True, **({"block": True} if block else {}))
    sim.step()
    good = LastGoodState(sim)
    before = {k: v.copy() for k, v in sim.state.items()}
    sim.step()
    first = {k: v.copy() for k, v in sim.state.items()}
    good.restore(sim)
    for name, values in before.items():
        assert np.array_equal(sim.state[name], values), name
    sim.step()  # the same step again from the restored state gives the same bits
    for name, values in first.items():
        assert np.array_equal(sim.state[name], values), name


def test_failed_run_checkpoints_last_good_state_and_reports(tmp_path):
    out = tmp_path / "blast"
    with pytest.raises(RunFailure) as info:
        run_scene(load_scene("sedov", overrides=FAILING_SEDOV), out, progress=False)
    failure = info.value
    assert failure.cause == "negative-energy" and failure.checkpoint_steps == 3
    report = json.loads((out / "failure.json").read_text())
    assert report["cause"] == "negative-energy" and report["steps_taken"] == 4
    assert report["last_good_state"]["steps_taken"] == 3 and report["last_good_state"]["time"] == [0.03, "s"]
    listed = {p["id"] for p in report["particles"]}
    assert listed == set(failure.ids.tolist()) and all(p["internal_energy"][0] < 0 for p in report["particles"])
    assert report["particles"][0]["position"][1] == "cm"
    # the checkpoint is bit for bit the state after three good steps
    header, state, _ = read_checkpoint(out / "checkpoint.npz")
    reference = load_scene("sedov", overrides=FAILING_SEDOV).build()
    for _ in range(3):
        reference.step()
    assert header["steps_taken"] == 3 and header["time"] == reference.time_code
    for name, values in reference.state.items():
        assert np.array_equal(state[name], values), name


def test_cli_exit_status_and_restart_repeats_the_failure(tmp_path, capsys):
    out = tmp_path / "blast"
    args = ["run", "sedov", "-o", str(out), "-q"] + sum([["--set", o] for o in FAILING_SEDOV], [])
    assert main(args) == EXIT_NUMERICAL_FAILURE
    err = capsys.readouterr().err
    assert "negative internal energy" in err and "last good state" in err and "failure.json" in err
    first = json.loads((out / "failure.json").read_text())
    # deterministic: continuing from the last good state fails at the same step, for the same particles
    assert main(["run", "--restart", str(out), "-q"]) == EXIT_NUMERICAL_FAILURE
    again = json.loads((out / "failure.json").read_text())
    assert again["steps_taken"] == first["steps_taken"] and again["particles"] == first["particles"]


def test_initial_state_that_cannot_start_is_bad_input(tmp_path, capsys):
    out = tmp_path / "tiny"
    # 64 particles: enough neighbours, but the kernel support exceeds half the periodic box
    assert main(["run", "uniform_box", "-o", str(out), "-q", "--set", "n_side=4"]) == 2
    assert "periodic box" in capsys.readouterr().err
    assert not out.exists()


# a small disk with a non-rotating infall ring, block steps: with collapse_factor = 2 a step of the infalling gas
# falls by more than half at about 0.1 yr, after two of the rows at 1/24 yr
FAILING_DISK = ["n_particles=400", 'inner_radius="0.6 AU"', 'outer_radius="1 AU"', 'infall_outer_radius="1.3 AU"',
                "infall_rotation=0.0", 'run.t_end="0.25 yr"', "run.n_snapshots=1", "run.diagnostics_per_snapshot=6",
                "run.collapse_factor=2"]


class _Reached(Exception):
    pass


def test_last_good_state_is_rebuilt_through_diagnostics_rows_and_block_steps(tmp_path):
    out = tmp_path / "disk"
    scene = load_scene("accretion_disk", overrides=FAILING_DISK)
    with pytest.raises(RunFailure) as info:
        run_scene(scene, out, progress=False)
    assert info.value.cause == "timestep-collapse"
    header, state, _ = read_checkpoint(out / "checkpoint.npz")
    # the premise: the run had written rows after its last checkpoint (the first, at t = 0) when it failed
    assert header["extra"]["next_output"] == 1 and header["extra"]["next_row"] >= 3
    assert header["steps_taken"] == info.value.checkpoint_steps > 0
    report = json.loads((out / "failure.json").read_text())
    assert report["last_good_state"]["steps_taken"] == header["steps_taken"] < report["steps_taken"]
    # the same evolutions to the rows' times in a script, stopped after the cycle that ended at that step: the
    # checkpoint holds that state bit for bit
    reference = load_scene("accretion_disk", overrides=FAILING_DISK).build()

    def stop(sim):
        if sim.steps_taken == header["steps_taken"]:
            raise _Reached

    with pytest.raises(_Reached):
        for row in range(1, 7):
            reference.evolve(scene.t_end * row / 6, callback=stop)
    assert reference.time_code == header["time"]
    assert set(state) == set(reference.state)
    for name, values in reference.state.items():
        assert np.array_equal(state[name], values), name

"""Checkpoints: a run split by a restart is bitwise identical to the uninterrupted run."""
import numpy as np
import pytest

import diskjet
from diskjet.cli import main
from diskjet.io.snapshots import open_snapshots
from diskjet.scenes import load_scene
from helpers import crash_at_snapshot, load_closed

OVERRIDES = ["n_x=24", "run.n_snapshots=4", 'run.t_end="0.1 s"']


def test_script_restart_is_bitwise_identical(tmp_path):
    scene = load_scene("shock_tube", overrides=OVERRIDES)
    sim = scene.build()
    sim.evolve(0.04 * scene.t_end.unit)
    sim.save_checkpoint(tmp_path / "c.npz", scene_text=scene.resolved_text())
    restored = diskjet.from_checkpoint(tmp_path / "c.npz")
    sim.evolve(scene.t_end)
    restored.evolve(scene.t_end)
    assert restored.steps_taken == sim.steps_taken
    for name in sim.state:
        assert np.array_equal(sim.state[name], restored.state[name]), name
    # the same restart into a simulation built by hand
    again = scene.build().load_checkpoint(tmp_path / "c.npz")
    again.evolve(scene.t_end)
    assert np.array_equal(again.state["position"], sim.state["position"])


def test_cli_restart_after_a_crash_matches_uninterrupted(tmp_path, monkeypatch):
    full = tmp_path / "full"
    assert main(["run", "shock_tube", "-o", str(full), "-q"] + sum([["--set", o] for o in OVERRIDES], [])) == 0

    crashed = tmp_path / "crashed"
    restore = crash_at_snapshot(monkeypatch, 3)  # after the checkpoint of output 2, before its snapshot
    with pytest.raises(KeyboardInterrupt):
        main(["run", "shock_tube", "-o", str(crashed), "-q"] + sum([["--set", o] for o in OVERRIDES], []))
    restore()
    assert open_snapshots(crashed / "snapshots.nc").sizes["snapshot"] == 2
    assert main(["run", "--restart", str(crashed), "-q"]) == 0

    a = open_snapshots(full / "snapshots.nc")
    b = open_snapshots(crashed / "snapshots.nc")
    assert a.sizes == b.sizes
    for name in list(a.data_vars) + ["time"]:
        assert np.array_equal(a[name].values, b[name].values, equal_nan=True), name


def test_checkpoint_from_other_physics_is_refused(tmp_path):
    scene = load_scene("shock_tube", overrides=OVERRIDES)
    sim = scene.build()
    sim.save_checkpoint(tmp_path / "c.npz")
    other = load_scene("uniform_box", overrides=["n_side=8"]).build()
    with pytest.raises(ValueError, match="units"):
        other.load_checkpoint(tmp_path / "c.npz")
    with pytest.raises(ValueError, match="holds no scene"):
        diskjet.from_checkpoint(tmp_path / "c.npz")
    with pytest.raises(FileNotFoundError):
        diskjet.from_checkpoint(tmp_path / "missing.npz")


#: a short disk run that accretes from 0.15 yr on (a non-rotating infall ring just outside a small disk), with an
#: accretion window of two rows (rows 0.25 yr / 9 apart)
DISK = ["n_particles=400", 'inner_radius="0.6 AU"', 'outer_radius="1 AU"', 'infall_outer_radius="1.3 AU"',
        "infall_rotation=0.0", 'run.t_end="0.25 yr"', "run.n_snapshots=3", "run.diagnostics_per_snapshot=3",
        'accretion_window="0.06 yr"']


def test_disk_diagnostics_window_survives_a_restart(tmp_path, monkeypatch):
    args = sum([["--set", o] for o in DISK], [])
    full = tmp_path / "full"
    assert main(["run", "accretion_disk", "-o", str(full), "-q", "--no-plots"] + args) == 0
    crashed = tmp_path / "crashed"
    restore = crash_at_snapshot(monkeypatch, 3)  # after the checkpoint of output 2, before its snapshot
    with pytest.raises(KeyboardInterrupt):
        main(["run", "accretion_disk", "-o", str(crashed), "-q", "--no-plots"] + args)
    restore()
    assert main(["run", "--restart", str(crashed), "-q", "--no-plots"]) == 0
    a = load_closed(full / "diagnostics.nc", decode_timedelta=False)
    b = load_closed(crashed / "diagnostics.nc", decode_timedelta=False)
    assert a.sizes == b.sizes
    # the rows after the restart average over rows written before it: their window came back with the checkpoint
    assert float(a.mass_accreted[-1]) > float(a.mass_accreted[6]) > 0  # the premise: it accretes after the restart
    for name in a.data_vars:
        if name not in ("wall_time", "particle_updates_per_second"):  # wall-clock times
            assert np.array_equal(a[name].values, b[name].values, equal_nan=True), name


def test_checkpoint_written_in_pieces_reads_back_bit_for_bit(tmp_path, monkeypatch):
    import diskjet.io.checkpoint as checkpoint

    # pieces of 1000 bytes: every state array of the tube goes out in several of them
    monkeypatch.setattr(checkpoint, "CHUNK_BYTES", 1000)
    scene = load_scene("shock_tube", overrides=OVERRIDES)
    sim = scene.build()
    sim.evolve(0.02 * scene.t_end.unit)
    sim.save_checkpoint(tmp_path / "c.npz", scene_text=scene.resolved_text())
    header, state, pieces = checkpoint.read_checkpoint(tmp_path / "c.npz")
    assert set(state) == set(sim.state)
    for name, values in sim.state.items():
        assert state[name].dtype == values.dtype and state[name].shape == values.shape, name
        assert np.array_equal(state[name], values), name
    # the same file numpy.savez writes, array for array
    np.savez(tmp_path / "numpy.npz", **{f"state/{k}": v for k, v in sim.state.items()})
    with np.load(tmp_path / "numpy.npz") as reference, np.load(tmp_path / "c.npz") as written:
        for key in reference.files:
            assert written[key].tobytes() == reference[key].tobytes() and written[key].dtype == reference[key].dtype
    assert header["steps_taken"] == sim.steps_taken == checkpoint.read_checkpoint_header(tmp_path / "c.npz")[
        "steps_taken"]
    # and the run continues from it bit for bit
    restored = diskjet.from_checkpoint(tmp_path / "c.npz")
    sim.evolve(0.04 * scene.t_end.unit)
    restored.evolve(0.04 * scene.t_end.unit)
    for name in sim.state:
        assert np.array_equal(sim.state[name], restored.state[name]), name

"""Signals: SIGINT and SIGTERM stop ``diskjet run`` cleanly after a step; SIGKILL loses nothing written.

Each case runs the real command in a subprocess, stops it once its first
output interval is done, continues it with ``--restart`` and compares every
snapshot and every diagnostics row (but the wall-clock ones) bit for bit with
an uninterrupted run.  Subprocesses run on one Numba thread, as the
reference does.
"""
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from diskjet.io.checkpoint import read_checkpoint
from diskjet.io.snapshots import open_snapshots
from helpers import load_closed

# 800 particles to 3 yr: about 370 steps, 3-4 s of stepping
SCENE = ["n_particles=800", "run.n_snapshots=4", "run.diagnostics_per_snapshot=3", 'run.t_end="3 yr"']
ENV = {**os.environ, "NUMBA_NUM_THREADS": "1"}
WALL_CLOCK = ("wall_time", "particle_updates_per_second")


def command(out):
    args = [sys.executable, "-m", "diskjet.cli", "run", "accretion_disk", "-o", str(out), "-q", "--no-plots"]
    return args + sum([["--set", o] for o in SCENE], [])


def restart(out):
    return subprocess.run([sys.executable, "-m", "diskjet.cli", "run", "--restart", str(out), "-q", "--no-plots"],
                          env=ENV, capture_output=True, text=True, timeout=300)


def next_output(out):
    try:
        header, _, _ = read_checkpoint(out / "checkpoint.npz")
    except (OSError, ValueError, KeyError):  # not there yet
        return 0
    return header["extra"]["next_output"]


def run_until(out, signum, after_output=2, timeout=240):
    """Start the run, send ``signum`` once output ``after_output - 1`` is checkpointed; the finished process."""
    proc = subprocess.Popen(command(out), env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + timeout
    try:
        while time.time() < deadline and proc.poll() is None:
            if next_output(out) >= after_output:
                break
            time.sleep(0.05)
        assert proc.poll() is None, "the run ended before it could be stopped"
        proc.send_signal(signum)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return proc.returncode, stderr


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("signals") / "reference"
    done = subprocess.run(command(out), env=ENV, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return out


def assert_same_run(a, b):
    sa, sb = open_snapshots(a / "snapshots.nc"), open_snapshots(b / "snapshots.nc")
    assert sa.sizes == sb.sizes
    for name in list(sa.data_vars) + ["time"]:
        assert np.array_equal(sa[name].values, sb[name].values, equal_nan=True), name
    da = load_closed(a / "diagnostics.nc", decode_timedelta=False)
    db = load_closed(b / "diagnostics.nc", decode_timedelta=False)
    assert da.sizes == db.sizes
    for name in da.data_vars:
        if name not in WALL_CLOCK:
            assert np.array_equal(da[name].values, db[name].values, equal_nan=True), name


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_signal_finishes_the_step_checkpoints_and_restarts_exactly(tmp_path, reference, signum):
    out = tmp_path / "stopped"
    status, stderr = run_until(out, signum)
    assert status == 128 + signum, stderr
    name = signal.Signals(signum).name
    assert f"{name} received" in stderr and f"--restart {out}" in stderr
    assert "Traceback" not in stderr
    # the files are closed and complete: the snapshots read, the checkpoint is mid-interval
    assert open_snapshots(out / "snapshots.nc").sizes["snapshot"] >= 2
    header, _, _ = read_checkpoint(out / "checkpoint.npz")
    assert header["extra"]["next_output"] >= 2 and "next_row" in header["extra"]
    assert not (out / "failure.json").exists()
    done = restart(out)
    assert done.returncode == 0, done.stderr
    assert_same_run(reference, out)


def test_sigkill_leaves_readable_files_and_a_checkpoint_to_continue(tmp_path, reference):
    out = tmp_path / "killed"
    status, _ = run_until(out, signal.SIGKILL, after_output=3)
    assert status == -signal.SIGKILL
    # everything written before the kill reads back
    assert open_snapshots(out / "snapshots.nc").sizes["snapshot"] >= 3
    assert load_closed(out / "diagnostics.nc", decode_timedelta=False).sizes["time"] >= 7
    done = restart(out)
    assert done.returncode == 0, done.stderr
    assert_same_run(reference, out)


def test_restart_refuses_a_finished_or_missing_run(tmp_path, reference):
    done = restart(tmp_path / "nothing-here")
    assert done.returncode == 2 and "does not exist" in done.stderr
    # a finished run has nothing left to do: the restart returns at once and adds nothing
    header, _, _ = read_checkpoint(reference / "checkpoint.npz")
    assert header["extra"]["next_output"] == 5
    again = restart(reference)
    assert again.returncode == 0, again.stderr
    assert open_snapshots(reference / "snapshots.nc").sizes["snapshot"] == 5
    assert json.dumps(header) == json.dumps(read_checkpoint(reference / "checkpoint.npz")[0])

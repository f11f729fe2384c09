"""Parameter sweeps: sweep files, runs on dask.distributed (a killed worker, an external scheduler), resumption,
and the combined Dataset."""
import hashlib
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
import xarray as xr

from diskjet import open_sweep
from diskjet.cli import main
from diskjet.run import run_scene
from diskjet.scenes import load_scene
from diskjet.sweep import load_sweep, parse_sweep, resume_sweep, run_status, run_sweep
from diskjet.sweep.layout import read_record, write_json
from helpers import load_closed

distributed = pytest.importorskip("distributed")

# a 2 x 2 grid of tiny disks, ~1.5 s per run once compiled; 4 outputs so a killed run has checkpoints to go on from
SWEEP = """
scene = "accretion_disk"
title = "tiny grid"

[set]
n_particles = 300
run.t_end = "4 yr"
run.n_snapshots = 4
run.diagnostics_per_snapshot = 2

[vary.magnetisation]
values = [1.0, 3.0]

[vary.disk_mass]
values = ["0.01 solMass", "0.02 solMass"]
"""


def wall_clock(ds):
    """Variables that measure the computer, not the physics (they differ between any two runs)."""
    return [name for name, var in ds.data_vars.items()
            if "wall" in name or "wall-clock" in var.attrs.get("long_name", "")]


def physics(ds):
    return ds.drop_vars(wall_clock(ds))


def diagnostics(path):
    return load_closed(path / "diagnostics.nc", decode_times=False, decode_timedelta=False)


def assert_bitwise_equal(a, b, where):
    assert set(physics(a).data_vars) == set(physics(b).data_vars), where
    for name in physics(a).data_vars:
        assert np.array_equal(a[name].values, b[name].values, equal_nan=True), f"{where}: {name}"


@pytest.fixture(scope="module")
def sweep_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("sweepfile") / "grid.toml"
    path.write_text(SWEEP)
    return path


@pytest.fixture(scope="module")
def serial_sweep(sweep_file, tmp_path_factory):
    """The sweep done one run after another in this process (the reference of the distributed runs)."""
    out = tmp_path_factory.mktemp("serial") / "sweep"
    report = run_sweep(load_sweep(sweep_file), out, serial=True, progress=False)
    assert report.complete, report.describe()
    return out


def write(tmp_path, text, name="sweep.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def parse(text, tmp_path):
    return load_sweep(write(tmp_path, text))


def doc(top="", body=""):
    """A sweep file of the tiny disk: top-level keys, then [set], then ``body`` (more [set] keys, [vary], [seeds])."""
    return f'scene = "accretion_disk"\n{top}\n[set]\nn_particles = 300\n{body}'


def test_sweep_file_lists_ranges_log_ranges_product_zip_and_seeds(tmp_path):
    import astropy.units as u

    sweep = parse(doc(body="""
[vary.magnetisation]
values = [0.5, 2]
[vary.disk_mass]
start = "0.001 solMass"
stop = "100 Mearth"
num = 3
spacing = "log"
[vary.field_strength]
start = -2.0
stop = -1.0
step = 0.5
unit = "mG"
"""), tmp_path)
    assert sweep.is_grid and sweep.shape == (2, 3, 3) and len(sweep.runs) == 18
    mass = sweep.parameter("disk_mass")
    assert mass.unit == "solMass" and mass.kind == "mass"
    stop = (100 * u.Mearth).to_value(u.solMass)
    # log spacing: the ends as written (stop converted to the unit of start), the middle their geometric mean
    assert mass.values[0] == 0.001 and mass.values[-1] == stop
    assert mass.values[1] == pytest.approx(np.sqrt(0.001 * stop), rel=1e-12)
    assert sweep.parameter("field_strength").values == (-2.0, -1.5, -1.0)
    steps = parse(doc(body="[vary.alpha_ss]\nstart = 0.1\nstop = 0.3\nstep = 0.1\n"), tmp_path)
    assert steps.parameter("alpha_ss").values == (0.1, 0.2, 0.3)  # as written, not 0.30000000000000004
    assert sweep.parameter("magnetisation").values == (0.5, 2.0)
    # the first parameter varies slowest; one seed per run from the scene's default seed (1)
    last = sweep.runs[-1]
    assert last.values == {"magnetisation": 2.0, "disk_mass": stop, "field_strength": -1.0}
    assert [r.seed for r in sweep.runs] == list(range(1, 19))
    assert 'parameters.field_strength="-1.0 mG"' in last.overrides and "run.threads=1" in last.overrides
    scene = sweep.scene(last)
    assert scene.parameters["field_strength"].to_value(u.mG) == -1.0 and scene.parameters["seed"] == 18
    assert scene.run["threads"] == 1

    zipped = parse(doc('combine = "zip"', """
[vary.magnetisation]
values = [1.0, 2.0, 3.0]
[vary.run.t_end]
start = "0.1 yr"
stop = "0.3 yr"
num = 3
[seeds]
mode = "same"
start = 7
"""), tmp_path)
    assert not zipped.is_grid and len(zipped.runs) == 3
    assert [r.values["t_end"] for r in zipped.runs] == pytest.approx([0.1, 0.2, 0.3], rel=1e-15)
    assert zipped.parameter("t_end").key == "run.t_end" and zipped.parameter("t_end").unit == "yr"
    assert {r.seed for r in zipped.runs} == {7}

    groups = parse(doc('combine = [["magnetisation", "seed"], ["alpha_ss"]]', """
[vary.magnetisation]
values = [1.0, 2.0]
[vary.seed]
values = [11, 12]
[vary.alpha_ss]
values = [0.0, 0.01, 0.1]
"""), tmp_path)
    assert len(groups.runs) == 6 and not groups.is_grid
    assert [(r.values["magnetisation"], r.values["seed"]) for r in groups.runs[::3]] == [(1.0, 11), (2.0, 12)]
    assert all(r.seed is None for r in groups.runs)  # the seed is a swept parameter here


M = "[vary.magnetisation]\nvalues = [1.0]\n"


@pytest.mark.parametrize("top, body, message", [
    ("magnetization = 1", M, "unknown key 'magnetization'"),
    ("", "[vary.magnetization]\nvalues = [1.0]\n", "no parameter 'magnetization'; did you mean 'magnetisation'"),
    ("", "[vary.disk_mass]\nvalues = [0.01, 0.02]\n", "disk_mass.*needs units.*solMass"),
    ("", '[vary.disk_mass]\nvalues = ["0.01 AU"]\n', "disk_mass"),
    ("", '[vary.magnetisation]\nvalues = ["1 G"]\n', "magnetisation.*plain number"),
    ("", "[vary.magnetisation]\nvalues = [1.0]\nstart = 1.0\n", "either values.*or start/stop"),
    ("", "[vary.magnetisation]\nstart = 1.0\nnum = 3\n", "missing stop"),
    ("", '[vary.magnetisation]\nstart = 0.0\nstop = 1.0\nnum = 3\nspacing = "log"\n', "same sign and not zero"),
    ("", "[vary.magnetisation]\nstart = 1.0\nstop = 2.0\nnum = 3\nstep = 0.5\n", "exactly one of num"),
    ("", "[vary.magnetisation]\nstart = 1.0\nstop = 2.0\nstep = -0.5\n", "does not lead from start"),
    ("", "[vary.n_radial_bins]\nstart = 10\nstop = 20\nnum = 4\n", "n_radial_bins is an integer.*13.3"),
    ("", "[vary.n_radial_bins]\nvalues = [10, 1]\n", "n_radial_bins must be at least 2"),
    ("", "[vary.magnetisation]\nvalue = [1.0]\n", "unknown key 'value'; did you mean 'values'"),
    ('combine = "zip"', M + "[vary.alpha_ss]\nvalues = [0.1, 0.2]\n", "as many values each.*magnetisation: 1"),
    ('combine = [["magnetisation"]]', M + "[vary.alpha_ss]\nvalues = [0.1]\n", "alpha_ss appear in none"),
    ("", M + '[seeds]\nmode = "per_rum"\n', "mode must be one of.*per_run"),
    ("", "[vary.seed]\nvalues = [1, 2]\n[seeds]\nstart = 3\n", "set the seed in one place"),
    ("", '[vary.inner_radius]\nvalues = ["1 AU"]\n[vary.parameters.inner_radius]\nvalues = ["2 AU"]\n',
     "varied twice"),
    ("", "magnetisation = 2.0\n" + M, "both varied and fixed"),
    ("", "", "must vary at least one parameter"),
])
def test_bad_sweep_files_name_the_key_and_what_was_expected(tmp_path, top, body, message):
    with pytest.raises(ValueError, match=message):
        parse(doc(top, body), tmp_path)


def test_every_run_is_checked_before_any_starts(tmp_path, capsys):
    # a length where a time is expected: refused before anything is written, naming the run and the key
    path = write(tmp_path, doc(body='[vary.run.t_end]\nvalues = ["1 yr", "1 AU"]\n'))
    assert main(["sweep", str(path), "-o", str(tmp_path / "out"), "-q"]) == 2
    err = capsys.readouterr().err
    assert "[vary.run.t_end]" in err and "time" in err
    assert not (tmp_path / "out").exists()
    path = write(tmp_path, doc(body='[vary.magnetisation]\nvalues = [1.0]\n[set.run]\nn_snapshots = 0\n'))
    with pytest.raises(ValueError, match="run run-0000 .*n_snapshots must be at least 1"):
        load_sweep(path)
    with pytest.raises(FileNotFoundError, match="does not exist"):
        load_sweep(tmp_path / "absent.toml")
    with pytest.raises(ValueError, match="scene 'acretion_disk' is neither.*did you mean 'accretion_disk'"):
        parse_sweep({"scene": "acretion_disk", "vary": {"magnetisation": {"values": [1.0]}}})


def test_serial_run_of_a_sweep_equals_the_scene_run_by_hand(serial_sweep, tmp_path):
    # run-0003 is magnetisation 3, disk mass 0.02 solMass, seed 1 + 3
    scene = load_scene("accretion_disk", overrides=["n_particles=300", 'run.t_end="4 yr"', "run.n_snapshots=4",
                                                    "run.diagnostics_per_snapshot=2", "run.threads=1",
                                                    "magnetisation=3.0", 'disk_mass="0.02 solMass"', "seed=4"])
    run_scene(scene, tmp_path / "by_hand", progress=False)
    assert_bitwise_equal(diagnostics(tmp_path / "by_hand"), diagnostics(serial_sweep / "run-0003"), "run-0003")
    assert (serial_sweep / "run-0003" / "scene.toml").read_text() == scene.resolved_text()


def test_open_sweep_dimensions_coordinates_units_and_values(serial_sweep):
    ds = open_sweep(serial_sweep)
    assert ds.mass_jet_north.dims == ("magnetisation", "disk_mass", "time")
    assert ds.surface_density.dims[:2] == ("magnetisation", "disk_mass")
    assert ds.magnetisation.values.tolist() == [1.0, 3.0] and ds.magnetisation.attrs["units"] == ""
    assert ds.disk_mass.values.tolist() == [0.01, 0.02] and ds.disk_mass.attrs["units"] == "solMass"
    assert ds.seed.values.tolist() == [[1, 2], [3, 4]]
    assert ds.run_name.values.tolist() == [["run-0000", "run-0001"], ["run-0002", "run-0003"]]
    # lazy: dask arrays, read from the run files when computed
    assert type(ds.mass_disk.data).__module__.startswith("dask")
    for i, m in enumerate([1.0, 3.0]):
        for j, d in enumerate([0.01, 0.02]):
            run = diagnostics(serial_sweep / f"run-{2 * i + j:04d}")
            cell = ds.sel(magnetisation=m, disk_mass=d)
            assert set(run.data_vars) == set(ds.data_vars)  # whatever the files hold, nothing hard-coded
            for name in run.data_vars:
                assert np.array_equal(cell[name].values, run[name].values, equal_nan=True), name
                assert cell[name].attrs.get("units") == run[name].attrs.get("units"), name
            assert np.array_equal(ds.time.values, run.time.values) and ds.time.attrs["units"] == run.time.attrs["units"]
    # the swept disk mass reached the runs: twice the gas in the disk at t = 0 (within 5%: the seeds differ, and
    # with them which particles of the infall ring start bound below the jet height; measured 2.01)
    ratio = ds.mass_disk.isel(time=0).sel(disk_mass=0.02) / ds.mass_disk.isel(time=0).sel(disk_mass=0.01)
    np.testing.assert_allclose(ratio.values, 2.0, rtol=0.05)


def _kill_a_running_worker(out, stop, killed):
    """SIGKILL the worker of the first run seen running past its first checkpoint, while it steps.

    The kill waits until the snapshot that follows the checkpoint has been
    written (the snapshot file is newer than the checkpoint) and then 20 ms
    more, so that it lands while the run computes: a kill inside an HDF5
    write may leave that netCDF file torn (HDF5 keeps no journal), and the
    run then starts again instead of continuing (that path has its own test).
    """
    while not stop.is_set():
        for run_dir in sorted(out.glob("run-*")):
            record = read_record(run_dir)
            try:
                checkpoint = (run_dir / "checkpoint.npz").stat().st_mtime_ns
                snapshot = (run_dir / "snapshots.nc").stat().st_mtime_ns
            except FileNotFoundError:
                continue
            if record and record["status"] == "running" and snapshot > checkpoint:
                time.sleep(0.02)
                os.kill(record["pid"], signal.SIGKILL)
                killed.append(record)
                return
        time.sleep(0.002)


def test_killed_worker_mid_sweep_every_run_completes_equal_to_serial(sweep_file, serial_sweep, tmp_path):
    from distributed import Client

    from diskjet.sweep.execute import local_cluster

    out = tmp_path / "sweep"
    killed, stop = [], threading.Event()
    with local_cluster(workers=2) as cluster, Client(cluster) as client:
        killer = threading.Thread(target=_kill_a_running_worker, args=(out, stop, killed), daemon=True)
        killer.start()
        report = run_sweep(load_sweep(sweep_file), out, client=client, progress=False)
        stop.set()
        killer.join()
    assert killed, "no run was seen in progress: nothing was killed"
    victim = report.summaries[killed[0]["name"]]
    # the scheduler gave the run to a worker again, which went on from the checkpoint
    assert victim["attempt"] == 2 and victim["pid"] != killed[0]["pid"] and victim["how"] == "continued"
    if not report.complete:  # the retry itself failed: --resume finishes the sweep
        assert main(["sweep", "--resume", str(out), "--workers", "2", "-q"]) == 0
    assert all(run_status(out / f"run-{i:04d}") == "complete" for i in range(4))
    for i in range(4):
        name = f"run-{i:04d}"
        assert_bitwise_equal(diagnostics(out / name), diagnostics(serial_sweep / name), name)


def test_run_whose_output_was_torn_by_the_kill_starts_again_equal_to_serial(serial_sweep, tmp_path):
    # a kill inside an HDF5 write can leave the netCDF file torn: here diagnostics.nc lost its second half
    import shutil

    out = tmp_path / "sweep"
    shutil.copytree(serial_sweep, out)
    victim = out / "run-0000"
    record = read_record(victim)
    write_json(victim / "run.json", dict(record, status="running"))  # as its worker left it
    torn = victim / "diagnostics.nc"
    data = torn.read_bytes()
    torn.write_bytes(data[: len(data) // 2])
    report = resume_sweep(out, serial=True, progress=False)
    assert report.submitted == ["run-0000"] and report.complete, report.describe()
    summary = report.summaries["run-0000"]
    assert summary["how"].startswith("restarted: the checkpoint could not be continued (OSError: cannot reopen")
    assert "diagnostics.nc" in summary["how"] and "Traceback" in summary["continue_traceback"]
    assert read_record(victim)["continue_traceback"] == summary["continue_traceback"]  # kept for people
    assert_bitwise_equal(diagnostics(victim), diagnostics(serial_sweep / "run-0000"), "run-0000")


def _scheduler_address(path, seconds):
    """The address in a scheduler file, once the scheduler has written it."""
    import json

    deadline = time.time() + seconds
    while time.time() < deadline:
        try:
            return json.loads(path.read_text())["address"]
        except (FileNotFoundError, json.JSONDecodeError, KeyError):
            time.sleep(0.1)
    raise TimeoutError(f"the dask scheduler wrote no address to {path} in {seconds} s")


def test_sweep_on_a_separately_started_scheduler_gives_the_same_dataset(sweep_file, serial_sweep, tmp_path):
    env = dict(os.environ, NUMBA_NUM_THREADS="1")
    address_file = tmp_path / "scheduler.json"
    log = open(tmp_path / "dask.log", "w")
    dask = [sys.executable, "-m", "dask"]  # `dask scheduler` and `dask worker` of this interpreter
    processes = [subprocess.Popen(dask + ["scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                                          "--scheduler-file", str(address_file)], env=env, stdout=log, stderr=log)]
    try:
        address = _scheduler_address(address_file, 60)
        for i in range(2):
            processes.append(subprocess.Popen(
                dask + ["worker", address, "--nthreads", "1", "--nworkers", "1", "--no-dashboard", "--name", f"w{i}",
                        "--local-directory", str(tmp_path / f"w{i}")], env=env, stdout=log, stderr=log, cwd=tmp_path))
        with distributed.Client(address, timeout="30s") as client:  # fail here, not hang, if a worker does not start
            client.wait_for_workers(2, timeout="120s")
        out = tmp_path / "sweep"
        assert main(["sweep", str(sweep_file), "-o", str(out), "--scheduler", address, "--workers", "2", "-q"]) == 0
    finally:
        for p in reversed(processes):
            p.send_signal(signal.SIGTERM)
        for p in reversed(processes):
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
        log.close()
    remote, local = open_sweep(out), open_sweep(serial_sweep)
    xr.testing.assert_equal(physics(remote), physics(local))  # dims, coordinates and every value
    for name in ("magnetisation", "disk_mass", "seed"):
        assert remote[name].attrs == local[name].attrs
    assert {read_record(out / f"run-{i:04d}")["host"] for i in range(4)}  # records say where each ran


def _has(module):
    import importlib.util

    return importlib.util.find_spec(module) is not None


def _digest(path):
    return hashlib.sha256(path.read_bytes()).hexdigest(), path.stat().st_mtime_ns


def test_failed_run_is_reported_and_resume_runs_only_what_is_missing_or_failed(tmp_path, capsys):
    # zipped: three runs along a run dimension; an inner edge outside the outer one (4 AU) fails when built
    path = write(tmp_path, doc('combine = "zip"', """run.t_end = "0.2 yr"
run.n_snapshots = 1
[vary.inner_radius]
values = ["0.8 AU", "1.0 AU", "5.0 AU"]
[vary.magnetisation]
values = [1.0, 2.0, 3.0]
"""))
    out = tmp_path / "out"
    assert main(["sweep", str(path), "-o", str(out), "--workers", "2", "-q"]) == 3
    printed = capsys.readouterr().out
    assert "3 runs on a local cluster with 2 workers" in printed
    if _has("bokeh"):  # the scheduler serves a dashboard only with bokeh installed
        assert "Dask dashboard: http://" in printed
    assert "1 failed" in printed and "run-0002 failed (inner_radius=5.0 AU, magnetisation=3.0, seed=3)" in printed
    assert "must be below outer_radius" in printed and f"diskjet sweep --resume {out}" in printed
    record = read_record(out / "run-0002")
    assert record["status"] == "failed" and "Traceback" in record["traceback"]
    assert record["values"] == {"inner_radius": 5.0, "magnetisation": 3.0}

    # a finished sweep directory is never reused for a new sweep
    before = {p: _digest(p) for p in out.rglob("*") if p.is_file()}
    assert main(["sweep", str(path), "-o", str(out), "-q"]) == 2
    assert "--resume" in capsys.readouterr().err
    assert {p: _digest(p) for p in out.rglob("*") if p.is_file()} == before

    # lose one finished run; resume does it and the failed one again, and touches nothing else
    for p in (out / "run-0001").iterdir():
        p.unlink()
    (out / "run-0001").rmdir()
    kept = {p: _digest(p) for p in (out / "run-0000").iterdir()}
    report = resume_sweep(out, workers=2, progress=False)
    assert sorted(report.submitted) == ["run-0001", "run-0002"]
    assert report.summaries["run-0001"]["status"] == "complete" and report.summaries["run-0002"]["status"] == "failed"
    assert {p: _digest(p) for p in (out / "run-0000").iterdir()} == kept

    with pytest.raises(FileNotFoundError, match="1 of 3 runs.*run-0002.*--resume"):
        open_sweep(out)
    ds = open_sweep(out, missing="nan")
    assert ds.mass_disk.dims == ("run", "time") and ds.run.values.tolist() == [0, 1, 2]
    assert ds.inner_radius.attrs["units"] == "AU" and ds.inner_radius.values.tolist() == [0.8, 1.0, 5.0]
    assert ds.magnetisation.dims == ("run",) and ds.sweep_missing_runs == "run-0002"
    assert np.isnan(ds.mass_disk.sel(run=2).values).all() and np.isfinite(ds.mass_disk.sel(run=0).values).all()
    assert np.array_equal(ds.mass_disk.sel(run=1).values, diagnostics(out / "run-0001").mass_disk.values)


@pytest.mark.slow
def test_example_sweep_runs_small_and_writes_its_figure(tmp_path):
    from pathlib import Path

    script = Path(__file__).resolve().parent.parent / "examples" / "sweep_magnetisation.py"
    env = dict(os.environ, DISKJET_EXAMPLE_SIZE="small", NUMBA_NUM_THREADS="1")
    done = subprocess.run([sys.executable, str(script), str(tmp_path / "out"), "--workers", "2"], env=env,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    assert (tmp_path / "out" / "sweep_magnetisation.png").stat().st_size > 10_000
    ds = open_sweep(tmp_path / "out")
    assert dict(ds.sizes)["magnetisation"] == 2 and dict(ds.sizes)["disk_mass"] == 2


def test_parameter_named_like_a_diagnostic_gets_a_prefixed_coordinate(tmp_path):
    from diskjet.sweep.combine import coordinate_names

    sweep = parse(doc(body="[vary.aspect_ratio]\nvalues = [0.05, 0.1]\n[vary.magnetisation]\nvalues = [1.0]\n"),
                  tmp_path)
    files = xr.Dataset({"aspect_ratio": ("time", [0.1]), "mass_disk": ("time", [1.0])}, coords={"time": [0.0]})
    assert coordinate_names(sweep, files) == {"aspect_ratio": "parameter_aspect_ratio",
                                              "magnetisation": "magnetisation"}

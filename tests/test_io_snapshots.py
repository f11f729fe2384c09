"""Tests of diskjet.io.snapshots (netCDF4 particle snapshot files)."""

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import astropy.units as u
import netCDF4
import numpy as np
import pytest

from diskjet.io import snapshots
from diskjet.io.snapshots import (
    SCALAR,
    VECTOR,
    SnapshotWriter,
    open_snapshots,
    quantity,
    read_snapshot,
)

REPO_ROOT = Path(__file__).resolve().parents[1]

N = 5
VARIABLES = {
    "position": dict(kind=VECTOR, units="AU", long_name="particle position"),
    "velocity": dict(kind=VECTOR, units="km / s", long_name="particle velocity"),
    "id": dict(kind=SCALAR, units="1", long_name="particle id", dtype="i8"),
    "density": dict(kind=SCALAR, units="g / cm3", long_name="mass density"),
}
ATTRS = {"title": "test disk", "source": "diskjet", "scene": "unit-test", "seed": 7, "alpha": 0.1}


def snapshot_data(k, ids=None):
    """Deterministic data of snapshot k for the given particle ids."""
    ids = np.arange(N) if ids is None else np.asarray(ids)
    pos = np.stack([ids + 0.1 * k, 2.0 * ids - k, -1.0 * ids + 0.5], axis=1).astype(float)
    vel = np.stack([np.sin(ids + k), np.cos(ids + k), 0.01 * ids * (k + 1)], axis=1)
    return {
        "position": pos,
        "velocity": vel,
        "id": ids.astype(np.int64),
        "density": 1e-9 * (1.0 + ids + 10.0 * k),
    }


def write_file(path, n_snapshots=3, times=(0.0, 0.5, 1.25), **kw):
    with SnapshotWriter(path, N, VARIABLES, "yr", ATTRS, **kw) as w:
        for k in range(n_snapshots):
            w.write(times[k], np.arange(N), snapshot_data(k))
        assert w.n_written == n_snapshots
    return path


def child_env():
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO_ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    # exercise the default HDF5 file locking
    env.pop("HDF5_USE_FILE_LOCKING", None)
    return env


CHILD_PRELUDE = f"""
import os, signal, sys
import numpy as np
sys.path.insert(0, {str(REPO_ROOT)!r})
sys.path.insert(0, {str(Path(__file__).resolve().parent)!r})
from diskjet.io.snapshots import SnapshotWriter
from test_io_snapshots import N, VARIABLES, ATTRS, snapshot_data
"""


# ----------------------------------------------------------------------------


def test_roundtrip_layout_values_and_units(tmp_path):
    path = write_file(tmp_path / "snapshots.nc")
    ds = open_snapshots(path)

    assert dict(ds.sizes) == {"snapshot": 3, "particle": N, "axis": 3}
    assert ds["position"].dims == ("snapshot", "particle", "axis")
    assert ds["velocity"].dims == ("snapshot", "particle", "axis")
    assert ds["id"].dims == ("snapshot", "particle")
    assert ds["density"].dims == ("snapshot", "particle")
    assert ds["time"].dims == ("snapshot",)
    assert "time" in ds.coords

    assert ds["time"].dtype == np.float64
    np.testing.assert_array_equal(ds["time"].values, [0.0, 0.5, 1.25])
    assert ds["time"].attrs["units"] == "yr"
    assert ds["time"].attrs["long_name"] == "simulation time"
    assert ds["time"].attrs["standard_name"] == "time"

    assert ds["particle"].dtype == np.int64
    np.testing.assert_array_equal(ds["particle"].values, np.arange(N))
    assert [str(a) for a in ds["axis"].values] == ["x", "y", "z"]

    for k in range(3):
        expected = snapshot_data(k)
        for name, values in expected.items():
            np.testing.assert_array_equal(ds[name].isel(snapshot=k).values, values)
    assert ds["id"].dtype == np.int64
    assert ds["density"].dtype == np.float64

    for name in list(VARIABLES) + ["time"]:
        unit = u.Unit(ds[name].attrs["units"])
        assert isinstance(unit, u.UnitBase)
    for name, spec in VARIABLES.items():
        assert u.Unit(ds[name].attrs["units"]) == u.Unit(spec["units"])
        assert ds[name].attrs["long_name"] == spec["long_name"]
    assert np.isnan(ds["density"].attrs["_FillValue"])
    assert np.isnan(ds["position"].attrs["_FillValue"])
    assert ds["id"].attrs["_FillValue"] == -1

    assert ds.attrs["Conventions"] == "CF-1.10"
    for key, value in ATTRS.items():
        assert ds.attrs[key] == value

    vel = quantity(ds["velocity"])
    assert isinstance(vel, u.Quantity)
    assert vel.unit == u.km / u.s
    np.testing.assert_allclose(vel[1].to_value(u.m / u.s), 1e3 * snapshot_data(1)["velocity"])
    t = quantity(ds["time"])
    assert t.unit == u.yr and t.shape == (3,)


def test_file_compression_and_chunking(tmp_path):
    path = write_file(tmp_path / "snapshots.nc")
    with netCDF4.Dataset(path) as nc:
        assert nc.dimensions["snapshot"].isunlimited()
        for name, spec in VARIABLES.items():
            var = nc.variables[name]
            filters = var.filters()
            if not spec.get("compress", spec["kind"] == SCALAR):  # stored as they are (vectors by default)
                assert not filters["zlib"]
            else:
                assert filters["zlib"] and filters["complevel"] == 1 and filters["shuffle"]
            expected = [1, N, 3] if spec["kind"] == VECTOR else [1, N]
            assert var.chunking() == expected


def test_a_variable_says_whether_it_is_compressed(tmp_path):
    # a scalar may be stored as it is and a vector compressed; the values read back are the same either way
    variables = {name: dict(spec, compress=spec["kind"] == VECTOR) for name, spec in VARIABLES.items()}
    path = tmp_path / "snapshots.nc"
    with SnapshotWriter(path, N, variables, "yr", ATTRS) as w:
        w.write(0.0, np.arange(N), snapshot_data(0))
    with netCDF4.Dataset(path) as nc:
        for name, spec in variables.items():
            assert nc.variables[name].filters()["zlib"] == spec["compress"], name
    assert np.array_equal(read_snapshot(path, 0)["density"].value, snapshot_data(0)["density"])
    with pytest.raises(TypeError, match="variable 'density': compress must be True or False, got 'yes'"):
        SnapshotWriter(tmp_path / "bad.nc", N, {"density": dict(VARIABLES["density"], compress="yes")}, "yr", ATTRS)
    assert not (tmp_path / "bad.nc").exists()


def test_missing_particle_leaves_fill_values(tmp_path):
    path = tmp_path / "snapshots.nc"
    present = np.array([4, 0, 3, 1])  # particle 2 accreted; rows out of id order
    with SnapshotWriter(path, N, VARIABLES, "s", ATTRS) as w:
        w.write(0.0, np.arange(N), snapshot_data(0))
        w.write(1.0, present, snapshot_data(1, present))

    ds = open_snapshots(path)
    last = ds.isel(snapshot=1)
    assert np.all(np.isnan(last["position"].sel(particle=2).values))
    assert np.all(np.isnan(last["velocity"].sel(particle=2).values))
    assert np.isnan(last["density"].sel(particle=2).item())
    assert last["id"].sel(particle=2).item() == -1
    # present particles land in their own columns
    expected = snapshot_data(1, present)
    for row, pid in enumerate(present):
        np.testing.assert_array_equal(last["position"].sel(particle=pid).values, expected["position"][row])
        assert last["id"].sel(particle=pid).item() == pid
    # the first snapshot still has particle 2
    assert ds["id"].isel(snapshot=0, particle=2).item() == 2

    snap = read_snapshot(path)  # last snapshot
    np.testing.assert_array_equal(snap["id"].value, [0, 1, 3, 4])
    assert snap["position"].shape == (4, 3)
    assert snap["position"].unit == u.AU
    assert not np.any(np.isnan(snap["density"].value))
    assert snap["time"] == 1.0 * u.s
    first = read_snapshot(path, 0)
    assert first["density"].shape == (N,)
    assert set(first) == set(VARIABLES) | {"time"}
    with pytest.raises(IndexError):
        read_snapshot(path, 2)


def test_read_snapshot_equals_the_dataset(tmp_path):
    """read_snapshot gives what the xarray Dataset holds: the present particles' rows, the
    values widened from float32 exactly, integers kept, the units; and a subset of variables reads only those."""
    path = tmp_path / "snapshots.nc"
    variables = dict(VARIABLES, mass=dict(kind=SCALAR, units="solMass", long_name="mass", dtype="f4"))
    present = np.array([4, 0, 3, 1])
    with SnapshotWriter(path, N, variables, "yr", ATTRS) as w:
        w.write(0.0, np.arange(N), dict(snapshot_data(0), mass=np.linspace(0.1, 0.5, N)))
        w.write(1.0, present, dict(snapshot_data(1, present), mass=np.linspace(0.2, 0.8, 4)))
    ds = open_snapshots(path)
    for index in (0, 1, -1):
        snap = read_snapshot(path, index)
        one = ds.isel(snapshot=index)
        rows = one["id"].values >= 0
        assert list(snap) == [name for name in variables] + ["time"]
        for name in variables:
            expected = quantity(one[name].isel(particle=rows))
            assert snap[name].unit == expected.unit and snap[name].dtype == expected.dtype
            np.testing.assert_array_equal(snap[name].value, expected.value)
        assert snap["time"] == quantity(one["time"])
    some = read_snapshot(path, 1, variables=("mass", "nothing"))
    assert set(some) == {"mass", "id", "time"}
    assert some["mass"].dtype == np.float64 and some["mass"].shape == (4,)


def test_written_in_chunks_reads_back_the_values(tmp_path, monkeypatch):
    # 40 ids in chunks of 7, 33 present in a shuffled order: every chunk is gathered from scattered rows
    monkeypatch.setattr(snapshots, "CHUNK_PARTICLES", 7)
    n = 40
    rng = np.random.default_rng(3)
    ids = rng.permutation(n)[:33]
    position = rng.normal(size=(33, 3)) * 50.0
    density_si = rng.lognormal(size=33) * 1e-9  # kg m^-3; the file's unit is g cm^-3 (factor 1e-3)
    variables = {"position": dict(kind=VECTOR, units="AU", long_name="position"),
                 "density": dict(kind=SCALAR, units="g / cm3", long_name="density", dtype="f4"),
                 "id": dict(kind=SCALAR, units="1", long_name="id", dtype="i8")}
    path = tmp_path / "snapshots.nc"
    with SnapshotWriter(path, n, variables, "yr", ATTRS) as w:
        w.write(0.5, ids, {"position": position, "density": density_si, "id": ids}, scale={"density": 1e-3})
    with netCDF4.Dataset(path) as nc:
        assert nc.variables["position"].chunking() == [1, 7, 3] and nc.variables["density"].chunking() == [1, 7]
    ds = open_snapshots(path).isel(snapshot=0)
    assert ds["position"].dtype == np.float64 and ds["density"].dtype == np.float32
    # float64 is written to the bit; float32 is the float32 of the scaled value (the cast is the only rounding)
    np.testing.assert_array_equal(ds["position"].values[ids], position)
    np.testing.assert_array_equal(ds["density"].values[ids], (density_si * 1e-3).astype(np.float32))
    np.testing.assert_array_equal(ds["id"].values[ids], ids)
    absent = np.setdiff1d(np.arange(n), ids)
    assert np.all(np.isnan(ds["density"].values[absent])) and np.all(ds["id"].values[absent] == -1)
    assert np.all(np.isnan(ds["position"].values[absent]))
    # read back as float64 Quantities, in id order, only the particles present
    snap = read_snapshot(path)
    order = np.argsort(ids)
    assert snap["density"].dtype == np.float64 and snap["density"].unit == u.g / u.cm ** 3
    np.testing.assert_array_equal(snap["density"].value, (density_si[order] * 1e-3).astype(np.float32))
    np.testing.assert_array_equal(snap["position"].value, position[order])


def test_float32_overflow_is_refused_and_the_snapshot_not_counted(tmp_path):
    variables = dict(VARIABLES, density=dict(kind=SCALAR, units="g / cm3", long_name="density", dtype="f4"))
    path = tmp_path / "snapshots.nc"
    with SnapshotWriter(path, N, variables, "yr", ATTRS) as w:
        data = snapshot_data(0)
        data["density"] = np.full(N, 1e39)  # finite in float64, beyond float32
        with pytest.raises(ValueError, match="'density'.*float32"):
            w.write(0.0, np.arange(N), data)
        assert w.n_written == 0
        w.write(1.0, np.arange(N), snapshot_data(0))
    ds = open_snapshots(path)
    assert ds["time"].values.tolist() == [1.0]
    np.testing.assert_array_equal(ds["density"].values[0], snapshot_data(0)["density"].astype(np.float32))


def test_refuses_to_overwrite_and_leaves_file_untouched(tmp_path):
    path = write_file(tmp_path / "snapshots.nc")
    before = path.read_bytes()
    mtime = os.stat(path).st_mtime_ns

    with pytest.raises(FileExistsError) as info:
        SnapshotWriter(path, N, VARIABLES, "yr", ATTRS)
    message = str(info.value)
    assert str(path) in message
    assert "overwrite=True" in message

    assert path.read_bytes() == before
    assert os.stat(path).st_mtime_ns == mtime

    # overwrite=True replaces it
    with SnapshotWriter(path, N, VARIABLES, "yr", ATTRS, overwrite=True) as w:
        w.write(9.0, np.arange(N), snapshot_data(0))
    ds = open_snapshots(path)
    assert ds.sizes["snapshot"] == 1
    assert ds["time"].values.tolist() == [9.0]


def test_creates_missing_directories(tmp_path):
    path = tmp_path / "out" / "run1" / "snapshots.nc"
    write_file(path, n_snapshots=1)
    assert open_snapshots(path).sizes["snapshot"] == 1


def test_missing_unknown_and_misshaped_variables(tmp_path):
    path = tmp_path / "snapshots.nc"
    with SnapshotWriter(path, N, VARIABLES, "yr", ATTRS) as w:
        data = snapshot_data(0)
        del data["density"]
        with pytest.raises(KeyError, match="density"):
            w.write(0.0, np.arange(N), data)

        data = snapshot_data(0)
        data["temperature"] = np.ones(N)
        with pytest.raises(KeyError, match="temperature"):
            w.write(0.0, np.arange(N), data)

        data = snapshot_data(0)
        data["velocity"] = np.ones((N, 2))
        with pytest.raises(ValueError, match="velocity"):
            w.write(0.0, np.arange(N), data)

        data = snapshot_data(0)
        data["density"] = np.ones(N - 1)
        with pytest.raises(ValueError, match="density"):
            w.write(0.0, np.arange(N), data)

        data = snapshot_data(0)
        data["id"] = np.arange(N) + 0.5
        with pytest.raises(ValueError, match="id"):
            w.write(0.0, np.arange(N), data)

        with pytest.raises(ValueError, match="ids"):
            w.write(0.0, np.array([0, 1, 2, 3, N]), snapshot_data(0))
        with pytest.raises(ValueError, match="unique"):
            w.write(0.0, np.array([0, 1, 1, 3, 4]), snapshot_data(0))

        # nothing was written by the failed calls
        assert w.n_written == 0
        w.write(0.0, np.arange(N), snapshot_data(0))
        assert w.n_written == 1
    assert open_snapshots(path).sizes["snapshot"] == 1


def test_quantity_inputs_are_converted(tmp_path):
    path = tmp_path / "snapshots.nc"
    data = snapshot_data(0)
    data["velocity"] = data["velocity"] * 1e3 * u.m / u.s
    with SnapshotWriter(path, N, VARIABLES, "yr", ATTRS) as w:
        w.write(2.0 * u.yr, np.arange(N), data)
        bad = snapshot_data(0)
        bad["velocity"] = bad["velocity"] * u.kg
        with pytest.raises(ValueError, match="velocity"):
            w.write(3.0, np.arange(N), bad)
    ds = open_snapshots(path)
    np.testing.assert_allclose(ds["velocity"].isel(snapshot=0).values, snapshot_data(0)["velocity"])
    assert ds["time"].values.tolist() == [2.0]


def test_invalid_specifications_create_no_file(tmp_path):
    path = tmp_path / "snapshots.nc"
    bad_units = dict(VARIABLES, density=dict(kind=SCALAR, units="not_a_unit", long_name="rho"))
    with pytest.raises(ValueError, match="density"):
        SnapshotWriter(path, N, bad_units, "yr", ATTRS)
    bad_kind = dict(VARIABLES, density=dict(kind="tensor", units="g / cm3", long_name="rho"))
    with pytest.raises(ValueError, match="density"):
        SnapshotWriter(path, N, bad_kind, "yr", ATTRS)
    with pytest.raises(ValueError, match="time"):
        SnapshotWriter(path, N, VARIABLES, "days since 2000-01-01", ATTRS)
    with pytest.raises(ValueError, match="time"):
        SnapshotWriter(path, N, dict(VARIABLES, time=VARIABLES["density"]), "yr", ATTRS)
    assert not path.exists()


def test_quantity_requires_units(tmp_path):
    import xarray as xr

    da = xr.DataArray(np.ones(3), dims="particle", name="mass")
    with pytest.raises(ValueError, match="mass"):
        quantity(da)
    da.attrs["units"] = "Msun"
    q = quantity(da)
    assert q.unit == u.Msun and q.shape == (3,)


def test_write_after_close_raises(tmp_path):
    w = SnapshotWriter(tmp_path / "snapshots.nc", N, VARIABLES, "yr", ATTRS)
    w.write(0.0, np.arange(N), snapshot_data(0))
    w.close()
    w.close()  # idempotent
    assert w.closed
    with pytest.raises(ValueError, match="closed"):
        w.write(1.0, np.arange(N), snapshot_data(1))


def test_crash_safety_sigkill(tmp_path):
    path = tmp_path / "snapshots.nc"
    code = CHILD_PRELUDE + textwrap.dedent(
        f"""
        w = SnapshotWriter({str(path)!r}, N, VARIABLES, "yr", ATTRS)
        for k, t in enumerate([0.0, 0.5, 1.25]):
            w.write(t, np.arange(N), snapshot_data(k))
        os.kill(os.getpid(), signal.SIGKILL)
        """
    )
    proc = subprocess.run([sys.executable, "-c", code], env=child_env(), capture_output=True, text=True, timeout=120)
    assert proc.returncode == -signal.SIGKILL, proc.stderr

    ds = open_snapshots(path)
    assert ds.sizes["snapshot"] == 3
    np.testing.assert_array_equal(ds["time"].values, [0.0, 0.5, 1.25])
    for k in range(3):
        for name, values in snapshot_data(k).items():
            np.testing.assert_array_equal(ds[name].isel(snapshot=k).values, values)

    # a restart can continue the killed run's file
    with SnapshotWriter.append_to(path) as w:
        assert w.n_written == 3
        w.write(2.0, np.arange(N), snapshot_data(3))
    assert open_snapshots(path)["time"].values.tolist() == [0.0, 0.5, 1.25, 2.0]


def test_reading_while_another_process_writes(tmp_path):
    path = tmp_path / "snapshots.nc"
    code = CHILD_PRELUDE + textwrap.dedent(
        f"""
        w = SnapshotWriter({str(path)!r}, N, VARIABLES, "yr", ATTRS)
        w.write(0.0, np.arange(N), snapshot_data(0))
        w.write(0.5, np.arange(N), snapshot_data(1))
        print("ready", flush=True)
        sys.stdin.readline()
        w.write(1.25, np.arange(N), snapshot_data(2))
        print("done", flush=True)
        sys.stdin.readline()
        w.close()
        """
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", code], env=child_env(),
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    try:
        assert proc.stdout.readline().strip() == "ready", proc.stderr.read() if proc.poll() is not None else ""
        ds = open_snapshots(path)  # writer holds the file open
        assert ds.sizes["snapshot"] == 2
        np.testing.assert_array_equal(ds["density"].isel(snapshot=1).values, snapshot_data(1)["density"])
        assert read_snapshot(path)["time"] == 0.5 * u.yr

        proc.stdin.write("go\n")
        proc.stdin.flush()
        assert proc.stdout.readline().strip() == "done"
        ds = open_snapshots(path)  # the writer was not blocked by the reads
        assert ds["time"].values.tolist() == [0.0, 0.5, 1.25]
        proc.stdin.write("close\n")
        proc.stdin.flush()
        assert proc.wait(timeout=60) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.communicate()  # reap the child and close its pipes


def test_append_to_continues_snapshot_index(tmp_path):
    path = write_file(tmp_path / "snapshots.nc", n_snapshots=2)
    with SnapshotWriter.append_to(path) as w:
        assert w.n_written == 2
        assert w.n_particles == N
        assert w.time_units == "yr"
        assert set(w.variables) == set(VARIABLES)
        for name, spec in VARIABLES.items():
            got = w.variables[name]
            assert got["kind"] == spec["kind"]
            assert got["units"] == spec["units"]
            assert got["long_name"] == spec["long_name"]
            assert got["dtype"] == spec.get("dtype", "f8")
        assert w.write(1.25, np.arange(N), snapshot_data(2)) == 2
        assert w.n_written == 3

    ds = open_snapshots(path)
    assert ds.sizes["snapshot"] == 3
    np.testing.assert_array_equal(ds["time"].values, [0.0, 0.5, 1.25])
    for k in range(3):
        np.testing.assert_array_equal(ds["velocity"].isel(snapshot=k).values, snapshot_data(k)["velocity"])
    assert ds.attrs["Conventions"] == "CF-1.10"
    assert ds.attrs["title"] == ATTRS["title"]

    with pytest.raises(FileNotFoundError):
        SnapshotWriter.append_to(tmp_path / "nope.nc")

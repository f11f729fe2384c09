"""The diskjet command: run a built-in scene to netCDF, list scenes, refuse to overwrite."""
import subprocess
import sys

import astropy.units as u
import numpy as np
import pytest

import diskjet
from diskjet.cli import main
from diskjet.io.snapshots import open_snapshots, quantity


def test_run_writes_snapshots_with_units(tmp_path, capsys):
    out = tmp_path / "sod"
    status = main(["run", "shock_tube", "-o", str(out), "-q", "--set", "n_x=24", "--set", "run.n_snapshots=2"])
    assert status == 0
    ds = open_snapshots(out / "snapshots.nc")
    assert ds.sizes["snapshot"] == 3 and ds.time.dtype == np.float64
    for name in ("position", "velocity"):
        assert ds[name].dims == ("snapshot", "particle", "axis")
    for name in ("id", "mass", "density", "smoothing_length", "internal_energy", "pressure"):
        assert ds[name].dims == ("snapshot", "particle")
    for name in list(ds.data_vars) + ["time"]:
        u.Unit(ds[name].attrs["units"])  # every unit parses
    assert ds.density.attrs["units"] in ("g / cm3", "g cm-3")
    assert quantity(ds.pressure).unit.is_equivalent(u.Ba) and ds.time.attrs["units"] == "s"
    np.testing.assert_allclose(ds.time.values, [0.0, 0.1, 0.2])
    assert list(ds.axis.values) == ["x", "y", "z"]
    for attr in ("title", "Conventions", "source", "history", "scene", "unit_system"):
        assert attr in ds.attrs
    assert ds.attrs["source"] == f"diskjet {diskjet.__version__}"
    assert "n_x=24" in ds.attrs["scene"]
    # the exact solution's left state survives at the tube's far left
    rho = quantity(ds.density.isel(snapshot=-1)).to_value(u.g / u.cm ** 3)
    x = quantity(ds.position.isel(snapshot=-1, axis=0)).to_value(u.cm)
    assert np.median(rho[(x > -0.6) & (x < -0.4)]) == pytest.approx(1.0, rel=0.02)


def test_existing_output_is_not_overwritten(tmp_path, capsys):
    out = tmp_path / "run"
    out.mkdir()
    target = out / "snapshots.nc"
    target.write_bytes(b"precious")
    status = main(["run", "shock_tube", "-o", str(out), "-q", "--set", "n_x=16"])
    assert status == 2
    assert "exists" in capsys.readouterr().err
    assert target.read_bytes() == b"precious"


def test_bad_override_is_a_clear_error(capsys):
    assert main(["run", "shock_tube", "--set", "n_xx=4"]) == 2
    assert "did you mean 'n_x'" in capsys.readouterr().err


def test_scenes_lists_parameters_with_defaults(capsys):
    assert main(["scenes"]) == 0
    text = capsys.readouterr().out
    for word in ("shock_tube", "sedov", "uniform_box", "left_density", "1 g/cm3", "t_end"):
        assert word in text


def test_version_from_the_installed_command():
    out = subprocess.run([sys.executable, "-m", "diskjet.cli", "--version"], capture_output=True, text=True)
    assert out.returncode == 0 and diskjet.__version__ in out.stdout

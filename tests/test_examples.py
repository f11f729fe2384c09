"""The scripts in examples/ run as a user runs them: a fresh Python process, at the reduced size CI uses.

``DISKJET_EXAMPLE_SIZE=small`` shrinks every example (a few hundred to 1,500
particles, half a year); ``analyse_diagnostics.py`` reads the run that
``disk_and_jet.py`` wrote.  Measured on the project's 2-core machine with one
Numba thread: disk_and_jet 12 s, analyse_diagnostics 6 s, magnetisation_study
16 s, sweep_magnetisation 30 s (a local Dask cluster, whose start alone takes
3-25 s on a loaded machine: marked slow).
"""
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
TESTED = {"disk_and_jet.py", "analyse_diagnostics.py", "magnetisation_study.py", "sweep_magnetisation.py"}


def run_example(name, *args, cwd):
    env = dict(os.environ, DISKJET_EXAMPLE_SIZE="small", NUMBA_NUM_THREADS="1", MPLBACKEND="Agg")
    result = subprocess.run([sys.executable, str(EXAMPLES / name), *map(str, args)], cwd=cwd, env=env,
                            capture_output=True, text=True, timeout=900)
    assert result.returncode == 0, f"{name} exited with {result.returncode}:\n{result.stdout}\n{result.stderr}"
    return result.stdout


@pytest.fixture(scope="module")
def disk_run(tmp_path_factory):
    """The output directory of ``disk_and_jet.py`` and what it printed."""
    tmp = tmp_path_factory.mktemp("examples")
    stdout = run_example("disk_and_jet.py", tmp / "disk", cwd=tmp)
    return tmp / "disk", stdout


def test_disk_and_jet(disk_run):
    outdir, stdout = disk_run
    for name in ("scene.toml", "snapshots.nc", "diagnostics.nc", "example_disk_and_jet.png"):
        assert (outdir / name).is_file(), name
    # the small run is too short for a jet worth measuring: only that the line is printed with its unit
    assert re.search(r"jet mass at the end: [-+0-9.e]+ earthMass", stdout), stdout


def test_analyse_diagnostics_reads_the_run(disk_run):
    outdir, _ = disk_run
    stdout = run_example("analyse_diagnostics.py", outdir, cwd=outdir.parent)
    error = float(re.search(r"largest relative bookkeeping error: (\S+)", stdout).group(1))
    assert error < 1e-12, stdout  # the regions add up to the gas mass to round-off at every row
    assert "particle updates/s" in stdout


def test_magnetisation_study(tmp_path):
    stdout = run_example("magnetisation_study.py", tmp_path / "study", cwd=tmp_path)
    assert (tmp_path / "study" / "jet_flux_vs_magnetisation.png").is_file()
    assert len(re.findall(r"^magnetisation .*mean outflow", stdout, re.M)) == 3, stdout


@pytest.mark.slow
def test_sweep_magnetisation(tmp_path):
    stdout = run_example("sweep_magnetisation.py", tmp_path / "sweep", cwd=tmp_path)
    assert (tmp_path / "sweep" / "sweep_magnetisation.png").is_file()
    assert "4 runs: 4 complete, 0 failed" in stdout, stdout


def test_every_example_is_tested():
    assert {p.name for p in EXAMPLES.glob("*.py")} <= TESTED

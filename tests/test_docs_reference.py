"""The generated reference pages cover the code, and agree with the files real runs write.

The pages come from :mod:`diskjet._reference` (plain Python; the Sphinx build
only includes its output), so these tests need no Sphinx.  The last test
builds the whole documentation with warnings as errors when Sphinx is
installed (``pip install -e ".[docs]"``) and is skipped otherwise.
"""
import importlib
import inspect
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import xarray as xr

from diskjet import _reference as reference
from diskjet.cli import main
from diskjet.diagnostics import PROFILES, VARIABLES
from diskjet.run import SNAPSHOT_VARIABLES
from diskjet.scenes import RUN_PARAMETERS, SCENES
from diskjet.scenes.registry import TOP_LEVEL_KEYS, UNIT_KEYS

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"


def cells(line):
    """The cells of a Markdown table row, unescaped."""
    parts = re.split(r"(?<!\\)\|", line.strip())[1:-1]
    return [p.strip().replace("\\|", "|").replace("\\*", "*") for p in parts]


def rows(text):
    """name -> cells of every table row whose first cell is a code span."""
    out = {}
    for line in text.splitlines():
        if line.startswith("| `"):
            row = cells(line)
            out.setdefault(row[0].strip("`"), row)
    return out


def section(text, label):
    """The text from the MyST label ``(label)=`` to the next label."""
    start = text.index(f"({label})=")
    following = text.find(")=\n", start + len(label) + 3)
    return text[start:following if following > 0 else None]


@pytest.fixture(scope="module")
def scenes_page():
    return reference.scene_reference()


@pytest.fixture(scope="module")
def output_page():
    return reference.output_reference()


def test_every_parameter_of_every_scene_is_listed(scenes_page):
    for name, spec in SCENES.items():
        listed = rows(section(scenes_page, f"scene-{name}"))
        assert spec.parameters, name
        for p in spec.parameters:
            assert p.name in listed, f"{name}.{p.name} is missing from the scene reference"
            row = listed[p.name]
            assert row[1] == p.kind and row[4] == p.doc, (name, row)
            assert row[2].strip("`") == reference.parameter_default(p), (name, row)
        assert set(listed) == {p.name for p in spec.parameters}, name


def test_run_table_and_file_keys_are_listed(scenes_page):
    listed = rows(section(scenes_page, "run-table"))
    assert set(listed) == {p.name for p in RUN_PARAMETERS}
    for key in TOP_LEVEL_KEYS + UNIT_KEYS:
        assert f"`{key}`" in scenes_page, key


def test_every_output_variable_is_listed(output_page):
    snapshots = rows(section(output_page, "output-snapshots"))
    for name, (_, physical, long_name) in SNAPSHOT_VARIABLES.items():
        assert snapshots[name][3] == long_name, name
        assert snapshots[name][2].startswith(physical.replace("_", " ")), name
    assert {"id", "time", "particle", "axis"} <= set(snapshots)
    diagnostics = rows(section(output_page, "output-diagnostics"))
    for name, (kind, long_name) in VARIABLES.items():
        assert diagnostics[name][4] == long_name, name
        assert diagnostics[name][3] == kind.replace("_", " "), name
        assert diagnostics[name][1] == "time" + (f", {PROFILES[name]}" if name in PROFILES else ""), name
    assert {"time", "radius", "axis"} <= set(diagnostics)


def test_terms_table_lists_every_scene():
    table = reference.scene_terms()
    for name in SCENES:
        assert f"<scene-{name}>" in table, name
    disk = next(line for line in table.splitlines() if "<scene-accretion_disk>" in line)
    assert "Shakura-Sunyaev" in disk and "HourglassField on the central sink (8.1-8.8)" in disk and "OpenBoundary" in disk


def _run(tmp_path, scene, *sets):
    out = tmp_path / scene
    args = ["run", scene, "-o", str(out), "-q", "--no-plots"]
    for s in sets:
        args += ["--set", s]
    assert main(args) == 0
    return out


def _units_for(cell, scene):
    """The unit a 'units (scenes)' cell gives for ``scene``."""
    for unit, scenes in re.findall(r"(?:`([^`]*)`|dimensionless) \(([^)]*)\)", cell):
        if scene in [s.strip() for s in scenes.split(",")]:
            return unit
    raise AssertionError(f"{scene} not in {cell!r}")


@pytest.fixture(scope="module")
def real_runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("reference_runs")
    return {
        "kepler": _run(tmp, "kepler", 'run.t_end="0.05 yr"', "run.n_snapshots=1"),
        "accretion_disk": _run(tmp, "accretion_disk", "n_particles=300", 'run.t_end="0.02 yr"', "run.n_snapshots=1",
                               "run.diagnostics_per_snapshot=2"),
    }


def test_reference_matches_the_files_of_real_runs(real_runs, output_page):
    snapshot_rows = rows(section(output_page, "output-snapshots"))
    diagnostic_rows = rows(section(output_page, "output-diagnostics"))
    for scene, outdir in real_runs.items():
        with xr.open_dataset(outdir / "snapshots.nc", decode_times=False, decode_timedelta=False) as ds:
            assert set(ds.attrs) == set(reference.GLOBAL_ATTRIBUTES), scene
            for name, var in ds.variables.items():
                assert name in snapshot_rows, f"{scene}: snapshots.nc variable {name!r} is not in the reference"
                if name in SNAPSHOT_VARIABLES:
                    assert var.dtype.name == snapshot_rows[name][5], (scene, name)  # the type the page gives
                    assert var.attrs["long_name"] == snapshot_rows[name][3]
                    assert var.attrs["units"] == _units_for(snapshot_rows[name][2], scene), (scene, name)
                    assert ", ".join(var.dims) == snapshot_rows[name][1], (scene, name)
            # what the reference says is written only for gas or charges
            if scene == "kepler":
                assert not {"density", "smoothing_length", "pressure", "internal_energy", "charge_to_mass"} & set(ds)
            else:
                assert set(SNAPSHOT_VARIABLES) <= set(ds)
        if SCENES[scene].diagnostics is None:
            assert not (outdir / "diagnostics.nc").exists()
            continue
        with xr.open_dataset(outdir / "diagnostics.nc", decode_times=False, decode_timedelta=False) as ds:
            assert set(ds.attrs) == set(reference.GLOBAL_ATTRIBUTES) | set(reference.DIAGNOSTICS_ATTRIBUTES)
            assert set(ds.variables) == set(diagnostic_rows), "diagnostics.nc and its reference differ"
            for name in VARIABLES:
                var = ds[name]
                assert var.attrs["long_name"] == diagnostic_rows[name][4], name
                listed = diagnostic_rows[name][2]
                assert var.attrs["units"] == ("" if listed == "dimensionless" else listed.strip("`")), name
                assert ", ".join(var.dims) == diagnostic_rows[name][1], name


def test_pages_include_the_generated_reference(tmp_path):
    includes = {"reference/scenes.md": "_generated/scenes.md", "reference/output.md": "_generated/output.md",
                "physics.md": "_generated/terms.md", "api/index.md": "_generated/toplevel.md"}
    for page, generated in includes.items():
        assert generated in (DOCS / page).read_text(encoding="utf-8"), page
    written = {path.name for path in reference.write_pages(tmp_path)}
    assert {Path(g).name for g in includes.values()} == written


def test_every_public_module_is_in_the_api_reference():
    documented = set()
    for page in (DOCS / "api").glob("*.rst"):
        documented |= set(re.findall(r"^\.\. automodule:: (\S+)", page.read_text(encoding="utf-8"), re.M))
    missing = set(reference.public_modules()) - documented
    assert not missing, f"modules missing from docs/api/*.rst: {sorted(missing)}"


def test_every_top_level_name_is_documented_where_it_is_defined():
    import diskjet

    table = reference.toplevel_reference()
    for name in diskjet.__all__:
        obj = getattr(diskjet, name)
        if inspect.isclass(obj) or callable(obj):
            assert f"`diskjet.{name} <{reference.canonical_name(obj)}>`" in table, name
            module = importlib.import_module(obj.__module__)
            assert obj.__module__ in reference.public_modules() and getattr(module, name, None) is obj, name


@pytest.mark.slow
def test_documentation_builds_without_warnings(tmp_path):
    sphinx = pytest.importorskip("sphinx", reason="the docs extra is not installed: pip install -e '.[docs]'")
    pytest.importorskip("myst_parser", reason="the docs extra is not installed: pip install -e '.[docs]'")
    pytest.importorskip("numpydoc", reason="the docs extra is not installed: pip install -e '.[docs]'")
    assert sphinx.version_info >= (7,)
    result = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-b", "html", "-q", str(DOCS),
                             str(tmp_path / "html")], capture_output=True, text=True, timeout=900)
    assert result.returncode == 0, result.stdout + result.stderr
    assert (tmp_path / "html" / "reference" / "scenes.html").is_file()
    shutil.rmtree(tmp_path / "html", ignore_errors=True)

"""The benchmark suite runs and writes well-formed tables and figures (tiny sizes; no timing is checked).

Benchmarks are not tests: these only check that every family runs end to end
on a tiny configuration, that the report's Markdown tables are well formed and
name N and the thread count, that the figures are PNG files, that a peer that
cannot be run is reported with the reason, and that bad options are refused.
"""
import re

import pytest

from diskjet.bench import FULL, QUICK, command_line, config_from_args, run_suite
from diskjet.bench.common import numba_threads
from diskjet.cli import build_parser, main

TINY = FULL.replace(
    repeats=1, run_repeats=1, threads=(1,), sod_sizes=(32,), sod_t_end=0.002, pysph_sizes=(32,),
    pysph_python="/nonexistent/python", kepler_orbits=1.0, kepler_steps=(100,), three_body_periods=0.5,
    three_body_steps=(100,), gravity_sizes=(2000,), thetas=(0.5,), rebound_max_n=2000, direct_max_n=2000,
    disk_sizes=(300,), disk_orbits=0.02, scaling_sizes=(1500,), self_gravity_sizes=(), startup_scene="kepler",
    cold_cache=False, phantom_sizes=(1500,), phantom_t_end=(0.005,), phantom_repeats=1)


def tables(text):
    """Every Markdown table of ``text``: (header cells, rows of cells)."""
    found = []
    lines = text.splitlines()
    k = 0
    while k < len(lines):
        if lines[k].startswith("| ") and k + 1 < len(lines) and lines[k + 1].startswith("|---"):
            header = [c.strip() for c in lines[k].strip().strip("|").split(" | ")]
            separator = lines[k + 1].count("---")
            rows = []
            k += 2
            while k < len(lines) and lines[k].startswith("| "):
                rows.append(re.split(r"(?<!\\)\|", lines[k].strip())[1:-1])
                k += 1
            found.append((header, separator, rows))
        else:
            k += 1
    return found


def check_report(path, figures):
    text = path.read_text(encoding="utf-8")
    found = tables(text)
    assert found, text
    for header, separator, rows in found:
        assert separator == len(header), header
        assert rows, header
        for row in rows:
            assert len(row) == len(header), (header, row)
    for header, _, _ in found[1:]:  # every results table names N and the threads; the first is the targets
        assert any(h.startswith("N") or h.endswith(" N") for h in header), header
        assert "threads" in header, header
    for name in figures:
        figure = path.parent / name
        assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
        assert f"]({name})" in text
    return text, found


def test_in_process_families_write_report_and_figures(tmp_path):
    config = TINY.replace(families=("shock_tube", "orbits", "gravity", "disk"))
    with numba_threads(1):
        path, sections = run_suite(config, tmp_path, command_line(config, tmp_path), log=lambda _: None)
    text, found = check_report(path, ["work_precision_shock_tube.png", "work_precision_kepler.png",
                                      "work_precision_three_body.png", "work_precision_gravity.png",
                                      "work_precision_disk.png"])
    # the targets table: one row per target, a verdict for each
    targets = found[0]
    # 8 targets, 3 of the shock tube, 3 of Phantom's disc
    assert targets[0][0] == "target" and len(targets[2]) == 14
    assert {row[-1].strip() for row in targets[2]} <= {"met", "not met", "not measured",
                                                       "not judged (not measured at the target's N)",
                                                       "not judged (Phantom's figures are for 2 threads)"}
    # the peer that cannot start is named, with the reason, in the shock-tube table
    assert "PySPH skipped: could not start /nonexistent/python" in text
    sod = sections["shock_tube"].results["rows"]
    # n_x = 32 with each kernel: the cross-section sized to the kernel (12 rows cubic, 16 quintic)
    assert [(r["kernel"], r["n"]) for r in sod] == [("cubic", 5184), ("quintic", 9216)]
    assert all(r["l1_density"] > 0 and r["steps"] >= 1 for r in sod)
    # Phantom's figures: one comparison per Phantom run and kernel
    assert len(sections["shock_tube"].results["phantom"]) == 4
    # the gravity rows: diskjet's tree and direct sum, REBOUND's tree and direct sum
    kinds = {(r["code"], r["method"]) for r in sections["gravity"].results["rows"]}
    assert kinds == {("diskjet", "tree"), ("diskjet", "direct"), ("REBOUND", "tree"), ("REBOUND", "direct")}
    assert f"`{command_line(config, tmp_path)}`" in text
    # a run of one family replaces its section and keeps the others, each with the command that measured it
    again = config.replace(families=("gravity",), thetas=(0.7,))
    path, sections = run_suite(again, tmp_path, "gravity again", log=lambda _: None)
    assert list(sections) == ["shock_tube", "orbits", "gravity", "disk"]
    assert {r["theta"] for r in sections["gravity"].results["rows"] if r["method"] == "tree"} == {0.7}
    text, _ = check_report(path, ["work_precision_shock_tube.png", "work_precision_gravity.png"])
    assert "by `gravity again`" in text and f"by `{command_line(config, tmp_path)}`" in text


def test_subprocess_families_scaling_startup_and_phantom_disc(tmp_path):
    config = TINY.replace(families=("scaling", "startup", "phantom_disc"))
    path, sections = run_suite(config, tmp_path, "python -m diskjet.bench (test)", log=lambda _: None)
    check_report(path, ["scaling.png"])
    result = sections["scaling"].results["results"][0]
    assert result["n"] == 1500 and result["steps"][0]["threads"] == 1
    assert result["peak_kib"] >= result["baseline_kib"] > 0
    runs = sections["startup"].results["runs"]
    assert len(runs) == 2 and all(0 < r["import_seconds"] <= r["build_seconds"] <= r["first_step_seconds"]
                                  for r in runs)
    # Phantom's disc as a whole run: its counters come from the run's checkpoint, its peak from the process
    disc = sections["phantom_disc"].results["rows"][0]
    assert disc["n"] == 1500 and disc["runs"] == 1 and disc["threads"] == TINY.phantom_threads
    assert disc["steps"] >= 1 and disc["updates"] >= disc["n"] and disc["peak_bytes"] > 0
    assert 0 < disc["stepping_seconds"] < disc["seconds"]
    assert disc["wall_verdict"] == "-" and disc["memory_verdict"] == "-"  # no target at N = 1500


def test_command_line_reproduces_the_configuration():
    parser = build_parser()
    for config in (FULL, QUICK, TINY):
        words = command_line(config, "out", prog="diskjet bench").split()[2:]
        args = parser.parse_args(["bench", *words])
        assert config_from_args(args) == config and args.output == "out"


@pytest.mark.parametrize("options, message", [(["--threads"], "--threads needs thread counts of at least 1"),
                                              (["--repeats", "0"], "--repeats must be at least 1, got 0")])
def test_bad_options_are_refused(options, message, capsys, tmp_path):
    assert main(["bench", "-o", str(tmp_path / "out"), *options]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "out").exists()

"""Time per pass: the timer, the table ``diskjet run`` prints and the attributes of diagnostics.nc."""
import time

import netCDF4
import pytest

from diskjet.cli import main
from diskjet.profiling import PASSES, PassTimer
from diskjet.scenes.registry import load_scene


def test_timer_adds_laps_and_tabulates_them():
    timer = PassTimer()
    clock = time.perf_counter()
    time.sleep(0.01)
    clock = timer.lap("density", clock)
    timer.add("io", 0.5)
    assert timer.seconds["density"] >= 0.01 and timer.seconds["io"] == 0.5
    table = timer.table(total=2.0)
    lines = table.splitlines()
    assert lines[1].startswith("io") and "other" in table  # sorted by time, the untimed rest as "other"
    assert lines[-1].split()[1] == "2.000"
    attrs = timer.attributes(total=2.0)
    assert set(attrs) == {"profile", "profile_total_seconds"} | {f"profile_{name}_seconds" for name in PASSES}
    assert attrs["profile_total_seconds"] == 2.0
    # a restarted run keeps counting from the checkpoint's seconds
    again = PassTimer(timer.to_dict())
    assert again.seconds == timer.seconds and again.session_start == pytest.approx(timer.seconds["density"] + 0.5)


@pytest.mark.parametrize("block", ["false", "true"])
def test_run_prints_the_table_and_writes_it_into_the_diagnostics(tmp_path, capsys, block):
    out = tmp_path / "run"
    started = time.perf_counter()
    assert main(["run", "-o", str(out), "-q", "--no-plots", "--set", "n_particles=300",
                 "--set", 'run.t_end="0.02 yr"', "--set", "run.n_snapshots=1", "--set",
                 f"run.block={block}"]) == 0
    wall = time.perf_counter() - started
    printed = capsys.readouterr().out
    assert "time per pass:" in printed
    table = printed.split("time per pass:\n", 1)[1]
    for name in ("density", "forces", "tree", "io", "total"):
        assert f"\n{name} " in "\n" + table, name
    with netCDF4.Dataset(out / "diagnostics.nc") as ds:
        seconds = {name: float(ds.getncattr(f"profile_{name}_seconds")) for name in PASSES}
        total = float(ds.getncattr("profile_total_seconds"))
        assert seconds["density"] > 0 and seconds["forces"] > 0 and seconds["io"] > 0
        assert sum(seconds.values()) <= total * (1 + 1e-9)
        assert total <= wall  # the run's own wall time, within the call's
        assert ds.getncattr("profile").splitlines()[0].split() == ["pass", "seconds", "share"]
    # the printed passes and "other" add up to the total, which is the run's wall time (each pass counted once)
    lines = table.strip().splitlines()
    end = next(k for k, line in enumerate(lines) if line.startswith("total"))
    rows = [line.split() for line in lines[1:end + 1]]
    printed_total = float(rows[-1][1])
    assert rows[-1][0] == "total" and printed_total <= wall
    assert sum(float(row[1]) for row in rows[:-1]) == pytest.approx(printed_total, abs=1e-3 * len(rows))


@pytest.mark.parametrize("block", [False, True])
def test_each_pass_of_a_step_is_counted_once(block):
    # The passes timed inside the steps add up to at most the steps' own wall time: a pass timed twice
    # (the hydro passes timed by themselves and again by the force evaluation around them) exceeds it.
    # The lower bound says the timed passes are most of a step (the rest is Python between the passes).
    scene = load_scene("accretion_disk", overrides=["n_particles=1500", f"run.block={str(block).lower()}",
                                                    "run.threads=1"])
    sim = scene.build()
    sim.initialise()
    sim.step()  # compiles what the first step needs
    before, wall_before = sum(sim.profile.seconds.values()), sim.wall_time
    for _ in range(5):
        sim.step()
    timed, wall = sum(sim.profile.seconds.values()) - before, sim.wall_time - wall_before
    print(f"block={block}: timed passes {timed:.4f} s of {wall:.4f} s in the steps")
    assert timed <= wall * (1 + 1e-9)
    assert timed >= 0.5 * wall

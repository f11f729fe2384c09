"""Rows inside block-step cycles: ``Simulation.evolve(t_end, rows=..., on_row=...)``.

A block-step cycle whose particles' steps reach past several evenly spaced
rows runs across them and pauses at each (the rows fall on its ticks), instead
of ending, with every particle synchronised, at each row; there the state holds
velocities predicted to the row time.  Global steps land on every row, as
separate ``evolve`` calls do.
"""
import astropy.units as u
import numpy as np
import pytest

from diskjet.scenes import load_scene

#: Phantom's disc at a few thousand particles: most of its particles' steps are years long
DISC = ["n_particles=3000"]


def disc(*extra):
    return load_scene("diskjet/bench/phantom_disc.toml", overrides=DISC + list(extra)).build()


def rows_seen(sim, t_end, rows):
    seen, cycles = [], []

    def on_row(s):
        seen.append((s.time_code, s.synchronised, s.state["velocity"].copy(), s.state["ids"].copy()))

    sim.evolve(t_end, rows=rows, on_row=on_row, callback=lambda s: cycles.append(s.time_code))
    return seen, cycles


def test_a_long_cycle_pauses_at_the_rows_it_spans():
    sim = disc()
    sim.initialise()
    year = float(u.yr.to(sim.units.unit("time")))
    assert sim.integrator.next_step() > 4 * year  # the premise: the first cycle may reach past four rows
    rows = np.arange(1, 5) * u.yr
    seen, cycles = rows_seen(sim, 5 * u.yr, rows)
    # one cycle across the first three rows (four spacings: a power of two), then one to the fifth year
    assert [synchronised for _, synchronised, _, _ in seen] == [False, False, False, True]
    assert np.allclose([t for t, _, _, _ in seen], rows.to_value(u.yr) * year, rtol=1e-12, atol=0)
    assert np.allclose(cycles, [4 * year, 5 * year], rtol=1e-12, atol=0)
    assert sim.synchronised


def test_a_cycle_grows_across_rows_where_the_steps_allow_more_than_the_proposal():
    # after a cycle of one row spacing (1 yr) the growth limit allows a cycle of 2 yr, and after that one 4 yr.
    # The cycle the steps propose (the shortest desired step times a power of two) stops short of two spacings,
    # and a cycle that went only as far as it would end at every row; the cycle fitted to the rows, and the bins
    # made for it, run across them with the longest steps whole.  The first cycle of an evolve was planned
    # before its rows were known, and ends at the first row.
    sim = disc()
    year = float(u.yr.to(sim.units.unit("time")))
    sim.evolve(1 * u.yr)
    assert year < sim.integrator.next_step() < 2 * year  # the premise
    updates = sim.particle_updates
    seen, cycles = rows_seen(sim, 8 * u.yr, np.arange(2, 8) * u.yr)
    assert np.allclose(cycles, np.array([2, 4, 8]) * year, rtol=1e-12, atol=0)
    assert [synchronised for _, synchronised, _, _ in seen] == [True, False, True, False, False, False]
    # cycles that end at each row (separate evolve calls) update the outer disc at every row
    landed = disc()
    landed.evolve(1 * u.yr)
    before = landed.particle_updates
    for t in range(2, 9):
        landed.evolve(t * u.yr)
    fitted, separate = sim.particle_updates - updates, landed.particle_updates - before
    assert fitted < 0.9 * separate, (fitted, separate)  # measured 37,441 against 47,162 (0.79)


def test_the_rows_state_is_the_synchronised_one_to_first_order():
    # the velocities at a row inside a cycle against those of a run that ends a cycle there: the difference is the
    # prediction's first-order error over each particle's step (the SPH and viscous accelerations of the disc,
    # against its orbital velocities, are ~1e-4 of them) and the two runs' different steps
    paused, _ = rows_seen(disc(), 4 * u.yr, np.arange(1, 4) * u.yr)
    landed = disc()
    landed.evolve(2 * u.yr)
    _, synchronised, velocity, ids = paused[1]
    assert not synchronised
    common, mine, theirs = np.intersect1d(ids, landed.state["ids"], return_indices=True)
    assert common.size > 0.99 * ids.size
    velocity, reference = velocity[mine], landed.state["velocity"][theirs]
    scale = np.sqrt(np.mean(np.sum(reference ** 2, axis=1)))
    error = np.sqrt(np.mean(np.sum((velocity - reference) ** 2, axis=1))) / scale
    assert error < 1e-4, error  # measured 6.5e-6; the half-kicked velocities, unpredicted, differ by 6.0e-4


def test_rows_leave_the_state_as_it_was():
    sim = disc()
    seen = []

    def on_row(s):
        seen.append(s.synchronised)
        if not s.synchronised:  # the predictions sit in the predicted velocities' array
            assert s.state["velocity"] is s.state["velocity_predicted"]

    sim.evolve(3 * u.yr, rows=[1, 2] * u.yr, on_row=on_row)
    assert seen == [False, True]
    assert sim.state["velocity"] is not sim.state["velocity_predicted"]


def test_global_steps_land_on_each_row_as_separate_evolutions_do():
    rows = np.array([0.3, 0.6, 0.9]) * u.yr
    first = disc("run.block=false")
    seen, _ = rows_seen(first, 1.2 * u.yr, rows)
    assert all(synchronised for _, synchronised, _, _ in seen)
    second = disc("run.block=false")
    times = []
    for t in list(rows) + [1.2 * u.yr]:
        second.evolve(t)
        times.append(second.time_code)
    assert [t for t, _, _, _ in seen] == times[:-1]
    for name, values in first.state.items():
        assert np.array_equal(values, second.state[name]), name


@pytest.mark.parametrize("rows, on_row, message", [
    ([1, 2] * u.yr, None, "on_row"),
    (None, print, "on_row is given without rows"),
    ([2, 1] * u.yr, print, "rows must increase"),
    ([1, 6] * u.yr, print, "before t_end"),
    ([1, 2] * u.kg, print, "rows"),
])
def test_bad_rows_are_refused_before_a_step(rows, on_row, message):
    sim = disc()
    with pytest.raises((ValueError, u.UnitsError), match=message):
        sim.evolve(5 * u.yr, rows=rows, on_row=on_row)
    assert sim.steps_taken == 0


RUN = ["--set", "parameters.n_particles=3000", "--set", 'run.t_end="8 yr"', "--set", "run.n_snapshots=2",
       "--set", "run.diagnostics_per_snapshot=4", "-q", "--no-plots"]


def test_a_run_writes_its_rows_at_their_times_and_restarts_bit_for_bit(tmp_path, monkeypatch):
    from diskjet.cli import main
    from diskjet.io.snapshots import open_snapshots
    import diskjet.run as run_module
    from helpers import crash_at_snapshot, load_closed

    full = tmp_path / "full"
    paused = []
    original_row = run_module.DiagnosticsOutput.row

    def row(self, sim):
        paused.append(not sim.synchronised)
        return original_row(self, sim)

    monkeypatch.setattr(run_module.DiagnosticsOutput, "row", row)
    assert main(["run", "diskjet/bench/phantom_disc.toml", "-o", str(full)] + RUN) == 0
    assert sum(paused) == 6  # the premise: each output's cycle ran across its three inner rows
    monkeypatch.setattr(run_module.DiagnosticsOutput, "row", original_row)
    rows = load_closed(full / "diagnostics.nc", decode_timedelta=False)
    # the rows' own times (to the code's time unit and back to years: within a rounding)
    assert np.allclose(rows.time.values, np.arange(9.0), rtol=1e-15, atol=0)

    crashed = tmp_path / "crashed"
    restore = crash_at_snapshot(monkeypatch, 2)  # after the checkpoint of output 1, before its snapshot
    with pytest.raises(KeyboardInterrupt):
        main(["run", "diskjet/bench/phantom_disc.toml", "-o", str(crashed)] + RUN)
    restore()
    assert main(["run", "--restart", str(crashed), "-q", "--no-plots"]) == 0
    a = load_closed(full / "diagnostics.nc", decode_timedelta=False)
    b = load_closed(crashed / "diagnostics.nc", decode_timedelta=False)
    assert a.sizes == b.sizes
    for name in a.data_vars:
        if name not in ("wall_time", "particle_updates_per_second"):  # wall-clock times
            assert np.array_equal(a[name].values, b[name].values, equal_nan=True), name
    x, y = open_snapshots(full / "snapshots.nc"), open_snapshots(crashed / "snapshots.nc")
    for name in list(x.data_vars) + ["time"]:
        assert np.array_equal(x[name].values, y[name].values, equal_nan=True), name

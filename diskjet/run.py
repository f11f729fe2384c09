"""Running a scene: snapshots to netCDF as the run goes, with a progress bar."""
import contextlib
import copy
import datetime
import os
import re
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ._version import __version__
from .io.snapshots import SCALAR, VECTOR, SnapshotWriter

SNAPSHOT_FILE = "snapshots.nc"

#: type of the snapshots' float variables: values that are only output (checkpoints keep float64, to the bit), so
#: single precision (7 digits) halves the file and the memory of reading a snapshot back
SNAPSHOT_FLOAT = "f4"

#: snapshot variable -> (kind, physical kind of its units, long name); written when the state has it
SNAPSHOT_VARIABLES = {
    "position": (VECTOR, "length", "particle position"),
    "velocity": (VECTOR, "velocity", "particle velocity"),
    "mass": (SCALAR, "mass", "particle mass"),
    "density": (SCALAR, "density", "SPH density"),
    "smoothing_length": (SCALAR, "length", "smoothing length h"),
    "internal_energy": (SCALAR, "specific_energy", "specific internal energy"),
    "pressure": (SCALAR, "pressure", "pressure"),
    "charge_to_mass": (SCALAR, "charge_to_mass", "charge-to-mass ratio q/m"),
}


@dataclass
class RunResult:
    """What a run produced: the output directory, the snapshot file and the final simulation."""

    outdir: Path
    snapshots: Path
    simulation: object
    time_unit: object = None
    #: wall-clock seconds of this call (set-up, stepping and files) [s]
    run_seconds: float = None

    def profile_table(self):
        """The time per pass of the run (``simulation.profile``), with the rest of this call as "other"."""
        return self.simulation.profile.table(total=self._total())

    def _total(self):
        return profile_total(self.simulation.profile, self.run_seconds)


def profile_total(profile, run_seconds):
    """Wall-clock seconds of a run [s]: this call's (``run_seconds``, passes included) plus the passes of
    earlier sessions (a restarted run), or None without ``run_seconds``."""
    if run_seconds is None:
        return None
    return profile.session_start + run_seconds


def output_unit(scene, kind, units):
    """The unit a scene writes a physical kind in (the scene's choice, else the code unit)."""
    import astropy.units as u

    text = scene.spec.output_units.get(kind) if scene is not None else None
    return u.Unit(text) if text is not None else units.unit(kind)


def unit_string(unit):
    """The spelling of ``unit`` written into netCDF files: astropy parses it, and UDUNITS where it can.

    FITS-style strings (``km s-1``, ``g cm-3``) with ``au`` for the astronomical
    unit.  ``solMass`` has no UDUNITS spelling, and ``yr`` means the Julian year
    (365.25 d) to astropy but the tropical year to UDUNITS: read the units with
    astropy (:func:`diskjet.open_run` does).
    """
    import astropy.units as u

    unit = u.Unit(unit)
    if unit == u.dimensionless_unscaled:
        return ""
    text = unit.to_string("fits") if unit.scale == 1 else unit.to_string()
    return re.sub(r"\bAU(?=[-0-9 ]|$)", "au", text)


def snapshot_state(sim):
    """Per-particle arrays for a snapshot, in code units (internal energy filled in for barotropic gas).

    For isothermal gas the internal energy is that of a monatomic ideal gas at
    the same temperature, ``u = 3/2 c_s^2``; for a polytrope ``P / ((gamma-1) rho)``.
    """
    from .diagnostics import specific_internal_energy

    state = sim.state
    arrays = {name: state[name] for name in SNAPSHOT_VARIABLES if name in state}
    if sim.hydro is not None and not sim.hydro.evolves_energy:
        arrays["internal_energy"] = specific_internal_energy(sim)
    return arrays


#: the snapshot variables that repeat their values from particle to particle (zlib takes them to a hundredth); the
#: others are stored as they are: zlib takes only a fifth off a density or a smoothing length, at many times the cost
#: of writing it (docs/performance/phantom_disc.md)
COMPRESSED_VARIABLES = frozenset({"id", "mass", "charge_to_mass"})


def _variables(sim, scene):
    arrays = snapshot_state(sim)
    variables = {"id": dict(kind=SCALAR, units="", long_name="stable particle id", dtype="i8", compress=True)}
    for name in arrays:
        kind, physical, long_name = SNAPSHOT_VARIABLES[name]
        variables[name] = dict(kind=kind, units=unit_string(output_unit(scene, physical, sim.units)),
                               long_name=long_name, dtype=SNAPSHOT_FLOAT, compress=name in COMPRESSED_VARIABLES)
    return variables


def write_snapshot(writer, sim, scene):
    """Append the current state of ``sim`` to an open SnapshotWriter (in the writer's units).

    The state's code-unit arrays are handed over as they are, with the factor
    to each variable's unit: the writer scales them a chunk at a time, so no
    converted copy of the state is made.
    """
    import astropy.units as u

    clock = time.perf_counter()
    data = {"id": sim.state["ids"], **snapshot_state(sim)}
    variables = writer.variables
    scale = {name: float(sim.units.unit(SNAPSHOT_VARIABLES[name][1]).to(u.Unit(variables[name]["units"])))
             for name in data if name != "id"}
    time_unit = u.Unit(writer.time_units)
    writer.write(float(sim.time.to_value(time_unit)), sim.state["ids"], data, scale=scale)
    sim.profile.lap("io", clock)


CHECKPOINT_FILE = "checkpoint.npz"
DIAGNOSTICS_FILE = "diagnostics.nc"


def _progress(progress, total, unit):
    if not progress:
        return None
    from tqdm.auto import tqdm

    return tqdm(total=total, unit=unit, dynamic_ncols=True,
                bar_format="{l_bar}{bar}| {n:.4g}/{total:.4g} {unit} [{elapsed}<{remaining}{postfix}]")


def diagnostic_unit(scene, kind, units):
    """(unit in the file, code unit) of a diagnostics variable of ``kind`` (see :data:`diskjet.diagnostics.VARIABLES`).

    Angles are written in degrees, wall-clock times and rates per wall-clock
    second in seconds, physical kinds in the scene's output unit.
    """
    import astropy.units as u

    if kind == "angle":
        return u.deg, u.rad
    if kind == "wall_time":
        return u.s, u.s
    if kind == "rate":  # per wall-clock second
        return u.s ** -1, u.s ** -1
    if kind == "dimensionless":
        return u.dimensionless_unscaled, u.dimensionless_unscaled
    return output_unit(scene, kind, units), units.unit(kind)


class DiagnosticsOutput:
    """The diagnostics time series of a run (``OUTDIR/diagnostics.nc``), in the scene's output units."""

    def __init__(self, scene, sim, path, attrs=None, append=False, rows=None, state=None):
        from .diagnostics import FIXED_AXES, PROFILES, VARIABLES, radius_edges
        from .io.timeseries import TimeSeriesWriter

        self.scene = scene
        self.state = dict(state or {})
        self.convert = {}
        variables = {}
        for name, (kind, long_name) in VARIABLES.items():
            target, code = diagnostic_unit(scene, kind, sim.units)
            self.convert[name] = float(code.to(target))
            variables[name] = dict(units=unit_string(target), long_name=long_name, axis=PROFILES.get(name))
        if append:
            self.writer = TimeSeriesWriter.append_to(path)
            self.writer.truncate_to(rows)
        else:
            length = output_unit(scene, "length", sim.units)
            edges = radius_edges(scene.parameters, sim.units)
            centres = 0.5 * (edges[1:] + edges[:-1]) * float(sim.units.unit("length").to(length))
            axes = {"radius": dict(values=centres, units=unit_string(length), long_name="cylindrical radius")}
            for name, (values, long_name) in FIXED_AXES.items():
                axes[name] = dict(values=values, units="", long_name=long_name)
            self.writer = TimeSeriesWriter(path, variables, axes, unit_string(output_unit(scene, "time", sim.units)),
                                           attrs or {}, overwrite=True)
        self.time_factor = float(sim.units.unit("time").to(output_unit(scene, "time", sim.units)))

    def write(self, sim):
        """Append one row for the current state of ``sim`` (converted from code units to the file's units)."""
        self.put(sim, self.row(sim))

    def row(self, sim):
        """One row for the current state of ``sim`` in the file's units, ``(time, values)``, not written yet."""
        clock = time.perf_counter()
        values = self.scene.spec.diagnostics(sim, self.scene.parameters, self.state)
        row = sim.time_code * self.time_factor, {k: v * self.convert[k] for k, v in values.items()}
        sim.profile.lap("io", clock)
        return row

    def put(self, sim, row):
        """Append a row made by :meth:`row`."""
        clock = time.perf_counter()
        self.writer.write(*row)
        sim.profile.lap("io", clock)

    def close(self, sim=None, run_seconds=None):
        """Write the run's time per pass into the file's attributes (with ``sim``), and close it.

        The attributes are ``profile`` (the table of :meth:`diskjet.profiling.PassTimer.table`)
        and ``profile_<pass>_seconds``.
        """
        if sim is not None:
            profile = sim.profile
            self.writer.set_attributes(profile.attributes(profile_total(profile, run_seconds)))
        self.writer.close()


def _evolve_outputs(sim, scene, first_output, first_row, per, after_step, after_row, after_output, at=None):
    """Evolve ``sim`` to each remaining output time of ``scene``, in ``per`` rows per output interval.

    ``after_step(sim)`` follows every step, ``after_row(sim)`` (None: no
    diagnostics) every row (block steps may reach several rows inside one
    cycle: :meth:`diskjet.Simulation.evolve`), ``after_output(k)`` the last
    row of output ``k``; ``at`` (a dict) is kept at the output and row being
    evolved to as of the last moment when every particle was synchronised.
    The run and the repetition of its steps after a failure
    (:func:`_repeat_to_last_good`) both go through here, so that they take
    the same steps.
    """
    import astropy.units as u

    t_end = scene.t_end
    n_out = scene.run["n_snapshots"]
    for k in range(first_output, n_out + 1):
        first = first_row if k == first_output else 1
        row = [first]  # the row being evolved to
        if at is not None:
            at.update(output=k, row=first)

        def step_done(s):
            if at is not None:
                at["row"] = row[0]  # the rows before this synchronised moment are done
            after_step(s)

        def row_done(s):
            after_row(s)
            row[0] += 1
            if at is not None and s.synchronised:
                at["row"] = row[0]

        times = u.Quantity([t_end * ((k - 1) * per + j) / (n_out * per) for j in range(first, per + 1)])
        if after_row is None:
            sim.evolve(times[-1], callback=step_done)
        else:
            sim.evolve(times[-1], callback=step_done, rows=times[:-1] if times.size > 1 else None,
                       on_row=row_done if times.size > 1 else None)
            after_row(sim)
        after_output(k)


class _Reached(Exception):
    """The repetition of a run reached its last good moment."""


def _repeat_to_last_good(sim, scene, checkpoint, good, per, diagnostics):
    """Put the last good state into ``sim``: rebuilt from ``checkpoint`` by repeating the run's steps after it.

    The run is deterministic (a restart continues bit for bit), so the state
    after the ``good.moments``-th good moment since the checkpoint is that of
    the run.  A new Simulation is built from the checkpoint, taken through
    the same evolutions and diagnostics rows (computed, not written) to that
    moment, and its state, clock, counters and pieces' state are moved into
    ``sim``; ``sim.wall_time`` keeps the run's own value.

    Raises
    ------
    RuntimeError
        The repetition did not reach the time and step count of the last good state.
    """
    from .io.checkpoint import read_checkpoint, restore

    header, state, pieces = read_checkpoint(checkpoint)
    again = restore(scene.build(), header, state, pieces)
    extra = header["extra"]
    rows_state = dict(extra.get("diagnostic_state") or {})
    moments = [0]

    def moment(s):
        moments[0] += 1
        if moments[0] >= good.moments:
            raise _Reached

    def row(s):
        scene.spec.diagnostics(s, scene.parameters, rows_state)  # what a row does to the Simulation
        if s.synchronised:  # a row inside a cycle is no state to continue from
            moment(s)

    def output(k):
        raise RuntimeError(f"repeating the run from {checkpoint} reached output {k} before its last good state "
                           f"(t = {good.time_code} code times, step {good.steps})")

    if good.moments > 0:
        try:
            _evolve_outputs(again, scene, extra["next_output"], extra.get("next_row", 1), per, moment,
                            row if diagnostics is not None else None, output)
        except _Reached:
            pass
    if not good.matches(again):
        raise RuntimeError(f"repeating the run from {checkpoint} gave t = {again.time_code} code times after "
                           f"{again.steps_taken} steps, not the last good state's t = {good.time_code} after "
                           f"{good.steps}: the run is not deterministic")
    sim.replace_state(dict(again.state))
    sim.restore_progress(again.time_code, again.integrator.next_step(), again.initialised, again.steps_taken,
                         again.particle_updates, good.wall_time, list(again.step_range))
    for piece, other in zip(sim.pieces, again.pieces):
        piece.restore_state(sim, {key: np.array(value, copy=True)
                                  for key, value in other.checkpoint_state(again).items()})


def _continue(sim, scene, writer, outdir, first_output, progress, diagnostics=None, first_row=1, stop=None):
    """Evolve to each remaining output time: checkpoint, then snapshot (so a crash between loses nothing).

    With diagnostics, ``diagnostics_per_snapshot`` rows are written per snapshot interval.
    ``first_row`` is the row of the interval ending at output ``first_output`` to
    evolve to first (a run stopped inside an interval continues there).
    ``OUTDIR/checkpoint.npz`` must hold the current state of ``sim``.

    After every step that passes the Simulation's guards, and every
    diagnostics row, the run records where that good state lies
    (:class:`diskjet.interrupt.LastGoodStep`: no copy of the state).  A step
    that fails writes ``OUTDIR/failure.json``, rebuilds the last good state
    from the checkpoint by repeating the steps after it, checkpoints it and
    raises :class:`diskjet.interrupt.RunFailure`; a signal caught by ``stop``
    (a :class:`diskjet.interrupt.StopSignals`) ends the run after the step in
    progress with a checkpoint of it (:class:`diskjet.interrupt.RunInterrupted`).
    Either checkpoint continues with :func:`restart_run`.
    """
    from .interrupt import FAILURE_FILE, LastGoodStep, RunFailure, RunInterrupted, write_failure_report
    from .io.checkpoint import write_checkpoint
    from .errors import SimulationError

    time_unit = output_unit(scene, "time", sim.units)
    per = scene.run["diagnostics_per_snapshot"] if diagnostics is not None else 1
    bar = _progress(progress, float(scene.t_end.to_value(time_unit)), time_unit.to_string())
    checkpoint = outdir / CHECKPOINT_FILE
    good = LastGoodStep(sim)
    at = {"output": first_output, "row": first_row}  # the output and row being evolved to

    def show(s):
        bar.n = float(s.time.to_value(time_unit))
        rate = s.particle_updates / max(s.wall_time, 1e-9)
        bar.set_postfix_str(f"steps={s.steps_taken}, {rate:.3g} particle updates/s", refresh=False)
        bar.update(0)

    pending = []  # rows made inside the cycle in progress: written when it ends synchronised
    rows_state = [copy.deepcopy(diagnostics.state) if diagnostics is not None else None]  # at the last synchronised moment

    def synchronised():
        if diagnostics is not None:
            for row in pending:
                diagnostics.put(sim, row)
            pending.clear()
            rows_state[0] = copy.deepcopy(diagnostics.state)

    def after_step(s):
        synchronised()
        good.capture(s)  # the step passed the guards
        if bar is not None:
            show(s)
        if stop is not None:
            stop.check()

    def after_row(s):
        if not s.synchronised:
            pending.append(diagnostics.row(s))
            return
        diagnostics.write(s)
        synchronised()
        good.capture(s)  # a row resets the step range

    def bookkeeping(next_output, next_row):
        extra = {"next_output": next_output, "next_row": next_row}
        if diagnostics is not None:
            extra.update(diagnostic_rows=diagnostics.writer.n_written, diagnostic_state=diagnostics.state)
        return extra

    def after_output(k):
        write_checkpoint(sim, checkpoint, scene_text=scene.resolved_text(), extra=bookkeeping(k + 1, 1))
        good.checkpointed(sim)
        write_snapshot(writer, sim, scene)

    try:
        _evolve_outputs(sim, scene, first_output, first_row, per, after_step,
                        after_row if diagnostics is not None else None, after_output, at)
    except RunInterrupted as interrupted:
        # the step in progress was completed: its state is the checkpoint
        write_checkpoint(sim, checkpoint, scene_text=scene.resolved_text(),
                         extra=bookkeeping(at["output"], at["row"]))
        interrupted.checkpoint, interrupted.time, interrupted.steps = checkpoint, sim.time.to(time_unit), \
            sim.steps_taken
        raise
    except SimulationError as error:
        if diagnostics is not None:  # the rows of the failed cycle go with it
            pending.clear()
            diagnostics.state = rows_state[0]
        report = outdir / FAILURE_FILE
        write_failure_report(report, error, sim, lambda kind: output_unit(scene, kind, sim.units), checkpoint,
                             good, time_unit)
        if bar is not None:
            bar.close()
            bar = None
        _repeat_to_last_good(sim, scene, checkpoint, good, per, diagnostics)
        write_checkpoint(sim, checkpoint, scene_text=scene.resolved_text(), extra=bookkeeping(at["output"], at["row"]))
        raise RunFailure(error, report, checkpoint, sim.time.to(time_unit), sim.steps_taken) from error
    finally:
        if bar is not None:
            bar.close()


#: the files that make a directory hold a run
RUN_FILES = (SNAPSHOT_FILE, DIAGNOSTICS_FILE, CHECKPOINT_FILE)


def check_output_directory(outdir, overwrite=False):
    """Refuse an output directory that cannot hold a new run, before anything is computed or written.

    Parameters
    ----------
    outdir : Path
        The output directory (need not exist yet).
    overwrite : bool
        Whether another run's files in it may be replaced.

    Raises
    ------
    FileExistsError
        ``outdir`` holds a run's files (snapshots, diagnostics, checkpoint) and ``overwrite`` is False.
    NotADirectoryError
        ``outdir``, or the nearest existing folder above it, is not a directory.
    PermissionError
        That folder is not writable.
    """
    outdir = Path(outdir)
    if outdir.exists() and not outdir.is_dir():
        raise NotADirectoryError(f"output directory {str(outdir)!r} exists and is not a directory")
    present = [name for name in RUN_FILES if (outdir / name).exists()]
    if present and not overwrite:
        raise FileExistsError(f"{outdir} holds another run ({', '.join(present)} "
                              f"{'exists' if len(present) == 1 else 'exist'}); choose another output "
                              f"directory (-o), continue it with --restart {outdir}, or pass --overwrite to "
                              f"replace it")
    existing = outdir
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        raise NotADirectoryError(f"cannot create the output directory {str(outdir)!r}: {str(existing)!r} is "
                                 f"not a directory")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise PermissionError(f"cannot write the output directory {str(outdir)!r}: {str(existing)!r} is not "
                              f"writable")


@contextlib.contextmanager
def _no_signals():
    yield None


def run_scene(scene, outdir, overwrite=False, progress=True, handle_signals=True):
    """Run a loaded scene to its end time, writing ``OUTDIR/snapshots.nc`` and a checkpoint.

    Parameters
    ----------
    scene : diskjet.scenes.Scene
    outdir : str or Path
        Output directory (created if needed).
    overwrite : bool
        Replace existing output; without it a directory that holds another
        run's files (snapshots, diagnostics or checkpoint) is an error and is
        left untouched.
    progress : bool
        Show a progress bar (simulated time, steps, particle updates per second, ETA).
    handle_signals : bool
        SIGINT and SIGTERM finish the current step, write a checkpoint and
        raise :class:`diskjet.interrupt.RunInterrupted` (main thread only).

    Returns
    -------
    RunResult

    Raises
    ------
    FileExistsError, NotADirectoryError, PermissionError, ValueError
        Bad output directory or initial conditions; nothing is written.
    diskjet.interrupt.RunFailure
        A step failed a guard; the last good state is in ``OUTDIR/checkpoint.npz``
        and the diagnosis in ``OUTDIR/failure.json``.
    diskjet.interrupt.RunInterrupted
        A signal stopped the run after a step; ``OUTDIR/checkpoint.npz`` continues it.
    """
    from .allocator import return_freed_memory
    from .compile_ahead import compile_ahead
    from .interrupt import FAILURE_FILE, StopSignals
    from .io.checkpoint import write_checkpoint
    from .errors import SimulationError

    started = time.perf_counter()
    outdir = Path(outdir)
    target = outdir / SNAPSHOT_FILE
    check_output_directory(outdir, overwrite)
    _set_threads(scene)
    return_freed_memory()  # the set-up's temporaries, and each step's large work arrays, go back when freed
    compile_seconds = compile_ahead(scene.name)
    sim = scene.build()
    sim.profile.add("compile", compile_seconds)
    try:
        sim.initialise()  # densities and smoothing lengths exist from the first snapshot on
    except SimulationError as error:
        raise ValueError(f"scene {scene.name!r}: the initial conditions cannot be evolved: {error}") from error
    # room for the ids of the particles that pieces add (a mass supply) until the end
    t_end = sim.units.to_code(scene.t_end, "time", "t_end")
    n_ids = int(sim.state["ids"].max()) + 1 + sum(piece.particles_to_add(sim, t_end) for piece in sim.pieces)
    time_unit = output_unit(scene, "time", sim.units)
    command = " ".join(sys.argv) if sys.argv and sys.argv[0] else "diskjet.run_scene"
    attrs = {
        "title": scene.title,
        "source": f"diskjet {__version__}",
        "history": f"{datetime.datetime.now(datetime.timezone.utc).isoformat(timespec='seconds')}: {command}",
        "scene": scene.text + ("".join(f"\n# --set {o}" for o in scene.overrides)),
        "scene_resolved": scene.resolved_text(),
        "scene_name": scene.name,
        "unit_system": sim.units.describe(),
    }
    try:
        outdir.mkdir(parents=True, exist_ok=True)
        (outdir / "scene.toml").write_text(scene.resolved_text(), encoding="utf-8")
    except OSError as error:
        raise type(error)(f"cannot write the output directory {str(outdir)!r}: {error.strerror or error}") from None
    for name in (DIAGNOSTICS_FILE, CHECKPOINT_FILE, FAILURE_FILE):
        if overwrite and (outdir / name).exists():
            (outdir / name).unlink()  # --overwrite: no file of the previous run stays behind
    diagnostics = None
    if scene.spec.diagnostics is not None:
        diagnostics = DiagnosticsOutput(scene, sim, outdir / DIAGNOSTICS_FILE, attrs=attrs)
    try:
        with SnapshotWriter(target, n_ids, _variables(sim, scene), unit_string(time_unit), attrs,
                            overwrite=overwrite) as writer:
            extra = {"next_output": 1}
            if diagnostics is not None:
                diagnostics.write(sim)
                extra.update(diagnostic_rows=diagnostics.writer.n_written, diagnostic_state=diagnostics.state)
            write_checkpoint(sim, outdir / CHECKPOINT_FILE, scene_text=scene.resolved_text(), extra=extra)
            write_snapshot(writer, sim, scene)
            with StopSignals() if handle_signals else _no_signals() as stop:
                _continue(sim, scene, writer, outdir, 1, progress, diagnostics, stop=stop)
    finally:
        if diagnostics is not None:
            diagnostics.close(sim, time.perf_counter() - started)
    return RunResult(outdir=outdir, snapshots=target, simulation=sim, time_unit=time_unit,
                     run_seconds=time.perf_counter() - started)


def restart_run(outdir, progress=True, handle_signals=True):
    """Continue the run in ``outdir`` from its checkpoint, appending to its snapshot file.

    The continued run is bitwise identical to an uninterrupted one, whether
    the checkpoint is that of an output, of a run stopped by a signal, or the
    last good state of a failed run (which then fails again at the same step).
    Failures and signals are handled as in :func:`run_scene`.
    """
    from .allocator import return_freed_memory
    from .compile_ahead import compile_ahead
    from .interrupt import StopSignals
    from .io.checkpoint import restore
    from .io.restart import read_checkpoint_with_scene

    started = time.perf_counter()
    outdir = Path(outdir)
    return_freed_memory()
    scene, header, state, pieces = read_checkpoint_with_scene(outdir / CHECKPOINT_FILE)
    _set_threads(scene)
    compile_seconds = compile_ahead(scene.name)
    sim = restore(scene.build(), header, state, pieces)
    sim.profile.add("compile", compile_seconds)
    extra = header["extra"]
    next_output = extra["next_output"]
    diagnostics = None
    if scene.spec.diagnostics is not None:
        diagnostics = DiagnosticsOutput(scene, sim, outdir / DIAGNOSTICS_FILE, append=True,
                                        rows=extra["diagnostic_rows"], state=extra["diagnostic_state"])
    try:
        writer = SnapshotWriter.append_to(outdir / SNAPSHOT_FILE)
    except BaseException:
        if diagnostics is not None:
            diagnostics.writer.close()  # so that the run can be started again in this process
        raise
    try:
        if writer.n_written < next_output:
            write_snapshot(writer, sim, scene)  # the crash came between checkpoint and snapshot
        with StopSignals() if handle_signals else _no_signals() as stop:
            _continue(sim, scene, writer, outdir, next_output, progress, diagnostics,
                      first_row=extra.get("next_row", 1), stop=stop)
    finally:
        writer.close()
        if diagnostics is not None:
            diagnostics.close(sim, time.perf_counter() - started)
    return RunResult(outdir=outdir, snapshots=outdir / SNAPSHOT_FILE, simulation=sim,
                     time_unit=output_unit(scene, "time", sim.units), run_seconds=time.perf_counter() - started)


def _set_threads(scene):
    if scene.run["threads"] is not None:
        import numba

        numba.set_num_threads(min(scene.run["threads"], numba.config.NUMBA_NUM_THREADS))

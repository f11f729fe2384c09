"""Stopping a run safely: signals, numerical failures, the last good state and failure reports.

``diskjet run`` (:func:`diskjet.run.run_scene` and :func:`diskjet.run.restart_run`)
uses three things from here:

- :class:`StopSignals` turns SIGINT and SIGTERM into a request to stop: the
  step in progress is finished, a checkpoint of that state is written, the
  files are closed, and :class:`RunInterrupted` reaches the caller (a second
  signal stops at once; the checkpoint of the last output is then intact).
- :class:`LastGoodStep` records, after every step that passed the guards of
  :class:`diskjet.Simulation` (finite values, no time-step collapse), where
  that good state lies: its time and counters, and how many good moments
  (steps and diagnostics rows) came since the last checkpoint.  When a step
  fails, the run rebuilds the state of the last good moment from that
  checkpoint by repeating the steps after it (the run is deterministic) and
  writes it as the checkpoint, so ``OUTDIR/checkpoint.npz`` holds the state
  just before the failing step, not only the last output.  A successful run
  keeps no second copy of its state: the rebuilding costs time (at most one
  output interval) only after a failure.  :class:`LastGoodState`, an
  in-memory copy of the complete state, is the alternative for scripts that
  drive a Simulation themselves.
- :func:`write_failure_report` writes ``OUTDIR/failure.json``: the cause, the
  message, the particles concerned with their state at the failure, and where
  the last good state was checkpointed.

Exit statuses of ``diskjet run`` (:data:`EXIT_STATUSES`): 0 done, 1 an
unexpected error (a bug: please report it), 2 bad input (nothing written),
3 numerical failure (checkpoint of the last good state and a report written),
128 + signal number after SIGINT (130) or SIGTERM (143), with a checkpoint to
continue from with ``diskjet run --restart OUTDIR``.
"""
import json
import math
import signal
import sys
import threading
from pathlib import Path

import numpy as np

from .errors import SimulationError

EXIT_OK = 0
EXIT_ERROR = 1
EXIT_BAD_INPUT = 2
EXIT_NUMERICAL_FAILURE = 3

#: exit status -> meaning, for the command's help
EXIT_STATUSES = {
    EXIT_OK: "the run reached its end time",
    EXIT_ERROR: "an unexpected error (a bug; the traceback says where)",
    EXIT_BAD_INPUT: "bad input: scene, parameters, files or output directory; nothing was written",
    EXIT_NUMERICAL_FAILURE: "numerical failure (non-finite values, time-step collapse ...): the last good state "
                            "is in OUTDIR/checkpoint.npz and the diagnosis in OUTDIR/failure.json",
    128 + signal.SIGINT: "stopped by SIGINT (Ctrl-C) after finishing the step; continue with --restart OUTDIR",
    128 + signal.SIGTERM: "stopped by SIGTERM after finishing the step; continue with --restart OUTDIR",
}

FAILURE_FILE = "failure.json"

#: per-particle state arrays -> physical kind (for the failure report)
STATE_KINDS = {
    "position": "length", "velocity": "velocity", "acceleration": "acceleration", "mass": "mass",
    "density": "density", "smoothing_length": "length", "internal_energy": "specific_energy",
    "pressure": "pressure", "sound_speed": "velocity", "vsig_max": "velocity", "charge_to_mass": "charge_to_mass",
    "div_v": "frequency",
}
#: dimensionless per-particle arrays worth reporting
STATE_PLAIN = ("omega", "n_neighbours", "status", "alpha")
#: at most this many particles are listed in a report
REPORT_PARTICLES = 20


class RunInterrupted(Exception):
    """A run stopped at a signal after finishing its step and writing a checkpoint.

    Attributes
    ----------
    signum : int
        The signal (``signal.SIGINT`` or ``signal.SIGTERM``).
    status : int
        Exit status ``128 + signum``.
    checkpoint : Path or None
        The checkpoint written (set by the run).
    time : Quantity [time] or None
        Simulated time of the checkpoint.
    steps : int or None
        Steps taken when the run stopped.
    """

    def __init__(self, signum):
        self.signum = int(signum)
        self.status = 128 + self.signum
        self.checkpoint = None
        self.time = None
        self.steps = None
        super().__init__(f"stopped by {signal.Signals(self.signum).name}")

    def __str__(self):
        where = ""
        if self.checkpoint is not None:
            where = (f" at t = {self.time:.6g} after {self.steps} steps; the state is in {self.checkpoint}; "
                     f"continue with: diskjet run --restart {self.checkpoint.parent}")
        return f"stopped by {signal.Signals(self.signum).name}{where}"


class RunFailure(SimulationError):
    """A run stopped because a step failed a guard; the last good state and a report were written.

    Attributes
    ----------
    ids, cause
        As for :class:`diskjet.SimulationError` (the particles concerned, the short cause).
    report : Path
        ``OUTDIR/failure.json``.
    checkpoint : Path
        The checkpoint of the last good state.
    checkpoint_time : Quantity [time]
        Simulated time of that state.
    """

    status = EXIT_NUMERICAL_FAILURE

    def __init__(self, error, report, checkpoint, checkpoint_time, checkpoint_steps):
        self.report = Path(report)
        self.checkpoint = Path(checkpoint)
        self.checkpoint_time = checkpoint_time
        self.checkpoint_steps = checkpoint_steps
        message = (f"{error}\nThe last good state (t = {checkpoint_time:.6g}, step {checkpoint_steps}) is in "
                   f"{self.checkpoint}; the particles concerned and their state are in {self.report}.")
        super().__init__(message, ids=error.ids, cause=error.cause)


class StopSignals:
    """Context manager: SIGINT and SIGTERM ask the run to stop after the current step.

    Inside the ``with`` block the first signal only sets :attr:`received`
    (and says so on stderr); :meth:`check`, called after every step, then
    raises :class:`RunInterrupted`.  A second signal raises
    ``KeyboardInterrupt`` at once.  Outside the main thread (where Python
    cannot install handlers) it does nothing.  The previous handlers are put
    back on exit.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self):
        self.received = None
        self._previous = {}

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            for signum in self.SIGNALS:
                self._previous[signum] = signal.signal(signum, self._handle)
        return self

    def __exit__(self, *exc):
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)
        self._previous = {}
        return False

    def _handle(self, signum, frame):
        if self.received is not None:
            raise KeyboardInterrupt(f"second signal ({signal.Signals(signum).name}): stopping at once")
        self.received = signum
        sys.stderr.write(f"\ndiskjet: {signal.Signals(signum).name} received: finishing the current step, then "
                         f"writing a checkpoint (send it again to stop at once)\n")
        sys.stderr.flush()

    def check(self):
        """Raise :class:`RunInterrupted` if a signal came."""
        if self.received is not None:
            raise RunInterrupted(self.received)


class LastGoodStep:
    """Where the last good state of a run lies: its time and counters, and the good moments since the last checkpoint.

    A *good moment* is the end of a step that passed the guards, or a
    diagnostics row (which resets the Simulation's step range).  The run
    calls :meth:`capture` at each and :meth:`checkpointed` after each
    checkpoint it writes; after a failure, repeating the run from that
    checkpoint to its :attr:`moments`-th good moment gives the last good
    state bit for bit (:func:`diskjet.run.run_scene`).  Nothing per particle
    is kept.

    Parameters
    ----------
    sim : diskjet.Simulation
        Its state is the one just checkpointed.

    Attributes
    ----------
    moments : int
        Good moments since the last checkpoint (0: the checkpoint is the last good state).
    time_code : float
        Simulated time of the last good state [code time].
    steps : int
        Steps taken by then.
    particle_updates : int
        Particle updates by then.
    wall_time : float
        Wall-clock seconds of stepping by then [s].
    """

    def __init__(self, sim):
        self.moments = 0
        self._record(sim)

    def _record(self, sim):
        self.time_code = sim.time_code
        self.steps = sim.steps_taken
        self.particle_updates = sim.particle_updates
        self.wall_time = sim.wall_time

    def capture(self, sim):
        """A good moment of ``sim`` (call only when its last step passed the guards)."""
        self.moments += 1
        self._record(sim)

    def checkpointed(self, sim):
        """``sim``'s current state was just written as the checkpoint the run continues from."""
        self.moments = 0
        self._record(sim)

    def matches(self, sim):
        """Whether ``sim`` has the time and step count of the last good state (a repeated run must)."""
        return (sim.time_code == self.time_code and sim.steps_taken == self.steps
                and sim.particle_updates == self.particle_updates)


class LastGoodState:
    """An in-memory copy of a Simulation's complete state, refreshed after every good step.

    It holds what a checkpoint holds: every per-particle array, each piece's
    :meth:`checkpoint_state`, and the Simulation's scalar bookkeeping (time,
    next step, counters).  The buffers are reused while the particle number
    stays the same, so a capture is a copy, not an allocation.

    Parameters
    ----------
    sim : diskjet.Simulation
        Captured at once.
    """

    def __init__(self, sim):
        self._arrays = {}
        self._pieces = []
        self._scalars = {}
        self.capture(sim)

    def capture(self, sim):
        """Copy the current state of ``sim`` (call only when it passed the guards)."""
        arrays = {}
        for name, values in sim.state.items():
            kept = self._arrays.get(name)
            if kept is not None and kept.shape == values.shape and kept.dtype == values.dtype:
                np.copyto(kept, values)
            else:
                kept = values.copy()
            arrays[name] = kept
        self._arrays = arrays
        self._pieces = [{key: np.array(value, copy=True) for key, value in piece.checkpoint_state(sim).items()}
                        for piece in sim.pieces]
        # what a checkpoint header holds: time, next step, counters, step range
        self._scalars = {"time": sim.time_code, "dt_next": sim.integrator.next_step(),
                         "initialised": sim.initialised, "steps_taken": sim.steps_taken,
                         "particle_updates": sim.particle_updates, "wall_time": sim.wall_time,
                         "step_range": list(sim.step_range), "next_id": sim.next_id}
        self.time_code = sim.time_code
        self.steps = sim.steps_taken

    def restore(self, sim):
        """Put the copy back into ``sim`` (which may have been left half-way through a failed step)."""
        sim.replace_state({name: values.copy() for name, values in self._arrays.items()})
        sim.restore_progress(**self._scalars)
        for piece, values in zip(sim.pieces, self._pieces):
            piece.restore_state(sim, {key: value.copy() for key, value in values.items()})


def _plain(value):
    # JSON numbers, with non-finite values spelt out (JSON has no NaN or Infinity)
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, list):
        return [_plain(v) for v in value]
    if isinstance(value, (float, np.floating)):
        value = float(value)
        return value if math.isfinite(value) else str(value)
    if isinstance(value, (np.integer,)):
        return int(value)
    return value


def particle_report(sim, ids, units_for, limit=REPORT_PARTICLES):
    """State of the particles with the given ids, as JSON-ready dicts in physical units.

    Parameters
    ----------
    sim : diskjet.Simulation
        In the state of the failure (arrays may hold NaN or inf).
    ids : array_like of int
        Stable ids of the particles concerned.
    units_for : callable
        ``units_for(kind) -> astropy unit`` in which to write a physical kind.
    limit : int
        Most particles listed.

    Returns
    -------
    list of dict
        One dict per particle: ``id`` and each state array as ``[value, unit]``.
    """
    s = sim.state
    ids = np.asarray(ids, dtype=np.int64)[:limit]
    rows = np.nonzero(np.isin(s["ids"], ids))[0]
    out = []
    for k in rows:
        entry = {"id": int(s["ids"][k])}
        for name, kind in STATE_KINDS.items():
            if name in s:
                unit = units_for(kind)
                value = sim.units.to_physical(np.asarray(s[name][k], dtype=np.float64), kind).to_value(unit)
                entry[name] = [_plain(np.asarray(value)), unit.to_string()]
        for name in STATE_PLAIN:
            if name in s:
                entry[name] = _plain(np.asarray(s[name][k]))
        out.append(entry)
    return out


def write_failure_report(path, error, sim, units_for, checkpoint, good, time_unit, command=None):
    """Write ``failure.json``: what failed, for which particles, and where the last good state is.

    Parameters
    ----------
    path : Path
        The report file (``OUTDIR/failure.json``).
    error : diskjet.SimulationError
        The failure.
    sim : diskjet.Simulation
        In the state of the failure (before the last good state is put back).
    units_for : callable
        ``units_for(kind) -> astropy unit`` for the particle state.
    checkpoint : Path
        Where the last good state was (or will be) written.
    good : LastGoodStep or LastGoodState
        Where the last good state lies (its ``time_code`` and ``steps``).
    time_unit : astropy unit
        Unit of the times in the report.
    command : str, optional
        The command that continues the run.

    Returns
    -------
    dict
        The report as written.
    """
    path = Path(path)
    to_time = float(sim.units.unit("time").to(time_unit))
    report = {
        "status": EXIT_NUMERICAL_FAILURE,
        "cause": error.cause or "unknown",
        "message": str(error),
        "time": [_plain(sim.time_code * to_time), time_unit.to_string()],
        "steps_taken": int(sim.steps_taken),
        "n_particles_concerned": int(np.asarray(error.ids).size),
        "particles": particle_report(sim, error.ids, units_for),
        "last_good_state": {
            "checkpoint": str(checkpoint),
            "time": [_plain(good.time_code * to_time), time_unit.to_string()],
            "steps_taken": int(good.steps),
            "what": "the complete state after the last step that passed every guard (rebuilt from the "
                    "last checkpoint by repeating the steps after it: the run is deterministic)",
        },
        "restart": command or f"diskjet run --restart {path.parent}",
        "restart_note": "a restart repeats the failing step exactly (the run is deterministic): use it to "
                        "look at the failure; to get past it, change the scene (e.g. a smaller run.courant) "
                        "and run it anew",
    }
    # one line per particle keeps the file short enough to read
    head = json.dumps({k: v for k, v in report.items() if k != "particles"}, indent=2)[:-2]
    rows = ",\n".join("    " + json.dumps(p) for p in report["particles"])
    text = head + ',\n  "particles": [\n' + rows + ("\n" if rows else "") + "  ]\n}\n"
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    tmp.replace(path)
    return report

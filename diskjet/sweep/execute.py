"""Running a sweep on ``dask.distributed``: one task per run, each writing its own run directory.

With no scheduler a :class:`distributed.LocalCluster` is started on this
machine: one worker process per core, one thread each, and one Numba thread
per run, so the runs do not oversubscribe the cores.  With a scheduler address
the runs go to an existing cluster (``dask scheduler`` / ``dask worker``
processes, or dask-jobqueue on a batch system); the sweep directory must then
be on a file system the workers share with this machine.

A run that raises is recorded as failed (parameters, error and traceback in
its ``run.json``) and the others go on; a worker that dies (killed, out of
memory) has its run given to another worker by the scheduler, which continues
it from its last checkpoint.  :func:`resume_sweep` runs what is missing or
failed and never touches a finished run.
"""
import logging
import os
import socket
import time
import traceback
import uuid
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from pathlib import Path

from .layout import (COMPLETE, FAILED, RUNNING, check_new_sweep_dir, create_sweep_dir, read_manifest, read_record,
                     write_json)
from .spec import SweepRun


def _continue_or_start(scene, run_dir):
    """Continue a run interrupted in ``run_dir`` from its checkpoint, else start it afresh.

    Returns the :class:`diskjet.run.RunResult`, what happened (``"started"``,
    ``"continued"`` or ``"restarted: <why the checkpoint could not be used>"``)
    and, for a checkpoint that could not be continued, the traceback of why
    (else None).
    """
    from ..run import CHECKPOINT_FILE, restart_run, run_scene

    how, why = "started", None
    scene_file = run_dir / "scene.toml"
    if (run_dir / CHECKPOINT_FILE).exists() and scene_file.exists():
        if scene_file.read_text(encoding="utf-8") == scene.resolved_text():
            try:
                return restart_run(run_dir, progress=False), "continued", None
            except Exception as error:  # e.g. an output file torn by the kill: the run starts again
                how = f"restarted: the checkpoint could not be continued ({type(error).__name__}: {error})"
                why = traceback.format_exc()
        else:
            how = "restarted: the run directory holds another scene"
    # only unfinished output of this same run is replaced here (finished runs never reach this point)
    return run_scene(scene, run_dir, overwrite=True, progress=False), how, why


def run_task(sweep_dir, base_text, base_source, run):
    """Do one run of a sweep (the Dask task); returns its summary, also written to ``RUN/run.json``.

    Parameters
    ----------
    sweep_dir : str
        The sweep directory.
    base_text, base_source : str
        The base scene file and where it came from.
    run : dict
        A :class:`SweepRun` as a dict.

    Returns
    -------
    dict
        ``status`` (``"complete"`` or ``"failed"``), ``name``, ``index``, ``values``,
        ``seed``, ``host``, ``pid``, ``attempt``, ``wall_s`` [s], and ``how``
        (started, continued or restarted), ``steps``, ``n_particles`` and ``t_end``
        when complete (with ``continue_traceback`` when a checkpoint could not
        be continued), or ``error`` and ``traceback`` when failed.
        Exceptions of the run are caught here, so that one bad run does not stop the sweep.
    """
    import tomllib

    from ..scenes import scene_from_document

    run = SweepRun(**run) if isinstance(run, dict) else run
    run_dir = Path(sweep_dir) / run.name
    record = read_record(run_dir)
    if record is not None and record.get("status") == COMPLETE:
        return dict(record, skipped=True)  # finished already: never recomputed or overwritten
    info = {"name": run.name, "index": run.index, "values": run.values, "labels": run.labels, "seed": run.seed,
            "overrides": list(run.overrides), "host": socket.gethostname(), "pid": os.getpid(),
            "attempt": (record or {}).get("attempt", 0) + 1}
    started = time.time()
    run_dir.mkdir(parents=True, exist_ok=True)
    write_json(run_dir / "run.json", dict(info, status=RUNNING, started=started))
    try:
        scene = scene_from_document(tomllib.loads(base_text), text=base_text, source=base_source,
                                    overrides=list(run.overrides))
        result, how, why = _continue_or_start(scene, run_dir)
        sim = result.simulation
        summary = dict(info, status=COMPLETE, how=how, steps=int(sim.steps_taken), n_particles=int(sim.n),
                       t_end=f"{sim.time.to(result.time_unit):.6g}", wall_s=time.time() - started)
        if why is not None:
            summary["continue_traceback"] = why
    except Exception as error:
        summary = dict(info, status=FAILED, error=f"{type(error).__name__}: {error}",
                       traceback=traceback.format_exc(), wall_s=time.time() - started)
        if _is_stop_request(error):  # Ctrl-C or SIGTERM of a serial sweep: stop the sweep, not only this run
            write_json(run_dir / "run.json", dict(summary, status="interrupted"))
            raise
    write_json(run_dir / "run.json", summary)
    return summary


def _is_stop_request(error):
    """Whether ``error`` is a run stopped by a signal (it left a checkpoint to continue from)."""
    from ..interrupt import RunInterrupted

    return isinstance(error, RunInterrupted)


@dataclass
class SweepReport:
    """What a sweep (or its resumption) ended with.

    Attributes
    ----------
    outdir : Path
    summaries : dict
        Run name -> summary (see :func:`run_task`), for every run of the sweep.
    submitted : list of str
        The runs done by this call (the others were complete already).
    wall_s : float
        Wall-clock time of this call [s].
    dashboard : str or None
        The Dask dashboard address, when there was one.
    """

    outdir: Path
    summaries: dict
    submitted: list
    wall_s: float = 0.0
    dashboard: str = None
    workers: int = 0

    @property
    def failed(self):
        """Summaries of the runs that failed."""
        return [s for s in self.summaries.values() if s.get("status") != COMPLETE]

    @property
    def complete(self):
        """Whether every run of the sweep is complete."""
        return not self.failed

    def describe(self):
        """A few lines for people: counts, then each failed run with its parameters and error."""
        done = sum(s.get("status") == COMPLETE for s in self.summaries.values())
        lines = [f"{len(self.summaries)} runs: {done} complete, {len(self.failed)} failed; "
                 f"{len(self.submitted)} run by this call in {self.wall_s:.1f} s; wrote {self.outdir}"]
        for s in self.failed:
            labels = s.get("labels", {})
            params = ", ".join([f"{k}={labels.get(k, repr(v))}" for k, v in s.get("values", {}).items()]
                               + ([f"seed={s['seed']}"] if s.get("seed") is not None else []))
            lines.append(f"  {s['name']} failed ({params}): {s.get('error', s.get('status'))}"
                         f" [{self.outdir / s['name'] / 'run.json'}]")
        if self.failed:
            lines.append(f"run what failed again with: diskjet sweep --resume {self.outdir}")
        return "\n".join(lines)


def _threads_per_run(sweep):
    """Numba threads of the sweep's runs (``run.threads``; the sweep file sets 1 unless told otherwise)."""
    return max(int(sweep.scene(run).run["threads"] or 1) for run in sweep.runs) if sweep.runs else 1


def cores():
    """Cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def local_cluster(workers=None, threads_per_run=1, **kwargs):
    """A :class:`distributed.LocalCluster` for sweeps: one single-threaded worker process per core.

    Parameters
    ----------
    workers : int, optional
        Worker processes (default: cores // threads_per_run, at least 1).
    threads_per_run : int
        Numba threads of each run; ``NUMBA_NUM_THREADS`` of the workers.
    **kwargs
        Passed to :class:`distributed.LocalCluster`.
    """
    from distributed import LocalCluster

    n = workers if workers is not None else max(1, cores() // threads_per_run)
    if n < 1:
        raise ValueError(f"--workers must be at least 1, got {n}")
    threads = str(threads_per_run)
    options = dict(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0",
                   silence_logs=logging.ERROR,
                   env={"NUMBA_NUM_THREADS": threads, "OMP_NUM_THREADS": threads, "MKL_NUM_THREADS": threads,
                        "OPENBLAS_NUM_THREADS": threads})
    options.update(kwargs)
    return LocalCluster(**options)


@contextmanager
def connect(scheduler=None, workers=None, threads_per_run=1, log=None):
    """A Dask client: on a new LocalCluster, or on the scheduler at ``scheduler`` (``tcp://host:port``).

    With a scheduler, ``workers`` is how many workers to wait for (without a time
    limit: batch jobs may queue) before the runs are submitted.
    """
    from distributed import Client

    if scheduler is None:
        with local_cluster(workers, threads_per_run) as cluster, Client(cluster) as client:
            yield client
        return
    try:
        client = Client(scheduler, timeout="20s")
    except (OSError, TimeoutError) as error:
        raise ConnectionError(f"could not reach the Dask scheduler at {scheduler!r} ({error}); start one with "
                              f"'dask scheduler' and pass the address it prints") from None
    try:
        if workers and len(client.nthreads()) < workers:
            if log is not None:
                log(f"waiting for {workers} workers at {scheduler} ...")
            client.wait_for_workers(workers)
        yield client
    finally:
        client.close()


def dashboard_link(client):
    """The dashboard address of the client's scheduler, or None when it serves none."""
    try:
        services = client.scheduler_info().get("services", {})
    except Exception:
        return None
    return client.dashboard_link if "dashboard" in services else None


def _progress(total, enabled):
    from tqdm.auto import tqdm

    return tqdm(total=total, unit="run", disable=not enabled, dynamic_ncols=True,
                bar_format="{l_bar}{bar}| {n}/{total} runs [{elapsed}<{remaining}{postfix}]")


def _failure(run, error):
    return {"name": run.name, "index": run.index, "values": run.values, "labels": run.labels, "seed": run.seed,
            "overrides": list(run.overrides), "status": FAILED, "error": f"{type(error).__name__}: {error}",
            "traceback": "".join(traceback.format_exception(error))}


def _record_failure(outdir, run, summary):
    run_dir = Path(outdir) / run.name
    record = read_record(run_dir)
    if record is not None and record.get("status") == COMPLETE:
        return record  # finished after all (a late worker): keep it
    write_json(run_dir / "run.json", summary)
    return summary


def _run_serially(sweep, outdir, todo, bar, summaries):
    for run in todo:
        bar.set_postfix_str(f"running {run.name}", refresh=True)
        summary = run_task(str(outdir), sweep.base_text, sweep.base_source, asdict(run))
        summaries[run.name] = summary
        if summary["status"] != COMPLETE:
            bar.write(f"{run.name} failed ({run.describe()}): {summary['error']}")
        bar.update(1)


def _running(client, keys):
    """How many of ``keys`` are executing: the scheduler's tasks per worker, at most its threads each."""
    try:
        threads = client.nthreads()
        return sum(min(sum(k in keys for k in ks), threads.get(w, 1)) for w, ks in client.processing().items())
    except Exception:  # the scheduler is busy or gone: the bar just shows no number
        return "?"


def _run_on_dask(sweep, outdir, todo, client, bar, summaries, poll=0.5):
    tag = uuid.uuid4().hex[:8]
    remaining = {}
    for run in todo:
        future = client.submit(run_task, str(outdir), sweep.base_text, sweep.base_source, asdict(run),
                               key=f"diskjet-{run.name}-{tag}", pure=False)
        remaining[future] = run
    keys = {f.key for f in remaining}
    done = failed = 0
    try:
        while remaining:
            for future in [f for f in remaining if f.done()]:
                run = remaining.pop(future)
                try:
                    summary = future.result()
                except Exception as error:  # the worker died too often, or the task was lost
                    summary = _record_failure(outdir, run, _failure(run, error))
                summaries[run.name] = summary
                if summary.get("status") == COMPLETE:
                    done += 1
                else:
                    failed += 1
                    bar.write(f"{run.name} failed ({run.describe()}): {summary.get('error')}")
                bar.update(1)
            bar.set_postfix_str(f"done={done}, running={_running(client, keys)}, failed={failed}", refresh=True)
            if remaining:
                time.sleep(poll)
    except BaseException:
        client.cancel(list(remaining))  # runs left "running" on disk are continued by --resume
        raise


def execute(sweep, outdir, todo, *, scheduler=None, workers=None, client=None, serial=False, progress=True,
            log=print, prepare=None):
    """Do the runs ``todo`` of ``sweep`` in ``outdir`` and return a :class:`SweepReport` for the whole sweep.

    ``prepare()``, when given, is called once the workers are reachable, before
    anything is read from ``outdir`` (a new sweep writes its directory then).
    """
    started = time.time()
    outdir = Path(outdir)
    if client is not None or serial or not todo:  # nothing to start (a resumed sweep may have nothing left)
        return _execute(sweep, outdir, todo, client, serial, progress, prepare, started)
    with connect(scheduler, workers, _threads_per_run(sweep), log) as own:
        if log is not None and todo:
            where = scheduler or "a local cluster"
            link = dashboard_link(own)
            log(f"{len(todo)} runs on {where} with {len(own.nthreads())} workers"
                + (f"; Dask dashboard: {link}" if link else ""))
        return _execute(sweep, outdir, todo, own, False, progress, prepare, started)


def _execute(sweep, outdir, todo, client, serial, progress, prepare, started):
    """The runs ``todo`` on ``client`` (or here, ``serial``), with the records of the others."""
    if prepare is not None:
        prepare()
    summaries = {}
    for run in sweep.runs:
        record = read_record(outdir / run.name)
        summaries[run.name] = record if record is not None else {"name": run.name, "status": "missing",
                                                                   "values": run.values, "labels": run.labels,
                                                                   "seed": run.seed}
    report = SweepReport(outdir=outdir, summaries=summaries, submitted=[r.name for r in todo])
    if todo:
        with _progress(len(todo), progress) as bar:
            if serial:
                _run_serially(sweep, outdir, todo, bar, summaries)
            else:
                report.dashboard = dashboard_link(client)
                report.workers = len(client.nthreads())
                _run_on_dask(sweep, outdir, todo, client, bar, summaries)
    report.wall_s = time.time() - started
    return report


def run_sweep(sweep, outdir, **options):
    """Start a sweep in a new directory ``outdir`` and do every run.

    Parameters
    ----------
    sweep : Sweep
        From :func:`diskjet.sweep.load_sweep`.
    outdir : str or Path
        A new (or empty) directory; an existing sweep there is refused (use :func:`resume_sweep`).
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:port``); default: a new LocalCluster.
    workers : int, optional
        Worker processes of the LocalCluster (default: one per core), or with ``scheduler``
        the number of workers to wait for.
    client : distributed.Client, optional
        Use this client instead (its cluster is left running).
    serial : bool
        Do the runs one after another in this process, without Dask.
    progress : bool
        Show a progress bar over the runs.

    Returns
    -------
    SweepReport
    """
    outdir = check_new_sweep_dir(outdir)  # refused before any cluster starts; written once the workers are there
    return execute(sweep, outdir, list(sweep.runs), prepare=lambda: create_sweep_dir(sweep, outdir), **options)


def resume_sweep(outdir, **options):
    """Do the runs of the sweep in ``outdir`` that are missing, failed or were interrupted.

    Finished runs are neither recomputed nor overwritten.  Options as :func:`run_sweep`.
    """
    outdir = Path(outdir)
    sweep = read_manifest(outdir)
    todo = [run for run in sweep.runs if (read_record(outdir / run.name) or {}).get("status") != COMPLETE]
    return execute(sweep, outdir, todo, **options)


__all__ = ["run_sweep", "resume_sweep", "run_task", "SweepReport", "local_cluster", "connect"]

"""The sweep directory on disk: manifest, the sweep file as given, one directory per run with its record.

::

    OUTDIR/
        sweep.json          the expanded sweep (every run's overrides): resume and open_sweep read it
        sweep.toml          the sweep file as written
        run-0000/
            scene.toml  snapshots.nc  diagnostics.nc  checkpoint.npz   (diskjet.run.run_scene)
            run.json        status ("running", "complete", "failed"), parameters, summary or error

``run.json`` is replaced atomically, so a reader sees either the old or the new
record; a run is finished only when its record says ``"complete"``, which is
written after ``run_scene`` has returned.
"""
import json
import os
import tempfile
from pathlib import Path

from .spec import Sweep

MANIFEST_FILE = "sweep.json"
SWEEP_FILE = "sweep.toml"
RUN_RECORD = "run.json"
COMPLETE, FAILED, RUNNING = "complete", "failed", "running"


def write_json(path, data):
    """Write ``data`` as JSON to ``path`` atomically (a temporary file in the same directory, then rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as handle:
            json.dump(data, handle, indent=1)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def read_record(run_dir):
    """The ``run.json`` record of a run directory, or None when there is none (or it cannot be read)."""
    path = Path(run_dir) / RUN_RECORD
    try:
        return json.loads(path.read_text())
    except (FileNotFoundError, json.JSONDecodeError):
        return None


def run_status(run_dir):
    """``"complete"``, ``"failed"``, ``"running"`` (or interrupted) or ``"missing"``."""
    record = read_record(run_dir)
    return "missing" if record is None else record.get("status", "missing")


def read_manifest(outdir):
    """The :class:`Sweep` stored in a sweep directory."""
    outdir = Path(outdir)
    path = outdir / MANIFEST_FILE
    if not path.is_file():
        what = "does not exist" if not outdir.exists() else f"holds no {MANIFEST_FILE}"
        raise FileNotFoundError(f"{str(outdir)!r} {what}: expected a sweep directory written by 'diskjet sweep'")
    return Sweep.from_dict(json.loads(path.read_text()))


def check_new_sweep_dir(outdir):
    """Refuse an output directory that exists and is not empty (a sweep there is continued with --resume)."""
    outdir = Path(outdir)
    if outdir.exists() and not outdir.is_dir():
        raise NotADirectoryError(f"{outdir} exists and is not a directory; choose another output directory (-o)")
    if outdir.exists() and any(outdir.iterdir()):
        if (outdir / MANIFEST_FILE).exists():
            raise FileExistsError(f"{outdir} holds a sweep already; continue it with 'diskjet sweep --resume "
                                  f"{outdir}' or choose another output directory (-o)")
        raise FileExistsError(f"{outdir} exists and is not empty; choose another output directory (-o)")
    return outdir


def create_sweep_dir(sweep, outdir):
    """Make a new sweep directory (manifest and sweep file); an existing non-empty directory is refused."""
    outdir = check_new_sweep_dir(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    (outdir / SWEEP_FILE).write_text(sweep.text)
    write_json(outdir / MANIFEST_FILE, sweep.to_dict())
    return outdir

"""Parameter sweeps: a sweep file, runs as Dask tasks, and one xarray Dataset of the results.

- :func:`load_sweep` reads a sweep file (:mod:`diskjet.sweep.spec` describes it);
- :func:`run_sweep` / :func:`resume_sweep` do its runs on ``dask.distributed``
  (:mod:`diskjet.sweep.execute`), each into its own run directory;
- :func:`open_sweep` combines the runs' diagnostics into one lazy Dataset with
  the swept parameters as dimensions (:mod:`diskjet.sweep.combine`).

The command line is ``diskjet sweep SWEEP.toml -o OUTDIR`` and
``diskjet sweep --resume OUTDIR``.
"""
from .combine import open_sweep
from .execute import SweepReport, resume_sweep, run_sweep
from .layout import read_manifest, run_status
from .spec import Sweep, SweepRun, SweptParameter, load_sweep, parse_sweep

__all__ = ["load_sweep", "parse_sweep", "run_sweep", "resume_sweep", "open_sweep", "read_manifest", "run_status",
           "Sweep", "SweepRun", "SweptParameter", "SweepReport"]

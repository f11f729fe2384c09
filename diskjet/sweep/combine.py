"""Combining a sweep's runs into one lazy :class:`xarray.Dataset`."""
from pathlib import Path

import numpy as np

from .layout import COMPLETE, read_manifest, read_record

DIAGNOSTICS_FILE = "diagnostics.nc"


def _open_run(path):
    import xarray as xr

    # lazily, as dask arrays; times stay floats in their units (yr, s), like diskjet.open_run
    return xr.open_dataset(path, chunks={}, decode_times=False, decode_timedelta=False)


def _missing_like(template):
    """A run's Dataset of NaN shaped like ``template`` (lazy), for a run that is not complete."""
    import xarray as xr

    out = template.copy()
    for name, var in template.data_vars.items():
        out[name] = xr.full_like(var, np.nan, dtype=np.float64)
    return out


def _coordinate(sweep, name, values, dims):
    import xarray as xr

    p = sweep.parameter(name)
    return xr.Variable(dims, np.asarray(values), attrs={"units": p.unit, "long_name": p.doc,
                                                        "sweep_key": p.key})


def coordinate_names(sweep, template):
    """Swept parameter -> its name in the Dataset: the parameter's name, or ``parameter_NAME``
    where a run's file already has a variable or dimension of that name (``aspect_ratio``)."""
    taken = set(template.variables) | set(template.dims) | {"run", "run_name", "seed"}
    return {p.name: (f"parameter_{p.name}" if p.name in taken else p.name) for p in sweep.parameters}


def open_sweep(outdir, missing="error"):
    """The diagnostics of every run of a sweep as one :class:`xarray.Dataset`, read lazily.

    Parameters
    ----------
    outdir : str or Path
        A sweep directory written by ``diskjet sweep`` (or :func:`diskjet.sweep.run_sweep`).
    missing : {"error", "nan"}
        What to do about runs that are not complete: raise (naming them), or fill
        them with NaN.

    Returns
    -------
    xarray.Dataset
        For a product sweep the swept parameters are dimensions (in the order of
        the sweep file) in front of each run's own (``time``, ``radius`` ...); for a
        zip the runs are along a ``run`` dimension with the parameters as
        coordinates on it.  Parameter coordinates carry ``units`` (astropy
        spelling, ``""`` for plain numbers) and ``long_name``; ``seed`` and
        ``run_name`` are coordinates too.  Every variable the diagnostics files
        hold is there, with its ``units``; the data are dask arrays read from the
        per-run files when computed.
    """
    import xarray as xr

    if missing not in ("error", "nan"):
        raise ValueError(f"open_sweep: missing must be \"error\" or \"nan\", got {missing!r}")
    outdir = Path(outdir)
    sweep = read_manifest(outdir)
    paths = [outdir / run.name / DIAGNOSTICS_FILE for run in sweep.runs]
    done = [(read_record(outdir / run.name) or {}).get("status") == COMPLETE and path.is_file()
            for run, path in zip(sweep.runs, paths)]
    finished = [(read_record(outdir / run.name) or {}).get("status") == COMPLETE for run in sweep.runs]
    if any(finished) and not any(done):
        raise FileNotFoundError(f"open_sweep: the runs in {outdir} wrote no {DIAGNOSTICS_FILE} (scene "
                                f"{sweep.scene_name!r} has no diagnostics time series); open each run's snapshots "
                                f"with diskjet.open_snapshots(OUTDIR / 'run-0000' / 'snapshots.nc')")
    if not any(done):
        raise FileNotFoundError(f"open_sweep: no run of the sweep in {outdir} is complete "
                                f"(run it with 'diskjet sweep --resume {outdir}')")
    absent = [run.name for run, ok in zip(sweep.runs, done) if not ok]
    if absent and missing == "error":
        raise FileNotFoundError(f"open_sweep: {len(absent)} of {len(sweep.runs)} runs in {outdir} are not complete "
                                f"({', '.join(absent[:8])}{' ...' if len(absent) > 8 else ''}); finish them with "
                                f"'diskjet sweep --resume {outdir}', or pass missing=\"nan\"")
    opened = {i: _open_run(path) for i, (path, ok) in enumerate(zip(paths, done)) if ok}
    template = next(iter(opened.values()))
    datasets = [opened[i] if i in opened else _missing_like(template) for i in range(len(sweep.runs))]
    options = dict(data_vars="all", coords="minimal", compat="override", join="outer",
                   combine_attrs="drop_conflicts")
    seeds = np.array([-1 if r.seed is None else r.seed for r in sweep.runs])
    names = np.array([r.name for r in sweep.runs])
    rename = coordinate_names(sweep, template)
    if sweep.is_grid:
        dims = [rename[g[0]] for g in sweep.groups]
        shape = sweep.shape
        nested = np.empty(shape, dtype=object)
        for i, ds in enumerate(datasets):
            nested[np.unravel_index(i, shape)] = ds
        ds = xr.combine_nested(nested.tolist(), concat_dim=dims, **options).transpose(*dims, ...)
        coords = {rename[g[0]]: _coordinate(sweep, g[0], sweep.parameter(g[0]).values, (rename[g[0]],))
                  for g in sweep.groups}
        coords["run_name"] = (dims, names.reshape(shape))
        if sweep.seeds["mode"] != "none":
            coords["seed"] = (dims, seeds.reshape(shape))
    else:
        ds = xr.concat(datasets, dim="run", **options)
        coords = {"run": ("run", np.arange(len(sweep.runs)))}
        for p in sweep.parameters:
            coords[rename[p.name]] = _coordinate(sweep, p.name, [r.values[p.name] for r in sweep.runs], ("run",))
        coords["run_name"] = ("run", names)
        if sweep.seeds["mode"] != "none":
            coords["seed"] = ("run", seeds)
    ds = ds.assign_coords(coords)
    if "seed" in ds.coords:
        ds["seed"].attrs.update(units="", long_name=f"seed of the run (scene parameter {sweep.seeds['parameter']})")
    ds["run_name"].attrs.update(long_name="run directory inside the sweep directory")
    ds.attrs.update(sweep_title=sweep.title, sweep_file=sweep.text, sweep_source=sweep.source,
                    sweep_combine=str([list(g) for g in sweep.groups]), sweep_fixed="\n".join(sweep.fixed),
                    scene_name=sweep.scene_name)
    if absent:
        ds.attrs["sweep_missing_runs"] = ", ".join(absent)
    return ds

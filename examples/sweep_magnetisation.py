"""Jet mass flux against magnetisation and disk mass: a sweep on Dask workers, combined in xarray.

Runs the sweep of ``sweep_magnetisation.toml`` (4 magnetisations x 3 disk masses
of the accretion-disk scene) on a local Dask cluster, or continues it when the
output directory holds it already, then plots the mean outflow rate through
both jet planes over the second half of each run::

    python examples/sweep_magnetisation.py [OUTDIR] [--workers N] [--scheduler tcp://host:8786]

``DISKJET_EXAMPLE_SIZE=small`` makes it a 2 x 2 sweep of 300-particle disks
over 0.5 yr (about a minute on two cores; the numbers are then only a check
that everything runs).  Writes ``OUTDIR/sweep_magnetisation.png``.
"""
import argparse
import os
import tomllib
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only, no display needed
import matplotlib.pyplot as plt  # noqa: E402

import diskjet  # noqa: E402
from diskjet.sweep import parse_sweep, resume_sweep, run_sweep  # noqa: E402

SWEEP_FILE = Path(__file__).with_suffix(".toml")


def sweep_document(size):
    """The sweep file as a dict; ``size="small"`` shrinks it for a quick check."""
    text = SWEEP_FILE.read_text()
    document = tomllib.loads(text)
    if size == "small":
        document["set"].update({"n_particles": 300, "run": {"t_end": "0.5 yr", "n_snapshots": 2,
                                                            "diagnostics_per_snapshot": 4}})
        document["vary"]["magnetisation"] = {"values": [1.0, 4.0]}
        document["vary"]["disk_mass"] = {"values": ["0.003 solMass", "0.03 solMass"]}
        text += "\n# DISKJET_EXAMPLE_SIZE=small: 300 particles, 0.5 yr, magnetisation [1, 4], disk mass [0.003, 0.03]\n"
    elif size not in ("", "full"):
        raise ValueError(f"DISKJET_EXAMPLE_SIZE must be 'small' or unset, got {size!r}")
    return document, text


def jet_mass_flux(ds):
    """Mean outflow rate through both jet planes over the second half of each run (in the files' unit)."""
    rate = ds.outflow_rate_north + ds.outflow_rate_south
    late = ds.time >= 0.5 * float(ds.time.max())
    out = rate.where(late).mean("time").compute()
    out.attrs = {"units": ds.outflow_rate_north.attrs.get("units", ""), "long_name": "jet mass flux, north + south"}
    return out


def plot(flux, ds, path):
    """Flux against magnetisation, one line per disk mass; written as PNG."""
    fig, ax = plt.subplots(figsize=(5.5, 4.0), constrained_layout=True)
    for mass in ds.disk_mass.values:
        ax.plot(ds.magnetisation.values, flux.sel(disk_mass=mass).values, marker="o",
                label=f"{mass:.3g} {ds.disk_mass.attrs['units']}")
    ax.set_xscale("log")
    ax.set_xticks(ds.magnetisation.values, [f"{m:g}" for m in ds.magnetisation.values])
    ax.minorticks_off()
    ax.axhline(0.0, color="0.7", lw=0.8)  # below: net inflow through the jet planes
    ax.set_xlabel("magnetisation $\\omega_c / \\Omega_K$ at $R_0$")
    ax.set_ylabel(f"jet mass flux [{flux.attrs['units']}]")
    ax.set_title(f"{len(ds.magnetisation) * len(ds.disk_mass)} runs, t = {float(ds.time.max()):.3g} "
                 f"{ds.time.attrs.get('units', '')}", fontsize=10)
    ax.legend(title="disk mass", fontsize=8)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("outdir", nargs="?", default="sweep-magnetisation", help="sweep directory")
    parser.add_argument("--workers", type=int, help="local worker processes (default: one per core)")
    parser.add_argument("--scheduler", help="address of a running Dask scheduler")
    args = parser.parse_args(argv)
    outdir = Path(args.outdir)
    size = os.environ.get("DISKJET_EXAMPLE_SIZE", "")
    options = dict(workers=args.workers, scheduler=args.scheduler)
    if (outdir / "sweep.json").exists():
        report = resume_sweep(outdir, **options)  # only what is missing or failed
    else:
        document, text = sweep_document(size)
        report = run_sweep(parse_sweep(document, text=text, source=str(SWEEP_FILE)), outdir, **options)
    print(report.describe())
    ds = diskjet.open_sweep(outdir, missing="nan")
    flux = jet_mass_flux(ds)
    print(flux.to_dataframe(name="jet_mass_flux")[["jet_mass_flux"]].to_string())
    print(f"wrote {plot(flux, ds, outdir / 'sweep_magnetisation.png')}")
    return 0 if report.complete else 3


if __name__ == "__main__":  # the guard matters: Dask starts its worker processes by re-importing this file
    raise SystemExit(main())

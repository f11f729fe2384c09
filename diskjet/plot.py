"""Figures of a run (``diskjet plot OUTDIR``, also made at the end of ``diskjet run``).

- ``column_density.png``: SPH-interpolated column density face-on and edge-on
  (the edge-on view shows the jet) with the mass-weighted velocity in the plane
  of each view overlaid as arrows;
- ``timeseries.png``: masses of the regions, outflow and accretion rates and
  the energy error against time (runs with disk diagnostics);
- ``surface_density.png``: the disk's surface-density profile over time;
- ``edge_on.gif`` (optional): the edge-on view of every snapshot.

Axes are labelled with the units of the files; the figures use the
non-interactive Agg backend, so they work without a screen.
"""
from pathlib import Path

import astropy.units as u
import numpy as np

from .core.render import column_density
from .io.runs import open_run
from .io.snapshots import open_snapshots, read_snapshot

SNAPSHOT_FILE = "snapshots.nc"
DIAGNOSTICS_FILE = "diagnostics.nc"


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _label(unit):
    text = u.Unit(unit).to_string("latex_inline")
    return text if text else "dimensionless"


def _velocity_field(position, velocity, mass, axes, extent, n_arrows):
    """Mass-weighted mean in-plane velocity on a coarse grid (NaN where empty)."""
    a, b = axes
    bins = [np.linspace(extent[0], extent[1], n_arrows + 1), np.linspace(extent[2], extent[3], n_arrows + 1)]
    weight, _, _ = np.histogram2d(position[:, a], position[:, b], bins=bins, weights=mass)
    mean = []
    for k in axes:
        momentum, _, _ = np.histogram2d(position[:, a], position[:, b], bins=bins, weights=mass * velocity[:, k])
        with np.errstate(invalid="ignore", divide="ignore"):
            mean.append(np.where(weight > 0, momentum / weight, np.nan).T)
    centres = [0.5 * (e[1:] + e[:-1]) for e in bins]
    return centres[0], centres[1], mean[0], mean[1]


def _view(ax, fig, snap, axes, extent, n_pixels, title, arrows=True, dynamic_range=4.0):
    position = snap["position"]
    length = position.unit
    pos = position.value
    mass = snap["mass"]
    h = snap["smoothing_length"].to_value(length)
    image, extent = column_density(pos, mass.value, h, axes=axes, extent=extent, n_pixels=n_pixels)
    sigma_unit = mass.unit / length ** 2
    # four decades below the peak: enough for the jet, not the lone particles' wings
    top = float(image.max()) if image.size and image.max() > 0 else 1.0
    floor = top * 10.0 ** -dynamic_range
    shown = ax.imshow(np.log10(np.maximum(image, floor)), origin="lower", extent=extent, cmap="magma",
                      aspect="equal", interpolation="nearest", vmin=np.log10(floor), vmax=np.log10(top))
    fig.colorbar(shown, ax=ax, label=f"log10 column density [{_label(sigma_unit)}]", shrink=0.85)
    if arrows and "velocity" in snap:
        vel = snap["velocity"]
        x, y, vu, vv = _velocity_field(pos, vel.value, mass.value, axes, extent, 16)
        X, Y = np.meshgrid(x, y)
        ax.quiver(X, Y, vu, vv, color="cyan", alpha=0.8, width=0.003)
        ax.text(0.02, 0.02, f"arrows: mean velocity [{_label(vel.unit)}]", transform=ax.transAxes, color="white",
                fontsize=7)
    names = "xyz"
    ax.set_xlabel(f"{names[axes[0]]} [{_label(length)}]")
    ax.set_ylabel(f"{names[axes[1]]} [{_label(length)}]")
    ax.set_title(title)


def plot_column_density(snapshots, path, index=-1, n_pixels=256, half_width=None):
    """Face-on and edge-on column density of snapshot ``index`` with velocity arrows, saved to ``path``.

    Parameters
    ----------
    snapshots : str or Path
        A ``snapshots.nc`` file.
    path : str or Path
        PNG to write.
    half_width : Quantity [length], optional
        Half the side of the views (default: holds 98% of the particles).
    """
    plt = _pyplot()
    snap = read_snapshot(snapshots, index)
    length = snap["position"].unit
    half = None if half_width is None else float(u.Quantity(half_width).to_value(length))
    extent = None if half is None else (-half, half, -half, half)
    if extent is None:
        pos = snap["position"].value
        half = float(np.quantile(np.max(np.abs(pos), axis=1), 0.98))
        extent = (-half, half, -half, half)
    fig, axes = plt.subplots(1, 2, figsize=(12, 5.2), constrained_layout=True)
    time = snap["time"]
    _view(axes[0], fig, snap, (0, 1), extent, n_pixels, "face-on")
    _view(axes[1], fig, snap, (0, 2), extent, n_pixels, "edge-on")
    fig.suptitle(f"t = {time.value:.4g} {time.unit.to_string()}")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def plot_timeseries(diagnostics, path):
    """Masses, outflow and accretion rates and energy error against time, saved to ``path``."""
    plt = _pyplot()
    ds = open_run(diagnostics)
    time = ds["time"].values
    t_label = f"time [{_label(ds['time'].attrs['units'])}]"
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2), constrained_layout=True)
    for name, label in (("mass_disk", "disk"), ("mass_jet_north", "jet north"), ("mass_jet_south", "jet south"),
                        ("mass_other", "other"), ("mass_accreted", "accreted"), ("mass_escaped", "escaped")):
        if name in ds:
            axes[0].plot(time, ds[name].values, label=label)
    axes[0].set_yscale("symlog", linthresh=max(1e-6 * float(np.nanmax(ds["mass_total"].values)), 1e-300))
    axes[0].set_ylabel(f"mass [{_label(ds['mass_disk'].attrs['units'])}]")
    for name, label in (("outflow_rate_north", "outflow north"), ("outflow_rate_south", "outflow south"),
                        ("accretion_rate", "accretion")):
        if name in ds:
            axes[1].plot(time, ds[name].values, label=label)
    axes[1].set_ylabel(f"mass rate [{_label(ds['accretion_rate'].attrs['units'])}]")
    axes[2].plot(time, ds["energy_error"].values, color="k")
    axes[2].set_ylabel("relative energy change")
    for ax in axes:
        ax.set_xlabel(t_label)
    axes[0].legend(fontsize=8)
    axes[1].legend(fontsize=8)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def plot_surface_density(diagnostics, path, n_curves=6):
    """The disk's surface density profile at ``n_curves`` times, saved to ``path``."""
    plt = _pyplot()
    ds = open_run(diagnostics)
    fig, ax = plt.subplots(figsize=(6.5, 4.5), constrained_layout=True)
    rows = np.unique(np.linspace(0, ds.sizes["time"] - 1, min(n_curves, ds.sizes["time"])).round().astype(int))
    colours = plt.cm.viridis(np.linspace(0, 1, rows.size))
    radius = ds["radius"].values
    t_unit = ds["time"].attrs["units"]
    for colour, k in zip(colours, rows):
        sigma = ds["surface_density"].values[k]
        ax.plot(radius, np.where(sigma > 0, sigma, np.nan), color=colour,
                label=f"t = {ds['time'].values[k]:.3g} {t_unit}")
    ax.set_yscale("log")
    ax.set_xlabel(f"R [{_label(ds['radius'].attrs['units'])}]")
    ax.set_ylabel(f"surface density [{_label(ds['surface_density'].attrs['units'])}]")
    ax.legend(fontsize=8)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def animate_edge_on(snapshots, path, n_pixels=160, fps=4):
    """A GIF of the edge-on column density of every snapshot (through Pillow)."""
    plt = _pyplot()
    from matplotlib.animation import FuncAnimation, PillowWriter

    n = open_snapshots(snapshots).sizes.get("snapshot", 0)
    last = read_snapshot(snapshots, n - 1)
    half = float(np.quantile(np.max(np.abs(last["position"].value), axis=1), 0.98))
    extent = (-half, half, -half, half)
    fig, ax = plt.subplots(figsize=(6, 5.2), constrained_layout=True)

    def frame(k):
        fig.clf()
        axis = fig.add_subplot()
        snap = read_snapshot(snapshots, k)
        _view(axis, fig, snap, (0, 2), extent, n_pixels, f"edge-on, t = {snap['time'].value:.3g} "
                                                         f"{snap['time'].unit.to_string()}", arrows=False)

    animation = FuncAnimation(fig, frame, frames=n)
    animation.save(path, writer=PillowWriter(fps=fps))
    plt.close(fig)
    return Path(path)


def plot_run(outdir, animate=False, n_pixels=256):
    """Write the figures of the run in ``outdir`` next to its files; returns the paths written."""
    outdir = Path(outdir)
    snapshots = outdir / SNAPSHOT_FILE
    if not snapshots.is_file():
        raise FileNotFoundError(f"diskjet plot: {str(outdir)!r} holds no {SNAPSHOT_FILE} (expected a directory "
                                f"written by 'diskjet run')")
    written = [plot_column_density(snapshots, outdir / "column_density.png", n_pixels=n_pixels)]
    if (outdir / DIAGNOSTICS_FILE).is_file():
        written.append(plot_timeseries(outdir, outdir / "timeseries.png"))
        written.append(plot_surface_density(outdir, outdir / "surface_density.png"))
    if animate:
        written.append(animate_edge_on(snapshots, outdir / "edge_on.gif"))
    return written

"""Figures of a run (``diskjet plot OUTDIR``, also made at the end of ``diskjet run``).

- ``column_density.png``: SPH-interpolated column density face-on (with the
  mass-weighted velocity as arrows) and edge-on (with streamlines of the
  mass-weighted velocity in the plane of the view, so the flow along the jets
  shows);
- ``inclined.png``: the column density seen from ``inclination`` (default
  60 deg) from face-on: the disk an ellipse, both jets above and below it;
- ``timeseries.png``: masses of the regions, outflow and accretion rates and
  the energy error against time (runs with disk diagnostics);
- ``surface_density.png``: the disk's surface-density profile over time;
- ``edge_on.gif`` and ``inclined.gif`` (``--animate``): the edge-on and the
  inclined view of every snapshot, on one colour scale.

Column densities are drawn in g cm^-2 on a log scale that spans
``dynamic_range`` decades below the brightest pixel, so the tenuous jets show
next to the disk (the face-on view three, for the disk's structure); axes are in the length unit of the files (au for the disk),
velocities in km/s; the time is in each title.  The views turn about the
origin (where the central star starts; its reflex motion in the disk runs is
about 1e-4 au) unless given a ``centre``.  The figures use the
non-interactive Agg backend, so they work without a screen.
"""
import math
from pathlib import Path

import astropy.units as u
import numpy as np

from .core.render import column_density_inclined, view_rotation
from .io.runs import open_run
from .io.snapshots import read_snapshot, snapshot_times

SNAPSHOT_FILE = "snapshots.nc"
DIAGNOSTICS_FILE = "diagnostics.nc"
#: inclination of the inclined view, from face-on
INCLINATION = 60 * u.deg
#: decades of column density below the brightest pixel that the colour scale shows: the disk (1e3-3e4 g cm^-2 in
#: the default run) and its jets (10-70 g cm^-2, fading to 1 at their edges) both
DYNAMIC_RANGE = 5.0
#: decades of the face-on view: seen from above the jets lie over the disk's centre, so no faint gas needs the
#: deep scale, and three decades show the disk's ring and inner hole
FACE_ON_RANGE = 3.0
SIGMA_UNIT = u.g / u.cm ** 2
VELOCITY_UNIT = u.km / u.s
FACE_ON, EDGE_ON = 0 * u.deg, 90 * u.deg
#: frames reach this far beyond the extent of 98% of the particles, so the disk's edge is not cut
MARGIN = 1.15
#: particles turned and deposited at a time: a map is the sum of its chunks' maps (the deposit is linear in the
#: particles), so a figure of N particles needs work arrays of a chunk, not of N
RENDER_CHUNK = 1 << 18
#: what a column-density figure reads of a snapshot
MAP_VARIABLES = ("position", "mass", "smoothing_length")


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _label(unit):
    text = u.Unit(unit).to_string("latex_inline")
    return text if text else "dimensionless"


def _time_text(time):
    return f"t = {time.value:.3g} {time.unit.to_string()}"


def _radians(inclination, name="inclination"):
    """An angle Quantity in [0, 180] deg as radians; anything else is refused naming ``name``."""
    if not isinstance(inclination, u.Quantity) or inclination.unit.physical_type != "angle" \
            or not inclination.isscalar:
        raise ValueError(f"{name} must be an angle Quantity such as 60 * u.deg, got {inclination!r}")
    value = float(inclination.to_value(u.rad))
    if not 0.0 <= value <= math.pi:
        raise ValueError(f"{name} must be between 0 and 180 deg (0: face-on, 90: edge-on), got {inclination}")
    return value


def _centre(centre, length):
    if centre is None:
        return np.zeros(3)
    value = u.Quantity(centre)
    if value.shape != (3,) or value.unit.physical_type != "length":
        raise ValueError(f"centre must be a length Quantity of 3 components, got {centre!r}")
    return value.to_value(length)


def _relative(snap, centre):
    """Positions about ``centre`` in the file's length unit (the snapshot's own array for the origin: no copy)."""
    position = snap["position"].value
    return position if centre is None else position - _centre(centre, snap["position"].unit)


def _chunks(n):
    """Slices of :data:`RENDER_CHUNK` particles over ``n`` (one empty slice for none)."""
    return [slice(first, first + RENDER_CHUNK) for first in range(0, n, RENDER_CHUNK)] or [slice(0, 0)]


def view_frame(position, inclination, half_width=None):
    """Extent ``(u_min, u_max, v_min, v_max)`` of a view that holds the disk and the jets (position's unit).

    ``position`` is relative to the centre of the view and ``inclination``
    in radians (see :func:`diskjet.core.render.view_rotation`).  The half
    width is :data:`MARGIN` times the extent of 98% of the particles seen
    face-on (the disk), the half height that of 98% of them along the view's
    vertical axis (the jets, which hold a few percent of the gas, when they
    are long).  A frame taller than it is wide widens to half its height, so
    it is at most twice as tall as wide; a face-on frame is square.  ``half_width`` (a number in the position's
    unit) gives a square frame of that half side instead.
    """
    if half_width is not None:
        return (-half_width, half_width, -half_width, half_width)
    if position.shape[0] == 0:
        return (-1.0, 1.0, -1.0, 1.0)
    rotation = view_rotation(inclination).T
    across = np.empty(position.shape[0])  # each particle's reach in the face-on view, and up the view
    up = np.empty(position.shape[0])
    for rows in _chunks(position.shape[0]):
        block = position[rows]
        across[rows] = np.max(np.abs(block[:, :2]), axis=1)
        up[rows] = np.abs((block @ rotation)[:, 1])
    half = MARGIN * float(np.quantile(across, 0.98))
    height = max(MARGIN * float(np.quantile(up, 0.98)), half)
    half = max(half, 0.5 * height)
    return (-half, half, -height, height)


def _snapshot_arrays(snap):
    """Masses and smoothing lengths (the file's units) and the factor from mass per length^2 to g cm^-2."""
    length = snap["position"].unit
    mass = snap["mass"]
    sigma_factor = float((mass.unit / length ** 2).to(SIGMA_UNIT))
    return mass.value, snap["smoothing_length"].to_value(length), sigma_factor


def _render(snap, inclination, extent, n_pixels, centre=None):
    """Column density [g cm^-2] of a snapshot seen at ``inclination`` (radians) in ``extent``, and the map's extent.

    Drawn :data:`RENDER_CHUNK` particles at a time into one sum.
    """
    mass, h, sigma_factor = _snapshot_arrays(snap)
    position, c = snap["position"].value, _centre(centre, snap["position"].unit)
    image = None
    for rows in _chunks(mass.size):
        part, drawn = column_density_inclined(position[rows] - c, mass[rows], h[rows], inclination, extent=extent,
                                              n_pixels=n_pixels)
        image = part if image is None else image + part
    return image * sigma_factor, drawn


def _mean_velocity(snap, inclination, extent, n_cells, floor, centre=None):
    """Mass-weighted mean velocity [km/s] along the line of sight in the plane of a view, on a coarse grid.

    The momentum and the mass are deposited with the same projected kernel,
    so their ratio is the velocity of the gas that makes the column density;
    cells whose column density [g cm^-2] is below ``floor`` (no gas shown)
    are NaN.  Returns the cell centres (u, v) and the two components (n_v, n_u).
    """
    mass, h, sigma_factor = _snapshot_arrays(snap)
    position, c = snap["position"].value, _centre(centre, snap["position"].unit)
    velocity = snap["velocity"].to_value(VELOCITY_UNIT)
    rotation = view_rotation(inclination).T
    sums = 0.0
    for rows in _chunks(mass.size):
        turned = velocity[rows] @ rotation
        # mass and momenta on the same footprints, in one deposit
        quantities = np.stack([mass[rows], mass[rows] * turned[:, 0], mass[rows] * turned[:, 1]])
        deposit, grid = column_density_inclined(position[rows] - c, quantities, h[rows], inclination, extent=extent,
                                                n_pixels=n_cells)
        sums = sums + deposit
    sigma, momentum_u, momentum_v = sums
    components = []
    for momentum in (momentum_u, momentum_v):
        with np.errstate(invalid="ignore", divide="ignore"):
            components.append(np.where(sigma * sigma_factor >= floor, momentum / sigma, np.nan))
    cell = (grid[1] - grid[0]) / n_cells
    u_centres = grid[0] + (np.arange(sigma.shape[1]) + 0.5) * cell
    v_centres = grid[2] + (np.arange(sigma.shape[0]) + 0.5) * cell
    return u_centres, v_centres, components[0], components[1]


def _norm(images, dynamic_range):
    """One log scale for ``images``: from ``dynamic_range`` decades below the brightest pixel of any to it."""
    from matplotlib.colors import LogNorm

    if isinstance(dynamic_range, bool) or not isinstance(dynamic_range, (int, float)) or not dynamic_range > 0:
        raise ValueError(f"dynamic_range must be a positive number of decades, got {dynamic_range!r}")
    peak = max((float(image.max()) for image in images if image.size), default=0.0)
    peak = peak if peak > 0 else 1.0
    return LogNorm(vmin=peak * 10.0 ** -dynamic_range, vmax=peak, clip=True)


def _colour_map():
    import matplotlib

    # below the scale (no gas, or too little to show) is the background colour, not a hole
    cmap = matplotlib.colormaps["magma"]
    return cmap.with_extremes(under=cmap(0.0), bad=cmap(0.0))


def _draw(ax, fig, image, extent, norm, title):
    """The map on ``norm`` with its colour bar; empty pixels and those below the scale take its darkest colour."""
    shown = ax.imshow(np.where(image > 0, image, np.nan), origin="lower", extent=extent, cmap=_colour_map(),
                      norm=norm, aspect="equal", interpolation="nearest")
    fig.colorbar(shown, ax=ax, label=f"column density [{_label(SIGMA_UNIT)}]", extend="min")
    ax.set_title(title)
    return shown


def _axis_labels(ax, length, inclination):
    if inclination == 0.0:
        names = ("x", "y")
    elif inclination == math.pi / 2:
        names = ("x", "z")
    else:
        degrees = f"{math.degrees(inclination):.3g}\N{DEGREE SIGN}"
        names = ("x", f"y cos {degrees} + z sin {degrees}")
    ax.set_xlabel(f"{names[0]} [{_label(length)}]")
    ax.set_ylabel(f"{names[1]} [{_label(length)}]")


def _draw_arrows(ax, field):
    """Arrows of the mass-weighted velocity; returns the caption that explains them."""
    u_c, v_c, vu, vv = field
    U, V = np.meshgrid(u_c, v_c)
    ax.quiver(U, V, vu, vv, color="cyan", alpha=0.85, width=0.004, pivot="middle")
    return f"face-on arrows: mass-weighted velocity in the plane (up to {np.nanmax(np.hypot(vu, vv)):.3g} km/s)"


def _draw_streamlines(ax, field):
    """Streamlines of the mass-weighted velocity, wider where faster; returns the caption that explains them."""
    u_c, v_c, vu, vv = field
    speed = np.hypot(vu, vv)
    if not np.any(np.isfinite(speed)):
        return "edge-on: no gas to draw streamlines in"
    top = float(np.nanmax(speed))
    width = 0.3 + 1.5 * np.nan_to_num(speed / top if top > 0 else speed)
    ax.streamplot(u_c, v_c, np.ma.masked_invalid(vu), np.ma.masked_invalid(vv), color="cyan", linewidth=width,
                  density=(0.7, 1.2), arrowsize=0.9, broken_streamlines=True)
    ax.collections[-1].set_alpha(0.75)
    return f"edge-on streamlines: mass-weighted velocity in the plane, wider where faster (up to {top:.3g} km/s)"


def _panel_figure(plt, aspects, height=5.0):
    """A figure of one row of maps of the given width/height ``aspects``, each with its colour bar, sized so the
    maps fill their slots (the colour bars then match the maps' heights)."""
    extra = 1.9  # inches per panel: the axis labels and the colour bar with its label
    return plt.subplots(1, len(aspects), figsize=(sum(height * a + extra for a in aspects), height + 1.3),
                        layout="constrained", gridspec_kw={"width_ratios": [height * a + extra for a in aspects]},
                        squeeze=False)


def _aspect(extent):
    return (extent[1] - extent[0]) / (extent[3] - extent[2])


def plot_column_density(snapshots, path, index=-1, n_pixels=256, half_width=None, centre=None,
                        dynamic_range=DYNAMIC_RANGE):
    """Face-on (velocity arrows) and edge-on (velocity streamlines) column density of one snapshot, saved to ``path``.

    Parameters
    ----------
    snapshots : str or Path
        A ``snapshots.nc`` file.
    path : str or Path
        PNG to write.
    index : int
        Snapshot (default the last).
    n_pixels : int
        Pixels across each map.
    half_width : Quantity [length], optional
        Half the side of square views (default: the face-on view holds the
        disk, the edge-on view the disk and the jets, see :func:`view_frame`).
    centre : Quantity [length] (3,), optional
        Point the views are centred on (default the origin).
    dynamic_range : float
        Decades of column density below the brightest pixel on the edge-on
        colour scale (face-on: at most :data:`FACE_ON_RANGE`).
    """
    snap = read_snapshot(snapshots, index, variables=MAP_VARIABLES + ("velocity",))
    return _column_density_figure(snap, path, n_pixels, half_width, centre, dynamic_range)


def _column_density_figure(snap, path, n_pixels, half_width, centre, dynamic_range):
    # plot_column_density of a snapshot already read (read_snapshot's dict)
    plt = _pyplot()
    length = snap["position"].unit
    half = None if half_width is None else float(u.Quantity(half_width).to_value(length))
    pos = _relative(snap, centre)
    views = []
    for inclination in (_radians(FACE_ON), _radians(EDGE_ON)):
        image, extent = _render(snap, inclination, view_frame(pos, inclination, half), n_pixels, centre)
        views.append((inclination, image, extent))
    fig, axes = _panel_figure(plt, [_aspect(extent) for _, _, extent in views])
    captions = []
    for ax, (inclination, image, extent), title in zip(axes[0], views, ("face-on", "edge-on")):
        norm = _norm([image], dynamic_range if inclination else min(dynamic_range, FACE_ON_RANGE))
        _draw(ax, fig, image, extent, norm, title)
        _axis_labels(ax, length, inclination)
        if "velocity" in snap:
            # arrows read well for the rotation face-on; streamlines follow the flow up and down the jets edge-on
            cells = 16 if inclination == 0.0 else 40
            field = _mean_velocity(snap, inclination, extent, cells, norm.vmin, centre)
            captions.append((_draw_arrows if inclination == 0.0 else _draw_streamlines)(ax, field))
        ax.set_xlim(extent[0], extent[1])
        ax.set_ylim(extent[2], extent[3])
    fig.suptitle(f"SPH column density, {_time_text(snap['time'])}")
    if captions:
        fig.supxlabel("; ".join(captions), fontsize=8)
    fig.savefig(path, dpi=110, bbox_inches="tight", pad_inches=0.1)
    plt.close(fig)
    return Path(path)


def plot_inclined(snapshots, path, index=-1, inclination=INCLINATION, n_pixels=256, half_width=None, centre=None,
                  dynamic_range=DYNAMIC_RANGE):
    """Column density of one snapshot seen at ``inclination`` from face-on, saved to ``path``.

    The view turns about the x axis through ``centre``: the disk is an
    ellipse of axis ratio cos(inclination) and the jets rise above and below
    it (the northern one up), foreshortened by sin(inclination).

    Parameters
    ----------
    snapshots : str or Path
        A ``snapshots.nc`` file.
    path : str or Path
        PNG to write.
    index : int
        Snapshot (default the last).
    inclination : Quantity [angle]
        From face-on (0 deg) to edge-on (90 deg); up to 180 deg (seen from below).
    n_pixels : int
        Pixels across the map.
    half_width : Quantity [length], optional
        Half the side of a square view (default :func:`view_frame`).
    centre : Quantity [length] (3,), optional
        Point the view turns about (default the origin).
    dynamic_range : float
        Decades of column density below the brightest pixel on the colour scale.
    """
    angle = _radians(inclination)
    snap = read_snapshot(snapshots, index, variables=MAP_VARIABLES)
    return _inclined_figure(snap, path, angle, n_pixels, half_width, centre, dynamic_range)


def _inclined_figure(snap, path, angle, n_pixels, half_width, centre, dynamic_range):
    # plot_inclined of a snapshot already read, at ``angle`` radians from face-on
    plt = _pyplot()
    length = snap["position"].unit
    half = None if half_width is None else float(u.Quantity(half_width).to_value(length))
    extent = view_frame(_relative(snap, centre), angle, half)
    image, drawn = _render(snap, angle, extent, n_pixels, centre)
    fig, axes = _panel_figure(plt, [_aspect(drawn)], height=6.0)
    ax = axes[0, 0]
    _draw(ax, fig, image, drawn, _norm([image], dynamic_range),
          f"inclined {math.degrees(angle):.0f} deg from face-on, {_time_text(snap['time'])}")
    _axis_labels(ax, length, angle)
    fig.savefig(path, dpi=110, bbox_inches="tight", pad_inches=0.1)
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


def animate_view(snapshots, path, inclination=EDGE_ON, n_pixels=160, fps=4, dynamic_range=DYNAMIC_RANGE,
                 centre=None):
    """A GIF (through Pillow) of the column density of every snapshot seen at ``inclination``.

    Every frame shows the region of the last snapshot's view (the jets at
    their longest, :func:`view_frame`) on one colour scale: ``dynamic_range`` decades below the
    brightest pixel of any frame.  Returns the path.

    Parameters
    ----------
    snapshots : str or Path
        A ``snapshots.nc`` file.
    path : str or Path
        GIF to write.
    inclination : Quantity [angle]
        From face-on (0 deg) to edge-on (90 deg, the default).
    n_pixels : int
        Pixels across each frame.
    fps : float
        Frames per second.
    """
    plt = _pyplot()
    from matplotlib.animation import FuncAnimation, PillowWriter

    angle = _radians(inclination)
    n = snapshot_times(snapshots).size
    if n == 0:
        raise ValueError(f"{str(snapshots)!r} holds no snapshot to animate")
    last = read_snapshot(snapshots, n - 1, variables=MAP_VARIABLES)
    length = last["position"].unit
    extent = view_frame(_relative(last, centre), angle)
    del last
    frames = []
    for k in range(n):
        snap = read_snapshot(snapshots, k, variables=MAP_VARIABLES)
        image, drawn = _render(snap, angle, extent, n_pixels, centre)
        frames.append((image, snap["time"]))
    norm = _norm([image for image, _ in frames], dynamic_range)
    fig, axes = _panel_figure(plt, [_aspect(drawn)], height=4.5)
    ax = axes[0, 0]
    view = "edge-on" if angle == math.pi / 2 else f"inclined {math.degrees(angle):.0f} deg"
    shown = _draw(ax, fig, frames[0][0], drawn, norm, f"{view}, {_time_text(frames[0][1])}")
    _axis_labels(ax, length, angle)
    # lay the figure out once: the frames differ only in the image and the title's time
    fig.canvas.draw()
    fig.set_layout_engine("none")

    def frame(k):
        image, time = frames[k]
        shown.set_data(np.where(image > 0, image, np.nan))
        ax.set_title(f"{view}, {_time_text(time)}")
        return (shown,)

    animation = FuncAnimation(fig, frame, frames=n, blit=False)
    animation.save(path, writer=PillowWriter(fps=fps), dpi=80)
    plt.close(fig)
    return Path(path)


def plot_run(outdir, animate=False, n_pixels=256, inclination=INCLINATION):
    """Write the figures of the run in ``outdir`` next to its files; returns the paths written.

    ``column_density.png`` and ``inclined.png`` (at ``inclination``, a
    Quantity [angle]) always, ``timeseries.png`` and ``surface_density.png``
    when the run has diagnostics, ``edge_on.gif`` and ``inclined.gif`` with
    ``animate``.
    """
    outdir = Path(outdir)
    snapshots = outdir / SNAPSHOT_FILE
    if not snapshots.is_file():
        raise FileNotFoundError(f"diskjet plot: {str(outdir)!r} holds no {SNAPSHOT_FILE} (expected a directory "
                                f"written by 'diskjet run')")
    angle = _radians(inclination)  # refused before anything is drawn
    # both maps are of the last snapshot: read once (the velocities only for the first)
    last = read_snapshot(snapshots, -1, variables=MAP_VARIABLES + ("velocity",))
    written = [_column_density_figure(last, outdir / "column_density.png", n_pixels, None, None, DYNAMIC_RANGE)]
    last.pop("velocity", None)
    written.append(_inclined_figure(last, outdir / "inclined.png", angle, n_pixels, None, None, DYNAMIC_RANGE))
    del last
    if (outdir / DIAGNOSTICS_FILE).is_file():
        written.append(plot_timeseries(outdir, outdir / "timeseries.png"))
        written.append(plot_surface_density(outdir, outdir / "surface_density.png"))
    if animate:
        movie_pixels = min(n_pixels, 160)  # a GIF of every snapshot stays a few MB
        written.append(animate_view(snapshots, outdir / "edge_on.gif", EDGE_ON, n_pixels=movie_pixels))
        written.append(animate_view(snapshots, outdir / "inclined.gif", inclination, n_pixels=movie_pixels))
    return written

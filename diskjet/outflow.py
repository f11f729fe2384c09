"""Is a jet steady?  Outflow and accretion rates of a run, measured from its snapshots and counters.

Independent of the diagnostics that a run writes as it goes: the outflow rate
through the planes ``|z| = height`` is measured from the particles'
positions, velocities and masses in each snapshot, as the flux through a slab
of thickness ``dz`` about each plane of the gas that moves away from the
midplane there,

    Mdot_jet = sum over the slabs, v_z sign(z) > 0, of m v_z sign(z) / dz,

and the accretion rate from the differences of the accreted mass over a
window of time.  :func:`steadiness` says how much a rate varies about its mean
over a part of the run.  These functions take plain floats in any consistent
units.  :func:`run_outflow` measures all of it for a run's output directory
(``python -m benchmarks.bench_sustained OUTDIR`` prints it).
"""
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["slab_outflow_rate", "slab_particles", "window_rate", "Steadiness", "steadiness", "run_outflow"]


def slab_outflow_rate(position, velocity, mass, height, thickness, centre=None):
    """The outflow rates through ``z = +height`` and ``z = -height`` (north, south) of one snapshot.

    Parameters
    ----------
    position, velocity : array (N, 3)
        Particles [length], [velocity]; rows of absent particles (NaN, as snapshot files hold them) are skipped.
    mass : array (N,)
        [mass]
    height, thickness : float
        The planes' height above the midplane and the slabs' thickness ``dz`` [length].
    centre : array (3,), optional
        Where the midplane and the axis are (default the origin) [length].

    Returns
    -------
    (float, float)
        ``sum m v_z sign(z) / dz`` over the particles in each slab ``|z -+ height| < dz / 2``
        that move away from the midplane [mass / time, in the units of the input].
    """
    m = np.asarray(mass)
    vz = np.asarray(velocity)[:, 2]
    return tuple(float(np.sum(m[inside] * side * vz[inside]) / thickness)
                 for side, inside in zip((1.0, -1.0), _slabs(position, velocity, mass, height, thickness, centre)))


def slab_particles(position, velocity, mass, height, thickness, centre=None):
    """How many particles :func:`slab_outflow_rate` sums over, north and south (its count noise is ~ 1/sqrt of it)."""
    return tuple(int(inside.sum()) for inside in _slabs(position, velocity, mass, height, thickness, centre))


def _slabs(position, velocity, mass, height, thickness, centre):
    # the present particles in each slab that move away from the midplane (north, south)
    z = np.asarray(position)[:, 2] - (0.0 if centre is None else np.asarray(centre)[2])
    vz = np.asarray(velocity)[:, 2]
    present = np.isfinite(z) & np.isfinite(vz) & np.isfinite(np.asarray(mass))
    return [present & (np.abs(z - side * height) < 0.5 * thickness) & (side * vz > 0) for side in (1.0, -1.0)]


def window_rate(times, cumulative, window):
    """The rate of a cumulative quantity (accreted mass) averaged over the window before each time.

    Parameters
    ----------
    times : array (T,)
        Increasing times.
    cumulative : array (T,)
        The quantity at those times.
    window : float
        Length of the window [time]; a time closer than that to the first has NaN.

    Returns
    -------
    array (T,)
        ``(c(t) - c(t - window)) / window``, with ``c(t - window)`` interpolated linearly.
    """
    times = np.asarray(times, dtype=np.float64)
    cumulative = np.asarray(cumulative, dtype=np.float64)
    before = times - window
    rate = (cumulative - np.interp(before, times, cumulative)) / window
    rate[before < times[0] - 1e-12 * max(abs(times[-1]), 1.0)] = np.nan
    return rate


@dataclass
class Steadiness:
    """How a rate varies over a part of a run.

    Attributes
    ----------
    mean : float
        Mean of the rate over the samples.
    lowest, highest : float
        Its smallest and largest sample, relative to the mean minus one (``-0.2``: 20% below the mean).
    relative_std : float
        Standard deviation over the mean.
    samples : int
    """

    mean: float
    lowest: float
    highest: float
    relative_std: float
    samples: int

    @property
    def spread(self):
        """The largest relative deviation from the mean, ``max(|lowest|, |highest|)``."""
        return max(abs(self.lowest), abs(self.highest))

    def within(self, fraction):
        """Whether every sample lies within ``+-fraction`` of the mean (and the mean is positive)."""
        return self.mean > 0 and self.spread < fraction


def steadiness(times, rates, start, stop=None):
    """The :class:`Steadiness` of ``rates`` sampled at ``times``, over ``start <= t <= stop`` (NaN samples skipped).

    Parameters
    ----------
    times, rates : array (T,)
    start, stop : float
        The part of the run [time] (``stop`` default: the end).
    """
    times = np.asarray(times, dtype=np.float64)
    rates = np.asarray(rates, dtype=np.float64)
    stop = times[-1] if stop is None else stop
    chosen = rates[(times >= start) & (times <= stop) & np.isfinite(rates)]
    if chosen.size == 0:
        raise ValueError(f"steadiness: no sample between {start} and {stop}")
    mean = float(chosen.mean())
    if mean == 0:
        return Steadiness(0.0, np.nan, np.nan, np.nan, int(chosen.size))
    return Steadiness(mean, float(chosen.min() / mean - 1.0), float(chosen.max() / mean - 1.0),
                      float(chosen.std() / abs(mean)), int(chosen.size))


def run_outflow(outdir, height=5.0, thickness=2.0, window=1.0):
    """Outflow and accretion rates, mass loading and masses of an accretion-disk run at each of its snapshots.

    The outflow and the masses come from ``OUTDIR/snapshots.nc`` (with the
    star at the origin: the snapshots do not hold it), the accreted mass from
    the sink's counter ``mass_accreted`` in ``OUTDIR/diagnostics.nc``, the
    inner radius, star mass and jet height from ``OUTDIR/scene.toml``.

    Parameters
    ----------
    outdir : str or Path
        A run's output directory.
    height, thickness : float
        The planes' height and the slabs' thickness, in units of the disk's inner radius R_in.
    window : float
        Averaging window of the rates [yr].

    Returns
    -------
    dict
        Over the snapshots: ``time`` [yr]; ``outflow`` (both hemispheres),
        ``slab_particles`` (how many particles it sums) and ``outflow_window``
        (its mean over the snapshots in the window before each),
        ``accretion_window`` [solMass/yr]; ``loading`` (their ratio);
        ``disk`` (bound, ``|z| < jet_height``), ``gas`` and ``accreted`` [solMass];
        and ``supplied`` [solMass] at the end, ``inner_radius`` [AU], ``n_max``
        (most particles in a snapshot), ``height``, ``thickness``, ``window``.
    """
    import astropy.constants as const
    import astropy.units as u

    from .io.runs import open_run
    from .io.snapshots import open_snapshots, quantity
    from .jet_metrics import disk_mask
    from .scenes import load_scene

    outdir = Path(outdir)
    values = load_scene(outdir / "scene.toml").parameters
    r_in = values["inner_radius"].to_value(u.AU)
    gm = (const.G * values["star_mass"]).to_value(u.AU ** 3 / u.yr ** 2)
    jet_height = values["jet_height"].to_value(u.AU)
    snaps = open_snapshots(outdir / "snapshots.nc")
    times = quantity(snaps["time"]).to_value(u.yr)
    position = quantity(snaps["position"]).to_value(u.AU)
    velocity = quantity(snaps["velocity"]).to_value(u.AU / u.yr)
    mass = quantity(snaps["mass"]).to_value(u.solMass)
    outflow, counts, disk, gas = [], [], [], []
    for x, v, m in zip(position, velocity, mass):
        present = np.isfinite(m)
        north, south = slab_outflow_rate(x, v, m, height * r_in, thickness * r_in)
        outflow.append(north + south)
        counts.append(sum(slab_particles(x, v, m, height * r_in, thickness * r_in)))
        disk.append(float(m[present][disk_mask(x[present], v[present], gm, jet_height)].sum()))
        gas.append(float(m[present].sum()))
    outflow = np.array(outflow)
    diagnostics = open_run(outdir)
    row_time = diagnostics.diskjet.time.to_value(u.yr)
    accreted_rows = diagnostics.diskjet.quantity("mass_accreted").to_value(u.solMass)
    early = times - window < times[0] - 1e-9
    # the window's snapshots: those after t - window up to t itself
    outflow_window = np.array([np.nan if first else outflow[(times > t - window - 1e-9) & (times <= t + 1e-9)].mean()
                               for t, first in zip(times, early)])
    accretion_window = np.interp(times, row_time, window_rate(row_time, accreted_rows, window))
    accretion_window[early] = np.nan
    with np.errstate(divide="ignore", invalid="ignore"):
        loading = outflow_window / accretion_window
    supplied = (diagnostics.diskjet.quantity("mass_supplied").to_value(u.solMass)[-1]
                if "mass_supplied" in diagnostics else 0.0)
    return {"time": times, "outflow": outflow, "slab_particles": np.array(counts), "outflow_window": outflow_window,
            "accretion_window": accretion_window, "loading": loading, "disk": np.array(disk),
            "gas": np.array(gas), "accreted": np.interp(times, row_time, accreted_rows), "supplied": float(supplied),
            "inner_radius": r_in, "n_max": int(np.isfinite(mass).sum(axis=1).max()), "height": height,
            "thickness": thickness, "window": window}

"""A snapshot in the tools disc astronomers look at SPH data with: sarracen and yt.

- :func:`to_sarracen` (also ``ds.diskjet.to_sarracen(snapshot)`` on a
  snapshot Dataset): a :class:`sarracen.SarracenDataFrame` laid out like a
  Phantom dump read by sarracen, so that ``sdf.render("rho")`` and
  ``sarracen.disc.surface_density(sdf)`` work (``pip install "diskjet[phantom]"``);
- :func:`to_yt`: a yt dataset of SPH particles (``yt.load_particles`` with
  smoothing lengths and densities), with units (``pip install "diskjet[yt]"``).

Neither library is imported before one of these functions is called.
"""
from __future__ import annotations

import os
from pathlib import Path

import astropy.units as u
import numpy as np

from ..units import UnitSystem
from .phantom import infer_eos, phantom_frames, snapshot_h_fact, snapshot_quantities

__all__ = ["to_sarracen", "to_yt"]

YT_HINT = 'pip install "diskjet[yt]"'


def _snapshot_code(source, snapshot):
    """One snapshot's arrays in the G = 1 code units of its length and mass units, with those units."""
    snap = snapshot_quantities(source, snapshot)
    units = UnitSystem(length=snap["position"].unit, mass=snap["mass"].unit)
    kinds = {"position": "length", "velocity": "velocity", "mass": "mass", "smoothing_length": "length",
             "density": "density", "pressure": "pressure", "internal_energy": "specific_energy"}
    gas = {name: units.to_code(snap[name], kind, name) for name, kind in kinds.items() if name in snap}
    gas["ids"] = snap["id"]
    return gas, units, snap


def to_sarracen(source, snapshot=-1):
    """A snapshot as a :class:`sarracen.SarracenDataFrame`, in Phantom's layout and code units.

    Parameters
    ----------
    source : xarray.Dataset, str or Path
        A snapshot file (``snapshots.nc``), its run directory, or its Dataset
        (:func:`diskjet.open_snapshots`).
    snapshot : int
        Snapshot index (default the last).

    Returns
    -------
    SarracenDataFrame
        Columns ``x y z vx vy vz h rho iorig`` (and ``u`` for adiabatic gas)
        in the G = 1 code units of the snapshot's length and mass units (au
        and solar masses for the disk scene); ``params`` holds the particle
        ``mass``, ``hfact`` (the one the snapshot's h and rho satisfy), the
        units ``udist``, ``umass``, ``utime`` (cgs, Phantom's G), ``time``
        and the equation of state (``ieos``, ``RK2``, ``qfacdisc``) where the
        snapshot's pressure and density follow one.

    Raises
    ------
    ImportError
        sarracen is not installed (``pip install "diskjet[phantom]"``).
    ValueError
        The particles' masses differ (sarracen's Phantom layout has one mass).

    Examples
    --------
    >>> sdf = diskjet.open_snapshots("diskjet-run/snapshots.nc").diskjet.to_sarracen()   # doctest: +SKIP
    >>> sdf.render("rho")                                                                # doctest: +SKIP
    """
    gas, units, snap = _snapshot_code(source, snapshot)
    eos = None
    if "pressure" in gas and "density" in gas:
        eos = infer_eos(gas["position"], gas["density"], gas["pressure"], units, gas.get("internal_energy"),
                        precision=snap["precision"])
    h_fact = snapshot_h_fact(gas["smoothing_length"], gas["mass"], gas.get("density"))
    frame, _ = phantom_frames(gas, units, eos=eos, h_fact=h_fact,
                              time=units.to_code(snap["time"], "time", "time"))
    return frame


def _yt():
    try:
        import yt
    except ImportError as error:
        raise ImportError(f"diskjet.to_yt needs yt, which cannot be imported ({error}); install it with: "
                          f"{YT_HINT}") from error
    return yt


def to_yt(source, snapshot=-1):
    """Load a snapshot into yt as SPH particles (``yt.load_particles``), with units.

    Parameters
    ----------
    source : str, Path or xarray.Dataset
        A snapshot file (``snapshots.nc``), its run directory, or its Dataset
        (:func:`diskjet.open_snapshots`).
    snapshot : int
        Snapshot index (default the last).

    Returns
    -------
    yt.data_objects.static_output.Dataset
        Particle type ``"io"`` with ``particle_position_*``, ``particle_velocity_*``,
        ``particle_mass``, ``density``, ``smoothing_length`` (and
        ``internal_energy``, ``pressure`` where the snapshot has them), so that
        yt treats them as SPH gas (``("gas", "density")`` projections and
        slices); code length and mass are the snapshot's units, the domain
        the particles' extent plus their smoothing, not periodic, and
        ``current_time`` the snapshot's time.

    Raises
    ------
    ImportError
        yt is not installed (``pip install "diskjet[yt]"``).

    Examples
    --------
    >>> ds = diskjet.to_yt("diskjet-run")                                       # doctest: +SKIP
    >>> yt.ProjectionPlot(ds, "z", ("gas", "density")).save("face_on.png")     # doctest: +SKIP
    """
    yt = _yt()
    if isinstance(source, (str, os.PathLike)):
        path = Path(source)
        if not path.exists():
            raise FileNotFoundError(f"to_yt: {str(path)!r} does not exist (expected snapshots.nc or a run directory)")
    snap = snapshot_quantities(source, snapshot)
    length, mass = snap["position"].unit, snap["mass"].unit
    pos = snap["position"].to_value(length)
    h = snap["smoothing_length"].to_value(length)
    data = {f"particle_position_{axis}": pos[:, k] for k, axis in enumerate("xyz")}
    data.update({f"particle_velocity_{axis}": (snap["velocity"][:, k].to_value(u.cm / u.s), "cm/s")
                 for k, axis in enumerate("xyz")})
    data["particle_mass"] = snap["mass"].to_value(mass)
    data["smoothing_length"] = h
    data["density"] = (snap["density"].to_value(u.g / u.cm ** 3), "g/cm**3")
    if "internal_energy" in snap:
        data["internal_energy"] = (snap["internal_energy"].to_value(u.cm ** 2 / u.s ** 2), "cm**2/s**2")
    if "pressure" in snap:
        data["pressure"] = (snap["pressure"].to_value(u.Ba), "dyn/cm**2")
    reach = 2.0 * float(h.max())  # the cubic spline's support
    bbox = np.column_stack([pos.min(axis=0) - reach, pos.max(axis=0) + reach])
    return yt.load_particles(data, length_unit=float((1 * length).to_value(u.cm)),
                             mass_unit=float((1 * mass).to_value(u.g)), bbox=bbox,
                             sim_time=float(snap["time"].to_value(u.s)), periodicity=(False, False, False),
                             dataset_name="diskjet_snapshot")

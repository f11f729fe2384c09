"""Reading a run's output: ``diskjet.open_run(OUTDIR)`` and Quantities from any diskjet Dataset.

The diagnostics file of a run is opened from a copy of its bytes in memory,
so it can be read while the run is still writing it (plain
``xarray.open_dataset`` needs ``HDF5_USE_FILE_LOCKING=FALSE`` in the reader's
environment for that).  Rows the run had not finished (no time yet) are
dropped.

Every Dataset and DataArray gets a ``diskjet`` accessor once this module is
imported (``import diskjet`` does it) and xarray is, in either order: xarray
(with pandas, some 40 MiB) is imported only by what reads files, not by a
run, and the accessors are registered as its import completes::

    ds = diskjet.open_run("diskjet-run")
    ds.diskjet.quantity("mass_jet_north")     # Quantity in solMass, one value per row
    ds.mass_disk.diskjet.quantity()           # the same for one DataArray
    ds.diskjet.time                           # the time coordinate as a Quantity
    snapshots.diskjet.to_sarracen(-1)         # a snapshot as a sarracen data frame (diskjet[phantom])
"""
import importlib.abc
import importlib.util
import sys
from pathlib import Path

import numpy as np

from .snapshots import load_dataset, quantity

DIAGNOSTICS_FILE = "diagnostics.nc"


def open_run(path):
    """The diagnostics time series of a run as an in-memory :class:`xarray.Dataset`.

    Parameters
    ----------
    path : str or Path
        A run directory (holding ``diagnostics.nc``) or a diagnostics file.

    Returns
    -------
    xarray.Dataset
        Dimensions ``time`` (and ``radius``, ``axis`` for profiles); every
        variable has ``units`` (astropy spelling) and ``long_name``; times are
        floats in the ``units`` of ``time`` (not decoded to dates).
    """
    path = Path(path)
    target = path / DIAGNOSTICS_FILE if path.is_dir() else path
    if not target.is_file():
        where = f"the run directory {str(path)!r} holds no {DIAGNOSTICS_FILE}" if path.is_dir() else \
            f"{str(path)!r} does not exist"
        raise FileNotFoundError(f"open_run: {where} (expected a directory written by 'diskjet run' or a "
                                f"{DIAGNOSTICS_FILE} file)")
    ds = load_dataset(target)
    finished = np.isfinite(ds["time"].values)
    if not finished.all():
        ds = ds.isel(time=np.nonzero(finished)[0])
    # netCDF fill values stay NaN (floats); load_dataset keeps them raw, so mask them here
    for name, var in ds.data_vars.items():
        fill = var.attrs.pop("_FillValue", None)
        if fill is not None and np.issubdtype(var.dtype, np.floating) and np.isfinite(fill):
            ds[name] = var.where(var != fill)
    return ds


class DatasetQuantities:
    """``ds.diskjet``: variables of a diskjet file as astropy Quantities."""

    def __init__(self, dataset):
        self._ds = dataset

    def quantity(self, name):
        """Variable ``name`` as a Quantity in its ``units``; ValueError names a missing variable."""
        if name not in self._ds.variables:
            raise ValueError(f"no variable {name!r} in this dataset; it has {sorted(self._ds.variables)}")
        return quantity(self._ds[name])

    @property
    def time(self):
        """The ``time`` coordinate as a Quantity."""
        return self.quantity("time")

    def to_sarracen(self, snapshot=-1):
        """One snapshot of a snapshot Dataset as a sarracen data frame (:func:`diskjet.io.views.to_sarracen`).

        Parameters
        ----------
        snapshot : int
            Snapshot index (default the last).

        Returns
        -------
        SarracenDataFrame
            Phantom's layout and code units, with ``params`` (mass, hfact,
            udist, umass, utime ...), so that ``sdf.render("rho")`` works.
        """
        from .views import to_sarracen  # sarracen is imported only here

        return to_sarracen(self._ds, snapshot)


class DataArrayQuantity:
    """``da.diskjet``: a diskjet variable as an astropy Quantity."""

    def __init__(self, data_array):
        self._da = data_array

    def quantity(self):
        """The values as a Quantity in the ``units`` attribute."""
        return quantity(self._da)


def register_accessors(xarray):
    """Register ``ds.diskjet`` and ``da.diskjet`` with the imported ``xarray`` module (once)."""
    if not hasattr(xarray.Dataset, "diskjet"):
        xarray.register_dataset_accessor("diskjet")(DatasetQuantities)
    if not hasattr(xarray.DataArray, "diskjet"):
        xarray.register_dataarray_accessor("diskjet")(DataArrayQuantity)


class _AccessorsOnImport(importlib.abc.MetaPathFinder):
    """Finds xarray as the other finders do, and registers the accessors once its module has run."""

    def find_spec(self, fullname, path, target=None):
        if fullname != "xarray":
            return None
        sys.meta_path.remove(self)  # one import of xarray: the finders below find it
        spec = importlib.util.find_spec(fullname)
        if spec is not None and spec.loader is not None and hasattr(spec.loader, "exec_module"):
            run_module = spec.loader.exec_module

            def exec_module(module):
                run_module(module)
                register_accessors(module)

            spec.loader.exec_module = exec_module
        return spec


if "xarray" in sys.modules:
    register_accessors(sys.modules["xarray"])
elif not any(isinstance(finder, _AccessorsOnImport) for finder in sys.meta_path):
    sys.meta_path.insert(0, _AccessorsOnImport())

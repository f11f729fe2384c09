"""Time series of diagnostics in netCDF4, one row per output time, appended as the run goes.

The file has an unlimited ``time`` dimension and, optionally, fixed profile
axes (``radius`` ...).  Every variable carries ``units`` (a string that
``astropy.units.Unit`` parses) and ``long_name``.  The file is synced after
each row, so a run killed at any moment leaves a readable file with every row
written before; an existing file is never overwritten unless asked.
"""
from pathlib import Path

import netCDF4
import numpy as np


class TimeSeriesWriter:
    """Append-safe writer of a diagnostics time series.

    Parameters
    ----------
    path : str or Path
        The ``.nc`` file.
    variables : dict
        name -> ``dict(units=str, long_name=str, axis=None | axis name)``; a
        variable with an ``axis`` is a profile on ``(time, axis)``.
    axes : dict
        axis name -> ``dict(values=array, units=str, long_name=str)``; string values
        (component labels) make a string coordinate.
    time_units : str
        Unit of the time coordinate.
    attrs : dict
        Global attributes (``Conventions = "CF-1.10"`` is added).
    overwrite : bool
        Replace an existing file (otherwise ``FileExistsError`` and the file is untouched).
    """

    def __init__(self, path, variables, axes, time_units, attrs, overwrite=False):
        path = Path(path)
        if path.exists() and not overwrite:
            raise FileExistsError(f"{path} exists; choose another output directory or pass overwrite=True")
        path.parent.mkdir(parents=True, exist_ok=True)
        self.path = path
        self.variables = {name: dict(spec) for name, spec in variables.items()}
        ds = netCDF4.Dataset(path, "w", format="NETCDF4")
        try:
            ds.setncattr("Conventions", "CF-1.10")
            for key, value in attrs.items():
                ds.setncattr(key, value)
            ds.createDimension("time", None)
            time = ds.createVariable("time", "f8", ("time",))
            time.units = time_units
            time.long_name = "simulation time"
            time.standard_name = "time"
            for name, axis in axes.items():
                values = np.asarray(axis["values"])
                ds.createDimension(name, values.size)
                if values.dtype.kind in "US":  # labels (x, y, z ...): a string coordinate
                    var = ds.createVariable(name, str, (name,))
                    for k, label in enumerate(values):
                        var[k] = str(label)
                else:
                    var = ds.createVariable(name, "f8", (name,))
                    var[:] = values.astype(np.float64)
                var.units = axis["units"]
                var.long_name = axis["long_name"]
            for name, spec in self.variables.items():
                dims = ("time",) if spec.get("axis") is None else ("time", spec["axis"])
                var = ds.createVariable(name, "f8", dims, fill_value=np.nan)
                var.units = spec["units"]
                var.long_name = spec["long_name"]
            ds.sync()
        except Exception:
            ds.close()
            path.unlink(missing_ok=True)
            raise
        self._ds = ds
        self.n_written = 0

    @classmethod
    def append_to(cls, path):
        """Reopen an existing time series to add rows (after a restart)."""
        self = cls.__new__(cls)
        self.path = Path(path)
        try:
            self._ds = netCDF4.Dataset(self.path, "a")
        except OSError as error:
            raise OSError(f"cannot reopen the time series {str(self.path)!r} for appending ({error}); "
                          "is another process holding it open?") from error
        try:
            self.variables = {name: {"units": var.units, "long_name": var.long_name,
                                     "axis": var.dimensions[1] if len(var.dimensions) == 2 else None}
                              for name, var in self._ds.variables.items()
                              if var.dimensions and var.dimensions[0] == "time" and name != "time"}
            times = self._ds.variables["time"][:]
        except (RuntimeError, KeyError, AttributeError) as error:
            self._ds.close()  # an open handle would block whoever rewrites the file next
            raise OSError(f"the time series {str(self.path)!r} cannot be read back for appending "
                          f"({type(error).__name__}: {error}); it may have been torn by a crash in a write") from error
        self.n_written = int(np.count_nonzero(~np.ma.getmaskarray(times) & np.isfinite(np.ma.filled(times, np.nan))))
        return self

    def truncate_to(self, n_rows):
        """Forget rows from ``n_rows`` on (they are overwritten by the next writes)."""
        self.n_written = min(self.n_written, n_rows)

    def write(self, time, row):
        """Append one row: ``row`` maps every variable to a float (or an array for profiles)."""
        missing = set(self.variables) - set(row)
        unknown = set(row) - set(self.variables)
        if missing or unknown:
            raise KeyError(f"time-series row: missing {sorted(missing)}, unknown {sorted(unknown)}")
        k = self.n_written
        for name, value in row.items():
            self._ds.variables[name][k] = value
        self._ds.variables["time"][k] = time  # last: a row without a time was never finished
        self._ds.sync()
        self.n_written += 1

    def set_attributes(self, attrs):
        """Set (or replace) global attributes of the file, e.g. the run's timing at its end."""
        for key, value in attrs.items():
            self._ds.setncattr(key, value)
        self._ds.sync()

    def close(self):
        """Close the file (safe to call twice)."""
        if self._ds is not None:
            self._ds.close()
            self._ds = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

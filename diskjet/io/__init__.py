"""Files of a run: particle snapshots, diagnostics time series and checkpoints (netCDF4 and NumPy).

:mod:`diskjet.io.snapshots` writes and reads ``snapshots.nc``,
:mod:`diskjet.io.timeseries` the unlimited-time ``diagnostics.nc``,
:mod:`diskjet.io.checkpoint` the restart file ``checkpoint.npz`` and
:mod:`diskjet.io.runs` gives :func:`diskjet.open_run` and the ``.diskjet``
xarray accessors that turn variables back into astropy Quantities.
"""

"""Notebook-style analysis of a run's diagnostics.nc with xarray (cells marked with # %%).

    diskjet run -o diskjet-run          # or any finished or running run directory
    python examples/analyse_diagnostics.py diskjet-run

The file is plain netCDF: ``xarray.open_dataset(path, decode_timedelta=False)``
reads it too (with ``HDF5_USE_FILE_LOCKING=FALSE`` while a run is writing it);
``diskjet.open_run`` reads a copy in memory and gives Quantities back.
"""
# %%
import sys

import astropy.units as u
import numpy as np

import diskjet

outdir = sys.argv[1] if len(sys.argv) > 1 else "diskjet-run"
ds = diskjet.open_run(outdir)
print(ds)

# %% Mass bookkeeping: every region adds up to the initial gas mass at every row
regions = ["mass_disk", "mass_jet_north", "mass_jet_south", "mass_other", "mass_accreted", "mass_escaped"]
total = sum(ds[name] for name in regions)
print("largest relative bookkeeping error:", float(np.abs(total / total[0] - 1).max()))

# %% Quantities with units, converted as astropy allows
jet = ds.diskjet.quantity("mass_jet_north") + ds.diskjet.quantity("mass_jet_south")
time = ds.diskjet.time
print(f"jet mass at t = {time[-1]:.3g}: {jet[-1].to(u.earthMass):.4g}")
rate = ds.diskjet.quantity("outflow_rate_north") + ds.diskjet.quantity("outflow_rate_south")
print(f"peak outflow rate: {rate.max().to(u.earthMass / u.yr):.3g}")

# %% North-south symmetry of the jet and its collimation
ratio = ds.mass_jet_north / ds.mass_jet_south.where(ds.mass_jet_south > 0)
print("north/south jet mass at the end:", float(ratio[-1]))
print("opening angle at the end:", float(ds.jet_opening_angle[-1]), ds.jet_opening_angle.attrs["units"])

# %% The disk: surface density change between 1.5 R_in and 0.7 R_out, aspect ratio
scene_in = ds.radius.where((ds.radius > 1.5) & (ds.radius < 2.8), drop=True)
sigma = ds.surface_density.sel(radius=scene_in)
change = (np.abs(sigma.isel(time=-1) - sigma.isel(time=0)).sum() / sigma.isel(time=0).sum())
print(f"surface density change (L1, 1.5-2.8 au): {float(change):.3f}")
print("aspect ratio H/R at R0, first and last row:", float(ds.aspect_ratio[0]), float(ds.aspect_ratio[-1]))

# %% Cost of the run
print(f"{int(ds.n_steps[-1])} steps, {float(ds.wall_time[-1]):.1f} s of stepping, "
      f"{float(ds.particle_updates_per_second.median()):.3g} particle updates/s (median over rows)")

"""Jet mass flux against field strength: a parameter study over the magnetisation.

The magnetisation ``omega_c / Omega_K`` at R0 is ``q B0 / (m Omega_K)``: at
fixed charge-to-mass ratio it is proportional to the field strength B0, so the
study is jet mass flux against field strength.  One run per value, one after
another (``diskjet sweep`` fans such studies out over Dask workers).

    python examples/magnetisation_study.py [OUTDIR]

DISKJET_EXAMPLE_SIZE=small runs a tiny version (used by the test suite).
"""
import os
import sys
from pathlib import Path

import astropy.units as u
import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import diskjet  # noqa: E402

small = os.environ.get("DISKJET_EXAMPLE_SIZE") == "small"
outdir = Path(sys.argv[1] if len(sys.argv) > 1 else "example-magnetisation")
magnetisations = [0.0, 1.0, 2.0] if small else [0.0, 0.5, 1.0, 2.0, 4.0]
t_end = (0.5 if small else 3.0) * u.yr

flux = []
for value in magnetisations:
    scene = diskjet.make_scene("accretion_disk", magnetisation=value, n_particles=1500 if small else 10000,
                               t_end=t_end, run={"n_snapshots": 1})
    run_dir = outdir / f"magnetisation_{value:g}"
    diskjet.run_scene(scene, run_dir, overwrite=True, progress=False)
    ds = diskjet.open_run(run_dir)
    # time-averaged outflow through both planes over the second half of the run
    late = ds.time >= 0.5 * float(ds.time[-1])
    rate = (ds.outflow_rate_north + ds.outflow_rate_south).where(late).mean("time")
    flux.append(float(rate))
    print(f"magnetisation {value:4g}: mean outflow {flux[-1]:.3g} {ds.outflow_rate_north.attrs['units']}, "
          f"jet mass {float(ds.mass_jet_north[-1] + ds.mass_jet_south[-1]):.3g} {ds.mass_disk.attrs['units']}")

fig, ax = plt.subplots(figsize=(5.5, 4), constrained_layout=True)
ax.plot(magnetisations, np.asarray(flux), "o-")
ax.set_xlabel(r"magnetisation $\omega_c / \Omega_K$ at $R_0$ ($\propto B_0$ at fixed q/m)")
ax.set_ylabel(f"jet mass flux [{u.Unit(ds.outflow_rate_north.attrs['units']).to_string('latex_inline')}]")
fig.savefig(outdir / "jet_flux_vs_magnetisation.png", dpi=100)
print(f"wrote {outdir / 'jet_flux_vs_magnetisation.png'}")

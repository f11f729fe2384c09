"""Build the disk-and-jet scene in Python with Quantities, run it, and plot from xarray.

    python examples/disk_and_jet.py [OUTDIR]

DISKJET_EXAMPLE_SIZE=small runs a tiny version (used by the test suite).
"""
import os
import sys

import astropy.units as u
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import diskjet  # noqa: E402

small = os.environ.get("DISKJET_EXAMPLE_SIZE") == "small"
outdir = sys.argv[1] if len(sys.argv) > 1 else "example-disk-and-jet"

scene = diskjet.make_scene(
    "accretion_disk",
    star_mass=1.0 * u.solMass,
    disk_mass=0.01 * u.solMass,
    inner_radius=1 * u.AU,
    outer_radius=4 * u.AU,
    aspect_ratio=0.08,
    alpha_ss=0.01,
    field_strength=-1 * u.mG,      # toroidal field above the plane at R0; it flips sign below
    magnetisation=2.0,             # omega_c / Omega_K at R0: sets the particles' charge
    n_particles=1500 if small else 10000,
    t_end=(0.5 if small else 4.0) * u.yr,
    run={"n_snapshots": 2 if small else 8},
)
result = diskjet.run_scene(scene, outdir, overwrite=True, progress=not small)

ds = diskjet.open_run(outdir)
jet = ds.diskjet.quantity("mass_jet_north") + ds.diskjet.quantity("mass_jet_south")
print(f"jet mass at the end: {jet[-1].to(u.earthMass):.3g} "
      f"({(jet[-1] / ds.diskjet.quantity('mass_total')[0]).to_value(u.percent):.2f}% of the gas)")

fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4), constrained_layout=True)
for name in ("mass_jet_north", "mass_jet_south", "mass_accreted"):
    ds[name].plot(ax=left, label=name)
left.set_ylabel(f"mass [{ds.mass_disk.attrs['units']}]")
left.legend()
ds.surface_density.isel(time=[0, -1]).plot.line(ax=right, x="radius", yscale="log")
fig.savefig(os.path.join(outdir, "example_disk_and_jet.png"), dpi=100)
print(f"wrote {outdir}/example_disk_and_jet.png")

"""A sustained jet: is the outflow of a long disk run steady?  ``python -m benchmarks.bench_sustained OUTDIR``.

Measured from the run's snapshots alone (``OUTDIR/snapshots.nc``), not from
the diagnostics the run wrote:

- the **outflow rate** through ``|z| = 5 R_in`` (both hemispheres), the slab
  flux ``sum m v_z sign(z) / dz`` of the gas moving away from the midplane in
  slabs of thickness ``dz`` (``--thickness``, default 2 R_in) about the
  planes (:func:`diskjet.outflow.slab_outflow_rate`), at every snapshot, and
  averaged over the ``--window`` (default 1 yr, an orbit at R_in) before it;
- its steadiness in the run's second half: the window averages must lie
  within +-30% of their mean (single snapshots hold a few tens of particles in
  the slabs, whose count noise the window averages out);
- the **mass loading** ``Mdot_jet / Mdot_acc``, with the accretion rate from
  the differences of ``mass_accreted`` (the sink's counter, the one number
  taken from ``diagnostics.nc``) over the same window;
- the disk mass (bound, ``|z| < jet_height``; :func:`diskjet.jet_metrics.disk_mask`)
  and the gas mass, from the snapshots.

The star is taken at the origin (the snapshots do not hold it; the table
gives its offset at the end from ``checkpoint.npz``, which is far below the
slab's height).  ``--run OUTDIR`` first runs the scene's ``long`` variant
(``diskjet run --variant long``) into OUTDIR (further ``--set KEY=VALUE``
apply), then measures it.  Exit status 1 when the outflow is not steady.
"""
import argparse
import sys
from pathlib import Path

import astropy.units as u
import numpy as np

#: the planes of the outflow rate, in units of the disk's inner radius R_in
HEIGHT = 5.0
#: largest deviation of the window-averaged outflow rate from its mean in the second half
STEADY_WITHIN = 0.30


def measure(outdir, height=HEIGHT, thickness=2.0, window=1.0):
    """:func:`diskjet.outflow.run_outflow` of a run, with the steadiness of its second half and the star's offset.

    Returns
    -------
    dict
        That of ``run_outflow``, and ``second_half`` (:class:`diskjet.outflow.Steadiness` of the
        window averages over ``t >= t_end / 2``), ``second_half_single`` (of the single snapshots),
        ``star_offset`` [AU] (from the checkpoint, or None).
    """
    from diskjet.outflow import run_outflow, steadiness

    from .bench_jet import star_state

    result = run_outflow(outdir, height=height, thickness=thickness, window=window)
    times = result["time"]
    half = 0.5 * times[-1]
    result["second_half"] = steadiness(times, result["outflow_window"], half)
    result["second_half_single"] = steadiness(times, result["outflow"], half)
    star = star_state(Path(outdir), times[-1] * u.yr)
    result["star_offset"] = None if star is None else star[0].to_value(u.AU)
    return result


def table(result, every=1.0):
    """The measurements as a text table, a row every ``every`` yr, and the verdict (str)."""
    times = result["time"]
    lines = [f"outflow through |z| = {result['height']:g} R_in (slabs {result['thickness']:g} R_in thick), "
             f"R_in = {result['inner_radius']:g} au; rates averaged over {result['window']:g} yr; "
             f"at most {result['n_max']} particles", "",
             f"{'t [yr]':>7} {'Mdot_jet':>10} {'<Mdot_jet>':>11} {'<Mdot_acc>':>11} {'loading':>8} "
             f"{'disk':>9} {'gas':>9} {'accreted':>9}",
             f"{'':>7} {'[Msun/yr]':>10} {'[Msun/yr]':>11} {'[Msun/yr]':>11} {'':>8} {'[Msun]':>9} {'[Msun]':>9} "
             f"{'[Msun]':>9}"]
    next_row = times[0]
    for k, t in enumerate(times):
        if t + 1e-9 < next_row and k != times.size - 1:
            continue
        next_row = t + every
        lines.append(f"{t:7.2f} {result['outflow'][k]:10.3e} {result['outflow_window'][k]:11.3e} "
                     f"{result['accretion_window'][k]:11.3e} {result['loading'][k]:8.3f} {result['disk'][k]:9.3e} "
                     f"{result['gas'][k]:9.3e} {result['accreted'][k]:9.3e}")
    second, single = result["second_half"], result["second_half_single"]
    half = 0.5 * times[-1]
    loading = result["loading"][times >= half]
    lines += ["", f"second half (t >= {half:g} yr), window averages: mean {second.mean:.3e} Msun/yr, "
                  f"{100 * second.lowest:+.1f}% .. {100 * second.highest:+.1f}% about it "
                  f"(std {100 * second.relative_std:.1f}%; {second.samples} samples)",
              f"second half, single snapshots: {100 * single.lowest:+.1f}% .. {100 * single.highest:+.1f}% "
              f"(std {100 * single.relative_std:.1f}%; {np.mean(result['slab_particles'][times >= half]):.0f} "
              f"particles in the slabs on average)",
              f"mass loading Mdot_jet / Mdot_acc in the second half: mean {np.nanmean(loading):.3f}, "
              f"{np.nanmin(loading):.3f} .. {np.nanmax(loading):.3f}",
              f"supplied {result['supplied']:.3e} Msun; star at the end "
              + ("unknown" if result["star_offset"] is None else
                 "(" + ", ".join(f"{x:.3g}" for x in result["star_offset"]) + ") au"),
              f"steady (window averages within +-{100 * STEADY_WITHIN:.0f}% of the mean): "
              + ("yes" if second.within(STEADY_WITHIN) else "NO")]
    return "\n".join(lines)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("outdir", help="run output directory (with --run: where to run the long variant)")
    parser.add_argument("--run", action="store_true", help="run the accretion_disk scene's long variant first")
    parser.add_argument("--set", action="append", metavar="KEY=VALUE", help="with --run: override a parameter")
    parser.add_argument("--thickness", type=float, default=2.0, help="slab thickness in R_in (default 2)")
    parser.add_argument("--window", type=float, default=1.0, help="averaging window in yr (default 1)")
    parser.add_argument("--every", type=float, default=1.0, help="a table row every this many yr (default 1)")
    args = parser.parse_args(argv)
    if args.run:
        from diskjet.run import run_scene
        from diskjet.scenes import load_scene

        scene = load_scene("accretion_disk", overrides=args.set or [], variant="long")
        result = run_scene(scene, args.outdir, progress=False)
        print(f"ran {scene.name} variant long to {scene.t_end} in {result.run_seconds:.0f} s")
    result = measure(args.outdir, thickness=args.thickness, window=args.window)
    print(table(result, every=args.every))
    return 0 if result["second_half"].within(STEADY_WITHIN) else 1


if __name__ == "__main__":
    sys.exit(main())

"""Work-precision of the quiet disk: wall time against the surface-density drift, at several N.

The ``accretion_disk`` scene without field and infall (``infall_fraction =
0``, ``field_strength = "0 G"``) is a viscous disk in equilibrium: over a few
orbits its surface density should not change (the viscous time is ~2000 yr).
The drift is the measure of ``tests/test_disk_equilibrium.py``: the L1
change of the surface density in four annuli between 1.5 and 2.8 au,
``sum |Sigma_end - Sigma_0| / sum Sigma_0``, and the change of the aspect
ratio H/R there.
"""
import time

import numpy as np

from .common import Section, family, Table, legend, loglog, new_figure, save_figure

__all__ = ["EDGES", "profile", "run_quiet_disk", "benchmark"]

#: annuli of the measure [au]: 1.5 R_in to 0.7 R_out (R_in = 1 au, R_out = 4 au)
EDGES = np.linspace(1.5, 2.8, 5)


def profile(position, mass):
    """Surface density in the annuli :data:`EDGES` and the mass-weighted aspect ratio inside them.

    Parameters
    ----------
    position : numpy.ndarray (N, 3)
        Positions [au].
    mass : numpy.ndarray (N,)
        Masses [solar masses].

    Returns
    -------
    sigma : numpy.ndarray (4,)
        Surface density [solar masses / au^2].
    aspect : float
        ``sqrt(<(z/R)^2>)`` [1].
    """
    radius = np.hypot(position[:, 0], position[:, 1])
    annulus_mass, _ = np.histogram(radius, EDGES, weights=mass)
    sigma = annulus_mass / (np.pi * np.diff(EDGES ** 2))
    inside = (radius > EDGES[0]) & (radius < EDGES[-1])
    aspect = float(np.sqrt(np.average((position[inside, 2] / radius[inside]) ** 2, weights=mass[inside])))
    return sigma, aspect


def _state(sim):
    import astropy.units as u

    p = sim.particles
    return p.position.to_value(u.AU), p.mass.to_value(u.M_sun)


def run_quiet_disk(n, orbits, repeats=1):
    """Run the quiet disk of ``n`` particles for ``orbits`` orbits at 1 au; the fastest of ``repeats`` runs.

    Parameters
    ----------
    n : int
        Gas particles.
    orbits : float
        Simulated time [yr] (one orbit at 1 au about 1 solar mass is a year).
    repeats : int
        Runs; the wall time is the smallest (the drift is the same in each).

    Returns
    -------
    dict
        ``n``, ``threads``, ``steps``, ``updates``, ``seconds`` (integration only) [s],
        ``rate`` [updates/s], ``sigma_change`` [1], ``aspect_before``, ``aspect_after`` [1].
    """
    import astropy.units as u
    import numba

    from ..scenes import load_scene

    best = None
    for _ in range(max(1, repeats)):
        scene = load_scene("accretion_disk", overrides=[f"n_particles={n}", "infall_fraction=0",
                                                        'field_strength="0 G"'])
        sim = scene.build()
        first = profile(*_state(sim))
        started = time.perf_counter()
        sim.evolve(orbits * u.yr)
        seconds = time.perf_counter() - started
        if best is None or seconds < best["seconds"]:
            best = {"seconds": seconds, "steps": sim.steps_taken, "updates": sim.particle_updates}
    last = profile(*_state(sim))
    change = float(np.abs(last[0] - first[0]).sum() / first[0].sum())
    return {"n": n, "threads": numba.get_num_threads(), **best, "rate": best["updates"] / best["seconds"],
            "sigma_change": change, "aspect_before": first[1], "aspect_after": last[1]}


@family
def benchmark(config, outdir, log=print):
    """The disk family: surface-density drift against N and wall time."""
    run_quiet_disk(200, 0.01)  # loads the compiled functions outside the timings
    rows = []
    for n in config.disk_sizes:
        row = run_quiet_disk(int(n), config.disk_orbits, config.run_repeats)
        rows.append(row)
        log(f"disk N={n}: {row['seconds']:.1f} s, surface density change {row['sigma_change']:.4f}")
    table = Table(f"Quiet disk ({config.disk_orbits:g} orbits at 1 au): wall time against surface-density drift",
                  ["N", "threads", "steps", "wall time [s]", "particle updates/s", "surface density change [1]",
                   "H/R at start [1]", "H/R at end [1]"])
    for r in rows:
        table.add(r["n"], r["threads"], r["steps"], f"{r['seconds']:.3g}", f"{r['rate']:.3g}",
                  f"{r['sigma_change']:.4f}", f"{r['aspect_before']:.4f}", f"{r['aspect_after']:.4f}")
    table.notes.append(f"Fastest of {config.run_repeats} run(s); integration only (set-up excluded). Surface "
                       "density change: L1 over four annuli between 1.5 and 2.8 au (the test's tolerance is 0.05).")
    fig, (ax,) = new_figure()
    loglog(ax, [r["sigma_change"] for r in rows], [r["seconds"] for r in rows], "o-", label="diskjet")
    for r in rows:
        ax.annotate(f"N={r['n']}", (r["sigma_change"], r["seconds"]), textcoords="offset points", xytext=(4, 4),
                    fontsize=7)
    ax.set_xlabel("surface density change, L1 over 1.5-2.8 au [1]")
    ax.set_ylabel("wall time [s]")
    ax.set_title(f"Quiet disk, {config.disk_orbits:g} orbits, {rows[0]['threads'] if rows else 0} thread(s)")
    legend(ax)
    figure = save_figure(fig, outdir / "work_precision_disk.png")
    text = ("The `accretion_disk` scene with `infall_fraction=0` and `field_strength=\"0 G\"`: a viscous disk in "
            "equilibrium around a 1 solar-mass sink (hydro + sink gravity). Measure of "
            "`tests/test_disk_equilibrium.py`.")
    return Section("disk", "Disk equilibrium", text, [table], [figure], {"rows": rows})

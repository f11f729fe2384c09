"""Work-precision of the 3D Sod shock tube: wall time against the L1 density error; diskjet, Phantom and PySPH.

The problem is the ``shock_tube`` scene with its defaults (Sod 1978 in cgs,
hexagonal close-packed lattices, periodic box) at several resolutions ``n_x``
(the dense side's spacing is ``1 / n_x`` cm, as Phantom's spacing), with the
cubic and the quintic kernel, run to t = 0.2 s.  The error is that of
:func:`diskjet.validation.riemann.binned_l1`: bins of 0.01 cm over
``|x| < 0.4 cm``, each bin's mean density against the exact solution at the bin
centre, averaged over the bins that hold particles [g/cm3].

Phantom's figures (:data:`PHANTOM`) are those of its own shock set-up measured
with the same error on this machine; PySPH (Ramachandran et al. 2021), where
it can be installed, runs the same particles (positions, masses, internal
energies written by diskjet) with its compressible-flow scheme in the same
box; its end state is measured with the same function.  See
:mod:`diskjet.bench.pysph_sod` and ``docs/performance/shocks.md``.
"""
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from .common import Section, family, Table, fastest_within, legend, loglog, new_figure, save_figure

__all__ = ["SOD", "KERNELS", "PHANTOM", "sod_l1_errors", "run_diskjet", "run_pysph", "pysph_available", "benchmark"]

#: Sod's states: (rho_l [g/cm3], u_l [cm/s], p_l [Ba], rho_r, u_r, p_r, gamma)
SOD = (1.0, 0.0, 1.0, 0.125, 0.0, 0.1, 1.4)

#: kernels of the diagram, each with the scene's h_fact (cubic 1.3, quintic 1.0)
KERNELS = ("cubic", "quintic")

#: Phantom 2026.0.1 on its own shock set-up (quintic kernel, h_fact 1.0, close-packed lattice, fixed boundaries),
#: measured on this machine with 2 threads and the error of :func:`sod_l1_errors`: (spacing [cm], N, L1 density
#: [g/cm3], wall time [s]); the spacing is diskjet's 1 / n_x
PHANTOM = ((1.0 / 64, 20736, 0.0172, 22.6), (1.0 / 128, 41472, 0.0097, 83.0))


def sod_l1_errors(x, density, velocity, pressure, t):
    """L1 errors of density, velocity and pressure of a Sod tube against the exact solution.

    Parameters
    ----------
    x : numpy.ndarray
        Particle positions along the tube [cm].
    density, velocity, pressure : numpy.ndarray
        Density [g/cm3], x velocity [cm/s] and pressure [Ba] of the particles.
    t : float
        Time of the state [s].

    Returns
    -------
    tuple of float
        L1 errors of density [g/cm3], velocity [cm/s] and pressure [Ba]
        (:func:`diskjet.validation.riemann.binned_l1`, bins of 0.01 cm over ``|x| < 0.4`` cm).
    """
    from ..validation.riemann import binned_l1

    return binned_l1(x, (density, velocity, pressure), t, SOD[:6], SOD[6])


def _scene(n_x, kernel="cubic"):
    from ..scenes import load_scene

    return load_scene("shock_tube", overrides=[f"n_x={n_x}", f'kernel="{kernel}"'])


def run_diskjet(n_x, t_end=0.2, repeats=1, threads=None, kernel="cubic"):
    """Run the Sod tube with diskjet at resolution ``n_x``; the fastest of ``repeats`` runs.

    Parameters
    ----------
    n_x : int
        Resolution (see the ``shock_tube`` scene): the dense side's spacing is ``1 / n_x`` cm.
    t_end : float
        End time [s].
    repeats : int
        Runs; the wall time is the smallest, the error that of the last (all are the same).
    threads : int, optional
        Numba threads (default: as many as Numba has).
    kernel : str
        Smoothing kernel (with the scene's h_fact for it).

    Returns
    -------
    dict
        ``n_x``, ``kernel``, ``n`` (particles), ``steps``, ``updates`` (particle updates),
        ``seconds`` (wall time of the integration, set-up excluded) [s],
        ``rate`` [updates/s], ``l1_density`` [g/cm3], ``l1_velocity`` [cm/s],
        ``l1_pressure`` [Ba], ``threads``.
    """
    import astropy.units as u
    import numba

    from .common import numba_threads

    best = None
    with numba_threads(threads or numba.config.NUMBA_NUM_THREADS) as used:
        for _ in range(max(1, repeats)):
            sim = _scene(n_x, kernel).build()
            started = time.perf_counter()
            sim.evolve(t_end * u.s)
            seconds = time.perf_counter() - started
            if best is None or seconds < best["seconds"]:
                best = {"seconds": seconds, "steps": sim.steps_taken, "updates": sim.particle_updates}
    p = sim.particles
    errors = sod_l1_errors(p.position[:, 0].to_value(u.cm), p.density.to_value(u.g / u.cm ** 3),
                           p.velocity[:, 0].to_value(u.cm / u.s), p.pressure.to_value(u.Ba), t_end)
    return {"n_x": n_x, "kernel": kernel, "n": sim.n, "threads": used, **best,
            "rate": best["updates"] / best["seconds"], "l1_density": errors[0], "l1_velocity": errors[1],
            "l1_pressure": errors[2]}


def pysph_available(python=None):
    """Whether ``python`` (default: this interpreter) can import PySPH, and why not.

    Parameters
    ----------
    python : str, optional
        Path of a Python interpreter.

    Returns
    -------
    (bool, str)
        Availability and a one-line reason or the PySPH version.
    """
    cmd = [python or sys.executable, "-c", "import pysph; print(pysph.__version__)"]
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    except (OSError, subprocess.TimeoutExpired) as error:
        return False, f"could not start {cmd[0]}: {error}"
    if done.returncode != 0:
        last = (done.stderr.strip().splitlines() or ["no output"])[-1]
        return False, f"`import pysph` fails in {cmd[0]}: {last}"
    return True, f"PySPH {done.stdout.strip()}"


def run_pysph(n_x, t_end=0.2, python=None, timeout=900.0, threads=None, workdir=None):
    """Run the same Sod tube with PySPH in a subprocess and measure it like diskjet's.

    Parameters
    ----------
    n_x : int
        Resolution; the particles are those of diskjet's ``shock_tube`` scene.
    t_end : float
        End time [s].
    python : str, optional
        Interpreter with PySPH (default: this one).
    timeout : float
        Longest the run may take [s].
    threads : int, optional
        OpenMP threads of PySPH (default: as many as Numba has here).
    workdir : path, optional
        Folder for PySPH's files (default: a temporary folder).

    Returns
    -------
    dict
        As :func:`run_diskjet`, plus ``compile_seconds`` (PySPH's code
        generation and C++ compilation, not in ``seconds``) [s]; or
        ``{"n_x": ..., "failed": reason}``.
    """
    import numba

    sim = _scene(n_x).build()
    sim.initialise()  # smoothing lengths of the initial state, as the PySPH start
    s = sim.state
    lower, period = sim.box_lower, sim.period  # code units are cm, g, s
    threads = threads or numba.config.NUMBA_NUM_THREADS
    script = Path(__file__).with_name("pysph_sod.py")
    with tempfile.TemporaryDirectory(dir=workdir) as tmp:
        tmp = Path(tmp)
        np.savez(tmp / "initial.npz", position=s["position"], velocity=s["velocity"], mass=s["mass"],
                 internal_energy=s["internal_energy"], smoothing_length=s["smoothing_length"],
                 lower=lower, upper=lower + period, gamma=SOD[6], t_end=t_end)
        env = dict(os.environ, OMP_NUM_THREADS=str(threads))
        cmd = [python or sys.executable, str(script), str(tmp / "initial.npz"), str(tmp / "final.npz"),
               "--output-dir", str(tmp / "pysph"), "--threads", str(threads)]
        try:
            done = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env, cwd=tmp)
        except subprocess.TimeoutExpired:
            return {"n_x": n_x, "n": sim.n, "failed": f"stopped after {timeout:.0f} s (the time limit of a run)"}
        if done.returncode != 0:
            tail = " ".join((done.stderr or done.stdout).strip().splitlines()[-3:])[-400:]
            return {"n_x": n_x, "n": sim.n, "failed": f"exit status {done.returncode}: {tail}"}
        final = np.load(tmp / "final.npz")
        info = json.loads(str(final["info"]))
    errors = sod_l1_errors(final["x"], final["density"], final["velocity_x"], final["pressure"], t_end)
    return {"n_x": n_x, "n": int(final["x"].size), "threads": threads, "seconds": info["seconds"],
            "compile_seconds": info["compile_seconds"], "steps": info["steps"],
            "updates": info["steps"] * int(final["x"].size),
            "rate": info["steps"] * int(final["x"].size) / info["seconds"], "scheme": info["scheme"],
            "version": info["version"], "l1_density": errors[0], "l1_velocity": errors[1],
            "l1_pressure": errors[2]}


def _warm_up(t_end):
    # loads (or compiles) the Numba functions outside the timings
    for kernel in KERNELS:
        run_diskjet(32, t_end=min(t_end, 0.005), kernel=kernel)


def _phantom_comparison(rows):
    """Rows of the comparison with Phantom: for each of its runs, the fastest diskjet run of each kernel as accurate."""
    table = Table("Sod shock tube: diskjet against Phantom's figures at equal or smaller L1 density error",
                  ["Phantom spacing [cm]", "Phantom N", "threads", "Phantom L1 density [g/cm3]", "Phantom wall [s]",
                   "diskjet kernel", "diskjet n_x", "diskjet N", "diskjet L1 density [g/cm3]", "diskjet wall [s]",
                   "wall-time ratio Phantom/diskjet"])
    results = []
    for spacing, n, error, seconds in PHANTOM:
        for kernel in KERNELS:
            points = [{"error": r["l1_density"], "seconds": r["seconds"], "row": r} for r in rows
                      if r["kernel"] == kernel]
            match = fastest_within(points, error)
            label = f"1/{round(1.0 / spacing)}"
            if match is None:
                table.add(label, n, 2, f"{error:.4f}", f"{seconds:.3g}", kernel, "-", "-", "none as accurate", "-",
                          "-")
                results.append({"spacing": spacing, "kernel": kernel, "ratio": None})
                continue
            mine = match["row"]
            table.add(label, n, 2, f"{error:.4f}", f"{seconds:.3g}", kernel, mine["n_x"], mine["n"],
                      f"{mine['l1_density']:.4f}", f"{mine['seconds']:.3g}", f"{seconds / mine['seconds']:.1f}")
            results.append({"spacing": spacing, "kernel": kernel, "ratio": seconds / mine["seconds"],
                            "threads": mine["threads"]})
    table.notes.append("Phantom 2026.0.1, its shock set-up (quintic, h_fact 1.0, fixed boundaries), measured on this "
                       "machine with 2 threads and the same error; its spacing is diskjet's 1 / n_x (the same "
                       "particles per volume). For each, the fastest diskjet run of each kernel whose L1 density "
                       "error is at most Phantom's; diskjet's threads are those of the table above.")
    return table, results


@family
def benchmark(config, outdir, log=print):
    """The shock-tube family: diskjet (cubic and quintic) at ``config.sod_sizes``, PySPH at ``config.pysph_sizes``."""
    _warm_up(config.sod_t_end)
    rows = []
    for kernel in KERNELS:
        for n_x in config.sod_sizes:
            row = run_diskjet(n_x, config.sod_t_end, config.run_repeats, kernel=kernel)
            rows.append(row)
            log(f"sod diskjet {kernel} n_x={n_x} N={row['n']}: {row['seconds']:.2f} s, "
                f"L1(rho) {row['l1_density']:.4f}")
    peers = []
    peer_note = "PySPH was not asked for (no --pysph-sizes)."
    if config.pysph_sizes:
        ok, why = pysph_available(config.pysph_python)
        if ok:
            peer_note = f"{why}, run in a subprocess by `{config.pysph_python or sys.executable}`."
            for n_x in config.pysph_sizes:
                row = run_pysph(n_x, config.sod_t_end, config.pysph_python, config.pysph_timeout)
                peers.append(row)
                log(f"sod pysph n_x={n_x}: " + (row.get("failed") or
                                               f"{row['seconds']:.2f} s, L1(rho) {row['l1_density']:.4f}"))
        else:
            peer_note = f"PySPH skipped: {why}."
    threads = rows[0]["threads"] if rows else 0
    table = Table("Sod shock tube (3D, t = 0.2 s): wall time against L1 error",
                  ["code", "kernel", "n_x", "N", "threads", "steps", "wall time [s]", "particle updates/s",
                   "L1 density [g/cm3]", "L1 velocity [cm/s]", "L1 pressure [Ba]"])
    for row in rows:
        table.add("diskjet", row["kernel"], row["n_x"], row["n"], row["threads"], row["steps"],
                  f"{row['seconds']:.3g}", f"{row['rate']:.3g}", f"{row['l1_density']:.4f}",
                  f"{row['l1_velocity']:.4f}", f"{row['l1_pressure']:.4f}")
    for spacing, n, error, seconds in PHANTOM:
        table.add("Phantom 2026.0.1 (figures)", "quintic", round(1.0 / spacing), n, 2, "-", f"{seconds:.3g}", "-",
                  f"{error:.4f}", "-", "-")
    for row in peers:
        if "failed" in row:
            table.add("PySPH", "cubic", row["n_x"], row["n"], "-", "-", "-", "-", "-", "-",
                      f"failed: {row['failed']}")
        else:
            table.add(f"PySPH ({row['scheme']})", "cubic", row["n_x"], row["n"], row["threads"], row["steps"],
                      f"{row['seconds']:.3g}", f"{row['rate']:.3g}", f"{row['l1_density']:.4f}",
                      f"{row['l1_velocity']:.4f}", f"{row['l1_pressure']:.4f}")
    table.notes.append(f"Wall time of the integration (set-up excluded; PySPH's code generation and compilation "
                       f"excluded), fastest of {config.run_repeats} run(s) for diskjet, one run for PySPH. "
                       f"n_x: the dense side's nearest-neighbour spacing is 1/n_x cm (Phantom's spacing).")
    table.notes.append(peer_note)
    phantom, phantom_results = _phantom_comparison(rows)
    comparison = Table("Sod shock tube: diskjet against PySPH at equal or smaller L1 density error",
                       ["PySPH n_x", "PySPH N", "threads", "PySPH L1 density [g/cm3]", "PySPH updates/s",
                        "diskjet n_x", "diskjet N", "diskjet L1 density [g/cm3]", "diskjet updates/s",
                        "update-rate ratio diskjet/PySPH", "wall-time ratio PySPH/diskjet"])
    results = {"threads": threads, "phantom": phantom_results}
    ratios = []
    cubic = [r for r in rows if r["kernel"] == "cubic"]  # PySPH runs the cubic kernel
    for peer in peers:
        if "failed" in peer:
            continue
        points = [{"error": r["l1_density"], "seconds": r["seconds"], "row": r} for r in cubic]
        match = fastest_within(points, peer["l1_density"])
        if match is None:
            comparison.add(peer["n_x"], peer["n"], peer["threads"], f"{peer['l1_density']:.4f}",
                           f"{peer['rate']:.3g}", "-", "-", "none as accurate", "-", "-", "-")
            continue
        mine = match["row"]
        ratio = mine["rate"] / peer["rate"]
        ratios.append(ratio)
        comparison.add(peer["n_x"], peer["n"], peer["threads"], f"{peer['l1_density']:.4f}", f"{peer['rate']:.3g}",
                       mine["n_x"], mine["n"], f"{mine['l1_density']:.4f}", f"{mine['rate']:.3g}", f"{ratio:.1f}",
                       f"{peer['seconds'] / mine['seconds']:.1f}")
    comparison.notes.append("For each PySPH run, the fastest diskjet run (cubic kernel, as PySPH's) whose L1 density "
                            "error is at most PySPH's. Particle updates/s = particles x steps / wall time of each "
                            "code's own run.")
    if ratios:
        results["pysph_rate_ratio"] = min(ratios)
    results["pysph_note"] = peer_note
    results["rows"] = rows
    results["peers"] = peers

    fig, (ax,) = new_figure()
    for kernel, style in zip(KERNELS, ("o-", "D-")):
        mine = [r for r in rows if r["kernel"] == kernel]
        loglog(ax, [r["l1_density"] for r in mine], [r["seconds"] for r in mine], style, label=f"diskjet {kernel}")
        for r in mine:
            ax.annotate(f"N={r['n']}", (r["l1_density"], r["seconds"]), textcoords="offset points", xytext=(4, 4),
                        fontsize=7)
    loglog(ax, [p[2] for p in PHANTOM], [p[3] for p in PHANTOM], "^:", label="Phantom (quintic, 2 threads)")
    good = [p for p in peers if "failed" not in p]
    if good:
        loglog(ax, [p["l1_density"] for p in good], [p["seconds"] for p in good], "s--", label="PySPH")
    ax.set_xlabel("L1 density error [g/cm$^3$]")
    ax.set_ylabel("wall time [s]")
    ax.set_title(f"3D Sod tube to t = {config.sod_t_end:g} s, {threads} thread(s)")
    legend(ax)
    figure = save_figure(fig, outdir / "work_precision_shock_tube.png")
    text = ("The `shock_tube` scene (Sod 1978, cgs, hexagonal close-packed lattices with rows along x, periodic box) "
            "at resolutions n_x, with the cubic (h_fact 1.3) and the quintic (h_fact 1.0) kernel. Error: "
            "`diskjet.validation.riemann.binned_l1`, bins of 0.01 cm over |x| < 0.4 cm, each bin's mean against the "
            "exact solution at the bin centre (docs/performance/shocks.md: what limited the convergence and what "
            "changed).")
    tables = [table, phantom] + ([comparison] if peers else [])
    return Section("shock_tube", "Shock tube", text, tables, [figure], results)

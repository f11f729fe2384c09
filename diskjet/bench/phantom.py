"""Phantom's default disc as a whole ``diskjet run``: wall time, peak memory and update rate against targets.

The disc of ``phantomsetup disc`` (Phantom 2026.0.1's default; the scene file
:data:`SCENE`, ``diskjet/bench/phantom_disc.toml``): a 1 solar-mass sink with
an accretion radius of 1 au, 0.05 solar masses of locally isothermal gas from 1
to 150 au with ``Sigma ~ R^-1``, ``c_s ~ R^-0.25``, ``H/R = 0.05`` at 10 au and
``alpha_SS = 0.005``, no field and no charges, in block time steps (16 bins).

Each point is ``diskjet run phantom_disc.toml`` in a fresh process, timed from
starting the process to its exit: start-up, imports, loading the compiled
functions from the Numba cache (warmed by one short run before the timed
ones), set-up of the disc, stepping, snapshots, checkpoints and the figures.
Per run the peak resident set of that process (``ru_maxrss`` of
``os.wait4``) and, from the final checkpoint's header, the steps, particle
updates and stepping wall time of the block-step path are kept; the median of
``phantom_repeats`` runs is reported.  Phantom is not run: its figures
(:data:`PHANTOM`) were measured on this machine, next to the diskjet run of
the time (:data:`DISKJET_BEFORE`).
"""
import json
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from .common import Section, Table, family, load_average

__all__ = ["SCENE", "PHANTOM", "DISKJET_BEFORE", "TARGETS", "run_disc", "benchmark"]

#: the scene file of the disc (n_particles and t_end are set per run)
SCENE = Path(__file__).with_name("phantom_disc.toml")

#: Phantom 2026.0.1 on this machine (2 threads), measured 2026-12: N -> (simulated time [yr], wall time of the run
#: alone [s], peak RSS [MB]); t = 100 code units of Phantom is 15.92 yr
PHANTOM = {100_000: (15.92, 75.8, None), 1_000_000: (1.592, 190.0, 366.0)}

#: diskjet on the same disc before the memory work (2026-12, whole process, block steps, 2 threads):
#: N -> (wall time [s], peak RSS [MB])
DISKJET_BEFORE = {100_000: (23.7, None), 1_000_000: (88.0, 1410.0)}

#: the targets: N -> (largest whole-process wall time [s], largest peak RSS [MB] or None)
TARGETS = {100_000: (15.0, None), 1_000_000: (38.0, 600.0)}

_MB = 1e6

#: seconds a run stopped by SIGTERM (its timeout) is given to finish its step and write its checkpoint
GRACE = 1800.0


def _child_env(threads):
    env = dict(os.environ)
    env["NUMBA_NUM_THREADS"] = str(threads)
    root = str(Path(__file__).resolve().parents[2])  # the code being measured, whatever the working directory
    env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


def run_disc(n, t_end_yr, outdir, threads=2, plots=True, scene=SCENE, timeout=None):
    """One ``diskjet run`` of the disc in a fresh process: wall time, peak RSS and the stepping counters.

    Parameters
    ----------
    n : int
        Gas particles.
    t_end_yr : float
        Simulated time [yr].
    outdir : path
        Output directory of the run (replaced).
    threads : int
        ``NUMBA_NUM_THREADS`` of the process.
    plots : bool
        Write the figures at the end (as ``diskjet run`` does by default).
    scene : path
        The scene file.
    timeout : float, optional
        Longest the run may take [s]: it is then sent SIGTERM, which makes it finish its step, write a
        checkpoint and exit (SIGKILL after :data:`GRACE` more seconds), and reported as not finished.

    Returns
    -------
    dict
        ``n`` (particles at the start), ``t_end`` [yr], ``threads``, ``seconds`` (process start to exit) [s],
        ``peak_bytes`` (peak RSS of the process) [B], ``bytes_per_particle`` [B], ``steps``, ``updates``,
        ``stepping_seconds`` [s], ``rate`` (particle updates per second of stepping) [1/s],
        ``load`` (1-minute load averages before and after) [1], ``finished`` (it reached ``t_end``) and
        ``t_reached`` (simulated time of its last checkpoint) [yr].
    """
    import astropy.units as u

    from ..io.checkpoint import read_checkpoint_header
    from ..units import UnitSystem

    outdir = Path(outdir)
    cmd = [sys.executable, "-m", "diskjet.cli", "run", str(scene), "-o", str(outdir), "--overwrite", "-q",
           "--set", f"parameters.n_particles={int(n)}", "--set", f'run.t_end="{t_end_yr!r} yr"']
    if not plots:
        cmd.append("--no-plots")
    before = load_average()
    outdir.mkdir(parents=True, exist_ok=True)
    log = outdir.parent / f"{outdir.name}.log"
    with open(log, "w") as output:
        started = time.perf_counter()
        child = subprocess.Popen(cmd, stdout=output, stderr=subprocess.STDOUT, env=_child_env(threads))
        deadline = None if timeout is None else started + timeout
        stopping = None  # when SIGTERM was sent
        while True:
            pid, status, usage = os.wait4(child.pid, os.WNOHANG)
            if pid:
                break
            now = time.perf_counter()
            if deadline is not None and now > deadline and stopping is None:
                child.send_signal(signal.SIGTERM)
                stopping = now
            elif stopping is not None and now > stopping + GRACE:
                child.kill()
            time.sleep(0.05)
        seconds = time.perf_counter() - started
    child.returncode = os.waitstatus_to_exitcode(status)
    if child.returncode != 0 and stopping is None:
        raise RuntimeError(f"diskjet run of N = {n} failed ({child.returncode}): {log.read_text()[-2000:]}")
    checkpoint = outdir / "checkpoint.npz"
    header = read_checkpoint_header(checkpoint) if checkpoint.exists() else None
    peak = usage.ru_maxrss * 1024.0  # KiB on Linux
    counters = {"steps": 0, "updates": 0, "stepping_seconds": 0.0, "t_reached": 0.0}
    if header is not None:
        units = UnitSystem.from_dict(header["units"])
        counters = {"steps": int(header["steps_taken"]), "updates": int(header["particle_updates"]),
                    "stepping_seconds": float(header["wall_time"]),
                    "t_reached": float(units.to_physical(header["time"], "time").to_value(u.yr))}
    return {"n": int(n), "t_end": float(t_end_yr), "threads": int(threads), "seconds": seconds, "peak_bytes": peak,
            "bytes_per_particle": peak / int(n), **counters,
            "rate": counters["updates"] / max(counters["stepping_seconds"], 1e-9), "load": (before, load_average()),
            "finished": child.returncode == 0}


def _median_run(runs):
    """The run of median wall time (the lower middle one of an even number), with the spread of the wall times."""
    ordered = sorted(runs, key=lambda r: r["seconds"])
    middle = dict(ordered[(len(ordered) - 1) // 2])
    middle["seconds"] = statistics.median(r["seconds"] for r in runs)
    middle["peak_bytes"] = statistics.median(r["peak_bytes"] for r in runs)
    middle["bytes_per_particle"] = middle["peak_bytes"] / middle["n"]
    middle["min_seconds"], middle["max_seconds"] = ordered[0]["seconds"], ordered[-1]["seconds"]
    middle["runs"] = len(runs)
    middle["all_seconds"] = [r["seconds"] for r in runs]
    middle["all_peak_bytes"] = [r["peak_bytes"] for r in runs]
    return middle


def _verdict(value, limit):
    return "-" if limit is None else ("met" if value <= limit else "not met")


@family
def benchmark(config, outdir, log=print):
    """The phantom_disc family: Phantom's default disc as a whole ``diskjet run``, against the targets."""
    threads = config.phantom_threads
    ends = config.phantom_t_end
    if config.phantom_sizes and len(ends) not in (1, len(config.phantom_sizes)):
        raise ValueError(f"phantom_t_end needs one time or one per size ({len(config.phantom_sizes)}), got "
                         f"{len(ends)}")
    ends = ends * len(config.phantom_sizes) if len(ends) == 1 else ends
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        # loads (or writes) the Numba cache, so that the timed runs start warm
        run_disc(1000, 0.01, Path(tmp) / "warm", threads=threads, plots=True)
        for n, t_end in zip(config.phantom_sizes, ends):
            runs = []
            for k in range(max(1, config.phantom_repeats)):
                runs.append(run_disc(n, t_end, Path(tmp) / f"n{n}-{k}", threads=threads))
                r = runs[-1]
                log(f"phantom_disc N={n} to {t_end:g} yr, run {k + 1}: {r['seconds']:.1f} s, peak RSS "
                    f"{r['peak_bytes'] / _MB:.0f} MB, {r['rate']:.3g} updates/s (load {r['load'][0]:.1f})")
            rows.append(_median_run(runs))
        large = []
        for n in config.phantom_large_sizes:
            r = run_disc(n, config.phantom_large_t_end, Path(tmp) / f"large{n}", threads=threads,
                         timeout=config.phantom_large_timeout)
            large.append(r)
            log(f"phantom_disc N={n} to {config.phantom_large_t_end:g} yr: {r['seconds']:.0f} s, peak RSS "
                f"{r['peak_bytes'] / _MB:.0f} MB ({r['bytes_per_particle']:.0f} B/particle), "
                f"{'finished' if r['finished'] else 'stopped at t = %.3g yr' % r['t_reached']}")
    table = Table("Whole `diskjet run` of the disc (process start to exit)",
                  ["N", "t_end [yr]", "threads", "runs", "wall time, median [s]", "min-max [s]",
                   "peak RSS, median [MB]", "peak RSS per particle [B]", "steps", "particle updates",
                   "stepping [s]", "particle updates/s (block steps)", "load (before / after the median run)",
                   "target: wall [s]", "verdict", "target: peak RSS [MB]", "verdict"])
    for r in rows:
        wall, memory = TARGETS.get(r["n"], (None, None))
        judged = r["n"] in PHANTOM and abs(r["t_end"] - PHANTOM[r["n"]][0]) < 1e-9
        r["wall_verdict"] = _verdict(r["seconds"], wall) if judged or wall is None else "not judged (other t_end)"
        r["memory_verdict"] = _verdict(r["peak_bytes"] / _MB, memory)
        table.add(r["n"], f"{r['t_end']:g}", r["threads"], r["runs"], f"{r['seconds']:.1f}",
                  f"{r['min_seconds']:.1f}-{r['max_seconds']:.1f}", f"{r['peak_bytes'] / _MB:.0f}",
                  f"{r['bytes_per_particle']:.0f}", r["steps"], r["updates"], f"{r['stepping_seconds']:.1f}",
                  f"{r['rate']:.3g}", f"{r['load'][0]:.1f} / {r['load'][1]:.1f}",
                  "-" if wall is None else f"{wall:g}", r["wall_verdict"], "-" if memory is None else f"{memory:g}",
                  r["memory_verdict"])
    table.notes.append("Each run is `python -m diskjet.cli run diskjet/bench/phantom_disc.toml --set "
                       "parameters.n_particles=N --set 'run.t_end=\"T yr\"'` in a fresh process with "
                       f"NUMBA_NUM_THREADS={threads}, figures included; wall time from starting the process to its "
                       "exit. The Numba cache was warm (a 1000-particle run before the timed ones). Peak RSS: "
                       "`ru_maxrss` of the process (os.wait4), 1 MB = 1e6 B. Steps, updates and stepping time: the "
                       "final checkpoint's counters (the block-step substeps and the particle updates they made).")
    anchors = Table("Phantom 2026.0.1 and diskjet before, on the same disc (measured 2026-12 on this machine, 2 "
                    "threads)",
                    ["N", "t_end [yr]", "threads", "Phantom wall (run only) [s]", "Phantom peak RSS [MB]",
                     "diskjet before: wall (whole process) [s]", "diskjet before: peak RSS [MB]"])
    for n, (t_end, seconds, peak) in PHANTOM.items():
        before_wall, before_peak = DISKJET_BEFORE[n]
        anchors.add(n, f"{t_end:g}", 2, f"{seconds:g}", "-" if peak is None else f"{peak:g}", f"{before_wall:g}",
                    "-" if before_peak is None else f"{before_peak:g}")
    anchors.notes.append("Phantom is not run by this benchmark: these are the project's measurements of 2026-12 "
                         "(Phantom's t = 100 is 15.92 yr). Phantom's time is its run alone; diskjet's the whole "
                         "process.")
    tables = [table, anchors]
    if large:
        big = Table("Large runs of the disc: time and memory (one run each)",
                    ["N", "t_end [yr]", "threads", "reached [yr]", "wall time [s]", "stepping [s]",
                     "set-up, output and figures [s]", "peak RSS [GB]", "peak RSS per particle [B]", "steps",
                     "particle updates", "particle updates/s (block steps)", "load (before / after)"])
        for r in large:
            big.add(r["n"], f"{r['t_end']:g}", r["threads"],
                    f"{r['t_reached']:.4g}" + ("" if r["finished"] else " (stopped)"), f"{r['seconds']:.0f}",
                    f"{r['stepping_seconds']:.0f}", f"{r['seconds'] - r['stepping_seconds']:.0f}",
                    f"{r['peak_bytes'] / 1e9:.2f}", f"{r['bytes_per_particle']:.0f}", r["steps"], r["updates"],
                    f"{r['rate']:.3g}", f"{r['load'][0]:.1f} / {r['load'][1]:.1f}")
        big.notes.append(f"The same whole `diskjet run` (figures included), one run, stopped by SIGTERM after "
                         f"{config.phantom_large_timeout:g} s if it had not finished (it then finishes its step and "
                         "writes a checkpoint: `reached` is that checkpoint's time). The machine has "
                         f"{os.sysconf('SC_PHYS_PAGES') * os.sysconf('SC_PAGE_SIZE') / 2 ** 30:.0f} GiB of memory.")
        tables.append(big)
    text = ("Phantom's default disc (`phantomsetup disc`): a 1 solar-mass sink (accretion radius 1 au), 0.05 "
            "solar masses of locally isothermal gas from 1 to 150 au, Sigma ~ R^-1, c_s ~ R^-0.25, H/R = 0.05 at "
            "10 au, alpha_SS = 0.005, no field, block time steps (16 bins): the scene file "
            "`diskjet/bench/phantom_disc.toml`.")
    return Section("phantom_disc", "Phantom's default disc, whole run", text, tables, [],
                   {"rows": rows, "large": large})


def _main(argv):
    """``python -m diskjet.bench.phantom N T_END_YR OUTDIR [THREADS]``: one run, its numbers as JSON."""
    n, t_end, outdir = int(float(argv[0])), float(argv[1]), Path(argv[2])
    threads = int(argv[3]) if len(argv) > 3 else 2
    print(json.dumps(run_disc(n, t_end, outdir, threads=threads)))
    return 0


if __name__ == "__main__" and len(sys.argv) >= 4:
    sys.exit(_main(sys.argv[1:]))

"""Scaling of a disk step with N and threads, memory per particle, and the time to the first step.

Step time and memory: the quiet disk of the ``accretion_disk`` scene (no field,
no infall: hydro + sink gravity; optionally with tree self-gravity), one fresh
Python process per N so that each peak memory is its own.  The process first
builds and steps a 1000-particle disk (the interpreter, the imports and the
compiled functions: the *baseline*), then builds the N-particle disk, takes
one step (the smoothing lengths settle) and times ``repeats`` further steps
for each thread count (the fastest is kept).  Memory is the peak resident set
size (``VmHWM`` of ``/proc/self/status``, or ``getrusage`` elsewhere) beyond
the baseline, per particle; on Linux the peak is also reset after the set-up,
so that the peak of the stepping alone is reported too.

Time to the first step: two successive fresh processes that load a scene,
build it and take one step; the time from starting the process to the end of
that step.  The first of the two starts with an empty Numba cache (it
compiles) when ``cold_cache`` is set, the second loads what the first wrote.
"""
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from .common import Section, family, Table, legend, loglog, loglog_slope, new_figure, save_figure

__all__ = ["disk_simulation", "peak_rss", "reset_peak_rss", "measure_steps", "run_child", "time_to_first_step",
           "benchmark", "startup_benchmark"]

BASELINE_N = 1000


def disk_simulation(n, self_gravity=False):
    """The quiet disk (``accretion_disk`` with no field and no infall) of ``n`` particles.

    Parameters
    ----------
    n : int
        Gas particles.
    self_gravity : bool
        Add tree self-gravity of the gas (softened with h) to the sink's gravity.

    Returns
    -------
    diskjet.Simulation
    """
    from ..particles import Particles
    from ..physics.boundary import OpenBoundary
    from ..physics.gravity import CentralMass, SelfGravity
    from ..scenes import load_scene
    from ..simulation import Simulation

    scene = load_scene("accretion_disk", overrides=[f"n_particles={n}", "infall_fraction=0",
                                                    'field_strength="0 G"'])
    sim = scene.build()
    if not self_gravity:
        return sim
    # the same particles and pieces with self-gravity added (its pull on the rotation is below 1%)
    p = scene.parameters
    gas = sim.particles
    particles = Particles(position=gas.position, velocity=gas.velocity, mass=gas.mass, units=sim.units)
    return Simulation(particles, units=sim.units, hydro=sim.hydro, timestepping=sim.timestepping,
                      central_mass=CentralMass(mass=p["star_mass"], accretion_radius=p["accretion_radius"]),
                      self_gravity=SelfGravity(), boundary=OpenBoundary(escape_radius=p["escape_radius"]))


def _status_kib(field):
    try:
        with open("/proc/self/status") as status:
            for line in status:
                if line.startswith(field + ":"):
                    return float(line.split()[1])
    except OSError:
        pass
    return None


def peak_rss():
    """Peak resident set size of this process so far [KiB] (since the last :func:`reset_peak_rss`).

    Returns
    -------
    float
    """
    value = _status_kib("VmHWM")
    if value is not None:
        return value
    import resource

    return float(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)  # KiB on Linux, bytes on macOS


def reset_peak_rss():
    """Reset the peak resident set size to the current one (Linux); True when it could.

    Returns
    -------
    bool
    """
    try:
        with open("/proc/self/clear_refs", "w") as refs:
            refs.write("5")
        return True
    except OSError:
        return False


def measure_steps(sim, thread_counts, repeats):
    """Time ``repeats`` steps of ``sim`` on each thread count (after one untimed step); the fastest step.

    Parameters
    ----------
    sim : diskjet.Simulation
    thread_counts : sequence of int
    repeats : int

    Returns
    -------
    list of dict
        ``threads``, ``seconds`` (fastest step) [s], ``updates`` (particle
        updates of that step), ``rate`` [updates/s].
    """
    from .common import numba_threads

    out = []
    for threads in thread_counts:
        with numba_threads(threads) as used:
            sim.step()  # untimed: a new thread count may start threads first
            best = (np.inf, 0)
            for _ in range(max(1, repeats)):
                before = sim.particle_updates
                started = time.perf_counter()
                sim.step()
                seconds = time.perf_counter() - started
                if seconds < best[0]:
                    best = (seconds, sim.particle_updates - before)
        out.append({"threads": used, "seconds": best[0], "updates": best[1], "rate": best[1] / best[0]})
    return out


def _child(n, thread_counts, repeats, self_gravity):
    import gc

    small = disk_simulation(BASELINE_N, self_gravity)
    small.step()
    small.step()
    del small
    gc.collect()
    baseline = _status_kib("VmRSS") or peak_rss()
    started = time.perf_counter()
    sim = disk_simulation(n, self_gravity)
    sim.step()
    setup_seconds = time.perf_counter() - started
    setup_peak = peak_rss()
    reset = reset_peak_rss()
    steps = measure_steps(sim, thread_counts, repeats)
    step_peak = peak_rss()
    return {"n": sim.n, "self_gravity": self_gravity, "setup_seconds": setup_seconds, "steps": steps,
            "baseline_kib": baseline, "peak_kib": max(setup_peak, step_peak),
            "step_peak_kib": step_peak if reset else float("nan")}


def run_child(n, thread_counts, repeats, self_gravity=False, timeout=None):
    """Measure one N in a fresh process (see the module docstring).

    Parameters
    ----------
    n : int
        Gas particles.
    thread_counts : sequence of int
    repeats : int
    self_gravity : bool
    timeout : float, optional
        Longest the process may take [s].

    Returns
    -------
    dict
        ``n``, ``self_gravity``, ``setup_seconds`` [s], ``steps`` (see
        :func:`measure_steps`), ``baseline_kib``, ``peak_kib``,
        ``step_peak_kib`` [KiB], ``bytes_per_particle`` and
        ``step_bytes_per_particle`` (peak beyond the baseline / N) [B].
    """
    cmd = [sys.executable, "-m", "diskjet.bench.scaling", "--child", str(int(n)), ",".join(map(str, thread_counts)),
           str(repeats), "1" if self_gravity else "0"]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, check=False)
    if done.returncode != 0:
        raise RuntimeError(f"the scaling process for N = {n} failed ({done.returncode}): {done.stderr[-2000:]}")
    result = json.loads(done.stdout.strip().splitlines()[-1])
    result["bytes_per_particle"] = (result["peak_kib"] - result["baseline_kib"]) * 1024.0 / result["n"]
    result["step_bytes_per_particle"] = (result["step_peak_kib"] - result["baseline_kib"]) * 1024.0 / result["n"]
    return result


_FIRST_STEP = """
import json, sys, time
from diskjet.scenes import load_scene
imported = time.time()
scene = load_scene(sys.argv[1])
sim = scene.build()
built = time.time()
sim.step()
print(json.dumps({"imported": imported, "built": built, "stepped": time.time(), "n": sim.n}))
"""


def time_to_first_step(scene="accretion_disk", cold_cache=True, runs=2):
    """Seconds from starting a fresh process to the end of its first step, for ``runs`` successive processes.

    Parameters
    ----------
    scene : str
        Built-in scene (its defaults).
    cold_cache : bool
        Give the processes an empty Numba cache folder of their own
        (``NUMBA_CACHE_DIR``): the first compiles, the next load its cache.
    runs : int
        Successive processes.

    Returns
    -------
    list of dict
        Per run: ``n``, ``import_seconds``, ``build_seconds``, ``first_step_seconds``
        (each from the process start) [s].
    """
    out = []
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ)
        if cold_cache:
            env["NUMBA_CACHE_DIR"] = cache
        for _ in range(runs):
            started = time.time()
            done = subprocess.run([sys.executable, "-c", _FIRST_STEP, scene], capture_output=True, text=True,
                                  env=env, check=False)
            if done.returncode != 0:
                raise RuntimeError(f"the first-step process failed ({done.returncode}): {done.stderr[-2000:]}")
            t = json.loads(done.stdout.strip().splitlines()[-1])
            out.append({"n": t["n"], "import_seconds": t["imported"] - started,
                        "build_seconds": t["built"] - started, "first_step_seconds": t["stepped"] - started})
    return out


@family
def benchmark(config, outdir, log=print):
    """The scaling family: step time against N and threads, memory per particle."""
    results = []
    cases = [(n, False) for n in config.scaling_sizes] + [(n, True) for n in config.self_gravity_sizes]
    for n, gravity in cases:
        big = n >= 500_000
        result = run_child(n, config.threads, max(2, config.repeats - 1) if big else config.repeats, gravity)
        results.append(result)
        for s in result["steps"]:
            log(f"scaling N={result['n']} self-gravity={gravity} threads={s['threads']}: {s['seconds']:.3g} s/step, "
                f"{s['rate']:.3g} updates/s; {result['bytes_per_particle']:.0f} B/particle")
    table = Table("Disk step (hydro + sink gravity) against N and threads",
                  ["N", "self-gravity", "threads", "step time [s]", "particle updates/s", "speed-up over 1 thread",
                   "set-up + first step [s]"])
    for r in results:
        one = next((s["seconds"] for s in r["steps"] if s["threads"] == 1), float("nan"))
        for s in r["steps"]:
            table.add(r["n"], "tree" if r["self_gravity"] else "no", s["threads"], f"{s['seconds']:.3g}",
                      f"{s['rate']:.3g}", f"{one / s['seconds']:.2f}", f"{r['setup_seconds']:.3g}")
    plain = [r for r in results if not r["self_gravity"]]
    slopes = {}
    for threads in config.threads:
        xs = [r["n"] for r in plain]
        ys = [next(s["seconds"] for s in r["steps"] if s["threads"] == threads) for r in plain]
        slopes[threads] = loglog_slope(xs, ys)
    table.notes.append("One fresh process per N; fastest of the repeated steps after a first step. Log-log slope "
                       "of step time against N: " + ", ".join(f"{slopes[t]:.3f} on {t} thread(s)" for t in slopes)
                       + " (1 is linear; N log N gives slightly above 1).")
    memory = Table("Peak memory against N",
                   ["N", "self-gravity", "threads", "baseline RSS [MiB]", "peak RSS [MiB]",
                    "peak beyond baseline per particle [B]", "stepping peak beyond baseline per particle [B]"])
    for r in results:
        memory.add(r["n"], "tree" if r["self_gravity"] else "no", "/".join(str(s["threads"]) for s in r["steps"]),
                   f"{r['baseline_kib'] / 1024:.0f}", f"{r['peak_kib'] / 1024:.0f}", f"{r['bytes_per_particle']:.0f}",
                   "-" if not np.isfinite(r["step_bytes_per_particle"]) else f"{r['step_bytes_per_particle']:.0f}")
    memory.notes.append(f"Baseline: the resident set after importing diskjet and stepping a {BASELINE_N}-particle "
                        "disk (interpreter, libraries, compiled functions). Peak: the highest resident set of the "
                        "process (set-up of the initial conditions included); stepping peak: the highest after the "
                        "set-up (the peak is reset there).")

    fig, (ax, mem) = new_figure(2)
    for threads in config.threads:
        xs = [r["n"] for r in plain]
        ys = [next(s["seconds"] for s in r["steps"] if s["threads"] == threads) for r in plain]
        loglog(ax, xs, ys, "o-", label=f"{threads} thread(s), slope {slopes[threads]:.2f}")
    gravity_rows = [r for r in results if r["self_gravity"]]
    for threads in config.threads:
        if gravity_rows:
            loglog(ax, [r["n"] for r in gravity_rows],
                      [next(s["seconds"] for s in r["steps"] if s["threads"] == threads) for r in gravity_rows],
                      "^", label=f"with tree self-gravity, {threads} thread(s)")
    if plain:
        ns = np.array([plain[0]["n"], plain[-1]["n"]], dtype=float)
        first = next(s["seconds"] for s in plain[0]["steps"] if s["threads"] == config.threads[0])
        loglog(ax, ns, first * ns / ns[0], "k:", label="proportional to N")
    ax.set_xlabel("N [particles]")
    ax.set_ylabel("wall time per step [s]")
    ax.set_title("Quiet disk: hydro + sink gravity")
    legend(ax, fontsize=7)
    mem.semilogx([r["n"] for r in plain], [r["bytes_per_particle"] for r in plain], "o-", label="peak (with set-up)")
    mem.semilogx([r["n"] for r in plain], [r["step_bytes_per_particle"] for r in plain], "s-", label="stepping peak")
    mem.axhline(1024, color="gray", ls=":", label="1 KiB per particle")
    mem.set_xlabel("N [particles]")
    mem.set_ylabel("peak RSS beyond baseline per particle [B]")
    legend(mem, fontsize=7)
    figure = save_figure(fig, outdir / "scaling.png")
    text = ("The quiet disk (`accretion_disk`, `infall_fraction=0`, `field_strength=\"0 G\"`: hydro with the "
            "Shakura-Sunyaev viscosity, a 1 solar-mass sink, open boundary), one fresh process per N.")
    return Section("scaling", "Scaling and memory", text, [table, memory], [figure],
                   {"results": results, "slopes": slopes})


@family
def startup_benchmark(config, outdir, log=print):
    """Time to the first step of two successive fresh processes."""
    runs = time_to_first_step(config.startup_scene, config.cold_cache)
    table = Table(f"Time from process start to the first completed step (`{config.startup_scene}` defaults)",
                  ["run", "N", "threads", "Numba cache", "imports done [s]", "scene built [s]",
                   "first step done [s]"])
    import numba

    for k, r in enumerate(runs):
        cache = ("empty (compiles)" if k == 0 else "written by run 1") if config.cold_cache else "existing"
        table.add(k + 1, r["n"], numba.config.NUMBA_NUM_THREADS, cache, f"{r['import_seconds']:.2f}",
                  f"{r['build_seconds']:.2f}", f"{r['first_step_seconds']:.2f}")
        log(f"first step, run {k + 1}: {r['first_step_seconds']:.2f} s")
    table.notes.append("Each run is a new Python process (`python -c`: import diskjet, load the scene, build it, "
                       "one step); times from just before the process is started.")
    return Section("startup", "Time to first step", "", [table], [], {"runs": runs})


def _main(argv):
    n, threads, repeats, gravity = argv
    result = _child(int(n), [int(t) for t in threads.split(",")], int(repeats), gravity == "1")
    print(json.dumps(result))
    return 0


if __name__ == "__main__" and len(sys.argv) == 6 and sys.argv[1] == "--child":
    sys.exit(_main(sys.argv[2:]))

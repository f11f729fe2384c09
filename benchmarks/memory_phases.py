"""Where the resident memory of a whole ``diskjet run`` goes: the peak RSS of each phase of the run.

Run with ``python -m benchmarks.memory_phases SCENE.toml [--set KEY=VALUE ...] [--interval 0.005]``.

The run is ``diskjet run SCENE.toml`` in a child process (``diskjet.cli.main``)
whose functions of each phase are wrapped to write a line into a marker file
when they start and end: building the scene, the first density pass
(``Simulation.initialise``), diagnostics rows, checkpoints, snapshots, the
stepping (``Simulation.evolve``) and each figure (with ``MEMORY_PHASES_DETAIL=1``
in the environment also the parts of a block-step substep: reorder, tree,
forces, limiter, desired steps, the finite check and the next cycle's plan).  The parent reads the
child's ``VmRSS`` from ``/proc/PID/status`` every ``interval`` seconds (the
compiled kernels hold the GIL of the child, so a thread in the child would
miss their peaks) and reports, per phase, the largest RSS sampled while it
ran and its rise over the RSS when it started; the child's ``VmHWM`` at its end
and ``getrusage(RUSAGE_CHILDREN).ru_maxrss`` give the true peak.

Linux only (``/proc``).  The code run is the one ``PYTHONPATH`` points at.
"""
import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: the child: wraps the functions of each phase, then runs the command line
CHILD = r"""
import functools, json, os, sys, time
marks = open(sys.argv[1], "w", buffering=1)

def mark(label, what):
    marks.write(json.dumps([time.monotonic(), label, what]) + "\n")

def wrap(owner, name, label):
    original = getattr(owner, name)

    @functools.wraps(original)
    def wrapped(*args, **kwargs):
        mark(label, "begin")
        try:
            return original(*args, **kwargs)
        finally:
            mark(label, "end")
    setattr(owner, name, wrapped)

mark("imports", "begin")
import diskjet.cli, diskjet.run, diskjet.plot, diskjet.io.checkpoint, diskjet.simulation, diskjet.scenes.registry
mark("imports", "end")
wrap(diskjet.scenes.registry.Scene, "build", "build")
wrap(diskjet.simulation.Simulation, "initialise", "initialise")
wrap(diskjet.simulation.Simulation, "evolve", "steps")
wrap(diskjet.run.DiagnosticsOutput, "write", "diagnostics row")
wrap(diskjet.io.checkpoint, "write_checkpoint", "checkpoint write")
wrap(diskjet.run, "write_snapshot", "snapshot write")
for name in ("plot_column_density", "plot_inclined", "plot_timeseries", "plot_surface_density"):
    wrap(diskjet.plot, name, "figure " + name[5:])
if os.environ.get("MEMORY_PHASES_DETAIL"):  # the block-step substep's parts too
    import diskjet.integrators.block as block
    wrap(diskjet.simulation.Simulation, "reorder", "reorder")
    wrap(diskjet.simulation.Simulation, "compute_forces", "forces")
    wrap(block.BlockSteps, "_tree", "tree")
    wrap(block.BlockSteps, "_limit", "limiter")
    wrap(block.BlockSteps, "_plan_next", "next cycle")
    wrap(block.BlockSteps, "_desired", "desired steps")
    wrap(diskjet.simulation.Simulation, "check_finite", "finite check")
status = diskjet.cli.main(sys.argv[2:])
mark("exit", "begin")
with open("/proc/self/status") as f:
    hwm = [line.split()[1] for line in f if line.startswith("VmHWM")][0]
mark("VmHWM " + hwm, "end")
sys.exit(status)
"""


def rss_kib(pid):
    """VmRSS of process ``pid`` [KiB], or None once it has gone."""
    try:
        with open(f"/proc/{pid}/status") as status:
            for line in status:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
    except OSError:
        return None
    return None


def profile_run(arguments, interval=0.005, env=None):
    """Run ``diskjet`` with ``arguments`` in a child and sample its RSS.

    Returns
    -------
    dict
        ``phases``: list of (label, seconds, RSS at start [MiB], peak RSS [MiB]);
        ``peak_mib``: ru_maxrss of the child; ``wall``: seconds; ``samples``: number of samples.
    """
    with tempfile.TemporaryDirectory() as tmp:
        marks = Path(tmp) / "marks"
        started = time.monotonic()
        child = subprocess.Popen([sys.executable, "-c", CHILD, str(marks), *arguments], env=env)
        samples = []
        while child.poll() is None:
            value = rss_kib(child.pid)
            if value is not None:
                samples.append((time.monotonic(), value))
            time.sleep(interval)
        wall = time.monotonic() - started
        peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
        events = [json.loads(line) for line in marks.read_text().splitlines()]
    if child.returncode != 0:
        raise RuntimeError(f"diskjet {' '.join(arguments)} failed with status {child.returncode}")
    phases = []
    stack = []
    for t, label, what in events:
        if what == "begin":
            stack.append((t, label))
        elif stack and stack[-1][1] == label:
            t0, _ = stack.pop()
            inside = [kib for s, kib in samples if t0 <= s <= t]
            before = [kib for s, kib in samples if s <= t0]
            after = [kib for s, kib in samples if s >= t]
            phases.append((label, t - t0, (before[-1] if before else 0) / 1024,
                           (max(inside) if inside else float("nan")) / 1024, len(stack),
                           (after[0] if after else float("nan")) / 1024))
        else:
            phases.append((label, 0.0, float("nan"), float("nan"), len(stack), float("nan")))
    return {"phases": phases, "peak_mib": peak / 1024, "wall": wall, "samples": len(samples)}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("arguments", nargs=argparse.REMAINDER,
                        help="arguments of 'diskjet run' (e.g. run scene.toml -o OUT --overwrite -q)")
    parser.add_argument("--interval", type=float, default=0.005, help="seconds between RSS samples")
    parser.add_argument("--timeline", action="store_true",
                        help="also list the top-level phases in the order they ran, with the RSS after each")
    args = parser.parse_args(argv)
    result = profile_run(args.arguments, args.interval)
    if args.timeline:
        print(f"{'phase (in order)':<32} {'seconds':>9} {'RSS before':>11} {'peak':>8} {'RSS after [MiB]':>16}")
        for label, seconds, start, peak, depth, after in sorted(result["phases"], key=lambda p: 0):
            if depth == 0:
                print(f"{label:<32} {seconds:>9.2f} {start:>11.0f} {peak:>8.0f} {after:>16.0f}")
    merged = {}
    for label, seconds, start, peak, depth, _ in result["phases"]:
        row = merged.setdefault((label, depth), [0, 0.0, start, peak])
        row[0] += 1
        row[1] += seconds
        row[3] = max(row[3], peak)
    print(f"{'phase':<32} {'calls':>5} {'seconds':>9} {'RSS at first start [MiB]':>25} {'peak RSS [MiB]':>15}")
    for (label, depth), (calls, seconds, start, peak) in merged.items():
        print(f"{'  ' * depth + label:<32} {calls:>5} {seconds:>9.2f} {start:>25.0f} {peak:>15.0f}")
    print(f"peak RSS of the child (ru_maxrss): {result['peak_mib']:.0f} MiB; wall {result['wall']:.1f} s; "
          f"{result['samples']} samples; load average {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

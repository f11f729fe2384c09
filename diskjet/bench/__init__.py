"""The benchmark suite: ``python -m diskjet.bench`` or ``diskjet bench`` (not part of the test run).

Families (each a module; ``--only`` picks some):

- ``shock_tube`` (:mod:`diskjet.bench.shock`): 3D Sod tube, wall time against
  the L1 density error at several N, and PySPH on the same particles;
- ``orbits`` (:mod:`diskjet.bench.orbits`): Kepler and three-body orbits,
  phase/position and energy error against step and wall time, with REBOUND's
  IAS15 as the reference and its leapfrog alongside;
- ``gravity`` (:mod:`diskjet.bench.gravity`): tree gravity, force error
  against theta and time, with REBOUND's tree and direct summation;
- ``disk`` (:mod:`diskjet.bench.disk`): the quiet disk, surface-density drift
  against N and wall time;
- ``scaling`` (:mod:`diskjet.bench.scaling`): disk step time against N and
  threads, peak memory per particle;
- ``startup``: time from process start to the first step, twice;
- ``phantom_disc`` (:mod:`diskjet.bench.phantom`): Phantom's default disc as
  a whole ``diskjet run`` at N = 1e5 and 1e6: wall time, peak memory and
  update rate against the targets, with Phantom's figures on the same disc.

Output: ``OUTDIR/benchmarks.md`` (tables, targets, load averages, the command)
and PNG figures beside it; ``OUTDIR`` is ``docs/performance`` by default.
``--quick`` runs small sizes in a few minutes.
"""
import argparse
import dataclasses
import datetime
import shlex
import sys
import time
from pathlib import Path

from .config import FAMILIES, FULL, QUICK, BenchConfig

__all__ = ["add_arguments", "config_from_args", "command_line", "run_suite", "load_sections", "main", "BenchConfig",
           "FULL", "QUICK", "FAMILIES"]

_SIZES = {
    "sod_sizes": ("--sod-sizes", int, "shock-tube resolutions n_x"),
    "pysph_sizes": ("--pysph-sizes", int, "shock-tube resolutions also run with PySPH (none: no PySPH)"),
    "kepler_steps": ("--kepler-steps", int, "fixed steps per orbit of the Kepler diagram"),
    "three_body_steps": ("--three-body-steps", int, "fixed steps per period of the three-body diagram"),
    "gravity_sizes": ("--gravity-sizes", float, "particle numbers of the tree-gravity comparison"),
    "thetas": ("--thetas", float, "opening angles of the tree-gravity comparison"),
    "disk_sizes": ("--disk-sizes", float, "particle numbers of the disk-equilibrium runs"),
    "scaling_sizes": ("--scaling-sizes", float, "particle numbers of the step-time and memory scaling"),
    "self_gravity_sizes": ("--self-gravity-sizes", float, "particle numbers of the step with tree self-gravity"),
    "threads": ("--threads", int, "Numba thread counts of the scaling and gravity timings"),
    "phantom_sizes": ("--phantom-sizes", float, "particle numbers of the whole runs of Phantom's default disc"),
    "phantom_t_end": ("--phantom-t-end", float, "their simulated times [yr] (one per size, or one for all)"),
    "phantom_large_sizes": ("--phantom-large-sizes", float,
                            "particle numbers of single large runs of Phantom's disc (e.g. 1e7; none by default)"),
}


def add_arguments(parser):
    """Add the suite's options to an :class:`argparse.ArgumentParser` (``diskjet bench`` uses it too).

    Parameters
    ----------
    parser : argparse.ArgumentParser
    """
    parser.add_argument("--quick", action="store_true", help="small sizes: a few minutes on two cores")
    parser.add_argument("--only", nargs="+", choices=FAMILIES, metavar="FAMILY",
                        help=f"run only these families ({', '.join(FAMILIES)})")
    parser.add_argument("-o", "--output", default="docs/performance",
                        help="folder of benchmarks.md and the figures (default: docs/performance)")
    parser.add_argument("--repeats", type=int, help="timings per point of steps and force evaluations")
    parser.add_argument("--run-repeats", type=int, help="timings per point of whole runs (shock tube, disk)")
    for name, (flag, kind, text) in _SIZES.items():
        parser.add_argument(flag, dest=name, nargs="*", type=kind, help=text)
    parser.add_argument("--sod-t-end", type=float, help="end time of the shock tube [s] (Sod: 0.2)")
    parser.add_argument("--disk-orbits", type=float, help="length of the disk runs [orbits at 1 au]")
    parser.add_argument("--kepler-orbits", type=float, help="length of the Kepler runs [orbits]")
    parser.add_argument("--three-body-periods", type=float, help="length of the three-body runs [periods]")
    parser.add_argument("--rebound-max-n", type=int, help="largest N also run with REBOUND's tree")
    parser.add_argument("--direct-max-n", type=int, help="largest N also run with direct summation")
    parser.add_argument("--pysph-python", help="Python interpreter that has PySPH (default: this one)")
    parser.add_argument("--pysph-timeout", type=float, help="longest a PySPH run may take [s]")
    parser.add_argument("--startup-scene", help="scene of the time-to-first-step measurement (default accretion_disk)")
    parser.add_argument("--phantom-repeats", type=int, help="runs per size of Phantom's disc (the median is kept)")
    parser.add_argument("--phantom-threads", type=int, help="Numba threads of the runs of Phantom's disc")
    parser.add_argument("--phantom-large-t-end", type=float, help="simulated time of the large runs [yr]")
    parser.add_argument("--phantom-large-timeout", type=float,
                        help="longest a large run may take [s] before it is stopped with a checkpoint")
    parser.add_argument("--cache", choices=("cold", "warm"),
                        help="time to first step from an empty Numba cache (cold; default of the full suite) or "
                             "from the existing one (warm; default of --quick)")


def config_from_args(args):
    """The :class:`BenchConfig` that parsed options describe.

    Parameters
    ----------
    args : argparse.Namespace

    Returns
    -------
    BenchConfig
    """
    base = QUICK if args.quick else FULL
    changes = {name: tuple(int(v) if kind is float else v for v in getattr(args, name))
               for name, (_, kind, _) in _SIZES.items() if getattr(args, name) is not None}
    for name in ("thetas", "phantom_t_end"):  # fractional values
        if name in changes:
            changes[name] = tuple(getattr(args, name))
    for name in ("repeats", "run_repeats", "sod_t_end", "disk_orbits", "kepler_orbits", "three_body_periods",
                 "pysph_python", "pysph_timeout", "rebound_max_n", "direct_max_n", "startup_scene",
                 "phantom_repeats", "phantom_threads", "phantom_large_t_end", "phantom_large_timeout"):
        changes[name] = getattr(args, name)
    if args.only:
        changes["families"] = tuple(f for f in FAMILIES if f in args.only)
    if args.cache:
        changes["cold_cache"] = args.cache == "cold"
    for name in ("repeats", "run_repeats", "phantom_repeats", "phantom_threads"):
        if changes.get(name) is not None and changes[name] < 1:
            raise ValueError(f"--{name.replace('_', '-')} must be at least 1, got {changes[name]}")
    if "threads" in changes and (not changes["threads"] or min(changes["threads"]) < 1):
        raise ValueError(f"--threads needs thread counts of at least 1, got {list(changes['threads'])}")
    return base.replace(**changes)


_SCALARS = {"repeats": "--repeats", "run_repeats": "--run-repeats", "sod_t_end": "--sod-t-end",
            "disk_orbits": "--disk-orbits", "kepler_orbits": "--kepler-orbits",
            "three_body_periods": "--three-body-periods", "pysph_python": "--pysph-python",
            "pysph_timeout": "--pysph-timeout", "rebound_max_n": "--rebound-max-n", "direct_max_n": "--direct-max-n",
            "startup_scene": "--startup-scene", "phantom_repeats": "--phantom-repeats",
            "phantom_threads": "--phantom-threads", "phantom_large_t_end": "--phantom-large-t-end",
            "phantom_large_timeout": "--phantom-large-timeout"}


def command_line(config, output="docs/performance", prog="python -m diskjet.bench"):
    """The command that runs ``config``: ``--quick`` or not, and every field that differs from it spelled out.

    Parameters
    ----------
    config : BenchConfig
    output : str
        Output folder of the command.
    prog : str
        The program (``python -m diskjet.bench`` or ``diskjet bench``).

    Returns
    -------
    str
    """
    def differences(base):
        return [name for name in dataclasses.asdict(config) if getattr(config, name) != getattr(base, name)]

    quick = len(differences(QUICK)) < len(differences(FULL))
    base = QUICK if quick else FULL
    words = ["--quick"] if quick else []
    if config.families != FULL.families:
        words += ["--only", *config.families]
    if str(output) != "docs/performance":
        words += ["-o", str(output)]
    for name, value in dataclasses.asdict(config).items():
        if name == "families" or value == getattr(base, name):
            continue
        if name in _SIZES:
            words += [_SIZES[name][0], *(f"{v:g}" if isinstance(v, float) else str(v) for v in value)]
        elif name in _SCALARS:
            words += [_SCALARS[name], f"{value:g}" if isinstance(value, float) else str(value)]
        elif name == "cold_cache":
            words += ["--cache", "cold" if value else "warm"]
    return " ".join([prog] + [shlex.quote(w) for w in words])


def _runner(family):
    from . import disk, gravity, orbits, phantom, scaling, shock

    return {"shock_tube": shock.benchmark, "orbits": orbits.benchmark, "gravity": gravity.benchmark,
            "disk": disk.benchmark, "scaling": scaling.benchmark, "startup": scaling.startup_benchmark,
            "phantom_disc": phantom.benchmark}[family]


def _json_value(value):
    # numpy scalars and the like in the results
    return value.item() if hasattr(value, "item") else str(value)


def load_sections(outdir):
    """The sections a previous run stored in ``outdir/benchmarks.json`` (family -> Section; empty if none).

    Parameters
    ----------
    outdir : path

    Returns
    -------
    dict
    """
    import json

    from .common import Section

    path = Path(outdir) / "benchmarks.json"
    if not path.exists():
        return {}
    stored = json.loads(path.read_text(encoding="utf-8"))
    return {name: Section.from_dict(values, outdir) for name, values in stored.items() if name in FAMILIES}


def run_suite(config, outdir, command="python -m diskjet.bench", log=print):
    """Run the families of ``config`` and write the report and figures into ``outdir``.

    The sections are also stored in ``outdir/benchmarks.json``; a run of some
    families (``--only``) replaces theirs and keeps the others' from before,
    each with the command and date that measured it.

    Parameters
    ----------
    config : BenchConfig
    outdir : path
        Output folder (created).
    command : str
        The command line written into the report.
    log : callable
        Progress messages.

    Returns
    -------
    pathlib.Path, dict
        The report path and the sections of the report (family -> Section).
    """
    import json

    from .common import load_average
    from .report import write_report

    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    started = datetime.datetime.now()
    sections = load_sections(outdir)
    path = None
    for family in config.families:
        t0 = time.perf_counter()
        log(f"== {family}")
        load = load_average()
        section = _runner(family)(config, outdir, log=log)
        section.load = (load, load_average())
        section.seconds = time.perf_counter() - t0
        section.command = command
        section.date = datetime.datetime.now().isoformat(timespec="minutes")
        sections[family] = section
        log(f"== {family}: {time.perf_counter() - t0:.0f} s")
        ordered = {name: sections[name] for name in FAMILIES if name in sections}
        # written after every family, so that an interrupted run keeps what it measured
        store = outdir / "benchmarks.json"
        store.with_suffix(".json.tmp").write_text(
            json.dumps({name: s.to_dict() for name, s in ordered.items()}, indent=1, default=_json_value),
            encoding="utf-8")
        store.with_suffix(".json.tmp").replace(store)
        path = write_report(ordered, outdir, command, config, started)
    if path is None:
        path = write_report({name: sections[name] for name in FAMILIES if name in sections}, outdir, command,
                            config, started)
    return path, {name: sections[name] for name in FAMILIES if name in sections}


def main(argv=None):
    """Entry point of ``python -m diskjet.bench``; returns the exit status.

    Parameters
    ----------
    argv : list of str, optional
        Options (default ``sys.argv[1:]``).

    Returns
    -------
    int
    """
    parser = argparse.ArgumentParser(prog="python -m diskjet.bench", description=__doc__.splitlines()[0])
    add_arguments(parser)
    args = parser.parse_args(argv)
    try:
        config = config_from_args(args)
    except ValueError as error:
        print(f"diskjet bench: error: {error}", file=sys.stderr)
        return 2
    path, _ = run_suite(config, args.output, command_line(config, args.output))
    print(f"wrote {path}")
    return 0

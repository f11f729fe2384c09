"""The ``diskjet`` command: run scenes, list them, check gravity against REBOUND."""
import argparse
import gc
import sys
from pathlib import Path
import textwrap

from ._version import __version__


def _cmd_run(args):
    from .allocator import trim
    from .run import restart_run, run_scene
    from .scenes import load_scene

    if args.restart:
        if args.scene or args.set or args.output or args.from_phantom or args.variant:
            raise ValueError("--restart OUTDIR continues a run as it was set up; give no scene, -o, --set or "
                             "--variant with it")
        result = restart_run(args.restart, progress=not args.quiet)
        name = result.simulation.__class__.__name__
    else:
        overrides = list(args.set or [])
        if args.from_phantom:
            from .io.phantom import run_overrides

            if args.scene:
                raise ValueError("--from-phantom DUMP runs the accretion_disk scene from the dump; give no scene "
                                 "with it (its parameters go with --set)")
            overrides = run_overrides(args.from_phantom) + overrides  # the user's --set come last and win
        # the default scene is the disk and its jet
        scene = load_scene(args.scene or "accretion_disk", overrides=overrides, variant=args.variant)
        outdir = args.output or "diskjet-run"
        result = run_scene(scene, outdir, overwrite=args.overwrite, progress=not args.quiet)
        name = scene.name
    sim = result.simulation
    print(f"{name}: {sim.n} particles, {sim.steps_taken} steps to t = {sim.time.to(result.time_unit):.6g}, "
          f"{sim.particle_updates / max(sim.wall_time, 1e-9):.3g} particle updates/s; wrote {result.snapshots}")
    print("time per pass:")
    print(result.profile_table())
    # the figures read the files: the simulation's memory goes back before they are drawn (its integrator and
    # pieces refer back to it, so the cycle collector frees it)
    del sim
    result.simulation = None
    gc.collect()
    trim()
    if not args.no_plots:
        from .plot import plot_run

        written = plot_run(result.outdir)
        print("figures: " + ", ".join(str(path) for path in written))
    return 0


def _cmd_plot(args):
    import astropy.units as u

    from .plot import plot_run

    written = plot_run(args.outdir, animate=args.animate, n_pixels=args.pixels, inclination=args.inclination * u.deg)
    print("wrote " + ", ".join(str(path) for path in written))
    return 0


def _cmd_scenes(args):
    from .scenes import RUN_PARAMETERS, SCENES

    for spec in SCENES.values():
        print(spec.describe())
        print()
    print("[run] (every scene):")
    for p in RUN_PARAMETERS:
        print(f"  {p.describe()}")
    return 0


def _cmd_validate_gravity(args):
    from .scenes import load_scene
    from .validation.rebound import compare_with_rebound, summary_table

    scene = load_scene(args.scene, overrides=args.set or [])
    sim = scene.build()
    units = {kind: scene.spec.output_units[kind] for kind in ("length", "time", "velocity")
             if kind in scene.spec.output_units}
    ds = compare_with_rebound(sim, scene.t_end, n_outputs=args.outputs, integrator=args.integrator,
                              gas_as_test_particles=args.test_particles, output_units=units)
    t_end = sim.time.to(units["time"]) if "time" in units else sim.time
    print(f"{scene.name}: {sim.n} particles, {ds.sizes['body']} bodies, {int(ds['steps_diskjet'][-1])} diskjet "
          f"steps to t = {t_end:.6g} against REBOUND {ds.attrs['rebound_version']} ({args.integrator})")
    if ds.attrs["notes"]:
        print(f"note: {ds.attrs['notes']}")
    print(summary_table(ds, rows=args.rows))
    if args.output:
        ds.to_netcdf(args.output)
        print(f"wrote {args.output}")
    return 0


def _cmd_bench(args):
    from .bench import command_line, config_from_args, run_suite

    config = config_from_args(args)
    path, _ = run_suite(config, args.output, command_line(config, args.output, prog="diskjet bench"))
    print(f"wrote {path}")
    return 0


def _cmd_sweep(args):
    from .sweep import load_sweep, resume_sweep, run_sweep

    options = dict(scheduler=args.scheduler, workers=args.workers, serial=args.serial, progress=not args.quiet)
    if args.serial and (args.scheduler or args.workers):
        raise ValueError("--serial runs one run after another in this process; give no --scheduler or --workers")
    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers must be at least 1, got {args.workers}")
    try:
        if args.resume:
            if args.sweep_file or args.output:
                raise ValueError("--resume OUTDIR continues a sweep as it was set up; give no sweep file or -o")
            report = resume_sweep(args.resume, **options)
        else:
            if not args.sweep_file:
                raise ValueError("give a sweep file (diskjet sweep SWEEP.toml -o OUTDIR) or --resume OUTDIR")
            sweep = load_sweep(args.sweep_file)
            report = run_sweep(sweep, args.output or f"diskjet-sweep-{Path(args.sweep_file).stem}", **options)
    except ConnectionError as error:
        print(f"diskjet: error: {error}", file=sys.stderr)
        return 2
    print(report.describe())
    return 0 if report.complete else 3


def _exit_status_epilog():
    from .interrupt import EXIT_STATUSES

    lines = ["exit status:"]
    for status, meaning in EXIT_STATUSES.items():
        lines += textwrap.wrap(meaning, 80, initial_indent=f"  {status:>3}  ", subsequent_indent=" " * 7)
    lines += ["", "SIGINT (Ctrl-C) or SIGTERM: the run finishes the current step, writes OUTDIR/checkpoint.npz,",
              "closes its files and exits; 'diskjet run --restart OUTDIR' continues it exactly."]
    return "\n".join(lines)


def build_parser():
    """The argument parser of the ``diskjet`` command."""
    parser = argparse.ArgumentParser(prog="diskjet", description="3D SPH accretion disks and pseudo-MHD jets")
    parser.add_argument("--version", action="version", version=f"diskjet {__version__}")
    sub = parser.add_subparsers(dest="command")
    run = sub.add_parser("run", help="run a scene file or a built-in scene", epilog=_exit_status_epilog(),
                         formatter_class=argparse.RawDescriptionHelpFormatter)
    run.add_argument("scene", nargs="?", help="scene file (.toml) or built-in scene name (see 'diskjet scenes'); "
                                              "default: accretion_disk")
    run.add_argument("--restart", metavar="OUTDIR", help="continue the run in OUTDIR from its checkpoint")
    run.add_argument("--from-phantom", metavar="DUMP",
                     help="run the accretion_disk scene from a Phantom dump's gas, sinks and equation of state "
                          "(its radii set inner_radius, outer_radius and escape_radius unless --set; needs "
                          "pip install \"diskjet[phantom]\")")
    run.add_argument("-o", "--output", help="output directory (default: ./diskjet-run)")
    run.add_argument("--set", action="append", metavar="KEY=VALUE",
                     help="override a parameter, e.g. --set n_x=128 --set 'run.t_end=\"0.1 s\"'")
    run.add_argument("--variant", metavar="NAME",
                     help="one of the scene's variants (see 'diskjet scenes'), e.g. --variant long; --set wins "
                          "over its settings")
    run.add_argument("--overwrite", action="store_true", help="replace existing output in the directory")
    run.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    run.add_argument("--no-plots", action="store_true", help="do not write the PNG figures at the end")
    run.set_defaults(func=_cmd_run)
    plot = sub.add_parser("plot", help="figures of a run: column density face-on, edge-on and inclined, time series, "
                                       "surface density (PNG, in the run directory)")
    plot.add_argument("outdir", help="run directory written by 'diskjet run'")
    plot.add_argument("--animate", action="store_true",
                      help="also write edge_on.gif and inclined.gif (every snapshot, one colour scale)")
    plot.add_argument("--inclination", type=float, default=60.0, metavar="DEG",
                      help="degrees from face-on of inclined.png and inclined.gif (default 60)")
    plot.add_argument("--pixels", type=int, default=256, help="pixels across the column-density maps (default 256)")
    plot.set_defaults(func=_cmd_plot)
    scenes = sub.add_parser("scenes", help="list built-in scenes and their parameters")
    scenes.set_defaults(func=_cmd_scenes)
    check = sub.add_parser("validate-gravity", help="run a gravity scene against REBOUND and print the differences")
    check.add_argument("scene", help="scene file (.toml) or built-in scene name (kepler, plummer ...)")
    check.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a parameter")
    check.add_argument("--outputs", type=int, default=20, help="number of comparison times (default 20)")
    check.add_argument("--integrator", default="ias15", help="REBOUND integrator of the reference (default ias15)")
    check.add_argument("--test-particles", action="store_true",
                       help="treat the particles as massless test particles in REBOUND")
    check.add_argument("--rows", type=int, default=10, help="rows of the printed table (default 10)")
    check.add_argument("-o", "--output", help="write the comparison Dataset to this netCDF file")
    check.set_defaults(func=_cmd_validate_gravity)
    sweep = sub.add_parser("sweep", help="run a parameter sweep (a sweep file) on Dask workers",
                           epilog="exit status: 0 every run complete, 2 bad input, 3 some runs failed (listed with "
                                  "their parameters and errors; 'diskjet sweep --resume OUTDIR' runs them again). "
                                  "See docs/sweeps.md for the sweep file.")
    sweep.add_argument("sweep_file", nargs="?", help="sweep file (.toml): base scene, [set], [vary.NAME], [seeds]")
    sweep.add_argument("-o", "--output", help="new output directory (default: ./diskjet-sweep-NAME)")
    sweep.add_argument("--resume", metavar="OUTDIR", help="run what is missing or failed in the sweep in OUTDIR")
    sweep.add_argument("--scheduler", metavar="ADDRESS",
                       help="address of a running Dask scheduler, e.g. tcp://host:8786 (default: a local cluster)")
    sweep.add_argument("--workers", type=int, metavar="N",
                       help="local worker processes (default: one per core); with --scheduler: wait for N workers")
    sweep.add_argument("--serial", action="store_true", help="one run after another in this process, without Dask")
    sweep.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    sweep.set_defaults(func=_cmd_sweep)
    from .bench import add_arguments as add_bench_arguments

    bench = sub.add_parser("bench", help="benchmark suite: work-precision, scaling, memory, start-up, peers "
                                         "(writes docs/performance/benchmarks.md and figures)")
    add_bench_arguments(bench)
    bench.set_defaults(func=_cmd_bench)
    return parser


def main(argv=None):
    """Entry point of the ``diskjet`` command; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    from .interrupt import EXIT_BAD_INPUT, EXIT_NUMERICAL_FAILURE, RunFailure, RunInterrupted
    from .errors import SimulationError

    try:
        return args.func(args)
    except RunFailure as failure:
        print(f"diskjet: numerical failure: {failure}", file=sys.stderr)
        return failure.status
    except SimulationError as error:
        print(f"diskjet: numerical failure: {error}", file=sys.stderr)
        return EXIT_NUMERICAL_FAILURE
    except RunInterrupted as stop:
        print(f"diskjet: {stop}", file=sys.stderr)
        return stop.status
    except (ValueError, FileExistsError, FileNotFoundError, TypeError, PermissionError, NotADirectoryError,
            IsADirectoryError, ImportError) as error:  # ImportError: an optional extra is not installed
        print(f"diskjet: error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())

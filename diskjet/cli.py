"""The ``diskjet`` command: run scenes, list them, check gravity against REBOUND."""
import argparse
import sys

from . import __version__


def _cmd_run(args):
    from .run import restart_run, run_scene
    from .scenes import load_scene

    if args.restart:
        if args.scene or args.set or args.output:
            raise ValueError("--restart OUTDIR continues a run as it was set up; give no scene, -o or --set with it")
        result = restart_run(args.restart, progress=not args.quiet)
        name = result.simulation.__class__.__name__
    else:
        # the default scene is the disk and its jet
        scene = load_scene(args.scene or "accretion_disk", overrides=args.set or [])
        outdir = args.output or f"diskjet-{scene.name}"
        result = run_scene(scene, outdir, overwrite=args.overwrite, progress=not args.quiet)
        name = scene.name
    sim = result.simulation
    print(f"{name}: {sim.n} particles, {sim.steps_taken} steps to t = {sim.time.to(result.time_unit):.6g}, "
          f"{sim.particle_updates / max(sim.wall_time, 1e-9):.3g} particle updates/s; wrote {result.snapshots}")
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


def build_parser():
    """The argument parser of the ``diskjet`` command."""
    parser = argparse.ArgumentParser(prog="diskjet", description="3D SPH accretion disks and pseudo-MHD jets")
    parser.add_argument("--version", action="version", version=f"diskjet {__version__}")
    sub = parser.add_subparsers(dest="command")
    run = sub.add_parser("run", help="run a scene file or a built-in scene")
    run.add_argument("scene", nargs="?", help="scene file (.toml) or built-in scene name (see 'diskjet scenes'); "
                                              "default: accretion_disk")
    run.add_argument("--restart", metavar="OUTDIR", help="continue the run in OUTDIR from its checkpoint")
    run.add_argument("-o", "--output", help="output directory (default: diskjet-SCENE)")
    run.add_argument("--set", action="append", metavar="KEY=VALUE",
                     help="override a parameter, e.g. --set n_x=128 --set 'run.t_end=\"0.1 s\"'")
    run.add_argument("--overwrite", action="store_true", help="replace existing output in the directory")
    run.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    run.set_defaults(func=_cmd_run)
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
    return parser


def main(argv=None):
    """Entry point of the ``diskjet`` command; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    try:
        return args.func(args)
    except (ValueError, FileExistsError, FileNotFoundError, TypeError) as error:
        print(f"diskjet: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())

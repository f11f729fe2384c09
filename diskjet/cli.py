"""The ``diskjet`` command: run scenes and list them."""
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
        if not args.scene:
            raise ValueError("give a scene file or a built-in scene name (see 'diskjet scenes'), "
                             "or --restart OUTDIR")
        scene = load_scene(args.scene, overrides=args.set or [])
        outdir = args.output or f"diskjet-{scene.name}"
        result = run_scene(scene, outdir, overwrite=args.overwrite, progress=not args.quiet)
        name = scene.name
    sim = result.simulation
    print(f"{name}: {sim.n} particles, {sim.steps_taken} steps to t = {sim.time:.6g}, "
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


def build_parser():
    """The argument parser of the ``diskjet`` command."""
    parser = argparse.ArgumentParser(prog="diskjet", description="3D SPH accretion disks and pseudo-MHD jets")
    parser.add_argument("--version", action="version", version=f"diskjet {__version__}")
    sub = parser.add_subparsers(dest="command")
    run = sub.add_parser("run", help="run a scene file or a built-in scene")
    run.add_argument("scene", nargs="?", help="scene file (.toml) or built-in scene name (see 'diskjet scenes')")
    run.add_argument("--restart", metavar="OUTDIR", help="continue the run in OUTDIR from its checkpoint")
    run.add_argument("-o", "--output", help="output directory (default: diskjet-SCENE)")
    run.add_argument("--set", action="append", metavar="KEY=VALUE",
                     help="override a parameter, e.g. --set n_x=128 --set 'run.t_end=\"0.1 s\"'")
    run.add_argument("--overwrite", action="store_true", help="replace existing output in the directory")
    run.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    run.set_defaults(func=_cmd_run)
    scenes = sub.add_parser("scenes", help="list built-in scenes and their parameters")
    scenes.set_defaults(func=_cmd_scenes)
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

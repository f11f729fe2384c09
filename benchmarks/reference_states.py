"""Final states of the reference scenes, written or compared bit for bit.

Run with ``python -m benchmarks.reference_states --write DIR`` on one version of
the code and ``python -m benchmarks.reference_states --compare DIR`` on another:
the comparison passes only if every array of every scene's final state is
identical to the last bit (``numpy.array_equal``, NaNs equal).  This is how a
restructuring proves that it changed no result.

The scenes, each short enough for the whole set to run in a few minutes on two
cores: ``shock_tube`` (defaults), ``sedov`` (``n_side = 16``), ``evrard``
(``n_particles = 2000``, a fifth of its collapse time), ``kepler``, ``plummer``,
``accretion_disk`` (N = 2000 for 1 yr, global steps) and the wide block-step
disk of :mod:`benchmarks.bench_timesteps` (N = 3000 for 0.6 yr), both with the
disk scene's settings of the code the states were first written with
(:data:`SEED_DISK`: the seed proposal's toroidal field model, held at the origin,
since the scene's defaults have changed), and the time stepping of then (:data:`FIRST_STEPPING`:
the leapfrog and global steps, since the defaults are now the Kepler drift about
a central mass and block steps in the disk scene).  ``kepler_block_disk`` (N = 3000
for 0.5 yr) is the disk scene with its own settings and a default run's time
stepping, the Kepler drift in block steps: its states compare codes only while
the scene's defaults stay the same.
Run on one thread (``NUMBA_NUM_THREADS=1``): the passes make no cross-thread
reductions, but one thread is the safe statement.
"""
import argparse
import sys
import time
from pathlib import Path

import numpy as np

WIDE = ['outer_radius="30 AU"', 'inner_radius="1 AU"', 'infall_outer_radius="40 AU"', 'escape_radius="100 AU"']

#: the accretion disk of the code these states were first written with: the seed proposal's toroidal field, fixed at
#: the origin (the scene's field now follows the star, which moves by 1e-4 au here), the infall ring at half the
#: equilibrium rotation, the sink's and the open boundary's radii of then
SEED_DISK = ['field_model="toroidal"', 'field_centre="origin"', "infall_rotation=0.5", 'accretion_radius="0.3 AU"',
             'escape_radius="20 AU"']

#: name -> (scene, overrides, simulated time or None for the scene's own)
CASES = {
    "shock_tube": ("shock_tube", [], None),
    "sedov": ("sedov", ["n_side=16"], None),
    "evrard": ("evrard", ["n_particles=2000"], "9 Myr"),
    "kepler": ("kepler", [], None),
    "plummer": ("plummer", [], "0.5 Myr"),
    "accretion_disk": ("accretion_disk", SEED_DISK + ["n_particles=2000"], "1 yr"),
    "wide_block": ("accretion_disk", SEED_DISK + WIDE + ["n_particles=3000", "run.block=true"], "0.6 yr"),
    # the disk scene's own physics with the time stepping of a default run: the Kepler drift about the sink in
    # block steps (its states hold only while the scene's defaults stay those of the code that wrote them)
    "kepler_block_disk": ("accretion_disk", ["n_particles=3000", 'run.integrator="kepler"', "run.block=true"],
                          "0.5 yr"),
}


#: the time stepping of the code the states were first written with, where the code running now has other
#: defaults: the leapfrog (not the Kepler drift) about a central mass, global steps unless a case asks for block steps
FIRST_STEPPING = {"integrator": "leapfrog", "block": "false"}

#: [run] names of now -> their names in the code the states were first written with
FORMER_RUN_NAMES = {"block": "block_steps"}


def pinned_stepping(scene_name, overrides):
    """The case's ``overrides`` that this code knows, plus the [run] settings of :data:`FIRST_STEPPING` it knows
    and the case leaves open.

    A scene parameter that this code does not have yet (``field_model``, ``field_centre`` in the code the
    states were first written with) is left out: before it existed, its pinned value was the only behaviour.
    """
    from diskjet.scenes import registry

    parameters = {p.name for p in registry.SCENES[scene_name].parameters}
    known = {p.name for p in registry.RUN_PARAMETERS}
    kept = []
    for item in overrides:
        key, value = item.split("=", 1)
        name = key[len("run."):] if key.startswith("run.") else None
        if name is not None and name not in known and FORMER_RUN_NAMES.get(name) in known:
            kept.append(f"run.{FORMER_RUN_NAMES[name]}={value}")  # the code of then calls it so
        elif name is not None or key in parameters:
            kept.append(item)
    given = {item.split("=", 1)[0] for item in kept}
    return kept + [f"run.{key}={value}" for key, value in FIRST_STEPPING.items()
                   if key in known and f"run.{key}" not in given]


def final_state(scene_name, overrides, t_end):
    """Code-unit arrays of the final state (a dict), after evolving the scene to ``t_end``."""
    import astropy.units as u

    from diskjet.scenes import load_scene

    scene = load_scene(scene_name, overrides=pinned_stepping(scene_name, overrides))
    sim = scene.build()
    sim.evolve(u.Quantity(t_end) if t_end is not None else scene.t_end)
    state = sim.state if hasattr(sim, "state") else sim._state  # the code before the public state
    arrays = {f"state/{name}": np.asarray(values) for name, values in state.items()}
    arrays["time"] = np.float64(sim.time_code)
    arrays["steps_taken"] = np.int64(sim.steps_taken)
    arrays["particle_updates"] = np.int64(sim.particle_updates)
    return arrays


def compare(reference, arrays):
    """Names whose values differ, and names present on one side only."""
    differing = [name for name in reference if name in arrays
                 and not np.array_equal(reference[name], arrays[name], equal_nan=True)]
    missing = sorted(set(reference) ^ set(arrays))
    return differing, missing


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument("--write", type=Path, help="write the final states into this folder")
    group.add_argument("--compare", type=Path, help="compare with the final states in this folder")
    parser.add_argument("--cases", nargs="*", default=list(CASES), choices=list(CASES))
    args = parser.parse_args(argv)
    failed = []
    for name in args.cases:
        start = time.perf_counter()
        arrays = final_state(*CASES[name])
        seconds = time.perf_counter() - start
        if args.write:
            args.write.mkdir(parents=True, exist_ok=True)
            np.savez(args.write / f"{name}.npz", **arrays)
            print(f"{name}: written ({seconds:.1f} s)")
            continue
        with np.load(args.compare / f"{name}.npz") as stored:
            reference = {key: stored[key] for key in stored.files}
        differing, missing = compare(reference, arrays)
        # arrays a restructuring may add or drop on purpose are listed, not failed
        status = "identical" if not differing else "DIFFERENT: " + ", ".join(differing)
        if missing:
            status += f" (present on one side only: {', '.join(missing)})"
        if differing:
            failed.append(name)
        print(f"{name}: {status} ({seconds:.1f} s)")
    if failed:
        print(f"{len(failed)} of {len(args.cases)} scenes differ: {', '.join(failed)}")
        return 1
    if args.compare:
        print(f"all {len(args.cases)} scenes identical to the last bit")
    return 0


if __name__ == "__main__":
    sys.exit(main())

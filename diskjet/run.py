"""Running a scene: snapshots to netCDF as the run goes, with a progress bar."""
import datetime
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import __version__
from .io.snapshots import SCALAR, VECTOR, SnapshotWriter

SNAPSHOT_FILE = "snapshots.nc"

#: snapshot variable -> (kind, physical kind of its units, long name); written when the state has it
SNAPSHOT_VARIABLES = {
    "position": (VECTOR, "length", "particle position"),
    "velocity": (VECTOR, "velocity", "particle velocity"),
    "mass": (SCALAR, "mass", "particle mass"),
    "density": (SCALAR, "density", "SPH density"),
    "smoothing_length": (SCALAR, "length", "smoothing length h"),
    "internal_energy": (SCALAR, "specific_energy", "specific internal energy"),
    "pressure": (SCALAR, "pressure", "pressure"),
    "charge_to_mass": (SCALAR, "charge_to_mass", "charge-to-mass ratio q/m"),
}


@dataclass
class RunResult:
    """What a run produced: the output directory, the snapshot file and the final simulation."""

    outdir: Path
    snapshots: Path
    simulation: object


def output_unit(scene, kind, units):
    """The unit a scene writes a physical kind in (the scene's choice, else the code unit)."""
    import astropy.units as u

    text = scene.spec.output_units.get(kind) if scene is not None else None
    return u.Unit(text) if text is not None else units.unit(kind)


def snapshot_state(sim):
    """Per-particle arrays for a snapshot, in code units (internal energy filled in for barotropic gas).

    For isothermal gas the internal energy is that of a monatomic ideal gas at
    the same temperature, ``u = 3/2 c_s^2``; for a polytrope ``P / ((gamma-1) rho)``.
    """
    from .core import eos as core_eos

    state = sim._state
    arrays = {name: state[name] for name in SNAPSHOT_VARIABLES if name in state}
    if sim.hydro is not None and not sim.hydro.evolves_energy:
        if sim._eos_kind == core_eos.POLYTROPIC:
            arrays["internal_energy"] = state["pressure"] / ((sim._eos_params[1] - 1.0) * state["density"])
        else:
            arrays["internal_energy"] = 1.5 * state["sound_speed"] ** 2
    return arrays


def _variables(sim, scene):
    arrays = snapshot_state(sim)
    variables = {"id": dict(kind=SCALAR, units="", long_name="stable particle id", dtype="i8")}
    for name in arrays:
        kind, physical, long_name = SNAPSHOT_VARIABLES[name]
        variables[name] = dict(kind=kind, units=output_unit(scene, physical, sim.units).to_string(),
                               long_name=long_name)
    return variables


def write_snapshot(writer, sim, scene):
    """Append the current state of ``sim`` to an open SnapshotWriter (in the writer's units)."""
    import astropy.units as u

    arrays = snapshot_state(sim)
    data = {"id": sim._state["ids"]}
    for name, values in arrays.items():
        physical = SNAPSHOT_VARIABLES[name][1]
        target = u.Unit(writer.variables[name]["units"])
        data[name] = sim.units.to_physical(values, physical).to_value(target)
    time_unit = u.Unit(writer.time_units)
    writer.write(float(sim.time.to_value(time_unit)), sim._state["ids"], data)


CHECKPOINT_FILE = "checkpoint.npz"


def _progress(progress, total, unit):
    if not progress:
        return None
    from tqdm.auto import tqdm

    return tqdm(total=total, unit=unit, dynamic_ncols=True,
                bar_format="{l_bar}{bar}| {n:.4g}/{total:.4g} {unit} [{elapsed}<{remaining}{postfix}]")


def _continue(sim, scene, writer, outdir, first_output, progress):
    """Evolve to each remaining output time: checkpoint, then snapshot (so a crash between loses nothing)."""
    from .io.checkpoint import write_checkpoint

    time_unit = output_unit(scene, "time", sim.units)
    t_end = scene.t_end
    n_out = scene.run["n_snapshots"]
    bar = _progress(progress, float(t_end.to_value(time_unit)), time_unit.to_string())

    def show(s):
        bar.n = float(s.time.to_value(time_unit))
        rate = s.particle_updates / max(s.wall_time, 1e-9)
        bar.set_postfix_str(f"steps={s.steps_taken}, {rate:.3g} particle updates/s", refresh=False)
        bar.update(0)

    try:
        for k in range(first_output, n_out + 1):
            sim.evolve(t_end * k / n_out, callback=show if bar is not None else None)
            write_checkpoint(sim, outdir / CHECKPOINT_FILE, scene_text=scene.resolved_text(),
                             extra={"next_output": k + 1})
            write_snapshot(writer, sim, scene)
    finally:
        if bar is not None:
            bar.close()


def run_scene(scene, outdir, overwrite=False, progress=True):
    """Run a loaded scene to its end time, writing ``OUTDIR/snapshots.nc`` and a checkpoint.

    Parameters
    ----------
    scene : diskjet.scenes.Scene
    outdir : str or Path
        Output directory (created if needed).
    overwrite : bool
        Replace existing output; without it an existing snapshot file is an
        error and is left untouched.
    progress : bool
        Show a progress bar (simulated time, steps, particle updates per second, ETA).

    Returns
    -------
    RunResult
    """
    from .io.checkpoint import write_checkpoint

    outdir = Path(outdir)
    target = outdir / SNAPSHOT_FILE
    if target.exists() and not overwrite:
        raise FileExistsError(f"{target} exists; choose another output directory (-o), continue it with "
                              f"--restart {outdir}, or pass --overwrite to replace it")
    _set_threads(scene)
    sim = scene.build()
    sim._ensure_initialised()  # densities and smoothing lengths exist from the first snapshot on
    n_ids = int(sim._state["ids"].max()) + 1
    time_unit = output_unit(scene, "time", sim.units)
    command = " ".join(sys.argv) if sys.argv and sys.argv[0] else "diskjet.run_scene"
    attrs = {
        "title": scene.title,
        "source": f"diskjet {__version__}",
        "history": f"{datetime.datetime.now(datetime.timezone.utc).isoformat(timespec='seconds')}: {command}",
        "scene": scene.text + ("".join(f"\n# --set {o}" for o in scene.overrides)),
        "scene_resolved": scene.resolved_text(),
        "scene_name": scene.name,
        "unit_system": sim.units.describe(),
    }
    outdir.mkdir(parents=True, exist_ok=True)
    (outdir / "scene.toml").write_text(scene.resolved_text())
    with SnapshotWriter(target, n_ids, _variables(sim, scene), time_unit.to_string(), attrs,
                        overwrite=overwrite) as writer:
        write_checkpoint(sim, outdir / CHECKPOINT_FILE, scene_text=scene.resolved_text(), extra={"next_output": 1})
        write_snapshot(writer, sim, scene)
        _continue(sim, scene, writer, outdir, 1, progress)
    return RunResult(outdir=outdir, snapshots=target, simulation=sim)


def restart_run(outdir, progress=True):
    """Continue the run in ``outdir`` from its checkpoint, appending to its snapshot file.

    The continued run is bitwise identical to an uninterrupted one.
    """
    import tomllib

    from .io.checkpoint import read_checkpoint, restore
    from .scenes import scene_from_document

    outdir = Path(outdir)
    header, state, pieces = read_checkpoint(outdir / CHECKPOINT_FILE)
    scene = scene_from_document(tomllib.loads(header["scene"]), text=header["scene"],
                                source=str(outdir / CHECKPOINT_FILE))
    _set_threads(scene)
    sim = restore(scene.build(), header, state, pieces)
    next_output = header["extra"]["next_output"]
    writer = SnapshotWriter.append_to(outdir / SNAPSHOT_FILE)
    try:
        if writer.n_written < next_output:
            write_snapshot(writer, sim, scene)  # the crash came between checkpoint and snapshot
        _continue(sim, scene, writer, outdir, next_output, progress)
    finally:
        writer.close()
    return RunResult(outdir=outdir, snapshots=outdir / SNAPSHOT_FILE, simulation=sim)


def _set_threads(scene):
    if scene.run["threads"] is not None:
        import numba

        numba.set_num_threads(min(scene.run["threads"], numba.config.NUMBA_NUM_THREADS))

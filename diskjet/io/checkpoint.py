"""Checkpoints: the complete state of a Simulation, so a run can continue exactly.

A checkpoint is a NumPy ``.npz`` file (binary float64, so a restart is bitwise
exact) holding every per-particle array of the state, the pieces' own state
(sinks, counters ...) and a JSON header with the time, the next step, the step
counters, the unit system and, for runs made from a scene, the scene text.
It is written to a temporary file and moved into place, so a crash while
writing leaves the previous checkpoint intact.
"""
import json
import os
import time
from pathlib import Path

import numpy as np

from .._version import __version__

FORMAT = "diskjet-checkpoint-1"


def write_checkpoint(sim, path, scene_text=None, extra=None):
    """Write the state of ``sim`` to ``path`` (atomically).

    Parameters
    ----------
    sim : diskjet.Simulation
    path : str or Path
    scene_text : str, optional
        The scene file that built ``sim`` (lets :func:`load_checkpoint` rebuild it).
    extra : dict, optional
        JSON-serialisable bookkeeping of the caller (e.g. the next output index).
    """
    clock = time.perf_counter()
    path = Path(path)
    arrays = {f"state/{name}": values for name, values in sim.state.items()}
    for k, piece in enumerate(sim.pieces):
        for key, value in piece.checkpoint_state(sim).items():
            arrays[f"piece{k}/{key}"] = np.asarray(value)
    header = {
        "format": FORMAT,
        "diskjet": __version__,
        "time": sim.time_code,
        "dt_next": sim.integrator.next_step(),
        "initialised": sim.initialised,
        "steps_taken": sim.steps_taken,
        "particle_updates": sim.particle_updates,
        "wall_time": sim.wall_time,
        "step_range": [float(x) if np.isfinite(x) else None for x in sim.step_range],
        "next_id": sim.next_id,
        "units": sim.units.to_dict(),
        "time_steps": sim.integrator.name,
        "profile": sim.profile.to_dict(),
        "pieces": [type(p).__name__ for p in sim.pieces],
        "scene": scene_text,
        "extra": extra or {},
    }
    arrays["header"] = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as handle:
        _savez_chunked(handle, arrays)
        handle.flush()
        os.fsync(handle.fileno())
    os.replace(tmp, path)
    sim.profile.lap("io", clock)


#: bytes of an array written at a time into a checkpoint (numpy's own savez copies 16 MiB pieces)
CHUNK_BYTES = 1 << 20


def _savez_chunked(handle, arrays):
    """``numpy.savez(handle, **arrays)``, with each array's bytes written from the array itself.

    Every entry is the ``.npy`` file ``numpy.save`` writes (a version 1.0
    header, then the raw bytes in C order), stored uncompressed in a zip file
    as ``savez`` does, so ``numpy.load`` reads it back bit for bit; the bytes
    go out in :data:`CHUNK_BYTES` pieces of a view of the array, so writing a
    checkpoint of N particles makes no copy of a state array.
    """
    import zipfile

    with zipfile.ZipFile(handle, mode="w", compression=zipfile.ZIP_STORED, allowZip64=True) as archive:
        for key, value in arrays.items():
            value = np.asarray(value)
            if not value.flags.c_contiguous:
                value = np.array(value, order="C")  # the state's arrays are contiguous: no copy of them
            with archive.open(key + ".npy", "w", force_zip64=True) as entry:
                if value.dtype.kind not in "biuf":  # text or objects a piece may keep: numpy's own writer
                    np.lib.format.write_array(entry, value, allow_pickle=False)
                    continue
                np.lib.format.write_array_header_1_0(entry, np.lib.format.header_data_from_array_1_0(value))
                raw = memoryview(value.reshape(-1)).cast("B")
                for first in range(0, raw.nbytes, CHUNK_BYTES):
                    entry.write(raw[first:first + CHUNK_BYTES])


def read_checkpoint_header(path):
    """The JSON header of a checkpoint (time, step counters, wall time, scene ...), without reading its arrays.

    Raises
    ------
    FileNotFoundError
        There is no file at ``path``.
    ValueError
        The file is not a diskjet checkpoint.
    """
    path = _existing(path)
    with np.load(path) as data:
        return _header(path, data)


def _existing(path):
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"checkpoint {str(path)!r} does not exist")
    return path


def _header(path, data):
    # the JSON header of an opened checkpoint, checked to be one of diskjet's
    header = json.loads(bytes(data["header"]).decode())
    if header.get("format") != FORMAT:
        raise ValueError(f"{path} is not a diskjet checkpoint (format {header.get('format')!r})")
    return header


def read_checkpoint(path):
    """Header (dict), state arrays (dict) and per-piece arrays (list of dicts) of a checkpoint."""
    path = _existing(path)
    with np.load(path) as data:
        header = _header(path, data)
        state = {key[6:]: data[key] for key in data.files if key.startswith("state/")}
        pieces = [dict() for _ in header["pieces"]]
        for key in data.files:
            if key.startswith("piece"):
                index, name = key[5:].split("/", 1)
                pieces[int(index)][name] = data[key]
    return header, state, pieces


def restore(sim, header, state, pieces):
    """Put a checkpoint into a Simulation built with the same physics (same pieces, same units)."""
    names = [type(p).__name__ for p in sim.pieces]
    if names[:1] == ["Hydro"] and header["pieces"] == names[1:]:
        pieces = [{}] + list(pieces)  # written before hydro was a piece of the list
    elif names != header["pieces"]:
        raise ValueError(f"the checkpoint was written by a simulation with pieces {header['pieces']}, "
                         f"this one has {names}")
    from ..units import UnitSystem

    if UnitSystem.from_dict(header["units"]) != sim.units:
        raise ValueError(f"the checkpoint's units {header['units']} differ from the simulation's {sim.units!r}")
    steps = sim.integrator.name
    if header.get("time_steps", "global") != steps:
        raise ValueError(f"the checkpoint was written with {header.get('time_steps', 'global')} time steps, this "
                         f"simulation uses {steps} time steps (TimeStepping(block=...) must be the same)")
    # the arrays read are the simulation's from now on (a copy would hold the state twice)
    sim.replace_state({name: np.ascontiguousarray(values) for name, values in state.items()})
    low, high = header.get("step_range", [None, 0.0])
    sim.restore_progress(header["time"], header["dt_next"], header["initialised"], header["steps_taken"],
                         header["particle_updates"], header["wall_time"], [np.inf if low is None else low, high],
                         header.get("next_id"))
    from ..profiling import PassTimer

    sim.profile = PassTimer(header.get("profile"))
    for piece, values in zip(sim.pieces, pieces):
        piece.restore_state(sim, values)
    return sim


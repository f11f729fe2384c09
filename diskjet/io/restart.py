"""Continue a run from its checkpoint: rebuild the scene that the checkpoint holds, then restore its state.

Kept apart from :mod:`diskjet.io.checkpoint` (the file format, which the
Simulation itself reads and writes), since rebuilding needs the scenes, and
the scenes build Simulations.
"""
import tomllib

from ..scenes import scene_from_document
from .checkpoint import read_checkpoint, restore


def read_checkpoint_with_scene(path):
    """The scene a checkpoint holds, and its header, state arrays and per-piece arrays.

    Raises
    ------
    ValueError
        The checkpoint holds no scene (build the Simulation and call ``load_checkpoint``).
    FileNotFoundError
        There is no file at ``path``.
    """
    header, state, pieces = read_checkpoint(path)
    if not header.get("scene"):
        raise ValueError(f"checkpoint {path} holds no scene; build the Simulation as before and call "
                         "sim.load_checkpoint(path)")
    scene = scene_from_document(tomllib.loads(header["scene"]), text=header["scene"], source=str(path))
    return scene, header, state, pieces


def from_checkpoint(path):
    """Rebuild a Simulation from a checkpoint that holds its scene, ready to continue bitwise identically.

    Parameters
    ----------
    path : str or Path
        A checkpoint written by ``diskjet run`` or by :meth:`diskjet.Simulation.save_checkpoint`
        with ``scene_text``.

    Returns
    -------
    diskjet.Simulation

    Raises
    ------
    ValueError
        The checkpoint holds no scene (build the Simulation and call ``load_checkpoint``).
    FileNotFoundError
        There is no file at ``path``.
    """
    scene, header, state, pieces = read_checkpoint_with_scene(path)
    return restore(scene.build(), header, state, pieces)


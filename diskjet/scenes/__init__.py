"""Built-in scenes (initial conditions plus physics) and scene files."""
from .registry import (SCENES, RUN_PARAMETERS, Scene, SceneSpec, Variant, load_scene, make_scene, register,
                       scene_from_document)
from . import shock_tube, sedov, uniform_box  # noqa: F401  (registration)
from . import evrard, kepler, plummer  # noqa: F401  (registration)
from . import accretion_disk, viscous_ring  # noqa: F401  (registration)

__all__ = ["SCENES", "RUN_PARAMETERS", "Scene", "SceneSpec", "Variant", "load_scene", "make_scene", "register",
           "scene_from_document"]

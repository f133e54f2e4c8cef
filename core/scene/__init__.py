"""The scene layer: what is on the table and where (thesis §6.2), as data.

:mod:`core.scene.model` holds the frozen :class:`Scene` and its parts, :mod:`core.scene.loader`
reads and validates a TOML file (errors name the key), :mod:`core.scene.writer` writes one back,
:mod:`core.scene.packing` says where a cuboid fits in a region that holds others. This layer knows no
formulas: a scene's task presets are checked by the planning layer (:func:`core.planning.load_scene`).
"""

from core.scene.loader import (
    SCENE_KEYS,
    TaskCheck,
    load_scene,
    resolve_scene_path,
    scene_files,
    scene_from_dict,
)
from core.scene.model import (
    INTER,
    REGION_SHAPES,
    SCENES_DIR,
    Box,
    ConstraintPlane,
    Location,
    ObjectSpec,
    RobotSpec,
    Scene,
    SceneError,
    TaskPreset,
    region_overlap,
)
from core.scene.packing import circle_fit, square_fit

__all__ = [
    "INTER", "REGION_SHAPES", "SCENES_DIR", "SCENE_KEYS", "Box", "ConstraintPlane", "Location", "ObjectSpec",
    "RobotSpec", "Scene", "SceneError", "TaskCheck", "TaskPreset", "circle_fit", "load_scene", "region_overlap",
    "resolve_scene_path", "scene_files", "scene_from_dict", "square_fit",
]

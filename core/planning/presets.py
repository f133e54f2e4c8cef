"""A scene loaded for planning: the scene layer's loader with each ``[[tasks]]`` preset's formula
checked like a typed task (syntax, co-safety, the scene's propositions: :func:`parse_task`).

The scene layer knows no formulas; it takes the check as a function (:data:`core.scene.TaskCheck`).
"""

from __future__ import annotations

from pathlib import Path

from core import scene as scene_layer
from core.planning.ltl import TaskError, parse_task
from core.scene import Scene


def preset_problem(formula: str, scene: Scene) -> str | None:
    """What is wrong with ``formula`` as a task on ``scene`` (message and hint), or None."""
    try:
        parse_task(formula, scene)
    except TaskError as e:
        return e.message + (f" ({e.hint})" if e.hint else "")
    return None


def load_scene(name_or_path: str | Path = "assistive", regions: str | None = None) -> Scene:
    """Read and validate a scene file (:func:`core.scene.load_scene`), its presets checked as tasks."""
    return scene_layer.load_scene(name_or_path, regions, check_task=preset_problem)


def scene_from_dict(data: dict, source: str = "<scene>", allow_empty: bool = False) -> Scene:
    """Build a validated scene from parsed TOML (:func:`core.scene.scene_from_dict`), presets checked."""
    return scene_layer.scene_from_dict(data, source, allow_empty, check_task=preset_problem)

"""The task presets of the open scene (its ``[[tasks]]``; the thesis's four live in
``scenes/assistive.toml``), as the Task dropdown offers them.

Typing in the formula box turns the choice into :data:`CUSTOM` (the preset's sentence is hidden).
"""

from __future__ import annotations

from core.scene import Scene, TaskPreset

CUSTOM = "Custom"


def preset_titles(scene: Scene) -> list[str]:
    """The dropdown's options: the scene's presets, then :data:`CUSTOM`."""
    return [t.title for t in scene.tasks] + [CUSTOM]


def preset_by_title(scene: Scene, title: str) -> TaskPreset | None:
    """The preset named ``title`` (``"Task 2"``), or None for a custom formula."""
    return scene.task(title)


def matching_preset(scene: Scene, formula: str) -> TaskPreset | None:
    """The preset whose formula is ``formula`` exactly (after trimming), or None."""
    text = formula.strip() if isinstance(formula, str) else ""
    return next((t for t in scene.tasks if t.formula == text), None)

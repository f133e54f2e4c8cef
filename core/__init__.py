"""taskrelax's core: plan pick-and-place tasks from LTL and execute them with a relaxed, constrained
QP controller, in layers (docs/ARCHITECTURE.md): ``core.scene`` → ``core.planning`` /
``core.control`` / ``core.sim`` → ``core.execution`` → the CLIs.

The short public face, loaded on first use (importing ``core.control`` does not load Spot)::

    from core import load_scene, plan_task
    result = plan_task(load_scene("assistive"), "F(meat.heat & salad.pers & X F meat.pers)")
    print(result.plan.summary())
"""

from __future__ import annotations

import importlib

_FACE = {
    "load_scene": "core.planning.presets",
    "scene_from_dict": "core.planning.presets",
    "plan_task": "core.planning.planner",
    "PlanResult": "core.planning.planner",
    "TaskError": "core.planning.ltl",
    "SceneError": "core.scene.model",
}
__all__ = sorted(_FACE)


def __getattr__(name: str):
    if name in _FACE:
        return getattr(importlib.import_module(_FACE[name]), name)
    raise AttributeError(f"module 'core' has no attribute {name!r}")

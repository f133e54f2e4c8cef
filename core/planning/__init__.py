"""The planning layer (thesis §3.3–3.5): the formula and its automaton (:mod:`~core.planning.ltl`,
Spot), the manipulation abstraction (:mod:`~core.planning.abstraction`), their product and its
search (:mod:`~core.planning.product`, :mod:`~core.planning.heuristic`), and the plan
(:mod:`~core.planning.planner`). It knows no kinematics, control or physics: it never imports
``core.control``, ``core.robots`` or ``core.sim`` (an import-linter contract in ``pyproject.toml``).
"""

from core.planning.ltl import Automaton, TaskError, parse_task
from core.planning.planner import THESIS_TASKS, Plan, PlanResult, plan_task
from core.planning.presets import load_scene, scene_from_dict

__all__ = ["THESIS_TASKS", "Automaton", "Plan", "PlanResult", "TaskError", "load_scene", "parse_task", "plan_task",
           "scene_from_dict"]

"""Reach marking (studio.reach) against the motion controller's own behaviour: where the verdict is
"reachable" the controller, integrated in closed loop from home, takes the gripper to the object's
approach and grasp poses; where it says "out of reach" the controller does not get there."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from core.control.actions import WorldState
from core.control.controller import MotionController
from core.planning import scene_from_dict
from core.robots import Jaco
from core.steps import ActionKind, ExecutedAction
from studio.reach import reach_map, reach_of

MAX_STEPS = 2400  # 12 s of control at 5 ms: every reachable pre-move/move here converges far sooner


def scene_with_probe(scene, center):
    """The assistive scene with its pen starting in a probe location at ``center``."""
    data = copy.deepcopy(scene.data)
    data.pop("tasks", None)
    data["locations"]["probe"] = {"label": "probe", "center": list(center)}
    data["objects"]["pen"]["at"] = "probe"
    side = scene.square_side  # regions may not overlap: drop the empty ones the probe's would
    taken = {o["at"] for o in data["objects"].values()}
    for name, loc in list(data["locations"].items()):
        c = loc.get("center")
        if name not in taken and c and abs(c[0] - center[0]) < side and abs(c[1] - center[1]) < side:
            del data["locations"][name]
    return scene_from_dict(data, source="<probe>")


def controller_gets_there(scene, robot) -> bool:
    """PRE_MOVE then MOVE to the pen in ``probe``, q integrated from qdot (no simulator)."""
    ctrl = MotionController(scene, robot)
    world = WorldState.initial(scene)
    q = robot.home.copy()
    for kind in (ActionKind.PRE_MOVE, ActionKind.MOVE):
        ctrl.begin(ExecutedAction(kind, "pen", "probe"), q, world)
        for _ in range(MAX_STEPS):
            res = ctrl.step(q, world)
            if res.done:
                break
            q = q + res.qdot * ctrl.params.period
        if res.status != "converged":
            return False
        assert robot.within_limits(q)
    return True


def test_every_thesis_location_is_in_reach(scene):
    robot = Jaco.from_scene(scene)
    verdicts = reach_map(scene, robot, {loc.name: loc.center for loc in scene.locations})
    assert all(v.ok for v in verdicts.values()), [v for v in verdicts.values() if not v.ok]


@pytest.mark.parametrize("center", [(0.2, 0.0), (0.3, 0.55), (0.75, 0.65), (0.1, 0.1), (0.5, 0.5)])
def test_verdict_agrees_with_the_controller(scene, center):
    probe = scene_with_probe(scene, center)
    robot = Jaco.from_scene(probe)
    verdict = reach_of(probe, robot, "probe", np.array(center))
    assert verdict.ok == controller_gets_there(probe, robot), verdict
    assert verdict.ok or "joint limits" in verdict.reason or "cylinder" in verdict.reason

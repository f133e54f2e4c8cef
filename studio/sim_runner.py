"""The studio's runner: a plan's actions in closed loop on MuJoCo, one control period per call.

:func:`make_runner` builds a :class:`StepRunner` on ``core.sim.SimWorld`` and
``core.controller.MotionController`` (thesis §3.5, Fig. 3.5, Table 4.1): per action it calls
``ctrl.begin(action, q, world)`` with the *current* simulated poses (so dragged objects and regions
count at once), then each :meth:`StepRunner.advance` reads MuJoCo, runs one ``ctrl.step``, feeds the
servos and steps MuJoCo by 5 ms. Grasp and place close or open the fingers and wait for them to
settle; a grasp that does not hold, or an object that slips out during a hold, fails the run with
the action named. The loop is the one ``core.executor`` documents, cut into single periods so that
the studio can pause, step one action and pace the simulation.
"""

from __future__ import annotations

import numpy as np
import viser.transforms as vtf

from core.actions import WorldState
from core.controller import MotionController
from core.scene import Scene
from core.steps import ActionKind
from studio.execution import Snapshot, StepReport

GRIPPER_SETTLE = 0.6
"""Simulated seconds the fingers get to close or open (grasp, place)."""
GRASP_CHECK_EVERY = 20
"""Control periods between two grasp checks while an object is held."""


class ExecutionUnavailable(RuntimeError):
    """The simulation cannot be built here (missing model, bad scene); the message says why."""


def make_runner(scene: Scene, plan, start_positions: dict[str, np.ndarray] | None = None,
                region_centres: dict[str, np.ndarray] | None = None) -> "StepRunner":
    """A runner for ``plan`` in a fresh MuJoCo world, objects and regions where the studio has them."""
    try:
        from core.sim.world import SimWorld
    except Exception as e:  # pragma: no cover - depends on the install
        raise ExecutionUnavailable(f"the MuJoCo world is not available: {e}") from e
    try:
        world = SimWorld(scene)
    except Exception as e:
        raise ExecutionUnavailable(f"building the MuJoCo world failed: {type(e).__name__}: {e}") from e
    for name, c in (region_centres or {}).items():
        world.move_region(name, c)
    for name, p in (start_positions or {}).items():
        world.move_object(name, p, [1.0, 0.0, 0.0, 0.0])
    return StepRunner(scene, plan, world)


class StepRunner:
    """Executes ``plan.actions`` one control period at a time (see :class:`studio.execution.Runner`)."""

    def __init__(self, scene: Scene, plan, world):
        self.scene = scene
        self.plan = plan
        self.world = world
        self.actions = list(plan.actions)
        self.ctrl = MotionController(scene, None)
        self.dt = float(world.config.control_period)
        self.index = 0
        self.held: str | None = None
        self.placement = dict(scene.initial_placement)
        self._started = False
        self._gripper_time = 0.0
        self._last = None
        self._steps_in_action = 0
        self.done = False
        self.failure: str | None = None

    # ---- world state for the controller ------------------------------------------------------------
    def world_state(self) -> WorldState:
        objects = {}
        for name, (pos, quat) in self.world.object_poses().items():
            T = np.eye(4)
            T[:3, :3] = vtf.SO3(quat).as_matrix()
            T[:3, 3] = pos
            objects[name] = T
        regions = {k: np.array([v[0], v[1], self.scene.table_top]) for k, v in self.world.region_centers.items()}
        regions["inter"] = np.array(self.scene.robot.inter, dtype=float)
        return WorldState(objects, regions, self.held, self.scene.object_size, dict(self.placement))

    # ---- one period ----------------------------------------------------------------------------------
    def advance(self) -> StepReport:
        if self.done:
            return StepReport("done", "", self.index)
        if self.failure is not None:
            return StepReport("failed", self.failure, self.index)
        action = self.actions[self.index]
        if not self._started:
            try:
                self.ctrl.begin(action, self.world.q, self.world_state())
            except Exception as e:
                return self._fail(f"action {self.index + 1} ({action}) could not start: {e}")
            self._started = True
            self._steps_in_action = 0
            self._gripper_time = 0.0
            if action.kind.is_gripper:
                self.world.set_gripper(action.kind is ActionKind.GRASP)
        self._steps_in_action += 1
        if action.kind.is_gripper:
            self.world.hold(self.dt)
            self._gripper_time += self.dt
            if self._gripper_time + 1e-9 < GRIPPER_SETTLE:
                return StepReport("running", "", self.index)
            return self._finish_gripper(action)
        res = self.ctrl.step(self.world.q, self.world_state())
        self._last = res
        if res.status in ("infeasible", "solver_error", "stalled"):
            return self._fail(f"action {self.index + 1} ({action}): {res.message}")
        self.world.control_step(res.qdot)
        if self.held is not None and self._steps_in_action % GRASP_CHECK_EVERY == 0 and not self.world.is_grasped(self.held):
            return self._fail(f"action {self.index + 1} ({action}): the {self.held} slipped out of the grasp")
        if res.status == "converged":
            return self._next()
        return StepReport("running", "", self.index)

    def _finish_gripper(self, action) -> StepReport:
        if action.kind is ActionKind.GRASP:
            if not self.world.is_grasped(action.object):
                left, right = self.world.finger_contacts(action.object)
                touching = "no finger touches it" if not (left or right) else "only one finger touches it"
                return self._fail(f"action {self.index + 1} ({action}): the grasp does not hold the {action.object}: {touching}")
            self.held = action.object
            self.placement.pop(action.object, None)
        else:
            self.held = None
            self.placement[action.object] = action.location
        return self._next()

    def _next(self) -> StepReport:
        finished = self.index
        self.index += 1
        self._started = False
        self.world.sync_reference()
        if self.index >= len(self.actions):
            self.done = True
            self.index = len(self.actions) - 1
            return StepReport("done", f"{len(self.actions)} actions executed", finished)
        return StepReport("action_done", "", finished)

    def _fail(self, message: str) -> StepReport:
        self.failure = message
        return StepReport("failed", message, self.index)

    # ---- interaction ---------------------------------------------------------------------------------
    def move_object(self, name: str, position: np.ndarray) -> None:
        if name == self.held:
            return  # the gripper has it: dragging it would tear it out of the fingers
        self.world.move_object(name, position, [1.0, 0.0, 0.0, 0.0])

    def move_region(self, name: str, center: np.ndarray) -> None:
        self.world.move_region(name, center)

    # ---- what the viewer shows ---------------------------------------------------------------------
    def snapshot(self) -> Snapshot:
        ctrl = self.ctrl
        res = self._last
        cone = next((c for c in ctrl.constraints if type(c).__name__ == "ApproachCone"), None) if self._started else None
        angle = limit = None
        if cone is not None:
            limit = float(cone.angle)
            angle = float(cone.angle - cone.values[0])
        ee, _ = self.world.ee_pose()
        roi = ctrl.region_of_interest if (self._started and self.actions[self.index].kind is ActionKind.RELAXED_HOLD) else None
        return Snapshot(
            time=self.world.time,
            q=self.world.q,
            objects=self.world.object_poses(),
            ee=ee,
            action_index=self.index if not self.done else None,
            region_of_interest=roi,
            roi_key=(self.index, None if roi is None else tuple(np.round(roi.center, 4))),
            constraints=tuple(ctrl.constraints) if self._started else (),
            distances=dict(res.distances) if (res is not None and self._started) else {},
            line_cone_angle=angle,
            line_cone_limit=limit,
            task_error=float(res.task_error) if (res is not None and self._started) else None,
            links={k: (v.position, v.quaternion) for k, v in self.world.body_poses().items()},
        )

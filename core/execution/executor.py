"""Executing a plan's actions in closed loop on the MuJoCo world (thesis §3.5, Fig. 3.5, Table 4.1).

Every 5 ms control period (Table 6.3) the :class:`Executor` reads the simulated joint angles and the
*current* object poses and region centres into a :class:`~core.control.actions.WorldState`, runs one step of
the :class:`~core.control.controller.MotionController` and feeds the resulting joint velocities to the arm
servos (``q_ref += qdot dt``). Because every step reads the world afresh, an object or a region that
moves (dragged in the viewer, nudged by a test) is followed at once: the scene is reactive (§7.2).

Grasp and place close and open the fingers (§3.3.6); a grasp only counts if both fingers touch the
object. A run stops at the first failure with a :class:`Failure` that names the action and the reason:

========================  ==========================================================================
``stalled``               the controller stopped before the target (a local minimum, Table 6.3)
``infeasible``            the QP had no solution (the constraints admit no joint velocity)
``solver_error``          the QP solver failed
``time_limit``            the action did not finish within ``ExecutionConfig.action_time_limit``
``grasp_failed``          the fingers closed without holding the object
``grasp_lost``            the held object slipped from the grasp
``setup_error``           the controller could not set the action up (unknown object or region)
``region_full``           the free space left in the destination region cannot take the held object
========================  ==========================================================================

The executor is steppable: :meth:`Executor.step` advances one control period and returns a
:class:`StepReport` (``running``, ``action_done``, ``done`` or ``failed``), so a viewer can run it in a
background thread with pause, single actions and speed control; :meth:`run_action` and :meth:`run`
loop over it. Every step appends a sample to the :class:`~core.execution.trace.Trace` and hands it to the
``on_sample`` callback.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

from core.control.actions import TABLE_4_1, WorldState
from core.control.controller import (
    ControlError,
    MotionController,
    RegionFull,
    StepResult,
)
from core.control.geometry import PyramidTrunk
from core.execution.resting import RESTING_TOLERANCE, UPRIGHT_TOLERANCE, region_of, tilt  # noqa: F401 (re-exported)
from core.execution.trace import Trace
from core.robots import DOWN, Arm
from core.scene import INTER, Scene
from core.sim.world import SimWorld
from core.steps import ActionKind, ExecutedAction

FAILURE_REASONS = {
    "stalled": "stalled before the target (a local minimum)",
    "infeasible": "the QP is infeasible",
    "solver_error": "the QP solver failed",
    "time_limit": "the action ran out of time",
    "grasp_failed": "the fingers closed without holding the object",
    "grasp_lost": "the object slipped from the grasp",
    "setup_error": "the action could not be set up",
    "region_full": "the region has no free space for the object",
    "violated": "the task can no longer be satisfied",
    "replan_limit": "too many replans",
    "no_plan": "no plan from the observed state",
    "knocked_over": "an object the task needs lies tipped over",
}

@dataclass(frozen=True)
class ExecutionConfig:
    """Executor settings (our choices; the thesis runs each action until its stop criterion)."""

    action_time_limit: float = 30.0
    """Simulated seconds an action may take before it fails with ``time_limit``."""
    grasp_seconds: float = 0.5
    """Time given to the fingers to close on the object."""
    release_seconds: float = 0.4
    """Time given to the fingers to open (at most, for a place that ends on release:
    :attr:`core.control.actions.ActionSpec.ends_on_release`)."""
    release_opening: float = 0.1
    """How close (rad) to fully open both finger joints must be for a place that ends on release
    (the pads let go of the cuboid within about 20 ms; from holding it, 0.6 rad closed, they reach
    0.1 within about 50 ms)."""
    slip_tolerance: float = 0.02
    """Drift (m) of the held object relative to the hand that counts as slipping from the grasp."""
    contact_grace: float = 0.1
    """Seconds a held object may lose contact with a finger before the grasp counts as lost."""
    touchdown_seconds: float = 0.05
    """A relaxed hold is complete once the held object has rested on the table this long (see
    :meth:`Executor._touched_down`)."""
    touchdown_error: float = 0.02
    """...provided the distance-to-plane error is at most this (m)."""
    touchdown_press: float = 0.005
    """...or at once when the table has pushed the held object this far (m) up in the hand (ours, issue 20): a
    tall object hangs lower than its nominal grasp, meets the table well above the plane, and the descent
    pressed a pencil out of the pads before the object had rested the touchdown time."""


@dataclass(frozen=True)
class Failure:
    """Why a run stopped: the action (index into the plan's actions) and the reason."""

    action_index: int
    action: ExecutedAction
    reason: str
    message: str
    time: float

    def __str__(self) -> str:
        return f"action {self.action_index + 1} ({self.action}) failed at t = {self.time:.2f} s: {FAILURE_REASONS[self.reason]}: {self.message}"

    def to_json(self) -> dict:
        return {
            "action_index": self.action_index,
            "action": self.action.to_json(),
            "reason": self.reason,
            "message": str(self),
            "time": self.time,
        }


@dataclass
class ActionRecord:
    """How one action went."""

    index: int
    action: ExecutedAction
    start: float
    end: float | None = None
    steps: int = 0
    status: str = "running"
    task_error: float | None = None
    message: str = ""


@dataclass
class StepReport:
    """Outcome of one control period: ``status`` is running | action_done | done | failed."""

    status: str
    message: str = ""
    action_index: int | None = None


@dataclass
class ExecutionResult:
    """The run as a whole."""

    executed: bool
    failure: Failure | None
    records: list[ActionRecord]
    sim_seconds: float
    wall_seconds: float
    trace: Trace | None = None
    final_objects: dict = field(default_factory=dict)
    regions: dict = field(default_factory=dict)
    replans: list = field(default_factory=list)
    """Replans of the task loop (:class:`core.execution.taskloop.TaskLoop`); empty for a plain executor."""
    observed: list = field(default_factory=list)
    """Observed placements at the start and at each change (task loop)."""
    standing: dict | None = None
    """A standing order's lasso, turns and word (:meth:`core.execution.standing_loop.StandingLoop.summary`)."""

    @property
    def min_signed_distance(self) -> dict[str, float]:
        return self.trace.min_distances() if self.trace is not None else {}


def cone_angle(rotation: np.ndarray) -> float:
    """Angle between the end-effector approach axis and the downward vertical (Fig. 6.8)."""
    c = float(rotation[:, 0] @ DOWN)
    return math.acos(max(-1.0, min(1.0, c)))


def region_event(roi, time: float, action_index: int) -> dict:
    """A trace event describing the region of interest (§5.4) the controller set up."""
    event = {
        "time": float(time),
        "kind": "region_of_interest",
        "action_index": int(action_index),
        "center": [float(x) for x in roi.center],
        "plane_offset": float(roi.target_plane.offset),
        "plane_normal": [float(x) for x in roi.target_plane.normal],
        "anchor": float(roi.anchor),
    }
    if isinstance(roi, PyramidTrunk):
        event.update(shape="square", side=float(roi.side), slope=float(roi.slope), yaw=float(roi.yaw))
    else:
        event.update(shape="circle", radius=float(roi.radius), tan_phi=float(roi.tan_phi))
    return event


class Executor:
    """Runs ``actions`` (a plan's :class:`~core.steps.ExecutedAction` list) on a :class:`SimWorld`.

    >>> ex = Executor(scene, plan.actions)           # doctest: +SKIP
    >>> result = ex.run()                             # or: while ex.step().status == "running": ...
    """

    def __init__(
        self,
        scene: Scene,
        actions: Sequence[ExecutedAction],
        world: SimWorld | None = None,
        controller: MotionController | None = None,
        config: ExecutionConfig = ExecutionConfig(),
        record: bool = True,
        on_sample: Callable[[dict], None] | None = None,
        meta: dict | None = None,
    ):
        self.scene = scene
        self.actions = list(actions)
        self.world = world or SimWorld(scene)
        self.robot: Arm = controller.robot if controller is not None else Arm.from_scene(scene)
        self.controller = controller or MotionController(scene, self.robot)
        self.config = config
        self.dt = self.world.config.control_period
        self.on_sample = on_sample
        self.inter = np.array(scene.robot.inter, dtype=float)
        self.index = 0
        self.held: str | None = None
        self.placement = dict(scene.initial_placement)
        self._shapes = {o.name: o.geometry for o in scene.objects}
        self.failure: Failure | None = None
        self.records: list[ActionRecord] = []
        self.last: StepResult | None = None
        self._started = False
        self._phase_end = 0.0
        self._ends_on_release = False  # the place under way ends on release (set as it begins)
        self._grip_rel: np.ndarray | None = None
        self._lost_since: float | None = None
        self._touch_since: float | None = None
        self._roi = None
        self._wall = 0.0
        self.trace = Trace(meta=self._meta(meta or {})) if record else None

    @classmethod
    def from_plan(cls, scene: Scene, plan, **kw) -> "Executor":
        """An executor for ``plan.actions`` of a :class:`core.planning.planner.Plan`."""
        return cls(scene, plan.actions, **kw)

    # ---- state -----------------------------------------------------------------------------------
    @property
    def state(self) -> str:
        """``ready`` | ``running`` | ``done`` | ``failed``."""
        if self.failure is not None:
            return "failed"
        if self.index >= len(self.actions):
            return "done"
        return "running" if self._started or self.records else "ready"

    @property
    def action(self) -> ExecutedAction | None:
        """The action being executed (None once the run is over)."""
        return self.actions[self.index] if self.index < len(self.actions) else None

    @property
    def action_started(self) -> bool:
        """Whether the current action has begun (controller set up, or fingers moving)."""
        return self._started

    @property
    def time(self) -> float:
        return self.world.time

    def world_state(self) -> WorldState:
        """The controller's view of the world now: object poses, held object, region centres."""
        regions = dict(self.world.region_centers)
        regions[INTER] = self.inter
        return WorldState(self.world.object_transforms(), regions, self.held, self.scene.object_size, dict(self.placement),
                          self._shapes)

    # ---- reactivity ------------------------------------------------------------------------------
    def move_object(self, name: str, position) -> None:
        """Move a cuboid (a user dragging it); the next control step sees it."""
        self.world.move_object(name, position)

    def move_region(self, name: str, center) -> None:
        """Move a region's centre (or the intermediate point ``inter``); the next control step sees it."""
        if name == INTER:
            self.inter = np.asarray(center, dtype=float).reshape(3).copy()
        else:
            self.world.move_region(name, center)

    def splice(self, actions: Sequence[ExecutedAction]) -> None:
        """Replace the actions not yet done by ``actions`` (a new plan). The current action, if it
        has begun, is cut short: its record says ``aborted`` and the arm stops where it is."""
        if self._started and self.records and self.records[-1].status == "running":
            rec = self.records[-1]
            rec.end, rec.status, rec.message = self.world.time, "aborted", "cut short by a replan"
            self.index += 1
            self.world.sync_reference()
        self._started = False
        self.actions = self.actions[: self.index] + list(actions)
        if self.trace is not None:
            self.trace.meta["actions"] = [a.to_json() for a in self.actions]

    # ---- stepping --------------------------------------------------------------------------------
    def step(self) -> StepReport:
        """Advance one control period (5 ms of simulated time)."""
        if self.failure is not None:
            return StepReport("failed", str(self.failure), self.failure.action_index)
        if self.index >= len(self.actions):
            return StepReport("done", "all actions executed", None)
        t0 = _time.perf_counter()
        try:
            report = self._step()
        finally:
            self._wall += _time.perf_counter() - t0
        return report

    def run_action(self) -> StepReport:
        """Step until the current action finishes (or the run fails)."""
        while True:
            r = self.step()
            if r.status != "running":
                return r

    def run(self) -> ExecutionResult:
        """Execute every remaining action; returns the outcome with the trace."""
        while self.step().status in ("running", "action_done"):
            pass
        return self.result()

    def result(self) -> ExecutionResult:
        return ExecutionResult(
            executed=self.failure is None and self.index >= len(self.actions),
            failure=self.failure,
            records=list(self.records),
            sim_seconds=self.world.time,
            wall_seconds=self._wall,
            trace=self.trace,
            final_objects={
                name: {"position": self.world.object_pose(name)[0].tolist(), "location": region_of(self.scene, self.world, name)}
                for name in self.scene.object_names
            },
            regions=self.region_summary(),
        )

    def region_summary(self) -> dict:
        s = self.scene
        return {
            loc.name: {
                "label": loc.label,
                "center": self.world.region_centers[loc.name].tolist(),
                "shape": s.region_shape,
                "size": s.region_size_of(loc.name),
            }
            for loc in s.locations
        }

    def _step(self) -> StepReport:
        action = self.actions[self.index]
        if not self._started:
            report = self._begin(action)
            if report is not None:
                return report
        if action.kind.is_gripper:
            return self._gripper_step(action)
        return self._motion_step(action)

    def _begin(self, action: ExecutedAction) -> StepReport | None:
        self._started = True
        self.records.append(ActionRecord(self.index, action, self.world.time))
        if action.kind.is_gripper:  # the arm stops where it is (no catching up with a set point ahead of it)
            self.controller.begin(action, self.world.q, self.world_state())
            self.world.sync_reference()
        if action.kind is ActionKind.GRASP:
            self.world.set_gripper(True)
            self._phase_end = self.world.time + self.config.grasp_seconds
            return None
        if action.kind is ActionKind.PLACE:
            self.world.set_gripper(False)
            self._phase_end = self.world.time + self.config.release_seconds
            self._ends_on_release = TABLE_4_1[action.kind].at(self.controller.params.relax).ends_on_release
            return None
        then, later = (list(self.actions[self.index + 1 : self.index + 3]) + [None, None])[:2]
        try:
            self.controller.begin(action, self.world.q, self.world_state(), then, later)
        except RegionFull as exc:
            return self._fail("region_full", f"{action}: {exc}")
        except (ControlError, KeyError, ValueError) as exc:
            return self._fail("setup_error", str(exc))
        self._roi = None
        return None

    def _released(self, action: ExecutedAction) -> bool:
        """Whether a place that ends on release (Table 4.1's relaxed column) has let go of its object."""
        return (action.kind is ActionKind.PLACE and self._ends_on_release
                and self.world.released(action.object, self.config.release_opening))

    def _gripper_step(self, action: ExecutedAction) -> StepReport:
        self.last = None
        self._sample({})
        self.world.control_step(np.zeros(self.robot.dof))
        self.records[-1].steps += 1
        if self.world.time + 1e-9 < self._phase_end and not self._released(action):
            return StepReport("running", "", self.index)
        if action.kind is ActionKind.GRASP:
            if not self.world.is_grasped(action.object):
                f1, f2 = self.world.finger_contacts(action.object)
                touching = "one finger touches it" if f1 != f2 else "neither finger touches it"
                return self._fail("grasp_failed", f"after closing the fingers for {self.config.grasp_seconds:.2f} s {touching}")
            self.held = action.object
            self._grip_rel = self._relative_pose(action.object)
            self._lost_since = None
            self.placement[action.object] = INTER
            if self.trace is not None:
                self.trace.mark(self.world.time, "grasp", action.object, self.index)
        else:
            self.held = None
            self._grip_rel = None
            self.placement[action.object] = action.location
            if self.trace is not None:
                self.trace.mark(self.world.time, "place", action.object, self.index)
        return self._finish("done")

    def _motion_step(self, action: ExecutedAction) -> StepReport:
        q = self.world.q
        res = self.controller.step(q, self.world_state())
        self.last = res
        if self.controller.region_of_interest is not self._roi:
            self._roi = self.controller.region_of_interest
            if self.trace is not None and self._roi is not None:
                self.trace.events.append(region_event(self._roi, self.world.time, self.index))
        self._sample(res.distances, q, fresh_kinematics=True)
        rec = self.records[-1]
        rec.steps += 1
        rec.task_error = res.task_error
        if res.status == "converged":
            return self._finish(res.message or "converged")
        if res.status in ("stalled", "infeasible", "solver_error"):
            return self._fail(res.status, res.message)
        self.world.control_step(res.qdot)
        if self.held is not None:
            if action.kind is ActionKind.RELAXED_HOLD and self._pressed_down():
                return self._finish(f"{action}: the {self.held} touched down and the table pushes it up in the hand "
                                    f"(task error {res.task_error:.4f})")
            lost = self._check_grasp()
            if lost:
                return self._fail("grasp_lost", lost)
            plane_error = getattr(self.controller.objective, "distance_error", res.task_error)
            if action.kind is ActionKind.RELAXED_HOLD and self._touched_down(plane_error):
                return self._finish(f"{action}: the {self.held} touched down on the target plane (task error {res.task_error:.4f})")
        if self.world.time - rec.start > self.config.action_time_limit:
            return self._fail("time_limit", f"not finished after {self.config.action_time_limit:.0f} s of simulated time "
                              f"(task error {res.task_error:.4f})")
        return StepReport("running", "", self.index)

    def _finish(self, message: str) -> StepReport:
        rec = self.records[-1]
        rec.end, rec.status, rec.message = self.world.time, "done", message
        self.index += 1
        self._started = False
        if self.index >= len(self.actions):
            return StepReport("done", "all actions executed", rec.index)
        return StepReport("action_done", message if str(rec.action) in message else f"{rec.action}: {message}", rec.index)

    def _fail(self, reason: str, message: str) -> StepReport:
        action = self.actions[self.index]
        self.failure = Failure(self.index, action, reason, message, self.world.time)
        self._trace_failure()
        if self.records:
            rec = self.records[-1]
            rec.end, rec.status, rec.message = self.world.time, "failed", message
        return StepReport("failed", str(self.failure), self.index)

    def _trace_failure(self) -> None:
        """Mark the failure in the trace (the replay opens a failed run there)."""
        if self.trace is not None and self.failure is not None:
            f = self.failure
            self.trace.events.append({"time": float(f.time), "kind": "failure", "reason": f.reason, "message": f.message,
                                      "action_index": int(f.action_index)})

    def _pressed_down(self) -> bool:
        """The held object rests on the table and has been pushed up in the hand by ``touchdown_press``
        or more (along the world's z axis, from where the grasp held it)."""
        if self._grip_rel is None:
            return False
        _, hand_R = self.world.hand_pose()
        rise = float((hand_R @ (self._relative_pose(self.held) - self._grip_rel))[2])
        return rise >= self.config.touchdown_press and self.world.on_table(self.held)

    def _touched_down(self, task_error: float) -> bool:
        """The held object rests on the table: the relaxed hold has reached its target plane.

        The target plane is ``grasp_height`` above the table (eq. 4.24), computed for an object held
        exactly ``grasp_height`` below the end-effector; a real grasp sits a few millimetres off, so
        the object can meet the table just before the end-effector meets the plane, and the
        controller would stall there. Touching down counts as arriving (our rule). The error is the
        plane part alone: a turn still under way (a shared region's landing yaw) must not press and twist it.
        """
        if task_error > self.config.touchdown_error or not self.world.on_table(self.held):
            self._touch_since = None
            return False
        if self._touch_since is None:
            self._touch_since = self.world.time
        return self.world.time - self._touch_since >= self.config.touchdown_seconds

    # ---- grasp monitoring ------------------------------------------------------------------------
    def _relative_pose(self, name: str) -> np.ndarray:
        hand_p, hand_R = self.world.hand_pose()
        pos, _ = self.world.object_pose(name)
        return hand_R.T @ (pos - hand_p)

    def _check_grasp(self) -> str | None:
        drift = float(np.linalg.norm(self._relative_pose(self.held) - self._grip_rel))
        if drift > self.config.slip_tolerance:
            return f"the {self.held} moved {drift * 100:.1f} cm relative to the hand (tolerance {self.config.slip_tolerance * 100:.1f} cm)"
        if self.world.is_grasped(self.held):
            self._lost_since = None
            return None
        if self._lost_since is None:
            self._lost_since = self.world.time
        elif self.world.time - self._lost_since > self.config.contact_grace:
            return f"the fingers lost contact with the {self.held} for more than {self.config.contact_grace:.2f} s"
        return None

    # ---- trace -----------------------------------------------------------------------------------
    def _sample(self, distances: dict, q: np.ndarray | None = None, fresh_kinematics: bool = False) -> None:
        """Record the state now. ``fresh_kinematics``: the controller has just evaluated the robot at
        ``q``, so its Pinocchio data already holds the end-effector placement (no second pass)."""
        if self.trace is None and self.on_sample is None:
            return
        q = self.world.q if q is None else q
        if fresh_kinematics:
            M = self.robot.data.oMf[self.robot.ee_id]
            position, rotation = M.translation.copy(), M.rotation.copy()
        else:
            ee = self.robot.forward(q)
            position, rotation = ee.position.copy(), ee.rotation.copy()
        sample = {
            "time": self.world.time,
            "q": q,
            "ee_position": position,
            "ee_rotation": rotation,
            "action_index": self.index,
            "distances": dict(distances),
            "cone_angle": cone_angle(rotation),
            "objects": self.world.object_poses(),
            "gripper_closed": self.world.gripper_closed,
            "held": self.held,
            "regions": dict(self.world.region_centers),
        }
        if self.trace is not None:
            self.trace.append(sample)
        if self.on_sample is not None:
            self.on_sample(sample)

    def _meta(self, extra: dict) -> dict:
        s = self.scene
        cp = self.controller.cp
        meta = {
            "scene": s.name,
            "region_shape": s.region_shape,
            "objects": list(s.object_names),
            "locations": list(s.location_names),
            "actions": [a.to_json() for a in self.actions],
            "joint_lower": [float(x) if math.isfinite(x) else None for x in self.robot.lower],
            "joint_upper": [float(x) if math.isfinite(x) else None for x in self.robot.upper],
            "joint_names": list(self.robot.joint_names), "robot": self.robot.description.name,
            "cone_limit": float(cp.cone_angle),
            "control_period": self.dt,
            "robot_base": [float(x) for x in s.robot.base],
            "axis_radius": float(cp.axis_radius),
            "object_radius": float(self.controller.object_radius),
            "target_side": s.target_side,
            "target_radius": s.target_radius,
            "grasp_height": s.robot.grasp_height,
            "table_top": s.table_top,
            "regions": {
                loc.name: {"label": loc.label, "shape": s.region_shape, "size": s.region_size_of(loc.name), "colour": loc.colour,
                           "capacity": s.capacity_of(loc.name)}
                for loc in s.locations
            },
            "planes": {p.name: [*p.normal.tolist(), p.offset] for p in s.environment_planes},
        }
        meta.update(extra)
        return meta

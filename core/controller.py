"""The constrained motion controller (thesis §4.1, Table 4.1, Table 6.3).

Per action, :meth:`MotionController.begin` picks the objective and the constraints of Table 4.1
(:mod:`core.actions`), sets up the region of interest once (eqs. 4.13-4.15 and their square
analogue) and builds one persistent QP with a fixed number of rows. Every 5 ms control period,
:meth:`MotionController.step` reads the current joint angles and :class:`WorldState`, refreshes the
targets and constraint geometry, fills the QP rows and solves for the joint velocities:

    qdot = argmin ||J qdot + eta x~||^2 + lambda ||qdot||^2  s.t.  W qdot <= w     (eqs. 4.1, 4.24)

Stop criteria (Table 6.3): ``converged`` once the task error norm is at or below 0.009;
``stalled`` once the change of the task error between two steps, ||x~_k - x~_(k-1)||, has stayed
below the stability threshold for 100 consecutive steps without converging (a local minimum), or
after ``max_steps``. ``infeasible`` / ``solver_error`` report a failed QP with the reason.

Two additions to the thesis's controller (ours, both in :class:`~core.params.ControllerParams`):
the commanded joint velocity may change by at most ``max_acceleration * T`` per period (dropped for
a step in which it would make the QP infeasible), so a servoed arm can follow the command while it
rides a constraint boundary — without it the MuJoCo arm overshot the line-cone and point-cone
boundaries by up to 3 mrad / 2 mm; and the relaxed region of interest is centred for the held
*object* (see :meth:`MotionController._grasp_offset`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from core import actions as A
from core.actions import TABLE_4_1, ActionSpec, WorldState, pose_target, relaxed_plane
from core.constraints import (
    INF,
    ApproachCone,
    CentreLine,
    JointPositionLimits,
    JointVelocityLimits,
    ObjectCylinders,
    PlaneKeepOut,
    PointCone,
    RobotAxisCylinder,
    pyramid_planes,
)
from core.geometry import ConeTrunk, PyramidTrunk
from core.objectives import PlaneDistanceObjective, PoseObjective
from core.params import ConstraintParams, ControllerParams
from core.qp import ControlQP
from core.robot import Jaco, pointing_down
from core.steps import ActionKind, ExecutedAction

__all__ = ["MotionController", "StepResult", "WorldState", "ControlError"]

STATUSES = ("running", "converged", "stalled", "infeasible", "solver_error")

ACCELERATION_WIDENING = (1.0, 3.0, 10.0, None)
"""Factors tried on ``max_acceleration`` when the bounded QP is infeasible; None: no bound (ours)."""


class ControlError(ValueError):
    """An action the controller cannot set up (unknown object or location, scene without geometry)."""


@dataclass
class StepResult:
    """Outcome of one control step."""

    qdot: np.ndarray
    status: str
    task_error: float
    distances: dict[str, float] = field(default_factory=dict)
    message: str = ""

    @property
    def done(self) -> bool:
        return self.status != "running"

    @property
    def ok(self) -> bool:
        return self.status in ("running", "converged")


class MotionController:
    """Table 4.1 controller for the Jaco in ``scene``; ``begin`` an action, then ``step`` every period."""

    def __init__(self, scene, robot: Jaco | None = None, constraint_params: ConstraintParams | None = None,
                 params: ControllerParams | None = None):
        if not scene.has_geometry:
            raise ControlError(f"scene {scene.name!r} has no robot/table geometry: the controller needs the [robot] and [table] sections")
        self.scene = scene
        self.robot = robot or Jaco.from_scene(scene)
        self.cp = constraint_params or ConstraintParams()
        self.params = params or ControllerParams()
        self.object_radius = scene.object_size * np.sqrt(2.0) / 2.0  # R of Table 6.2 (0.0566 for l = 0.08)
        self.action: ExecutedAction | None = None
        self.spec: ActionSpec | None = None
        self.objective = None
        self.constraints: list = []
        self.limits: list = []
        self.region_of_interest: PyramidTrunk | ConeTrunk | None = None
        self.steps = 0
        self._qp: ControlQP | None = None
        self._qdot_prev = np.zeros(6)  # last commanded joint velocity, kept across actions
        self._tmp6 = np.zeros(6)

    # ---- set-up --------------------------------------------------------------------------------
    def begin(self, action: ExecutedAction, q: np.ndarray, world: WorldState, then: ExecutedAction | None = None) -> None:
        """Set up ``action`` from joint angles ``q`` and the world: objective, constraints, region, QP.

        ``then`` is the action that follows (if any): a relaxed hold at level ``all`` heads for the
        region above the place ``then`` goes down into (:data:`core.actions.REGION_AHEAD`).
        """
        spec = TABLE_4_1[action.kind].at(self.params.relax)
        self._check(action, world)
        self.action, self.spec, self.then = action, spec, then
        self.steps = 0
        self._stable = 0
        self._last_error = None
        self.region_of_interest = None
        self.constraints, self.limits = [], []
        self.objective = None
        self._qp = None
        if spec.objective is None:
            self._qdot_prev[:] = 0.0  # grasp and place hold the arm still
            return
        q = np.asarray(q, dtype=float)
        ee = self.robot.forward(q)
        self._start = _copy_ee(ee)
        if spec.relaxation is not None and spec.relaxation.region == A.REGION_AHEAD and self._ahead(ee, world) is None:
            spec = self.spec = TABLE_4_1[action.kind]  # no straight way ahead: the exact step
        cp, scene = self.cp, self.scene
        self._cyl_names = A.cylinder_objects(spec, action.object, world)
        builders = {
            A.VELOCITY: self._limits,
            A.ENVIRONMENT: lambda: [PlaneKeepOut.of("W(pi_1..3)", scene.environment_planes, cp.env_eta, cp.env_safe)],
            A.OBJECTS: lambda: [ObjectCylinders(self._cyl_names, self._bases(world), self.object_radius,
                                                cp.object_cut_height, cp.object_eta_line, cp.object_eta_plane)]
            if self._cyl_names else [],
            A.ROBOT_AXIS: lambda: [RobotAxisCylinder(self.robot.base, cp.axis_radius, cp.axis_eta)],
            A.CENTRE_LINE: lambda: [CentreLine(world.object_base(action.object), gain=cp.line_gain, object_name=action.object)],
            A.APPROACH_CONE: lambda: [ApproachCone(cp.cone_angle, cp.cone_eta)],
            A.REGION: lambda: [self._region(action, ee, world)],
        }
        for family in spec.constraints:
            self.constraints += builders[family]()
        if spec.objective == "pose":
            self.objective = PoseObjective(*pose_target(action.kind, action.object, action.location, world, scene, ee, self._start))
        elif spec.relaxation.keep_orientation:
            self.objective = PlaneDistanceObjective(self._plane(world, ee), rotation=pointing_down(A.ee_yaw(ee.rotation)))
        else:
            self.objective = PlaneDistanceObjective(self._plane(world, ee))
        n_rows = sum(c.n_rows for c in self.constraints)
        self._qp = ControlQP(n_rows, solver=self.params.solver)
        self._slices = []
        i = 0
        for c in self.constraints:
            self._slices.append((c, slice(i, i + c.n_rows)))
            i += c.n_rows
        qp = self._qp
        self._views = [(c, qp.W[s], qp.lower[s], qp.upper[s]) for c, s in self._slices]
        self._stability = self.params.stability(spec.objective)
        self._labels = [label for c in self.constraints for label in c.labels]
        self._values = [c.values for c in self.constraints]  # arrays the constraints update in place
        self._cylinders = next((c for c in self.constraints if isinstance(c, ObjectCylinders)), None)
        self._line = next((c for c in self.constraints if isinstance(c, CentreLine)), None)
        self._region_c = next((c for c in self.constraints if c.name in ("W(pi_4..7)", "W(l_cone^point)")), None)
        self._key = self._world_key(world)
        self._prev = np.zeros(self.objective.size)
        self._diff = np.zeros(self.objective.size)
        self._damping = self.params.damping * np.eye(6)
        self._smooth = self.params.smoothing * np.eye(6)

    def _joint_box(self, q: np.ndarray) -> None:
        """The QP's box from the joint position and velocity limits W(qdot) at ``q``."""
        qp = self._qp
        qp.box_lo.fill(-INF)
        qp.box_hi.fill(INF)
        for lim in self.limits:
            lim.bounds(q, qp.box_lo, qp.box_hi)

    def _limits(self) -> list:
        r, cp = self.robot, self.cp
        self.limits = [
            JointPositionLimits(r.lower, r.upper, cp.joint_gain, cp.joint_range, self.params.period),
            JointVelocityLimits(r.velocity_limit),
        ]
        return []

    def _plane(self, world: WorldState, ee):
        return relaxed_plane(self.spec.relaxation, self.action, world, self.scene, ee, self._start)

    def _region(self, action, ee, world):
        """The region of interest of a relaxed step (§5.4), set up from ``ee`` (eqs. 4.13-4.15), and its constraint."""
        plane = self._plane(world, ee)
        cp = self.cp
        rule = self.spec.relaxation.region
        if rule == A.REGION_COLUMN:  # straight along the plane normal from here
            self.region_of_interest = ConeTrunk.around(plane, ee.position, cp.column_radius, ee.position, margin=0.0,
                                                       anchor=self.params.error_norm)
            return PointCone(self.region_of_interest, cp.relaxed_region_eta)
        if rule == A.REGION_AHEAD:  # towards the disk above the place the next relaxed hold goes down into
            centre = self._ahead(ee, world)
            if centre is None:  # the region moved so that the way passes the robot axis: keep the old disk
                centre = self.region_of_interest.center if self.region_of_interest is not None else ee.position
            radius = min(self.scene.target_radius, self.scene.target_side / 2.0)
            self.region_of_interest = ConeTrunk.around(plane, centre, radius, ee.position, margin=cp.ahead_margin,
                                                       anchor=self.params.error_norm)
            return PointCone(self.region_of_interest, cp.relaxed_region_eta)
        centre = world.region(action.location) + self._grasp_offset(ee, world)
        if self.scene.region_shape == "square":
            self.region_of_interest = PyramidTrunk.around(plane, centre, self.scene.target_side, ee.position, margin=cp.region_margin,
                                                           anchor=self.params.error_norm)
            return pyramid_planes(self.region_of_interest, cp.square_eta, cp.square_safe)
        self.region_of_interest = ConeTrunk.around(plane, centre, self.scene.target_radius, ee.position, margin=cp.region_margin,
                                                           anchor=self.params.error_norm)
        return PointCone(self.region_of_interest, cp.point_cone_eta)

    def _ahead(self, ee, world: WorldState) -> np.ndarray:
        """Centre of the disk a relaxed hold heads for: above the place the next relaxed hold goes down
        into; None when there is no such place or when the straight way there passes the robot's axis
        cylinder W(l_z) closer than ``ahead_clearance``: sliding round the cylinder towards a disk is
        a local minimum, and the exact hold to the intermediate location (§3.3.2) is the way round."""
        then = self.then
        if then is None or then.kind is not ActionKind.RELAXED_HOLD or then.location not in world.regions:
            return None
        goal = world.region(then.location) + self._grasp_offset(ee, world)
        a, b, base = ee.position[:2], goal[:2], self.robot.base[:2]
        ab = b - a
        t = float(np.clip((base - a) @ ab / max(float(ab @ ab), 1e-12), 0.0, 1.0))
        passing = float(np.linalg.norm(a + t * ab - base))
        return goal if passing >= self.cp.axis_radius + self.cp.ahead_clearance else None

    def _grasp_offset(self, ee, world: WorldState) -> np.ndarray:
        """Horizontal offset of the end-effector from the held object's centre (ours).

        §6.3.1 sizes the relaxed target (L_d, r_d) for the *object's* centre; a real grasp holds it
        a few mm off the end-effector, so the region of interest is shifted by that offset and the
        object, not the end-effector, lands inside the target. Only a tracked object (its centre
        within one cuboid side of the end-effector) counts; otherwise no shift.
        """
        held = world.held
        if held is None or held not in world.objects:
            return np.zeros(3)
        offset = ee.position - world.objects[held][:3, 3]
        offset[2] = 0.0
        return offset if float(np.linalg.norm(offset)) < world.object_size else np.zeros(3)

    def _bases(self, world: WorldState) -> list[tuple[float, float, float]]:
        """Base centres of the objects with a cylinder: centre minus half a side along each one's z axis
        (plain floats: a handful of objects, every step)."""
        h = world.object_size / 2.0
        out = []
        for name in self._cyl_names:
            r0, r1, r2 = world.objects[name][:3].tolist()
            out.append((r0[3] - r0[2] * h, r1[3] - r1[2] * h, r2[3] - r2[2] * h))
        return out

    def _check(self, action: ExecutedAction, world: WorldState) -> None:
        if action.object not in world.objects:
            raise ControlError(f"{action}: no object {action.object!r} in the world state; known: {', '.join(world.objects)}")
        if action.kind in (ActionKind.RELAXED_HOLD,) and action.location not in world.regions:
            raise ControlError(f"{action}: no region {action.location!r} in the world state; known: {', '.join(world.regions)}")

    # ---- per step ------------------------------------------------------------------------------
    def _world_key(self, world: WorldState) -> tuple:
        """The part of the world this action's targets depend on (re-targeting only when it changes)."""
        kind, act = self.action.kind, self.action
        if self.spec.relaxation is not None and self.spec.relaxation.region == A.REGION_COLUMN:
            return ()  # a lift straight up from where the step began
        if kind in (ActionKind.PRE_MOVE, ActionKind.MOVE, ActionKind.POST_PLACE_MOVE):
            return tuple(world.objects[act.object].ravel().tolist())
        if kind is ActionKind.HOLD:
            key = tuple(np.asarray(world.regions.get("inter", self.scene.robot.inter)).tolist())
            then = self.then
            if self.spec.relaxation is not None and then is not None and then.location in world.regions:
                key += tuple(world.region(then.location).tolist())
            return key
        if kind is ActionKind.RELAXED_HOLD:
            return tuple(world.region(act.location).tolist())
        return ()

    def _refresh(self, world: WorldState, ee) -> None:
        """Follow moving objects and regions: targets and constraint geometry from the current world."""
        if self._cylinders is not None:
            self._cylinders.set_bases(self._bases(world))
        key = self._world_key(world)
        if key == self._key:
            return
        self._key = key
        act = self.action
        if self._line is not None:
            self._line.set_line(world.object_base(act.object))
        if self.objective.kind == "pose":
            self.objective.set_target(*pose_target(act.kind, act.object, act.location, world, self.scene, ee, self._start))
            return
        self.objective.set_plane(self._plane(world, ee))
        if self._region_c is not None:  # the region moved: set the region of interest up again from here
            fresh = self._region(act, ee, world)
            if isinstance(fresh, PointCone):
                self._region_c.set_trunk(fresh.trunk)
            else:
                self._region_c.set_planes(self.region_of_interest.planes)

    def step(self, q: np.ndarray, world: WorldState) -> StepResult:
        """One control period: joint velocities for joint angles ``q`` in ``world``."""
        if self.action is None:
            raise ControlError("step() before begin(): start an action first")
        if self.objective is None:
            self._qdot_prev[:] = 0.0
            return StepResult(np.zeros(6), "converged", 0.0, {}, f"{self.action}: gripper action, the arm does not move")
        q = np.asarray(q, dtype=float)
        ee = self.robot.forward(q)
        self._refresh(world, ee)
        err, J = self.objective.evaluate(ee)
        qp = self._qp
        p = self.params
        Jt = J.T
        np.dot(Jt, J, out=qp.H)
        qp.H += self._damping  # H = J^T J + lambda I
        np.dot(Jt, err, out=qp.g)
        qp.g *= p.gain  # g = eta J^T x~
        if p.smoothing:  # + mu ||qdot - qdot_prev||^2
            qp.H += self._smooth
            qp.g -= p.smoothing * self._qdot_prev
        for c, W, lo, hi in self._views:
            c.write(ee, W, lo, hi)
        self._joint_box(q)
        if p.max_acceleration:
            # cannot slow down in time within the bound: widen it step by step, last drop it (this step only)
            lo, hi, t = qp.box_lo, qp.box_hi, self._tmp6
            for k, widen in enumerate(ACCELERATION_WIDENING):
                if k:
                    self._joint_box(q)
                if widen is not None:  # lo = max(lo, min(prev - dv, hi)), then hi = min(hi, max(prev + dv, lo))
                    dv = widen * p.max_acceleration * p.period
                    np.subtract(self._qdot_prev, dv, out=t)
                    np.minimum(t, hi, out=t)
                    np.maximum(lo, t, out=lo)
                    np.add(self._qdot_prev, dv, out=t)
                    np.maximum(t, lo, out=t)
                    np.minimum(hi, t, out=hi)
                res = qp.solve()
                if res.status == "solved":
                    break
        else:
            res = qp.solve()
        self.steps += 1
        norm = math.sqrt(float(err @ err))
        distances = self.distances()
        if res.status != "solved":
            why = self._infeasibility() if res.status == "infeasible" else res.message
            return StepResult(np.zeros(6), res.status, norm, distances, f"{self.action}: QP {res.status} at step {self.steps}: {why}")
        self._qdot_prev[:] = res.x
        status, message = self._stop(err, norm)
        return StepResult(res.x, status, norm, distances, message)  # res.x is the QP's own copy

    def _stop(self, err: np.ndarray, norm: float) -> tuple[str, str]:
        p = self.params
        lateral = self.spec.lateral_tolerance
        if norm <= p.error_norm and (lateral is None or math.hypot(err[0], err[1]) <= lateral):
            return "converged", f"{self.action}: converged, task error {norm:.4f} <= {p.error_norm}"
        d = self._diff
        np.subtract(err, self._prev, out=d)
        change = math.sqrt(float(d @ d)) if self.steps > 1 else math.inf
        self._prev[:] = err
        self._stable = self._stable + 1 if change < self._stability else 0
        if self._stable >= p.stability_count:
            return "stalled", (f"{self.action}: stalled at task error {norm:.4f} (> {p.error_norm}): the error changed less than "
                               f"{self._stability:g} per step for {p.stability_count} steps; {self._blocking()}")
        if self.steps >= p.max_steps:
            return "stalled", f"{self.action}: no convergence within {p.max_steps * p.period:.0f} s (task error {norm:.4f}); {self._blocking()}"
        return "running", ""

    def distances(self) -> dict[str, float]:
        """Signed distances guarded by the active constraints at the last step (positive = safe)."""
        if not self.constraints:
            return {}
        return dict(zip(self._labels, np.concatenate(self._values).tolist()))

    def _blocking(self) -> str:
        """Names of the constraints at their boundary (signed distance within 2 mm)."""
        near = [f"{k} ({v * 1000:.1f} mm)" for k, v in self.distances().items() if v < 2e-3 and not k.startswith("line")]
        return "blocked by " + ", ".join(near) if near else "no constraint at its boundary (local minimum of the objective)"

    def _infeasibility(self) -> str:
        neg = [f"{k} = {v * 1000:.1f} mm" for k, v in self.distances().items() if v < 0 and not k.startswith("line")]
        return ("constraints violated: " + ", ".join(neg)) if neg else "the constraints admit no joint velocity"


def _copy_ee(ee):
    from core.robot import EndEffector

    return EndEffector(ee.position.copy(), ee.rotation.copy(), ee.jacobian.copy())

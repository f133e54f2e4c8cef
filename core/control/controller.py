"""The constrained motion controller (thesis §4.1, Table 4.1, Table 6.3).

Per action, :meth:`MotionController.begin` picks the objective and the constraints of Table 4.1
(:mod:`core.control.actions`), sets up the region of interest once (eqs. 4.13-4.15 and their square
analogue) and builds one persistent QP with a fixed number of rows. Every 5 ms control period,
:meth:`MotionController.step` reads the current joint angles and :class:`WorldState`, refreshes the
targets and constraint geometry, fills the QP rows and solves for the joint velocities:

    qdot = argmin ||J qdot + eta x~||^2 + lambda ||qdot||^2  s.t.  W qdot <= w     (eqs. 4.1, 4.24)

Stop criteria (Table 6.3): ``converged`` once the task error norm is at or below 0.009;
``stalled`` once the change of the task error between two steps, ||x~_k - x~_(k-1)||, has stayed
below the stability threshold for 100 consecutive steps without converging (a local minimum), or
after ``max_steps``. ``infeasible`` / ``solver_error`` report a failed QP with the reason.

Two additions to the thesis's controller (ours, both in :class:`~core.control.params.ControllerParams`):
the commanded joint velocity may change by at most ``max_acceleration * T`` per period (dropped for
a step in which it would make the QP infeasible), so a servoed arm can follow the command while it
rides a constraint boundary — without it the MuJoCo arm overshot the line-cone and point-cone
boundaries by up to 3 mrad / 2 mm; and the relaxed region of interest is centred for the held
*object* (see :meth:`core.control.landing.LandingPlanner.grasp_offset`).

The relaxed steps' geometry is set up beside it, by one of each owned by the controller and called
from :meth:`~MotionController.begin` and when the world moves (a step calls only the held object's
offset, bound once): :class:`core.control.regions_of_interest.RegionsOfInterest` (regions of interest,
planes, objectives, where a carry heads) and :class:`core.control.landing.LandingPlanner` (the held object
among the resting ones: its guard, the free disk it lands in, the yaw it lands with).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from core.control import actions as A
from core.control.actions import TABLE_4_1, ActionSpec, WorldState, pose_target
from core.control.constraints import (
    INF,
    ApproachCone,
    CentreLine,
    HeldObjectGuard,
    JointBox,
    JointPositionLimits,
    JointVelocityLimits,
    ObjectCylinders,
    PlaneKeepOut,
    PointCone,
    RobotAxisCylinder,
)
from core.control.errors import ControlError, RegionFull
from core.control.geometry import ConeTrunk, PyramidTrunk
from core.control.landing import LandingPlanner
from core.control.objectives import PoseObjective
from core.control.params import ConstraintParams, ControllerParams
from core.control.qp import ControlQP
from core.control.regions_of_interest import FREE_SPACE, RegionsOfInterest
from core.control.step_result import STATUSES, SignedDistances, StepResult  # noqa: F401 (STATUSES: re-exported)
from core.robots import Arm, pointing_down
from core.steps import ActionKind, ExecutedAction

__all__ = ["MotionController", "StepResult", "WorldState", "ControlError", "RegionFull"]

ACCELERATION_WIDENING = (1.0, 3.0, 10.0, None)
"""Factors tried on ``max_acceleration`` when the bounded QP is infeasible; None: no bound (ours)."""


class MotionController:
    """Table 4.1 controller for the arm of ``scene``; ``begin`` an action, then ``step`` every period.

    The arm's description sets the defaults the tables leave to the robot: the robot-axis cylinder's
    radius (``ConstraintParams.axis_radius``), the acceleration bound (``ControllerParams.max_acceleration``
    None) and the posture objective's weight (:meth:`_posture`)."""

    def __init__(self, scene, robot: Arm | None = None, constraint_params: ConstraintParams | None = None,
                 params: ControllerParams | None = None):
        if not scene.has_geometry:
            raise ControlError(f"scene {scene.name!r} has no robot/table geometry: the controller needs the [robot] and [table] sections")
        self.scene = scene
        self.robot = robot or Arm.from_scene(scene)
        description = self.robot.description
        self.cp = constraint_params or ConstraintParams(axis_radius=description.axis_radius)
        params = params or ControllerParams()
        if params.max_acceleration is None:
            params = dataclasses.replace(params, max_acceleration=description.acceleration)
        if params.gain is None:
            params = dataclasses.replace(params, gain=description.gain)
        self.params = params
        self.dof = n = self.robot.dof
        self.posture_weight, self.posture_gain = description.posture_weight, description.posture_gain
        self._posture_target = self.robot.centre
        self.object_radius = scene.object_size * np.sqrt(2.0) / 2.0  # R of Table 6.2 (0.0566 for l = 0.08)
        self.action: ExecutedAction | None = None
        self.spec: ActionSpec | None = None
        self.objective = None
        self.constraints: list = []
        self.limits: list = []
        self._box: JointBox | None = None
        self.region_of_interest: PyramidTrunk | ConeTrunk | None = None
        self.free_space: ConeTrunk | None = None
        """The cone trunk over the free disk a relaxed hold into an occupied region lands in (issue 9)."""
        self.steps = 0
        self._world: WorldState | None = None
        self._qp: ControlQP | None = None
        self._qdot_prev = np.zeros(n)  # last commanded joint velocity, kept across actions
        self._cylinder_poses = self._guard_poses = None  # the object poses last read (bytes), _refresh
        self.landing = LandingPlanner(scene, self.cp)
        """The held object among the resting ones: its guard, where it lands (:mod:`core.control.landing`)."""
        self.regions = RegionsOfInterest(scene, self.robot, self.cp, self.params, self.landing)
        """The relaxed steps' regions of interest and planes (:mod:`core.control.regions_of_interest`)."""
        self._held_offset = self.landing.held_offset  # bound once: _refresh calls it every step of a carry

    # ---- set-up --------------------------------------------------------------------------------
    def begin(self, action: ExecutedAction, q: np.ndarray, world: WorldState, then: ExecutedAction | None = None,
              later: ExecutedAction | None = None) -> None:
        """Set up ``action`` from joint angles ``q`` and the world: objective, constraints, region, QP.

        ``then`` is the action that follows (if any): a relaxed hold at level ``all`` heads for the
        region above the place ``then`` goes down into (:data:`core.control.actions.REGION_AHEAD`).
        """
        spec = TABLE_4_1[action.kind].at(self.params.relax)
        self._check(action, world)
        self.action, self.spec, self.then, self.later = action, spec, then, later
        self._crossing = None
        self.steps = 0
        self._stable = 0
        self._last_error = None
        self.region_of_interest = None
        self.free_space = None
        self._world = None
        self._spot = None  # the free disk a relaxed hold into an occupied region lands in (_set_region)
        self.constraints, self.limits = [], []
        self._box = None
        self.objective = None
        self._qp = None
        if spec.objective is None:
            self._qdot_prev[:] = 0.0  # grasp and place hold the arm still
            return
        q = np.asarray(q, dtype=float)
        ee = self.robot.forward(q)
        self._start = _copy_ee(ee)
        regions = self.regions
        regions.begin(action, spec, then, later, self._start)
        if spec.relaxation is not None and spec.relaxation.region == A.REGION_AHEAD and not regions.goes_ahead(ee, world):
            spec = self.spec = TABLE_4_1[action.kind]  # no straight way ahead: the exact step
            regions.begin(action, spec, then, later, self._start)
        cp, scene = self.cp, self.scene
        self._cyl_names = A.cylinder_objects(spec, action.object, world)
        builders = {
            A.VELOCITY: self._limits,
            A.ENVIRONMENT: lambda: [PlaneKeepOut.of("W(pi_1..3)", scene.environment_planes, cp.env_eta, cp.env_safe)],
            A.OBJECTS: lambda: [ObjectCylinders(self._cyl_names, self._bases(world), [world.radius(n) for n in self._cyl_names],
                                                [A.cut_height(world, n, cp) for n in self._cyl_names],
                                                cp.object_eta_line, cp.object_eta_plane)]
            if self._cyl_names else [],
            A.HELD_GUARD: lambda: self.landing.held_guard(ee, world),
            A.ROBOT_AXIS: lambda: [RobotAxisCylinder(self.robot.base, cp.axis_radius, cp.axis_eta)],
            A.CENTRE_LINE: lambda: [CentreLine(world.object_base(action.object), gain=cp.line_gain, object_name=action.object)],
            A.APPROACH_CONE: lambda: [ApproachCone(A.cone_angle(world, action.object, cp), cp.cone_eta, safe=cp.cone_safe)],
            A.REGION: lambda: self._set_region(ee, world),
        }
        for family in spec.constraints:
            self.constraints += builders[family]()
        self._turn_yaw = self.landing.turn(then, ee, world) if spec.objective == "pose" and spec.turn_for_landing else None
        if spec.objective == "pose":
            self.objective = PoseObjective(*self._pose_target(world, ee), dof=self.dof)
        else:  # a relaxed step: distance to its plane, or a crossing of it
            self.objective, self._crossing = regions.objective(ee, world, self._spot)
        n_rows = sum(c.n_rows for c in self.constraints)
        self._qp = ControlQP(n_rows, self.dof, solver=self.params.solver)
        self._slices = []
        i = 0
        for c in self.constraints:
            self._slices.append((c, slice(i, i + c.n_rows)))
            i += c.n_rows
        qp = self._qp
        # the rows over the end-effector twist, turned into joint space in one product per step (W = G J)
        self._twist = np.zeros((n_rows, 6))
        self._views = [(c, self._twist[s], qp.lower[s], qp.upper[s]) for c, s in self._slices]
        for c, _, lower, _ in self._views:
            if not getattr(c, "bounded_below", True):
                lower.fill(-INF)  # an inequality's lower bound, once per action (Constraint.rows leaves it to us)
        self._stability = self.params.stability(self.objective.kind)
        self._labels = [label for c in self.constraints for label in c.labels]
        # the constraints update their values in place: make them views of one array, read in one call per step
        self._distance_values = np.concatenate([c.values for c in self.constraints]) if self.constraints else np.zeros(0)
        i = 0
        for c in self.constraints:
            k = len(c.values)
            c.values = self._distance_values[i : i + k]
            i += k
        self._cylinders = next((c for c in self.constraints if isinstance(c, ObjectCylinders)), None)
        self._line = next((c for c in self.constraints if isinstance(c, CentreLine)), None)
        self._region_c = next((c for c in self.constraints if c.name in ("W(pi_4..7)", "W(l_cone^point)")), None)
        self._free_c = next((c for c in self.constraints if c.name == FREE_SPACE), None)
        self._guard = next((c for c in self.constraints if isinstance(c, HeldObjectGuard)), None)
        self._cylinder_bases = self._guard_bases = None  # the bases last handed to them (set again when they move)
        self._guard_on_cylinders = (self._guard is not None and self._cylinders is not None
                                    and tuple(self._guard.objects) == tuple(self._cyl_names) and self._cylinders is not self._guard)
        self._key = self._world_key(world)
        self._prev = [0.0] * self.objective.size  # task error at the last step (plain floats: a few, every step)
        self._track_motion = spec.objective == "plane"  # a relaxed step stalls only when the end-effector stays too
        self._prev_position = [0.0, 0.0, 0.0]
        self._regularise = (self.params.damping + self.params.smoothing + self.posture_weight) * np.eye(self.dof)
        # per-step constants as arrays: numpy takes a Python float argument at a cost (~0.3 us a call)
        p = self.params
        self._gain = np.full(self.dof, float(p.gain))
        self._widened_dv = [None if w is None else w * p.max_acceleration * p.period for w in ACCELERATION_WIDENING]
        # what this action's QP may take for granted, and what a step reads (bound once)
        qp.box_ready = self._box is not None and self._box.finite  # JointBox writes the box as the QP takes it
        qp.rows_bounded_below = any(getattr(c, "bounded_below", True) for c in self.constraints)
        rows = [(c.rows, G, lo, hi) for c, G, lo, hi in self._views]
        self._step_reads = (self.params, self.objective, self._regularise, self._gain, rows, self._twist)

    def _pose_target(self, world: WorldState, ee) -> tuple[np.ndarray, np.ndarray]:
        """Table 4.1's pose target (:func:`core.control.actions.pose_target`), turned to the landing yaw when
        the row says so (:attr:`ActionSpec.turn_for_landing`)."""
        act = self.action
        position, rotation = pose_target(act.kind, act.object, act.location, world, self.scene, ee, self._start)
        return position, (rotation if self._turn_yaw is None else pointing_down(self._turn_yaw))

    def _joint_box(self, q: np.ndarray) -> None:
        """The QP's box from the joint position and velocity limits W(qdot) at ``q``."""
        qp = self._qp
        if self._box is not None:
            self._box.write(q, qp.box_lo, qp.box_hi)
            return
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
        self._box = JointBox(*self.limits)  # the two as one box, in a few numpy calls
        return []

    def _set_region(self, ee, world: WorldState) -> list:
        """Set the relaxed step's region of interest up from ``ee`` (:meth:`RegionsOfInterest.region`), and
        the free space it lands in if any: its constraints. Raises :class:`RegionFull`, nothing changed."""
        region = self.regions.region(ee, world, self.region_of_interest)
        self.region_of_interest = region.trunk
        if region.free_space is not None:
            self.free_space, self._spot = region.free_space, region.spot
        return region.constraints

    def _bases(self, world: WorldState, names=None) -> list[tuple[float, float, float]]:
        """Base centres of ``names`` (default: the objects with a cylinder): centre minus half its height along
        each one's z axis (plain floats: a handful of objects, every step)."""
        out = []
        height = world.height
        for name in self._cyl_names if names is None else names:
            h = height(name) / 2.0
            r0, r1, r2, _ = world.objects[name].tolist()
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
        act = self.action
        kind, relaxation = act.kind, self.spec.relaxation
        if relaxation is not None and relaxation.region == A.REGION_LIFT:
            return ()  # a lift up from where the step began
        if kind is ActionKind.RELAXED_HOLD:
            return tuple(world.region(act.location).tolist())
        if kind in (ActionKind.PRE_MOVE, ActionKind.MOVE, ActionKind.POST_PLACE_MOVE):
            return tuple(world.objects[act.object].ravel().tolist())
        if kind is ActionKind.HOLD:
            key = tuple(np.asarray(world.regions.get("inter", self.scene.robot.inter)).tolist())
            then = self.then
            if self.spec.relaxation is not None and then is not None and then.location in world.regions:
                key += tuple(world.region(then.location).tolist())
            return key
        return ()

    def _refresh(self, world: WorldState, ee) -> None:
        """Follow moving objects and regions: targets and constraint geometry from the current world.

        The object poses are compared as bytes first (a 4x4 pose's ``tobytes`` costs a sixth of its
        ``tolist``): in a still world the bases are not computed again."""
        objects = world.objects
        if self._cylinders is not None:
            poses = [objects[n].tobytes() for n in self._cyl_names]
            if poses != self._cylinder_poses or self._cylinder_bases is None:  # None: the action's first step
                self._cylinder_poses = poses
                bases = self._bases(world)
                if bases != self._cylinder_bases:  # the objects moved (every step in MuJoCo, not at all in a still world)
                    self._cylinders.set_bases(bases)
                    self._cylinder_bases = bases
        if self._guard is not None:
            if self._guard_on_cylinders:
                bases = self._cylinder_bases
            else:
                poses = [objects[n].tobytes() for n in self._guard.objects]
                bases = self._guard_bases
                if poses != self._guard_poses or bases is None:
                    self._guard_poses = poses
                    bases = self._bases(world, self._guard.objects)
            if bases != self._guard_bases:
                self._guard.set_bases(bases)
                self._guard_bases = bases
            self._guard.set_offset(self._held_offset(ee, world))
        key = self._world_key(world)
        if key == self._key:
            return
        self._key = key
        act = self.action
        if self._line is not None:
            self._line.set_line(world.object_base(act.object))
        if self.objective.kind == "pose":
            self.objective.set_target(*self._pose_target(world, ee))
            return
        self.objective.set_plane(self.regions.plane(world, ee))
        if self._region_c is not None:  # the region moved: set the region of interest up again from here
            try:
                fresh = self._set_region(ee, world)
            except RegionFull:  # moved onto resting objects: keep landing where it was going
                return
            if isinstance(fresh[0], PointCone):
                self._region_c.set_trunk(fresh[0].trunk)
            else:
                self._region_c.set_planes(self.region_of_interest.planes)
            if self._free_c is not None and len(fresh) > 1:  # without a free disk now, the cone stays where it was
                self._free_c.set_trunk(fresh[1].trunk)

    def step(self, q: np.ndarray, world: WorldState) -> StepResult:
        """One control period: joint velocities for joint angles ``q`` in ``world``."""
        if self.action is None:
            raise ControlError("step() before begin(): start an action first")
        if self.objective is None:
            self._qdot_prev[:] = 0.0
            return StepResult(np.zeros(self.dof), "converged", 0.0, {}, f"{self.action}: gripper action, the arm does not move")
        qp = self._qp
        p, objective, regularise, gain, views, twist = self._step_reads
        q = np.asarray(q, dtype=float)
        ee = self.robot.forward(q)
        self._world = world
        self._refresh(world, ee)
        err, J = objective.evaluate(ee)
        H, g, Jt = qp.H, qp.g, J.T
        # ndarray.dot, not np.dot: the function's dispatch costs half as much again as a 6x6 product
        Jt.dot(J, out=H)
        np.add(H, regularise, out=H)  # H = J^T J + lambda I (+ mu I)
        Jt.dot(err, out=g)
        np.multiply(g, gain, out=g)  # g = eta J^T x~
        if p.smoothing:  # + mu ||qdot - qdot_prev||^2
            g -= p.smoothing * self._qdot_prev
        if self.posture_weight:  # a redundant arm: joint centring in the task's null space
            g += self._posture(q, J)
        for rows, G, lo, hi in views:
            rows(ee, G, lo, hi)
        twist.dot(ee.jacobian, out=qp.W)
        if p.max_acceleration and self._box is not None:  # JointBox (W(qdot), in every row of Table 4.1) takes the bound
            # cannot slow down in time within the bound: widen it step by step, last drop it (this step only)
            solve = qp.solve
            for dv in self._widened_dv:  # max_acceleration * T times each ACCELERATION_WIDENING factor
                self._box.write(q, qp.box_lo, qp.box_hi, self._qdot_prev, dv)  # W(q), W(qdot) and the bound
                res = solve()
                if res.status == "solved":
                    break
                solve = qp.resolve  # the same rows, a wider box
        else:
            self._joint_box(q)
            res = qp.solve()
        self.steps += 1
        e = err.tolist()
        norm = math.hypot(*e)
        distances = SignedDistances(self._labels, self._distance_values.tolist())
        if res.status != "solved":
            why = self._infeasibility() if res.status == "infeasible" else res.message
            return StepResult(np.zeros(self.dof), res.status, norm, distances, f"{self.action}: QP {res.status} at step {self.steps}: {why}")
        self._qdot_prev[:] = res.x
        status, message = self._stop(e, norm, ee)
        return StepResult(res.x, status, norm, distances, message)  # res.x is the QP's own copy

    def _stop(self, err: list[float], norm: float, ee) -> tuple[str, str]:
        """Table 6.3's stop criteria: converged at the error norm, stalled when the task error changes
        less than the stability threshold for ``stability_count`` steps. A distance-to-plane step also
        counts the end-effector's own motion as change (ours): riding a region's boundary it may slide
        round an obstacle for a while with its height nearly still, which is progress, not a local
        minimum; stalled means neither the error nor the end-effector moves."""
        p = self.params
        if self._crossing is not None and self._crossing.distance(ee.position) <= 0.0:
            return "converged", f"{self.action}: crossed the plane {abs(self._crossing.offset):.3f} m high"
        lateral = self.spec.lateral_tolerance
        if norm <= p.error_norm and (lateral is None or math.hypot(err[0], err[1]) <= lateral):
            return "converged", f"{self.action}: converged, task error {norm:.4f} <= {p.error_norm}"
        change = math.dist(err, self._prev) if self.steps > 1 else math.inf
        if self._track_motion:
            position = ee.xyz
            if self.steps > 1:
                moved = math.dist(position, self._prev_position)
                if moved > change:
                    change = moved
            self._prev_position = position
        self._prev = err
        self._stable = self._stable + 1 if change < self._stability else 0
        if self._stable >= p.stability_count:
            return "stalled", (f"{self.action}: stalled at task error {norm:.4f} (> {p.error_norm}): the error changed less than "
                               f"{self._stability:g} per step for {p.stability_count} steps; {self._blocking()}{self._placing()}")
        if self.steps >= p.max_steps:
            return "stalled", (f"{self.action}: no convergence within {p.max_steps * p.period:.0f} s (task error {norm:.4f}); "
                               f"{self._blocking()}{self._placing()}")
        return "running", ""

    def _posture(self, q: np.ndarray, J: np.ndarray) -> np.ndarray:
        """The posture objective's part of g (ours, in the spirit of pink's ``PostureTask``): w ||qdot +
        k N (q - q_c)||^2 with q_c the middle of the joint ranges (:attr:`Arm.centre`), w the description's
        ``posture_weight`` (low), k its ``posture_gain`` (1/s) and N = I - J^+ J the task Jacobian's null
        space, so the centring never pulls against the task (which converges as without it) and only
        chooses among the joint motions it leaves free (there at about k (q - q_c), since lambda << w): the
        elbow of the 7-DoF Panda neither drifts to its limits nor folds. H takes w I."""
        e = q - self._posture_target
        Je = J @ e
        return self.posture_weight * self.posture_gain * (e - J.T @ np.linalg.solve(J @ J.T + 1e-9 * np.eye(len(J)), Je))

    def distances(self) -> dict[str, float]:
        """Signed distances guarded by the active constraints at the last step (positive = safe)."""
        if not self.constraints:
            return {}
        return dict(zip(self._labels, self._distance_values.tolist()))

    def _placing(self) -> str:
        """For a relaxed hold into a region that holds objects: which ones (the free space may not take it)."""
        if self.action.kind is not ActionKind.RELAXED_HOLD or self._world is None:
            return ""
        return self.landing.placing(self.action.location, self._world)

    def _blocking(self) -> str:
        """Names of the constraints at their boundary (signed distance within 2 mm)."""
        near = [f"{k} ({v * 1000:.1f} mm)" for k, v in self.distances().items() if v < 2e-3 and not k.startswith("line")]
        return "blocked by " + ", ".join(near) if near else "no constraint at its boundary (local minimum of the objective)"

    def _infeasibility(self) -> str:
        neg = [f"{k} = {v * 1000:.1f} mm" for k, v in self.distances().items() if v < 0 and not k.startswith("line")]
        return ("constraints violated: " + ", ".join(neg)) if neg else "the constraints admit no joint velocity"


def _copy_ee(ee):
    from core.robots import EndEffector

    return EndEffector(ee.position.copy(), ee.rotation.copy(), ee.jacobian.copy())

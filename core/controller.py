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
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from core import actions as A
from core.actions import TABLE_4_1, ActionSpec, WorldState, pose_target, relaxed_plane
from core.constraints import (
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
    pyramid_planes,
)
from core.geometry import ConeTrunk, PyramidTrunk
from core.objectives import PlaneDistanceObjective, PoseObjective
from core.packing import FreeSpot, free_spot, guard_radius, reaching, target_distance
from core.params import ConstraintParams, ControllerParams
from core.qp import ControlQP
from core.robot import Jaco, pointing_down
from core.steps import ActionKind, ExecutedAction

__all__ = ["MotionController", "StepResult", "WorldState", "ControlError", "RegionFull"]

STATUSES = ("running", "converged", "stalled", "infeasible", "solver_error")

ACCELERATION_WIDENING = (1.0, 3.0, 10.0, None)
"""Factors tried on ``max_acceleration`` when the bounded QP is infeasible; None: no bound (ours)."""


class ControlError(ValueError):
    """An action the controller cannot set up (unknown object or location, scene without geometry)."""


class RegionFull(ControlError):
    """A relaxed hold into a region whose free space cannot take the held object (issue 9)."""


class SignedDistances(Mapping[str, float]):
    """The signed distances of a step's constraints by label (positive = safe), read-only.

    The dict is built on first use: the control loop itself never reads a step's distances (a trace
    and the viewer do), and building it costs more than the copy of the values kept for it.
    """

    __slots__ = ("_labels", "_values", "_dict")

    def __init__(self, labels: Sequence[str], values: Sequence[float]):
        self._labels, self._values, self._dict = labels, values, None

    def _items(self) -> dict[str, float]:
        d = self._dict
        if d is None:
            d = self._dict = dict(zip(self._labels, self._values))
        return d

    def __getitem__(self, label: str) -> float:
        return self._items()[label]

    def __iter__(self) -> Iterator[str]:
        return iter(self._items())

    def __len__(self) -> int:
        return len(self._items())

    def __repr__(self) -> str:
        return repr(self._items())


@dataclass(slots=True)
class StepResult:
    """Outcome of one control step."""

    qdot: np.ndarray
    status: str
    task_error: float
    distances: Mapping[str, float] = field(default_factory=dict)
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
        self._box: JointBox | None = None
        self.region_of_interest: PyramidTrunk | ConeTrunk | None = None
        self.free_space: ConeTrunk | None = None
        """The cone trunk over the free disk a relaxed hold into an occupied region lands in (issue 9)."""
        self.steps = 0
        self._world: WorldState | None = None
        self._qp: ControlQP | None = None
        self._qdot_prev = np.zeros(6)  # last commanded joint velocity, kept across actions
        self._cylinder_poses = self._guard_poses = None  # the object poses last read (bytes), _refresh

    # ---- set-up --------------------------------------------------------------------------------
    def begin(self, action: ExecutedAction, q: np.ndarray, world: WorldState, then: ExecutedAction | None = None,
              later: ExecutedAction | None = None) -> None:
        """Set up ``action`` from joint angles ``q`` and the world: objective, constraints, region, QP.

        ``then`` is the action that follows (if any): a relaxed hold at level ``all`` heads for the
        region above the place ``then`` goes down into (:data:`core.actions.REGION_AHEAD`).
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
        self._spot = None  # the free disk a relaxed hold into an occupied region lands in (_region)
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
        if spec.relaxation is not None and spec.relaxation.region == A.REGION_AHEAD and not self._goes_ahead(ee, world):
            spec = self.spec = TABLE_4_1[action.kind]  # no straight way ahead: the exact step
        cp, scene = self.cp, self.scene
        self._cyl_names = A.cylinder_objects(spec, action.object, world)
        builders = {
            A.VELOCITY: self._limits,
            A.ENVIRONMENT: lambda: [PlaneKeepOut.of("W(pi_1..3)", scene.environment_planes, cp.env_eta, cp.env_safe)],
            A.OBJECTS: lambda: [ObjectCylinders(self._cyl_names, self._bases(world), self.object_radius,
                                                cp.object_cut_height, cp.object_eta_line, cp.object_eta_plane)]
            if self._cyl_names else [],
            A.HELD_GUARD: lambda: self._held_guard(ee, world),
            A.ROBOT_AXIS: lambda: [RobotAxisCylinder(self.robot.base, cp.axis_radius, cp.axis_eta)],
            A.CENTRE_LINE: lambda: [CentreLine(world.object_base(action.object), gain=cp.line_gain, object_name=action.object)],
            A.APPROACH_CONE: lambda: [ApproachCone(cp.cone_angle, cp.cone_eta, safe=cp.cone_safe)],
            A.REGION: lambda: self._region(action, ee, world),
        }
        for family in spec.constraints:
            self.constraints += builders[family]()
        self._turn_yaw = self._landing_turn(ee, world) if spec.objective == "pose" and spec.turn_for_landing else None
        if spec.objective == "pose":
            self.objective = PoseObjective(*self._pose_target(world, ee))
        elif spec.objective == "crossing":
            self._crossing = self._plane(world, ee)
            self.objective = self._crossing_objective(ee, world)
        elif spec.relaxation.keep_orientation or self.free_space is not None:
            # into a free disk of a shared region (issue 9): hold the gripper down as it goes, so the free
            # rotation does not tilt it against the line-cone, at the yaw whose open fingers miss the objects
            # already there (ours). The exact hold to inter turned to it first (turn_for_landing), so a
            # relaxed hold from there only keeps its yaw: a turn on the way down a flat cone stalled it. At
            # level all the hold ahead keeps the yaw it starts with and the relaxed hold turns in its narrow
            # free-space cone: turning while heading ahead, the height objective left the base free to swing
            # the end-effector sideways along the flat trunk towards a neighbour.
            yaw = self._landing_yaw(self._spot, ee, world) if self.free_space is not None else A.ee_yaw(ee.rotation)
            rotation = ee.rotation.copy() if spec.relaxation.keep_tilt else pointing_down(yaw)
            self.objective = PlaneDistanceObjective(self._plane(world, ee), rotation=rotation)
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
        # the rows over the end-effector twist, turned into joint space in one product per step (W = G J)
        self._twist = np.zeros((n_rows, 6))
        self._views = [(c, self._twist[s], qp.lower[s], qp.upper[s]) for c, s in self._slices]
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
        self._regularise = (self.params.damping + self.params.smoothing) * np.eye(6)
        # per-step constants as arrays: numpy takes a Python float argument at a cost (~0.3 us a call)
        p = self.params
        self._gain = np.full(6, float(p.gain))
        self._widened_dv = [None if w is None else w * p.max_acceleration * p.period for w in ACCELERATION_WIDENING]
        # what this action's QP may take for granted, and what a step reads (bound once)
        qp.box_ready = self._box is not None and self._box.finite  # JointBox writes the box as the QP takes it
        qp.rows_bounded_below = any(getattr(c, "bounded_below", True) for c in self.constraints)
        rows = [(c.rows, G, lo, hi) for c, G, lo, hi in self._views]
        self._step_reads = (self.params, self.objective, self._regularise, self._gain, rows, self._twist)

    def _pose_target(self, world: WorldState, ee) -> tuple[np.ndarray, np.ndarray]:
        """Table 4.1's pose target (:func:`core.actions.pose_target`), turned to the landing yaw when
        the row says so (:attr:`ActionSpec.turn_for_landing`)."""
        act = self.action
        position, rotation = pose_target(act.kind, act.object, act.location, world, self.scene, ee, self._start)
        return position, (rotation if self._turn_yaw is None else pointing_down(self._turn_yaw))

    def _landing_turn(self, ee, world: WorldState) -> float | None:
        """The yaw the next relaxed hold lands with when it goes into a region that holds objects (None
        otherwise, or when that region is full: the relaxed hold will say so)."""
        landing = self._next_landing(ee, world)
        return None if landing is None or landing[1] is None else self._landing_yaw(landing[1], ee, world)

    def _crossing_objective(self, ee, world: WorldState) -> PoseObjective:
        """A crossing step's objective (ours): a pose heading for :meth:`_heading`, at least
        ``clear_margin`` beyond the plane the step ends on (so it crosses that plane at speed, not in
        the limit), with the start's rotation (tilt included with ``keep_tilt``, else pointing down at
        the start's yaw); height and rotation weigh ``lift_weight`` times the horizontal distance."""
        relaxation, w = self.spec.relaxation, self.cp.lift_weight
        rotation = ee.rotation.copy() if relaxation.keep_tilt else pointing_down(A.ee_yaw(ee.rotation))
        heading = self._heading(ee, world)
        heading[2] = max(heading[2], abs(self._crossing.offset) + self.cp.clear_margin)
        return PoseObjective(heading, rotation, weights=(1.0, 1.0, w, w, w, w))

    def _heading(self, ee, world: WorldState) -> np.ndarray:
        """Where a crossing step heads (ours): the position the step after it goes to, so the base joint
        starts turning while the arm still rises. Before a pre-move its pose target above the next
        object; before a hold the disk that hold heads for (:meth:`_ahead`) at the plane it carries at
        (:func:`core.actions.carry_height` into an empty region, else the height of ``inter``), or
        ``inter`` itself; otherwise the exact step's pose."""
        then, scene = self.then, self.scene
        if then is not None and then.kind is ActionKind.PRE_MOVE and then.object in world.objects:
            return pose_target(then.kind, then.object, then.location, world, scene, ee)[0].copy()
        if then is not None and then.kind is ActionKind.HOLD:
            inter = np.asarray(world.regions.get("inter", scene.robot.inter), dtype=float)
            ahead = self._ahead(ee, world, self.later) if TABLE_4_1[then.kind].at(self.params.relax).relaxation else None
            if ahead is None:
                return inter.copy()
            height = A.carry_height(world, scene, self.cp) if self._lands_whole(ee, world, self.later) else inter[2]
            return np.array([ahead[0][0], ahead[0][1], height])
        act = self.action
        return pose_target(act.kind, act.object, act.location, world, scene, ee, self._start)[0].copy()

    def _next_landing(self, ee, world: WorldState, then: ExecutedAction | None = None) -> tuple[str, FreeSpot | None] | None:
        """Where the next action, a relaxed hold, goes down into: its location and free disk
        (:meth:`_landing`); None if the next action is not one, or when that region is full (the
        relaxed hold will say so, from where it starts). ``then``: that action, by default the one after this."""
        then = then or self.then
        if then is None or then.kind is not ActionKind.RELAXED_HOLD or then.location not in world.regions:
            return None
        try:
            return then.location, self._landing(then.location, ee, world)
        except RegionFull:
            return None

    def _landing_yaw(self, spot: FreeSpot, ee, world: WorldState) -> float:
        """The yaw to put the held object down with in ``spot`` (:func:`core.actions.landing_yaw`)."""
        return A.landing_yaw(A.ee_yaw(ee.rotation), spot.center, A.neighbour_centres(world, spot.center), world.object_size)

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

    def _plane(self, world: WorldState, ee):
        low = self.spec.relaxation.plane == A.PLANE_CARRY and self._lands_whole(ee, world)
        return relaxed_plane(self.spec.relaxation, self.action, world, self.scene, ee, self._start, self.cp, low)

    def _lands_whole(self, ee, world: WorldState, then: ExecutedAction | None = None) -> bool:
        """Whether the next relaxed hold (``then``, by default the action after this) puts its object
        down in the whole target, no free disk of a region that holds objects (:meth:`_landing`)."""
        landing = self._next_landing(ee, world, then)
        return landing is not None and landing[1] is None

    def _region(self, action, ee, world) -> list:
        """The region of interest of a relaxed step (§5.4), set up from ``ee`` (eqs. 4.13-4.15), and its
        constraints: the region's own trunk, and for a relaxed hold into a region that holds objects
        also the cone trunk over the free disk it lands in (:meth:`_landing`)."""
        plane = self._plane(world, ee)
        cp = self.cp
        rule = self.spec.relaxation.region
        if rule == A.REGION_LIFT:  # up from here, widening as it rises: lift_radius here, the slope to the plane
            rise = plane.distance(ee.position)
            self.region_of_interest = ConeTrunk(plane, plane.project(ee.position), cp.lift_radius, -cp.lift_slope, rise)
            return [PointCone(self.region_of_interest, cp.relaxed_region_eta, safe=cp.point_cone_safe)]
        if rule == A.REGION_AHEAD:  # towards the disk above the place the next relaxed hold goes down into
            ahead = self._ahead(ee, world)
            if ahead is None:  # the region moved so that the way passes the robot axis: keep the old disk
                old = self.region_of_interest
                ahead = (old.center, old.radius) if old is not None else (ee.position, cp.column_radius)
            self.region_of_interest = ConeTrunk.around(plane, ahead[0], ahead[1], ee.position, margin=cp.ahead_margin,
                                                       anchor=self.params.error_norm)
            return [PointCone(self.region_of_interest, cp.relaxed_region_eta, safe=cp.point_cone_safe)]
        loc, offset = action.location, self._grasp_offset(ee, world)
        centre = world.region(loc) + offset
        spot = self._landing(loc, ee, world)
        # into the whole target (no free disk of a region holding objects: that disk is its own margin)
        inset = cp.landing_inset if self.spec.relaxation.inset and spot is None else 0.0
        if self.scene.region_shape == "square":
            self.region_of_interest = PyramidTrunk.around(plane, centre, self.scene.target_side_of(loc) - 2.0 * inset, ee.position,
                                                           margin=cp.region_margin, anchor=self.params.error_norm)
            # the relaxed gain only on a straight way in: from the far side of the robot axis (after the exact hold to
            # inter) the fast planes pressed the end-effector against W(l_z); Table 6.2's gain 1 slides it round
            fast = self.spec.relaxation.relaxed_gain and self._clear_of_axis(ee.position, centre)
            eta = cp.relaxed_region_eta if fast else cp.square_eta
            out = [pyramid_planes(self.region_of_interest, eta, cp.square_safe)]
        else:
            self.region_of_interest = ConeTrunk.around(plane, centre, self.scene.target_radius_of(loc) - inset, ee.position,
                                                       margin=cp.region_margin, anchor=self.params.error_norm)
            out = [PointCone(self.region_of_interest, cp.point_cone_eta, safe=cp.point_cone_safe)]
        if spot is not None:
            self._spot = spot
            # anchored on the target plane itself (anchor 0): a narrow disk far from the start gives a flat
            # cone whose apex, with the region's anchor, would lie above the plane the hold must reach
            self.free_space = ConeTrunk.around(plane, spot.center + offset, spot.radius, ee.position, margin=cp.region_margin)
            cone = PointCone(self.free_space, cp.point_cone_eta, name=FREE_SPACE, safe=cp.point_cone_safe)
            cone.labels = ("free_space",)
            out.append(cone)
        return out

    def _ahead(self, ee, world: WorldState, then: ExecutedAction | None = None) -> tuple[np.ndarray, float] | None:
        """Centre and radius of the disk a relaxed hold heads for: above the place the next relaxed hold
        goes down into (the region's target disk, or the free disk of :meth:`_landing` when the region
        holds objects). An empty region's disk is widened by ``ahead_lean`` times the height the
        relaxed hold goes down, so the hold ends that much short of the destination and the relaxed
        hold covers the rest on its way down (its trunk, eqs. 4.13-4.15, leans at about ``ahead_lean``)
        while the base joint still turns, instead of turning first and then going straight down. None
        when there is no such place, when the region is full, or when the straight way there passes
        the robot's axis cylinder W(l_z) closer than ``ahead_clearance``: sliding round the cylinder
        towards a disk is a local minimum, and the exact hold to the intermediate location (§3.3.2)
        is the way round."""
        landing = self._next_landing(ee, world, then)
        if landing is None:
            return None
        loc, spot = landing
        if spot is None:  # the target disk, widened by the lean: the relaxed hold then goes down and on together
            goal, radius = world.region(loc), min(self.scene.target_radius_of(loc), self.scene.target_side_of(loc) / 2.0)
            drop = max(A.carry_height(world, self.scene, self.cp) - float(A.target_plane(loc, world, self.scene).offset), 0.0)
            radius += dict(self.cp.ahead_lean)[self.scene.region_shape] * drop
        else:  # half the free disk: the relaxed hold then starts well inside its own cone and goes straight down
            goal, radius = spot.center, spot.radius / 2.0
        goal = goal + self._grasp_offset(ee, world)
        return (goal, radius) if self._clear_of_axis(ee.position, goal) else None

    def _goes_ahead(self, ee, world: WorldState) -> bool:
        """Whether a hold can head for the disk ahead (:meth:`_ahead`): there is one, and the start lies
        more than the trunk's anchor (``error_norm``) from the plane the hold goes to. A hold that starts
        on that plane already (set up again after a replan) would get a cylinder round the disk that
        leaves it outside (a campaign run: the QP infeasible at its first step, point-cone -166 mm)."""
        return self._ahead(ee, world) is not None and self._plane(world, ee).distance(ee.position) > self.params.error_norm

    def _clear_of_axis(self, start, goal) -> bool:
        """Whether the straight way from ``start`` to ``goal`` (seen from above) keeps ``ahead_clearance``
        outside the robot-axis cylinder W(l_z): sliding round the cylinder towards a target is a local
        minimum for a step that heads straight for it."""
        a, b, base = np.asarray(start)[:2], np.asarray(goal)[:2], self.robot.base[:2]
        ab = b - a
        t = float(np.clip((base - a) @ ab / max(float(ab @ ab), 1e-12), 0.0, 1.0))
        return float(np.linalg.norm(a + t * ab - base)) >= self.cp.axis_radius + self.cp.ahead_clearance

    # ---- the held object and the objects already resting (issue 9) ---------------------------------
    @property
    def guard_separation(self) -> float:
        """Least distance between a held and a resting object's centres (core.packing.guard_radius)."""
        l = self.scene.object_size
        return guard_radius(l, l, self.cp.guard_margin)

    def _held_guard(self, ee, world: WorldState) -> list:
        """W(c_j^held): every resting object's cylinder on the held object's centre (none with nothing held)."""
        held = world.held
        names = world.resting() if held in world.objects else []
        if not names:
            return []
        cp, l = self.cp, world.object_size
        guard = HeldObjectGuard(names, np.array([world.object_base(n) for n in names]), self.guard_separation,
                                l + l / 2.0 + cp.guard_margin, cp.guard_slope, cp.guard_eta, cp.guard_eta,
                                offset=self._held_offset(ee, world))
        guard.fit_start(ee)
        return [guard]

    def _held_offset(self, ee, world: WorldState) -> tuple[float, float, float]:
        """The held object's centre in the end-effector frame, as measured now (it turns with the hand);
        the nominal grasp (``grasp_height - l/2`` below the end-effector) when the object is not tracked
        within one side of that."""
        l = world.object_size
        drop = self.scene.robot.grasp_height - l / 2.0  # nominal centre: p - (0, 0, drop)
        T = world.objects.get(world.held)
        # plain floats: this runs every step of a held transfer
        if T is None:
            dx, dy, dz = 0.0, 0.0, -drop
        else:
            tx, ty, tz = T.item(3), T.item(7), T.item(11)  # the translation column of the 4x4 pose
            px, py, pz = ee.xyz
            dx, dy, dz = tx - px, ty - py, tz - pz
        if math.hypot(dx, dy, dz + drop) > l:
            dx, dy, dz = 0.0, 0.0, -drop
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = ee.frame
        return r00 * dx + r10 * dy + r20 * dz, r01 * dx + r11 * dy + r21 * dz, r02 * dx + r12 * dy + r22 * dz

    def _landing(self, location: str, ee, world: WorldState) -> FreeSpot | None:
        """The free disk of ``location``'s relaxed target the held object lands in (core.packing): in a
        region of capacity > 1, or one a resting object's guard reaches into, the disk farthest along
        the way in (from ``inter`` through the region's centre), so the region fills from its far
        side; None otherwise (the thesis's relaxed hold into the whole target).
        Raises :class:`RegionFull` when the free space left cannot take the held object."""
        names = world.resting()
        scene, cp = self.scene, self.cp
        shape = scene.region_shape
        size = scene.target_side_of(location) if shape == "square" else scene.target_radius_of(location)
        centre = world.region(location)
        centres = np.array([world.objects[n][:3, 3] for n in names]).reshape(-1, 3)
        sep = self.guard_separation
        near = reaching(shape, centre, size, centres, sep + cp.landing_radius)
        if not near.any() and scene.capacity_of(location) <= 1:
            return None
        way_in = centre[:2] - np.asarray(world.regions.get("inter", scene.robot.inter), dtype=float)[:2]
        for landing in LANDING_FALLBACK * cp.landing_radius:  # a smaller free disk before giving up
            spot = free_spot(shape, centre, size, centres[near], sep, way_in, float(landing))
            if spot is not None:
                break
        if spot is None:
            inside, beside = self._occupants(location, world)
            raise RegionFull(
                f"the free space left in {location} cannot take the {world.held or 'object'}: {location} holds "
                f"{_names(inside) or 'nothing'} ({len(inside)} of capacity {scene.capacity_of(location)})"
                + (f" and {_names(beside)} stand{'s' if len(beside) == 1 else ''} beside it" if beside else "")
                + f"; a centre needs {sep:.3f} m from each and a free disk of at least {LANDING_FALLBACK[-1] * cp.landing_radius:.3f} m inside the target")
        return FreeSpot(np.array([spot.center[0], spot.center[1], centre[2]]), spot.radius)

    def _occupants(self, location: str, world: WorldState) -> tuple[list[str], list[str]]:
        """Resting objects whose centre lies in ``location``'s region, and those whose guard reaches into it."""
        scene = self.scene
        shape = scene.region_shape
        centre = world.region(location)
        names = world.resting()
        if not names:
            return [], []
        centres = np.array([world.objects[n][:3, 3] for n in names])
        inside = target_distance(shape, centre, scene.region_size_of(location), centres) <= 0.0
        size = scene.target_side_of(location) if shape == "square" else scene.target_radius_of(location)
        near = reaching(shape, centre, size, centres, self.guard_separation)
        return [n for n, i in zip(names, inside) if i], [n for n, i, r in zip(names, inside, near) if r and not i]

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

    def _bases(self, world: WorldState, names=None) -> list[tuple[float, float, float]]:
        """Base centres of ``names`` (default: the objects with a cylinder): centre minus half a side along
        each one's z axis (plain floats: a handful of objects, every step)."""
        h = world.object_size / 2.0
        out = []
        for name in self._cyl_names if names is None else names:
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
        self.objective.set_plane(self._plane(world, ee))
        if self._region_c is not None:  # the region moved: set the region of interest up again from here
            roi, free = self.region_of_interest, self.free_space
            try:
                fresh = self._region(act, ee, world)
            except RegionFull:  # moved onto resting objects: keep landing where it was going
                self.region_of_interest, self.free_space = roi, free
                return
            if isinstance(fresh[0], PointCone):
                self._region_c.set_trunk(fresh[0].trunk)
            else:
                self._region_c.set_planes(self.region_of_interest.planes)
            if self._free_c is not None:
                if len(fresh) > 1:
                    self._free_c.set_trunk(fresh[1].trunk)
                else:
                    self.free_space = free

    def step(self, q: np.ndarray, world: WorldState) -> StepResult:
        """One control period: joint velocities for joint angles ``q`` in ``world``."""
        if self.action is None:
            raise ControlError("step() before begin(): start an action first")
        if self.objective is None:
            self._qdot_prev[:] = 0.0
            return StepResult(np.zeros(6), "converged", 0.0, {}, f"{self.action}: gripper action, the arm does not move")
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
            return StepResult(np.zeros(6), res.status, norm, distances, f"{self.action}: QP {res.status} at step {self.steps}: {why}")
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

    def distances(self) -> dict[str, float]:
        """Signed distances guarded by the active constraints at the last step (positive = safe)."""
        if not self.constraints:
            return {}
        return dict(zip(self._labels, self._distance_values.tolist()))

    def _placing(self) -> str:
        """For a relaxed hold into a region that holds objects: which ones (the free space may not take it)."""
        if self.action.kind is not ActionKind.RELAXED_HOLD or self._world is None:
            return ""
        inside, beside = self._occupants(self.action.location, self._world)
        if not inside and not beside:
            return ""
        return (f"; placing into {self.action.location}, which holds {_names(inside) or 'nothing'}"
                + (f" with {_names(beside)} beside it" if beside else "") + ": its free space may not take the object")

    def _blocking(self) -> str:
        """Names of the constraints at their boundary (signed distance within 2 mm)."""
        near = [f"{k} ({v * 1000:.1f} mm)" for k, v in self.distances().items() if v < 2e-3 and not k.startswith("line")]
        return "blocked by " + ", ".join(near) if near else "no constraint at its boundary (local minimum of the objective)"

    def _infeasibility(self) -> str:
        neg = [f"{k} = {v * 1000:.1f} mm" for k, v in self.distances().items() if v < 0 and not k.startswith("line")]
        return ("constraints violated: " + ", ".join(neg)) if neg else "the constraints admit no joint velocity"


LANDING_FALLBACK = np.array([1.0, 0.5, 0.2])
"""Free-disk radii tried, as fractions of ``landing_radius``, before a region counts as full (ours)."""

FREE_SPACE = "W(l_cone^free)"
"""Name of the point-cone over the free disk of an occupied region (ours, issue 9)."""


def _names(names) -> str:
    return ", ".join(names)


def _copy_ee(ee):
    from core.robot import EndEffector

    return EndEffector(ee.position.copy(), ee.rotation.copy(), ee.jacobian.copy())

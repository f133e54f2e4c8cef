"""The geometry of a relaxed step (thesis §5.4, eqs. 4.13-4.15, Table 4.1's relaxed column): its
region of interest, the plane it goes to, and where a carry heads.

:class:`RegionsOfInterest` sets a relaxed step up for the motion controller (:mod:`core.control.controller`),
once per action (:meth:`~RegionsOfInterest.begin`) and again when the region it goes to moves:

* the plane a relaxed step goes to or crosses (:meth:`~RegionsOfInterest.plane`,
  :func:`core.control.actions.relaxed_plane`);
* its region of interest and constraints (:meth:`~RegionsOfInterest.region`): the *lift cone* of a
  crossing step, the trunk whose disk lies *ahead* above the next relaxed hold's destination
  (:meth:`~RegionsOfInterest.ahead`), or the relaxed hold's trunk over its target region (shifted
  for the held object's measured offset, ours), with the narrow cone over the free disk it lands in
  when the region holds objects (:class:`core.control.landing.LandingPlanner`, issue 9);
* whether a hold can head for the disk ahead at all: not when the straight way there passes the
  robot-axis cylinder W(l_z), a local minimum (:meth:`~RegionsOfInterest.clear_of_axis`);
* its objective (:meth:`~RegionsOfInterest.objective`): the distance to that plane (eq. 4.24),
  the gripper held down at the landing yaw into a free disk; or for a crossing step a pose heading
  for where the step after it goes (:meth:`~RegionsOfInterest.heading`,
  :meth:`~RegionsOfInterest.crossing_objective`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.control import actions as A
from core.control.actions import (
    TABLE_4_1,
    ActionSpec,
    WorldState,
    pose_target,
    relaxed_plane,
)
from core.control.constraints import PointCone, pyramid_planes
from core.control.geometry import ConeTrunk, Plane, PyramidTrunk
from core.control.landing import LandingPlanner
from core.control.objectives import PlaneDistanceObjective, PoseObjective
from core.control.params import ConstraintParams, ControllerParams
from core.robots import Arm, pointing_down
from core.scene.packing import FreeSpot
from core.steps import ActionKind, ExecutedAction

__all__ = ["RegionsOfInterest", "RelaxedRegion", "FREE_SPACE"]

FREE_SPACE = "W(l_cone^free)"
"""Name of the point-cone over the free disk of an occupied region (ours, issue 9)."""


@dataclass(frozen=True, slots=True)
class RelaxedRegion:
    """A relaxed step's region of interest (``trunk``) and its constraints; for a relaxed hold into a
    region that holds objects also the cone trunk over the free disk it lands in and that disk."""

    trunk: PyramidTrunk | ConeTrunk
    constraints: list
    free_space: ConeTrunk | None = None
    spot: FreeSpot | None = None


class RegionsOfInterest:
    """The relaxed steps' geometry for the arm ``robot`` in ``scene``; :meth:`begin` an action first."""

    def __init__(self, scene, robot: Arm, cp: ConstraintParams, params: ControllerParams, landing: LandingPlanner):
        self.scene, self.robot, self.cp, self.params, self.landing = scene, robot, cp, params, landing
        self.action: ExecutedAction | None = None
        self.spec: ActionSpec | None = None
        self.then = self.later = self.start = None

    def begin(self, action: ExecutedAction, spec: ActionSpec, then: ExecutedAction | None,
              later: ExecutedAction | None, start) -> None:
        """The action set up (its Table 4.1 row ``spec``), the two after it, and the end-effector pose it starts at."""
        self.action, self.spec, self.then, self.later, self.start = action, spec, then, later, start

    def plane(self, world: WorldState, ee):
        """The plane the relaxed step goes to or crosses (:func:`core.control.actions.relaxed_plane`)."""
        low = self.spec.relaxation.plane == A.PLANE_CARRY and self.landing.lands_whole(self.then, world)
        return relaxed_plane(self.spec.relaxation, self.action, world, self.scene, ee, self.start, self.cp, low)

    def region(self, ee, world: WorldState, previous: PyramidTrunk | ConeTrunk | None = None) -> RelaxedRegion:
        """The region of interest of a relaxed step (§5.4), set up from ``ee`` (eqs. 4.13-4.15), and its
        constraints: the region's own trunk, and for a relaxed hold into a region that holds objects
        also the cone trunk over the free disk it lands in (:meth:`core.control.landing.LandingPlanner.spot`).
        ``previous``: the step's region of interest so far (a hold ahead keeps its disk when the way
        there comes to pass the robot axis)."""
        plane = self.plane(world, ee)
        cp = self.cp
        rule = self.spec.relaxation.region
        if rule == A.REGION_LIFT:  # up from here, widening as it rises: lift_radius here, the slope to the plane
            rise = plane.distance(ee.position)
            trunk = ConeTrunk(plane, plane.project(ee.position), cp.lift_radius, -cp.lift_slope, rise)
            return RelaxedRegion(trunk, [PointCone(trunk, cp.relaxed_region_eta, safe=cp.point_cone_safe)])
        if rule == A.REGION_AHEAD:  # towards the disk above the place the next relaxed hold goes down into
            ahead = self.ahead(ee, world)
            if ahead is None:  # the region moved so that the way passes the robot axis: keep the old disk
                old = previous
                ahead = (old.center, old.radius) if old is not None else (ee.position, cp.column_radius)
            trunk = ConeTrunk.around(plane, ahead[0], ahead[1], ee.position, margin=cp.ahead_margin,
                                     anchor=self.params.error_norm)
            return RelaxedRegion(trunk, [PointCone(trunk, cp.relaxed_region_eta, safe=cp.point_cone_safe)])
        loc, offset = self.action.location, self.landing.grasp_offset(ee, world)
        centre = world.region(loc) + offset
        spot = self.landing.spot(loc, world)
        # into the whole target (no free disk of a region holding objects: that disk is its own margin)
        inset = cp.landing_inset if self.spec.relaxation.inset and spot is None else 0.0
        if self.scene.region_shape == "square":
            trunk = PyramidTrunk.around(plane, centre, self.landing.target_size(loc, world) - 2.0 * inset, ee.position,
                                        margin=cp.region_margin, anchor=self.params.error_norm)
            # the relaxed gain only on a straight way in: from the far side of the robot axis (after the exact hold to
            # inter) the fast planes pressed the end-effector against W(l_z); Table 6.2's gain 1 slides it round
            fast = self.spec.relaxation.relaxed_gain and self.clear_of_axis(ee.position, centre)
            eta = cp.relaxed_region_eta if fast else cp.square_eta
            out = [pyramid_planes(trunk, eta, cp.square_safe)]
        else:
            trunk = ConeTrunk.around(plane, centre, self.landing.target_size(loc, world) - inset, ee.position,
                                     margin=cp.region_margin, anchor=self.params.error_norm)
            out = [PointCone(trunk, cp.point_cone_eta, safe=cp.point_cone_safe)]
        if spot is None:
            return RelaxedRegion(trunk, out)
        # anchored on the target plane itself (anchor 0): a narrow disk far from the start gives a flat
        # cone whose apex, with the region's anchor, would lie above the plane the hold must reach
        free_space = ConeTrunk.around(plane, spot.center + offset, spot.radius, ee.position, margin=cp.region_margin)
        cone = PointCone(free_space, cp.point_cone_eta, name=FREE_SPACE, safe=cp.point_cone_safe)
        cone.labels = ("free_space",)
        out.append(cone)
        return RelaxedRegion(trunk, out, free_space, spot)

    def ahead(self, ee, world: WorldState, then: ExecutedAction | None = None) -> tuple[np.ndarray, float] | None:
        """Centre and radius of the disk a relaxed hold heads for: above the place the next relaxed hold
        (``then``, by default the action after this) goes down into (the region's target disk, or the
        free disk of :meth:`core.control.landing.LandingPlanner.spot` when the region holds objects). An empty
        region's disk is widened by ``ahead_lean`` times the height the relaxed hold goes down, so the
        hold ends that much short of the destination and the relaxed hold covers the rest on its way
        down (its trunk, eqs. 4.13-4.15, leans at about ``ahead_lean``) while the base joint still
        turns, instead of turning first and then going straight down. None when there is no such
        place, when the region is full, or when the straight way there passes the robot's axis
        cylinder W(l_z) closer than ``ahead_clearance``: sliding round the cylinder towards a disk is a
        local minimum, and the exact hold to the intermediate location (§3.3.2) is the way round."""
        landing = self.landing.next_landing(then or self.then, world)
        if landing is None:
            return None
        loc, spot = landing
        if spot is None:  # the target disk, widened by the lean: the relaxed hold then goes down and on together
            held = world.held if world.held in world.shapes else None
            goal, radius = world.region(loc), min(self.scene.target_radius_of(loc, held), self.scene.target_side_of(loc, held) / 2.0)
            drop = max(A.carry_height(world, self.scene, self.cp) - float(A.target_plane(loc, world, self.scene).offset), 0.0)
            radius += dict(self.cp.ahead_lean)[self.scene.region_shape] * drop
        else:  # half the free disk: the relaxed hold then starts well inside its own cone and goes straight down
            goal, radius = spot.center, spot.radius / 2.0
        goal = goal + self.landing.grasp_offset(ee, world)
        return (goal, radius) if self.clear_of_axis(ee.position, goal) else None

    def goes_ahead(self, ee, world: WorldState) -> bool:
        """Whether a hold can head for the disk ahead (:meth:`ahead`): there is one, and the start lies
        more than the trunk's anchor (``error_norm``) from the plane the hold goes to. A hold that starts
        on that plane already (set up again after a replan) would get a cylinder round the disk that
        leaves it outside (a campaign run: the QP infeasible at its first step, point-cone -166 mm)."""
        return self.ahead(ee, world) is not None and self.plane(world, ee).distance(ee.position) > self.params.error_norm

    def clear_of_axis(self, start, goal) -> bool:
        """Whether the straight way from ``start`` to ``goal`` (seen from above) keeps ``ahead_clearance``
        outside the robot-axis cylinder W(l_z): sliding round the cylinder towards a target is a local
        minimum for a step that heads straight for it."""
        a, b, base = np.asarray(start)[:2], np.asarray(goal)[:2], self.robot.base[:2]
        ab = b - a
        t = float(np.clip((base - a) @ ab / max(float(ab @ ab), 1e-12), 0.0, 1.0))
        return float(np.linalg.norm(a + t * ab - base)) >= self.cp.axis_radius + self.cp.ahead_clearance

    # ---- objectives ------------------------------------------------------------------------------
    def objective(self, ee, world: WorldState, spot: FreeSpot | None) -> tuple[PoseObjective | PlaneDistanceObjective, Plane | None]:
        """The relaxed step's objective (eq. 4.24, or a crossing's pose), and the plane a crossing step
        ends on (None otherwise). ``spot``: the free disk a relaxed hold into a region that holds
        objects lands in (:meth:`region`), if any."""
        relaxation = self.spec.relaxation
        if self.spec.objective == "crossing":
            crossing = self.plane(world, ee)
            return self.crossing_objective(ee, world, crossing), crossing
        if relaxation.keep_orientation or spot is not None:
            # into a free disk of a shared region (issue 9): hold the gripper down as it goes, so the free
            # rotation does not tilt it against the line-cone, at the yaw whose open fingers miss the objects
            # already there (ours). The exact hold to inter turned to it first (turn_for_landing), so a
            # relaxed hold from there only keeps its yaw: a turn on the way down a flat cone stalled it. At
            # level all the hold ahead keeps the yaw it starts with and the relaxed hold turns in its narrow
            # free-space cone: turning while heading ahead, the height objective left the base free to swing
            # the end-effector sideways along the flat trunk towards a neighbour.
            yaw = self.landing.yaw(spot, ee, world) if spot is not None else A.ee_yaw(ee.rotation)
            rotation = ee.rotation.copy() if relaxation.keep_tilt else pointing_down(yaw)
            return PlaneDistanceObjective(self.plane(world, ee), rotation=rotation, dof=self.robot.dof), None
        return PlaneDistanceObjective(self.plane(world, ee), dof=self.robot.dof), None

    def crossing_objective(self, ee, world: WorldState, crossing) -> PoseObjective:
        """A crossing step's objective (ours): a pose heading for :meth:`heading`, at least
        ``clear_margin`` beyond the plane ``crossing`` the step ends on (so it crosses that plane at
        speed, not in the limit), with the start's rotation (tilt included with ``keep_tilt``, else
        pointing down at the start's yaw); height and rotation weigh ``lift_weight`` times the
        horizontal distance."""
        relaxation, w = self.spec.relaxation, self.cp.lift_weight
        rotation = ee.rotation.copy() if relaxation.keep_tilt else pointing_down(A.ee_yaw(ee.rotation))
        heading = self.heading(ee, world)
        heading[2] = max(heading[2], abs(crossing.offset) + self.cp.clear_margin)
        return PoseObjective(heading, rotation, weights=(1.0, 1.0, w, w, w, w), dof=self.robot.dof)

    def heading(self, ee, world: WorldState) -> np.ndarray:
        """Where a crossing step heads (ours): the position the step after it goes to, so the base joint
        starts turning while the arm still rises. Before a pre-move its pose target above the next
        object; before a hold the disk that hold heads for (:meth:`ahead`) at the plane it carries at
        (:func:`core.control.actions.carry_height` into an empty region, else the height of ``inter``), or
        ``inter`` itself; otherwise the exact step's pose."""
        then, scene = self.then, self.scene
        if then is not None and then.kind is ActionKind.PRE_MOVE and then.object in world.objects:
            return pose_target(then.kind, then.object, then.location, world, scene, ee)[0].copy()
        if then is not None and then.kind is ActionKind.HOLD:
            inter = np.asarray(world.regions.get("inter", scene.robot.inter), dtype=float)
            ahead = self.ahead(ee, world, self.later) if TABLE_4_1[then.kind].at(self.params.relax).relaxation else None
            if ahead is None:
                return inter.copy()
            height = A.carry_height(world, scene, self.cp) if self.landing.lands_whole(self.later or self.then, world) else inter[2]
            return np.array([ahead[0][0], ahead[0][1], height])
        act = self.action
        return pose_target(act.kind, act.object, act.location, world, scene, ee, self.start)[0].copy()

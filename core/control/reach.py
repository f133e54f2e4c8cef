"""Which locations the arm can serve, decided before anyone plans (marked in the studio's 3D view and
Scene tab; listed by ``--robot NAME`` before planning).

A location is served when the end-effector can take, with the gripper pointing down, both poses a
transfer needs there (Fig. 3.5): the grasp/place pose ``grasp_height`` over the region centre (the
MOVE target and the relaxed hold's target plane, eq. 4.24) and the approach pose
``approach_height`` over an object's top (PRE_MOVE, POST_PLACE_MOVE). For each pose we solve the
inverse kinematics with Pinocchio's world-frame Jacobian (damped least squares, every iterate
clamped to the joint limits, from the home configuration (the approach pose also from the grasp
pose's solution, as the post-grasp hold does) and a few yaws: a cuboid looks the same
every 90°) and call the pose reachable when the solution is within 2 mm and 0.02 rad with every
joint inside its limits. A pose on the wrong side of a wall's keep-out plane (eq. 4.8) is refused
without IK. Any described arm (issue 21): a redundant one solves with its joints centred in the null
space (:func:`core.robots.fit.solve_ik`). ``tests/test_studio_reach.py`` checks the verdicts against the motion controller itself.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.control.params import ConstraintParams
from core.robots import Arm, pointing_down
from core.robots.fit import ANGLE_TOL, DAMPING, ITERATIONS, POSITION_TOL, solve_ik  # noqa: F401 (re-exported)
from core.scene import Scene

YAWS = (0.0, np.pi / 4, np.pi / 2, -np.pi / 4, np.pi, -np.pi / 2)


@dataclass(frozen=True)
class Reach:
    """The verdict for one location: ``ok``, or ``reason`` why the arm cannot serve it."""

    location: str
    ok: bool
    reason: str = ""


def pose_reachable(robot: Arm, position: np.ndarray, seeds: list[np.ndarray]) -> np.ndarray | None:
    """Joint angles (within limits and tolerances) putting the downward gripper at ``position`` with
    some yaw, from the first seed that gets there; None when none does."""
    for q0 in seeds:
        for yaw in YAWS:
            q, dp, da = solve_ik(robot, position, pointing_down(yaw), q0)
            if dp <= POSITION_TOL and da <= ANGLE_TOL and robot.within_limits(q):
                return q
    return None


def location_poses(scene: Scene, center: np.ndarray) -> dict[str, np.ndarray]:
    """The poses a transfer needs at a region centred at ``center`` (x, y on the table)."""
    r = scene.robot
    top = scene.table_top
    return {
        "grasp and place": np.array([center[0], center[1], top + r.grasp_height]),
        # over the tallest object the scene holds (its real shape, issue 20; the default cube's side for none)
        "approach": np.array([center[0], center[1], top + tallest(scene) + r.approach_height]),
    }


def tallest(scene: Scene) -> float:
    """The height of the scene's tallest object (the default cube's side when it holds none)."""
    return max((o.height for o in scene.objects), default=scene.object_size)


AXIS_CLEARANCE = 0.01
"""Metres beyond the robot z-axis cylinder a pose must keep (a pose on its surface leaves the
controller no feasible velocity towards it)."""


def reach_of(scene: Scene, robot: Arm, name: str, center: np.ndarray,
             cp: ConstraintParams | None = None) -> Reach:
    """Whether the arm serves a region of ``scene`` centred at ``center``.

    Besides the inverse kinematics, the two constraints of Table 6.2 that hold in every action
    decide: the robot z-axis cylinder W(l_z) (eq. 4.11, radius ``cp.axis_radius``) and the table
    and wall planes W(pi_1..3) (eq. 4.8, safe distance ``cp.env_safe``); ``cp`` defaults to Table 6.2's
    with the arm's own axis radius."""
    cp = cp or ConstraintParams(axis_radius=robot.description.axis_radius)
    seeds = [robot.home if robot.home is not None else robot.centre]
    for what, p in location_poses(scene, center).items():
        d_axis = float(np.linalg.norm(p[:2] - robot.base[:2]))
        if d_axis < cp.axis_radius + AXIS_CLEARANCE:
            return Reach(name, False, f"too close to the robot base ({d_axis:.2f} m): inside the robot z-axis cylinder "
                                      f"of radius {cp.axis_radius:g} m")
        for plane in scene.environment_planes:
            if plane.distance(p) < cp.env_safe:
                return Reach(name, False, f"its {what} pose is within {cp.env_safe:g} m of the {plane.name} keep-out plane")
        q = pose_reachable(robot, p, seeds)
        if q is not None:
            seeds = [q, *seeds]  # the approach pose is reached from the grasp pose (post-grasp hold)
        else:
            d = float(np.linalg.norm(p[:2] - robot.base[:2]))
            return Reach(name, False, f"no {what} pose within the joint limits ({d:.2f} m from the robot base)")
    return Reach(name, True)


def reach_map(scene: Scene, robot: Arm, centres: dict[str, np.ndarray]) -> dict[str, Reach]:
    """A verdict for every location, from its current centre."""
    return {name: reach_of(scene, robot, name, np.asarray(c, dtype=float)) for name, c in centres.items()}


def unreachable(scene: Scene, robot: Arm | None = None) -> list[Reach]:
    """The locations of ``scene`` its arm cannot serve (with why), from their centres in the file."""
    robot = robot or Arm.from_scene(scene)
    verdicts = reach_map(scene, robot, {loc.name: loc.center for loc in scene.locations if loc.center is not None})
    return [r for r in verdicts.values() if not r.ok]

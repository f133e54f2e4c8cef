"""Which locations the arm can serve, decided before anyone plans (marked in the 3D view and the
Scene tab).

A location is served when the end-effector can take, with the gripper pointing down, both poses a
transfer needs there (Fig. 3.5): the grasp/place pose ``grasp_height`` over the region centre (the
MOVE target and the relaxed hold's target plane, eq. 4.24) and the approach pose
``approach_height`` over an object's top (PRE_MOVE, POST_PLACE_MOVE). For each pose we solve the
inverse kinematics with Pinocchio's world-frame Jacobian (damped least squares, every iterate
clamped to the joint limits, from the home configuration (the approach pose also from the grasp
pose's solution, as the post-grasp hold does) and a few yaws: a cuboid looks the same
every 90°) and call the pose reachable when the solution is within 2 mm and 0.02 rad with every
joint inside its limits. A pose on the wrong side of a wall's keep-out plane (eq. 4.8) is refused
without IK. ``tests/test_studio_reach.py`` checks the verdicts against the motion controller itself.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from core.control.params import ConstraintParams
from core.robots import Jaco, pointing_down
from core.scene import Scene

POSITION_TOL = 0.002
ANGLE_TOL = 0.02
YAWS = (0.0, np.pi / 4, np.pi / 2, -np.pi / 4, np.pi, -np.pi / 2)
ITERATIONS = 150
DAMPING = 1e-3


@dataclass(frozen=True)
class Reach:
    """The verdict for one location: ``ok``, or ``reason`` why the arm cannot serve it."""

    location: str
    ok: bool
    reason: str = ""


def solve_ik(robot: Jaco, position: np.ndarray, rotation: np.ndarray, q0: np.ndarray) -> tuple[np.ndarray, float, float]:
    """Damped least squares on the 6-D pose error, clamped to the joint limits at every step.

    Returns (q, position error m, angle error rad)."""
    q = np.array(q0, dtype=float)
    lo, hi = robot.lower, robot.upper
    for _ in range(ITERATIONS):
        ee = robot.forward(q)
        e = np.r_[ee.position - position, pin.log3(ee.rotation @ rotation.T)]
        if np.linalg.norm(e[:3]) < POSITION_TOL / 4 and np.linalg.norm(e[3:]) < ANGLE_TOL / 4:
            break
        J = ee.jacobian
        step = np.linalg.solve(J.T @ J + DAMPING * np.eye(6), J.T @ e)
        q = np.clip(q - np.clip(step, -0.5, 0.5), lo, hi)
    ee = robot.forward(q)
    return q, float(np.linalg.norm(ee.position - position)), float(np.linalg.norm(pin.log3(ee.rotation @ rotation.T)))


def pose_reachable(robot: Jaco, position: np.ndarray, seeds: list[np.ndarray]) -> np.ndarray | None:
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
        "approach": np.array([center[0], center[1], top + scene.object_size + r.approach_height]),
    }


AXIS_CLEARANCE = 0.01
"""Metres beyond the robot z-axis cylinder a pose must keep (a pose on its surface leaves the
controller no feasible velocity towards it)."""


def reach_of(scene: Scene, robot: Jaco, name: str, center: np.ndarray,
             cp: ConstraintParams = ConstraintParams()) -> Reach:
    """Whether the arm serves a region of ``scene`` centred at ``center``.

    Besides the inverse kinematics, the two constraints of Table 6.2 that hold in every action
    decide: the robot z-axis cylinder W(l_z) (eq. 4.11, radius ``cp.axis_radius``) and the table
    and wall planes W(pi_1..3) (eq. 4.8, safe distance ``cp.env_safe``)."""
    seeds = [robot.home if robot.home is not None else np.zeros(6)]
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


def reach_map(scene: Scene, robot: Jaco, centres: dict[str, np.ndarray]) -> dict[str, Reach]:
    """A verdict for every location, from its current centre."""
    return {name: reach_of(scene, robot, name, np.asarray(c, dtype=float)) for name, c in centres.items()}

"""An arm fitted to a scene (issue 21): inverse kinematics, the home it finds, the arm of a scene swapped.

:func:`solve_ik` is damped least squares on the 6-D pose error, every iterate clamped to the joint
limits; a redundant arm (``posture_weight`` > 0 in its description) also moves, in the task's null
space, towards the middle of its joint ranges, so the solution is the centred one among many.

:func:`home_by_ik` is the home of an arm whose description and scene give none: the gripper pointing
down at the scene's ``inter`` pose (Fig. 3.5), the joints as far inside their limits as it finds.

:func:`fit_scene` is what ``--robot NAME`` does to any scene: the ``[robot]`` section's model swapped,
the gripper's stroke checked against every object, the home found by IK when the scene has none for
this arm.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin

from core.robots.arm import Arm, pointing_down
from core.robots.description import RobotModelError, describe

POSITION_TOL = 0.002
ANGLE_TOL = 0.02
ITERATIONS = 150
DAMPING = 1e-3


def solve_ik(robot: Arm, position: np.ndarray, rotation: np.ndarray, q0: np.ndarray,
             iterations: int = ITERATIONS) -> tuple[np.ndarray, float, float]:
    """Damped least squares on the 6-D pose error, clamped to the joint limits at every step.

    Returns (q, position error m, angle error rad)."""
    q = np.array(q0, dtype=float)
    lo, hi = robot.lower, robot.upper
    n = robot.dof
    posture = robot.description.posture_weight > 0
    centre = robot.centre
    for _ in range(iterations):
        ee = robot.forward(q)
        e = np.r_[ee.position - position, pin.log3(ee.rotation @ rotation.T)]
        there = np.linalg.norm(e[:3]) < POSITION_TOL / 4 and np.linalg.norm(e[3:]) < ANGLE_TOL / 4
        if there and not posture:
            break
        J = ee.jacobian
        step = np.linalg.solve(J.T @ J + DAMPING * np.eye(n), J.T @ e)
        if posture:  # towards the joint centres in the null space of J, until they stop moving
            d = q - centre
            centring = 0.2 * (d - J.T @ np.linalg.solve(J @ J.T + 1e-9 * np.eye(6), J @ d))
            if there and np.linalg.norm(centring) < 1e-4:
                break
            step += centring
        q = np.clip(q - np.clip(step, -0.5, 0.5), lo, hi)
    ee = robot.forward(q)
    return q, float(np.linalg.norm(ee.position - position)), float(np.linalg.norm(pin.log3(ee.rotation @ rotation.T)))


def home_by_ik(robot: Arm, inter) -> np.ndarray:
    """Joint angles putting the gripper pointing down at ``inter`` (x, y, z), at the base's yaw turned by a
    multiple of 90 degrees (the one that keeps every joint farthest from its limits), from the middle of
    the joint ranges. Raises :class:`RobotModelError` when no such pose is within the limits."""
    target = np.asarray(inter, dtype=float)
    found = []
    for turn in (0.0, np.pi / 2, -np.pi / 2, np.pi):  # a cuboid looks the same every 90 degrees: the most centred
        q, dp, da = solve_ik(robot, target, pointing_down(robot.yaw + turn), robot.centre, iterations=400)
        if dp <= POSITION_TOL and da <= ANGLE_TOL and robot.within_limits(q):
            found.append((float(np.min(np.minimum(q - robot.lower, robot.upper - q))), turn, q))
    if found:
        return max(found, key=lambda f: f[0])[2]
    raise RobotModelError(f"the {robot.description.label} cannot point down at inter {target.round(3).tolist()}: "
                          "no home within its joint limits; move [robot] inter or give [robot] home")


def fit_scene(scene, model: str | None = None):
    """``scene`` with the arm ``model`` (default: its own) and a home for it.

    Swapping the arm drops the scene's home (it was another arm's) and checks the gripper's stroke
    against every object (:class:`RobotModelError` naming them); a missing home is found by
    :func:`home_by_ik`. A scene without ``[robot]`` is returned as it is."""
    if scene.robot is None:
        return scene
    robot_spec = scene.robot
    if model is not None and model != robot_spec.model:
        description = describe(model)
        wide = [f"{o.name!r} ({o.size * 1000:.0f} mm)" for o in scene.objects if not description.takes(o.size)]
        if wide:
            raise RobotModelError(f"scene {scene.name!r} on the {description.label}: its gripper's stroke is "
                                  f"{description.gripper.stroke * 1000:.0f} mm, it cannot take object{'s' if len(wide) > 1 else ''} "
                                  f"{', '.join(wide)}; use a scene with smaller objects")
        robot_spec = dataclasses.replace(robot_spec, model=model, home=None)
    if robot_spec.home is None:
        arm = Arm(describe(robot_spec.model), base=robot_spec.base, yaw=robot_spec.yaw)
        home = arm.home if arm.home is not None else home_by_ik(arm, robot_spec.inter)
        robot_spec = dataclasses.replace(robot_spec, home=np.asarray(home, dtype=float))
    if robot_spec is scene.robot:
        return scene
    return dataclasses.replace(scene, robot=robot_spec)

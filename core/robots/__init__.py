"""The robots layer: every arm as data (``descriptions/*.toml``, :mod:`~core.robots.description`) and
its kinematic model with Pinocchio (:class:`~core.robots.arm.Arm`: forward kinematics, Jacobians,
limits, the TCP frame); the thesis's Kinova Jaco 2 is :class:`~core.robots.jaco.Jaco`; a home
found by inverse kinematics and a scene fitted to an arm in :mod:`~core.robots.fit`.
"""

from core.robots.arm import APPROACH_AXIS, DOWN, Arm, EndEffector, pointing_down, yaw_rotation
from core.robots.description import RobotDescription, RobotModelError, describe, robot_names
from core.robots.jaco import EE_FRAME, URDF_RELATIVE, Jaco, find_urdf

__all__ = ["APPROACH_AXIS", "DOWN", "EE_FRAME", "URDF_RELATIVE", "Arm", "EndEffector", "Jaco", "RobotDescription",
           "RobotModelError", "describe", "find_urdf", "pointing_down", "robot_names", "yaw_rotation"]

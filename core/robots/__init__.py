"""The robots layer: the arm's kinematic model with Pinocchio (the thesis's Kinova Jaco 2,
:mod:`~core.robots.jaco`): forward kinematics, Jacobians, limits, the end-effector frame.
"""

from core.robots.jaco import (
    APPROACH_AXIS,
    DOWN,
    EE_FRAME,
    URDF_RELATIVE,
    EndEffector,
    Jaco,
    RobotModelError,
    find_urdf,
    pointing_down,
    yaw_rotation,
)

__all__ = ["APPROACH_AXIS", "DOWN", "EE_FRAME", "URDF_RELATIVE", "EndEffector", "Jaco", "RobotModelError",
           "find_urdf", "pointing_down", "yaw_rotation"]

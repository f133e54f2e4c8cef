"""The Kinova Jaco 2 (j2s6s200), the thesis's arm: :class:`~core.robots.arm.Arm` on its description.

The model is ``kinova_description/robots/kinova.urdf`` of the installed ``example-robot-data``
package (``descriptions/kinova.toml``). Joints 1, 4 and 6 are continuous: Pinocchio stores each as
(cos, sin), so its configuration has nq = 9 entries for nv = 6 velocities.

The end-effector frame ``j2s6s200_end_effector`` sits between the fingers; its **x axis** is the
approach direction (from the wrist towards the fingertips), its y axis the closing direction.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path
from typing import ClassVar

import numpy as np

from core.robots.arm import Arm
from core.robots.description import describe

JACO = describe("kinova")
EE_FRAME = JACO.tcp.frame
URDF_RELATIVE = JACO.urdf


@cache
def find_urdf() -> Path:
    """Path of ``kinova.urdf`` inside the installed ``example-robot-data`` distribution."""
    return JACO.urdf_path()


class Jaco(Arm):
    """The Jaco 2 arm placed at ``base`` with ``yaw`` about z, in the world frame.

    >>> robot = Jaco()
    >>> ee = robot.forward(robot.home if robot.home is not None else np.full(6, 3.0))
    >>> ee.jacobian.shape
    (6, 6)
    """

    urdf_path: ClassVar[Path] = find_urdf()
    ee_frame: ClassVar[str] = EE_FRAME
    dof: ClassVar[int] = 6

    def __init__(self, base=(0.0, 0.0, 0.0), yaw: float = 0.0, home: np.ndarray | None = None):
        super().__init__(JACO, base=base, yaw=yaw, home=home)

    @classmethod
    def from_scene(cls, scene) -> "Jaco":
        """The robot of ``scene.robot`` (base position and yaw, home configuration)."""
        if scene.robot is None:
            raise ValueError(f"scene {scene.name!r} has no [robot] section: the controller needs one")
        return cls(base=scene.robot.base, yaw=scene.robot.yaw, home=scene.robot.home)

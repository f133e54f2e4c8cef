"""The Kinova Jaco 2 (j2s6s200) in Pinocchio: forward kinematics, world-frame Jacobians, limits.

The model is ``kinova_description/robots/kinova.urdf`` of the installed ``example-robot-data``
package (located through ``importlib.metadata``, never copied). Joints 1, 4 and 6 are continuous:
Pinocchio stores each as (cos, sin), so its configuration has nq = 9 entries for nv = 6 velocities.
Everything outside this module works with the 6 joint angles ``q``; :meth:`Jaco.configuration`
converts.

The base placement (``base``, ``yaw`` about z) is folded into the model, so every placement and
Jacobian Pinocchio computes is already in the world frame of the scene (origin at the robot base on
the table top, z up).

The end-effector frame ``j2s6s200_end_effector`` sits between the fingers; its **x axis** is the
approach direction (from the wrist towards the fingertips). "Gripper pointing down" means that axis
equals -z of the world; the thesis's "end-effector z-axis" (Table 6.2, line-cone) is this axis.
"""

from __future__ import annotations

import importlib.metadata
import math
from dataclasses import dataclass, field
from functools import cache
from math import cos, sin
from pathlib import Path
from typing import ClassVar

import numpy as np
import pinocchio as pin

from core.buffers import writer

EE_FRAME = "j2s6s200_end_effector"
URDF_RELATIVE = "kinova_description/robots/kinova.urdf"
APPROACH_AXIS = 0
"""Column of the end-effector rotation that is the approach direction (the frame's x axis)."""
DOWN = np.array([0.0, 0.0, -1.0])
_frame_jacobian, _WORLD_ALIGNED = pin.computeFrameJacobian, pin.LOCAL_WORLD_ALIGNED
"""Looked up once: :meth:`Jaco.forward` runs every control period."""


class RobotModelError(RuntimeError):
    """The robot description cannot be found or loaded; the message says how to fix it."""


@cache
def find_urdf() -> Path:
    """Path of ``kinova.urdf`` inside the installed ``example-robot-data`` distribution."""
    try:
        files = importlib.metadata.files("example-robot-data") or []
    except importlib.metadata.PackageNotFoundError:
        raise RobotModelError("example-robot-data is not installed: pip install example-robot-data") from None
    for f in files:
        if str(f).replace("\\", "/").endswith(URDF_RELATIVE):
            return Path(f.locate()).resolve()
    raise RobotModelError(f"example-robot-data is installed but has no {URDF_RELATIVE}; reinstall it")


@dataclass(slots=True)
class EndEffector:
    """End-effector pose and geometric Jacobian in the world frame.

    ``jacobian`` is 6x6, rows [linear velocity of ``position``; angular velocity], so that
    ``[v; w] = jacobian @ qdot``. Each :meth:`Jaco.forward` call returns a new Jacobian; ``position``
    and ``rotation`` are views of the robot's kinematics data that the next call overwrites (copy
    them to keep them). A plain slotted record, not frozen: it is built every control period.

    ``xyz`` and ``frame`` are the position and rotation as Python floats ([x, y, z] and three rows of
    three), read once when the record is made (:meth:`Jaco.forward` passes them; otherwise from
    ``position`` and ``rotation``): every constraint of a control step does scalar arithmetic on
    them, and one ``tolist`` costs about as much as the arithmetic.
    """

    position: np.ndarray
    rotation: np.ndarray
    jacobian: np.ndarray
    xyz: list[float] | None = field(default=None, repr=False, compare=False)
    frame: list[list[float]] | None = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.xyz is None:
            self.xyz = np.asarray(self.position, dtype=float).tolist()
        if self.frame is None:
            self.frame = np.asarray(self.rotation, dtype=float).tolist()

    @property
    def approach(self) -> np.ndarray:
        """Approach direction (world), the gripper's pointing axis."""
        return self.rotation[:, APPROACH_AXIS]

    @property
    def linear_jacobian(self) -> np.ndarray:
        """J_p (3x6): d(position)/dt = J_p qdot."""
        return self.jacobian[:3]

    @property
    def angular_jacobian(self) -> np.ndarray:
        """J_w (3x6): angular velocity = J_w qdot."""
        return self.jacobian[3:]

    @property
    def homogeneous(self) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3] = self.rotation
        T[:3, 3] = self.position
        return T


def yaw_rotation(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def pointing_down(yaw: float) -> np.ndarray:
    """Rotation of the end-effector frame with the approach axis along -z (gripper pointing down).

    ``yaw`` turns the frame about the world z axis; at yaw 0 the frame's y axis (the fingers' closing
    direction) is the world y axis.
    """
    base = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # columns x=-z, y=y, z=x
    return yaw_rotation(yaw) @ base


class Jaco:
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
        self.base = np.asarray(base, dtype=float).reshape(3)
        self.yaw = float(yaw)
        self.home = None if home is None else np.asarray(home, dtype=float).reshape(6)
        model = pin.buildModelFromUrdf(str(self.urdf_path))
        placement = pin.SE3(yaw_rotation(self.yaw), self.base)
        # fold the base placement into everything attached to the universe
        for j in range(1, model.njoints):
            if model.parents[j] == 0:
                model.jointPlacements[j] = placement * model.jointPlacements[j]
        for i in range(len(model.frames)):
            frame = model.frames[i]
            if frame.parentJoint == 0 and frame.name != "universe":
                frame.placement = placement * frame.placement
                model.frames[i] = frame
        self.model = model
        self.data = model.createData()
        self.ee_id = model.getFrameId(EE_FRAME)
        self.joint_names = tuple(model.names[1:])
        self.continuous = np.array([model.joints[j].nq == 2 for j in range(1, model.njoints)])
        self._idx_q = np.array([model.joints[j].idx_q for j in range(1, model.njoints)])
        lo, hi = model.lowerPositionLimit, model.upperPositionLimit
        self.lower = np.where(self.continuous, -np.inf, lo[self._idx_q])
        self.upper = np.where(self.continuous, np.inf, hi[self._idx_q])
        self.velocity_limit = np.array(model.velocityLimit, dtype=float)
        self._cont_c = self._idx_q[self.continuous]
        self._cont_s = self._cont_c + 1
        self._rev_i = self._idx_q[~self.continuous]
        self._cont_j = np.flatnonzero(self.continuous)  # integer indices: cheaper than boolean masks per step
        self._rev_j = np.flatnonzero(~self.continuous)
        self._q9 = pin.neutral(model)
        # q9 from the angles in plain floats (a handful of joints, every step): entry k of q9 is f(angles[j])
        # for (f, j) = _q9_plan[k], f one of float (revolute), cos and sin (continuous: Pinocchio's (cos, sin))
        plan = [None] * model.nq
        for j, k in zip(self._rev_j.tolist(), self._rev_i.tolist()):
            plan[k] = (float, j)
        for j, k in zip(self._cont_j.tolist(), self._cont_c.tolist()):
            plan[k], plan[k + 1] = (math.cos, j), (math.sin, j)
        self._q9_plan = plan
        self._jaco_layout = plan == [(math.cos, 0), (math.sin, 0), (float, 1), (float, 2), (math.cos, 3), (math.sin, 3),
                                     (float, 4), (math.cos, 5), (math.sin, 5)]  # the j2s6s200's, as configuration() spells it out
        self._kinematics = (model, self.data, self.ee_id)
        # the end-effector placement in Pinocchio's data, which computeFrameJacobian updates: its translation
        # and rotation as numpy views made once (each keeps the data alive), read by every forward
        placement = self.data.oMf[self.ee_id]
        self._placement = (placement.translation, placement.rotation)
        self._write_q9 = writer(self._q9)
        self._link_ids = {
            f.name: i for i, f in enumerate(model.frames) if f.type == pin.FrameType.BODY
        }

    @classmethod
    def from_scene(cls, scene) -> "Jaco":
        """The robot of ``scene.robot`` (base position and yaw, home configuration)."""
        if scene.robot is None:
            raise ValueError(f"scene {scene.name!r} has no [robot] section: the controller needs one")
        return cls(base=scene.robot.base, yaw=scene.robot.yaw, home=scene.robot.home)

    # ---- configurations ------------------------------------------------------------------------
    def configuration(self, q: np.ndarray) -> np.ndarray:
        """Pinocchio configuration (nq = 9) of the 6 joint angles ``q`` (a reused buffer)."""
        if self._jaco_layout:  # joints 1, 4, 6 continuous: one expression, every control period
            a0, a1, a2, a3, a4, a5 = (q if q.__class__ is np.ndarray else np.asarray(q, dtype=float)).tolist()
            self._write_q9(cos(a0), sin(a0), a1, a2, cos(a3), sin(a3), a4, cos(a5), sin(a5))
            return self._q9
        a = np.asarray(q, dtype=float).tolist()
        q9 = self._q9
        q9[:] = [f(a[j]) for f, j in self._q9_plan]
        return q9

    def angles(self, q9: np.ndarray) -> np.ndarray:
        """The 6 joint angles of a Pinocchio configuration (continuous joints in (-pi, pi])."""
        q = np.empty(6)
        q[self.continuous] = np.arctan2(q9[self._cont_c + 1], q9[self._cont_c])
        q[~self.continuous] = q9[self._rev_i]
        return q

    def random_configuration(self, rng: np.random.Generator, margin: float = 0.0) -> np.ndarray:
        """Uniform joint angles inside the limits (continuous joints in [-pi, pi])."""
        lo = np.where(self.continuous, -np.pi, self.lower + margin)
        hi = np.where(self.continuous, np.pi, self.upper - margin)
        return rng.uniform(lo, hi)

    # ---- kinematics ----------------------------------------------------------------------------
    def forward(self, q: np.ndarray) -> EndEffector:
        """End-effector pose and world-frame Jacobian [J_p; J_w] at joint angles ``q``."""
        model, data, frame = self._kinematics
        # one pass along the chain: the Jacobian, and the frame's placement data.oMf[frame] on the way
        # (Pinocchio's computeFrameJacobian sets it as updateFramePlacement would, to the bit)
        J = _frame_jacobian(model, data, self.configuration(q), frame, _WORLD_ALIGNED)
        p, R = self._placement
        return EndEffector(p, R, J, p.tolist(), R.tolist())

    def link_placements(self, q: np.ndarray) -> dict[str, np.ndarray]:
        """World placement (4x4) of every link of the URDF at joint angles ``q`` (for a viewer)."""
        pin.framesForwardKinematics(self.model, self.data, self.configuration(q))
        return {name: self.data.oMf[i].homogeneous.copy() for name, i in self._link_ids.items()}

    def within_limits(self, q: np.ndarray, tol: float = 1e-9) -> bool:
        q = np.asarray(q, dtype=float)
        return bool(np.all(q >= self.lower - tol) and np.all(q <= self.upper + tol))

"""Any described arm in Pinocchio: forward kinematics, world-frame Jacobians, limits (issue 21).

The model is the URDF a :class:`~core.robots.description.RobotDescription` names inside the
installed ``example-robot-data`` package (located through ``importlib.metadata``, never copied).
Joints the URDF leaves movable but that are not arm joints (the Panda's prismatic fingers) are
locked at their open value, so the model has exactly the arm's ``dof`` velocities. Continuous
joints (the Jaco's 1, 4 and 6) are stored by Pinocchio as (cos, sin), so its configuration may have
more entries (nq) than velocities (nv = dof). Everything outside this module works with the ``dof``
joint angles ``q``; :meth:`Arm.configuration` converts.

The base placement (``base``, ``yaw`` about z) is folded into the model, so every placement and
Jacobian Pinocchio computes is already in the world frame of the scene (origin at the robot base on
the table top, z up).

The end-effector frame is the description's TCP, turned so that its **x axis** is the approach
direction (from the wrist towards the fingertips) and its y axis the fingers' closing direction;
when the URDF frame already has those axes (the Jaco's ``j2s6s200_end_effector``) it is used as it
is, otherwise a frame ``taskrelax_tcp`` is added on it. "Gripper pointing down" means the x axis
equals -z of the world; the thesis's "end-effector z-axis" (Table 6.2, line-cone) is this axis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from math import cos, sin

import numpy as np
import pinocchio as pin

from core.buffers import writer
from core.robots.description import RobotDescription, describe

APPROACH_AXIS = 0
"""Column of the end-effector rotation that is the approach direction (the frame's x axis)."""
DOWN = np.array([0.0, 0.0, -1.0])
TCP_FRAME = "taskrelax_tcp"
"""The frame added on a URDF TCP whose axes are not taskrelax's (x approach, y closing)."""
_frame_jacobian, _WORLD_ALIGNED = pin.computeFrameJacobian, pin.LOCAL_WORLD_ALIGNED
"""Looked up once: :meth:`Arm.forward` runs every control period."""


@dataclass(slots=True)
class EndEffector:
    """End-effector pose and geometric Jacobian in the world frame.

    ``jacobian`` is 6 x dof, rows [linear velocity of ``position``; angular velocity], so that
    ``[v; w] = jacobian @ qdot``. Each :meth:`Arm.forward` call returns a new Jacobian; ``position``
    and ``rotation`` are views of the robot's kinematics data that the next call overwrites (copy
    them to keep them). A plain slotted record, not frozen: it is built every control period.

    ``xyz`` and ``frame`` are the position and rotation as Python floats ([x, y, z] and three rows of
    three), read once when the record is made (:meth:`Arm.forward` passes them; otherwise from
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
        """J_p (3 x dof): d(position)/dt = J_p qdot."""
        return self.jacobian[:3]

    @property
    def angular_jacobian(self) -> np.ndarray:
        """J_w (3 x dof): angular velocity = J_w qdot."""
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


def _arm_model(description: RobotDescription) -> pin.Model:
    """The URDF's model with every movable joint that is not an arm joint locked (at its upper limit:
    the Panda's fingers open), and the TCP frame with taskrelax's axes."""
    model = pin.buildModelFromUrdf(str(description.urdf_path()))
    arm = set(description.arm_joints)
    names = list(model.names)
    missing = [j for j in description.arm_joints if j not in names]
    if missing:
        raise ValueError(f"{description.source}: arm joints {missing} are not in {description.urdf}")
    locked = [model.getJointId(n) for n in names[1:] if n not in arm]
    if locked:
        q = pin.neutral(model)
        for j in locked:
            iq = model.joints[j].idx_q
            q[iq] = model.upperPositionLimit[iq]
        model = pin.buildReducedModel(model, locked, q)
    tcp = description.tcp
    if not tcp.is_native:
        parent = model.frames[model.getFrameId(tcp.frame)]
        placement = parent.placement * pin.SE3(tcp.rotation, np.array(tcp.offset))
        model.addFrame(pin.Frame(TCP_FRAME, parent.parentJoint, model.getFrameId(tcp.frame), placement, pin.FrameType.OP_FRAME))
    return model


class Arm:
    """A described arm placed at ``base`` with ``yaw`` about z, in the world frame.

    >>> robot = Arm(describe("panda"))
    >>> robot.forward(np.zeros(7)).jacobian.shape
    (6, 7)
    """

    def __init__(self, description: RobotDescription, base=(0.0, 0.0, 0.0), yaw: float = 0.0,
                 home: np.ndarray | None = None):
        self.description = description
        self.dof = description.dof
        self.urdf_path = description.urdf_path()
        self.ee_frame = description.tcp.frame if description.tcp.is_native else TCP_FRAME
        self.base = np.asarray(base, dtype=float).reshape(3)
        self.yaw = float(yaw)
        if home is None and description.home is not None:
            home = description.home
        self.home = None if home is None else np.asarray(home, dtype=float).reshape(self.dof)
        model = _arm_model(description)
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
        self.ee_id = model.getFrameId(self.ee_frame)
        self.joint_names = tuple(model.names[1:])
        if self.joint_names != description.arm_joints:
            raise ValueError(f"{description.source}: arm_joints {description.arm_joints} are not the URDF's movable "
                             f"joints in order {self.joint_names}")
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
        # the Pinocchio configuration from the angles in plain floats (a handful of joints, every step): entry k
        # is f(angles[j]) for (f, j) = _q9_plan[k], f one of float (revolute), cos and sin (continuous: (cos, sin))
        plan = [None] * model.nq
        for j, k in zip(self._rev_j.tolist(), self._rev_i.tolist()):
            plan[k] = (float, j)
        for j, k in zip(self._cont_j.tolist(), self._cont_c.tolist()):
            plan[k], plan[k + 1] = (math.cos, j), (math.sin, j)
        self._q9_plan = plan
        self._jaco_layout = plan == [(math.cos, 0), (math.sin, 0), (float, 1), (float, 2), (math.cos, 3), (math.sin, 3),
                                     (float, 4), (math.cos, 5), (math.sin, 5)]  # the j2s6s200's, as configuration() spells it out
        self._revolute_only = plan == [(float, j) for j in range(self.dof)]  # q is Pinocchio's configuration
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
    def from_scene(cls, scene) -> "Arm":
        """The robot of ``scene.robot`` (its model, base position and yaw, home configuration); a scene
        and description that give no home get the one inverse kinematics finds (:func:`core.robots.fit.home_by_ik`)."""
        if scene.robot is None:
            raise ValueError(f"scene {scene.name!r} has no [robot] section: the controller needs one")
        arm = cls(describe(scene.robot.model), base=scene.robot.base, yaw=scene.robot.yaw, home=scene.robot.home)
        if arm.home is None:
            from core.robots.fit import home_by_ik  # fit builds on this module

            arm.home = home_by_ik(arm, scene.robot.inter)
        return arm

    # ---- configurations ------------------------------------------------------------------------
    def configuration(self, q: np.ndarray) -> np.ndarray:
        """Pinocchio configuration (nq) of the ``dof`` joint angles ``q`` (a reused buffer)."""
        if self._jaco_layout:  # joints 1, 4, 6 continuous: one expression, every control period
            a0, a1, a2, a3, a4, a5 = (q if q.__class__ is np.ndarray else np.asarray(q, dtype=float)).tolist()
            self._write_q9(cos(a0), sin(a0), a1, a2, cos(a3), sin(a3), a4, cos(a5), sin(a5))
            return self._q9
        if self._revolute_only:
            self._q9[:] = q
            return self._q9
        a = np.asarray(q, dtype=float).tolist()
        q9 = self._q9
        q9[:] = [f(a[j]) for f, j in self._q9_plan]
        return q9

    def angles(self, q9: np.ndarray) -> np.ndarray:
        """The ``dof`` joint angles of a Pinocchio configuration (continuous joints in (-pi, pi])."""
        q = np.empty(self.dof)
        q[self.continuous] = np.arctan2(q9[self._cont_c + 1], q9[self._cont_c])
        q[~self.continuous] = q9[self._rev_i]
        return q

    def random_configuration(self, rng: np.random.Generator, margin: float = 0.0) -> np.ndarray:
        """Uniform joint angles inside the limits (continuous joints in [-pi, pi])."""
        lo = np.where(self.continuous, -np.pi, self.lower + margin)
        hi = np.where(self.continuous, np.pi, self.upper - margin)
        return rng.uniform(lo, hi)

    @property
    def centre(self) -> np.ndarray:
        """The middle of every joint's range (0 for a continuous joint): the posture objective's target."""
        lo, hi = np.where(self.continuous, 0.0, self.lower), np.where(self.continuous, 0.0, self.upper)
        return (lo + hi) / 2.0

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

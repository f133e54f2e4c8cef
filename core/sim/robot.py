"""The arm of a MuJoCo world, built from its description's URDF (issue 21; thesis §6.2).

The URDF of example-robot-data that the controller's Pinocchio model reads is parsed by
:func:`mujoco.MjSpec.from_string` with every mesh path made absolute: COLLADA (``.dae``) meshes,
which MuJoCo cannot read, converted once into the cache (:mod:`core.sim.meshes`), the others (the
Panda's and the Z1's STL collision meshes) read where they are. Then it is edited:

* the gripper, by its model (:mod:`core.sim.grippers`): finger joints, servos, contact pads;
* arm links collide with the manipulated objects only, never with each other or the table;
* each arm joint gets a position servo and a velocity servo (``tau = kp (q_ref - q) + kv (qdot_ref -
  qdot)``) so the arm tracks the integrated controller velocities; every robot body is gravity
  compensated;
* a site at the TCP with taskrelax's axes (x approach, y closing), read by :meth:`SimWorld.ee_pose`.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import mujoco
import numpy as np

from core.robots.description import RobotDescription
from core.sim.collision import COLLIDES
from core.sim.grippers import GRIPPERS, pad_geoms, set_damping
from core.sim.meshes import converted_meshes

EE_SITE = "end_effector"
_PACKAGE = re.compile(r'package://example-robot-data/robots/([^"]+)"')


def _quat_yaw(yaw: float) -> np.ndarray:
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


def urdf_text(description: RobotDescription) -> str:
    """The description's URDF with every mesh path absolute (COLLADA converted to ``.obj``)."""
    urdf = description.urdf_path()
    robots = urdf.parents[len(Path(description.urdf).parts) - 1]  # example-robot-data's robots/ folder
    text = urdf.read_text()

    def absolute(m: re.Match) -> str:
        path = robots / m.group(1)
        if path.suffix.lower() == ".dae":
            path = converted_meshes(path.parent) / f"{path.stem}.obj"
        return f'{path}"'

    text = _PACKAGE.sub(absolute, text)
    compiler = '<mujoco><compiler discardvisual="false" fusestatic="false"/></mujoco>'
    return re.sub(r"(<robot\b[^>]*>)", r"\1" + compiler, text, count=1)


def robot_spec(description: RobotDescription) -> mujoco.MjSpec:
    """The parsed URDF of ``description``, not yet edited."""
    return mujoco.MjSpec.from_string(urdf_text(description))


def edit_robot(spec: mujoco.MjSpec, description: RobotDescription, base, yaw: float, config) -> None:
    """Place, actuate and make collide the arm parsed into ``spec`` (see the module docstring)."""
    gripper = description.gripper
    root = spec.body(description.root)
    root.pos = base
    root.quat = _quat_yaw(yaw)
    for body in spec.bodies:
        if body.name == "world":
            continue
        body.gravcomp = 1.0
        collision = [g for g in body.geoms if g.contype or g.conaffinity]
        if not pad_geoms(spec, body, collision, gripper, config, str):
            for g in collision:
                g.contype, g.conaffinity = COLLIDES["arm"]
                g.group = 3
    GRIPPERS[gripper.kind](spec, gripper, config)
    for jname in description.arm_joints:
        joint = spec.joint(jname)
        joint.armature = config.arm_armature
        set_damping(joint, config.arm_damping)
        pos = spec.add_actuator(name=f"{jname}_pos", target=jname, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        pos.set_to_position(kp=config.arm_kp)
        vel = spec.add_actuator(name=f"{jname}_vel", target=jname, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        vel.set_to_velocity(kv=config.arm_kv)
    tcp = description.tcp
    site = spec.body(tcp.frame).add_site(name=EE_SITE, size=[0.01, 0.01, 0.01], rgba=[1, 1, 0, 0.5], group=4)
    if not tcp.is_native:
        site.pos = tcp.offset
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, tcp.rotation.ravel())
        site.quat = quat


def pad_geoms_of(model: mujoco.MjModel, description: RobotDescription) -> tuple[tuple[int, ...], ...]:
    """Per finger (each pad link, then each fixed jaw), the ids of its contact pads in ``model``."""
    from core.sim.collision import FINGER

    g = description.gripper
    out = []
    for link in (*g.pads, *g.fixed_pads):
        b = model.body(link).id
        out.append(tuple(i for i in range(model.ngeom) if model.geom_bodyid[i] == b and model.geom_contype[i] == FINGER))
    return tuple(out)

"""The grippers in MuJoCo, one model per ``[gripper] kind`` of a robot description (issue 21).

Each model edits the robot's parsed URDF in two places: :func:`pad_geoms` turns a finger body's
collision geometry into its contact pads (or drops it), and :data:`GRIPPERS` ``[kind]`` actuates the
finger joints. Contacts between pads and objects use the description's friction with elliptic cones
and torsional friction (``condim`` 4): the grasp holds by friction, never a weld.

* ``hinged`` (the Jaco): the two finger joints, fixed in the URDF, become actuated hinges (armature
  and damping keep the 10 g finger links stable), coupled so the gripper closes symmetrically; each
  distal tip joint becomes a hinge that flexes with its finger (``tip_coupling``, the Jaco's fingers
  are underactuated) so the tips close flat on a cuboid's faces. The finger collision meshes are
  replaced by one box per tip, fitted to the inner face of the tip mesh (a far better gripper than
  the meshes' convex hulls); the proximal finger links do not collide.
* ``parallel`` (the Panda): the URDF's prismatic fingers, each a position servo whose force limit is
  the squeeze, coupled to move as one (the URDF's ``mimic``); the URDF's collision boxes of the
  fingers are the pads.
* ``one_jaw`` (the Z1): one revolute jaw closes against a fixed one; the collision meshes of both
  jaws are the pads.
"""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np
import trimesh

from core.robots.description import Gripper
from core.sim.collision import COLLIDES


def set_damping(joint, value: float) -> None:
    """Viscous joint damping (MuJoCo 4 stores polynomial coefficients, earlier versions a scalar)."""
    if np.ndim(joint.damping):
        joint.damping = np.r_[value, np.zeros(len(joint.damping) - 1)]
    else:
        joint.damping = value


def tip_pad(mesh_file: str, thickness: float) -> tuple[np.ndarray, np.ndarray]:
    """Centre and half sizes of a Jaco finger-tip pad, in the tip link frame.

    The pad is the inner slab (``thickness`` deep) of the tip mesh's bounding box: the whole length
    (x) and width (z) of the tip, on its +y side, which faces the other finger (the URDF's finger
    frames have y pointing towards the palm centre).
    """
    lo, hi = trimesh.load(mesh_file, force="mesh").bounds
    lo = np.array([lo[0], hi[1] - thickness, lo[2]])
    return (lo + hi) / 2, (hi - lo) / 2


def _as_pad(g, name: str, gripper: Gripper, config) -> None:
    g.name = name
    g.friction = gripper.friction
    g.condim = 4
    g.solref = config.contact_solref
    g.solimp = config.pad_solimp
    g.contype, g.conaffinity = COLLIDES["finger"]


def pad_geoms(spec: mujoco.MjSpec, body, collision: list, gripper: Gripper, config, mesh_path: Callable[[str], str]) -> bool:
    """Make the collision geoms of ``body`` its pads, or drop them; False when ``body`` is no finger."""
    if gripper.kind == "hinged":
        if body.name in gripper.links:
            for g in collision:  # the proximal links only carry the tips: no contacts
                spec.delete(g)
            return True
        if body.name in gripper.pads:
            for g in collision:
                centre, half = tip_pad(mesh_path(spec.mesh(g.meshname).file), gripper.pad_thickness)
                spec.delete(g)
                pad = body.add_geom(
                    name=f"{body.name}_pad", type=mujoco.mjtGeom.mjGEOM_BOX, pos=centre, size=half,
                    friction=gripper.friction, condim=4, solref=config.contact_solref,
                    solimp=config.pad_solimp, rgba=[0.8, 0.2, 0.8, 0.4], group=3, density=0.0,
                )
                pad.contype, pad.conaffinity = COLLIDES["finger"]
            return True
        return False
    if body.name in gripper.pads or body.name in gripper.fixed_pads:
        for i, g in enumerate(collision):
            _as_pad(g, f"{body.name}_pad{i}", gripper, config)
            g.group = 3
        return True
    return False


def _hinged(spec: mujoco.MjSpec, gripper: Gripper, config) -> None:
    for jname, link in zip(gripper.joints, gripper.links):
        spec.body(link).add_joint(
            name=jname, type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1],
            range=[config.finger_open, config.finger_closed],
            armature=config.finger_armature,
        )
        set_damping(spec.joint(jname), config.finger_damping)
        _servo(spec, jname, config)
    # Each tip flexes with its finger (the Jaco's fingers are underactuated): the tip turns
    # ``tip_coupling`` times the proximal angle, so it closes flat on a cuboid face.
    for tip_joint, tip, joint in zip(gripper.tip_joints, gripper.pads, gripper.joints):
        spec.body(tip).add_joint(
            name=tip_joint, type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1], range=[0.0, 2.0],
            armature=config.finger_armature,
        )
        set_damping(spec.joint(tip_joint), config.finger_damping)
        eq = spec.add_equality(
            name=f"{tip_joint}_coupling", type=mujoco.mjtEq.mjEQ_JOINT, name1=tip_joint, name2=joint, solref=[0.005, 1.0],
        )
        data = np.zeros(len(eq.data))
        data[:2] = 0.0, config.tip_coupling  # polycoef: q_tip = tip_coupling * q_finger
        eq.data = data
    _couple(spec, gripper)


def _servo(spec: mujoco.MjSpec, jname: str, config) -> None:
    act = spec.add_actuator(name=f"{jname}_servo", target=jname, trntype=mujoco.mjtTrn.mjTRN_JOINT)
    act.set_to_position(kp=config.finger_kp)
    act.forcelimited = True
    act.forcerange = [-config.finger_force, config.finger_force]


def _couple(spec: mujoco.MjSpec, gripper: Gripper) -> None:
    # The two fingers move as one (a symmetric gripper): without the coupling the pinched cuboid and
    # both force-saturated fingers could drift sideways together under any lateral load.
    spec.add_equality(
        name="finger_coupling", type=mujoco.mjtEq.mjEQ_JOINT, name1=gripper.joints[1], name2=gripper.joints[0],
        solref=[0.005, 1.0],  # default data: polycoef (0, 1, 0, 0, 0), q_2 = q_1
    )


def _actuated(spec: mujoco.MjSpec, gripper: Gripper, config) -> None:
    """The URDF's own finger joints (prismatic or revolute), each a force-limited position servo."""
    lo, hi = sorted((config.finger_open, config.finger_closed))
    for jname in gripper.joints:
        joint = spec.joint(jname)
        joint.range = [lo, hi]
        joint.armature = config.finger_armature
        set_damping(joint, config.finger_damping)
        _servo(spec, jname, config)
    if len(gripper.joints) == 2:
        _couple(spec, gripper)


GRIPPERS: dict[str, Callable[[mujoco.MjSpec, Gripper, object], None]] = {
    "hinged": _hinged,
    "parallel": _actuated,
    "one_jaw": _actuated,
}
"""Per ``[gripper] kind``: actuate the finger joints of the parsed URDF."""

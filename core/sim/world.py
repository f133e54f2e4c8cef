"""The assistive scene as a MuJoCo world (thesis §6.2, Fig. 6.1), built in code.

The Jaco comes from the same ``kinova_description/robots/kinova.urdf`` of example-robot-data that the
controller's Pinocchio model reads: its ``.dae`` meshes are converted once into the cache
(:mod:`core.sim.meshes`), the URDF is parsed by :func:`mujoco.MjSpec.from_string` and then edited:

* the two finger joints, fixed in the URDF, become actuated hinges (armature and damping keep the
  10 g finger links stable), coupled so the gripper closes symmetrically; each distal tip joint
  becomes a hinge that flexes with its finger (``SimConfig.tip_coupling``, the Jaco's fingers are
  underactuated) so the tips close flat on a cuboid's faces;
* the finger collision meshes are replaced by one box per finger tip, fitted to the inner face of the
  tip mesh (a far better gripper than the meshes' convex hulls); the proximal finger links do not
  collide;
* arm links collide with the manipulated objects only, never with each other or the table;
* each arm joint gets a position servo and a velocity servo (``tau = kp (q_ref - q) + kv (qdot_ref -
  qdot)``) so the arm tracks the integrated controller velocities; every robot body is gravity
  compensated.

The table, walls and seat are static boxes from the scene, the cuboids are free bodies resting on the
table and the regions are visual only (mocap bodies, so they can move: the scene is reactive).

World frame: origin at the robot base on the table top, z up (``scenes/assistive.toml``).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import mujoco
import numpy as np
import trimesh

from core.scene import Scene
from core.scene.packing import initial_layout
from core.sim.meshes import converted_meshes, robot_urdf

ARM_JOINTS = tuple(f"j2s6s200_joint_{i}" for i in range(1, 7))
FINGER_LINKS = ("j2s6s200_link_finger_1", "j2s6s200_link_finger_2")
FINGER_TIPS = ("j2s6s200_link_finger_tip_1", "j2s6s200_link_finger_tip_2")
FINGER_JOINTS = ("j2s6s200_joint_finger_1", "j2s6s200_joint_finger_2")
TIP_JOINTS = ("j2s6s200_joint_finger_tip_1", "j2s6s200_joint_finger_tip_2")
ROBOT_ROOT = "base"
HAND_LINK = "j2s6s200_link_6"
EE_BODY = "j2s6s200_end_effector"
EE_SITE = "end_effector"

# Collision groups (contype / conaffinity bits).
STATIC, OBJECT, ARM, FINGER = 1, 2, 4, 8
_COLLIDES = {  # name: (contype, conaffinity)
    "static": (STATIC, OBJECT | FINGER),
    "object": (OBJECT, STATIC | OBJECT | ARM | FINGER),
    "arm": (ARM, OBJECT),
    "finger": (FINGER, STATIC | OBJECT),
}


@dataclass(frozen=True)
class SimConfig:
    """Physics and servo parameters of the simulated Jaco and cuboids.

    Joint-space servos: ``tau = arm_kp (q_ref - q) + arm_kv (qdot_ref - qdot)`` (torque limited by the
    URDF efforts). Contacts between fingers and cuboids use elliptic friction cones with torsional
    friction (``condim`` 4) so a closed gripper holds a cuboid through every move of Fig. 3.5.
    """

    timestep: float = 0.0025
    control_period: float = 0.005
    """Controller sampling time (Table 6.3)."""
    arm_kp: float = 3000.0
    arm_kv: float = 100.0
    arm_armature: float = 0.05
    arm_damping: float = 0.5
    max_lead: float | None = None
    """Largest servo set-point lead |q_ref - q| (rad) kept between control periods; None: unbounded
    integration of the commanded velocities."""
    finger_kp: float = 4.0
    finger_force: float = 1.5
    """Finger actuator torque limit (N m): sets the squeeze of a closed gripper."""
    finger_armature: float = 0.002
    finger_damping: float = 0.05
    finger_open: float = 0.0
    finger_closed: float = 1.51
    tip_coupling: float = 0.6
    """Tip flexion per radian of finger closing (the underactuated distal joint)."""
    pad_thickness: float = 0.006
    """Depth of the box fitted to the inner face of each finger tip (m)."""
    finger_friction: tuple[float, float, float] = (1.5, 0.02, 0.001)
    object_friction: tuple[float, float, float] = (1.0, 0.01, 0.0005)
    object_mass: float = 0.15
    contact_solref: tuple[float, float] = (0.005, 1.0)
    pad_solimp: tuple[float, float, float, float, float] = (0.9, 0.95, 0.001, 0.5, 2.0)
    impratio: float = 10.0
    sleep: bool = True
    """Let bodies at rest (the cuboids on the table) sleep: MuJoCo skips them until touched."""
    noslip_iterations: int = 5
    """MuJoCo's no-slip solver passes: removes the creep of soft frictional contacts in a grasp."""


def _quat_yaw(yaw: float) -> np.ndarray:
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


def _rgba(colour: str, alpha: float = 1.0) -> list[float]:
    return [int(colour[i : i + 2], 16) / 255.0 for i in (1, 3, 5)] + [alpha]


def _urdf_spec() -> tuple[mujoco.MjSpec, str]:
    """Parse the Jaco URDF with its mesh paths pointing at the converted ``.obj`` cache."""
    mesh_dir = converted_meshes()
    text = robot_urdf().read_text()
    text = re.sub(r"package://[^\"]*/meshes/([\w\-]+)\.dae", r"\1.obj", text)
    compiler = f'<mujoco><compiler meshdir="{mesh_dir}" discardvisual="false" fusestatic="false"/></mujoco>'
    text = re.sub(r"(<robot\b[^>]*>)", r"\1" + compiler, text, count=1)
    return mujoco.MjSpec.from_string(text), str(mesh_dir)


def _set_damping(joint, value: float) -> None:
    """Viscous joint damping (MuJoCo 4 stores polynomial coefficients, earlier versions a scalar)."""
    if np.ndim(joint.damping):
        joint.damping = np.r_[value, np.zeros(len(joint.damping) - 1)]
    else:
        joint.damping = value


def _tip_pad(mesh_file: str, thickness: float) -> tuple[np.ndarray, np.ndarray]:
    """Centre and half sizes of a finger-tip pad, in the tip link frame.

    The pad is the inner slab (``thickness`` deep) of the tip mesh's bounding box: the whole length
    (x) and width (z) of the tip, on its +y side, which faces the other finger (the URDF's finger
    frames have y pointing towards the palm centre).
    """
    lo, hi = trimesh.load(mesh_file, force="mesh").bounds
    lo = np.array([lo[0], hi[1] - thickness, lo[2]])
    return (lo + hi) / 2, (hi - lo) / 2


def build_spec(scene: Scene, config: SimConfig = SimConfig()) -> mujoco.MjSpec:
    """The whole MuJoCo model of ``scene`` as an editable :class:`mujoco.MjSpec`."""
    if not scene.has_geometry:
        raise ValueError(f"scene {scene.name!r} has no geometry ([robot], [table], location centres): cannot simulate it")
    spec, mesh_dir = _urdf_spec()
    spec.modelname = f"taskrelax_{scene.name}"
    opt = spec.option
    opt.timestep = config.timestep
    opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    opt.impratio = config.impratio
    opt.noslip_iterations = config.noslip_iterations
    if config.sleep and hasattr(mujoco.mjtEnableBit, "mjENBL_SLEEP"):  # MuJoCo >= 3.4
        opt.enableflags |= mujoco.mjtEnableBit.mjENBL_SLEEP
    spec.visual.global_.offwidth = 1280
    spec.visual.global_.offheight = 960

    _edit_robot(spec, scene, config, mesh_dir)
    _add_environment(spec, scene, config)
    _add_objects(spec, scene, config)
    _add_regions(spec, scene)
    return spec


def _edit_robot(spec: mujoco.MjSpec, scene: Scene, config: SimConfig, mesh_dir: str) -> None:
    root = spec.body(ROBOT_ROOT)
    root.pos = scene.robot.base
    root.quat = _quat_yaw(scene.robot.yaw)
    for body in spec.bodies:
        if body.name == "world":
            continue
        body.gravcomp = 1.0
        collision = [g for g in body.geoms if g.contype or g.conaffinity]
        if body.name in FINGER_LINKS:
            for g in collision:  # the proximal links only carry the tips: no contacts
                spec.delete(g)
        elif body.name in FINGER_TIPS:
            for g in collision:
                centre, half = _tip_pad(f"{mesh_dir}/{spec.mesh(g.meshname).file}", config.pad_thickness)
                spec.delete(g)
                pad = body.add_geom(
                    name=f"{body.name}_pad", type=mujoco.mjtGeom.mjGEOM_BOX, pos=centre, size=half,
                    friction=config.finger_friction, condim=4, solref=config.contact_solref,
                    solimp=config.pad_solimp, rgba=[0.8, 0.2, 0.8, 0.4], group=3, density=0.0,
                )
                pad.contype, pad.conaffinity = _COLLIDES["finger"]
        else:
            for g in collision:
                g.contype, g.conaffinity = _COLLIDES["arm"]
                g.group = 3
    for jname, link in zip(FINGER_JOINTS, FINGER_LINKS):
        spec.body(link).add_joint(
            name=jname, type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1],
            range=[config.finger_open, config.finger_closed],
            armature=config.finger_armature,
        )
        _set_damping(spec.joint(jname), config.finger_damping)
        act = spec.add_actuator(name=f"{jname}_servo", target=jname, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_position(kp=config.finger_kp)
        act.forcelimited = True
        act.forcerange = [-config.finger_force, config.finger_force]
    # Each tip flexes with its finger (the Jaco's fingers are underactuated): the tip turns
    # ``tip_coupling`` times the proximal angle, so it closes flat on a cuboid face.
    for tip_joint, tip, joint in zip(TIP_JOINTS, FINGER_TIPS, FINGER_JOINTS):
        spec.body(tip).add_joint(
            name=tip_joint, type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1], range=[0.0, 2.0],
            armature=config.finger_armature,
        )
        _set_damping(spec.joint(tip_joint), config.finger_damping)
        eq = spec.add_equality(
            name=f"{tip_joint}_coupling", type=mujoco.mjtEq.mjEQ_JOINT, name1=tip_joint, name2=joint, solref=[0.005, 1.0],
        )
        data = np.zeros(len(eq.data))
        data[:2] = 0.0, config.tip_coupling  # polycoef: q_tip = tip_coupling * q_finger
        eq.data = data
    # The two fingers move as one (a symmetric gripper): without the coupling the pinched cuboid and
    # both torque-saturated fingers could drift sideways together under any lateral load.
    spec.add_equality(
        name="finger_coupling", type=mujoco.mjtEq.mjEQ_JOINT, name1=FINGER_JOINTS[1], name2=FINGER_JOINTS[0],
        solref=[0.005, 1.0],  # default data: polycoef (0, 1, 0, 0, 0), q_2 = q_1
    )
    for jname in ARM_JOINTS:
        joint = spec.joint(jname)
        joint.armature = config.arm_armature
        _set_damping(joint, config.arm_damping)
        pos = spec.add_actuator(name=f"{jname}_pos", target=jname, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        pos.set_to_position(kp=config.arm_kp)
        vel = spec.add_actuator(name=f"{jname}_vel", target=jname, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        vel.set_to_velocity(kv=config.arm_kv)
    spec.body(EE_BODY).add_site(name=EE_SITE, size=[0.01, 0.01, 0.01], rgba=[1, 1, 0, 0.5], group=4)


def _static_box(spec: mujoco.MjSpec, name: str, center, size, colour: str, collide: bool, config: SimConfig):
    g = spec.worldbody.add_geom(
        name=name, type=mujoco.mjtGeom.mjGEOM_BOX, pos=center, size=np.asarray(size) / 2, rgba=_rgba(colour),
        friction=config.object_friction,
    )
    g.contype, g.conaffinity = _COLLIDES["static"] if collide else (0, 0)
    return g


def _add_environment(spec: mujoco.MjSpec, scene: Scene, config: SimConfig) -> None:
    wb = spec.worldbody
    wb.add_light(name="sun", pos=[0.2, 0.0, 2.5], dir=[0, 0, -1], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL, diffuse=[0.7, 0.7, 0.7])
    wb.add_light(name="fill", pos=[1.5, 1.5, 1.5], dir=[-1, -1, -1], diffuse=[0.3, 0.3, 0.3])
    _static_box(spec, "table", scene.table.center, scene.table.size, scene.table.colour, True, config)
    for wall in scene.walls:
        _static_box(spec, wall.name, wall.center, wall.size, wall.colour, True, config)
    for part in scene.seat:
        _static_box(spec, part.name, part.center, part.size, part.colour, False, config)


def _add_objects(spec: mujoco.MjSpec, scene: Scene, config: SimConfig) -> None:
    half = scene.object_size / 2
    layout = initial_layout(scene)
    for obj in scene.objects:
        c = layout[obj.name]
        body = spec.worldbody.add_body(name=obj.name, pos=[c[0], c[1], scene.table_top + half])
        body.add_freejoint(name=f"{obj.name}_free")
        g = body.add_geom(
            name=f"{obj.name}_box", type=mujoco.mjtGeom.mjGEOM_BOX, size=[half] * 3, rgba=_rgba(obj.colour),
            mass=config.object_mass, friction=config.object_friction, condim=4, solref=config.contact_solref,
        )
        g.contype, g.conaffinity = _COLLIDES["object"]


def _add_regions(spec: mujoco.MjSpec, scene: Scene) -> None:
    z = scene.table_top + 0.0006
    for loc in scene.locations:
        body = spec.worldbody.add_body(name=f"region_{loc.name}", pos=[loc.center[0], loc.center[1], z], mocap=True)
        if scene.region_shape == "square":
            side = scene.side_of(loc.name)
            kind, size = mujoco.mjtGeom.mjGEOM_BOX, [side / 2, side / 2, 0.0005]
        else:
            kind, size = mujoco.mjtGeom.mjGEOM_CYLINDER, [scene.radius_of(loc.name), 0.0005, 0]
        g = body.add_geom(name=f"region_{loc.name}_area", type=kind, size=size, rgba=_rgba(loc.colour, 0.6))
        g.contype = g.conaffinity = 0


@dataclass
class BodyPose:
    """World pose of one body: position and quaternion (w, x, y, z)."""

    position: np.ndarray
    quaternion: np.ndarray


SLEEP_CONTACT = 1e-3
"""How near (m) the table top the lowest corner of a sleeping cuboid must be to count as touching it."""


@dataclass
class _Ids:
    arm_qpos: np.ndarray
    arm_dof: np.ndarray
    finger_qpos: np.ndarray
    arm_pos_act: np.ndarray
    arm_vel_act: np.ndarray
    finger_act: np.ndarray
    object_qpos: dict
    object_dof: dict
    object_body: dict
    object_geom: dict
    region_mocap: dict
    finger_geoms: tuple
    ee_site: int
    table_geom: int
    hand_body: int


class SimWorld:
    """The simulated assistive scene: the Jaco, the cuboids and the (movable) regions.

    >>> world = SimWorld(load_scene("assistive"))        # doctest: +SKIP
    >>> world.control_step(qdot)                          # one 5 ms period tracking qdot
    >>> world.object_pose("meat")                         # (position, quaternion wxyz)
    """

    def __init__(self, scene: Scene, config: SimConfig = SimConfig()):
        self.scene = scene
        self.config = config
        self.spec = build_spec(scene, config)
        self.model = self.spec.compile()
        self.data = mujoco.MjData(self.model)
        m = self.model
        if abs(config.control_period / config.timestep - round(config.control_period / config.timestep)) > 1e-9:
            raise ValueError("SimConfig.control_period must be a multiple of SimConfig.timestep")
        self.substeps = int(round(config.control_period / config.timestep))

        def jid(n):
            return m.joint(n).id

        self._ids = _Ids(
            arm_qpos=np.array([m.jnt_qposadr[jid(n)] for n in ARM_JOINTS]),
            arm_dof=np.array([m.jnt_dofadr[jid(n)] for n in ARM_JOINTS]),
            finger_qpos=np.array([m.jnt_qposadr[jid(n)] for n in FINGER_JOINTS]),
            arm_pos_act=np.array([m.actuator(f"{n}_pos").id for n in ARM_JOINTS]),
            arm_vel_act=np.array([m.actuator(f"{n}_vel").id for n in ARM_JOINTS]),
            finger_act=np.array([m.actuator(f"{n}_servo").id for n in FINGER_JOINTS]),
            object_qpos={o: m.jnt_qposadr[jid(f"{o}_free")] for o in scene.object_names},
            object_dof={o: m.jnt_dofadr[jid(f"{o}_free")] for o in scene.object_names},
            object_body={o: m.body(o).id for o in scene.object_names},
            object_geom={o: m.geom(f"{o}_box").id for o in scene.object_names},
            region_mocap={loc.name: m.body_mocapid[m.body(f"region_{loc.name}").id] for loc in scene.locations},
            finger_geoms=tuple((m.geom(f"{tip}_pad").id,) for tip in FINGER_TIPS),
            ee_site=m.site(EE_SITE).id,
            table_geom=m.geom("table").id,
            hand_body=m.body(HAND_LINK).id,
        )
        self.region_centers: dict[str, np.ndarray] = {}
        self.reset()

    # ---- state -----------------------------------------------------------------------------------
    def reset(self, q: np.ndarray | None = None) -> None:
        """Back to the start: arm at ``q`` (default: the scene's home), fingers open, objects at
        their initial locations, regions at the scene's centres, time 0."""
        mujoco.mj_resetData(self.model, self.data)
        q0 = np.asarray(self.scene.robot.home if q is None else q, dtype=float)
        self.data.qpos[self._ids.arm_qpos] = q0
        self._q_ref = q0.copy()
        self._gripper_closed = False
        layout = initial_layout(self.scene)  # several objects in one location stand apart (core.scene.packing)
        for name in self.scene.object_names:
            c = layout[name]
            self.move_object(name, [c[0], c[1], self.scene.table_top + self.scene.object_size / 2])
        self.region_centers = {loc.name: np.array(loc.center, dtype=float) for loc in self.scene.locations}
        for name, c in self.region_centers.items():
            self._place_region(name, c)
        self._apply_controls(np.zeros(6))
        mujoco.mj_forward(self.model, self.data)

    @property
    def time(self) -> float:
        """Simulated seconds since the last reset."""
        return float(self.data.time)

    @property
    def q(self) -> np.ndarray:
        """The six arm joint angles (radians, URDF convention)."""
        return self.data.qpos[self._ids.arm_qpos].copy()

    @property
    def qdot(self) -> np.ndarray:
        return self.data.qvel[self._ids.arm_dof].copy()

    @property
    def q_ref(self) -> np.ndarray:
        """The servo set point (integrated controller velocities)."""
        return self._q_ref.copy()

    @property
    def finger_angles(self) -> np.ndarray:
        return self.data.qpos[self._ids.finger_qpos].copy()

    @property
    def gripper_closed(self) -> bool:
        return self._gripper_closed

    # ---- commands --------------------------------------------------------------------------------
    def _apply_controls(self, qdot_ref: np.ndarray) -> None:
        ctrl = self.data.ctrl
        ctrl[self._ids.arm_pos_act] = self._q_ref
        ctrl[self._ids.arm_vel_act] = qdot_ref
        target = self.config.finger_closed if self._gripper_closed else self.config.finger_open
        ctrl[self._ids.finger_act] = target

    def set_arm_target(self, q: np.ndarray, qdot: np.ndarray | None = None) -> None:
        """Servo the arm to joint angles ``q`` (and feed-forward velocity ``qdot``)."""
        self._q_ref = np.asarray(q, dtype=float).copy()
        self._apply_controls(np.zeros(6) if qdot is None else np.asarray(qdot, dtype=float))

    def set_gripper(self, closed: bool) -> None:
        """Close (grasp) or open (place) both fingers; they stop on contact with a cuboid."""
        self._gripper_closed = bool(closed)
        self._apply_controls(self.data.ctrl[self._ids.arm_vel_act].copy())

    def step(self, n: int = 1) -> None:
        """Advance the physics by ``n`` MuJoCo time steps, servos holding their set points."""
        mujoco.mj_step(self.model, self.data, nstep=int(n))

    def control_step(self, qdot: np.ndarray) -> None:
        """One control period (5 ms): ``q_ref += qdot * dt`` and the servos track it (Table 6.3)."""
        qdot = np.asarray(qdot, dtype=float)
        dt = self.config.control_period
        q_ref = self._q_ref + qdot * dt
        lead = self.config.max_lead
        if lead is not None:
            q = self.data.qpos[self._ids.arm_qpos]
            q_ref = np.clip(q_ref, q + qdot * dt - lead, q + qdot * dt + lead)
        self._q_ref = q_ref
        self._apply_controls(qdot)
        mujoco.mj_step(self.model, self.data, nstep=self.substeps)

    def hold(self, seconds: float) -> None:
        """Let time pass with the arm servoed at its current set point (e.g. while fingers move)."""
        self._apply_controls(np.zeros(6))
        self.step(max(1, int(round(seconds / self.config.timestep))))

    def sync_reference(self) -> None:
        """Reset the servo set point to the measured joint angles (drops accumulated lag)."""
        self._q_ref = self.q
        self._apply_controls(np.zeros(6))

    # ---- objects and regions --------------------------------------------------------------------
    def object_pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """World position and quaternion (w, x, y, z) of cuboid ``name``."""
        a = self._ids.object_qpos[self._check_object(name)]
        return self.data.qpos[a : a + 3].copy(), self.data.qpos[a + 3 : a + 7].copy()

    def object_poses(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Every cuboid's (position, quaternion wxyz)."""
        qpos = self.data.qpos
        return {name: (qpos[a : a + 3].copy(), qpos[a + 3 : a + 7].copy()) for name, a in self._ids.object_qpos.items()}

    def object_transforms(self) -> dict[str, np.ndarray]:
        """Every cuboid's 4x4 world pose (of its geometric centre)."""
        qpos = self.data.qpos
        out = {}
        R = np.empty(9)
        for name, a in self._ids.object_qpos.items():
            T = np.eye(4)
            mujoco.mju_quat2Mat(R, qpos[a + 3 : a + 7])
            T[:3, :3] = R.reshape(3, 3)
            T[:3, 3] = qpos[a : a + 3]
            out[name] = T
        return out

    def object_rotation(self, name: str) -> np.ndarray:
        """3x3 world rotation of cuboid ``name``."""
        a = self._ids.object_qpos[self._check_object(name)]
        R = np.empty(9)
        mujoco.mju_quat2Mat(R, self.data.qpos[a + 3 : a + 7])
        return R.reshape(3, 3)

    def move_object(self, name: str, position, quaternion=None) -> None:
        """Put cuboid ``name`` at ``position`` (at rest): for a user dragging it, or a test nudging it."""
        a = self._ids.object_qpos[self._check_object(name)]
        d = self._ids.object_dof[name]
        self.data.qpos[a : a + 3] = np.asarray(position, dtype=float)
        if quaternion is not None:
            quat = np.asarray(quaternion, dtype=float)
            self.data.qpos[a + 3 : a + 7] = quat / np.linalg.norm(quat)
        elif not np.any(self.data.qpos[a + 3 : a + 7]):
            self.data.qpos[a + 3 : a + 7] = [1, 0, 0, 0]
        self.data.qvel[d : d + 6] = 0.0
        mujoco.mj_forward(self.model, self.data)

    def object_speed(self, name: str) -> float:
        """Linear speed (m/s) of cuboid ``name``."""
        d = self._ids.object_dof[self._check_object(name)]
        return float(np.linalg.norm(self.data.qvel[d : d + 3]))

    def move_region(self, name: str, center) -> None:
        """Move region ``name`` (its centre on the table, x y [z]); the controller reads it each step."""
        if name not in self.region_centers:
            raise KeyError(f"no region {name!r}; valid: {', '.join(self.region_centers)}")
        c = np.asarray(center, dtype=float)
        c = np.array([c[0], c[1], self.scene.table_top])
        self.region_centers[name] = c
        self._place_region(name, c)

    def _place_region(self, name: str, c: np.ndarray) -> None:
        self.data.mocap_pos[self._ids.region_mocap[name]] = [c[0], c[1], self.scene.table_top + 0.0006]

    def _check_object(self, name: str) -> str:
        if name not in self._ids.object_qpos:
            raise KeyError(f"no object {name!r}; valid: {', '.join(self.scene.object_names)}")
        return name

    # ---- contacts ---------------------------------------------------------------------------------
    def _partners(self, geom: int) -> np.ndarray:
        """Geoms in contact with ``geom`` now."""
        pairs = self.data.contact.geom
        if len(pairs) == 0:
            return pairs[:0, 0]
        return np.concatenate([pairs[pairs[:, 0] == geom, 1], pairs[pairs[:, 1] == geom, 0]])

    def finger_contacts(self, name: str) -> tuple[bool, bool]:
        """Whether each finger tip touches cuboid ``name``."""
        partners = set(self._partners(self._ids.object_geom[self._check_object(name)]).tolist())
        return tuple(any(p in partners for p in pads) for pads in self._ids.finger_geoms)

    def on_table(self, name: str) -> bool:
        """Whether cuboid ``name`` touches the table top. MuJoCo skips a sleeping body's collisions, so
        a cuboid asleep (at rest, see ``SimConfig.sleep``) lists no contact: it counts as on the table
        when its lowest corner is within ``SLEEP_CONTACT`` of the table top."""
        geom = self._ids.object_geom[self._check_object(name)]
        if not self.data.body_awake[self._ids.object_body[name]]:
            half = self.model.geom_size[geom]
            lowest = self.data.geom_xpos[geom][2] - float(np.abs(self.data.geom_xmat[geom].reshape(3, 3)[2]) @ half)
            return bool(abs(lowest - self.scene.table_top) <= SLEEP_CONTACT)
        return bool(np.any(self._partners(geom) == self._ids.table_geom))

    def is_grasped(self, name: str) -> bool:
        """Both fingers touch cuboid ``name`` (a two-finger grasp)."""
        return all(self.finger_contacts(name))

    def released(self, name: str, opening: float) -> bool:
        """The open fingers have let go of cuboid ``name``: neither touches it, it rests on the table and
        both finger joints are within ``opening`` (rad) of fully open."""
        open_ = float(np.max(np.abs(self.finger_angles - self.config.finger_open))) <= opening
        return open_ and not any(self.finger_contacts(name)) and self.on_table(name)

    # ---- end-effector and drawing -----------------------------------------------------------------
    def ee_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Position and 3x3 rotation of the URDF ``j2s6s200_end_effector`` frame."""
        s = self._ids.ee_site
        return self.data.site_xpos[s].copy(), self.data.site_xmat[s].reshape(3, 3).copy()

    def hand_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Position and 3x3 rotation of the hand link (``j2s6s200_link_6``)."""
        b = self._ids.hand_body
        return self.data.xpos[b].copy(), self.data.xmat[b].reshape(3, 3).copy()

    def body_poses(self) -> dict[str, BodyPose]:
        """World pose of every body (robot links, cuboids, regions) by name, for drawing."""
        m, d = self.model, self.data
        return {m.body(i).name: BodyPose(d.xpos[i].copy(), d.xquat[i].copy()) for i in range(1, m.nbody)}

    def snapshot(self) -> dict:
        """A plain-data view of the world now: time, q, fingers, object poses, region centres."""
        return {
            "time": self.time,
            "q": self.q,
            "fingers": self.finger_angles,
            "objects": self.object_poses(),
            "regions": {k: v.copy() for k, v in self.region_centers.items()},
        }

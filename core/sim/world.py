"""The assistive scene as a MuJoCo world (thesis §6.2, Fig. 6.1), built in code.

The arm is the scene's robot model (``[robot] model``, its description in ``core/robots/``), built
by :mod:`core.sim.robot` from the same URDF of example-robot-data that the controller's Pinocchio
model reads, its gripper by :mod:`core.sim.grippers`.

The table, walls and seat are static boxes from the scene, the cuboids are free bodies resting on the
table and the regions are visual only (mocap bodies, so they can move: the scene is reactive).

World frame: origin at the robot base on the table top, z up (``scenes/assistive.toml``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import mujoco
import numpy as np

from core.robots import describe
from core.robots.fit import fit_scene
from core.robots.jaco import JACO
from core.scene import Scene
from core.scene.packing import initial_layout
from core.sim.collision import ARM, COLLIDES, FINGER, OBJECT, STATIC  # noqa: F401 (ARM, FINGER: re-exported)
from core.sim.objects import add_objects, lowest_point, object_geom_name
from core.sim.objects import rgba as _rgba
from core.sim.robot import EE_SITE, edit_robot, pad_geoms_of, robot_spec

_COLLIDES = COLLIDES
ARM_JOINTS = JACO.arm_joints
"""The Jaco's (tests and older callers); a world reads its own robot's description."""
FINGER_JOINTS = JACO.gripper.joints


@dataclass(frozen=True)
class SimConfig:
    """Physics and servo parameters of the simulated arm and cuboids.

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
    finger_kp: float | None = None
    """The gripper's servo gain; None: the robot description's (so for every finger_* field)."""
    finger_force: float | None = None
    """Finger actuator force limit (N m or N): sets the squeeze of a closed gripper."""
    finger_armature: float | None = None
    finger_damping: float | None = None
    finger_open: float | None = None
    finger_closed: float | None = None
    tip_coupling: float | None = None
    """Tip flexion per radian of finger closing (the Jaco's underactuated distal joint)."""
    pad_thickness: float | None = None
    """Depth of the box fitted to the inner face of each Jaco finger tip (m)."""
    finger_friction: tuple[float, float, float] | None = None
    object_friction: tuple[float, float, float] = (1.0, 0.01, 0.0005)
    object_mass: float = 0.15
    contact_solref: tuple[float, float] = (0.005, 1.0)
    pad_solimp: tuple[float, float, float, float, float] = (0.9, 0.95, 0.001, 0.5, 2.0)
    impratio: float = 10.0
    sleep: bool = True
    """Let bodies at rest (the cuboids on the table) sleep: MuJoCo skips them until touched."""
    noslip_iterations: int = 5
    """MuJoCo's no-slip solver passes: removes the creep of soft frictional contacts in a grasp."""

    def for_robot(self, model: str) -> "SimConfig":
        """This config with every gripper field left None taken from robot ``model``'s description."""
        g = describe(model).gripper
        own = {"finger_kp": g.kp, "finger_force": g.force, "finger_armature": g.armature, "finger_damping": g.damping,
               "finger_open": g.open, "finger_closed": g.closed, "tip_coupling": g.tip_coupling,
               "pad_thickness": g.pad_thickness, "finger_friction": g.friction}
        return dataclasses.replace(self, **{k: v for k, v in own.items() if getattr(self, k) is None})




def build_spec(scene: Scene, config: SimConfig = SimConfig()) -> mujoco.MjSpec:
    """The whole MuJoCo model of ``scene`` as an editable :class:`mujoco.MjSpec`."""
    if not scene.has_geometry:
        raise ValueError(f"scene {scene.name!r} has no geometry ([robot], [table], location centres): cannot simulate it")
    description = describe(scene.robot.model)
    config = config.for_robot(description.name)
    spec = robot_spec(description)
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

    edit_robot(spec, description, scene.robot.base, scene.robot.yaw, config)
    _add_environment(spec, scene, config)
    add_objects(spec, scene, config, _COLLIDES["object"])
    _add_regions(spec, scene)
    return spec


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
    """The simulated assistive scene: the scene's arm, the cuboids and the (movable) regions.

    >>> world = SimWorld(load_scene("assistive"))        # doctest: +SKIP
    >>> world.control_step(qdot)                          # one 5 ms period tracking qdot
    >>> world.object_pose("meat")                         # (position, quaternion wxyz)
    """

    def __init__(self, scene: Scene, config: SimConfig = SimConfig()):
        scene = fit_scene(scene)  # a home for an arm the scene gives none (core.robots.fit)
        self.scene = scene
        self.description = describe(scene.robot.model) if scene.robot is not None else JACO
        self.config = config = config.for_robot(self.description.name)
        self.spec = build_spec(scene, config)
        self.model = self.spec.compile()
        self.data = mujoco.MjData(self.model)
        m = self.model
        if abs(config.control_period / config.timestep - round(config.control_period / config.timestep)) > 1e-9:
            raise ValueError("SimConfig.control_period must be a multiple of SimConfig.timestep")
        self.substeps = int(round(config.control_period / config.timestep))

        def jid(n):
            return m.joint(n).id

        d = self.description
        ARM_JOINTS, FINGER_JOINTS = d.arm_joints, d.gripper.joints  # noqa: N806 (this world's robot)
        self.dof = d.dof
        self._zeros = np.zeros(d.dof)
        g = d.gripper
        self._release_unit = g.release_unit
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
            object_geom={o: m.geom(object_geom_name(o)).id for o in scene.object_names},
            region_mocap={loc.name: m.body_mocapid[m.body(f"region_{loc.name}").id] for loc in scene.locations},
            finger_geoms=pad_geoms_of(m, d),
            ee_site=m.site(EE_SITE).id,
            table_geom=m.geom("table").id,
            hand_body=m.body(d.hand).id,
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
        self.data.qpos[self._ids.finger_qpos] = self.config.finger_open
        self._q_ref = q0.copy()
        self._gripper_closed = False
        layout = initial_layout(self.scene)  # several objects in one location stand apart (core.scene.packing)
        for name in self.scene.object_names:
            c = layout[name]
            self.move_object(name, [c[0], c[1], self.scene.table_top + self.scene.object(name).height / 2])
        self.region_centers = {loc.name: np.array(loc.center, dtype=float) for loc in self.scene.locations}
        for name, c in self.region_centers.items():
            self._place_region(name, c)
        self._apply_controls(self._zeros)
        mujoco.mj_forward(self.model, self.data)

    @property
    def time(self) -> float:
        """Simulated seconds since the last reset."""
        return float(self.data.time)

    @property
    def q(self) -> np.ndarray:
        """The arm joint angles (radians, URDF convention)."""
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
        self._apply_controls(self._zeros if qdot is None else np.asarray(qdot, dtype=float))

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
        self._apply_controls(self._zeros)
        self.step(max(1, int(round(seconds / self.config.timestep))))

    def sync_reference(self) -> None:
        """Reset the servo set point to the measured joint angles (drops accumulated lag)."""
        self._q_ref = self.q
        self._apply_controls(self._zeros)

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
            return bool(abs(self.lowest_point(name) - self.scene.table_top) <= SLEEP_CONTACT)
        return bool(np.any(self._partners(geom) == self._ids.table_geom))

    def lowest_point(self, name: str) -> float:
        """Height of the lowest point of object ``name`` now (a box's lowest corner, a cylinder's rim,
        a mesh's lowest vertex: :func:`core.sim.objects.lowest_point`)."""
        geom = self._ids.object_geom[self._check_object(name)]
        return lowest_point(self.model, self.data, geom, self._ids.object_body[name], self.scene.object(name).geometry)

    def is_grasped(self, name: str) -> bool:
        """Both fingers touch cuboid ``name`` (a two-finger grasp)."""
        return all(self.finger_contacts(name))

    def released(self, name: str, opening: float) -> bool:
        """The open fingers have let go of cuboid ``name``: neither touches it, it rests on the table and
        both finger joints are within ``opening`` of fully open (radians of a Jaco finger; other grippers
        scale it by their description's ``release_unit``)."""
        open_ = float(np.max(np.abs(self.finger_angles - self.config.finger_open))) <= opening * self._release_unit
        return open_ and not any(self.finger_contacts(name)) and self.on_table(name)

    # ---- end-effector and drawing -----------------------------------------------------------------
    def ee_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Position and 3x3 rotation of the TCP (the description's, x approach, y closing)."""
        s = self._ids.ee_site
        return self.data.site_xpos[s].copy(), self.data.site_xmat[s].reshape(3, 3).copy()

    def hand_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Position and 3x3 rotation of the description's hand link."""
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

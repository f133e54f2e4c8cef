"""A robot as data: one TOML description per arm in ``core/robots/descriptions/`` (issue 21).

A description names everything of an arm that the rest of taskrelax needs: the URDF inside the
installed ``example-robot-data`` package, the links placed and drawn (``root``, ``hand``), the arm
joints, the TCP frame with its approach and closing axes, the gripper (its joints, their kind, open
and closed values, stroke, force, the links that carry the contact pads), the home configuration
(absent: found by inverse kinematics, see :func:`core.robots.home.home_by_ik`), the acceleration
bound, the robot-axis cylinder radius and the posture objective's weight. Velocity and position
limits come from the URDF. No module but a description names a link or a joint: the kinematics
(:class:`core.robots.arm.Arm`), the MuJoCo builder (:mod:`core.sim.robot`, :mod:`core.sim.grippers`),
the reach check, the studio and the trace read it.

>>> describe("panda").gripper.stroke
0.08
"""

from __future__ import annotations

import importlib.metadata
import tomllib
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np

DESCRIPTIONS = Path(__file__).resolve().parent / "descriptions"
AXES = {"x": 0, "y": 1, "z": 2}


class RobotModelError(RuntimeError):
    """The robot description cannot be found or loaded; the message says how to fix it."""


@dataclass(frozen=True)
class Tcp:
    """The tool centre point: a URDF frame, the axis pointing from the wrist to the fingertips
    (``approach``) and the one the fingers close along (``closing``), as 0, 1, 2 for x, y, z."""

    frame: str
    approach: int
    closing: int
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Where the TCP is in the URDF frame (m): the point the controller steers, between the pads."""

    @property
    def rotation(self) -> np.ndarray:
        """Rotation from the taskrelax TCP frame (x approach, y closing, z = x cross y) to the URDF frame."""
        R = np.zeros((3, 3))
        R[self.approach, 0] = 1.0
        R[self.closing, 1] = 1.0
        R[:, 2] = np.cross(R[:, 0], R[:, 1])
        return R

    @property
    def is_native(self) -> bool:
        """The URDF frame already is taskrelax's TCP (x approach, y closing, no offset)."""
        return self.approach == 0 and self.closing == 1 and not any(self.offset)


@dataclass(frozen=True)
class Gripper:
    """The gripper: ``kind`` picks its MuJoCo model (:data:`core.sim.grippers.GRIPPERS`)."""

    kind: str
    joints: tuple[str, ...]
    links: tuple[str, ...]
    pads: tuple[str, ...]
    open: float
    closed: float
    stroke: float
    force: float
    kp: float
    armature: float
    damping: float
    friction: tuple[float, float, float]
    reach: float
    band: float
    tip_joints: tuple[str, ...] = ()
    tip_coupling: float = 0.0
    pad_thickness: float = 0.0
    fixed_pads: tuple[str, ...] = ()
    """Links whose collision geometry is a jaw that does not move (a one-jaw gripper's stator)."""
    release_unit: float = 1.0
    """Finger travel per radian of a Jaco finger: scales ``ExecutionConfig.release_opening``."""


@dataclass(frozen=True)
class RobotDescription:
    """One arm, as read from ``descriptions/<name>.toml``."""

    name: str
    label: str
    urdf: str
    root: str
    hand: str
    arm_joints: tuple[str, ...]
    tcp: Tcp
    gripper: Gripper
    acceleration: float
    axis_radius: float
    posture_weight: float
    gain: float = 100.0
    """The controller gain eta of every objective (Table 6.3's 100 for the Jaco; ControllerParams.gain None)."""
    posture_gain: float = 1.0
    home: tuple[float, ...] | None = None
    source: str = ""

    @property
    def dof(self) -> int:
        return len(self.arm_joints)

    def urdf_path(self) -> Path:
        """The URDF inside the installed ``example-robot-data`` distribution."""
        return find_in_package(self.urdf)

    def takes(self, width: float) -> bool:
        """Whether the open gripper takes an object ``width`` (m) across."""
        return width < self.gripper.stroke


def robot_names() -> tuple[str, ...]:
    """Every described arm, by name."""
    return tuple(sorted(p.stem for p in DESCRIPTIONS.glob("*.toml")))


@cache
def find_in_package(relative: str) -> Path:
    """Path of ``relative`` (e.g. ``panda_description/urdf/panda.urdf``) inside example-robot-data."""
    try:
        files = importlib.metadata.files("example-robot-data") or []
    except importlib.metadata.PackageNotFoundError:
        raise RobotModelError("example-robot-data is not installed: pip install example-robot-data") from None
    for f in files:
        if str(f).replace("\\", "/").endswith(relative):
            return Path(f.locate()).resolve()
    raise RobotModelError(f"example-robot-data is installed but has no {relative}; reinstall it")


@cache
def describe(name: str) -> RobotDescription:
    """The description of arm ``name`` (one of :func:`robot_names`)."""
    path = DESCRIPTIONS / f"{name}.toml"
    if not path.is_file():
        raise RobotModelError(f"unknown robot {name!r}; valid: {', '.join(robot_names())}")
    data = tomllib.loads(path.read_text())
    try:
        g, t = data["gripper"], data["tcp"]
        gripper = Gripper(
            kind=g["kind"], joints=tuple(g["joints"]), links=tuple(g["links"]), pads=tuple(g["pads"]),
            open=float(g["open"]), closed=float(g["closed"]), stroke=float(g["stroke"]), force=float(g["force"]),
            kp=float(g["kp"]), armature=float(g["armature"]), damping=float(g["damping"]),
            friction=tuple(float(x) for x in g["friction"]), reach=float(g["reach"]), band=float(g["band"]),
            tip_joints=tuple(g.get("tip_joints", ())), tip_coupling=float(g.get("tip_coupling", 0.0)),
            pad_thickness=float(g.get("pad_thickness", 0.0)), fixed_pads=tuple(g.get("fixed_pads", ())),
            release_unit=float(g.get("release_unit", 1.0)),
        )
        home = data.get("home")
        return RobotDescription(
            name=data["name"], label=data["label"], urdf=data["urdf"], root=data["root"], hand=data["hand"],
            arm_joints=tuple(data["arm_joints"]), tcp=Tcp(t["frame"], AXES[t["approach"]], AXES[t["closing"]],
                                                                  tuple(float(x) for x in t.get("offset", (0.0, 0.0, 0.0)))),
            gripper=gripper, acceleration=float(data["acceleration"]), axis_radius=float(data["axis_radius"]),
            posture_weight=float(data.get("posture_weight", 0.0)), posture_gain=float(data.get("posture_gain", 1.0)),
            gain=float(data.get("gain", 100.0)),
            home=None if home is None else tuple(float(x) for x in home), source=str(path),
        )
    except KeyError as e:
        raise RobotModelError(f"{path}: missing key {e.args[0]!r}") from None

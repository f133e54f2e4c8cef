"""What a scene must know of its arm, read from the robot descriptions' data (``core/robots/
descriptions/*.toml``) without the kinematics: the known models, their joint count, their gripper's
stroke (a scene whose objects the gripper cannot take is refused at load, issue 21)."""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from functools import cache
from pathlib import Path

from core.scene.shapes import GripperLimits

DESCRIPTIONS = Path(__file__).resolve().parents[1] / "robots" / "descriptions"


@dataclass(frozen=True)
class ArmData:
    name: str
    label: str
    dof: int
    stroke: float
    limits: GripperLimits
    """What the gripper takes of an object of any shape (issue 20): ``[gripper] opening`` (the open
    pads' gap; the stroke when absent), ``pad_below``, ``max_mass`` (unchecked when absent)."""


def arm_names() -> tuple[str, ...]:
    return tuple(sorted(p.stem for p in DESCRIPTIONS.glob("*.toml")))


@cache
def arm_data(name: str) -> ArmData | None:
    """The arm ``name``'s label, joint count and stroke; None for an unknown name."""
    path = DESCRIPTIONS / f"{name}.toml"
    if not path.is_file():
        return None
    d = tomllib.loads(path.read_text())
    g = d["gripper"]
    stroke = float(g["stroke"])
    limits = GripperLimits(float(g.get("opening", stroke)), pad_below=_maybe(g.get("pad_below")), max_mass=_maybe(g.get("max_mass")))
    return ArmData(name, d["label"], len(d["arm_joints"]), stroke, limits)


def _maybe(x) -> float | None:
    return None if x is None else float(x)


def stroke_refusal(arm: ArmData, widths: dict[str, float]) -> str | None:
    """Why the gripper of ``arm`` cannot take the objects of ``widths`` (name: width across, m), or None."""
    wide = [f"{name!r} ({w * 1000:.0f} mm)" for name, w in widths.items() if w >= arm.stroke]
    if not wide:
        return None
    return (f"the {arm.label} gripper's stroke is {arm.stroke * 1000:.0f} mm: it cannot take object"
            f"{'s' if len(wide) > 1 else ''} {', '.join(wide)}; make object_size smaller than the stroke or choose another robot")


JACO_GRIPPER = arm_data("kinova").limits
"""The Kinova Jaco 2's two fingers (``j2s6s200``): pads 0.114 m apart open in the MuJoCo model, reaching
9.8 mm below the end-effector (``core/robots/descriptions/kinova.toml``)."""

"""The constraint primitives of a replayed instant, rebuilt from what the trace recorded.

A trace holds, per 5 ms sample, the signed distance of every *active* constraint under its label
(``table``, ``cylinder:salad``, ``guard:book``, ``robot_axis``, ``line:meat``, ``approach_cone``,
...), and in its metadata the geometry that does not move (the environment planes, the robot base,
the z-axis cylinder's radius, the objects' cylinder radius, the line-cone limit). From the labels
active at a sample and the recorded object poses, :func:`recorded_constraints` builds the same
``core.control.constraints`` objects the controller built (planes eq. 4.8, object cylinders eqs.
4.9-4.10, the held-object guards, the robot z-axis cylinder eq. 4.11, the centre line eq. 4.12, the
line-cone), so :class:`studio.primitives.PrimitiveView` draws a replay exactly as a live run. The
region of interest (§5.4) comes from the trace's own event (:class:`core.execution.timeline.Timeline`).
"""

from __future__ import annotations

import math

import numpy as np

from core.control.constraints import (
    ApproachCone,
    CentreLine,
    HeldObjectGuard,
    ObjectCylinders,
    PlaneKeepOut,
    RobotAxisCylinder,
)
from core.control.params import ConstraintParams
from core.execution.timeline import TimelineState
from core.scene.packing import guard_radius

CP = ConstraintParams()


def _rotation_z(wxyz) -> np.ndarray:
    w, x, y, z = (float(v) for v in wxyz)
    return np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])


def object_base(state: TimelineState, name: str, side: float) -> np.ndarray:
    """The base centre of object ``name``: its centre minus half a side along its own z axis."""
    pos, wxyz = state.objects[name]
    return np.asarray(pos, dtype=float) - _rotation_z(wxyz) * side / 2.0


def recorded_constraints(meta: dict, state: TimelineState) -> tuple:
    """The constraints active at ``state`` (those with a recorded distance), as constraint objects."""
    labels = set(state.distances)
    if not labels:
        return ()
    radius = float(meta.get("object_radius", 0.08 * math.sqrt(2) / 2))
    side = radius * math.sqrt(2.0)
    out: list = []
    planes = [(name, np.asarray(p[:3], dtype=float), float(p[3])) for name, p in (meta.get("planes") or {}).items() if name in labels]
    if planes:
        out.append(PlaneKeepOut("W(pi_1..3)", planes, CP.env_eta, CP.env_safe))
    for prefix, build in (("cylinder:", _cylinders), ("guard:", _guards)):
        names = [o for o in state.objects if f"{prefix}{o}" in labels]
        if names:
            out.append(build(names, np.array([object_base(state, o, side) for o in names]), radius, side))
    if "robot_axis" in labels and meta.get("robot_base") is not None:
        out.append(RobotAxisCylinder(np.asarray(meta["robot_base"], dtype=float), float(meta.get("axis_radius", CP.axis_radius)), CP.axis_eta))
    for o in state.objects:
        if f"line:{o}" in labels:
            out.append(CentreLine(object_base(state, o, side), gain=CP.line_gain, object_name=o))
    if "approach_cone" in labels:
        out.append(ApproachCone(float(meta.get("cone_limit", CP.cone_angle)), CP.cone_eta, safe=CP.cone_safe))
    return tuple(out)


def _cylinders(names, bases, radius, side):
    return ObjectCylinders(names, bases, radius, CP.object_cut_height, CP.object_eta_line, CP.object_eta_plane)


def _guards(names, bases, radius, side):
    return HeldObjectGuard(names, bases, guard_radius(side, side, CP.guard_margin), side + side / 2.0 + CP.guard_margin,
                           CP.guard_slope, CP.guard_eta, CP.guard_eta)

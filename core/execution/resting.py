"""Where an object rests, read from MuJoCo (thesis §3.3.2's object locations, observed): upright
within :data:`UPRIGHT_TOLERANCE`, its base within :data:`RESTING_TOLERANCE` of the table top, its whole
footprint inside a region. The executor and the task loop observe the abstract state with it."""

from __future__ import annotations

import math

import numpy as np

from core.scene import Scene
from core.sim.world import SimWorld

UPRIGHT_TOLERANCE = math.radians(10.0)
"""A placed cuboid must stand within 10° of upright to count as in a region."""
RESTING_TOLERANCE = 0.01
"""A placed cuboid's base must be within 1 cm of the table top to count as in a region."""


def tilt(rotation: np.ndarray) -> float:
    """Angle (rad) between a cuboid's up axis and the vertical."""
    return math.acos(max(-1.0, min(1.0, float(rotation[2, 2]))))


def region_of(scene: Scene, world: SimWorld, name: str) -> str | None:
    """The location whose region holds cuboid ``name`` resting upright on the table, or None.

    The whole footprint (the four bottom corners) must lie in the region (the location's own square
    side L or circle radius R of §6.3.1, around the region's *current* centre; the outline of a
    box, cylinder or mesh's footprint, :meth:`core.scene.shapes.ObjectShape.footprint`), the base within
    :data:`RESTING_TOLERANCE` of the table top and the cuboid within :data:`UPRIGHT_TOLERANCE` of
    upright. A region may hold several objects (its capacity is the planner's business).
    """
    pos, _ = world.object_pose(name)
    R = world.object_rotation(name)
    obj = scene.object(name)
    half = obj.height / 2.0
    if tilt(R) > UPRIGHT_TOLERANCE:
        return None
    base = pos - R[:, 2] * half
    if abs(base[2] - scene.table_top) > RESTING_TOLERANCE:
        return None
    if obj.shape is None:  # the cube's four bottom corners
        corners = np.array([base + R[:, 0] * sx * half + R[:, 1] * sy * half for sx in (-1, 1) for sy in (-1, 1)])
    else:  # the footprint's outline at the base (a box's corners, a cylinder's rim, a mesh's hull)
        corners = base + obj.shape.footprint() @ R[:, :2].T
    for loc, centre in world.region_centers.items():
        d = corners[:, :2] - centre[:2]
        inside = (
            np.all(np.abs(d) <= scene.side_of(loc) / 2.0)
            if scene.region_shape == "square"
            else np.all(np.hypot(d[:, 0], d[:, 1]) <= scene.radius_of(loc))
        )
        if inside:
            return loc
    return None

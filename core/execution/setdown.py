"""Where a person may set an object down (issue 19): not onto another object, not into a region that
already holds its capacity. A scripted :class:`~core.execution.taskloop.Disturbance` that would do
either is skipped (MuJoCo would fling interpenetrating cuboids apart; people respect a full region
as the robot does)."""

from __future__ import annotations

import numpy as np

from core.execution.resting import region_of

__all__ = ["full_at", "standing_at"]


def full_at(scene, world, point: np.ndarray, moved: str) -> str | None:
    """Why a region that ``point`` lies in cannot take ``moved`` by hand: it already holds its
    capacity, or None."""
    for loc, centre in world.region_centers.items():
        d = np.asarray(point[:2], dtype=float) - centre[:2]
        inside = (float(np.max(np.abs(d))) <= scene.side_of(loc) / 2.0 if scene.region_shape == "square"
                  else float(np.hypot(*d)) <= scene.radius_of(loc))
        if not inside:
            continue
        there = [n for n in scene.object_names if n != moved and region_of(scene, world, n) == loc]
        if len(there) >= scene.capacity_of(loc):
            return f"{loc} holds its {scene.capacity_of(loc)} ({', '.join(there)})"
    return None


def standing_at(scene, world, held: str | None, point: np.ndarray, moved: str) -> str | None:
    """The object (not ``moved``; the ``held`` one only while it is lower than the two heights over the
    table) whose footprint an object set down at ``point`` would overlap (centres closer than the sum
    of their footprint circumradii, l sqrt 2 for two cubes: issue 20), or None."""
    for name in scene.object_names:
        if name == moved:
            continue
        reach = scene.footprint_radius(moved) + scene.footprint_radius(name)
        centre = world.object_pose(name)[0]
        if name == held and centre[2] > scene.table_top + scene.object_height(name) + scene.object_height(moved):
            continue  # carried high enough to pass over it (lower, it would land on it)
        if float(np.linalg.norm(centre[:2] - point[:2])) < reach:
            return name
    return None

"""A region's room from where the objects really lie (issue 19; thesis §7.2).

A capacity is a count, but whether another object fits depends on where the ones there lie: a
single object in the middle of a tray of two leaves no room. :func:`observed_room` computes, from
the observed object centres, for every region whose geometry holds less than its count, a
:class:`RoomTable`: the resting objects whose guard reaches into its relaxed target (its
*blockers*), and for every subset of them that stays where it was seen, how many objects the robot
may still put down there (:func:`core.scene.packing.room`, with the separation, inset and target
shape the landing uses, :mod:`core.control.landing`). The planning abstraction plans with these
(:class:`core.planning.abstraction.Abstraction`): a blocker that the plan moves no longer blocks,
and an object the robot puts down lands in a slot that keeps the rest of the room.

A region with nothing in or beside it gets no table, nor one of capacity 1 whose geometry holds its
object whatever lies beside: the abstraction then counts its capacity, as before.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from itertools import combinations

import numpy as np

from core.scene.packing import RoomGeometry, half_diagonal, initial_layout, reaching, room

__all__ = ["RoomTable", "observed_room", "room_geometry", "start_room"]


@dataclass(frozen=True)
class RoomTable:
    """What a region takes while some of the objects seen in or beside it stay: ``free[S]`` is how many
    objects the robot may put down in ``location`` while the blockers ``S`` (a frozenset) lie where
    they were seen and the others have gone (at most ``capacity`` minus the blockers of ``S`` inside)."""

    location: str
    capacity: int
    blockers: tuple[str, ...]
    """Resting objects whose guard reaches into the target, as seen."""
    home: dict[str, str]
    """Where each blocker lies: its location, or ``loose``."""
    inside: frozenset[str]
    """The blockers whose centre lies in the region."""
    free: dict[frozenset, int] = field(repr=False)
    why: str = ""
    """Why the room lacks, in words: "the tray has room for 0 more: the apple lies in its middle"."""

    @property
    def now(self) -> int:
        """How many more it takes as seen (every blocker where it lies)."""
        return self.free[frozenset(self.blockers)]


def room_geometry(scene) -> RoomGeometry:
    """The landing's geometry for the scene's objects (one cube side today; footprint radius l sqrt(2)/2)."""
    return RoomGeometry(half_diagonal(scene.object_size))


def _target(scene, location: str) -> tuple[str, np.ndarray, float]:
    shape = scene.region_shape
    size = scene.target_side_of(location) if shape == "square" else scene.target_radius_of(location)
    return shape, np.asarray(scene.location(location).center, dtype=float), size


def observed_room(scene, centres: dict[str, np.ndarray], placement: dict[str, str | None],
                  geometry: RoomGeometry | None = None) -> dict[str, RoomTable]:
    """The room tables, from the resting objects' observed ``centres`` (``{object: (x, y[, z])}``, the
    held one left out) and where the task loop sees each (``placement``: a location, ``loose`` or
    None for held): of every shared region (capacity > 1) that holds objects or has one beside it,
    and of every region of capacity 1 whose geometry a neighbour cuts below its count. A table whose
    room is the count (``why`` empty) still tells the planner which objects lie where they were seen:
    an object put down beside them found its spot with them there
    (:meth:`core.planning.abstraction.Abstraction.may_grasp`)."""
    geometry = geometry or room_geometry(scene)
    names = [n for n in scene.object_names if n in centres and placement.get(n) is not None]
    if not names or not scene.has_geometry:
        return {}
    pts = np.array([np.asarray(centres[n], dtype=float)[:2] for n in names])
    radius = half_diagonal(scene.object_size)
    out: dict[str, RoomTable] = {}
    for loc in scene.locations:
        shape, c, size = _target(scene, loc.name)
        inside = [n for n in names if placement.get(n) == loc.name]
        near = reaching(shape, c, size, pts, geometry.clearance(radius))
        blockers = tuple(n for n, hit in zip(names, near) if hit or n in inside)
        if loc.capacity <= 1 and not [b for b in blockers if b not in inside]:
            continue  # one object per region, nothing beside: the count says it all
        free = {}
        for k in range(len(blockers) + 1):
            for subset in combinations(blockers, k):
                fixed = [pts[names.index(b)] for b in subset]
                there = sum(1 for b in subset if b in inside)
                limit = loc.capacity - there
                free[frozenset(subset)] = room(shape, c, size, fixed, [radius] * len(fixed), geometry, limit) if limit > 0 else 0
        lacks = not all(v == loc.capacity - sum(1 for b in s if b in inside) for s, v in free.items())
        if not blockers or (not lacks and loc.capacity <= 1):
            continue
        table = RoomTable(loc.name, loc.capacity, blockers, {b: placement[b] for b in blockers}, frozenset(inside), free)
        out[loc.name] = dataclasses.replace(table, why=describe(scene, table, centres) if lacks else "")
    return out


def describe(scene, table: RoomTable, centres: dict[str, np.ndarray]) -> str:
    """Why ``table``'s region lacks room, in words, naming where its blockers lie."""
    loc = table.location
    shape, c, size = _target(scene, loc)
    half = size / 2.0 if shape == "square" else size
    parts = []
    for b in table.blockers:
        d = np.asarray(centres[b], dtype=float)[:2] - c[:2]
        off = float(np.max(np.abs(d))) if shape == "square" else float(np.hypot(*d))
        if b not in table.inside:
            where = f"stands beside it ({table.home[b]})"
        elif off <= half / 3.0:
            where = "lies in its middle"
        else:
            where = f"lies {off * 1000:.0f} mm off its centre"
        parts.append(f"the {b} {where}")
    return f"the {loc} has room for {table.now} more (capacity {table.capacity}): " + ", ".join(parts)


def start_room(scene) -> dict[str, RoomTable]:
    """The regions' room at the start, from where the objects start (:func:`core.scene.packing.initial_layout`:
    their ``position`` or the layout the simulation builds)."""
    if not scene.has_geometry:
        return {}
    return observed_room(scene, initial_layout(scene), scene.initial_placement)

"""The manipulation abstraction R = (V, E, L) of thesis §3.3.2 (Figs. 3.2-3.3).

A node is ``(action, ee, held, placement)``: the motion primitive (GRASP, PLACE, HOLD, MOVE), the
end-effector location, the held object (None) and the location of every object in scene order, a
held object being at ``inter``. The location graph is a star: every location is adjacent to itself
and to ``inter`` (§3.3.2: "it can either stay at the same location or be held to loc_inter"). The six
edge rules are :meth:`Abstraction.successors`; edges have unit weight (§3.4).

This module is the plain, readable definition: the exhaustive reference search and the plan
validation use it. The fast search in :mod:`core.product` implements the same graph on integers.
"""

from __future__ import annotations

from enum import Enum
from math import perm
from typing import Iterable, NamedTuple

from core.scene import INTER, Scene


class Motion(str, Enum):
    """The motion primitives M (§3.3.2) and the motion graph of Fig. 3.2."""

    MOVE = "move"
    GRASP = "grasp"
    HOLD = "hold"
    PLACE = "place"


MOTION_GRAPH: dict[Motion, tuple[Motion, ...]] = {
    Motion.MOVE: (Motion.MOVE, Motion.GRASP),
    Motion.GRASP: (Motion.HOLD,),
    Motion.HOLD: (Motion.HOLD, Motion.PLACE),
    Motion.PLACE: (Motion.MOVE,),
}
"""Allowed successions of motion primitives (Fig. 3.2)."""


class Node(NamedTuple):
    """An abstraction node v = (alpha, loc, o, o_L)."""

    action: Motion
    ee: str
    held: str | None
    placement: tuple[str, ...]
    """Location of each object, in the scene's object order (``inter`` for the held object)."""

    def where(self, objects: Iterable[str]) -> dict[str, str]:
        """The placement as ``{object: location}``."""
        return dict(zip(objects, self.placement))

    def __str__(self) -> str:
        held = self.held or "-"
        return f"{self.action.value.upper()}(ee={self.ee}, held={held}, [{', '.join(self.placement)}])"


class PlacementError(ValueError):
    """A placement override that is not a valid placement of the scene's objects."""


class Abstraction:
    """The abstraction of a scene: objects, locations (plus ``inter``), labels, edge rules."""

    def __init__(self, scene: Scene):
        self.scene = scene
        self.objects: tuple[str, ...] = scene.object_names
        self.locations: tuple[str, ...] = scene.location_names
        self.all_locations: tuple[str, ...] = (*self.locations, INTER)
        self.label_of: dict[str, str | None] = {loc.name: loc.label for loc in scene.locations}
        self.label_of[INTER] = None
        self._index = {o: i for i, o in enumerate(self.objects)}

    # ---- location graph (Fig. 3.3) ----
    def adjacent(self, loc: str) -> tuple[str, ...]:
        """Neighbours of ``loc`` in the star location graph, ``loc`` itself included."""
        if loc == INTER:
            return self.all_locations
        return (loc, INTER)

    # ---- nodes ----
    def placement(self, placement: dict[str, str] | None = None) -> tuple[str, ...]:
        """A validated placement tuple: the scene's initial one, or ``placement`` (every object on a
        distinct location of the scene)."""
        if placement is None:
            return tuple(o.initial for o in self.scene.objects)
        if not isinstance(placement, dict):
            raise PlacementError(f"a placement is a dict {{object: location}}, not {type(placement).__name__}")
        unknown = sorted(set(placement) - set(self.objects))
        if unknown:
            raise PlacementError(f"placement names unknown object(s) {', '.join(unknown)}; valid: {', '.join(self.objects)}")
        missing = [o for o in self.objects if o not in placement]
        if missing:
            raise PlacementError(f"placement misses object(s) {', '.join(missing)}")
        seen: dict[str, str] = {}
        for o in self.objects:
            loc = placement[o]
            if loc not in self.label_of or loc == INTER:
                raise PlacementError(f"{o} at unknown location {loc!r}; valid: {', '.join(self.locations)}")
            if loc in seen:
                raise PlacementError(f"{o} and {seen[loc]} are both at {loc} (one object per location)")
            seen[loc] = o
        return tuple(placement[o] for o in self.objects)

    def initial_node(self, placement: dict[str, str] | None = None) -> Node:
        """v0: the empty end-effector at ``inter`` (MOVE), objects at their (initial) locations."""
        return Node(Motion.MOVE, INTER, None, self.placement(placement))

    # ---- edge rules 1-6 (§3.3.2) ----
    def successors(self, v: Node) -> list[Node]:
        """The nodes v' with (v, v') in E, by rules 1-6 of §3.3.2."""
        a, loc, held, pl = v
        out: list[Node] = []
        if a is Motion.GRASP:
            # rule 1: grasp the object at the end-effector location; it goes to inter (the gripper)
            if loc in pl:
                i = pl.index(loc)
                out.append(Node(Motion.HOLD, loc, self.objects[i], pl[:i] + (INTER,) + pl[i + 1 :]))
        elif a is Motion.HOLD:
            # rule 2: hold to an adjacent location
            out.extend(Node(Motion.HOLD, l2, held, pl) for l2 in self.adjacent(loc))
            # rule 3: place at the current location of interest
            if loc != INTER:
                out.append(Node(Motion.PLACE, loc, held, pl))
        elif a is Motion.PLACE:
            # rule 4: the location must be free of other objects; the held object lands there
            if loc not in pl:
                i = self._index[held]
                out.append(Node(Motion.MOVE, loc, None, pl[:i] + (loc,) + pl[i + 1 :]))
        else:
            # rule 5: move the empty end-effector to an adjacent location
            out.extend(Node(Motion.MOVE, l2, None, pl) for l2 in self.adjacent(loc))
            # rule 6: grasp at a location of interest
            if loc != INTER:
                out.append(Node(Motion.GRASP, loc, None, pl))
        return out

    def is_edge(self, v: Node, w: Node) -> bool:
        return w in self.successors(v)

    # ---- labelling (§3.3.4) ----
    def true_propositions(self, v: Node, propositions: Iterable[str] | None = None) -> frozenset[str]:
        """Pi(L(v)): the propositions ``o.l`` with label(location of o) == l; a held object (at
        ``inter``) makes all its propositions false. Restricted to ``propositions`` if given."""
        true = {f"{o}.{self.label_of[loc]}" for o, loc in zip(self.objects, v.placement) if loc != INTER}
        if propositions is not None:
            true &= set(propositions)
        return frozenset(true)

    # ---- size ----
    def node_count(self) -> int:
        """Number of nodes reachable from v0 (closed form, checked against BFS in the tests).

        With m locations and n < m objects every placement is reachable: MOVE nodes at m+1 and
        GRASP nodes at m end-effector locations over P(m, n) placements, HOLD (m+1) and PLACE (m)
        nodes over n * P(m, n-1) placements with one object held.
        """
        m, n = len(self.locations), len(self.objects)
        if n >= m:
            return self.bfs_node_count()
        return (2 * m + 1) * (perm(m, n) + n * perm(m, n - 1))

    def bfs_node_count(self, limit: int | None = None) -> int:
        """Number of nodes reachable from v0 by breadth-first search (up to ``limit``)."""
        start = self.initial_node()
        seen = {start}
        frontier = [start]
        while frontier:
            nxt = []
            for v in frontier:
                for w in self.successors(v):
                    if w not in seen:
                        seen.add(w)
                        nxt.append(w)
            if limit is not None and len(seen) > limit:
                return len(seen)
            frontier = nxt
        return len(seen)

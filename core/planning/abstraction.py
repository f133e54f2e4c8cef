"""The manipulation abstraction R = (V, E, L) of thesis §3.3.2 (Figs. 3.2-3.3).

A node is ``(action, ee, held, placement)``: the motion primitive (GRASP, PLACE, HOLD, MOVE), the
end-effector location, the held object (None) and the location of every object in scene order, a
held object being at ``inter``. The location graph is a star: every location is adjacent to itself
and to ``inter`` (§3.3.2: "it can either stay at the same location or be held to loc_inter"). The six
edge rules are :meth:`Abstraction.successors`; edges have unit weight (§3.4).

Planning from an observed state (a replan) may start anywhere: an object may be in the gripper
(the start node is then a HOLD node at the gripper's location) and an object may lie *loose*,
outside every region (knocked off, put down by a person between regions). A loose object sits at a
location of its own, ``loose:<object>``, unlabelled (its propositions are all false there) and
adjacent to ``inter`` like every location: it can be grasped from there, never placed into. The
abstraction has such a location only for the objects that are loose when it is built.

This module is the plain, readable definition: the exhaustive reference search and the plan
validation use it. The fast search in :mod:`core.planning.product` implements the same graph on integers.
"""

from __future__ import annotations

from enum import Enum
from math import comb
from typing import Iterable, NamedTuple

from core.scene import INTER, Scene
from core.scene.room import RoomTable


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


def placements(capacities: list[int], n: int) -> int:
    """Ways to put ``n`` distinct objects into locations of the given capacities (objects sharing a
    location are not ordered: a placement maps each object to a location). With every capacity 1
    it is P(m, n) = m! / (m - n)!; this is how the abstraction counts its states."""
    ways = [1] + [0] * n  # ways[k]: k objects placed in the locations seen so far
    for cap in capacities:
        nxt = [0] * (n + 1)
        for k, w in enumerate(ways):
            if w:
                for j in range(0, min(cap, n - k) + 1):
                    nxt[k + j] += w * comb(n - k, j)
        ways = nxt
    return ways[n]


class PlacementError(ValueError):
    """A placement override that is not a valid placement of the scene's objects."""


LOOSE = "loose"
"""The placement value of an object resting outside every region."""


def loose_location(obj: str) -> str:
    """The location of its own that a loose object occupies in the abstraction."""
    return f"{LOOSE}:{obj}"


def is_loose_location(loc: str) -> bool:
    return loc.startswith(LOOSE + ":")


def resting_location(location: str, obj: str) -> str:
    """The location of its own that an object lying where it was seen in ``location`` occupies while
    a region's room depends on it (issue 19): labelled like ``location``, grasped from there, never
    placed into; once grasped, the object is wherever the plan puts it."""
    return f"{location}@{obj}"


class Abstraction:
    """The abstraction of a scene: objects, locations (plus ``inter``), labels, edge rules."""

    def __init__(self, scene: Scene, loose: Iterable[str] = (), room: dict[str, RoomTable] | None = None):
        self.scene = scene
        self.objects: tuple[str, ...] = scene.object_names
        unknown = sorted(set(loose) - set(self.objects))
        if unknown:
            raise PlacementError(f"loose object(s) {', '.join(unknown)} not in the scene; valid: {', '.join(self.objects)}")
        self.loose: tuple[str, ...] = tuple(o for o in self.objects if o in set(loose))
        self.placeable: frozenset[str] = frozenset(scene.location_names)
        """Locations an object may be placed into (the scene's regions, not the loose ones)."""
        self.capacity: dict[str, int] = {loc.name: loc.capacity for loc in scene.locations}
        """How many objects each location holds at once (§7.2; loose locations hold their object)."""
        self.capacity.update({loose_location(o): 1 for o in self.loose})
        self.label_of: dict[str, str | None] = {loc.name: loc.label for loc in scene.locations}
        self.label_of.update({loose_location(o): None for o in self.loose})
        self.room: dict[str, RoomTable] = dict(room or {})
        """Per location, the room its geometry leaves (:func:`core.scene.room.observed_room`; none: its capacity)."""
        self.resting: dict[str, str] = {}
        """Object -> its resting location (:func:`resting_location`) while a region's room depends on it."""
        for table in self.room.values():
            for b, home in table.home.items():
                if b in self.objects and home in scene.location_names and b not in self.loose:
                    self.resting.setdefault(b, resting_location(home, b))
        self.site: dict[str, str] = {r: r.split("@", 1)[0] for r in self.resting.values()}
        """Resting location -> the region it lies in (where the gripper grasps it)."""
        for r, home in self.site.items():
            self.capacity[r] = 1
            self.label_of[r] = self.label_of[home]
        self.locations: tuple[str, ...] = (*scene.location_names, *(loose_location(o) for o in self.loose),
                                           *self.site)
        self.all_locations: tuple[str, ...] = (*self.locations, INTER)
        self.label_of[INTER] = None
        self._index = {o: i for i, o in enumerate(self.objects)}
        self._pinned = {loc: [(self._index[b], self.resting.get(b, loose_location(b))) for b in t.blockers]
                        for loc, t in self.room.items()}

    @classmethod
    def for_state(cls, scene: Scene, placement: dict[str, str | None] | None,
                  room: dict[str, RoomTable] | None = None) -> "Abstraction":
        """The abstraction with a loose location for each object that ``placement`` says is loose, and
        the regions' ``room`` as seen (:func:`core.scene.room.observed_room`)."""
        loose = [o for o, loc in (placement or {}).items() if loc == LOOSE]
        return cls(scene, loose, room)

    # ---- room (issue 19) ----
    def where_of(self, loc: str) -> str:
        """The location a placement value stands for (a resting location's region)."""
        return self.site.get(loc, loc)

    def may_place(self, loc: str, pl: tuple[str, ...]) -> bool:
        """Rule 4's room test: fewer objects in ``loc`` than its capacity and, with a room table, fewer
        put down there than its geometry takes beside the blockers still lying where they were seen."""
        site = self.site
        if sum(1 for w in pl if w == loc or site.get(w) == loc) >= self.capacity[loc]:
            return False
        pinned = self._pinned.get(loc)
        if pinned is None:
            return True
        still = frozenset(self.objects[i] for i, r in pinned if pl[i] == r)
        return pl.count(loc) < self.room[loc].free[still]

    def may_grasp(self, i: int, pl: tuple[str, ...]) -> bool:
        """Rule 1's room test: object ``i`` may leave the spot where it was seen unless it blocks a
        region that already holds objects the plan put down beside it and its leaving would promise
        more room there. Those objects landed where the blocker left them room; where they lie once
        it has gone is not known to the abstraction, so the room the blocker frees cannot be counted
        on (moving it first never costs more transfers)."""
        for loc, pinned in self._pinned.items():
            if (i, pl[i]) not in pinned or self.capacity[loc] <= 1 or not pl.count(loc):
                continue
            free = self.room[loc].free
            still = frozenset(self.objects[j] for j, r in pinned if pl[j] == r)
            if free[still - {self.objects[i]}] > free[still]:
                return False
        return True

    # ---- location graph (Fig. 3.3) ----
    def adjacent(self, loc: str) -> tuple[str, ...]:
        """Neighbours of ``loc`` in the star location graph, ``loc`` itself included."""
        if loc == INTER:
            return self.all_locations
        return (loc, INTER)

    # ---- nodes ----
    def placement(self, placement: dict[str, str | None] | None = None, held: str | None = None) -> tuple[str, ...]:
        """A validated placement tuple: the scene's initial one, or ``placement`` (every object on a
        distinct location of the scene, :data:`LOOSE` for a loose object of this abstraction). The
        ``held`` object is at ``inter``; its entry may be omitted, None or ``inter``."""
        if placement is None and held is None and not self.resting:
            return tuple(o.initial for o in self.scene.objects)
        if placement is None:
            placement = {o.name: o.initial for o in self.scene.objects}
        if not isinstance(placement, dict):
            raise PlacementError(f"a placement is a dict {{object: location}}, not {type(placement).__name__}")
        unknown = sorted(set(placement) - set(self.objects))
        if unknown:
            raise PlacementError(f"placement names unknown object(s) {', '.join(unknown)}; valid: {', '.join(self.objects)}")
        if held is not None and held not in self._index:
            raise PlacementError(f"the held object {held!r} is not in the scene; valid: {', '.join(self.objects)}")
        missing = [o for o in self.objects if o not in placement and o != held]
        if missing:
            raise PlacementError(f"placement misses object(s) {', '.join(missing)}")
        seen: dict[str, str] = {}
        out = []
        for o in self.objects:
            loc = placement.get(o)
            if o == held:
                if loc not in (None, INTER):
                    raise PlacementError(f"the {o} is held, so it cannot also be at {loc}")
                out.append(INTER)
                continue
            if loc == LOOSE:
                loc = loose_location(o)
            elif o in self.resting and self.site[self.resting[o]] == loc:
                loc = self.resting[o]
            if loc is None or loc == INTER:
                raise PlacementError(f"the {o} is at {loc!r} but it is not the held object (held: {held or 'none'})")
            if loc not in self.label_of or (is_loose_location(loc) and loc != loose_location(o)):
                raise PlacementError(f"{o} at unknown location {loc!r}; valid: {', '.join(self.scene.location_names)} or {LOOSE}")
            here = seen.setdefault(self.where_of(loc), [])
            if len(here) >= self.capacity[self.where_of(loc)]:
                cap = self.capacity[self.where_of(loc)]
                if cap == 1:
                    raise PlacementError(f"{o} and {here[0]} are both at {loc} (one object per location)")
                raise PlacementError(f"{o}, {', '.join(here)} are all at {loc}, which holds {cap} objects")
            here.append(o)
            out.append(loc)
        return tuple(out)

    def initial_node(
        self, placement: dict[str, str | None] | None = None, held: str | None = None, gripper: str = INTER
    ) -> Node:
        """v0: by default the empty end-effector at ``inter`` (MOVE), objects at their initial
        locations. From an observed state: ``held`` the object in the gripper (the node is then a
        HOLD node), ``gripper`` the end-effector's location."""
        if gripper not in self.label_of:
            raise PlacementError(f"unknown gripper location {gripper!r}; valid: {', '.join(self.all_locations)}")
        pl = self.placement(placement, held)
        return Node(Motion.HOLD if held is not None else Motion.MOVE, gripper, held, pl)

    # ---- edge rules 1-6 (§3.3.2) ----
    def successors(self, v: Node) -> list[Node]:
        """The nodes v' with (v, v') in E, by rules 1-6 of §3.3.2."""
        a, loc, held, pl = v
        out: list[Node] = []
        if a is Motion.GRASP:
            # rule 1: grasp an object at the end-effector location (any of them in a shared region);
            # it goes to inter (the gripper)
            for i, where in enumerate(pl):
                if (where == loc or self.site.get(where) == loc) and (not self.room or self.may_grasp(i, pl)):
                    out.append(Node(Motion.HOLD, loc, self.objects[i], pl[:i] + (INTER,) + pl[i + 1 :]))
        elif a is Motion.HOLD:
            # rule 2: hold to an adjacent location
            out.extend(Node(Motion.HOLD, l2, held, pl) for l2 in self.adjacent(loc))
            # rule 3: place at the current location of interest (never into a loose location)
            if loc in self.placeable:
                out.append(Node(Motion.PLACE, loc, held, pl))
        elif a is Motion.PLACE:
            # rule 4: the location must have room (capacity 1: free of other objects); the held object lands there
            if (pl.count(loc) < self.capacity[loc]) if not self.site and not self.room else self.may_place(loc, pl):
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

        With room for at least one object more than there are, every placement is reachable: MOVE
        nodes at m+1 and GRASP nodes at m end-effector locations over the placements of the n
        objects (:func:`placements`; P(m, n) with one object per location), HOLD (m+1) and PLACE
        (m) nodes over n times the placements of n-1 objects with one held.
        """
        m, n = len(self.locations), len(self.objects)
        if self.loose or self.room or n > sum(self.capacity.values()) - 1:
            return self.bfs_node_count()
        caps = [self.capacity[loc] for loc in self.locations]
        return (2 * m + 1) * (placements(caps, n) + n * placements(caps, n - 1))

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

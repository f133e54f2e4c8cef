"""The abstraction as small integers for the fast search and its heuristic: objects and locations by
index, a letter as a bit set per (object, location)."""

from __future__ import annotations

from core.planning.abstraction import Abstraction, Motion, Node
from core.planning.ltl import Automaton
from core.scene import INTER


class Encoding:
    """Objects and locations as integers; letter bits per (object, location)."""

    def __init__(self, abstraction: Abstraction, automaton: Automaton):
        self.abs = abstraction
        self.aut = automaton
        self.n = len(abstraction.objects)
        self.m = len(abstraction.locations)
        self.inter = self.m
        self.loc_index = {loc: j for j, loc in enumerate(abstraction.all_locations)}
        bit = {p: 1 << i for i, p in enumerate(automaton.propositions)}
        # bits[i][j]: the letter bit of object i at location j (0 at inter or for unused labels)
        self.bits = [
            [bit.get(f"{o}.{abstraction.label_of[loc]}", 0) if loc != INTER else 0 for loc in abstraction.all_locations]
            for o in abstraction.objects
        ]

        # where the gripper grasps an object at each placement value (a resting location's region, issue 19)
        self.site = [self.loc_index[abstraction.where_of(loc)] for loc in abstraction.all_locations]
        self.rooms = bool(abstraction.site or abstraction.room)
        """Whether rule 4 asks :meth:`Abstraction.may_place` (a region's room from its geometry) or counts."""

    def may_place(self, d: int, pl: tuple[int, ...]) -> bool:
        """Rule 4 on integers (:meth:`Abstraction.may_place`)."""
        A = self.abs.all_locations
        return self.abs.may_place(A[d], tuple(A[j] for j in pl))

    def may_grasp(self, i: int, pl: tuple[int, ...]) -> bool:
        """Rule 1's room test on integers (:meth:`Abstraction.may_grasp`)."""
        A = self.abs.all_locations
        return self.abs.may_grasp(i, tuple(A[j] for j in pl))

    def letter(self, pl: tuple[int, ...]) -> int:
        b = self.bits
        x = 0
        for i, j in enumerate(pl):
            x |= b[i][j]
        return x

    def node(self, action: Motion, ee: int, held: int | None, pl: tuple[int, ...]) -> Node:
        A = self.abs.all_locations
        return Node(action, A[ee], None if held is None else self.abs.objects[held], tuple(A[j] for j in pl))

"""The fast lasso search's lower bounds (:mod:`core.planning.lasso`): exact distances in a relaxation of
the product that keeps the automaton state and the letter and forgets which location of a label an
object is in.

The relaxed abstraction merges the locations by *class*: a label that some proposition of the formula
names is a class, every other location (other labels, loose spots) is the class ``other``, and
``inter`` is its own class. Only the objects the formula names are tracked (their class), and the
gripper holds nothing, one of them, or "another object". Its edges are the six rules of §3.3.2 on
classes, a place allowed while the tracked objects in the class are fewer than its locations hold (a
grasp or place of an untracked object is allowed at any class). Every
product edge maps onto a relaxed edge of the same unit cost and the same letter, so relaxed distances
are admissible and consistent lower bounds of product distances:

* :meth:`Relaxation.lasso_bound`: for each relaxed node, the cheapest relaxed lasso completion,
  ``min over accepting a of d(r, a) + cycle(a)``, with ``cycle(a)`` the shortest relaxed closed walk
  through ``a`` (for the first :data:`GIRTHS` of them; 1 beyond; 0 when ``a`` can rest: a self-loop node whose state returns on its own letter);
* :meth:`Relaxation.distance_to`: for one relaxed node, every relaxed node's distance to it (the
  bound of the cycle back to an anchor).
"""

from __future__ import annotations

from collections import deque

from core.planning.abstraction import Abstraction
from core.planning.omega import BuchiAutomaton
from core.scene import INTER

MOVE, GRASP, HOLD, PLACE = 0, 1, 2, 3
"""Integer motion primitives of the lasso search (Fig. 3.2)."""
INF = 1 << 30
GIRTHS = 64
"""Accepting relaxed nodes whose shortest relaxed cycle is computed exactly (one backward search
each, reused by the cycle searches); beyond them the bound takes 1, still a lower bound."""


class Relaxation:
    """The relaxed product reachable from the relaxed images of the start nodes (see module doc)."""

    def __init__(self, abstraction: Abstraction, automaton: BuchiAutomaton, starts: list[tuple]):
        self.aut = automaton
        props = automaton.propositions
        labels = {p.split(".", 1)[1] for p in props}
        tracked = [o for o in abstraction.objects if any(p.split(".", 1)[0] == o for p in props)]
        self.tracked = tuple(abstraction.objects.index(o) for o in tracked)
        self.other_object = len(tracked)
        names = sorted(labels) + ["other", INTER]
        self.inter = len(names) - 1
        other = len(names) - 2
        self.class_of = [names.index(abstraction.label_of[loc]) if abstraction.label_of[loc] in labels else other
                         for loc in abstraction.locations] + [self.inter]
        self.placeable = {self.class_of[j] for j, loc in enumerate(abstraction.locations) if loc in abstraction.placeable}
        self.room = [0] * len(names)
        """How many objects a class holds (the capacities of its placeable locations summed)."""
        for j, loc in enumerate(abstraction.locations):
            if loc in abstraction.placeable:
                self.room[self.class_of[j]] += abstraction.capacity[loc]
        self.classes = sorted(set(self.class_of))
        bit = {p: 1 << i for i, p in enumerate(props)}
        self.bits = [[bit.get(f"{o}.{names[c]}", 0) for c in range(len(names))] for o in tracked]
        self.untracked = len(abstraction.objects) > len(tracked)
        self._letters: dict[tuple, int] = {}
        self.nodes: dict[tuple, int] = {}
        self.succ: list[list[int]] = []
        self.keys: list[tuple] = []
        self._build([self.image(s) for s in starts])
        self._to: dict[int, list[int]] = {}
        self._pred: list[list[int]] | None = None
        self.bound: list[int] | None = None

    # ---- mapping ----
    def image(self, node: tuple) -> tuple:
        """The relaxed node of a real product node ``(action, ee, held, placement, state)``."""
        a, e, h, pl, q = node
        held = -1 if h < 0 else (self.tracked.index(h) if h in self.tracked else self.other_object)
        return (a, self.class_of[e], held, tuple(self.class_of[pl[i]] for i in self.tracked), q)

    def index(self, node: tuple) -> int | None:
        return self.nodes.get(self.image(node))

    def letter(self, cl: tuple) -> int:
        x = self._letters.get(cl)
        if x is None:
            x = 0
            for r, c in enumerate(cl):
                x |= self.bits[r][c]
            self._letters[cl] = x
        return x

    # ---- graph ----
    def _abstract_successors(self, a: int, c: int, h: int, cl: tuple) -> list[tuple]:
        inter = self.inter
        out = []
        if a == GRASP:
            for r, cr in enumerate(cl):
                if cr == c:
                    out.append((HOLD, c, r, cl[:r] + (inter,) + cl[r + 1 :]))
            if self.untracked:
                out.append((HOLD, c, self.other_object, cl))
        elif a == HOLD:
            for c2 in (self.classes if c == inter else (c, inter)):
                out.append((HOLD, c2, h, cl))
            if c in self.placeable:
                out.append((PLACE, c, h, cl))
        elif a == PLACE:
            if cl.count(c) < self.room[c]:  # the tracked objects alone fill no class beyond its room
                cl2 = cl if h == self.other_object else cl[:h] + (c,) + cl[h + 1 :]
                out.append((MOVE, c, -1, cl2))
        else:
            for c2 in (self.classes if c == inter else (c, inter)):
                out.append((MOVE, c2, -1, cl))
            if c != inter:
                out.append((GRASP, c, -1, cl))
        return out

    def _build(self, starts: list[tuple]) -> None:
        nodes, succ, keys = self.nodes, self.succ, self.keys
        live = self.aut.live
        queue = deque()
        for s in starts:
            if s not in nodes and s[4] in live:
                nodes[s] = len(keys)
                keys.append(s)
                succ.append([])
                queue.append(s)
        cache: dict[tuple, list[tuple]] = {}
        while queue:
            u = queue.popleft()
            a, c, h, cl, q = u
            k = (a, c, h, cl)
            ws = cache.get(k)
            if ws is None:
                ws = cache[k] = [(w, self.letter(w[3])) for w in self._abstract_successors(a, c, h, cl)]
            out = succ[nodes[u]]
            for w, x in ws:
                for q2 in self.aut.successors(q, x):
                    if q2 not in live:
                        continue
                    v = (*w, q2)
                    j = nodes.get(v)
                    if j is None:
                        j = nodes[v] = len(keys)
                        keys.append(v)
                        succ.append([])
                        queue.append(v)
                    out.append(j)

    def _predecessors(self) -> list[list[int]]:
        pred: list[list[int]] = [[] for _ in self.keys]
        for u, out in enumerate(self.succ):
            for v in out:
                pred[v].append(u)
        return pred

    # ---- bounds ----
    def can_rest(self, u: int) -> bool:
        """Whether relaxed node ``u`` is accepting and can rest: a self-loop node whose state comes
        back to itself reading its own letter only."""
        a, _, _, cl, q = self.keys[u]
        return a in (MOVE, HOLD) and q in self.aut.accepting and rest_loop(self.aut, q, self.letter(cl)) is not None

    def lasso_bound(self) -> list[int]:
        """Per relaxed node, the cheapest relaxed lasso completion (see the module doc)."""
        if self.bound is not None:
            return self.bound
        n = len(self.keys)
        pred = self._predecessors()
        self._pred = pred
        start = [INF] * n
        exact = GIRTHS
        for u, key in enumerate(self.keys):
            if key[4] not in self.aut.accepting:
                continue
            if self.can_rest(u):
                start[u] = 0
            elif exact > 0:  # the shortest closed walk: one edge out, then the distance back
                exact -= 1
                to = self.distance_to(u)
                start[u] = 1 + min((to[w] for w in self.succ[u]), default=INF)
            else:
                start[u] = 1  # a cycle has an edge at least
        # backward Dijkstra from the anchors with their cycle costs (unit edges: bucket queue)
        dist = start[:]
        buckets: list[list[int]] = []
        for u, d in enumerate(dist):
            if d < INF:
                while len(buckets) <= d:
                    buckets.append([])
                buckets[d].append(u)
        f = 0
        while f < len(buckets):
            for u in buckets[f]:
                if dist[u] != f:
                    continue
                for p in pred[u]:
                    if f + 1 < dist[p]:
                        dist[p] = f + 1
                        if len(buckets) <= f + 1:
                            buckets.append([])
                        buckets[f + 1].append(p)
            f += 1
        self.bound = dist
        return dist

    def distance_to(self, target: int) -> list[int]:
        """Every relaxed node's distance to ``target`` (INF where none), memoized."""
        out = self._to.get(target)
        if out is None:
            if self._pred is None:
                self._pred = self._predecessors()
            pred = self._pred
            out = [INF] * len(self.keys)
            out[target] = 0
            frontier, d = [target], 0
            while frontier:
                d += 1
                nxt = []
                for v in frontier:
                    for p in pred[v]:
                        if out[p] == INF:
                            out[p] = d
                            nxt.append(p)
                frontier = nxt
            self._to[target] = out
        return out


def rest_loop(aut: BuchiAutomaton, q: int, x: int) -> list[int] | None:
    """The shortest run from ``q`` back to ``q`` reading only letter ``x`` (the states after ``q``,
    ending with ``q``), or None: how a product node rests."""
    key = (q, x)
    memo = aut.__dict__.setdefault("_rest", {})
    if key in memo:
        return memo[key]
    parent = {}
    queue = deque([q])
    found = None
    while queue and found is None:
        s = queue.popleft()
        for t in aut.successors(s, x):
            if t == q:
                found = s
                break
            if t not in parent and t in aut.live:
                parent[t] = s
                queue.append(t)
    out = None
    if found is not None:
        out = [q]
        s = found
        while s != q:
            out.append(s)
            s = parent[s]
        out.reverse()  # q's successors ... back to q
    memo[key] = out
    return out


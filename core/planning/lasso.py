"""The fast lasso search of a standing order (SPEC.md "Task language"; P_MAS_TG's prefix-suffix plans).

The product of the abstraction (§3.3.2) with the state-based Büchi automaton of the formula
(:class:`~core.planning.omega.BuchiAutomaton`, nondeterministic where it must be) has a node
``(v, q)`` for an abstraction node ``v`` and an automaton state ``q``, and an edge
``(v, q) -> (v', q')`` iff ``(v, v')`` is an abstraction edge and ``q'`` is a successor of ``q`` on
``L(v')``; the start nodes are ``(v0, q)`` for the states ``q`` that ``L(v0)`` leads to (or the
states an observed word has reached). A *lasso* is a path from a start node to an accepting node
``p`` (its ``q`` accepting) followed by a cycle from ``p`` back to ``p``; its word ``u · v^ω`` is
accepted. Its cost is the number of product edges of the prefix plus those of the cycle, unit
weights as in the co-safe plans (the equal-weight case of Smith et al. 2011), and a cycle in which
nothing moves — every edge a self-loop of the abstraction (the arm parked, the automaton reading one
letter) — costs 0.

:func:`search_lasso` finds an optimal lasso by A* over the product in order of ``g + h``, where
``h`` is the cheapest lasso completion in the relaxation of :mod:`core.planning.lasso_relax` (an
admissible, consistent bound: it counts the prefix still to go and the cycle). Each accepting node
it settles (its prefix cost ``g`` exact) is closed either by resting there (cost 0) or by the
shortest cycle back to it, itself an A* bounded by the best lasso found so far and guided by the
relaxed distance back to the node. The search ends when no open node's bound beats the best lasso.
The tests check its cost against :func:`core.planning.exhaustive_lasso.exhaustive_lasso` (plain
breadth-first search, no shared code) and its word against Spot's verdict.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from core.planning.abstraction import Abstraction, Motion, Node
from core.planning.budget import CHECK_EVERY, ProgressFn, Stop, Watch
from core.planning.lasso_relax import GRASP, HOLD, INF, MOVE, PLACE, Relaxation, rest_loop
from core.planning.omega import BuchiAutomaton
from core.scene import INTER

MOTION = {Motion.MOVE: MOVE, Motion.GRASP: GRASP, Motion.HOLD: HOLD, Motion.PLACE: PLACE}
MOTION_OF = {v: k for k, v in MOTION.items()}


@dataclass
class LassoResult:
    """What a lasso search returns: ``status`` is "plan", "no_plan", "cancelled" or "timeout";
    ``prefix`` the product nodes before the anchor (possibly none), ``cycle`` the anchor and the
    nodes after it (the last followed by the anchor), ``cost`` prefix edges plus cycle edges (0 for
    a cycle in which nothing moves, ``rest``)."""

    status: str
    prefix: list[tuple[Node, int]] | None = None
    cycle: list[tuple[Node, int]] | None = None
    cost: int | None = None
    rest: bool = False
    explored: int = 0
    reason: str | None = None
    extra: dict = field(default_factory=dict)


class _Graph:
    """The abstraction on integers: node ``(action, ee, held, placement)`` with locations by index
    (``inter`` = m) and the held object by index (-1: none)."""

    def __init__(self, abstraction: Abstraction, automaton: BuchiAutomaton):
        self.abs = abstraction
        self.aut = automaton
        self.m = len(abstraction.locations)
        self.inter = self.m
        self.loc = {loc: j for j, loc in enumerate(abstraction.all_locations)}
        self.placeable = [loc in abstraction.placeable for loc in abstraction.locations] + [False]
        self.cap = [abstraction.capacity[loc] for loc in abstraction.locations] + [0]
        bit = {p: 1 << i for i, p in enumerate(automaton.propositions)}
        self.bits = [[bit.get(f"{o}.{abstraction.label_of[loc]}", 0) if loc != INTER else 0 for loc in abstraction.all_locations]
                     for o in abstraction.objects]
        self._letters: dict[tuple, int] = {}
        self._succ: dict[tuple, list[tuple]] = {}

    def letter(self, pl: tuple) -> int:
        x = self._letters.get(pl)
        if x is None:
            x = 0
            for i, j in enumerate(pl):
                x |= self.bits[i][j]
            self._letters[pl] = x
        return x

    def encode(self, v: Node) -> tuple:
        held = -1 if v.held is None else self.abs.objects.index(v.held)
        return (MOTION[v.action], self.loc[v.ee], held, tuple(self.loc[loc] for loc in v.placement))

    def decode(self, a: int, e: int, h: int, pl: tuple) -> Node:
        A = self.abs.all_locations
        return Node(MOTION_OF[a], A[e], None if h < 0 else self.abs.objects[h], tuple(A[j] for j in pl))

    def successors(self, a: int, e: int, h: int, pl: tuple) -> list[tuple]:
        """Abstraction successors with their letters: rules 1-6 of §3.3.2 on integers."""
        key = (a, e, h, pl)
        out = self._succ.get(key)
        if out is not None:
            return out
        inter, m = self.inter, self.m
        ws = []
        if a == GRASP:
            for i, j in enumerate(pl):
                if j == e:
                    ws.append((HOLD, e, i, pl[:i] + (inter,) + pl[i + 1 :]))
        elif a == HOLD:
            for l2 in (range(m + 1) if e == inter else (e, inter)):
                ws.append((HOLD, l2, h, pl))
            if self.placeable[e]:
                ws.append((PLACE, e, h, pl))
        elif a == PLACE:
            if pl.count(e) < self.cap[e]:
                ws.append((MOVE, e, -1, pl[:h] + (e,) + pl[h + 1 :]))
        else:
            for l2 in (range(m + 1) if e == inter else (e, inter)):
                ws.append((MOVE, l2, -1, pl))
            if e != inter:
                ws.append((GRASP, e, -1, pl))
        out = self._succ[key] = [(w, self.letter(w[3])) for w in ws]
        return out


def search_lasso(
    abstraction: Abstraction,
    automaton: BuchiAutomaton,
    start: Node,
    states: frozenset[int] | None = None,
    time_budget: float | None = 10.0,
    cancel=None,
    progress: ProgressFn | None = None,
) -> LassoResult:
    """An optimal lasso from ``start`` (see the module doc). ``states`` are the automaton states the
    word so far has reached (its last letter ``L(start)``); default: those ``L(start)`` leads the
    initial state to."""
    watch = Watch(time_budget, cancel, progress)
    g = _Graph(abstraction, automaton)
    aut = automaton
    v0 = g.encode(start)
    if states is None:
        states = aut.start_states(g.letter(v0[3]))
    starts = [(*v0, q) for q in sorted(states) if q in aut.live]
    if not starts:
        return LassoResult("no_plan", extra={"violated": True})
    relax = Relaxation(abstraction, aut, starts)
    bound = relax.lasso_bound()
    if all(bound[relax.index(s)] >= INF for s in starts):
        watch.done(0)
        return LassoResult("no_plan", extra={"relaxation": True})
    accepting = aut.accepting
    live = aut.live
    best_cost, best = INF, None
    gcost: dict[tuple, int] = {}
    parent: dict[tuple, tuple | None] = {}
    buckets: list[list] = []
    explored = [0]

    def h_of(u: tuple) -> int:
        r = relax.index(u)
        return INF if r is None else bound[r]

    def push(f: int, item) -> None:
        while len(buckets) <= f:
            buckets.append([])
        buckets[f].append(item)

    for s in starts:
        hv = h_of(s)
        if hv < INF and s not in gcost:
            gcost[s] = 0
            parent[s] = None
            push(hv, (0, s))
    f = 0
    try:
        while f < len(buckets) and f < best_cost:
            bucket = buckets[f]
            if not bucket:
                f += 1
                continue
            gu, u = bucket.pop()
            if gcost.get(u) != gu:
                continue
            gcost[u] = -1 - gu  # closed
            explored[0] += 1
            if explored[0] % CHECK_EVERY == 0:
                watch.check(explored[0])
            a, e, hld, pl, q = u
            if q in accepting:
                if a in (MOVE, HOLD) and rest_loop(aut, q, g.letter(pl)) is not None:
                    if gu < best_cost:
                        best_cost, best = gu, (u, None)
                    continue
                r = relax.index(u)
                if gu + bound[r] < best_cost:
                    cyc = _cycle(g, relax, u, r, best_cost - gu, watch, explored)
                    if cyc is not None and gu + len(cyc) < best_cost:
                        best_cost, best = gu + len(cyc), (u, cyc)
            for w, x in g.successors(a, e, hld, pl):
                for q2 in aut.successors(q, x):
                    if q2 not in live:
                        continue
                    v = (*w, q2)
                    old = gcost.get(v)
                    g2 = gu + 1
                    if old is not None and (old < 0 or old <= g2):
                        continue
                    hv = h_of(v)
                    if g2 + hv >= best_cost:
                        continue
                    gcost[v] = g2
                    parent[v] = u
                    push(g2 + hv, (g2, v))
    except Stop as stop:
        return LassoResult(stop.status, explored=explored[0])
    watch.done(explored[0])
    if best is None:
        return LassoResult("no_plan", explored=explored[0])
    anchor, cyc = best
    chain = [anchor]
    while parent[chain[-1]] is not None:
        chain.append(parent[chain[-1]])
    chain.reverse()

    def node(u: tuple) -> tuple[Node, int]:
        return g.decode(*u[:4]), u[4]

    prefix = [node(u) for u in chain[:-1]]
    if cyc is None:  # rest: the anchor's abstraction node, the automaton around its own letter
        v = g.decode(*anchor[:4])
        loop = rest_loop(aut, anchor[4], g.letter(anchor[3]))
        cycle = [(v, anchor[4])] + [(v, s) for s in loop[:-1]]
        return LassoResult("plan", prefix, cycle, cost=best_cost, rest=True, explored=explored[0])
    cycle = [node(anchor)] + [node(u) for u in cyc[:-1]]
    return LassoResult("plan", prefix, cycle, cost=best_cost, explored=explored[0])


def _cycle(g: _Graph, relax: Relaxation, p: tuple, rp: int, limit: int, watch: Watch, explored: list) -> list[tuple] | None:
    """The shortest cycle from product node ``p`` back to it with fewer than ``limit`` edges: the
    nodes after ``p``, ending with ``p``; None if there is none that short. A* guided by the relaxed
    distance back to ``p``'s relaxed node."""
    to = relax.distance_to(rp)
    aut = g.aut
    live = aut.live
    gcost: dict[tuple, int] = {}
    parent: dict[tuple, tuple | None] = {}
    buckets: list[list] = []

    def push(f: int, item) -> None:
        while len(buckets) <= f:
            buckets.append([])
        buckets[f].append(item)

    found = [limit, None]  # the shortest cycle so far: its length, the node before p

    def expand(u: tuple, gu: int) -> None:
        a, e, hld, pl, q = u
        for w, x in g.successors(a, e, hld, pl):
            for q2 in aut.successors(q, x):
                if q2 not in live:
                    continue
                v = (*w, q2)
                g2 = gu + 1
                if v == p:
                    if g2 < found[0]:
                        found[0], found[1] = g2, u
                    continue
                old = gcost.get(v)
                if old is not None and (old < 0 or old <= g2):
                    continue
                r = relax.index(v)
                hv = INF if r is None else to[r]
                if g2 + hv >= found[0]:
                    continue
                gcost[v] = g2
                parent[v] = u
                push(g2 + hv, (g2, v))

    # p is reached when an expanded node generates it; the cycle found is the shortest once no open
    # node's bound (f = g + h, h a lower bound of the way back) is below its length
    expand(p, 0)
    f = 0
    while f < len(buckets) and f < found[0]:
        bucket = buckets[f]
        if not bucket:
            f += 1
            continue
        gu, u = bucket.pop()
        if gcost.get(u) != gu:
            continue
        gcost[u] = -1 - gu
        explored[0] += 1
        if explored[0] % CHECK_EVERY == 0:
            watch.check(explored[0])
        expand(u, gu)
    last = found[1]
    if last is None:
        return None
    out = [p]
    u = last
    while u is not None and u != p:
        out.append(u)
        u = parent.get(u)
    out.reverse()
    return out

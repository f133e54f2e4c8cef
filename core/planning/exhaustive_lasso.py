"""The reference lasso search: plain breadth-first search over the product built node by node with the
six edge rules of :mod:`core.planning.abstraction`, the automaton read from Spot's own edges and BDD
conditions (no letter masks, no relaxation, nothing of :mod:`core.planning.lasso`).

1. Breadth-first search from the start nodes over the whole reachable product: every node's prefix
   cost.
2. For each accepting node ``p`` in order of prefix cost, while that cost is below the best lasso:
   the cycle back to ``p`` — cost 0 if ``p`` returns to itself along abstraction self-loops only
   (nothing moves), else the length of the shortest cycle (breadth-first search from ``p``).

Slow (one Python tuple per product node, one search per anchor) but obviously right: the reference
the fast search's costs are tested against.
"""

from __future__ import annotations

from collections import deque

from spot import buddy

from core.planning.abstraction import Abstraction, Node


class SpotReader:
    """Successors of an automaton state on a set of true propositions, by Spot's BDDs."""

    def __init__(self, aut):
        self.aut = aut
        self.d = aut.get_dict()
        self.aps = [(str(p), self.d.varnum(p)) for p in aut.ap()]
        self.acc = {s for s in range(aut.num_states()) if aut.state_is_accepting(s)}
        self._letters: dict[frozenset, object] = {}
        self._memo: dict[tuple, tuple[int, ...]] = {}

    def _bdd(self, true: frozenset):
        b = self._letters.get(true)
        if b is None:
            b = buddy.bddtrue
            for name, var in self.aps:
                b = b & (buddy.bdd_ithvar(var) if name in true else buddy.bdd_nithvar(var))
            self._letters[true] = b
        return b

    def successors(self, state: int, true: frozenset) -> tuple[int, ...]:
        key = (state, true)
        out = self._memo.get(key)
        if out is None:
            b = self._bdd(true)
            out = self._memo[key] = tuple(e.dst for e in self.aut.out(state) if (e.cond & b) != buddy.bddfalse)
        return out


def exhaustive_lasso(abstraction: Abstraction, formula_automaton, start: Node, states=None, limit: int = 5_000_000):
    """The optimal lasso cost and the lasso ``(prefix, cycle)`` as lists of ``(Node, state)`` (the
    cycle starting at its accepting anchor), or ``(None, None)`` when there is none. ``formula_automaton``
    is Spot's automaton (a ``spot.twa_graph``); ``states`` the states the word so far reached (default:
    the initial state after reading ``L(start)``). Raises RuntimeError past ``limit`` product nodes."""
    aut = formula_automaton
    reader = SpotReader(aut)
    props = [name for name, _ in reader.aps]

    def letter(v: Node) -> frozenset:
        return abstraction.true_propositions(v, props)

    if states is None:
        states = reader.successors(aut.get_init_state_number(), letter(start))
    starts = [(start, q) for q in sorted(set(states))]
    dist = {s: 0 for s in starts}
    parent = {s: None for s in starts}
    order = list(starts)
    queue = deque(starts)
    while queue:
        u = queue.popleft()
        v, q = u
        for w in abstraction.successors(v):
            for q2 in reader.successors(q, letter(w)):
                p = (w, q2)
                if p not in dist:
                    dist[p] = dist[u] + 1
                    parent[p] = u
                    order.append(p)
                    queue.append(p)
                    if len(dist) > limit:
                        raise RuntimeError(f"the product has more than {limit} nodes")
    best, lasso = None, None
    for p in order:  # breadth-first order: non-decreasing prefix cost
        if p[1] not in reader.acc:
            continue
        if best is not None and dist[p] >= best:
            break
        rest = _rest_cycle(abstraction, reader, p, letter)
        if rest is not None:
            best, lasso = dist[p], (p, rest)
            continue
        cyc = _shortest_cycle(abstraction, reader, p, letter, None if best is None else best - dist[p])
        if cyc is not None and (best is None or dist[p] + len(cyc) < best):
            best, lasso = dist[p] + len(cyc), (p, cyc)
    if lasso is None:
        return None, None
    p, cyc = lasso
    prefix = []
    u = parent[p]
    while u is not None:
        prefix.append(u)
        u = parent[u]
    prefix.reverse()
    return best, (prefix, [p] + cyc[:-1])


def _rest_cycle(abstraction: Abstraction, reader: SpotReader, p, letter):
    """The nodes after ``p`` back to ``p`` along abstraction self-loops only, or None."""
    v, q = p
    if v not in abstraction.successors(v):
        return None
    x = letter(v)
    parent = {}
    queue = deque([q])
    while queue:
        s = queue.popleft()
        for t in reader.successors(s, x):
            if t == q:
                out = [q]
                while s != q:
                    out.append(s)
                    s = parent[s]
                out.reverse()
                return [(v, z) for z in out]
            if t not in parent:
                parent[t] = s
                queue.append(t)
    return None


def _shortest_cycle(abstraction: Abstraction, reader: SpotReader, p, letter, below: int | None):
    """The nodes after ``p`` on a shortest cycle back to ``p`` (ending with ``p``), if shorter than ``below``."""
    depth = {p: 0}
    parent = {p: None}
    queue = deque([p])
    while queue:
        u = queue.popleft()
        if below is not None and depth[u] + 1 >= below:
            return None
        v, q = u
        for w in abstraction.successors(v):
            for q2 in reader.successors(q, letter(w)):
                n = (w, q2)
                if n == p:
                    out = [p]
                    while u != p:
                        out.append(u)
                        u = parent[u]
                    out.reverse()
                    return out
                if n not in depth:
                    depth[n] = depth[u] + 1
                    parent[n] = u
                    queue.append(n)
    return None


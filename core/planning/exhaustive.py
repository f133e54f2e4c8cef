"""The reference planner: plain breadth-first search over the product built node by node with the
six edge rules of :mod:`core.planning.abstraction` (the plan lengths the fast search is tested
against)."""

from __future__ import annotations

from collections import deque

from core.planning.abstraction import Abstraction, Motion, Node
from core.planning.budget import CHECK_EVERY, ProgressFn, SearchResult, Stop, Watch
from core.planning.ltl import Automaton
from core.planning.product import start_state
from core.scene import INTER


def exhaustive_search(
    abstraction: Abstraction,
    automaton: Automaton,
    placement: tuple[str, ...] | None = None,
    time_budget: float | None = None,
    cancel=None,
    progress: ProgressFn | None = None,
    start: Node | None = None,
    state: int | None = None,
) -> SearchResult:
    """Plain breadth-first search of the full product, built node by node with the six edge rules
    (:meth:`Abstraction.successors`) and the labelling of :meth:`Abstraction.true_propositions`,
    from the same starts as :func:`search` (``start``, ``state``).

    Slow (one Python tuple per product node) but obviously right: the reference for optimality.
    """
    watch = Watch(time_budget, cancel, progress)
    props = automaton.propositions
    letter_cache: dict[tuple[str, ...], int] = {}

    def letter(v: Node) -> int:
        x = letter_cache.get(v.placement)
        if x is None:
            x = letter_cache[v.placement] = automaton.letter(abstraction.true_propositions(v, props))
        return x

    v0 = start or Node(Motion.MOVE, INTER, None, tuple(placement or abstraction.placement()))
    z0 = start_state(automaton, abstraction, v0, state)
    if z0 is None:
        return SearchResult("no_plan", explored=0)
    start = (v0, z0)
    parent: dict[tuple[Node, int], tuple[Node, int] | None] = {start: None}
    queue = deque([start])
    explored = 0
    goal = start if z0 in automaton.goal else None
    try:
        while queue and goal is None:
            u = queue.popleft()
            explored += 1
            if explored % (CHECK_EVERY * 16) == 0:
                watch.check(explored)
            v, z = u
            for w in abstraction.successors(v):
                z2 = automaton.step(z, letter(w))
                if z2 is None:
                    continue
                p = (w, z2)
                if p in parent:
                    continue
                parent[p] = u
                if z2 in automaton.goal:
                    goal = p
                    break
                queue.append(p)
    except Stop as stop:
        return SearchResult(stop.status, explored=explored)
    watch.done(explored)
    if goal is None:
        return SearchResult("no_plan", explored=explored)
    path = [goal]
    while parent[path[-1]] is not None:
        path.append(parent[path[-1]])
    path.reverse()
    return SearchResult("plan", path=path, explored=explored)

"""Weighted and anytime search for :func:`core.planning.product.search` (issue #24): the priority
queue, the turn to greedy search when the time budget runs low, and the proven gap.

**Weighted A*.** With an admissible heuristic h and priority ``g + W h`` (W >= 1, nodes reopened
when found cheaper), the first goal popped costs at most W times the optimum C*: while no optimal
plan is popped, some node n on an optimal path is open with its optimal g (reopening keeps this
true), and ``g(n) + W h(n) <= W (g(n) + h*(n)) = W C*``, so a goal popped first has cost
``C <= W C*``.

**The proven lower bound.** The same open node gives ``C* >= g(n) + h(n) >= min over the open
nodes of g + h``; goal entries waiting in the queue count with their cost. So at any moment
``max(h(start), min_open (g + h))`` is a lower bound on C*, and ``C / lower bound`` is a proven gap:
the plan costs at most that many times the optimum (1: proven optimal). :meth:`Weights.lower_bound`
computes it when the search ends (exact A* needs no scan: its plan is optimal).

**Anytime.** A search that has used :data:`ANYTIME_SHARE` of its time budget without a plan keeps
the lower bound reached so far and re-orders its open nodes by ``g + GREEDY h``: a plan soon, its
gap proven by that bound. Priorities are integers ``q g + p h`` for W = p / q.
"""

from __future__ import annotations

import time
from fractions import Fraction

from core.planning.budget import Watch

ANYTIME_SHARE = 0.5
"""Share of the time budget an exact (or bounded) search gets before it turns greedy."""
GREEDY = 5
"""The weight of the greedy turn: priority g + GREEDY h."""


def optimality(cost: int, lower_bound: int, bound: float) -> dict:
    """What a plan says about its optimality: cost, proven lower bound, gap = cost / lower bound."""
    lb = max(0, min(cost, lower_bound))
    return {"cost": cost, "lower_bound": lb, "gap": 1.0 if cost == 0 or lb == cost else cost / max(lb, 1), "bound": bound}


class Weights:
    """A bucket queue ordered by ``q g + p h`` (W = p / q), with the anytime turn to greedy."""

    def __init__(self, bound: float, watch: Watch, anytime: bool = True):
        try:
            w = Fraction(bound).limit_denominator(64)
        except (TypeError, ValueError):
            raise ValueError(f"the bound must be a number >= 1, not {bound!r}") from None
        if not w >= 1:
            raise ValueError(f"the bound must be >= 1 (the plan costs at most bound x the optimum), not {bound!r}")
        self.p, self.q = w.numerator, w.denominator
        self.exact = w == 1
        self.greedy = False
        self.watch = watch
        self.soft = None
        if anytime and watch.deadline is not None:
            now = time.perf_counter()
            self.soft = now + ANYTIME_SHARE * max(0.0, watch.deadline - now)
        self.reached = 0
        """The lower bound proven when the search turned greedy (0 before)."""
        self.buckets: list[list] = []
        self.f = 0

    def push(self, g: int, h: int, item) -> None:
        f = self.q * g + self.p * h
        buckets = self.buckets
        while len(buckets) <= f:
            buckets.append([])
        buckets[f].append(item)
        if f < self.f:
            self.f = f

    def pop(self):
        buckets = self.buckets
        f = self.f
        while f < len(buckets):
            bucket = buckets[f]
            if bucket:
                self.f = f
                return bucket.pop()
            f += 1
        self.f = f
        return None

    def check(self, explored: int, best: dict, hval: dict) -> None:
        """Every CHECK_EVERY expansions: turn greedy past the soft deadline, then the watch."""
        if self.soft is not None and not self.greedy and time.perf_counter() > self.soft:
            self.turn_greedy(best, hval)
        self.watch.check(explored)

    def _open(self, best: dict, hval: dict):
        """(g, h, item) of every live queue entry (goal entries: (cost, 0, item))."""
        for bucket in self.buckets[self.f:]:
            for item in bucket:
                g, k = item
                if g < 0:
                    yield k[2], 0, item
                elif best.get(k) == g:
                    yield g, hval[k], item

    def lower_bound(self, best: dict, hval: dict, h_start: int, cost: int | None = None) -> int:
        """max(h(start), the bound reached before a greedy turn, min over open nodes of g + h),
        at most ``cost`` (the plan popped; with nothing open it is optimal)."""
        lows = [g + h for g, h, _ in self._open(best, hval)]
        if cost is not None:
            lows.append(cost)
        low = max(h_start, self.reached, min(lows) if lows else 0)
        return low if cost is None else min(cost, low)

    def turn_greedy(self, best: dict, hval: dict) -> None:
        self.reached = self.lower_bound(best, hval, 0)
        live = list(self._open(best, hval))
        self.p, self.q = GREEDY, 1
        self.exact = False
        self.greedy = True
        self.buckets, self.f = [], 0
        for g, h, item in live:
            self.push(g, h, item)

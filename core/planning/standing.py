"""Standing orders: a formula that is not co-safe planned as a lasso (SPEC.md "Task language").

:func:`plan_standing` is what :func:`core.planning.planner.plan_task` does for such a formula: Spot's
Büchi automaton (:class:`~core.planning.omega.BuchiAutomaton`), the optimal lasso of
:func:`core.planning.lasso.search_lasso`, and a :class:`LassoPlan`.

A :class:`LassoPlan` keeps the lasso as the search found it — ``prefix`` (the nodes before the
accepting anchor) and ``cycle`` (the anchor and the nodes after it; the last is followed by the
first), in the node format of :class:`~core.planning.planner.PlanNode` — and splits it for
execution at a transfer boundary: ``lead`` (a :class:`~core.planning.planner.Plan`: the prefix and
the cycle up to the first node where the gripper has just let go, a post-place move) and ``turn``
(a Plan from that node once around the cycle back to it). Executing ``lead`` and then ``turn``
again and again makes the same infinite word. A cycle without a transfer (resting, or moving the
empty hand) has a ``turn`` without actions.
"""

from __future__ import annotations

import time

from core.planning.abstraction import LOOSE, Abstraction, Motion, Node, PlacementError
from core.planning.lasso import search_lasso
from core.planning.ltl import GUARD_SECONDS, TaskError
from core.planning.omega import BuchiAutomaton
from core.planning.planner import Plan, PlanNode, PlanResult, impossibility
from core.scene import INTER, Scene


class LassoPlan:
    """An optimal lasso and its execution split (see the module doc)."""

    def __init__(self, objects: tuple[str, ...], prefix: list[tuple[Node, int]], cycle: list[tuple[Node, int]], rest: bool):
        self.objects = objects
        self.prefix: list[PlanNode] = [PlanNode(v.action, v.ee, v.held, v.where(objects), z) for v, z in prefix]
        self.cycle: list[PlanNode] = [PlanNode(v.action, v.ee, v.held, v.where(objects), z) for v, z in cycle]
        self.rest = rest
        m = len(cycle)
        k = next((i for i in range(m) if cycle[i][0].action is Motion.MOVE and cycle[i - 1][0].action is Motion.PLACE), None)
        if k is None:
            self.lead = Plan(objects, prefix + cycle[:1])
            self.turn = Plan(objects, cycle + cycle[:1])
        else:
            self.lead = Plan(objects, prefix + cycle[: k + 1])
            self.turn = Plan(objects, cycle[k:] + cycle[: k + 1])

    @property
    def prefix_edges(self) -> int:
        return len(self.prefix)

    @property
    def cycle_edges(self) -> int:
        """Product edges of the cycle, 0 when nothing moves in it (:attr:`rest`)."""
        return 0 if self.rest else len(self.cycle)

    @property
    def edges(self) -> int:
        """The lasso's cost: prefix edges plus cycle edges."""
        return self.prefix_edges + self.cycle_edges

    def summary(self) -> str:
        """The prefix's transfers, then the cycle's (or that the arm rests)."""
        lead = [str(t) for t in self.lead.transfers] or ["nothing to move first"]
        if self.turn.transfers:
            turn = [str(t) for t in self.turn.transfers]
            return "\n".join(lead + ["then again and again:"] + ["  " + t for t in turn])
        return "\n".join(lead + ["then rest: the task holds while nothing moves"])

    def to_json(self) -> dict:
        return {
            "prefix": [n.to_json() for n in self.prefix],
            "cycle": [n.to_json() for n in self.cycle],
            "rest": self.rest,
            "edges": {"prefix": self.prefix_edges, "cycle": self.cycle_edges, "total": self.edges},
            "transfers": [t.to_json() for t in self.lead.transfers],
            "actions": [a.to_json() for a in self.lead.actions],
            "cycle_transfers": [t.to_json() for t in self.turn.transfers],
            "cycle_actions": [a.to_json() for a in self.turn.actions],
        }


def plan_standing(
    scene: Scene,
    formula: str,
    f=None,
    time_budget: float | None = 10.0,
    cancel=None,
    progress=None,
    placement: dict[str, str | None] | None = None,
    held: str | None = None,
    gripper: str = INTER,
    automaton_states=None,
    automaton: BuchiAutomaton | None = None,
) -> PlanResult:
    """Plan the standing order ``formula`` (parsed: ``f``) as an optimal lasso; the arguments are
    :func:`~core.planning.planner.plan_task`'s, ``automaton_states`` the set of states the word so
    far has reached (an int is one state)."""
    t0 = time.perf_counter()
    guard = GUARD_SECONDS if time_budget is None else max(0.1, min(GUARD_SECONDS, time_budget))
    try:
        abstraction = Abstraction.for_state(scene, placement)
        start = abstraction.initial_node(placement, held=held, gripper=gripper)
    except PlacementError as e:
        raise TaskError(str(e), hint=f"locations: {', '.join(scene.location_names)}, or {LOOSE}") from None
    if automaton is None:
        automaton = BuchiAutomaton.from_formula(f if f is not None else formula, seconds=guard)
    states = None
    if automaton_states is not None:
        states = frozenset([automaton_states] if isinstance(automaton_states, int) else automaton_states)
        bad = sorted(s for s in states if s not in automaton.states)
        if bad:
            raise TaskError(f"automaton state {bad[0]} does not exist", hint=f"states are 0..{automaton.num_states - 1}")
    budget = None if time_budget is None else max(0.0, time_budget - (time.perf_counter() - t0))
    what = "the initial placement" if states is None else "the word so far"
    reason = None
    if not automaton.live:
        status, res = "no_plan", None
        reason = "the formula is unsatisfiable: no sequence of placements can make it true"
    else:
        res = search_lasso(abstraction, automaton, start, states, time_budget=budget, cancel=cancel, progress=progress)
        status = res.status
        if status == "no_plan":
            reason = _no_lasso(automaton, abstraction, res, what)
        elif status == "timeout":
            reason = f"no lasso found within the time budget of {time_budget:g} s ({res.explored} nodes explored)"
        elif status == "cancelled":
            reason = f"cancelled after {res.explored} explored nodes"
    explored = 0 if res is None else res.explored
    result = PlanResult(formula=formula, status=status, automaton=automaton, reason=reason,
                        stats={"explored": explored, "seconds": time.perf_counter() - t0})
    if status == "plan":
        result.lasso = LassoPlan(abstraction.objects, res.prefix, res.cycle, res.rest)
        result.plan = result.lasso.lead
        result.stats["cost"] = result.lasso.edges
    return result


def _no_lasso(automaton: BuchiAutomaton, abstraction: Abstraction, res, what: str) -> str:
    """Why no lasso exists, in words."""
    if res.extra.get("violated"):
        return f"{what} already violates the formula: no continuation can satisfy it"
    # the letters that enter an accepting state on a cycle: if every one is impossible, say why
    reasons = []
    for e in automaton.edges:
        if e.dst in automaton.accepting and e.dst in automaton.live:
            for pos, _ in e.cubes:
                why = impossibility(pos, automaton, abstraction)
                if why is None:
                    break
                reasons.append(why)
            else:
                continue
            break
    else:
        if reasons:
            return f"the formula needs {reasons[0]}, again and again"
    if res.extra.get("relaxation"):
        return ("the placements the formula asks for cannot follow one another that way, forever: an object "
                "changes place only by a grasp, a hold and a place, several steps apart, and each label has "
                "room for as many objects as it has locations")
    return (f"no sequence of transfers, repeated forever, satisfies the formula ({res.explored} product "
            "nodes explored)")

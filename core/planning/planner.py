"""The task planner (thesis §3.3-§3.5): formula -> automaton -> product search -> plan.

>>> result = plan_task("assistive", "F(meat.heat & salad.pers & X F meat.pers)")
>>> result.status, len(result.plan.transfers), result.plan.edges
('plan', 4, 29)
>>> print(result.plan.summary())
move the book from pers1 to book
move the salad from wait to pers2
move the meat from prep to heat
move the meat from heat to pers1
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Callable, NamedTuple

from core.planning.abstraction import LOOSE, Abstraction, Motion, Node, PlacementError
from core.planning.ltl import GUARD_SECONDS, Automaton, TaskError, is_cosafe, parse_task
from core.planning.omega import BuchiAutomaton
from core.planning.presets import load_scene
from core.planning.product import SearchResult, search, start_state
from core.scene import INTER, Scene
from core.steps import ExecutedAction, transfer_actions

if TYPE_CHECKING:
    from core.planning.standing import LassoPlan

__all__ = ["plan_task", "PlanResult", "Plan", "PlanNode", "Transfer", "TaskError", "THESIS_TASKS"]

THESIS_TASKS: dict[int, str] = {
    int(t.title.split()[-1]): t.formula for t in load_scene("assistive").tasks if t.title.startswith("Task ")
}
"""The thesis's tasks 1-4 (eqs. 6.1-6.4) in Spot's syntax (SPEC.md), read from the ``[[tasks]]``
presets of ``scenes/assistive.toml`` (one source for the studio, the benchmarks and the tests)."""

TABLE_6_1: dict[int, dict] = {
    1: {"states": 3, "edges": 5, "explored": 16975, "seconds": 1.65},
    2: {"states": 8, "edges": 20, "explored": 25098, "seconds": 2.41},
    3: {"states": 4, "edges": 7, "explored": 119037, "seconds": 12.94},
    4: {"states": 28, "edges": 218, "explored": 288166, "seconds": 32.27},
}
"""The thesis's Table 6.1: automaton size, product nodes explored, planning time (C++, i7-8550U)."""


class PlanNode(NamedTuple):
    """One node of the product path: abstraction node and automaton state."""

    action: Motion
    ee_location: str
    held: str | None
    placement: dict[str, str]
    dfa_state: int

    def to_json(self) -> dict:
        return {
            "action": self.action.value,
            "ee": self.ee_location,
            "held": self.held,
            "placement": dict(self.placement),
            "dfa_state": self.dfa_state,
        }


HAND = "hand"
"""The source of a transfer that starts with the object already in the gripper (a replan)."""


@dataclass(frozen=True)
class Transfer:
    """Moving ``object`` from location ``src`` to ``dst`` (``dst`` None: the task was done while
    the object was still held, see :attr:`Plan.transfers`)."""

    object: str
    src: str
    dst: str | None

    def __str__(self) -> str:
        if self.src == HAND:
            if self.dst is None:
                return f"keep the {self.object} in the gripper (the task holds while it is carried)"
            return f"put the {self.object} from the gripper into {self.dst}"
        if self.dst is None:
            return f"pick up the {self.object} from {self.src} (the task holds while it is carried)"
        if self.dst == self.src:
            return f"shift the {self.object} within {self.src} (to a slot that leaves room)"
        return f"move the {self.object} from {self.src} to {self.dst}"

    def to_json(self) -> dict:
        return {"object": self.object, "from": self.src, "to": self.dst}


# How far into the Fig. 3.5 sequence a transfer has got once the path reaches a node.
_STAGE = {
    (Motion.MOVE, "src"): 2,  # pre-move, move
    (Motion.GRASP, "src"): 3,  # grasp
    (Motion.HOLD, "src"): 4,  # post-grasp hold
    (Motion.HOLD, INTER): 5,  # hold
    (Motion.HOLD, "dst"): 6,  # relaxed hold
    (Motion.PLACE, "dst"): 7,  # place
    (Motion.MOVE, "dst"): 8,  # post-place move
}


class Plan:
    """A task plan: the product path, its transfers and the executed actions of Fig. 3.5.

    ``action_nodes[k]`` is the index of the product node that the path has reached once action
    ``k`` is done (the automaton state of the word so far is ``dfa_run[action_nodes[k]]``); the
    executor follows the automaton along it. A plan from a state with an object in the gripper
    starts with the rest of that object's transfer (hold, relaxed hold, place, post-place move).
    """

    def __init__(self, objects: tuple[str, ...], path: list[tuple[Node, int]], site: dict[str, str] | None = None):
        self.objects = objects
        site = site or {}
        self.nodes: list[PlanNode] = [
            PlanNode(v.action, v.ee, v.held, {o: site.get(loc, loc) for o, loc in v.where(objects).items()}, z)
            for v, z in path
        ]
        self.dfa_run: list[int] = [z for _, z in path]
        self.transfers: list[Transfer] = []
        self.actions: list[ExecutedAction] = []
        self.action_nodes: list[int] = []
        self._build()

    @property
    def edges(self) -> int:
        """Number of product edges (the plan's cost, unit weights)."""
        return len(self.nodes) - 1

    @property
    def initial_placement(self) -> dict[str, str]:
        return dict(self.nodes[0].placement)

    @property
    def final_placement(self) -> dict[str, str]:
        """Where the objects are at the end (``inter`` for one still held)."""
        return dict(self.nodes[-1].placement)

    def _build(self) -> None:
        nodes = self.nodes
        i = 0
        last = 0  # the node reached by the last action
        if nodes and nodes[0].held is not None:  # a replan holding an object: finish its transfer
            i = self._add_transfer(nodes[0].held, nodes[0].ee_location, -1, 0, first_stage=4)
            last = i
        while i < len(nodes) - 1:
            a, b = nodes[i], nodes[i + 1]
            if a.action is Motion.GRASP and b.action is Motion.HOLD:
                i = self._add_transfer(b.held, a.ee_location, last, i)
                last = i
            else:
                i += 1

    def _add_transfer(self, obj: str, src: str, before: int, i: int, first_stage: int = 0) -> int:
        """Append the transfer whose grasp is node ``i`` (or, with ``first_stage`` 4, whose object
        is held at node ``i`` = 0); return the index of its last node. ``before`` is the node the
        previous action reached."""
        nodes = self.nodes
        reached = {}  # stage (1-based, Fig. 3.5) -> node index
        if first_stage == 0:
            for k in range(before + 1, i):  # the approach: pre-move (to inter), move (to src)
                n = nodes[k]
                if n.action is Motion.MOVE:
                    reached[1 if n.ee_location == INTER else 2] = k
            reached[3], reached[4] = i, i + 1
            j, stage = i + 1, 4
        else:
            reached[4] = i
            j, stage = i, 4
        target = None
        while j + 1 < len(nodes) and nodes[j + 1].action in (Motion.HOLD, Motion.PLACE):
            j += 1
            n = nodes[j]
            if n.ee_location == INTER:
                stage = max(stage, 5)
                reached[5] = j
            elif n.action is Motion.PLACE:
                stage, target = 7, n.ee_location
                reached[7] = j
            elif n.ee_location != src or first_stage:
                stage, target = 6, n.ee_location
                reached[6] = j
        if j + 1 < len(nodes) and nodes[j + 1].action is Motion.MOVE:
            j += 1
            stage = 8
            reached[8] = j
        index = len(self.transfers)
        self.transfers.append(Transfer(obj, src if not first_stage else "hand", target if stage == 8 else None))
        node = max(before, 0)
        for s, action in enumerate(transfer_actions(obj, src, target or INTER, index)[first_stage:stage], first_stage + 1):
            node = max(node, reached.get(s, node))
            self.actions.append(action)
            self.action_nodes.append(node)
        return j

    def summary(self) -> str:
        """One line per transfer: "move the meat from prep to heat"."""
        if not self.transfers:
            if self.edges:
                return f"nothing to move: the task is done after {self.edges} more step(s) with the objects where they are"
            return "nothing to do: the task already holds in this state"
        return "\n".join(str(t) for t in self.transfers)

    def to_json(self) -> dict:
        return {
            "transfers": [t.to_json() for t in self.transfers],
            "nodes": [n.to_json() for n in self.nodes],
            "actions": [a.to_json() for a in self.actions],
            "action_nodes": list(self.action_nodes),
        }


STATS_KEYS = ("explored", "seconds", "lower_bound", "gap", "bound", "budget_ended")
"""What ``PlanResult.to_json()["stats"]`` holds when known (a plan: all but ``budget_ended``
unless the search turned greedy; a timeout: ``lower_bound`` when one was proven)."""


@dataclass
class PlanResult:
    """The answer of :func:`plan_task`; ``status`` is "plan", "no_plan", "cancelled" or "timeout"."""

    formula: str
    status: str
    automaton: Automaton
    plan: Plan | None = None
    reason: str | None = None
    stats: dict = field(default_factory=lambda: {"explored": 0, "seconds": 0.0})
    lasso: "LassoPlan | None" = None
    """A standing order's lasso (:mod:`core.planning.standing`); ``plan`` is then its ``lead``."""

    @property
    def satisfiable(self) -> bool:
        return self.status == "plan"

    @property
    def standing(self) -> bool:
        """Whether the formula is a standing order (not co-safe), planned as a lasso."""
        return getattr(self.automaton, "kind", None) == "buchi"

    def to_json(self) -> dict:
        """The ``--json`` object of ``python -m core.plan``."""
        plan = self.lasso if self.lasso is not None else self.plan
        out = {
            "formula": self.formula,
            "satisfiable": self.satisfiable,
            "dfa": self.automaton.to_json(),
            "plan": None if plan is None else plan.to_json(),
            "stats": {k: self.stats[k] for k in STATS_KEYS if k in self.stats},
        }
        if self.standing:
            out["standing"] = True
        return out


def plan_task(
    scene: Scene | str,
    formula: str,
    prune: bool = False,
    time_budget: float | None = 10.0,
    cancel=None,
    progress: Callable[[int], None] | None = None,
    placement: dict[str, str | None] | None = None,
    heuristic: bool = True,
    held: str | None = None,
    gripper: str = INTER,
    automaton_state: int | frozenset[int] | None = None,
    automaton: Automaton | BuchiAutomaton | None = None,
    bound: float = 1.0,
    room: dict | None = None,
) -> PlanResult:
    """Plan ``formula`` on ``scene`` (a Scene, or a scene name/path for :func:`load_scene`).

    ``prune`` drops automaton edges that need one object in two labels at once (§7.2);
    ``time_budget`` (seconds, None: none) bounds the search; ``cancel`` is a ``threading.Event``
    that stops it when set; ``progress`` receives the explored count now and then.

    Planning from an observed state (a replan): ``placement`` (``{object: location}``, a location
    of the scene or :data:`~core.planning.abstraction.LOOSE` for an object resting outside every region)
    replaces the scene's initial placement; ``held`` is the object in the gripper (its placement
    entry omitted or None) and ``gripper`` the end-effector's location (default ``inter``);
    ``automaton_state`` is the state reached by the word observed so far (its last letter the
    letter of this placement; default: the initial state after reading it). ``automaton`` reuses
    an automaton already built for ``formula`` (with the same ``prune``), so a replan does not
    translate again. ``room`` (``{location: core.scene.room.RoomTable}``, from
    :func:`core.scene.room.observed_room` on the observed poses) is the room each region's geometry
    leaves; without it every region takes its capacity. Bad input raises :class:`TaskError`
    (``core.scene.SceneError`` for a scene).

    ``bound`` W >= 1: weighted A*, a plan that costs at most W times the optimum (1: optimal). A
    plan's ``stats`` give its ``lower_bound`` on the optimum (in product edges) and ``gap`` = edges
    / lower bound (1.0: proven optimal); when the time budget ran low the search turned greedy and
    returns the plan it found with its proven gap (``stats["budget_ended"]``, see
    :mod:`core.planning.anytime`).

    A formula that is not co-safe is a standing order: it is planned as an optimal lasso by
    :func:`core.planning.standing.plan_standing` (``result.lasso``; ``automaton_state`` may then be
    the set of states a nondeterministic automaton's runs have reached; ``prune``,
    ``heuristic``, ``bound`` and ``room`` do not apply: a lasso counts capacities).
    """
    if not isinstance(bound, (int, float)) or isinstance(bound, bool) or not bound >= 1:
        raise TaskError(f"the bound must be a number >= 1, not {bound!r}", hint="e.g. 1.5: at most 1.5 x the optimum")
    if not isinstance(scene, Scene):
        scene = load_scene(scene)
    t0 = time.perf_counter()
    guard = GUARD_SECONDS if time_budget is None else max(0.1, min(GUARD_SECONDS, time_budget))
    f = None
    if automaton is None:
        f = parse_task(formula, scene, seconds=guard)
    if isinstance(automaton, BuchiAutomaton) or (automaton is None and not is_cosafe(f, guard)):
        from core.planning.standing import plan_standing  # standing builds on this module's Plan

        return plan_standing(scene, formula, f, time_budget=time_budget, cancel=cancel, progress=progress,
                             placement=placement, held=held, gripper=gripper, automaton_states=automaton_state,
                             automaton=automaton)
    try:
        abstraction = Abstraction.for_state(scene, placement, room)
        start = abstraction.initial_node(placement, held=held, gripper=gripper)
    except PlacementError as e:
        raise TaskError(str(e), hint=f"locations: {', '.join(scene.location_names)}, or {LOOSE}") from None
    if automaton is None:
        automaton = Automaton.from_formula(f, prune=prune, seconds=guard)
    if automaton_state is not None and automaton_state not in automaton.states:
        raise TaskError(
            f"automaton state {automaton_state} does not exist",
            hint=f"states are 0..{automaton.num_states - 1}",
        )
    budget = None if time_budget is None else max(0.0, time_budget - (time.perf_counter() - t0))
    if not automaton.goal:
        res = SearchResult("no_plan")
    elif not automaton.can_reach_goal(start_state(automaton, abstraction, start, automaton_state)):
        what = "the initial placement" if automaton_state is None else "the word so far"
        res = SearchResult("no_plan", reason=f"{what} already violates the formula: no continuation can satisfy it")
    else:
        res = search(abstraction, automaton, time_budget=budget, cancel=cancel, progress=progress,
                     heuristic=heuristic, start=start, state=automaton_state, bound=bound)
    seconds = time.perf_counter() - t0
    result = PlanResult(
        formula=formula,
        status=res.status,
        automaton=automaton,
        stats={"explored": res.explored, "seconds": seconds},
    )
    if res.status == "plan":
        result.plan = Plan(abstraction.objects, res.path, abstraction.site)
        result.stats.update(optimality_stats(res.extra, result.plan.edges, bound))
    elif res.status == "no_plan":
        result.reason = res.reason or explain_no_plan(automaton, abstraction, res)
        lacking = [t.why for t in abstraction.room.values() if t.why]
        if lacking and not res.reason:
            result.reason += "; " + "; ".join(lacking)
    elif res.status == "timeout":
        lb = res.extra.get("lower_bound")
        result.reason = f"no plan found within the time budget of {time_budget:g} s ({res.explored} nodes explored)"
        if lb:
            result.stats["lower_bound"] = lb
            result.reason += f"; any plan needs at least {lb} product edges"
    else:
        result.reason = f"cancelled after {res.explored} explored nodes"
    return result


def optimality_stats(extra: dict, edges: int, bound: float) -> dict:
    """A plan's ``lower_bound``, ``gap``, ``bound`` and (when the search turned greedy as the time
    budget ran low) ``budget_ended`` for :attr:`PlanResult.stats`."""
    lb = extra.get("lower_bound", edges)
    out = {"lower_bound": lb, "gap": extra.get("gap", 1.0), "bound": bound}
    if extra.get("greedy"):
        out["budget_ended"] = True
    return out


def optimality_text(stats: dict) -> str:
    """How far from optimal a plan is proven to be, in words (CLI and studio)."""
    if "gap" not in stats:
        return ""
    if stats["gap"] <= 1.0:
        return "proven optimal"
    text = f"within {stats['gap']:.3f} x the optimum (proven lower bound {stats['lower_bound']} edges)"
    if stats.get("budget_ended"):
        text = "the time budget ran low: best plan found, " + text
    elif stats.get("bound", 1.0) > 1.0:
        text = f"bound {stats['bound']:g}: " + text
    return text


# ---- explaining "no plan" -------------------------------------------------------------------


def impossibility(pos: int, automaton, abstraction: Abstraction) -> str | None:
    """Why the letters with all of ``pos`` true cannot occur, or None if they can."""
    props = automaton.letter_props(pos)
    by_obj: dict[str, list[str]] = {}
    by_label: dict[str, list[str]] = {}
    for p in props:
        obj, lab = p.split(".", 1)
        by_obj.setdefault(obj, []).append(lab)
        by_label.setdefault(lab, []).append(obj)
    for obj, labs in by_obj.items():
        if len(labs) > 1:
            return f"the {obj} in two places at once ({' and '.join(labs)})"
    for lab, objs in by_label.items():
        objs = sorted(objs, key=abstraction.objects.index)  # scene order, whatever Spot's proposition order
        locs = [loc for loc in abstraction.locations if abstraction.label_of[loc] == lab and loc not in abstraction.site]
        cap = sum(abstraction.capacity[loc] for loc in locs)
        if len(objs) > cap:
            names = " and ".join(f"the {o}" for o in objs) if len(objs) == 2 else ", ".join(objs)
            if cap == len(locs):  # one object per location
                where = "one location" if cap == 1 else f"{cap} locations"
                return f"{names} {'both' if len(objs) == 2 else 'all'} at {lab}, which has only {where}"
            where = locs[0] if len(locs) == 1 else f"the {len(locs)} {lab} locations"
            return f"{len(objs)} objects into {where}, which hold{'s' if len(locs) == 1 else ''} {cap} ({names})"
    if len(by_obj) > 0 and sum(len(v) for v in by_obj.values()) > sum(c for loc, c in abstraction.capacity.items() if loc not in abstraction.site):
        return "more objects placed than the locations hold"
    return None


def explain_no_plan(automaton: Automaton, abstraction: Abstraction, res: SearchResult) -> str:
    """A short reason for a task without a plan."""
    full = automaton.unpruned or automaton
    if not full.goal:
        return "the formula is unsatisfiable: no sequence of placements can make it true"
    # Letters that enter a goal state: if every one is physically impossible, say why.
    reasons = []
    for e in full.edges:
        if e.dst in full.goal and e.src not in full.goal:
            for pos, _ in e.cubes:
                why = impossibility(pos, full, abstraction)
                if why is None:
                    break
                reasons.append(why)
            else:
                continue
            break
    else:
        if reasons:
            return f"the formula needs {reasons[0]}"
    if res.extra.get("relaxation"):
        return (
            "the placements the formula asks for cannot follow one another that way: an object "
            "changes place only by a grasp, a hold and a place, several steps apart, and each label "
            "has room for as many objects as it has locations"
        )
    return f"no sequence of transfers satisfies the formula ({res.explored} reachable decision points explored)"


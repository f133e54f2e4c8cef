"""Abstraction rules, product search optimality against exhaustive BFS, replay and physical validity."""

import random
from pathlib import Path

import pytest
from oracles import is_good_prefix

from core.planning import load_scene
from core.planning.abstraction import Abstraction, Motion, Node
from core.planning.exhaustive import exhaustive_search
from core.planning.ltl import Automaton, TaskError, parse_task
from core.planning.planner import THESIS_TASKS, plan_task
from core.planning.product import search
from core.scene import INTER

SCENES = Path(__file__).parent / "scenes"
OPTIMAL_EDGES = {1: 29, 2: 29, 3: 55, 4: 57}
"""Shortest plans (good prefixes), in product edges, found by the exhaustive BFS."""


@pytest.fixture(scope="module")
def assistive():
    return load_scene("assistive")


@pytest.fixture(scope="module")
def kitchen():
    return load_scene(SCENES / "kitchen3.toml")


# ---- independent checkers ---------------------------------------------------------------------


def spot_accepts(formula: str, letters: list[set[str]]) -> bool:
    """Whether the word is a good prefix, by Spot's validity check (see tests/oracles.py)."""
    return is_good_prefix(formula, letters)


def letters_of(scene, plan) -> list[set[str]]:
    """The labelling of §3.3.4, written again from the scene: o.l iff label(location of o) == l."""
    label = {loc.name: loc.label for loc in scene.locations}
    return [{f"{o}.{label[loc]}" for o, loc in n.placement.items() if loc != INTER} for n in plan.nodes]


def assert_physically_valid(scene, plan):
    """One object per location, at most the held object at inter, only the held object moves,
    and only on GRASP->HOLD and PLACE->MOVE; every step is one of the six edge rules."""
    abstraction = Abstraction(scene)
    locs = set(scene.location_names)
    for n in plan.nodes:
        where = list(n.placement.values())
        placed = [w for w in where if w != INTER]
        assert len(placed) == len(set(placed)) and set(placed) <= locs
        assert where.count(INTER) == (1 if n.held else 0)
        if n.held:
            assert n.placement[n.held] == INTER
    for a, b in zip(plan.nodes, plan.nodes[1:]):
        moved = {o for o in a.placement if a.placement[o] != b.placement[o]}
        if moved:
            (o,) = moved
            assert (a.action, b.action) in ((Motion.GRASP, Motion.HOLD), (Motion.PLACE, Motion.MOVE))
            assert o == (b.held if b.action is Motion.HOLD else a.held)
            assert b.placement[o] == (INTER if b.action is Motion.HOLD else a.ee_location)
            assert a.ee_location == b.ee_location
        va = Node(a.action, a.ee_location, a.held, tuple(a.placement.values()))
        vb = Node(b.action, b.ee_location, b.held, tuple(b.placement.values()))
        assert abstraction.is_edge(va, vb)
    first = plan.nodes[0]
    assert first.action is Motion.MOVE and first.ee_location == INTER and first.held is None


# ---- abstraction ------------------------------------------------------------------------------


def test_star_location_graph_and_the_six_rules(assistive):
    A = Abstraction(assistive)
    assert A.adjacent("prep") == ("prep", INTER)
    assert set(A.adjacent(INTER)) == set(assistive.location_names) | {INTER}
    pl = A.placement()  # meat prep, salad wait, book pers1, pen pen
    v0 = A.initial_node()
    assert v0 == Node(Motion.MOVE, INTER, None, pl)
    succ = A.successors(v0)
    assert Node(Motion.MOVE, "prep", None, pl) in succ and not any(s.action is Motion.GRASP for s in succ)  # rule 6
    grasp = Node(Motion.GRASP, "prep", None, pl)
    assert A.successors(Node(Motion.MOVE, "prep", None, pl))[-1] == grasp  # rule 6
    held = ("inter",) + pl[1:]
    assert A.successors(grasp) == [Node(Motion.HOLD, "prep", "meat", held)]  # rule 1
    assert A.successors(Node(Motion.GRASP, "heat", None, pl)) == []  # nothing to grasp
    hold = A.successors(Node(Motion.HOLD, "prep", "meat", held))  # rules 2 and 3
    assert hold == [Node(Motion.HOLD, "prep", "meat", held), Node(Motion.HOLD, INTER, "meat", held), Node(Motion.PLACE, "prep", "meat", held)]
    assert not any(s.action is Motion.PLACE for s in A.successors(Node(Motion.HOLD, INTER, "meat", held)))
    assert A.successors(Node(Motion.PLACE, "heat", "meat", held)) == [Node(Motion.MOVE, "heat", None, ("heat",) + pl[1:])]  # rule 4
    assert A.successors(Node(Motion.PLACE, "wait", "meat", held)) == []  # the salad is there


def test_labelling_makes_a_held_object_false_everywhere(assistive):
    A = Abstraction(assistive)
    v = Node(Motion.HOLD, INTER, "book", ("prep", "wait", INTER, "pen"))
    assert A.true_propositions(v) == {"meat.prep", "salad.wait", "pen.pen"}
    v2 = Node(Motion.MOVE, INTER, None, ("prep", "pers2", "pers1", "pen"))
    assert A.true_propositions(v2, ["salad.pers", "book.pers", "meat.heat"]) == {"salad.pers", "book.pers"}


def test_abstraction_node_count_closed_form_matches_bfs(assistive, kitchen):
    for s in (assistive, kitchen):
        A = Abstraction(s)
        assert A.node_count() == A.bfs_node_count()
    assert Abstraction(assistive).node_count() == 51408


def test_bad_placement_override_is_a_task_error(assistive):
    for bad, what in [({"meat": "heat"}, "misses"), ({"meat": "heat", "salad": "heat", "book": "pers1", "pen": "pen"}, "both at heat"),
                      ({"meat": "oven", "salad": "wait", "book": "pers1", "pen": "pen"}, "unknown location"),
                      ({"meat": "prep", "salad": "wait", "book": "pers1", "pen": "pen", "cup": "cool"}, "unknown object")]:
        with pytest.raises(TaskError, match=what):
            plan_task(assistive, "F meat.heat", placement=bad)


# ---- optimality, replay, physics on tasks 1-4 ---------------------------------------------------


@pytest.mark.parametrize("task", [1, 2, 3, 4])
def test_plans_are_optimal_against_exhaustive_bfs(assistive, task):
    A = Abstraction(assistive)
    a = Automaton.from_formula(THESIS_TASKS[task])
    ref = exhaustive_search(A, a)
    assert ref.status == "plan" and ref.edges == OPTIMAL_EDGES[task]
    for prune in (False, True):
        res = plan_task(assistive, THESIS_TASKS[task], prune=prune)
        assert res.status == "plan" and res.plan.edges == ref.edges
    assert search(A, a, heuristic=False, time_budget=None).edges == ref.edges


@pytest.mark.parametrize("task", [1, 2, 3, 4])
@pytest.mark.parametrize("prune", [False, True])
def test_plans_replay_through_spot_and_are_physically_valid(assistive, task, prune):
    res = plan_task(assistive, THESIS_TASKS[task], prune=prune)
    plan = res.plan
    assert spot_accepts(THESIS_TASKS[task], letters_of(assistive, plan))
    # ... and only at the last node: the plan stops as soon as the task is done
    assert not spot_accepts(THESIS_TASKS[task], letters_of(assistive, plan)[:-1])
    assert_physically_valid(assistive, plan)
    assert plan.dfa_run[-1] in res.automaton.goal
    assert res.automaton.run([res.automaton.letter(x) for x in letters_of(assistive, plan)]) == plan.dfa_run


def test_reference_bfs_matches_on_random_formulas(kitchen):
    """Fast search == exhaustive BFS (length and plan/no plan) on random co-safe formulas,
    with X and U, pruned or not, with and without the heuristic."""
    A = Abstraction(kitchen)
    props = list(kitchen.propositions)
    rng = random.Random(7)

    def gen(d):
        if d == 0 or rng.random() < 0.25:
            p = rng.choice(props)
            return p if rng.random() < 0.7 else f"!{p}"
        op = rng.choice(["F", "X", "&", "|", "U", "F&", "!"])
        if op in ("F", "X", "!"):
            return f"{op}({gen(d - 1)})"
        if op == "F&":
            return f"F({gen(d - 1)} & X F({gen(d - 1)}))"
        return f"({gen(d - 1)} {op} {gen(d - 1)})"

    checked = plans = 0
    while checked < 60:
        text = gen(4)
        try:
            f = parse_task(text, kitchen, cosafe=True)
        except TaskError:
            continue
        checked += 1
        for prune in (False, True):
            a = Automaton.from_formula(f, prune=prune)
            ref = exhaustive_search(A, a)
            for h in (True, False):
                res = search(A, a, heuristic=h)
                assert (res.status, res.edges) == (ref.status, ref.edges), (text, prune, h)
            if res.status == "plan":
                plans += 1
                p = plan_task(kitchen, text, prune=prune).plan
                assert spot_accepts(text, letters_of(kitchen, p)) or p.edges == 0
                assert_physically_valid(kitchen, p)
    assert plans > 20


def test_scenes_with_several_locations_per_label(kitchen):
    # the shelf has two locations, one taken by the plate: it must make room for cup and fork
    res = plan_task(kitchen, "F(cup.shelf & fork.shelf)")
    assert res.status == "plan"
    end = res.plan.final_placement
    assert {end["cup"], end["fork"]} == {"shelf1", "shelf2"} and end["plate"] not in ("shelf1", "shelf2")
    assert len(res.plan.transfers) == 3
    # three objects on a two-location label cannot be
    res = plan_task(kitchen, "F(cup.shelf & fork.shelf & plate.shelf)")
    assert res.status == "no_plan" and "only 2 locations" in res.reason

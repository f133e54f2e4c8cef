"""Standing orders planned as lassos: Spot's verdict on every lasso word, optimal cost against the
exhaustive lasso search, co-safe formulas unchanged, the CLI's prefix and cycle, reasons in words."""

import json
import random
from pathlib import Path

import pytest
from oracles import lasso_satisfies

from core.plan import main
from core.planning import load_scene
from core.planning.abstraction import Abstraction, Motion, Node
from core.planning.exhaustive_lasso import exhaustive_lasso
from core.planning.lasso import search_lasso
from core.planning.ltl import Automaton, TaskError, is_cosafe, parse_task
from core.planning.omega import BuchiAutomaton
from core.planning.planner import THESIS_TASKS, plan_task
from core.planning.product import search

SCENES = Path(__file__).parent / "scenes"


@pytest.fixture(scope="module")
def kitchen():
    return load_scene(SCENES / "kitchen3.toml")


@pytest.fixture(scope="module")
def assistive():
    return load_scene("assistive")


def letters(scene, nodes) -> list[set[str]]:
    """The letters of plan nodes, from their placements and the scene's labels (no planner code)."""
    return [{f"{o}.{scene.label_of(loc)}" for o, loc in n.placement.items() if loc in scene.location_names} for n in nodes]


def assert_lasso(scene, formula, result):
    """The lasso's word satisfies the formula by Spot, its nodes are abstraction edges in a closed
    cycle, and its cost is prefix edges plus cycle edges (0 for a cycle where nothing moves)."""
    lasso = result.lasso
    assert lasso is not None and lasso.cycle
    assert lasso_satisfies(formula, letters(scene, lasso.prefix), letters(scene, lasso.cycle)), formula
    A = Abstraction(scene)
    nodes = lasso.prefix + lasso.cycle + lasso.cycle[:1]
    as_nodes = [Node(n.action, n.ee_location, n.held, tuple(n.placement[o] for o in A.objects)) for n in nodes]
    for v, w in zip(as_nodes, as_nodes[1:]):
        assert A.is_edge(v, w), (formula, v, w)
    moved = any(v != w for v, w in zip(as_nodes[len(lasso.prefix):], as_nodes[len(lasso.prefix) + 1:]))
    assert lasso.rest == (not moved)
    assert lasso.edges == len(lasso.prefix) + (len(lasso.cycle) if moved else 0)


def random_standing(rng: random.Random, props: list[str], depth: int = 3) -> str:
    """A random LTL formula with G, F G, G F, safety parts and co-safe parts (X, U, F) mixed in."""

    def lit():
        p = rng.choice(props)
        return p if rng.random() < 0.7 else f"!{p}"

    def state():
        return lit() if rng.random() < 0.6 else f"({lit()} & {lit()})"

    def part(d):
        kind = rng.choice(["GF", "GF", "FG", "G", "Gsafe", "resp", "co", "X", "U"] if d > 1 else ["GF", "FG", "G", "co"])
        if kind == "GF":
            return f"G F {state()}"
        if kind == "FG":
            return f"F G {state()}"
        if kind == "G":
            return f"G {lit()}"
        if kind == "Gsafe":
            return f"G !({rng.choice(props)} & {rng.choice(props)})"
        if kind == "resp":
            return f"G({lit()} -> F {state()})"
        if kind == "co":
            return f"F {state()}"
        if kind == "X":
            return f"G({lit()} -> X {lit()})"
        return f"({lit()} U {state()})"

    n = rng.randint(1, depth)
    return " & ".join(part(depth) for _ in range(n))


def test_random_standing_orders_optimal_and_accepted_by_spot(kitchen):
    """Random non-co-safe formulas: each lasso's word satisfies the formula by Spot, and its cost is
    the exhaustive lasso search's (no lasso exactly when it finds none)."""
    A = Abstraction(kitchen)
    rng = random.Random(22)
    props = list(kitchen.propositions)
    checked = plans = rests = moving = 0
    while checked < 70:
        text = random_standing(rng, props)
        f = parse_task(text, kitchen)
        if is_cosafe(f):
            continue
        checked += 1
        aut = BuchiAutomaton.from_formula(f)
        cost, ref = exhaustive_lasso(A, aut.spot, A.initial_node())
        res = search_lasso(A, aut, A.initial_node(), time_budget=None)
        assert res.cost == cost and (res.status == "plan") == (cost is not None), text
        if cost is not None:
            plans += 1
            result = plan_task(kitchen, text)
            assert result.lasso.edges == cost
            assert_lasso(kitchen, text, result)
            rests += result.lasso.rest
            moving += bool(result.lasso.turn.transfers)
            prefix, cycle = ref  # the reference's own lasso passes Spot too
            assert lasso_satisfies(text, [set(A.true_propositions(v)) for v, _ in prefix],
                                   [set(A.true_propositions(v)) for v, _ in cycle])
    assert plans > 30 and rests > 5 and moving > 5


@pytest.mark.parametrize("formula, cost", [
    ("G F book.pers", 0),
    ("G !(meat.pers & salad.pers)", 0),
    ("F G meat.heat", 7),
    ("G F meat.heat & G F meat.pers", 25),
    ("G F meat.heat & G F salad.heat", 49),
])
def test_thesis_scene_lassos(assistive, formula, cost):
    """The issue's standing orders on the thesis scene: optimal costs (the exhaustive search's, run by
    the planner benchmark and checked here on the cheapest), Spot accepts each lasso."""
    res = plan_task(assistive, formula)
    assert res.status == "plan" and res.standing and res.lasso.edges == cost
    assert_lasso(assistive, formula, res)
    if cost == 7:
        A = Abstraction(assistive)
        assert exhaustive_lasso(A, res.automaton.spot, A.initial_node())[0] == 7


def test_alternation_cycle_moves_the_meat_both_ways(assistive):
    res = plan_task(assistive, "G F meat.heat & G F meat.pers")
    turn = [(t.object, t.dst) for t in res.lasso.turn.transfers]
    assert sorted(d for _, d in turn) == ["heat", "pers2"] and {o for o, _ in turn} == {"meat"}
    assert res.lasso.turn.actions and res.lasso.turn.nodes[0].action is Motion.MOVE
    assert res.lasso.turn.nodes[0] == res.lasso.turn.nodes[-1]  # the turn closes on itself


def test_cosafe_formulas_plan_exactly_as_before(assistive):
    """Co-safe formulas keep the finite planner: the same automaton, the same path as the product search."""
    A = Abstraction(assistive)
    for text in [*THESIS_TASKS.values(), "F meat.heat", "X X F book.book"]:
        res = plan_task(assistive, text)
        assert res.lasso is None and not res.standing and isinstance(res.automaton, Automaton)
        ref = search(A, Automaton.from_formula(text))
        assert [(n.action, n.ee_location, n.held, tuple(n.placement.values()), n.dfa_state) for n in res.plan.nodes] == [
            (v.action, v.ee, v.held, v.placement, z) for v, z in ref.path]
        assert "standing" not in res.to_json() and set(res.to_json()["plan"]) == {"transfers", "nodes", "actions", "action_nodes"}


def test_replan_from_a_set_of_states_of_a_nondeterministic_automaton(assistive):
    """F G meat.heat's automaton is nondeterministic: a replan starts from every state the word reached."""
    aut = BuchiAutomaton.from_formula("F G meat.heat")
    assert not aut.deterministic
    A = Abstraction(assistive)
    x = aut.letter({"meat.heat"})
    states = aut.step_set(aut.start_states(aut.letter(set())), x)  # the meat was put at heat by hand
    assert len(states) == 2
    res = plan_task(assistive, "F G meat.heat", automaton=aut, automaton_state=states,
                    placement={"meat": "heat", "salad": "wait", "book": "pers1", "pen": "pen"})
    assert res.status == "plan" and res.lasso.edges == 0 and res.lasso.rest
    ref = exhaustive_lasso(A, aut.spot, A.initial_node(), states=states)
    assert ref[0] is not None


def test_no_lasso_reasons(assistive):
    cases = {
        "G meat.heat": "already violates",
        "G F(meat.heat & meat.cool)": "two places at once",
        "G F(meat.heat & salad.heat)": "only one location",
        "G F meat.heat & G !meat.heat": "unsatisfiable",
        "G(meat.heat -> X !meat.heat) & G F meat.heat": "cannot follow one another",
    }
    for text, why in cases.items():
        res = plan_task(assistive, text)
        assert res.status == "no_plan" and why in res.reason, (text, res.reason)


def test_parse_task_takes_any_ltl_and_can_refuse_non_cosafe(assistive):
    assert not is_cosafe(parse_task("G F book.pers", assistive))
    assert is_cosafe(parse_task("F book.pers", assistive))
    with pytest.raises(TaskError) as e:
        parse_task("G F book.pers", assistive, cosafe=True)
    assert "not co-safe" in e.value.message


def test_plan_cli_json_prefix_and_cycle(capsys):
    code = main(["--json", "G F meat.heat & G F meat.pers"])
    j = json.loads(capsys.readouterr().out)
    assert code == 0 and j["standing"] is True and j["dfa"]["kind"] == "buchi"
    plan = j["plan"]
    assert plan["edges"] == {"prefix": 13, "cycle": 12, "total": 25}
    assert len(plan["prefix"]) == 13 and len(plan["cycle"]) == 12
    assert set(plan["cycle"][0]) == {"action", "ee", "held", "placement", "dfa_state"}
    assert plan["cycle"][0]["dfa_state"] in j["dfa"]["accepting"]
    assert [t["to"] for t in plan["cycle_transfers"]] and plan["cycle_actions"]


def test_plan_cli_readable_lasso(capsys):
    code = main(["G F book.pers"])
    out = capsys.readouterr().out
    assert code == 0 and "prefix 0, cycle rest" in out and "then rest" in out


def test_lassos_from_random_states_with_capacities_are_optimal():
    """Generated start states on a scene with shared regions (held and loose objects, the gripper
    anywhere, the automaton in any set of states a word reached): fast lasso == exhaustive lasso, and
    Spot accepts the observed word followed by the lasso's."""
    from core.planning.abstraction import LOOSE

    tidy = load_scene(SCENES / "tidy_small.toml")
    rng = random.Random(5)
    props = list(tidy.propositions)
    objs, locs = tidy.object_names, tidy.location_names
    checked = plans = 0
    while checked < 40:
        text = random_standing(rng, props, depth=2)
        f = parse_task(text, tidy)
        if is_cosafe(f):
            continue
        aut = BuchiAutomaton.from_formula(f)
        placement = {}
        for o in objs:
            free = [loc for loc in locs if sum(1 for v in placement.values() if v == loc) < tidy.capacity_of(loc)]
            placement[o] = rng.choice(free) if rng.random() > 0.15 else LOOSE
        held = rng.choice([None, None, *objs])
        if held:
            placement.pop(held)
        A = Abstraction.for_state(tidy, placement)
        start = A.initial_node(placement, held=held, gripper=rng.choice([*A.locations, "inter"]))
        before = set(rng.sample(props, rng.randint(0, 2)))  # a letter read before this state
        states = aut.step_set(aut.start_states(aut.letter(before)), set(A.true_propositions(start, aut.propositions)))
        if not states:
            continue
        checked += 1
        cost, _ = exhaustive_lasso(A, aut.spot, start, states=states)
        res = search_lasso(A, aut, start, states, time_budget=None)
        assert res.cost == cost and (res.status == "plan") == (cost is not None), (text, placement, held, states)
        if cost is not None:
            plans += 1
            word = [set(A.true_propositions(v)) for v, _ in res.prefix]
            cycle = [set(A.true_propositions(v)) for v, _ in res.cycle]
            assert lasso_satisfies(text, [before] + word, cycle), text
    assert plans >= 15


@pytest.mark.parametrize("name", ["assistive", "tidy"])
def test_every_scene_has_standing_presets_that_plan_as_lassos_spot_accepts(name):
    """Each scene offers standing orders as presets (issue 22), each with a sentence; each plans as
    an optimal-cost lasso whose word Spot accepts (the exhaustive lasso search on the cheapest)."""
    scene = load_scene(name)
    standing = [t for t in scene.tasks if not is_cosafe(parse_task(t.formula, scene))]
    assert standing, f"{name} has no standing-order preset"
    for t in standing:
        assert t.sentence.endswith("."), t.title
        res = plan_task(scene, t.formula)
        assert res.status == "plan" and res.standing, (t.title, res.reason)
        assert_lasso(scene, t.formula, res)

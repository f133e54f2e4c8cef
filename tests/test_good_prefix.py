"""Plans finish the task: their word is a good prefix (Spot's validity verdict), from any state.

The oracle (tests/oracles.py) knows no planner: a word w is a good prefix of phi iff
``(L0 & X(L1 & X(... Ln))) -> phi`` is valid. The exhaustive search gives the optimum.
"""

import random
from pathlib import Path

import pytest
import spot
from oracles import is_extendable, is_good_prefix

from core.planning import load_scene
from core.planning.abstraction import LOOSE, Abstraction, Motion, loose_location
from core.planning.exhaustive import exhaustive_search
from core.planning.ltl import Automaton, TaskError, parse_task
from core.planning.planner import HAND, THESIS_TASKS, plan_task
from core.planning.product import search
from core.scene import INTER

SCENES = Path(__file__).parent / "scenes"


@pytest.fixture(scope="module")
def kitchen():
    return load_scene(SCENES / "kitchen3.toml")


def letters(scene, nodes) -> list[set[str]]:
    """The labelling of §3.3.4 written again from the scene (loose and held objects: no label)."""
    label = {loc.name: loc.label for loc in scene.locations}
    return [{f"{o}.{label[loc]}" for o, loc in n.placement.items() if loc in label} for n in nodes]


def assert_finishes(formula, scene, plan, before=()):
    """The word (after ``before``, an observed word ending with the plan's first letter) is a good
    prefix, and it is not one a letter earlier: the plan stops as soon as the task is done."""
    word = list(before) + letters(scene, plan.nodes)[1 if before else 0 :]
    assert is_good_prefix(formula, word), (formula, word)
    if len(word) > 1 and plan.edges > 0:
        assert not is_good_prefix(formula, word[:-1]), (formula, word)


# ---- goal states ---------------------------------------------------------------------------------


def _universal_by_spot(a: Automaton, q: int) -> bool:
    b = spot.make_twa_graph(a.spot, spot.twa_prop_set.all())
    b.set_init_state(q)
    return spot.complement(b).is_empty()


@pytest.mark.parametrize(
    "formula",
    [*THESIS_TASKS.values(), "X(book.prep)", "X X meat.heat", "meat.prep & X meat.prep", "!meat.prep & X(meat.heat | X book.pers)",
     "(meat.prep U (salad.pers & X !book.book)) | X X pen.pen"],
)
def test_goal_states_are_exactly_the_states_with_universal_language(formula):
    a = Automaton.from_formula(formula)
    assert a.goal == {q for q in a.states if _universal_by_spot(a, q)}
    assert a.goal <= a.accepting
    for q in a.goal:  # final: every letter keeps a goal state in the goal
        assert all(e.dst in a.goal for e in a.out_edges(q))


def test_states_marked_accepting_on_no_cycle_are_not_goals():
    a = Automaton.from_formula("X(book.prep)")
    assert a.accepting == set(a.states) and len(a.goal) == 1


# ---- the examples ------------------------------------------------------------------------


@pytest.mark.parametrize(
    "formula, edges",
    [
        ("X(book.prep)", None),  # the book is at pers1: it cannot be at prep one edge later
        ("X X meat.heat", None),
        ("meat.prep & X meat.prep", 1),  # one edge: the second letter must be read too
        ("X X X X X X meat.heat", None),  # a transfer takes 7 edges from inter
        ("X X X X X X X meat.heat", 7),
        ("!meat.heat & X(meat.prep U meat.heat)", None),  # the held meat is nowhere: meat.prep breaks
        ("meat.prep U (meat.heat & X X book.pers)", None),
        ("F(meat.heat & X X X X X X X book.book)", 15),
    ],
)
def test_formulas_with_next(scene, formula, edges):
    res = plan_task(scene, formula)
    ref = exhaustive_search(Abstraction(scene), res.automaton)
    assert ref.edges == edges and (res.plan.edges if res.plan else None) == edges, res.reason
    if edges is not None:
        assert_finishes(formula, scene, res.plan)
    else:
        assert res.status == "no_plan" and res.reason
        # Spot agrees no placement sequence of that length can do it: every word the abstraction
        # can produce is checked by the exhaustive search above.


@pytest.mark.parametrize("task", [1, 2, 3, 4])
def test_thesis_plans_are_good_prefixes(scene, task):
    plan = plan_task(scene, THESIS_TASKS[task]).plan
    assert_finishes(THESIS_TASKS[task], scene, plan)


# ---- random formulas rich in X, U and negations ---------------------------------------------------


def _random_formulas(props, rng, count):
    def gen(d):
        if d == 0 or rng.random() < 0.2:
            p = rng.choice(props)
            return p if rng.random() < 0.6 else f"!{p}"
        op = rng.choice(["X", "X", "X", "F", "&", "|", "U", "U", "!", "F&X"])
        if op in ("F", "X", "!"):
            return f"{op}({gen(d - 1)})"
        if op == "F&X":
            return f"F({gen(d - 1)} & X {gen(d - 1)})"
        return f"({gen(d - 1)} {op} {gen(d - 1)})"

    out = []
    while len(out) < count:
        text = gen(4)
        try:
            parse_task(text, None, cosafe=True)
        except TaskError:
            continue
        out.append(text)
    return out


def test_random_formulas_plan_to_good_prefixes_optimally(kitchen):
    A = Abstraction(kitchen)
    rng = random.Random(2026)
    plans = nexts = 0
    for text in _random_formulas(list(kitchen.propositions), rng, 110):
        a = Automaton.from_formula(text)
        ref = exhaustive_search(A, a)
        res = plan_task(kitchen, text)
        assert (res.status, res.plan.edges if res.plan else None) == (ref.status, ref.edges), text
        if res.status == "plan":
            plans += 1
            nexts += "X" in text
            assert_finishes(text, kitchen, res.plan)
        else:
            assert res.reason
    assert plans >= 40 and nexts >= 20


# ---- planning from any observed state -------------------------------------------------------------


def _start(A, placement, held=None, gripper=INTER):
    return A.initial_node(placement, held=held, gripper=gripper)


@pytest.mark.parametrize("gripper", [INTER, "prep", "pers2"])
def test_plan_with_an_object_in_the_gripper(scene, gripper):
    placement = {"salad": "wait", "book": "pers1", "pen": "pen"}
    res = plan_task(scene, THESIS_TASKS[1], placement=placement, held="meat", gripper=gripper)
    A = Abstraction(scene)
    ref = exhaustive_search(A, res.automaton, start=_start(A, placement, "meat", gripper))
    assert res.plan.edges == ref.edges
    plan = res.plan
    assert plan.nodes[0].action is Motion.HOLD and plan.nodes[0].held == "meat"
    assert plan.transfers[0].src == HAND and plan.transfers[0].object == "meat"
    assert [a.kind.value for a in plan.actions[:4]] == ["hold", "relaxed_hold", "place", "post_place_move"]
    assert_finishes(THESIS_TASKS[1], scene, plan)


def test_a_loose_object_is_picked_from_its_own_location_and_never_placed_there(scene):
    placement = {"meat": LOOSE, "salad": "wait", "book": "pers1", "pen": "pen"}
    res = plan_task(scene, "F meat.heat", placement=placement)
    assert [str(t) for t in res.plan.transfers] == [f"move the meat from {loose_location('meat')} to heat"]
    A = Abstraction.for_state(scene, placement)
    assert loose_location("meat") in A.locations and loose_location("meat") not in A.placeable
    assert res.plan.edges == exhaustive_search(A, res.automaton, start=_start(A, placement)).edges
    # nothing is ever placed into a loose location, even when the task wants the meat nowhere
    res = plan_task(scene, "F(!meat.prep & salad.prep)", placement={**placement, "meat": "prep", "salad": LOOSE})
    assert all(not n.placement[o].startswith(LOOSE) or n.placement[o] == loose_location(o) for n in res.plan.nodes for o in n.placement)
    assert_finishes("F(!meat.prep & salad.prep)", scene, res.plan)
    # and a loose location only exists while its object is loose
    assert all(not loc.startswith(LOOSE) for loc in Abstraction(scene).locations)


def test_replan_from_the_observed_automaton_state_keeps_what_a_person_did(scene):
    """A person put the meat into heat: the word so far has read it, so the plan does not heat
    the meat again, and the observed word followed by the plan is a good prefix."""
    a = Automaton.from_formula(THESIS_TASKS[1])
    start = {"meat": "prep", "salad": "wait", "book": "pers1", "pen": "pen"}
    moved = {**start, "meat": "heat"}
    observed = [{"meat.prep", "salad.wait", "book.pers"}, {"meat.heat", "salad.wait", "book.pers"}]
    z = a.run([a.letter(x) for x in observed])[-1]
    res = plan_task(scene, THESIS_TASKS[1], placement=moved, automaton_state=z, automaton=a)
    assert res.status == "plan"
    assert not any(t.dst == "heat" for t in res.plan.transfers)
    assert_finishes(THESIS_TASKS[1], scene, res.plan, before=observed)
    # the search from that state is as short as the exhaustive one
    A = Abstraction(scene)
    assert res.plan.edges == exhaustive_search(A, a, start=_start(A, moved), state=z).edges


def test_random_states_plan_like_the_exhaustive_search(kitchen):
    """Random observed states (held objects, loose objects, gripper anywhere, automaton states
    reached by random words): the fast search equals the exhaustive one, and the plans finish.
    The automata are reused across states, as the task loop does, so cached heuristics are
    exercised too."""
    rng = random.Random(5)
    objs, locs = kitchen.object_names, kitchen.location_names
    formulas = ["F(cup.shelf & X F plate.oven)", "!fork.table U (cup.oven & X X !cup.oven)", "F(fork.sink & F cup.table)"]
    automata = {f: Automaton.from_formula(f) for f in formulas}  # reused: replans share heuristics
    checked = 0
    for _ in range(40):
        text = rng.choice(formulas)
        a = automata[text]
        free = rng.sample(locs, len(objs))
        placement = dict(zip(objs, free))
        held = rng.choice([None, *objs]) if rng.random() < 0.5 else None
        if held:
            placement.pop(held)
        for o in list(placement):
            if rng.random() < 0.2:
                placement[o] = LOOSE
        A = Abstraction.for_state(kitchen, placement)
        gripper = rng.choice([INTER, *A.locations])
        start = A.initial_node(placement, held=held, gripper=gripper)
        x = a.letter(A.true_propositions(start, a.propositions))
        z = a.step(a.initial, x)
        if rng.random() < 0.5 and z is not None:  # a longer observed word: a random letter, then this one
            y = a.letter(rng.sample(a.propositions, min(2, len(a.propositions))))
            z = a.step(a.initial, y)
            z = None if z is None else a.step(z, x)
        if z is None or not a.can_reach_goal(z):
            continue
        ref = exhaustive_search(A, a, start=start, state=z)
        for h in (True, False):
            res = search(A, a, start=start, state=z, heuristic=h)
            assert (res.status, res.edges) == (ref.status, ref.edges), (text, placement, held, gripper, h)
        res = plan_task(kitchen, text, placement=placement, held=held, gripper=gripper, automaton_state=z, automaton=a)
        assert (res.status, res.plan.edges if res.plan else None) == (ref.status, ref.edges)
        checked += 1
    assert checked >= 20


def test_bad_observed_states_are_refused_with_a_message(scene):
    with pytest.raises(TaskError, match="held"):
        plan_task(scene, "F meat.heat", placement={"meat": "prep", "salad": "wait", "book": "pers1", "pen": "pen"}, held="meat")
    with pytest.raises(TaskError, match="gripper location"):
        plan_task(scene, "F meat.heat", gripper="nowhere")
    with pytest.raises(TaskError, match="automaton state"):
        plan_task(scene, "F meat.heat", automaton_state=99)
    res = plan_task(scene, "!meat.heat U salad.pers", automaton_state=None,
                    placement={"meat": "heat", "salad": "wait", "book": "pers1", "pen": "pen"})
    assert res.status == "no_plan" and "violates" in res.reason
    assert not is_extendable("!meat.heat U salad.pers", [{"meat.heat", "salad.wait", "book.pers"}])

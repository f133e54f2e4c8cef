"""Formula validation (TaskError) and the Spot automaton: Table 6.1 sizes, labels, step(), pruning (§7.2)."""

import pytest
import spot

from core.planning.ltl import (
    MAX_FORMULA_CHARS,
    MAX_PROPOSITIONS,
    MAX_TEMPORAL_OPERATORS,
    Automaton,
    TaskError,
    parse_task,
)
from core.planning.planner import TABLE_6_1, THESIS_TASKS


@pytest.mark.parametrize("task", [1, 2, 3, 4])
def test_automaton_sizes_match_table_6_1(task):
    a = Automaton.from_formula(THESIS_TASKS[task])
    want = TABLE_6_1[task]
    assert (a.num_states, a.num_edges) == (want["states"], want["edges"])
    assert a.spot.num_edges() == a.num_edges and a.spot.is_deterministic()
    assert a.initial in a.states and a.accepting and a.accepting <= set(a.states)


def test_propositions_keep_their_dots_and_edges_have_readable_labels():
    a = Automaton.from_formula(THESIS_TASKS[1])
    assert set(a.propositions) == {"meat.heat", "salad.pers", "meat.pers"}
    labels = {(e.src, e.dst): e.label for e in a.edges}
    assert labels[(1, 2)] == "meat.heat & salad.pers"
    assert labels[(0, 0)] == "1"
    assert "1 -> 2: meat.heat & salad.pers" in a.describe()


def test_accepting_states_are_final():
    for f in THESIS_TASKS.values():
        a = Automaton.from_formula(f)
        for z in a.accepting:
            assert [e.dst for e in a.out_edges(z)] == [z] and a.out_edges(z)[0].label == "1"


def test_step_takes_names_or_masks_and_runs_words():
    a = Automaton.from_formula(THESIS_TASKS[1])
    both = {"meat.heat", "salad.pers"}
    assert a.step(a.initial, both) == a.step(a.initial, a.letter(both)) == 2
    assert a.step(a.initial, set()) == a.initial
    assert a.step(2, {"meat.pers"}) == 0
    assert a.run([set(), both, {"meat.pers", "book.book"}]) == [1, 2, 0]
    assert a.letter_props(a.letter(both)) == ("meat.heat", "salad.pers")
    b = Automaton.from_formula("meat.heat U salad.pers")
    assert b.step(b.initial, set()) is None  # no transition: the word is rejected


def test_pruning_drops_edges_that_need_an_object_in_two_labels():
    a = Automaton.from_formula(THESIS_TASKS[4])
    p = a.prune()
    assert (p.num_states, p.num_edges) == (28, 128)
    assert (p.full_states, p.full_edges) == (28, 218) and p.pruned and p.unpruned is a
    assert "pruned from 28 states, 218 edges" in p.describe()
    kept = {(e.src, e.dst, e.label) for e in p.edges}
    assert kept <= {(e.src, e.dst, e.label) for e in a.edges}
    # every dropped edge needs some object at two labels in each of its cubes
    groups = {}
    for i, name in enumerate(a.propositions):
        groups.setdefault(name.split(".")[0], 0)
        groups[name.split(".")[0]] |= 1 << i
    for e in a.edges:
        two = all(any(bin(pos & g).count("1") > 1 for g in groups.values()) for pos, _ in e.cubes)
        assert ((e.src, e.dst, e.label) not in kept) == two


def test_pruning_removes_an_unreachable_accepting_state():
    a = Automaton.from_formula("F(meat.heat & meat.cool)", prune=True)
    assert not a.accepting and (a.full_states, a.full_edges) == (2, 3)
    assert (a.num_states, a.num_edges) == (1, 1)


@pytest.mark.parametrize("task", [1, 2, 3, 4])
def test_pruning_keeps_every_physically_possible_letter(task):
    """On letters with at most one label per object the pruned automaton behaves the same."""
    a = Automaton.from_formula(THESIS_TASKS[task])
    p = a.prune()
    assert p.propositions == a.propositions and p.initial == a.initial
    objs = {}
    for name in a.propositions:
        objs.setdefault(name.split(".")[0], []).append(name)
    letters = [set()]
    for names in objs.values():
        letters = [x | ({n} if n else set()) for x in letters for n in [None, *names]]
    for z in p.states:  # purge_unreachable_states kept the numbering here (no state removed)
        for x in letters:
            assert p.step(z, x) == a.step(z, x)


# ---- bad input ------------------------------------------------------------------------------


def test_syntax_error_carries_spots_position(scene):
    with pytest.raises(TaskError) as e:
        parse_task("F(meat.heat &", scene)
    assert "syntax error" in e.value.message and e.value.position == 13
    assert "unexpected end of formula" in e.value.message
    with pytest.raises(TaskError) as e:
        parse_task("F(meat-heat)", scene)
    assert e.value.position == 6
    assert e.value.pointer("F(meat-heat)").splitlines()[1].index("^") == 2 + 6
    assert isinstance(e.value, ValueError)


@pytest.mark.parametrize("formula", ["G meat.heat", "meat.heat W salad.pers", "G F meat.heat", "F G meat.heat", "F meat.heat & G salad.pers"])
def test_formulas_that_are_not_co_safe_are_rejected_with_advice_when_asked(scene, formula):
    assert isinstance(parse_task(formula, scene), spot.formula)  # a standing order (tests/test_lasso.py)
    with pytest.raises(TaskError) as e:
        parse_task(formula, scene, cosafe=True)
    assert "not co-safe" in e.value.message and "finite" in e.value.message
    assert e.value.hint and "F " in e.value.hint


def test_g_gets_the_f_suggestion(scene):
    with pytest.raises(TaskError) as e:
        parse_task("G meat.heat", scene, cosafe=True)
    assert "'F meat.heat' instead of 'G meat.heat'" in e.value.hint


@pytest.mark.parametrize("formula", ["F meat.heat", "meat.prep U salad.pers", "X meat.prep", "!meat.heat", "F(meat.heat -> X salad.pers)"])
def test_guarantee_formulas_are_accepted(scene, formula):
    assert isinstance(parse_task(formula, scene), spot.formula)


def test_unknown_object_or_label_lists_the_valid_ones(scene):
    with pytest.raises(TaskError) as e:
        parse_task("F(meat.heat & apple.pers)", scene)
    assert "no object 'apple'" in e.value.message and e.value.position == 14
    assert "meat, salad, book, pen" in e.value.hint
    with pytest.raises(TaskError) as e:
        parse_task("F meat.hot", scene)
    assert "no label 'hot'" in e.value.message and "prep, heat, cool, wait, book, pers, pen" in e.value.hint
    with pytest.raises(TaskError) as e:
        parse_task("F heat", scene)
    assert "object.label" in e.value.message


def test_size_limits(scene):
    with pytest.raises(TaskError, match="characters"):
        parse_task("F(" + " | ".join(["meat.heat"] * 300) + ")", scene)
    assert len(" | ".join(["meat.heat"] * 300)) > MAX_FORMULA_CHARS
    many = " | ".join(f"o{i}.l" for i in range(MAX_PROPOSITIONS + 1))
    with pytest.raises(TaskError, match="propositions"):
        parse_task(f"F({many})")
    deep = "meat.heat"
    for _ in range(MAX_TEMPORAL_OPERATORS + 1):
        deep = f"X({deep})"
    with pytest.raises(TaskError, match="temporal operators"):
        parse_task(deep, scene)
    with pytest.raises(TaskError, match="empty"):
        parse_task("   ", scene)


def test_a_large_formula_is_classified_and_translated_in_a_guarded_child():
    """Above IN_PROCESS_OPERATORS Spot runs in a child process with a time limit."""
    f = "F(o1.a & X F o2.a) & F(o3.a & X F o4.a) & F(o5.a & X F o6.a) & F(o7.a & F o8.a)"
    a = Automaton.from_formula(parse_task(f))
    direct = spot.translate(f, "BA", "deterministic", "sbacc")
    assert (a.num_states, a.num_edges) == (direct.num_states(), direct.num_edges())
    huge = " & ".join(f"F(o{2 * i}.l & X F o{2 * i + 1}.l)" for i in range(7))
    with pytest.raises(TaskError, match="too large"):
        Automaton.from_formula(parse_task(huge), seconds=0.5)

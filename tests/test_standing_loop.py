"""Standing orders in MuJoCo: the lasso's prefix, then its cycle again and again, replanned when a
person moves something, stopped with ``violated`` only when no accepting lasso remains.

Each run is checked by oracles that know no executor: the letters read from the physics trace
(tests/oracles.py ``physics_letters``: object centres resting in regions) must be the loop's word,
and Spot must accept the observed lasso (the word up to the last turn, then that turn forever).
"""

import pytest
import spot
from oracles import is_extendable, lasso_satisfies, physics_letters

from core.execution.standing_loop import StandingLoop
from core.execution.taskloop import Disturbance
from core.planning.planner import plan_task

pytestmark = pytest.mark.sim

ALTERNATE = "G F meat.heat & G F meat.pers"
KEEP_BOOK = "G F book.pers"
APART = "G !(meat.pers & salad.pers)"


def _destutter(word):
    out = []
    for x in word:
        if not out or out[-1] != x:
            out.append(frozenset(x))
    return out


def run_standing(scene, formula, cycles=None, triggers=(), disturbances=(), until=None, limit=150.0):
    """Run a standing order; ``triggers`` are (predicate(loop), object, where): a person acting when
    the predicate first holds (scripted by event, not by clock); ``until(loop)`` stops the run."""
    planning = plan_task(scene, formula)
    assert planning.lasso is not None, "not planned as a lasso"
    loop = StandingLoop(scene, planning, disturbances, cycles=cycles)
    pending = list(triggers)
    while loop.world.time < limit:
        for trig in list(pending):
            pred, obj, where = trig
            if pred(loop):
                pending.remove(trig)
                d = Disturbance(loop.world.time, obj, where)
                loop.world.move_object(obj, d.point(scene, loop.world), [1.0, 0.0, 0.0, 0.0])
        if until is not None and not pending and until(loop):
            loop.stop()
        if loop.step().status in ("done", "failed"):
            break
    assert not pending, "a scripted disturbance never fired"
    return loop, loop.result()


def check_physics_and_lasso(scene, formula, loop, res):
    """The loop's word is the letters read from physics, and Spot accepts the observed lasso."""
    props = loop.automaton.propositions
    seen = physics_letters(res.trace, scene, props)
    assert _destutter(loop.word) == [x for _, x in seen], (loop.word, seen)
    assert loop.turns, "no turn of the cycle was done"
    start, end = loop.turns[-1]
    prefix, cycle = [set(x) for x in loop.word[: start + 1]], [set(x) for x in loop.word[start + 1 : end + 1]]
    assert lasso_satisfies(formula, prefix, cycle), (prefix, cycle)
    # the same lasso from physics alone: the letters before the last turn began, then those of that turn
    t0 = max(e["time"] for e in res.trace.events if e["kind"] == "turn")
    t1 = max(e["time"] for e in res.trace.events if e["kind"] == "turn_done")
    assert spot.formula(formula).is_syntactic_stutter_invariant()  # so repeats may be dropped
    u = [set(x) for t, x in seen if t <= t0]
    v = [set(x) for t, x in seen if t0 < t <= t1] or [u[-1]]
    assert lasso_satisfies(formula, u, v), (u, v)


def labels_of(scene, seen, obj):
    """The labels ``obj`` rested at, in order (read from physics), repeats dropped."""
    out = []
    for _, x in seen:
        for p in x:
            o, lab = p.split(".")
            if o == obj and (not out or out[-1] != lab):
                out.append(lab)
    return out


def test_alternating_the_meat_runs_the_prefix_and_two_cycles(scene):
    loop, res = run_standing(scene, ALTERNATE, cycles=2)
    assert res.executed and res.failure is None, res.failure
    assert loop.cycles_done == 2 and len(loop.turns) == 2 and not loop.replans
    check_physics_and_lasso(scene, ALTERNATE, loop, res)
    seen = physics_letters(res.trace, scene, ("meat.heat", "meat.pers"))
    # prefix: to heat, then to a person; each turn: heat, person again
    assert labels_of(scene, seen, "meat") == ["heat", "pers"] * 3
    assert res.final_objects["meat"]["location"] in ("pers1", "pers2")
    s = res.standing
    assert s["cycles_done"] == 2 and s["prefix"] and s["cycle"] and not s["rest"]
    assert [t["object"] for t in s["cycle_transfers"]] == ["meat", "meat"]
    assert len(s["word"]) == len(loop.word) and s["turns"] == [list(t) for t in loop.turns]


def test_the_book_taken_away_twice_is_brought_back_twice(scene):
    def book_back_and_resting(lp):
        return lp.phase == "cycle" and lp.held is None and lp.observer.stable.get("book") in ("pers1", "pers2")

    state = {"second": None}

    def second(lp):
        if len(lp.replans) == 1 and book_back_and_resting(lp):
            state["second"] = lp.cycles_done
            return True
        return False

    triggers = [(lambda lp: lp.world.time > 0.3, "book", "book"), (second, "book", "book")]
    loop, res = run_standing(scene, KEEP_BOOK, triggers=triggers,
                             until=lambda lp: state["second"] is not None and lp.cycles_done > state["second"])
    assert res.executed and loop.outcome == "stopped" and res.standing["stopped"], res.failure
    assert len(loop.replans) == 2
    for r in loop.replans:
        assert "the book was moved from" in r["cause"] and "to book by hand" in r["cause"]
        assert [t["object"] for t in r["transfers"]] == ["book"] and r["cycle_transfers"] == []
        assert r["automaton_state"]  # the state set the observed word reached
    check_physics_and_lasso(scene, KEEP_BOOK, loop, res)
    seen = physics_letters(res.trace, scene, loop.automaton.propositions)
    assert labels_of(scene, [(t, x) for t, x in physics_letters(res.trace, scene, ("book.pers", "book.book"))], "book") \
        == ["pers", "book", "pers", "book", "pers"]
    assert seen[-1][1] == {"book.pers"}
    assert sum(1 for e in res.trace.events if e["kind"] == "place") == 2  # brought back twice, nothing else


def test_a_person_who_puts_the_meat_and_the_salad_at_the_person_violates_it(scene):
    people = [Disturbance(0.2, "book", "book"), Disturbance(0.4, "meat", "pers1"), Disturbance(0.6, "salad", "pers2")]
    loop, res = run_standing(scene, APART, cycles=5, disturbances=people)
    assert not res.executed and res.failure.reason == "violated", res.failure
    assert "the salad was moved from wait to pers2 by hand" in res.failure.message
    assert "required: (!meat.pers | !salad.pers)" in res.failure.message
    # promptly: at the first observation of the salad there, before a turn of the rest cycle ended
    assert loop.cycles_done == 0 and loop.word[-1] == {"meat.pers", "salad.pers"}
    assert res.failure.time < 0.6 + 2 * loop.loop.settle_seconds
    assert not any(e["kind"] == "grasp" for e in res.trace.events)
    assert not is_extendable(APART, [set(x) for x in loop.word])
    assert len(loop.replans) == 2 and loop.states == frozenset()  # the book and the meat alone kept it alive


def test_a_nondeterministic_automaton_is_followed_as_a_set_of_states(scene):
    """``F G meat.heat`` has no deterministic Büchi automaton: the loop follows the set of states the
    word reaches. The robot puts the meat in heat and rests; a person takes it to cool: the runs that
    had guessed "from now on always heat" die, the one still waiting lives, and the loop replans."""
    formula = "F G meat.heat"
    sets = []

    def resting_with_meat_in_heat(lp):
        sets.append(lp.states)
        return lp.phase == "cycle" and lp.observer.stable.get("meat") == "heat"

    loop, res = run_standing(scene, formula, triggers=[(resting_with_meat_in_heat, "meat", "cool")],
                             until=lambda lp: lp.replans and lp.cycles_done >= 1)
    assert not loop.automaton.deterministic
    assert any(len(x) > 1 for x in sets), sets  # several runs at once
    assert res.executed and len(loop.replans) == 1, res.failure
    assert "the meat was moved from heat to cool by hand" in loop.replans[0]["cause"]
    assert [t["to"] for t in loop.replans[0]["transfers"]] == ["heat"]
    check_physics_and_lasso(scene, formula, loop, res)
    assert res.final_objects["meat"]["location"] == "heat"


def test_a_co_safe_plan_is_not_a_standing_order(scene):
    with pytest.raises(ValueError, match="co-safe, not a standing order"):
        StandingLoop(scene, plan_task(scene, "F meat.heat"))

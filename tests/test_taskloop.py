"""The task loop in MuJoCo: a person moves things, the loop observes, replans and finishes.

Each run is checked from physics (final object poses read from MuJoCo: inside the region the task
needs, upright) and from the word the automaton read (Spot's good-prefix verdict, tests/oracles.py),
which must also be the observed placements' letters, in order.
"""

import math

import numpy as np
import pytest
from oracles import is_extendable, is_good_prefix

from core.execution.executor import region_of
from core.execution.taskloop import Disturbance, DisturbanceError, TaskLoop
from core.planning import load_scene
from core.planning.planner import THESIS_TASKS, plan_task
from core.steps import ActionKind

pytestmark = pytest.mark.sim

TASK1 = THESIS_TASKS[1]


def _letters(scene, placement):
    return frozenset(f"{o}.{scene.label_of(loc)}" for o, loc in placement.items() if loc is not None)


def _destutter(word):
    out = []
    for x in word:
        if not out or out[-1] != x:
            out.append(x)
    return out


def run_loop(scene, formula, triggers=(), disturbances=(), limit=120.0):
    """Run the task loop; ``triggers`` are (predicate(loop), object, where): a person acting when the
    predicate first holds (scripted by event, not by clock, so that it does not depend on speed)."""
    planning = plan_task(scene, formula)
    loop = TaskLoop(scene, planning, disturbances)
    pending = list(triggers)
    while loop.world.time < limit:
        for trig in list(pending):
            pred, obj, where = trig
            if pred(loop):
                pending.remove(trig)
                d = Disturbance(loop.world.time, obj, where)
                loop.world.move_object(obj, d.point(scene, loop.world), [1.0, 0.0, 0.0, 0.0])
        if loop.step().status in ("done", "failed"):
            break
    assert not pending, "a scripted disturbance never fired"
    return planning, loop, loop.result()


def check_physics_and_word(scene, formula, loop, result):
    assert result.executed, result.failure
    props = {o: where["location"] for o, where in result.final_objects.items()}
    for name, where in result.final_objects.items():
        assert where["tilt_deg"] < 10.0, f"the {name} is tilted {where['tilt_deg']:.1f}°"
        assert region_of(scene, loop.world, name) == where["location"]
    # the task holds on the final placement read from physics ...
    word = [set(x) for x in loop.word]
    assert is_good_prefix(formula, word), word
    # ... the automaton's word is the observed placements' letters, in order ...
    aps = set(loop.automaton.propositions)
    observed = [_letters(scene, o["placement"]) & aps for o in loop.observed]
    assert _destutter([frozenset(x) for x in word]) == _destutter(observed)
    # ... and it ends with the final placement read from physics
    assert _letters(scene, props) & aps == frozenset(word[-1])


def assert_stopped_before_any_grasp(res):
    """Prompt, by what the robot did, not by a clock: the change came during the first approach, and
    the run stopped there, in its first actions, without closing the fingers on anything."""
    assert not any(e["kind"] == "grasp" for e in res.trace.events), "the robot went on and grasped"
    assert res.failure.action_index <= 1, res.failure


@pytest.fixture(scope="module")
def circle():
    return load_scene("assistive", regions="circle")


def test_a_person_serves_the_salad_first(scene):
    base = len(plan_task(scene, TASK1).plan.transfers)
    _, loop, res = run_loop(scene, TASK1, [(lambda lp: lp.world.time > 1.0, "salad", "pers2")])
    check_physics_and_word(scene, TASK1, loop, res)
    assert len(loop.replans) == 1
    r = loop.replans[0]
    assert "salad was moved from wait to pers2 by hand" in r["cause"]
    assert set(r) >= {"time", "cause", "placement", "automaton_state", "transfers", "seconds"}
    assert r["placement"]["salad"] == "pers2"
    assert not any(t["object"] == "salad" for t in r["transfers"])  # what the person did counts
    assert sum(1 for e in res.trace.events if e["kind"] == "grasp") < base


def test_a_person_takes_back_what_the_robot_placed(circle):
    def book_placed(lp):
        return lp.placement.get("book") == "book" and lp.observer.stable.get("book") == "book" and lp.held is None

    _, loop, res = run_loop(circle, TASK1, [(book_placed, "book", "pers1")])
    check_physics_and_word(circle, TASK1, loop, res)
    assert loop.replans and "book was moved from book to pers1" in loop.replans[0]["cause"]
    assert res.final_objects["book"]["location"] != "pers1"  # placed again, out of the meat's way


def test_an_object_taken_out_of_the_gripper_mid_carry(scene):
    def carrying_meat(lp):
        return lp.held == "meat" and lp.action is not None and lp.action.kind is ActionKind.HOLD

    _, loop, res = run_loop(scene, TASK1, [(carrying_meat, "meat", (0.36, 0.02))])
    check_physics_and_word(scene, TASK1, loop, res)
    causes = " ".join(r["cause"] for r in loop.replans)
    assert "the meat left the gripper" in causes and "outside every region" in causes
    assert loop.replans[0]["placement"]["meat"] is None  # loose (null in the JSON)


def test_an_object_put_down_between_regions_is_picked_from_there(scene):
    _, loop, res = run_loop(scene, "F(salad.pers)", [(lambda lp: lp.world.time > 0.5, "salad", (0.36, 0.02))])
    check_physics_and_word(scene, "F(salad.pers)", loop, res)
    assert loop.replans[0]["transfers"][0]["from"] == "loose:salad"
    assert res.final_objects["salad"]["location"] in ("pers1", "pers2")


def test_a_disturbance_that_violates_the_task_stops_promptly(scene):
    formula = "(!meat.heat U salad.pers) & F meat.heat"
    _, loop, res = run_loop(scene, formula, [(lambda lp: lp.world.time > 0.5, "meat", "heat")])
    assert not res.executed and res.failure.reason == "violated"
    assert "the meat was moved from prep to heat by hand" in res.failure.message
    assert "required" in res.failure.message
    assert_stopped_before_any_grasp(res)
    assert not is_extendable(formula, [set(x) for x in loop.word])


def test_several_disturbances_in_one_run(circle):
    dist = [Disturbance.parse("1.0:salad:pers2", circle), Disturbance.parse("2.0:pen:cool", circle)]
    _, loop, res = run_loop(circle, TASK1, disturbances=dist)
    check_physics_and_word(circle, TASK1, loop, res)
    assert len(loop.replans) >= 1 and res.final_objects["pen"]["location"] == "cool"


def test_malformed_disturbances_are_refused_with_a_message(scene):
    for text, what in [("x:salad:pers2", "not a number"), ("-1:salad:pers2", ">= 0"), ("1:soup:pers2", "no object"),
                       ("1:salad:moon", "neither a location"), ("1:salad:9,9", "not on the table"), ("junk", "T:OBJECT:WHERE"),
                       ("nan:salad:pers2", "finite")]:
        with pytest.raises(DisturbanceError, match=what):
            Disturbance.parse(text, scene)
    assert Disturbance.parse("2.5:salad:0.3,0.1", scene).where == (0.3, 0.1)
    assert math.isclose(Disturbance.parse("2.5:salad:pers2", scene).time, 2.5)


def test_replans_are_bounded(scene):
    from core.execution.taskloop import LoopConfig

    planning = plan_task(scene, TASK1)
    loop = TaskLoop(scene, planning, [Disturbance.parse("0.5:salad:pers2", scene)], loop=LoopConfig(replan_limit=0))
    res = loop.run()
    assert not res.executed and res.failure.reason == "replan_limit"
    assert "salad was moved" in res.failure.message
    assert_stopped_before_any_grasp(res)


def test_an_object_knocked_over_that_the_task_needs_stops_the_run_with_the_reason(scene):
    planning = plan_task(scene, "F(salad.pers)")
    loop = TaskLoop(scene, planning)
    while loop.world.time < 0.5:
        loop.step()
    s = math.sqrt(0.5)  # 90° about x: the salad lies on its side, between regions
    loop.world.move_object("salad", [0.36, 0.02, scene.table_top + scene.object_size / 2 + 1e-3], [s, s, 0.0, 0.0])
    res = loop.run()
    assert not res.executed and res.failure.reason == "knocked_over", res.failure
    assert "the salad lies tipped over" in res.failure.message
    assert_stopped_before_any_grasp(res)


def test_a_region_filled_just_before_the_relaxed_hold_is_replanned_not_a_failure(scene):
    """The person puts the salad into heat the moment the relaxed hold carrying the meat there begins:
    the controller finds heat full (region_full) before the observation has settled on the change, so
    the arm holds still, sees the salad, and the task loop replans (RECHECK)."""
    def about_to_lower_meat_into_heat(lp):
        a = lp.action
        return (lp.held == "meat" and a is not None and a.kind is ActionKind.RELAXED_HOLD and a.location == "heat"
                and not lp._started)

    _, loop, res = run_loop(scene, TASK1, [(about_to_lower_meat_into_heat, "salad", "heat")])
    check_physics_and_word(scene, TASK1, loop, res)
    assert any("salad was moved from pers2 to heat" in r["cause"] for r in loop.replans), loop.replans
    assert res.final_objects["meat"]["location"] in ("pers1", "pers2")
    lowering = [r for r in res.records if r.action.kind is ActionKind.RELAXED_HOLD and r.action.location == "heat"]
    assert lowering and lowering[0].status == "aborted"  # it found heat full, held still, and was replanned


def test_a_person_never_sets_an_object_down_into_another(scene):
    """A disturbance aimed where another object stands is not done (MuJoCo would fling the two apart):
    the message says so, the object standing there stays put (read from physics), the run goes on."""
    _, loop, res = run_loop(scene, "F(salad.pers)", disturbances=(Disturbance(0.5, "salad", "prep"),))
    check_physics_and_word(scene, "F(salad.pers)", loop, res)
    assert any("not done, the meat stands there" in m for m in loop.messages), loop.messages
    assert res.final_objects["meat"]["location"] == "prep" and not loop.replans
    assert any(e["kind"] == "disturbance_skipped" for e in res.trace.events)


def test_the_object_taken_away_during_the_grasp_approach_is_replanned_not_a_failure(scene):
    """The person takes the salad from under the descending gripper: the move's centre line jumps with
    it and no joint velocity meets it (infeasible); the arm holds still, sees the salad elsewhere and
    the task loop replans (RECHECK)."""
    def descending_onto_salad(lp):
        a = lp.action
        return a is not None and a.kind is ActionKind.MOVE and a.object == "salad" and lp._started and lp.controller.steps > 10

    _, loop, res = run_loop(scene, "F(salad.pers)", [(descending_onto_salad, "salad", "cool")])
    check_physics_and_word(scene, "F(salad.pers)", loop, res)
    assert any("salad was moved from wait to cool" in r["cause"] for r in loop.replans), loop.replans


def test_a_person_does_not_put_an_object_under_one_being_lowered(scene):
    """The object in the gripper counts as standing where it is while it is low (it would land on what
    the person set down), not while it is carried high over the table."""
    loop = TaskLoop(scene, plan_task(scene, "F(salad.pers)"))
    spot = np.array([0.30, 0.05, scene.table_top + scene.object_size / 2])
    assert loop._standing_at(spot, "salad") is None
    loop.held = "meat"
    for z, expect in ((0.09, "meat"), (0.30, None)):
        loop.world.move_object("meat", [0.31, 0.06, z], [1.0, 0.0, 0.0, 0.0])
        assert loop._standing_at(spot, "salad") == expect
    loop.held = None
    assert loop._standing_at(spot, "salad") == "meat"  # resting (or falling) there: always in the way

"""plan_task as a Python API: results, plan contents (Fig. 3.5), no-plan reasons, budget, cancel, progress."""

import threading

import pytest

from core.planning.ltl import TaskError
from core.planning.planner import THESIS_TASKS, Plan, PlanResult, Transfer, plan_task
from core.scene import INTER, SceneError
from core.steps import TRANSFER_SEQUENCE, ActionKind


def test_result_and_plan_follow_the_contract(scene):
    res = plan_task(scene, THESIS_TASKS[1])
    assert isinstance(res, PlanResult) and res.status == "plan" and res.satisfiable and res.reason is None
    assert set(res.stats) == {"explored", "seconds", "lower_bound", "gap", "bound"} and res.stats["explored"] > 0 and res.stats["seconds"] > 0
    plan = res.plan
    assert isinstance(plan, Plan) and plan.edges == 29
    assert plan.transfers == [
        Transfer("book", "pers1", "book"),
        Transfer("salad", "wait", "pers2"),
        Transfer("meat", "prep", "heat"),
        Transfer("meat", "heat", "pers1"),
    ]
    assert plan.summary().splitlines()[2] == "move the meat from prep to heat"
    assert len(plan.dfa_run) == len(plan.nodes) and plan.dfa_run == [n.dfa_state for n in plan.nodes]
    node = plan.nodes[0]
    assert (node.action.value, node.ee_location, node.held, node.placement) == (
        "move", INTER, None, {"meat": "prep", "salad": "wait", "book": "pers1", "pen": "pen"})


def test_actions_are_the_fig_3_5_sequence_per_transfer(scene):
    plan = plan_task(scene, THESIS_TASKS[2]).plan
    assert len(plan.actions) == 8 * len(plan.transfers)
    for k, t in enumerate(plan.transfers):
        chunk = plan.actions[8 * k : 8 * k + 8]
        assert tuple(a.kind for a in chunk) == TRANSFER_SEQUENCE
        assert {a.object for a in chunk} == {t.object} and {a.transfer for a in chunk} == {k}
        assert [a.location for a in chunk] == [t.src] * 4 + [INTER] + [t.dst] * 3
    assert plan.actions[0].kind is ActionKind.PRE_MOVE


def test_to_json_is_exactly_the_cli_object(scene):
    j = plan_task(scene, THESIS_TASKS[1], prune=True).to_json()
    assert set(j) == {"formula", "satisfiable", "dfa", "plan", "stats"}
    assert j["formula"] == THESIS_TASKS[1] and j["satisfiable"] is True
    assert j["dfa"] == {"states": 3, "edges": 5, "initial": 1, "goal": [0]}
    assert set(j["plan"]) == {"transfers", "nodes", "actions", "action_nodes"}
    assert j["plan"]["transfers"][0] == {"object": "book", "from": "pers1", "to": "book"}
    assert set(j["plan"]["actions"][0]) >= {"kind", "object", "location"}
    assert set(j["stats"]) == {"explored", "seconds", "lower_bound", "gap", "bound"}


@pytest.mark.parametrize(
    "formula, why",
    [
        ("F(meat.heat & meat.cool)", "the meat in two places at once"),
        ("F(meat.heat & salad.heat)", "the meat and the salad both at heat, which has only one location"),
        ("F(meat.heat & X meat.cool)", "cannot follow one another"),
        ("F(meat.heat & !meat.heat)", "unsatisfiable"),
        ("meat.heat U salad.pers", "initial placement"),
        ("F(book.pers & salad.pers & meat.pers)", "only 2 locations"),
    ],
)
def test_no_plan_answers_with_a_short_reason_within_the_budget(scene, formula, why):
    for prune in (False, True):
        res = plan_task(scene, formula, prune=prune, time_budget=1.0)
        assert res.status == "no_plan" and not res.satisfiable and res.plan is None
        assert why in res.reason
        assert res.to_json()["plan"] is None and res.to_json()["satisfiable"] is False


def test_a_formula_true_from_the_start_has_the_empty_plan(scene):
    res = plan_task(scene, "F meat.prep")
    assert res.status == "plan" and res.plan.edges == 0 and res.plan.transfers == [] and res.plan.actions == []
    assert "already holds" in res.plan.summary()


def test_a_task_done_while_holding_ends_mid_transfer(scene):
    plan = plan_task(scene, "F !meat.prep").plan
    assert plan.edges == 3 and plan.transfers == [Transfer("meat", "prep", None)]
    assert [a.kind for a in plan.actions] == list(TRANSFER_SEQUENCE[:4])
    assert plan.final_placement["meat"] == INTER


def test_replanning_from_a_given_placement(scene):
    moved = {"meat": "heat", "salad": "pers2", "book": "book", "pen": "pen"}
    res = plan_task(scene, THESIS_TASKS[1], placement=moved)
    assert res.plan.initial_placement == moved
    # meat at heat and salad at pers already: only "meat to pers" remains
    assert res.plan.transfers == [Transfer("meat", "heat", "pers1")]


def test_scene_by_name_path_or_object_and_bad_scene():
    assert plan_task("assistive", "F meat.heat").status == "plan"
    with pytest.raises(SceneError, match="no scene"):
        plan_task("nowhere", "F meat.heat")
    with pytest.raises(TaskError, match="meat.nowhere"):
        plan_task("assistive", "F meat.nowhere")
    # not co-safe: no longer refused, planned as a lasso (issue 22)
    assert plan_task("assistive", "G F meat.heat").lasso.cycle


def test_timeout(scene):
    res = plan_task(scene, THESIS_TASKS[4], time_budget=0.0, heuristic=False)
    assert res.status == "timeout" and res.plan is None and "time budget" in res.reason


def test_cancel_from_another_thread_and_progress(scene):
    cancel = threading.Event()
    started = threading.Event()
    seen = []

    def progress(n):
        seen.append(n)
        started.set()

    out = {}
    worker = threading.Thread(
        target=lambda: out.setdefault("r", plan_task(scene, THESIS_TASKS[4], time_budget=None, heuristic=False,
                                                     cancel=cancel, progress=progress)))
    worker.start()
    assert started.wait(30)
    cancel.set()
    worker.join(30)
    assert not worker.is_alive()
    res = out["r"]
    assert res.status == "cancelled" and "cancelled" in res.reason and res.plan is None
    assert seen and seen == sorted(seen)


def test_progress_reports_the_explored_count(scene):
    seen = []
    res = plan_task(scene, THESIS_TASKS[4], time_budget=None, heuristic=False, progress=seen.append)
    assert res.status == "plan" and seen and seen == sorted(seen) and seen[-1] == res.stats["explored"]

"""The executor as a steppable object, and its failure reports: which action failed, and why."""

from __future__ import annotations

import numpy as np
import pytest

from core.control.controller import MotionController
from core.control.params import ControllerParams
from core.execution.executor import FAILURE_REASONS, ExecutionConfig, Executor
from core.steps import ActionKind, ExecutedAction, transfer_actions

pytestmark = pytest.mark.sim


@pytest.fixture()
def meat_to_heat(scene, world):
    world.reset()
    return lambda **kw: Executor(scene, transfer_actions("meat", "prep", "heat"), world=world, **kw)


def _until(ex: Executor, kind: ActionKind) -> None:
    while ex.action is not None and (ex.action.kind is not kind or not ex.records or ex.records[-1].action.kind is not kind):
        r = ex.step()
        assert r.status in ("running", "action_done"), r.message


def test_the_executor_steps_one_control_period_at_a_time(meat_to_heat):
    samples = []
    ex = meat_to_heat(on_sample=samples.append)
    assert ex.state == "ready" and ex.action.kind is ActionKind.PRE_MOVE
    r = ex.step()
    assert r.status == "running" and r.action_index == 0 and ex.state == "running"
    assert ex.time == pytest.approx(0.005)
    assert len(samples) == 1 and samples[0]["action_index"] == 0 and samples[0]["distances"]
    r = ex.run_action()
    assert r.status == "action_done" and r.action_index == 0 and "converged" in r.message
    assert ex.index == 1 and ex.records[0].status == "done" and ex.records[0].steps == len(samples)
    res = ex.run()
    assert res.executed and ex.state == "done"
    assert ex.step().status == "done"
    assert len(samples) == len(res.trace)


def test_an_unknown_object_is_a_setup_error(scene, world):
    world.reset()
    ex = Executor(scene, [ExecutedAction(ActionKind.PRE_MOVE, "cup", "prep")], world=world)
    r = ex.step()
    assert r.status == "failed" and ex.state == "failed"
    assert ex.failure.reason == "setup_error" and "cup" in ex.failure.message
    assert str(ex.failure).startswith("action 1 (pre move cup @ prep) failed")


def test_an_action_that_takes_too_long_fails_with_time_limit(meat_to_heat):
    ex = meat_to_heat(config=ExecutionConfig(action_time_limit=0.5))
    res = ex.run()
    assert not res.executed
    assert res.failure.reason == "time_limit" and res.failure.action_index == 0
    assert FAILURE_REASONS["time_limit"] in str(res.failure)
    assert res.failure.time == pytest.approx(0.5, abs=0.01)


def test_closing_on_nothing_is_a_failed_grasp(meat_to_heat):
    ex = meat_to_heat()
    _until(ex, ActionKind.GRASP)
    ex.move_object("meat", [0.037, 0.6, 0.04])  # pulled away just as the fingers close
    res = ex.run()
    assert res.failure.reason == "grasp_failed" and res.failure.action.kind is ActionKind.GRASP
    assert "neither finger touches it" in res.failure.message


def test_an_object_taken_from_the_gripper_is_a_lost_grasp(meat_to_heat):
    ex = meat_to_heat()
    _until(ex, ActionKind.HOLD)
    for _ in range(20):
        ex.step()
    ex.move_object("meat", [0.3, 0.3, 0.04])  # someone takes it
    res = ex.run()
    assert res.failure.reason == "grasp_lost" and res.failure.action.kind is ActionKind.HOLD
    assert "meat" in res.failure.message


def test_a_local_minimum_is_reported_as_stalled_with_the_blocking_constraints(meat_to_heat, scene):
    # the thesis's relaxed hold from inter (level place): a diagonal way down the trunk a book can block
    ex = meat_to_heat(controller=MotionController(scene, params=ControllerParams(relax="place")))
    _until(ex, ActionKind.RELAXED_HOLD)
    for _ in range(150):
        ex.step()
    heat = ex.world.region_centers["heat"]
    ee = ex.robot.forward(ex.world.q).position
    towards = (ee[:2] - heat[:2]) / np.linalg.norm(ee[:2] - heat[:2])
    ex.move_object("book", np.r_[heat[:2] + 0.22 * towards, 0.04])  # right in the way down
    res = ex.run()
    assert res.failure is not None, "the book in the corridor should trap the end-effector"
    assert res.failure.reason == "stalled" and res.failure.action.kind is ActionKind.RELAXED_HOLD
    # the held meat's guard around the book (issue 9) or the end-effector's cylinder, whichever it meets first
    assert ("guard:book" in res.failure.message or "cylinder:book" in res.failure.message)
    assert FAILURE_REASONS["stalled"] in str(res.failure)

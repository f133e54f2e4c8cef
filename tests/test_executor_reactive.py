"""The scene is reactive (§7.2): a region or an object that moves mid-run is followed at the next step."""

from __future__ import annotations

import numpy as np
import pytest

from core.control.controller import MotionController
from core.control.params import ControllerParams
from core.execution.executor import Executor, region_of
from core.planning import load_scene
from core.planning.planner import plan_task
from core.steps import ActionKind

pytestmark = pytest.mark.sim
FLOOR = -1e-3
OFFSET = 0.12


def _executor(shape: str, relax: str = ControllerParams.relax) -> Executor:
    scene = load_scene("assistive", regions=shape)
    plan = plan_task(scene, "F meat.heat").plan
    assert [str(t) for t in plan.transfers] == ["move the meat from prep to heat"]
    return Executor(scene, plan.actions, controller=MotionController(scene, params=ControllerParams(relax=relax)))


def _run_until(ex: Executor, condition) -> None:
    for _ in range(20000):
        if condition():
            return
        report = ex.step()
        assert report.status in ("running", "action_done"), report.message
    raise AssertionError("condition never met")


def _relaxed_hold_halfway(ex: Executor):
    """True once the relaxed hold has brought the end-effector half way down to its target plane."""
    state = {}

    def check() -> bool:
        a = ex.action
        if a is None or a.kind is not ActionKind.RELAXED_HOLD or ex.last is None:
            return False
        z = ex.robot.forward(ex.world.q).position[2]
        plane = ex.world.region_centers[a.location][2] + ex.scene.robot.grasp_height
        state.setdefault("z0", z)
        return z - plane < 0.5 * (state["z0"] - plane)

    return check


@pytest.mark.parametrize("shape", ["square", "circle"])
def test_moving_the_target_region_mid_relaxed_hold(shape):
    # level place: the thesis's relaxed hold from inter, half way down a leaning trunk (at level all the
    # hold ends above the region and the relaxed hold goes straight down, landing anywhere in the moved region)
    ex = _executor(shape, "place")
    _run_until(ex, _relaxed_hold_halfway(ex))
    old = ex.world.region_centers["heat"].copy()
    moved = old + [0.0, -0.05, 0.0]  # 5 cm sideways, away from the prep region
    ex.move_region("heat", moved)
    i_move = len(ex.trace)
    res = ex.run()
    assert res.executed, res.failure
    assert res.final_objects["meat"]["location"] == "heat"
    np.testing.assert_allclose(res.regions["heat"]["center"], moved)
    pos = np.array(res.final_objects["meat"]["position"])
    half = ex.scene.square_side / 2 if shape == "square" else ex.scene.circle_radius
    # inside the moved region, and no longer inside where the region was
    assert np.abs(pos[:2] - moved[:2]).max() < half
    assert np.linalg.norm(pos[:2] - moved[:2]) < np.linalg.norm(pos[:2] - old[:2])
    # the region of interest was rebuilt around the moved centre (shifted by the grasp offset, < 1 cm)
    rois = [e for e in ex.trace.events if e["kind"] == "region_of_interest"]
    assert any(np.linalg.norm(np.asarray(e["center"][:2]) - moved[:2]) < 0.01 for e in rois)
    after = {k: float(np.nanmin(v[i_move:])) for k, v in ex.trace.arrays.items() if k.startswith("d:") and np.isfinite(v[i_move:]).any()}
    bad = {k: v for k, v in after.items() if v < FLOOR}
    assert not bad


def test_nudging_a_guarded_object_into_the_approach():
    ex = _executor("square", "place")  # beside the leaning way down from inter (the thesis's relaxed hold)
    _run_until(ex, _relaxed_hold_halfway(ex))
    heat = ex.world.region_centers["heat"]
    ee = ex.robot.forward(ex.world.q).position
    way = heat[:2] - ee[:2]
    side = np.array([-way[1], way[0]]) / np.linalg.norm(way)
    if side @ (ee[:2] - ex.scene.robot.base[:2]) < 0:
        side = -side  # the side away from the robot
    nudged = np.r_[ee[:2] + 0.5 * way + OFFSET * side, ex.scene.object_size / 2]  # beside the way down
    ex.move_object("book", nudged)
    i_nudge = len(ex.trace)
    res = ex.run()
    assert res.executed, res.failure
    assert res.final_objects["meat"]["location"] == "heat"
    d = ex.trace.distance("cylinder:book")
    assert np.isfinite(d[i_nudge:]).any()
    assert np.nanmin(d[i_nudge:]) > FLOOR  # the end-effector kept out of the book's moved cylinder
    before = np.nanmin(d[:i_nudge]) if np.isfinite(d[:i_nudge]).any() else np.inf
    assert np.nanmin(d[i_nudge:]) < before  # ...which it now had to go around
    book = np.array(res.final_objects["book"]["position"])
    assert np.linalg.norm(book - nudged) < 0.01  # and never knocked it
    assert region_of(ex.scene, ex.world, "book") is None

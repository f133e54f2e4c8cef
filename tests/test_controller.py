"""Closed-loop runs of the motion controller: q integrated from qdot every 5 ms, no simulator.

Each test builds its own small scene (a table, a few regions and objects, optional walls)."""

import numpy as np
import pinocchio as pin
import pytest

from core.control.actions import TABLE_4_1, WorldState
from core.control.controller import ControlError, MotionController
from core.control.geometry import ConeTrunk, PyramidTrunk
from core.control.params import ControllerParams
from core.planning import scene_from_dict
from core.robots import DOWN, Jaco, pointing_down
from core.steps import ActionKind, ExecutedAction, transfer_actions

HOME = [-1.5381, 3.1347, 1.3312, 3.1416, 1.8035, 0.0327]  # gripper down at (0.30, 0, 0.35)
TOL = 1e-3  # signed distances may dip this far below zero (discrete time, QP tolerance)


def small_scene(shape="square", dst=(0.05, 0.42), walls=None):
    data = {
        "name": "small",
        "object_size": 0.08,
        "regions": {"shape": shape, "square_side": 0.2, "circle_radius": 0.1},
        "objects": {"cup": {"at": "src"}, "box": {"at": "other"}},
        "locations": {
            "src": {"label": "src", "center": [0.35, 0.25]},
            "dst": {"label": "dst", "center": list(dst)},
            "other": {"label": "other", "center": [0.3, -0.3]},
        },
        "robot": {"base": [0, 0, 0], "yaw": 0.0, "home": HOME, "inter": [0.25, 0.0, 0.3],
                  "grasp_height": 0.06, "approach_height": 0.12},
        "table": {"top": 0.0, "x": [-0.5, 0.8], "y": [-0.6, 0.7], "margin": 0.005},
    }
    if walls:
        data["walls"] = walls
    return scene_from_dict(data, source="<test>")


@pytest.fixture(scope="module")
def robot():
    return Jaco(home=np.array(HOME))


def ik(robot, position, rotation, q0):
    q = np.array(q0, dtype=float)
    for _ in range(200):
        ee = robot.forward(q)
        e = np.r_[ee.position - position, pin.log3(ee.rotation @ rotation.T)]
        if np.linalg.norm(e) < 1e-10:
            break
        J = ee.jacobian
        q -= np.linalg.solve(J.T @ J + 1e-8 * np.eye(6), J.T @ e)
    return q


def run(ctrl, action, q, world, max_steps=6000, on_step=None, then=None, later=None):
    """Integrate q under the controller (``then``, ``later``: the actions after, for begin); returns
    final q, last result and per-step samples."""
    robot = ctrl.robot
    ctrl.begin(action, q, world, then, later)
    samples = []
    for k in range(max_steps):
        if on_step:
            on_step(k, world)
        res = ctrl.step(q, world)
        ee = robot.forward(q)
        samples.append(dict(p=ee.position.copy(), R=ee.rotation.copy(), approach=ee.approach.copy(), q=q.copy(), d=dict(res.distances)))
        if res.done:
            return q, res, samples
        q = q + res.qdot * ctrl.params.period
        if world.held:  # the held object hangs under the gripper
            T = np.eye(4)
            T[:3, 3] = robot.forward(q).position - [0, 0, ctrl.scene.robot.grasp_height - world.object_size / 2]
            world.objects[world.held] = T
    raise AssertionError(f"{action} did not stop within {max_steps} steps")


def check_safe(robot, samples):
    for s in samples:
        for name, v in s["d"].items():
            if not name.startswith("line"):
                assert v >= -TOL, f"{name} = {v}"
        assert robot.within_limits(s["q"])
        assert np.arccos(np.clip(s["approach"] @ DOWN, -1, 1)) <= 0.1 + TOL


def holding(scene, obj="cup"):
    world = WorldState.initial(scene)
    world.held = obj
    return world


@pytest.mark.parametrize("shape", ["square", "circle"])
def test_relaxed_hold_reaches_the_target_inside_the_region_of_interest(robot, shape):
    scene = small_scene(shape)
    ctrl = MotionController(scene, robot)
    world = holding(scene)
    q0 = np.array(HOME)
    start = robot.forward(q0).position.copy()
    q, res, samples = run(ctrl, ExecutedAction(ActionKind.RELAXED_HOLD, "cup", "dst"), q0, world)
    roi = ctrl.region_of_interest
    assert isinstance(roi, PyramidTrunk if shape == "square" else ConeTrunk)
    centre = np.array([0.05, 0.42, 0.0])
    assert np.linalg.norm(start[:2] - centre[:2]) > 0.3  # started off to the side, above
    assert res.status == "converged", res.message
    p = samples[-1]["p"]
    assert abs(p[2] - 0.06) <= 0.009  # on the target plane (grasp height over the table)
    if shape == "square":
        assert np.max(np.abs(p[:2] - centre[:2])) <= scene.target_side / 2 + TOL
    else:
        assert np.linalg.norm(p[:2] - centre[:2]) <= scene.target_radius + TOL
    assert all(roi.contains(s["p"], tol=TOL) for s in samples)
    check_safe(robot, samples)
    assert {"table", "cylinder:box", "robot_axis", "approach_cone"} <= set(res.distances)
    assert ("square_1" in res.distances) == (shape == "square") and ("point_cone" in res.distances) == (shape == "circle")
    assert "cylinder:cup" not in res.distances  # the held object has no cylinder


@pytest.mark.parametrize("shape", ["square", "circle"])
def test_relaxed_hold_at_level_all_insets_the_target_and_takes_the_relaxed_gain(robot, shape):
    """Level place: the thesis's relaxed target (L_d, r_d) and Table 6.2's gain; level all: the same
    target inset by landing_inset on every side, a square's planes at relaxed_region_eta."""
    scene = small_scene(shape)
    action = ExecutedAction(ActionKind.RELAXED_HOLD, "cup", "dst")
    sizes, gains = {}, {}
    for level in ("place", "all"):
        ctrl = MotionController(scene, robot, params=ControllerParams(relax=level))
        ctrl.begin(action, np.array(HOME), holding(scene))
        roi = ctrl.region_of_interest
        sizes[level] = roi.side if shape == "square" else roi.radius
        gains[level] = next(c for c in ctrl.constraints if c.name in ("W(pi_4..7)", "W(l_cone^point)")).eta
    inset = ctrl.cp.landing_inset
    assert sizes["place"] == pytest.approx(scene.target_side if shape == "square" else scene.target_radius)
    assert sizes["all"] == pytest.approx(sizes["place"] - (2 * inset if shape == "square" else inset))
    if shape == "square":
        assert (gains["place"], gains["all"]) == (ctrl.cp.square_eta, ctrl.cp.relaxed_region_eta)
    else:
        assert gains["place"] == gains["all"] == ctrl.cp.point_cone_eta


def test_a_hold_that_starts_on_its_carry_plane_outside_the_disk_ahead_is_the_exact_hold(robot):
    """Level all: a hold set up (again, after a replan) on the plane it carries at, outside the disk
    ahead, gets the exact hold to inter, whose first step is feasible; from below that plane it heads
    ahead as usual (a cone trunk from the start onto the disk)."""
    from core.control.actions import carry_height

    scene = small_scene()
    world = holding(scene)
    carry = carry_height(world, scene)
    assert carry < scene.robot.inter[2]  # into the empty dst: lower than inter
    hold, then = ExecutedAction(ActionKind.HOLD, "cup", "inter"), ExecutedAction(ActionKind.RELAXED_HOLD, "cup", "dst")
    for z, relaxed in ((carry, False), (carry - 0.05, True)):
        q = ik(robot, np.array([0.40, 0.05, z]), pointing_down(0.0), HOME)
        ctrl = MotionController(scene, robot, params=ControllerParams(relax="all"))
        ctrl.begin(hold, q, world, then)
        assert (ctrl.objective.kind == "plane") == relaxed
        assert (ctrl.region_of_interest is not None) == relaxed
        res = ctrl.step(q, world)
        assert res.ok, res.message


def test_move_follows_the_centre_line_to_the_grasp_pose(robot):
    scene = small_scene()
    ctrl = MotionController(scene, robot)
    world = WorldState.initial(scene)
    above = np.array([0.35, 0.25, 0.08 + 0.12])
    q0 = ik(robot, above, pointing_down(np.pi), np.array(HOME))
    q, res, samples = run(ctrl, ExecutedAction(ActionKind.MOVE, "cup", "src"), q0, world)
    assert res.status == "converged", res.message
    lines = [s["d"]["line:cup"] for s in samples]
    assert max(lines) <= 1e-3
    assert samples[-1]["p"][2] == pytest.approx(0.06, abs=0.009)
    assert "cylinder:cup" not in res.distances and "cylinder:box" in res.distances
    check_safe(robot, samples)


def test_a_whole_transfer_runs_through_table_4_1(robot):
    scene = small_scene("circle")
    ctrl = MotionController(scene, robot)
    world = WorldState.initial(scene)
    q = np.array(HOME)
    for action in transfer_actions("cup", "src", "dst"):
        q, res, samples = run(ctrl, action, q, world)
        assert res.status == "converged", res.message
        check_safe(robot, samples)
        if action.kind is ActionKind.MOVE:
            # the pre-move ends on the centre line (lateral tolerance), so the whole approach stays on it
            line = [s["d"]["line:cup"] for s in samples]
            assert max(line) <= 1e-3
        if action.kind is ActionKind.GRASP:
            world.held = "cup"
        elif action.kind is ActionKind.PLACE:
            world.held = None
            world.objects["cup"][2, 3] = world.object_size / 2  # released onto the table
    placed = world.objects["cup"][:3, 3]
    assert np.linalg.norm(placed[:2] - [0.05, 0.42]) <= scene.target_radius
    # the post-place move, relaxed at the default level all, ends clear of the object cylinders' cut plane
    assert samples[-1]["p"][2] == pytest.approx(ctrl.cp.object_cut_height + ctrl.cp.clear_margin, abs=0.009)


def test_the_controller_follows_a_region_that_moves(robot):
    scene = small_scene()
    ctrl = MotionController(scene, robot)
    world = holding(scene)

    def shift(k, w):
        if k == 60:
            w.regions["dst"] = np.array([0.12, 0.45, 0.0])

    q, res, samples = run(ctrl, ExecutedAction(ActionKind.RELAXED_HOLD, "cup", "dst"), np.array(HOME), world, on_step=shift)
    assert res.status == "converged", res.message
    assert np.max(np.abs(samples[-1]["p"][:2] - [0.12, 0.45])) <= scene.target_side / 2
    assert np.allclose(ctrl.region_of_interest.center[:2], [0.12, 0.45])


def test_target_behind_a_wall_stalls_with_a_reason(robot):
    wall = {"w": {"center": [-0.06, 0.0, 0.4], "size": [0.02, 1.2, 0.8], "normal": [1.0, 0.0, 0.0], "margin": 0.02}}
    scene = small_scene(dst=(-0.3, 0.35), walls=wall)
    for level in ("place", "all"):
        ctrl = MotionController(scene, robot, params=ControllerParams(max_steps=4000, relax=level))
        world = holding(scene)
        q, res, samples = run(ctrl, ExecutedAction(ActionKind.RELAXED_HOLD, "cup", "dst"), np.array(HOME), world)
        assert res.status == "stalled"
        assert "stalled at task error" in res.message and "relaxed hold cup @ dst" in res.message
        assert "blocked by" in res.message  # names the constraints it is pressed against
        if level == "place":  # the thesis's pyramid (gain 1) lets it reach the wall; at level all the
            assert "w (" in res.message  # relaxed gain holds it back at the robot axis first
        assert len(samples) < 4000
        check_safe(robot, samples)


def test_pose_target_behind_a_wall_stalls(robot):
    wall = {"w": {"center": [0.2, 0.0, 0.4], "size": [0.02, 1.2, 0.8], "normal": [-1.0, 0.0, 0.0], "margin": 0.02}}
    scene = small_scene(walls=wall)
    ctrl = MotionController(scene, robot, params=ControllerParams(max_steps=4000))
    world = holding(scene)
    world.regions["inter"] = np.array([0.4, 0.0, 0.3])  # beyond the wall plane x <= 0.17 - 0.05
    start = ik(robot, np.array([0.0, 0.2, 0.3]), pointing_down(np.pi), np.array(HOME))
    q, res, samples = run(ctrl, ExecutedAction(ActionKind.HOLD, "cup", "inter"), start, world)
    assert res.status == "stalled" and "w (" in res.message
    assert samples[-1]["p"][0] <= 0.12 + TOL
    check_safe(robot, samples)


def test_a_start_deep_inside_a_restricted_zone_is_reported_infeasible(robot):
    wall = {"w": {"center": [0.6, 0.0, 0.4], "size": [0.02, 1.2, 0.8], "normal": [1.0, 0.0, 0.0], "margin": 0.02}}
    scene = small_scene(walls=wall)  # the wall plane is at x = 0.63; home is at x = 0.30
    ctrl = MotionController(scene, robot)
    world = WorldState.initial(scene)
    ctrl.begin(ExecutedAction(ActionKind.PRE_MOVE, "cup", "src"), np.array(HOME), world)
    res = ctrl.step(np.array(HOME), world)
    assert res.status == "infeasible" and np.all(res.qdot == 0)
    assert "pre move cup @ src" in res.message and "w = " in res.message
    assert res.distances["w"] < -0.3


def test_gripper_actions_do_not_move_the_arm(robot):
    scene = small_scene()
    ctrl = MotionController(scene, robot)
    world = WorldState.initial(scene)
    for kind in (ActionKind.GRASP, ActionKind.PLACE):
        ctrl.begin(ExecutedAction(kind, "cup", "src"), np.array(HOME), world)
        res = ctrl.step(np.array(HOME), world)
        assert res.status == "converged" and np.all(res.qdot == 0) and "gripper" in res.message


def test_daqp_gives_the_same_motion(robot):
    scene = small_scene()
    action = ExecutedAction(ActionKind.RELAXED_HOLD, "cup", "dst")
    ends = []
    for solver in ("osqp", "daqp"):
        ctrl = MotionController(scene, robot, params=ControllerParams(solver=solver))
        q, res, samples = run(ctrl, action, np.array(HOME), holding(scene))
        assert res.status == "converged"
        ends.append(samples[-1]["p"])
    assert np.allclose(ends[0], ends[1], atol=5e-3)


def test_table_4_1_covers_every_action():
    assert set(TABLE_4_1) == set(ActionKind)
    for kind, spec in TABLE_4_1.items():
        assert (spec.objective is None) == kind.is_gripper
        for level in ("place", "all"):
            relaxed = spec.at(level)
            assert set(spec.constraints) <= set(relaxed.constraints), f"{kind.title} at {level} drops a constraint"
            assert (relaxed.objective in ("plane", "crossing")) == (relaxed.relaxation is not None)
    assert [k for k in ActionKind if TABLE_4_1[k].at("place").objective == "plane"] == [ActionKind.RELAXED_HOLD]
    assert {k for k in ActionKind if TABLE_4_1[k].at("all").objective == "plane"} == {ActionKind.HOLD, ActionKind.RELAXED_HOLD}
    assert {k for k in ActionKind if TABLE_4_1[k].at("all").objective == "crossing"} == {
        ActionKind.POST_GRASP_HOLD, ActionKind.POST_PLACE_MOVE}
    assert TABLE_4_1[ActionKind.MOVE].at("all") == TABLE_4_1[ActionKind.MOVE]  # the grasp stays exact
    with pytest.raises(ValueError, match="unknown relax level 'some'"):
        TABLE_4_1[ActionKind.HOLD].at("some")


def _in_lift_cone(ctrl, samples):
    """Every sample inside the step's lift cone: lift_radius at the start, widening by lift_slope per metre risen."""
    roi, start = ctrl.region_of_interest, samples[0]["p"]
    assert isinstance(roi, ConeTrunk) and roi.tan_phi == -ctrl.cp.lift_slope
    for s in samples:
        allowed = ctrl.cp.lift_radius + ctrl.cp.lift_slope * max(s["p"][2] - start[2], 0.0)
        assert np.linalg.norm(s["p"][:2] - start[:2]) <= allowed + TOL
        assert roi.side_distance(s["p"]) >= -TOL


def _azimuth(p):
    return float(np.arctan2(p[1], p[0]))


def test_relaxed_lift_turns_towards_the_carry_while_it_rises_in_its_lift_cone(robot):
    """Post-grasp hold at level all, a plane crossed on the way: it heads where the hold after it goes
    (the disk above the destination), inside a cone that widens as it rises, and ends as it crosses
    the exact pose's height; the base joint has turned towards the destination by then. With no step
    after it, the same step goes straight up."""
    scene = small_scene()
    src, dst = WorldState.initial(scene).region("src"), WorldState.initial(scene).region("dst")
    grasp = ik(robot, src + [0, 0, scene.robot.grasp_height], pointing_down(0.0), HOME)
    exact_z = src[2] + 0.08 + scene.robot.approach_height
    lift = ExecutedAction(ActionKind.POST_GRASP_HOLD, "cup", "src")
    ctrl = MotionController(scene, robot, params=ControllerParams(relax="all"))
    q, res, samples = run(ctrl, lift, grasp, holding(scene), then=ExecutedAction(ActionKind.HOLD, "cup", "inter"),
                          later=ExecutedAction(ActionKind.RELAXED_HOLD, "cup", "dst"))
    assert res.status == "converged" and "crossed" in res.message, res.message
    check_safe(robot, samples)
    _in_lift_cone(ctrl, samples)
    end = robot.forward(q).position
    assert end[2] >= exact_z - 1e-9 and all(s["p"][2] < exact_z for s in samples[:-1])
    turned = _azimuth(end) - _azimuth(src)
    assert np.sign(turned) == np.sign(_azimuth(dst) - _azimuth(src)) and abs(turned) > 0.05
    assert float(robot.forward(q).approach @ DOWN) > np.cos(0.05)  # held down (weighted against the turn)
    # no step after it: up to the same height, heading for the exact pose above the start
    alone = MotionController(scene, robot, params=ControllerParams(relax="all"))
    q, res, samples = run(alone, lift, grasp, holding(scene))
    assert res.status == "converged", res.message
    _in_lift_cone(alone, samples)
    assert samples[-1]["p"][2] >= exact_z - 1e-9
    assert np.linalg.norm(samples[-1]["p"][:2] - src[:2]) < 0.02


def test_relaxed_post_place_move_heads_for_the_next_object_and_crosses_the_clear_height(robot):
    """Post-place move at level all: up from the placed object inside its lift cone, heading for the
    next pre-move's pose above the next object, keeping the rotation the place left; it ends as it
    crosses the plane clear_margin above the object cylinders' cut plane (eq. 4.10), which is lower
    than the exact pose. The exact row at level place stays the thesis's: up to the approach pose."""
    scene = small_scene()
    world = WorldState.initial(scene)
    src, other = world.region("src"), world.region("other")
    place = ik(robot, src + [0, 0, scene.robot.grasp_height], pointing_down(0.0), HOME)
    ctrl = MotionController(scene, robot, params=ControllerParams(relax="all"))
    q, res, samples = run(ctrl, ExecutedAction(ActionKind.POST_PLACE_MOVE, "cup", "src"), place, world,
                          then=ExecutedAction(ActionKind.PRE_MOVE, "box", "other"))
    assert res.status == "converged" and "crossed" in res.message, res.message
    check_safe(robot, samples)
    _in_lift_cone(ctrl, samples)
    clear_z = world.object_base("cup")[2] + ctrl.cp.object_cut_height + ctrl.cp.clear_margin
    assert clear_z < world.object_top("cup")[2] + scene.robot.approach_height  # lower than the exact pose
    end = robot.forward(q)
    assert end.position[2] >= clear_z - 1e-9
    turned = _azimuth(end.position) - _azimuth(src)
    assert np.sign(turned) == np.sign(_azimuth(other) - _azimuth(src)) and abs(turned) > 0.02
    tilt = pin.log3(end.rotation @ samples[0]["R"].T)
    assert np.linalg.norm(tilt) < 0.02  # the rotation the place left
    exact = MotionController(scene, robot, params=ControllerParams(relax="place"))
    q, res, samples = run(exact, ExecutedAction(ActionKind.POST_PLACE_MOVE, "cup", "src"), place, world)
    assert res.status == "converged" and exact.region_of_interest is None
    assert samples[-1]["p"][2] == pytest.approx(world.object_top("cup")[2] + scene.robot.approach_height, abs=0.009)


def test_bad_input_gets_a_clear_message(robot):
    scene = small_scene()
    ctrl = MotionController(scene, robot)
    world = WorldState.initial(scene)
    with pytest.raises(ControlError, match="no object 'mug'"):
        ctrl.begin(ExecutedAction(ActionKind.PRE_MOVE, "mug", "src"), np.array(HOME), world)
    with pytest.raises(ControlError, match="no region 'attic'"):
        ctrl.begin(ExecutedAction(ActionKind.RELAXED_HOLD, "cup", "attic"), np.array(HOME), world)
    with pytest.raises(ControlError, match="before begin"):
        MotionController(scene, robot).step(np.array(HOME), world)
    import dataclasses

    with pytest.raises(ControlError, match="no robot/table geometry"):
        MotionController(dataclasses.replace(scene, robot=None), robot)

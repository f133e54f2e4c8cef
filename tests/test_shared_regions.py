"""Regions that hold several objects (issue 9): placing into free space, the held-object guard, picking.

The MuJoCo runs read every outcome from physics (object poses, tilt, region membership by
``core.execution.executor.region_of``), never from the controller's own targets.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from core.control.actions import WorldState
from core.control.controller import MotionController, RegionFull
from core.control.params import ControllerParams
from core.execution.executor import Executor, region_of
from core.planning import scene_from_dict
from core.scene.packing import free_spot, guard_radius, initial_layout, target_distance
from core.steps import ActionKind, ExecutedAction, transfer_actions

HOME = [-1.5381, 3.1347, 1.3312, 3.1416, 1.8035, 0.0327]
FLOOR = -1e-3  # signed distances (m) and the line-cone's angle (rad) may dip this far below zero
L = 0.08


def shared_scene(shape: str = "square", box_capacity: int = 3, at: dict | None = None, box=(0.30, 0.15)):
    """Three sources, a box (side 0.30 / radius 0.15, ``box_capacity``) and a bystander location."""
    default = {"a": "s1", "b": "s2", "c": "s3", "d": "by"}
    objects = default | (at or {})
    data = {
        "name": "shared", "object_size": L,
        "regions": {"shape": shape, "square_side": 0.2, "circle_radius": 0.1},
        "objects": {n: {"at": loc} for n, loc in default.items()},
        "locations": {"s1": {"label": "s1", "center": [0.40, 0.25]}, "s2": {"label": "s2", "center": [0.45, -0.05]},
                      "s3": {"label": "s3", "center": [0.30, -0.35]}, "box": {"label": "box", "center": [0.0, 0.45]},
                      "by": {"label": "by", "center": [-0.28, 0.40]}},
        "robot": {"base": [0, 0, 0], "yaw": 0.0, "home": HOME, "inter": [0.25, 0.0, 0.3],
                  "grasp_height": 0.06, "approach_height": 0.12},
        "table": {"top": 0.0, "x": [-0.5, 0.8], "y": [-0.6, 0.7], "margin": 0.005},
    }
    scene = scene_from_dict(data, source="<test>")
    own = dict(capacity=box_capacity, square_side=box[0], circle_radius=box[1]) if box_capacity > 1 else {}
    locations = tuple(dataclasses.replace(loc, **own) if loc.name == "box" else loc for loc in scene.locations)
    objs = tuple(dataclasses.replace(o, initial=objects[o.name]) for o in scene.objects)
    return dataclasses.replace(scene, locations=locations, objects=objs)


def tilt(world, name: str) -> float:
    return math.degrees(math.acos(min(1.0, float(world.object_rotation(name)[2, 2]))))


def moved_during(trace, first: int, last: int) -> dict[str, float]:
    """How far each object moved from the start of action ``first`` to the end of action ``last``."""
    i0, _ = trace.action_span(first)
    _, i1 = trace.action_span(last)
    pos = trace.arrays["object_position"]
    return dict(zip(trace.meta["objects"], np.linalg.norm(pos[i1 - 1] - pos[i0], axis=1).tolist()))


def assert_safe(result):
    bad = {k: v for k, v in result.min_signed_distance.items() if v < FLOOR}
    assert not bad, f"signed distances below -1 mm (-1 mrad for the line-cone): {bad}"


# ---- packing and the controller's set-up (no physics) ------------------------------------------------


def test_free_spot_fills_from_the_far_side_and_says_when_nothing_fits():
    sep = guard_radius(L, L, 0.01)
    assert sep == pytest.approx(L * math.sqrt(2) + 0.01)
    centre, side = np.zeros(3), 0.30 - L * math.sqrt(2)
    first = free_spot("square", centre, side, [], sep, (0.0, 1.0), 0.01)
    assert first.center[1] == pytest.approx(side / 2 - 0.01)  # the far edge (along +y)
    second = free_spot("square", centre, side, [first.center], sep, (0.0, 1.0), 0.01)
    assert np.linalg.norm(second.center[:2] - first.center[:2]) >= sep + 0.01 - 1e-9
    assert target_distance("square", centre, side - 0.02, second.center[:2])[0] == 0.0
    # an object at the centre of a 0.20 region leaves no room for a second one
    assert free_spot("square", centre, 0.2 - L * math.sqrt(2), [[0.0, 0.0]], sep, (1.0, 0.0), 0.01) is None


@pytest.mark.parametrize("shape", ["square", "circle"])
def test_several_objects_start_apart_in_one_location(shape):
    scene = shared_scene(shape, at={"a": "box", "b": "box", "c": "box"})
    layout = initial_layout(scene)
    pts = [layout[n] for n in "abc"]
    assert min(np.linalg.norm(p - q) for i, p in enumerate(pts) for q in pts[i + 1:]) >= guard_radius(L, L, 0.01)
    size = scene.target_side_of("box") if shape == "square" else scene.target_radius_of("box")
    assert all(target_distance(shape, scene.location("box").center, size, p)[0] == 0.0 for p in pts)
    world = WorldState.initial(scene)
    assert np.allclose(world.objects["b"][:2, 3], layout["b"])


def test_a_full_region_refuses_the_relaxed_hold_naming_what_it_holds():
    """A bowl of radius 0.13 with two cuboids at opposite sides has no disk left 12.3 cm from both."""
    scene = shared_scene("circle", box_capacity=2, at={"a": "box", "b": "box"}, box=(0.26, 0.13))
    world = WorldState.initial(scene)
    world.held = "d"
    ctrl = MotionController(scene)
    with pytest.raises(RegionFull, match=r"free space left in box cannot take the d: box holds a, b \(2 of capacity 2\)"):
        ctrl.begin(ExecutedAction(ActionKind.RELAXED_HOLD, "d", "box"), np.array(HOME), world)
    from core.execution.executor import FAILURE_REASONS

    assert "region_full" in FAILURE_REASONS


# ---- MuJoCo --------------------------------------------------------------------------------------------

@pytest.mark.sim
@pytest.mark.parametrize("shape", ["square", "circle"])
def test_three_objects_placed_one_after_another_into_one_region(shape):
    scene = shared_scene(shape)
    actions = [a for i, (o, src) in enumerate((("a", "s1"), ("b", "s2"), ("c", "s3"))) for a in transfer_actions(o, src, "box", i)]
    ex = Executor(scene, actions)
    res = ex.run()
    assert res.executed, res.failure
    world = ex.world
    for n in "abc":
        assert region_of(scene, world, n) == "box", n
        assert tilt(world, n) <= 10.0, n
    centres = [world.object_pose(n)[0][:2] for n in "abc"]
    gaps = [float(np.linalg.norm(p - q)) for i, p in enumerate(centres) for q in centres[i + 1:]]
    assert min(gaps) >= L, gaps
    for i, obj in enumerate("abc"):
        others = {k: v for k, v in moved_during(ex.trace, 8 * i, 8 * i + 7).items() if k != obj}
        assert max(others.values()) < 0.01, f"transfer {i + 1} moved {others}"
    assert_safe(res)
    assert {"guard:a", "guard:b", "free_space"} <= set(res.min_signed_distance)


def _carry(scene, obstacle=None):
    ex = Executor(scene, transfer_actions("a", "s1", "box"), controller=MotionController(scene, params=ControllerParams(relax="place")))
    if obstacle is not None:
        ex.world.move_object("d", [obstacle[0], obstacle[1], L / 2])
    return ex, ex.run()


@pytest.mark.sim
def test_a_carry_close_beside_a_standing_object_does_not_move_it():
    """The thesis's relaxed hold from inter (level place) sweeps the held object low along the
    trunk's edge. A cuboid is stood 7 cm beside that path (from a run without it) where the held
    object's bottom is below the cuboid's top: outside the end-effector's own cylinder (R = 5.66 cm),
    so only the held-object guard keeps them apart."""
    scene = shared_scene("square", box_capacity=1)
    ex, res = _carry(scene)
    assert res.executed, res.failure
    i0, i1 = ex.trace.action_span(5)
    path = ex.trace.arrays["object_position"][i0:i1, 0]
    k = int(np.flatnonzero(path[:, 2] < 0.075)[0])
    way = path[k + 5, :2] - path[k - 5, :2]
    side = np.array([way[1], -way[0]]) / np.linalg.norm(way)
    side = side if side @ path[k, :2] > 0 else -side
    obstacle = path[k, :2] + 0.07 * side
    low = path[:, 2] - L / 2 < L  # the held object's bottom below the obstacle's top
    assert np.min(np.linalg.norm(path[low, :2] - obstacle, axis=1)) <= 0.07 + 1e-6  # it would have swept into it
    ex, res = _carry(scene, obstacle)
    assert res.executed, res.failure
    assert np.linalg.norm(ex.world.object_pose("d")[0][:2] - obstacle) < 0.01
    assert tilt(ex.world, "d") < 2.0
    assert region_of(scene, ex.world, "a") == "box"
    assert_safe(res)
    assert res.min_signed_distance["guard:d"] < 0.05  # the guard was what kept it clear


@pytest.mark.sim
def test_picking_from_a_shared_region_takes_that_object_and_leaves_its_neighbours():
    scene = shared_scene("circle", at={"a": "box", "b": "box", "c": "box"})
    ex = Executor(scene, transfer_actions("b", "box", "s2"))
    start = {n: ex.world.object_pose(n)[0].copy() for n in "ac"}
    res = ex.run()
    assert res.executed, res.failure
    assert region_of(scene, ex.world, "b") == "s2"
    for n in "ac":
        assert np.linalg.norm(ex.world.object_pose(n)[0] - start[n]) < 0.01, n
        assert region_of(scene, ex.world, n) == "box"
    assert_safe(res)


def test_the_studio_draws_the_guards_as_their_own_primitive_family():
    from core.control.constraints import HeldObjectGuard, ObjectCylinders
    from studio.panels import PRIMITIVES
    from studio.primitives import COLOURS, families

    bases = np.array([[0.1, 0.4, 0.0]])
    guard = HeldObjectGuard(["a"], bases, 0.123, 0.13, 0.5, 5.0, 5.0)
    cylinders = ObjectCylinders(["a"], bases, 0.0566, 0.15, 5.0, 5.0)
    groups = families([guard, cylinders])
    assert groups["guards"] == [guard] and groups["cylinders"] == [cylinders]
    assert set(PRIMITIVES) == set(COLOURS)
    (cyl, cut), = guard.geometry
    assert cyl.radius == pytest.approx(0.123) and cut.offset == pytest.approx(0.13)

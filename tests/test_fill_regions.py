"""Landing that keeps room (issue 19, section 2): every shared region of ``tidy`` filled to its
capacity, starting empty, in every order of objects, in both shapes, executed in MuJoCo.

Each relaxed hold into a shared region lands at a slot that leaves room for the rest of the
capacity (:meth:`core.control.landing.LandingPlanner.keeping_spot`), not wherever the descent
reaches first. The check reads MuJoCo poses only: every object inside its region
(:func:`core.execution.executor.region_of`), centres at least one side apart, upright, nothing below -1 mm.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from core.execution.executor import Executor, region_of
from core.planning import load_scene
from core.steps import transfer_actions

L = 0.08
BOX = ("pen", "pencil", "cup")
"""The box (capacity 3) takes these in every one of their 6 orders."""
BOWL_AND_TRAY = (("apple", "pear"), ("pen", "pencil"))
"""The bowl and the tray (capacity 2 each) take these pairs in both orders, in one run."""
SERVO_LAG = {"circle-bowl-tray-plain": "everything lands inside, apart and upright, but a point-cone reaches -1.06 mm: "
             "the servo lag at the cone's rim (issue 19, section 5), not fixed yet"}
"""Known failures, strict: each must still fail (the margin), so a fix shows."""


def fill_cases():
    for shape in ("square", "circle"):
        for order in itertools.permutations(BOX):
            yield pytest.param(shape, (("box", order),), id=f"{shape}-box-{'-'.join(order)}")
        for flip in (False, True):
            pairs = [p[::-1] if flip else p for p in BOWL_AND_TRAY]
            case = f"{shape}-bowl-tray-{'flipped' if flip else 'plain'}"
            marks = [pytest.mark.xfail(strict=True, reason=SERVO_LAG[case])] if case in SERVO_LAG else []
            yield pytest.param(shape, (("bowl", pairs[0]), ("tray", pairs[1])), id=case, marks=marks)


def test_touchdown_reads_the_plane_part_of_a_turning_relaxed_hold():
    """A relaxed hold into a shared region holds a landing yaw (eq. 4.24 with eq. 4.1's rotation rows);
    its touchdown asks the distance to the plane alone: 90 degrees still to turn do not count."""
    from core.control.geometry import Plane
    from core.control.objectives import PlaneDistanceObjective
    from core.robots import Jaco

    robot = Jaco()
    ee = robot.forward(robot.random_configuration(np.random.default_rng(3)))
    turn = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    height = float(ee.position[2]) - 0.004
    held = PlaneDistanceObjective(Plane(np.array([0.0, 0.0, 1.0]), height), rotation=ee.rotation @ turn)
    err, _ = held.evaluate(ee)
    assert held.distance_error == pytest.approx(0.004) and float(np.linalg.norm(err)) > 1.5
    plain = PlaneDistanceObjective(Plane(np.array([0.0, 0.0, 1.0]), height))
    err, _ = plain.evaluate(ee)
    assert plain.distance_error == pytest.approx(float(np.linalg.norm(err)))  # one row: the same as before


@pytest.mark.sim
@pytest.mark.parametrize("shape, fills", list(fill_cases()))
def test_every_shared_region_fills_to_its_capacity_in_every_order(shape, fills):
    scene = load_scene("tidy").with_regions(shape)
    start = scene.initial_placement
    actions, k = [], 0
    for region, order in fills:
        assert len(order) == scene.capacity_of(region)
        for obj in order:
            actions += transfer_actions(obj, start[obj], region, k)
            k += 1
    ex = Executor(scene, actions)
    res = ex.run()
    assert res.executed, res.failure
    world = ex.world
    for region, order in fills:
        for obj in order:
            assert region_of(scene, world, obj) == region, (obj, region)
            assert math.degrees(math.acos(min(1.0, float(world.object_rotation(obj)[2, 2])))) < 2.0, obj
        centres = [world.object_pose(o)[0][:2] for o in order]
        gaps = [float(np.linalg.norm(p - q)) for p, q in itertools.combinations(centres, 2)]
        assert min(gaps) >= L, (region, gaps)
    bad = {c: v for c, v in res.min_signed_distance.items() if v < -1e-3}
    assert not bad, bad

"""Objects of any shape in closed loop (issue 20), checked from MuJoCo: a box, a tall cylinder and a
mesh each carried into a region in both region shapes (inside the target, upright by its body frame's
z axis, no constraint below -1 mm, the neighbours unmoved, the pads closed across the grasp width),
and a tall bottle carried past a neighbour without touching it."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

from core.execution.executor import Executor, region_of, tilt
from core.planning import scene_from_dict
from core.planning.planner import plan_task
from core.scene import SCENES_DIR
from core.sim.world import object_geom_name
from core.steps import ActionKind

pytestmark = pytest.mark.sim

SHAPES = {
    "box": {"shape": "box", "size": [0.10, 0.06, 0.07]},
    "cylinder": {"shape": "cylinder", "radius": 0.03, "height": 0.18},
    "mesh": {"mesh": "meshes/mug.stl"},
}
DISTANCE_FLOOR = -1e-3
UPRIGHT = np.radians(3.0)
"""A placed object stands within 3° of upright (its body z axis, read from MuJoCo)."""


def scene_with(**objects):
    data = tomllib.loads((SCENES_DIR / "assistive.toml").read_text())
    for name, keys in objects.items():
        data["objects"][name].update(keys)
    return data


def build(data, regions):
    return scene_from_dict(data, source=str(SCENES_DIR / "assistive.toml")).with_regions(regions)


def pad_gap(world, name: str) -> float:
    """How far apart (along the end-effector's closing axis y) the two pads touch object ``name``:
    the mean of each pad's MuJoCo contact points with it."""
    m, d = world.model, world.data
    _, R = world.ee_pose()
    obj = m.geom(object_geom_name(name)).id
    sides = []
    for pads in world._ids.finger_geoms:  # each finger's pad geoms (core.sim.robot.pad_geoms_of)
        pts = [d.contact.pos[i] for i in range(d.ncon)
               if obj in (int(d.contact.geom[i][0]), int(d.contact.geom[i][1]))
               and {int(d.contact.geom[i][0]), int(d.contact.geom[i][1])} - {obj} <= set(pads)]
        sides.append(np.mean(pts, axis=0) @ R[:, 1])
    return abs(float(sides[0] - sides[1]))


class Transfer:
    """``meat`` as ``shape`` carried from prep into the free person spot (the book stands at pers1)."""

    def __init__(self, shape: str, regions: str):
        self.scene = build(scene_with(meat=SHAPES[shape]), regions)
        plan = plan_task(self.scene, "F(meat.pers)").plan
        ex = self.ex = Executor(self.scene, plan.actions)
        world = ex.world
        self.start = {n: p.copy() for n, (p, _) in world.object_poses().items()}
        self.gaps = []
        while True:
            index = ex.index
            report = ex.step()
            action = plan.actions[index] if index < len(plan.actions) else None
            if action is not None and action.kind is ActionKind.GRASP and report.status in ("action_done", "done"):
                self.gaps.append((pad_gap(world, "meat"), world.is_grasped("meat"), world.finger_angles.copy()))
            if report.status in ("done", "failed"):
                break
        self.result = ex.result()
        self.destination = plan.actions[-1].location if plan.actions[-1].location else None


CASES = [(s, r) for s in SHAPES for r in ("square", "circle")]


@pytest.fixture(scope="module", params=CASES, ids=[f"{s}-{r}" for s, r in CASES])
def transfer(request):
    return Transfer(*request.param)


def test_each_shape_lands_inside_the_target_upright_by_its_body_frame(transfer):
    ex = transfer.ex
    assert transfer.result.executed, transfer.result.failure
    assert region_of(transfer.scene, ex.world, "meat") == "pers2"
    assert tilt(ex.world.object_rotation("meat")) < UPRIGHT
    # the centre lies in the relaxed target for this object: L_d = L - 2 r, r_d = R - r (§6.3.1)
    centre = ex.world.object_pose("meat")[0][:2] - ex.world.region_centers["pers2"][:2]
    scene = transfer.scene
    if scene.region_shape == "square":
        assert np.max(np.abs(centre)) <= scene.target_side_of("pers2", "meat") / 2 + 2e-3
    else:
        assert np.hypot(*centre) <= scene.target_radius_of("pers2", "meat") + 2e-3


def test_no_constraint_goes_below_minus_one_millimetre(transfer):
    worst = transfer.result.min_signed_distance
    assert worst and min(worst.values()) >= DISTANCE_FLOOR, sorted(worst.items(), key=lambda kv: kv[1])[:3]


def test_the_neighbours_stay_where_they_were(transfer):
    now = transfer.ex.world.object_poses()
    for name, p in transfer.start.items():
        if name != "meat":
            assert np.linalg.norm(now[name][0] - p) < 2e-3, name


def test_the_pads_close_across_the_grasp_width_within_the_opening(transfer):
    (gap, grasped, fingers), = transfer.gaps
    shape = transfer.scene.object("meat").geometry
    assert grasped
    assert gap == pytest.approx(shape.grasp_width, abs=4e-3), (gap, shape.grasp_width)
    assert np.all(fingers < transfer.ex.world.config.finger_closed - 0.05)  # stopped by the object, not the joint limit


@pytest.mark.parametrize("regions", ["square", "circle"])
def test_a_tall_bottle_is_carried_past_a_neighbour_without_touching_it(regions):
    """The bottle (18 cm) goes from the pen spot to pers1 past the book at pers2: the straight way
    passes 8.7 cm from the book's centre, the sum of the two footprint radii. No MuJoCo contact
    between the two at any step, and the book does not move."""
    data = scene_with(pen=SHAPES["cylinder"])
    data["objects"]["book"]["at"] = "pers2"
    scene = build(data, regions)
    plan = plan_task(scene, "F(pen.pers1)" if "pers1" in scene.labels else "F(pen.pers & book.pers)").plan
    assert plan is not None
    ex = Executor(scene, plan.actions)
    world = ex.world
    bottle, book = world.model.geom(object_geom_name("pen")).id, world.model.geom(object_geom_name("book")).id
    start = world.object_pose("book")[0].copy()
    touched, carried = 0, 0
    while True:
        report = ex.step()
        pairs = world.data.contact.geom
        touched += int(any({int(a), int(b)} == {bottle, book} for a, b in pairs))
        carried += int(ex.held == "pen")
        if report.status in ("done", "failed"):
            break
    result = ex.result()
    assert result.executed, result.failure
    assert carried > 100 and touched == 0
    assert np.linalg.norm(world.object_pose("book")[0] - start) < 1e-3
    assert region_of(scene, world, "pen") == "pers1"
    assert tilt(world.object_rotation("pen")) < UPRIGHT
    assert min(result.min_signed_distance.values()) >= DISTANCE_FLOOR

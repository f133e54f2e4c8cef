"""Thesis tasks 1-4 (eqs. 6.1-6.4) planned and executed end to end in MuJoCo, both region shapes.

Each run is executed once per module (30-70 s of simulated time, a few seconds of wall time) and
checked against the issue's "done when": the plan runs to the end, every object ends inside the
region its last transfer named (whole footprint, resting, upright within 10°), the placements seen in
the simulation satisfy the formula, no object that was not being moved is displaced by more than
1 cm, and no constraint's signed distance goes below -1 mm.
"""

from __future__ import annotations

import numpy as np
import pytest

from core.executor import Executor, region_of
from core.ltl import Automaton
from core.planner import THESIS_TASKS, plan_task
from core.scene import INTER, load_scene
from core.steps import ActionKind

TASKS = THESIS_TASKS
CASES = [(task, shape) for task in TASKS for shape in ("square", "circle")]
DISTANCE_FLOOR = -1e-3
"""No signed distance (m) below -1 mm; the line-cone value is an angle: no more than 1 mrad past its limit."""

pytestmark = pytest.mark.sim


class Run:
    """One executed task with the placements observed after every action."""

    def __init__(self, task: int, shape: str):
        self.scene = load_scene("assistive", regions=shape)
        self.formula = TASKS[task]
        self.planning = plan_task(self.scene, self.formula)
        assert self.planning.plan is not None, self.planning.reason
        self.executor = Executor(self.scene, self.planning.plan.actions)
        world = self.executor.world
        self.observed = [self._placement()]
        self.boundary_positions = [{n: p.copy() for n, (p, _) in world.object_poses().items()}]
        while True:
            report = self.executor.step()
            if report.status in ("action_done", "done", "failed"):
                self.observed.append(self._placement())
                self.boundary_positions.append({n: p.copy() for n, (p, _) in world.object_poses().items()})
            if report.status in ("done", "failed"):
                break
        self.result = self.executor.result()

    def _placement(self) -> dict[str, str | None]:
        ex = self.executor
        return {n: (INTER if n == ex.held else region_of(self.scene, ex.world, n)) for n in self.scene.object_names}


@pytest.fixture(scope="module", params=CASES, ids=[f"task{t}-{s}" for t, s in CASES])
def run(request):
    return Run(*request.param)


def test_the_plan_runs_to_the_end(run):
    assert run.result.executed, run.result.failure
    assert run.result.failure is None
    assert all(r.status == "done" for r in run.result.records)
    assert len(run.result.records) == len(run.planning.plan.actions)
    grasps = [e for e in run.result.trace.events if e["kind"] == "grasp"]
    assert len(grasps) == len(run.planning.plan.transfers)


def test_every_object_ends_in_the_region_its_last_transfer_named(run):
    last = dict(run.scene.initial_placement)
    for t in run.planning.plan.transfers:
        last[t.object] = t.dst
    for name, where in run.result.final_objects.items():
        assert where["location"] == last[name], f"{name} ended at {where['position']} ({where['location']}), expected {last[name]}"


def test_the_observed_placements_satisfy_the_formula(run):
    aut = Automaton.from_formula(run.formula)
    scene = run.scene
    word = [[f"{o}.{scene.label_of(loc)}" for o, loc in placement.items() if loc not in (None, INTER)] for placement in run.observed]
    states = aut.run(word)
    assert None not in states
    assert set(states) & aut.goal, f"automaton run {states} never accepts; word {word}"
    assert all(loc is not None for placement in run.observed for loc in placement.values()), "an object left every region"


def test_objects_not_being_moved_stay_put(run):
    actions = run.planning.plan.actions
    for i, action in enumerate(actions):
        before, after = run.boundary_positions[i], run.boundary_positions[i + 1]
        for name in run.scene.object_names:
            if name == action.object and action.kind not in (ActionKind.PRE_MOVE, ActionKind.MOVE):
                continue
            moved = float(np.linalg.norm(after[name] - before[name]))
            assert moved < 0.01, f"{action}: the {name} moved {moved * 100:.1f} cm"


BOUNDARY_RIDERS = ("approach_cone", "point_cone")
"""Constraints the controller rides along for whole actions (the relaxed hold tilts the gripper to the
cone limit and slides down the cone trunk's side); checked separately below."""


def test_no_collision_constraint_is_violated(run):
    worst = run.result.min_signed_distance
    assert {"table", "right_wall", "front_wall", "robot_axis"} <= set(worst)
    assert any(k.startswith("cylinder:") for k in worst)
    bad = {k: v for k, v in worst.items() if v < DISTANCE_FLOOR and k not in BOUNDARY_RIDERS}
    assert not bad, f"signed distances below -1 mm: {bad}"


def test_the_cone_constraints_hold_within_1_mm(run):
    worst = run.result.min_signed_distance
    bad = {k: v for k, v in worst.items() if v < DISTANCE_FLOOR and k in BOUNDARY_RIDERS}
    assert not bad, f"signed distances below -1 mm (point-cone) or -1 mrad (line-cone): {bad}"


def test_the_grasp_holds_from_grasp_to_place(run):
    """No slipping: the held cuboid stays within 1 cm of where it sat in the gripper at the grasp."""
    trace = run.result.trace
    a, objects = trace.arrays, trace.meta["objects"]
    events = [e for e in trace.events if e["kind"] in ("grasp", "place")]
    assert [e["kind"] for e in events] == ["grasp", "place"] * (len(events) // 2)
    for grasp, place in zip(events[::2], events[1::2]):
        i0, i1 = np.searchsorted(a["time"], grasp["time"]), np.searchsorted(a["time"], place["time"]) - 1
        j = objects.index(grasp["object"])
        rel = np.einsum("nji,nj->ni", a["ee_rotation"][i0:i1], a["object_position"][i0:i1, j] - a["ee_position"][i0:i1])
        drift = np.linalg.norm(rel - rel[0], axis=1).max()
        assert drift < 0.01, f"the {grasp['object']} slipped {drift * 1000:.1f} mm in the gripper"

"""Thesis tasks 1-4 (eqs. 6.1-6.4) planned and executed end to end in MuJoCo, both region shapes.

Each run is executed once per module (25-70 s of simulated time, a few seconds of wall time) and
checked against the issue's "done when": the plan runs to the end, every object ends inside the
region its last transfer named (whole footprint, resting, upright within 10°), the placements seen in
the simulation satisfy the formula, no object that was not being moved is displaced by more than
1 cm, no constraint's signed distance goes below -1 mm, and every relaxed step's end-effector path
stays inside its region of interest. All eight runs use the default relax level (``all``: every
relaxable step relaxed); task 1 in both shapes also runs at level ``place`` (the thesis's one
relaxed step).
"""

from __future__ import annotations

import numpy as np
import pytest

from core.control.controller import MotionController
from core.control.geometry import ConeTrunk
from core.control.params import ControllerParams
from core.execution.executor import Executor, region_of
from core.planning import load_scene
from core.planning.ltl import Automaton
from core.planning.planner import THESIS_TASKS, plan_task
from core.scene import INTER
from core.steps import ActionKind

TASKS = THESIS_TASKS
DEFAULT = ControllerParams().relax
CASES = [(task, shape, DEFAULT) for task in TASKS for shape in ("square", "circle")]
CASES += [(1, shape, "place") for shape in ("square", "circle") if DEFAULT != "place"]
DISTANCE_FLOOR = -1e-3
"""No signed distance (m) below -1 mm; the line-cone value is an angle: no more than 1 mrad past its limit."""

pytestmark = pytest.mark.sim


class Run:
    """One executed task with the placements observed after every action."""

    def __init__(self, task: int, shape: str, relax: str):
        self.scene = load_scene("assistive", regions=shape)
        self.formula = TASKS[task]
        self.planning = plan_task(self.scene, self.formula)
        assert self.planning.plan is not None, self.planning.reason
        ctrl = MotionController(self.scene, params=ControllerParams(relax=relax))
        self.executor = Executor(self.scene, self.planning.plan.actions, controller=ctrl)
        world = self.executor.world
        self.observed = [self._placement()]
        self.boundary_positions = [{n: p.copy() for n, (p, _) in world.object_poses().items()}]
        self.regions_of_interest = {}  # action index -> the region of interest its controller set up
        self.let_go = {}  # place index -> control periods it ran after the object was free (MuJoCo's fingers and contacts)
        opening = self.executor.config.release_opening
        while True:
            index = self.executor.index
            report = self.executor.step()
            action = self.planning.plan.actions[index]
            if action.kind is ActionKind.PLACE:
                free = np.abs(world.finger_angles - world.config.finger_open).max() <= opening and not any(world.finger_contacts(action.object))
                self.let_go[index] = self.let_go.get(index, 0) + int(free)
            if ctrl.region_of_interest is not None and ctrl.action is self.planning.plan.actions[index]:
                self.regions_of_interest[index] = ctrl.region_of_interest
            if report.status in ("action_done", "done", "failed"):
                self.observed.append(self._placement())
                self.boundary_positions.append({n: p.copy() for n, (p, _) in world.object_poses().items()})
            if report.status in ("done", "failed"):
                break
        self.result = self.executor.result()

    def _placement(self) -> dict[str, str | None]:
        ex = self.executor
        return {n: (INTER if n == ex.held else region_of(self.scene, ex.world, n)) for n in self.scene.object_names}


@pytest.fixture(scope="module", params=CASES, ids=[f"task{t}-{s}-{r}" for t, s, r in CASES])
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


def test_the_place_lets_go_before_the_arm_leaves(run):
    """What a place must achieve is the release (Table 4.1): over the post-place move that follows it,
    the object just placed stays where it was put (read from the physics: the fingers did not drag it
    up or over). At level ``all`` the place ends on release: in the first control period in which the
    fingers are open and touch it no more; at level ``place`` it goes on opening for its fixed time."""
    actions = run.planning.plan.actions
    for i, action in enumerate(actions):
        if action.kind is not ActionKind.PLACE:
            continue
        if run.executor.controller.params.relax == "all":
            assert run.let_go[i] == 1, f"{action}: {run.let_go[i]} control periods with the object free (1: it ended on release)"
        else:
            assert run.let_go[i] > 1, f"{action}: ended as soon as the object was free (level place opens for its fixed time)"
        if i + 1 < len(actions) and actions[i + 1].kind is ActionKind.POST_PLACE_MOVE:
            before, after = run.boundary_positions[i + 1], run.boundary_positions[i + 2]
            moved = float(np.linalg.norm(after[action.object] - before[action.object]))
            assert moved < 0.002, f"{actions[i + 1]}: the {action.object} moved {moved * 1000:.1f} mm as the arm left it"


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


def test_every_relaxed_step_stays_inside_its_region_of_interest(run):
    """The end-effector path of each relaxed step lies in the region of interest (§5.4) set up for
    it, within 1 mm measured perpendicular to the region's side (geometry from core.control.geometry, not the
    constraint rows), and the step ends on its target plane."""
    trace, actions = run.result.trace, run.planning.plan.actions
    relaxed = {i for i, a in enumerate(actions) if a.kind is ActionKind.RELAXED_HOLD}
    assert relaxed <= set(run.regions_of_interest)
    if run.executor.controller.params.relax == "all":  # every step of the relaxed column had its region
        kinds = {actions[i].kind for i in run.regions_of_interest}
        assert {ActionKind.POST_GRASP_HOLD, ActionKind.HOLD, ActionKind.RELAXED_HOLD, ActionKind.POST_PLACE_MOVE} <= kinds
        if run.scene.region_shape == "circle":  # into an empty circular region the relaxed hold leans (ahead_lean)
            assert any(actions[i].kind is ActionKind.RELAXED_HOLD and roi.tan_phi > 0.3 for i, roi in run.regions_of_interest.items())
    for index, roi in run.regions_of_interest.items():
        start, stop = trace.action_span(index)
        path = trace.arrays["ee_position"][start:stop]
        scale = 1.0 / np.sqrt(1.0 + roi.tan_phi**2) if isinstance(roi, ConeTrunk) else 1.0
        side = np.array([roi.side_distance(p) for p in path]) * scale
        assert side.min() >= DISTANCE_FLOOR, f"{actions[index]}: the path leaves its region by {-side.min() * 1000:.1f} mm"
        end = roi.target_plane.distance(path[-1])
        assert end <= 0.02, f"{actions[index]}: ended {end * 1000:.0f} mm from its target plane"


def test_the_time_per_action_kind_adds_up_and_respects_the_joint_floor(run):
    """The execution benchmark's breakdown (core.bench.execution.action_seconds): the seconds of the
    action kinds add up to the run's simulated time, and no kind is faster than its joint floor (the
    joint displacements over the velocity limits of the robot model), which the arm cannot beat."""
    from core.bench.execution import action_seconds

    per = action_seconds(run.result, run.executor.controller.robot.velocity_limit)
    assert set(per) == {a.kind.value for a in run.planning.plan.actions}
    assert sum(v["seconds"] for v in per.values()) == pytest.approx(run.result.sim_seconds, abs=1e-6)
    for kind, v in per.items():
        assert 0.0 <= v["joint_floor"] <= v["seconds"] + 0.02, f"{kind}: {v}"

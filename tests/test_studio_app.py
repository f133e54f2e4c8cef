"""The studio's app logic with a real viser server, planner and MuJoCo run, and no browser."""

from __future__ import annotations

import time

import numpy as np
import pytest
import viser

from core.planning import load_scene
from core.planning.ltl import Automaton
from core.planning.planner import PlanResult
from studio.__main__ import main
from studio.app import Studio
from studio.browser import free_port
from studio.placement import dfa_state_after, placement_of
from studio.planning import PlanningOutcome
from studio.run_state import Event, Phase
from studio.scene_view import REGION_HANDLE_OFFSET

THESIS_TASKS = load_scene("assistive").tasks



@pytest.fixture
def server():
    s = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    yield s
    s.stop()


@pytest.fixture
def studio(server):
    s = Studio(server, load_scene("assistive"), speed=8.0)
    yield s
    s.close()


def wait_for(pred, timeout=30.0, what="condition", studio=None):
    """Poll ``pred``; with ``studio``, handle its run reports as the stream loop would."""
    deadline = time.monotonic() + timeout  # a wait, not a speed check
    while True:
        if studio is not None:
            studio.run_tab.pump()
        if pred():
            return
        if time.monotonic() > deadline:
            pytest.fail(f"timed out waiting for {what}")
        time.sleep(0.02)


def plan(studio: Studio, formula: str) -> None:
    studio.ui.formula.value = formula
    studio.commands["plan"]()
    studio.planning.wait(30)
    wait_for(lambda: studio.machine.phase is not Phase.PLANNING, what="planning to finish")


def test_plan_task_1_shows_plan_automaton_and_stats(studio):
    studio.task_tab.choose_preset("Task 1")
    assert studio.ui.formula.value == THESIS_TASKS[0].formula
    plan(studio, studio.ui.formula.value)
    assert studio.machine.phase is Phase.READY
    html = studio.ui.plan_view.content
    assert 'data-studio="plan"' in html and "move the meat from prep to heat" in html
    assert html.count("data-action=") == len(studio.plan.actions) == 8 * len(studio.plan.transfers)
    assert "product nodes explored" in html and "automaton 3 states / 5 edges" in html
    svg = studio.ui.automaton.content
    assert svg.count('class="state') == 3 and 'class="edge run"' in svg
    assert studio.ui.task_error.content == ""
    a = studio.outcome.result.automaton
    states = [dfa_state_after(studio.plan, k) for k in range(len(studio.plan.transfers) + 1)]
    assert states[0] == studio.plan.dfa_run[0] and states[-1] in a.goal
    assert all(s not in a.goal for s in states[:-1])  # the shortest plan is accepted only at its end
    # the pruned view draws the other automaton, without the run
    studio.ui.show_pruned.value = True
    studio.task_tab.draw_automaton()
    assert "pruned automaton" in studio.ui.automaton.content


def test_the_bound_field_plans_weighted_and_the_plan_shows_its_proven_gap(studio):
    """The task panel's Bound (x optimum) field reaches plan_task; the plan's stats line says how far
    from optimal it is proven to be, as the CLI does (core.planning.planner.optimality_text)."""
    plan(studio, THESIS_TASKS[0].formula)
    assert "proven optimal" in studio.ui.plan_view.content and studio.plan.edges == 29
    studio.ui.bound.value = 3.0
    plan(studio, THESIS_TASKS[0].formula)
    stats = studio.outcome.result.stats
    assert stats["bound"] == 3.0 and 29 <= studio.plan.edges <= 3 * 29 and stats["lower_bound"] <= 29
    assert ("bound 3: within" in studio.ui.plan_view.content) == (stats["gap"] > 1.0)
    studio.ui.bound.value = 0.2  # not a valid W: the optimal plan
    assert studio.task_tab.bound() == 1.0


@pytest.mark.parametrize(
    "formula, expect",
    [
        ("F(meat.heat &", "error-position"),
        ("F meat.oven", "oven"),
        ("   ", "empty"),
        ("F meat.heat & " * 300, "characters"),
        ("F(<img src=x onerror=alert(1)>)", "Cannot plan"),
    ],
)
def test_bad_formulas_are_reported_inline(studio, formula, expect):
    plan(studio, formula)
    err = studio.ui.task_error.content
    assert expect in err, err
    assert "<img" not in err
    assert studio.machine.phase is Phase.IDLE and studio.plan is None


def test_no_plan_and_cancelled_outcomes(studio):
    plan(studio, "F(meat.heat & meat.cool)")
    assert studio.machine.phase is Phase.IDLE
    assert "no plan" in studio.ui.task_error.content
    # what Cancel gives (a real search on this scene finishes before its first cancel check)
    automaton = Automaton.from_formula(THESIS_TASKS[3].formula)
    result = PlanResult(THESIS_TASKS[3].formula, "cancelled", automaton, None, "cancelled after 512 explored nodes")
    studio.machine.fire(Event.PLAN)
    assert studio.machine.phase is Phase.PLANNING
    studio.task_tab.planning_done(PlanningOutcome(THESIS_TASKS[3].formula, result=result))
    assert studio.machine.phase is Phase.IDLE
    assert "cancelled" in studio.ui.task_error.content


def test_buttons_pressed_out_of_order_are_refused_in_the_page(studio):
    for name, phrase in [("run", "no plan"), ("step", "no plan"), ("pause", "nothing is running"),
                         ("cancel", "no planning")]:
        studio.commands[name]()  # never raises
        assert phrase in studio.ui.run_status.content
    studio.run_tab.set_speed("8×")
    with pytest.raises(Exception, match="speed"):
        studio.run_tab.set_speed("warp")
    assert studio.machine.phase is Phase.IDLE


def test_step_run_drag_and_reset(studio):
    plan(studio, THESIS_TASKS[0].formula)
    studio.commands["step"]()
    assert studio.machine.phase is Phase.STEPPING
    wait_for(lambda: studio.machine.phase is Phase.PAUSED, what="one action", studio=studio)
    assert studio.live.snapshot().action_index == 1
    studio.tick()
    assert 'class="current" data-action="1"' in studio.ui.plan_view.content

    # drag the book's destination region: the simulated world moves it at once
    transfer = studio.plan.transfers[0]
    gizmo = studio.handles.region_gizmos[transfer.dst]
    target = studio.region_centres[transfer.dst] + np.array([0.03, 0.0, 0.0])
    gizmo.position = tuple(target + REGION_HANDLE_OFFSET)
    studio.dragging.drag_region(transfer.dst, viser.TransformControlsEvent(None, None, gizmo, "end"))
    assert np.allclose(studio.live.runner.executor.world.region_centers[transfer.dst][:2], target[:2])

    # step up to the relaxed hold, then run it slowly: its region of interest is drawn, the plots fill
    relaxed = next(i for i, a in enumerate(studio.plan.actions) if a.kind.value == "relaxed_hold")
    while studio.live.snapshot().action_index < relaxed:
        studio.commands["step"]()
        wait_for(lambda: studio.machine.phase is Phase.PAUSED, what="one action", studio=studio)
    studio.run_tab.set_speed("0.25×")
    studio.commands["run"]()
    assert studio.machine.phase is Phase.RUNNING
    wait_for(lambda: studio.live.snapshot().region_of_interest is not None, 30, "the relaxed hold")
    for _ in range(3):
        studio._last_plot = 0.0
        studio.tick()
        time.sleep(0.05)
    studio.commands["pause"]()
    assert studio.machine.phase is Phase.PAUSED
    assert studio.live.snapshot().action_index == relaxed
    assert studio.stage.trunk_handle is not None
    assert len(studio.plots.handles["error"].data[0]) >= 2
    assert "relaxed hold" in studio.plots.caption.content

    studio.commands["reset"]()
    assert studio.machine.phase is Phase.READY and studio.live is None
    studio.tick()
    start = studio.scene.location(studio.scene.object(transfer.object).initial).center
    assert np.allclose(studio.handles.objects[transfer.object].position[:2], start[:2])


def test_plan_pressed_during_a_run_replaces_it(studio):
    plan(studio, THESIS_TASKS[0].formula)
    studio.commands["run"]()
    wait_for(lambda: studio.live.sim_time > 0.5, what="the run to start")
    first = studio.plan_count
    wait_for(lambda: (studio.tick(), studio.stage.trail_handle is not None)[1], what="the trail to be drawn")
    plan(studio, THESIS_TASKS[1].formula)  # the run's thread must not deadlock with the planner's
    assert studio.machine.phase is Phase.READY and studio.plan_count == first + 1 and studio.live is None
    assert "move the book from pers1 to book" in studio.ui.plan_view.content
    # every tab shares the run status: the run was stopped by the new plan, not silently made READY
    assert "stopped: a new plan was made" in studio.ui.run_status.content
    assert studio.stage.trail == [] and studio.stage.trail_handle is None  # the old run's trail is gone
    # a plan with no run before it just says ready
    plan(studio, THESIS_TASKS[0].formula)
    assert "stopped" not in studio.ui.run_status.content and 'data-phase="ready"' in studio.ui.run_status.content


def test_a_formula_that_already_holds_counts_no_transfer(studio):
    plan(studio, "F meat.prep")
    html = studio.ui.plan_view.content
    assert "(0 transfers, 0 actions)" in html and "already holds" in html and "<li>" not in html


def test_region_shape_switch_and_replan_from_current_state(studio):
    plan(studio, THESIS_TASKS[0].formula)
    studio.run_tab.set_region_shape("circle")
    assert studio.scene.region_shape == "circle"
    assert type(studio.handles.regions["heat"]).__name__ == "CylinderHandle"
    assert studio.machine.phase is Phase.READY
    # move the meat (before any run) onto the cool region and plan again from there
    cool = studio.region_centres["cool"]
    gizmo = studio.handles.object_gizmos["meat"]
    gizmo.position = (cool[0] + 0.01, cool[1], 0.04)
    studio.dragging.drag_object("meat", viser.TransformControlsEvent(None, None, gizmo, "end"))
    studio.commands["replan"]()
    studio.planning.wait(30)
    wait_for(lambda: studio.machine.phase is not Phase.PLANNING)
    assert studio.machine.phase is Phase.READY
    assert "move the meat from cool" in studio.ui.plan_view.content


def test_placement_of_positions():
    scene = load_scene("assistive")
    centres = {loc.name: loc.center for loc in scene.locations}
    heat = scene.location("heat").center
    got = placement_of(scene, {"meat": heat + [0.09, 0, 0.04], "pen": heat + [0.11, 0, 0.04]}, centres)
    assert got == {"meat": "heat", "pen": None}
    circle = scene.with_regions("circle")
    assert placement_of(circle, {"meat": heat + [0.08, 0.08, 0.04]}, centres) == {"meat": None}


def test_command_line_rejects_bad_arguments(capsys):
    assert main(["--scene", "no_such_scene"]) == 2
    assert "no scene" in capsys.readouterr().err
    with pytest.raises(SystemExit) as e:
        main(["--speed", "3"])
    assert e.value.code == 2


def test_server_starts_warns_off_loopback_and_stops_on_ctrl_c():
    import signal
    import subprocess
    import sys
    import urllib.request

    from studio.browser import ROOT

    port = free_port()
    proc = subprocess.Popen([sys.executable, "-m", "studio", "--host", "0.0.0.0", "--port", str(port)], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        deadline = time.monotonic() + 60  # a wait for the server, not a speed check
        while True:
            try:
                assert urllib.request.urlopen(f"http://127.0.0.1:{port}", timeout=1).status == 200
                break
            except OSError:
                assert proc.poll() is None, "the studio exited before it answered"
                if time.monotonic() > deadline:
                    pytest.fail("the studio did not answer within 60 s")
                time.sleep(0.2)
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0
    assert "binding 0.0.0.0" in out and "studio ready" in out and "stopped" in out
    assert "Traceback" not in out


def test_hostile_values_from_a_page_are_refused(studio):
    gizmo = studio.handles.object_gizmos["pen"]
    before = np.array(studio.handles.objects["pen"].position)
    gizmo.position = (np.nan, 0.0, 0.04)
    studio._guard(studio.dragging.drag_object)("pen", viser.TransformControlsEvent(None, None, gizmo, "update"))
    assert "not finite" in studio.ui.run_status.content
    assert np.allclose(studio.handles.objects["pen"].position, before)
    studio._guard(studio.run_tab.set_region_shape)("hexagon")
    assert "regions must be one of" in studio.ui.run_status.content and studio.scene.region_shape == "square"
    # a drag far off the table is clamped onto it
    gizmo.position = (40.0, -40.0, 0.04)
    studio.dragging.drag_object("pen", viser.TransformControlsEvent(None, None, gizmo, "end"))
    x, y, _ = studio.handles.objects["pen"].position
    t, half = studio.scene.table, studio.scene.object_size / 2
    assert abs(x - (t.center[0] + t.size[0] / 2 - half)) < 1e-6 and abs(y - (t.center[1] - t.size[1] / 2 + half)) < 1e-6


def test_dragging_an_object_mid_run_is_a_person_the_run_replans_and_succeeds(studio):
    plan(studio, THESIS_TASKS[0].formula)
    grasp = next(i for i, a in enumerate(studio.plan.actions) if a.kind.value == "grasp")
    obj = studio.plan.actions[grasp].object
    studio.commands["step"]()
    wait_for(lambda: studio.machine.phase is Phase.PAUSED, what="one action", studio=studio)
    while studio.live.snapshot().action_index < grasp:
        studio.commands["step"]()
        wait_for(lambda: studio.machine.phase is Phase.PAUSED, what="one action", studio=studio)
    # pull the object out from under the open gripper to a spot between regions
    gizmo = studio.handles.object_gizmos[obj]
    here = np.asarray(studio.live.snapshot().objects[obj][0])
    gizmo.position = tuple(here + [0.0, -0.2 if here[1] > 0 else 0.2, 0.0])
    studio.dragging.drag_object(obj, viser.TransformControlsEvent(None, None, gizmo, "end"))
    studio.commands["run"]()
    wait_for(lambda: studio.machine.phase in (Phase.SUCCEEDED, Phase.FAILED), 240, "the end of the run", studio=studio)
    loop = studio.live.runner.executor
    assert studio.machine.phase is Phase.SUCCEEDED, studio.ui.run_status.content
    assert loop.replans and f"the {obj} was moved" in loop.replans[0]["cause"]
    assert any("replanned" in m for m in loop.messages)


def test_a_failed_run_names_the_reason_and_allows_reset(studio):
    plan(studio, "(!meat.heat U salad.pers) & F meat.heat")
    studio.commands["step"]()
    wait_for(lambda: studio.machine.phase is Phase.PAUSED, what="one action", studio=studio)
    # a person puts the meat into heat before the salad is served: the task is violated
    gizmo = studio.handles.object_gizmos["meat"]
    heat = studio.live.runner.executor.world.region_centers["heat"]
    gizmo.position = (float(heat[0]), float(heat[1]), float(np.asarray(studio.live.snapshot().objects["meat"][0])[2]))
    studio.dragging.drag_object("meat", viser.TransformControlsEvent(None, None, gizmo, "end"))
    studio.commands["run"]()
    wait_for(lambda: studio.machine.phase is Phase.FAILED, 60, "the failure", studio=studio)
    status = studio.ui.run_status.content
    assert "can no longer be satisfied" in status and "meat" in status
    assert "Reset" in status
    studio.commands["run"]()
    assert "failed" in studio.ui.run_status.content  # refused, with the reason
    studio.commands["reset"]()
    assert studio.machine.phase is Phase.READY


def test_detailed_look_toggle_switches_materials_and_grid(studio):
    """Fast look by default (toon materials, no grid); the View toggle brings PBR and the grid back,
    also for regions redrawn after a shape switch."""
    h = studio.handles
    meshes = [*h.boxes, *h.regions.values(), *h.objects.values(), *studio.robot_view.meshes]
    assert meshes and all(m.material == "toon3" for m in meshes)
    assert h.grid is not None and not h.grid.visible
    studio.ui.detailed_look.value = True
    studio.set_detailed_look(True)
    assert all(m.material == "standard" for m in meshes) and h.grid.visible
    studio.run_tab.set_region_shape("circle")
    assert all(r.material == "standard" for r in h.regions.values())
    studio.ui.detailed_look.value = False
    studio.set_detailed_look(False)
    assert all(m.material == "toon3" for m in [*h.boxes, *h.regions.values(), *studio.robot_view.meshes])
    assert not h.grid.visible


def test_the_relax_level_is_a_choice_and_relaxed_steps_draw_their_region(studio):
    """Run tab: Relax place|all picks the controller's level for the next run; at level all the
    post-grasp hold rises in its column, drawn like the relaxed hold's trunk."""
    assert studio.ui.relax.value == "all" and set(studio.ui.relax.options) == {"place", "all"}
    plan(studio, THESIS_TASKS[0].formula)
    lift = next(i for i, a in enumerate(studio.plan.actions) if a.kind.value == "post_grasp_hold")
    studio.ui.relax.value = "all"
    while studio.live is None or studio.live.snapshot().action_index < lift:
        studio.commands["step"]()
        wait_for(lambda: studio.machine.phase is Phase.PAUSED, what="one action", studio=studio)
    assert studio.live.runner.executor.controller.params.relax == "all"
    studio.run_tab.set_speed("0.25×")
    studio.commands["run"]()
    wait_for(lambda: studio.live.snapshot().region_of_interest is not None, 30, "the relaxed post-grasp hold")
    studio.tick()
    studio.commands["pause"]()
    assert studio.live.snapshot().action_index == lift
    assert studio.stage.trunk_handle is not None
    studio.commands["reset"]()
    studio.ui.relax.value = "place"
    studio.commands["step"]()
    wait_for(lambda: studio.machine.phase is Phase.PAUSED, what="one action", studio=studio)
    assert studio.live.runner.executor.controller.params.relax == "place"


def test_a_person_moves_an_object_from_the_run_tab_and_the_run_replans(studio):
    plan(studio, THESIS_TASKS[0].formula)
    studio.commands["run"]()
    wait_for(lambda: studio.live is not None and studio.live.sim_time > 0.5, 60, "the run to start", studio=studio)
    studio.ui.person["object"].value = "salad"
    studio.ui.person["to"].value = "pers2"
    studio.commands["person"]()
    wait_for(lambda: studio.machine.phase in (Phase.SUCCEEDED, Phase.FAILED), 240, "the end of the run", studio=studio)
    loop = studio.live.runner.executor
    assert studio.machine.phase is Phase.SUCCEEDED, studio.ui.run_status.content
    assert "the salad was moved from wait to pers2 by hand" in loop.replans[0]["cause"]
    assert not any(t["object"] == "salad" for t in loop.replans[0]["transfers"])
    # a bad choice is refused with the reason, the server goes on
    studio.ui.person["to"].value = "nowhere"
    studio.commands["person"]()
    assert "no location &#x27;nowhere&#x27;" in studio.ui.run_status.content


def test_regions_that_hold_several_objects_show_their_fill(server):
    studio = Studio(server, load_scene("tidy"), speed=8.0)
    try:
        studio.tick()
        labels = studio.handles.region_labels
        assert labels["box"].text == "box 0/3" and labels["bowl"].text == "bowl 0/2"
        assert labels["shelf1"].text == "shelf1 (shelf)"
        # a person puts the pen into the box: the label counts it
        studio.run_tab.move_by_hand("pen", "box")
        studio.tick()
        assert labels["box"].text == "box 1/3"
    finally:
        studio.close()


def test_a_drag_before_the_run_changes_the_start_state_and_plan_plans_from_it(studio):
    """An object dragged out of every region before the run lies loose: Plan picks it from there."""
    gizmo = studio.handles.object_gizmos["salad"]
    gizmo.position = (0.36, 0.02, 0.04)
    studio.dragging.drag_object("salad", viser.TransformControlsEvent(None, None, gizmo, "end"))
    plan(studio, "F salad.pers")
    assert [str(t) for t in studio.plan.transfers][0].startswith("move the salad from loose:salad to pers")
    # a region over its capacity is refused with the reason
    gizmo = studio.handles.object_gizmos["meat"]
    c = studio.region_centres["pers1"]
    gizmo.position = (float(c[0]), float(c[1]), 0.04)
    studio.dragging.drag_object("meat", viser.TransformControlsEvent(None, None, gizmo, "end"))
    studio.commands["plan"]()
    assert "which holds 1" in studio.ui.run_status.content

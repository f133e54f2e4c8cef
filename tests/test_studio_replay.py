"""The studio's replay without a browser: a real viser server, traces recorded by ``core.run``, the
Replay tab's controls pressed as the page would, and what the stage was told to draw checked against
the trace file read on its own (json + numpy, not the studio's reader)."""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path

import numpy as np
import pytest
import viser

from core import run as run_cli
from core.planning import load_scene
from core.robots import Jaco
from studio.app import Studio
from studio.browser import free_port
from studio.robot_view import pose_of
from studio.run_state import Phase, Refused
from studio.served import ServedFolders
from tests.test_studio_app import plan, wait_for

FORMULA = "F meat.heat"


@pytest.fixture(scope="module")
def traces(tmp_path_factory):
    """A run that succeeds (--relax all), the same task at --relax place, one that runs out of time, and one
    where a person moves the meat at 1 s (a disturbance, then a replan)."""
    d = tmp_path_factory.mktemp("replay")
    for name, extra in (("ok", []), ("place", ["--relax", "place"]), ("fail", ["--action-time-limit", "1.0"]),
                        ("moved", ["--disturb", "1.0:meat:cool"])):
        with contextlib.redirect_stdout(io.StringIO()):
            run_cli.main(["--json", "--trace", str(d / f"{name}.jsonl"), *extra, FORMULA])
    return d


@pytest.fixture
def studio(traces):
    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    s = Studio(server, load_scene("assistive"), speed=8.0, served=ServedFolders(traces))
    yield s
    s.close()
    server.stop()


def recorded(path: Path):
    """The trace file read plainly: (times, joint angles, action indices, header)."""
    lines = path.read_text().splitlines()
    rows = [json.loads(x) for x in lines[1:]]
    header = json.loads(lines[0])["header"]
    return np.array([r["time"] for r in rows]), np.array([r["q"] for r in rows]), np.array([r["action_index"] for r in rows]), header


def shown_links(studio) -> dict[str, np.ndarray]:
    return {k: np.asarray(f.position, dtype=float) for k, f in studio.robot_view.frames.items()}


def test_a_trace_opens_on_its_timeline_and_scrubbing_moves_the_arm_to_the_recorded_joint_angles(studio, traces):
    studio.replay_tab.open_text("ok.jsonl")
    studio.tick()
    times, q, actions, header = recorded(traces / "ok.jsonl")
    ui = studio.replay_tab.ui
    assert ui.slider.min == pytest.approx(times[0], abs=1e-3) and ui.slider.max == pytest.approx(times[-1], abs=1e-3)
    robot = Jaco.from_scene(load_scene("assistive"))
    for t in (0.7, 2.5, 3.61, 4.4, times[-1] - 0.01):
        ui.slider.value = t  # what a drag of the slider sends
        studio.tick()
        i = int(np.flatnonzero(times <= t + 1e-9)[-1])
        status = ui.status.content
        assert f'data-q="{",".join(f"{v:.6f}" for v in q[i])}"' in status
        placements = robot.link_placements(q[i])
        for link, pos in shown_links(studio).items():
            np.testing.assert_allclose(pos, pose_of(placements[link])[1], atol=1e-6)
        current = header["meta"]["actions"][actions[i]]
        assert 'class="current"' in ui.actions.content and f'data-action="{actions[i]}"' in ui.actions.content
        assert f"{current['kind'].replace('_', ' ')} {current['object']}" in status
    # the relaxed hold's trunk is on the stage while the cursor is in it
    hold = next(k for k, a in enumerate(header["meta"]["actions"]) if a["kind"] == "relaxed_hold")
    ui.slider.value = float(times[actions == hold].mean())
    studio.tick()
    assert studio.stage.trunk_handle is not None
    # the automaton drawing highlights the recorded state
    assert "now in state" in studio.ui.automaton.content
    # play advances the clock; pause holds it
    studio.replay_tab.play()
    for _ in range(5):
        studio.tick()
    studio.replay_tab.pause()
    held = studio.replay_tab.replay.time
    studio.tick()
    assert studio.replay_tab.replay.time == held


def test_a_failed_run_opens_at_its_failure_on_the_failed_action(studio, traces):
    studio.replay_tab.open_text(str(traces / "fail.jsonl"))
    studio.tick()
    _, _, actions, header = recorded(traces / "fail.jsonl")
    failure = next(e for e in header["events"] if e["kind"] == "failure")
    r = studio.replay_tab.replay
    assert r.time == pytest.approx(failure["time"])
    assert f'data-action="{failure["action_index"]}"' in studio.replay_tab.ui.status.content
    assert "✖" in studio.replay_tab.ui.actions.content
    assert any("failure" in o for o in studio.replay_tab.ui.jump.options)


@pytest.mark.parametrize("damage, phrase", [
    (lambda lines: lines[:3] + ['{"time": 0.02, "q": [0, 0,\n'] + lines[4:], "line 4: not JSON"),
    (lambda lines: lines[:30] + [lines[30][:40]], "line 31: truncated"),
    (lambda lines: [json.dumps({"header": {k: v for k, v in json.loads(lines[0])["header"].items() if k != "format"}}) + "\n"]
     + lines[1:], "line 1: a trace of format 1"),
])
def test_a_bad_trace_is_refused_in_the_page_naming_the_line_and_the_studio_keeps_serving(studio, traces, tmp_path, damage, phrase):
    lines = (traces / "ok.jsonl").read_text().splitlines(keepends=True)
    bad = traces / f"bad-{abs(hash(phrase))}.jsonl"
    bad.write_text("".join(damage(lines)))
    studio.replay_tab.open_text(bad.name)
    status = studio.replay_tab.ui.status.content
    assert 'data-kind="error"' in status and phrase in status, status
    assert studio.replay_tab.replay is None
    studio.tick()  # still serving
    studio.replay_tab.open_text("ok.jsonl")
    assert studio.replay_tab.replay is not None


def test_paths_a_page_sends_stay_in_the_served_folders(studio, traces, tmp_path):
    outside = tmp_path / "outside.jsonl"
    outside.write_text((traces / "ok.jsonl").read_text())
    for text in (str(outside), "../" * 8 + "etc/passwd", "/etc/passwd", "", "a\x00b"):
        studio.replay_tab.open_text(text)
        assert 'data-kind="error"' in studio.replay_tab.ui.status.content
        assert studio.replay_tab.replay is None
    (traces / "link.jsonl").unlink(missing_ok=True)
    (traces / "link.jsonl").symlink_to(outside)  # a link out of a served folder is outside too
    studio.replay_tab.open_text("link.jsonl")
    assert "outside" in studio.replay_tab.ui.status.content or "no file" in studio.replay_tab.ui.status.content
    assert studio.replay_tab.replay is None


def test_a_ghost_trace_moves_a_second_translucent_arm_on_the_same_clock(studio, traces):
    studio.replay_tab.open_text("ok.jsonl")
    studio.replay_tab.open_ghost("place.jsonl")
    times, q, _, _ = recorded(traces / "place.jsonl")
    robot = Jaco.from_scene(load_scene("assistive"))
    r = studio.replay_tab.replay
    assert r.end == pytest.approx(max(times[-1], recorded(traces / "ok.jsonl")[0][-1]))
    ghost = studio.replay_tab.ghost_view
    assert ghost is not None and all(m.opacity is not None and m.opacity < 1 for m in ghost.meshes)
    studio.replay_tab.ui.slider.value = 3.0
    studio.tick()
    i = int(np.flatnonzero(times <= 3.0 + 1e-9)[-1])
    placements = robot.link_placements(q[i])
    for link, frame in ghost.frames.items():
        np.testing.assert_allclose(np.asarray(frame.position), pose_of(placements[link])[1], atol=1e-6)
    labels = [s["label"] for s in studio.replay_tab.plots.run_plot.series]
    assert "angle" in labels and "ghost angle" in labels and "now" in labels
    studio.replay_tab.clear_ghost()
    assert studio.replay_tab.ghost_view is None


def test_a_persons_move_and_the_replan_are_marked_on_the_timeline_and_jumped_to(studio, traces):
    studio.replay_tab.open_text("moved.jsonl")
    studio.tick()
    header = recorded(traces / "moved.jsonl")[3]
    events = {k: next(e for e in header["events"] if e["kind"] == k) for k in ("disturbance", "replan")}
    ui = studio.replay_tab.ui
    marks = {m.label: m.value for m in ui.slider._impl.props._marks}  # what the page is sent under the slider
    for kind, icon in (("disturbance", "✋"), ("replan", "↻")):
        assert marks[icon] == pytest.approx(events[kind]["time"], abs=1e-3)
        assert f'data-action="{events[kind]["action_index"]}"' in ui.actions.content
    assert "✋" in ui.actions.content and "↻" in ui.actions.content
    r = studio.replay_tab.replay
    assert r.time == pytest.approx(r.timeline.start)  # a run that did not fail opens at its start
    for kind, icon in (("disturbance", "✋"), ("replan", "↻")):
        label = next(o for o in ui.jump.options if f" {icon} " in o)
        ui.jump.value = label  # what choosing it in the page sends
        studio.tick()
        assert r.time == pytest.approx(events[kind]["time"]) and not r.playing
    with pytest.raises(Refused):
        studio.replay_tab.jump("no such mark")
    ui.speed.value = "8×"  # the speed dropdown
    assert r.speed == 8.0
    with pytest.raises(Refused, match="replay speed"):
        studio.replay_tab.set_speed("3×")


def test_play_runs_the_clock_at_the_chosen_speed_and_stops_at_the_end(traces):
    from core.execution.timeline import Timeline
    from core.execution.trace_reader import read_trace
    from studio.replay import Replay

    r = Replay(Timeline(read_trace(traces / "ok.jsonl")), "ok")
    t0 = r.time
    r.set_speed(4.0)
    r.play()
    r.tick(now=10.0)  # the first tick starts the wall clock
    r.tick(now=10.25)
    assert r.time == pytest.approx(t0 + 1.0)
    r.pause()
    r.tick(now=11.0)
    assert r.time == pytest.approx(t0 + 1.0)
    r.play()
    r.tick(now=20.0)
    r.tick(now=20.0 + r.end)  # far past the end: the clock stops there
    assert r.time == pytest.approx(r.end) and not r.playing
    r.play()  # Play at the end starts again
    assert r.time == pytest.approx(r.start)
    with pytest.raises(ValueError, match="replay speed must be one of"):
        r.set_speed(3.0)


def test_the_live_run_can_be_scrubbed_while_paused_and_not_while_moving(studio):
    plan(studio, FORMULA)
    studio.commands["run"]()
    wait_for(lambda: studio.live.runner.trace is not None and len(studio.live.runner.trace) > 200, timeout=120,
             what="the run to record 1 s", studio=studio)
    with pytest.raises(Refused, match="Pause"):
        studio.replay_tab.open_current()
    studio.commands["pause"]()
    wait_for(lambda: studio.machine.phase is Phase.PAUSED, timeout=60, what="the pause", studio=studio)
    studio.replay_tab.open_current()
    r = studio.replay_tab.replay
    assert r is not None and r.live
    trace = studio.live.runner.trace
    times = trace.arrays["time"]
    # the replay holds every sample the live run recorded, up to the pause or the end (simulated time)
    assert len(r.timeline.times) == len(times) >= 3
    assert r.timeline.start == times[0] and r.timeline.end == times[-1]
    assert times[-1] - times[0] > 0.5  # simulated time recorded before the pause (a state, not a wall clock)
    i = len(times) // 3
    t = (times[i] + times[i + 1]) / 2  # between two samples: the one shown is sample i
    studio.replay_tab.ui.slider.value = t
    studio.tick()
    np.testing.assert_allclose(r.snapshot().q, trace.arrays["q"][i])
    # Run resumes the live run and gives the stage back
    studio.commands["run"]()
    assert studio.replay_tab.replay is None and studio.machine.phase is Phase.RUNNING


def test_the_live_run_can_be_scrubbed_once_it_has_ended(studio):
    plan(studio, FORMULA)
    studio.commands["run"]()
    studio.commands["scrub"] = studio._guard(studio.replay_tab.open_current)
    wait_for(lambda: studio.machine.phase in (Phase.SUCCEEDED, Phase.FAILED), timeout=120, what="the run to end", studio=studio)
    studio.commands["scrub"]()
    r = studio.replay_tab.replay
    assert r is not None and r.live
    trace = studio.live.runner.trace
    times = trace.arrays["time"]
    # the replay holds every sample the live run recorded, up to the pause or the end (simulated time)
    assert len(r.timeline.times) == len(times) >= 3
    assert r.timeline.start == times[0] and r.timeline.end == times[-1]
    assert times[-1] - times[0] > 1.0  # the run went on for a simulated second (a state, not a wall clock)
    i = len(times) // 2
    t = (times[i] + times[i + 1]) / 2  # between two samples: the one shown is sample i
    studio.replay_tab.ui.slider.value = t
    studio.tick()
    np.testing.assert_allclose(studio.replay_tab.replay.snapshot().q, trace.arrays["q"][i])
    # Run again (after Reset) gives the stage back to the live view
    studio.commands["reset"]()
    studio.commands["run"]()
    assert studio.replay_tab.replay is None


def _row(index, reason, margin, shape="square", transfers=1):
    return {"index": index, "formula": f"F meat.heat & {index}", "variant": {"shape": shape}, "transfers": transfers,
            "reason": reason, "message": None if reason is None else f"{reason} msg",
            "min_signed_distance": {"table": 0.01, "approach_cone": margin}, "sim_seconds": 9.0}


def test_the_campaign_browser_filters_sorts_and_opens_a_run_with_its_trace(studio, traces):
    d = traces / "campaign"
    (d / "runs" / "2").mkdir(parents=True, exist_ok=True)
    rows = [_row(0, None, 0.004), _row(1, "stalled", -0.002, "circle", 3), _row(2, "time_limit", 0.001, transfers=2)]
    (d / "results.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    (d / "runs" / "2" / "trace.jsonl").write_text((traces / "fail.jsonl").read_text())
    studio.replay_tab.open_text("campaign")  # Open run on a campaign directory
    tab = studio.campaign_tab
    html = tab.ui["table"].content
    assert html.count("<tr data-run=") == 3
    tab.ui["reason"].value = "failures (2)"
    assert [r.index for r in tab.selected()] == [1, 2]
    assert 'data-run="0"' not in tab.ui["table"].content
    tab.sort_by("worst margin")
    assert [r.index for r in tab.selected()] == [1, 2]
    tab.sort_by("worst margin")  # the same column again: descending
    assert [r.index for r in tab.selected()] == [2, 1] and "▼" in tab.ui["table"].content
    tab.ui["reason"].value = "all"
    tab.sort_by("transfers")
    assert [r.index for r in tab.selected()] == [1, 2, 0]
    studio.commands["open-run"] = studio._guard(lambda: tab.open_run("2"))
    studio.commands["open-run"]()
    r = studio.replay_tab.replay
    assert r is not None and r.source == "campaign run 2" and r.time == pytest.approx(r.timeline.failure["time"])
    for bad in ("7", "x"):  # no such run, not a number: said in the page, nothing raised
        studio._guard(lambda bad=bad: tab.open_run(bad))()
        assert bad in studio.ui.run_status.content

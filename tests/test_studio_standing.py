"""A standing order in the studio (issue 22): planned as a lasso, run until Stop with a cycle
counter, the accepting cycle drawn in the automaton, and a person's change answered by a replan
that says which order it served. Checked from MuJoCo: where the objects rest (the physics trace's
letters, tests/oracles.py) and Spot's verdict on the observed lasso."""

from __future__ import annotations

import numpy as np
import pytest
import viser
from oracles import lasso_satisfies, physics_letters
from test_studio_app import plan, wait_for

from core.planning import load_scene
from studio.app import Studio
from studio.browser import free_port
from studio.run_state import Phase

pytestmark = pytest.mark.sim


@pytest.fixture
def studio():
    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    s = Studio(server, load_scene("assistive"), speed=16.0)
    yield s
    s.close()
    server.stop()


def _in_region(scene, world, obj: str, labels: tuple[str, ...]) -> bool:
    """Whether MuJoCo has ``obj`` resting upright inside a region labelled one of ``labels``."""
    pos, quat = world.object_poses()[obj]
    w, x, y, z = (float(v) for v in quat)
    upright = 1.0 - 2.0 * (x * x + y * y) > np.cos(np.radians(5))  # the body's z axis within 5° of up
    for loc in scene.locations:
        if loc.label in labels and np.all(np.abs(np.asarray(pos[:2]) - np.asarray(loc.center[:2])) < scene.region_size / 2):
            return upright and abs(float(pos[2]) - (scene.table_top + scene.object_size / 2)) < 0.005
    return False


def test_alternating_order_runs_turns_until_stop(studio):
    formula = "G F meat.heat & G F meat.pers"
    plan(studio, formula)
    assert studio.machine.phase is Phase.READY, studio.ui.run_status.content
    assert "standing order" in studio.ui.run_status.content and "until you press Stop" in studio.ui.run_status.content
    assert studio.ui.stop.visible and studio.ui.stop.disabled  # nothing runs yet
    assert "then again and again" in studio.ui.plan_view.content
    svg = studio.ui.automaton.content
    assert 'class="edge cycle"' in svg and "accepting cycle" in svg
    studio.commands["run"]()
    assert not studio.ui.stop.disabled
    wait_for(lambda: studio.live.runner.cycles_done >= 2, 400, "two turns of the cycle", studio=studio)
    studio.commands["pause"]()
    wait_for(lambda: not studio.live.moving, 30, "the pause", studio=studio)
    studio.task_tab.show_cycles()
    n = studio.live.runner.cycles_done
    assert f'data-cycles="{n}"' in studio.ui.cycles.content and "turn" in studio.ui.cycles.content
    studio.commands["stop"]()  # from a pause
    assert studio.machine.phase is Phase.SUCCEEDED, studio.ui.run_status.content
    loop = studio.live.runner.executor
    turns = loop.cycles_done
    assert f"held for {turns} turn" in studio.ui.run_status.content
    assert loop.outcome == "stopped"
    # physics: the meat went heat -> person -> heat -> person (at least), and Spot accepts the lasso
    seen = [x for _, x in physics_letters(loop.trace, studio.scene, ("meat.heat", "meat.pers"))]
    where = [next(iter(x)) for x in seen if x]
    assert where[:4] == ["meat.heat", "meat.pers", "meat.heat", "meat.pers"] or \
        where[:4] == ["meat.pers", "meat.heat", "meat.pers", "meat.heat"], where
    start, end = loop.turns[-1]
    assert lasso_satisfies(formula, [set(x) for x in loop.word[: start + 1]], [set(x) for x in loop.word[start + 1 : end + 1]])
    # a stopped run stays stopped: Stop again is refused in the page, the server goes on
    studio.commands["stop"]()
    assert "nothing to stop" in studio.ui.run_status.content or "Stop ends" in studio.ui.run_status.content


def test_the_book_taken_away_is_brought_back_and_the_page_says_which_order(studio):
    formula = "G F book.pers & G !(meat.pers & salad.pers)"
    plan(studio, formula)
    assert studio.machine.phase is Phase.READY, studio.ui.run_status.content
    studio.commands["run"]()
    wait_for(lambda: studio.live.runner.phase == "cycle" and studio.live.sim_time > 0.5, 120, "the cycle", studio=studio)
    studio.ui.person["object"].value = "book"
    studio.ui.person["to"].value = "book"
    studio.commands["person"]()
    loop = studio.live.runner.executor
    wait_for(lambda: loop.replans, 120, "a replan", studio=studio)
    said = [m for m in loop.messages if "replanned" in m]
    assert said and "to keep G F book.pers" in said[0] and "G !(meat.pers" not in said[0], said
    wait_for(lambda: loop.held is None and loop.phase == "cycle" and loop.observer.stable.get("book") in ("pers1", "pers2")
             and _in_region(studio.scene, loop.world, "book", ("pers",)), 300, "the book back with the person", studio=studio)
    studio.tick()
    status = studio.ui.run_status.content
    studio.commands["stop"]()
    assert studio.machine.phase is Phase.SUCCEEDED, studio.ui.run_status.content
    assert "to keep G F book.pers" in status or any("to keep G F book.pers" in m for m in loop.messages)
    assert _in_region(studio.scene, loop.world, "book", ("pers",))  # from MuJoCo, not from the loop

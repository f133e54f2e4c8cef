"""Studio parts with no server: presets, automaton drawing, run state machine, page fragments."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import spot

from core.planning import load_scene
from studio import fragments
from studio.automaton_view import (
    MAX_LAYER_WIDTH,
    AutomatonGraph,
    automaton_svg,
    graph_from_automaton,
    layered_layout,
)
from studio.run_state import TRANSITIONS, Event, Phase, Refused, RunStateMachine
from studio.tasks import CUSTOM, preset_by_title, preset_titles

THESIS_TASKS = [t for t in load_scene("assistive").tasks if t.title.startswith("Task ")]
STANDING = ("Keep the book", "Alternate the meat", "Salad, never with the meat")


SPEC = Path(__file__).resolve().parents[2] / "shared" / "SPEC.md"


def spot_graph(formula: str) -> AutomatonGraph:
    a = spot.translate(formula, "BA", "deterministic", "sbacc")
    d = a.get_dict()
    edges = tuple((e.src, e.dst, spot.bdd_format_formula(d, e.cond)) for e in a.edges())
    acc = frozenset(s for s in range(a.num_states()) if a.state_is_accepting(s))
    return AutomatonGraph(tuple(range(a.num_states())), a.get_init_state_number(), acc, edges)


def test_presets_are_the_thesis_tasks_of_the_scene_file():
    scene = load_scene("assistive")
    assert preset_titles(scene) == ["Task 1", "Task 2", "Task 3", "Task 4", *STANDING, CUSTOM]
    sizes = {"Task 1": (3, 5), "Task 2": (8, 20), "Task 3": (4, 7), "Task 4": (28, 218)}  # Table 6.1
    for t in THESIS_TASKS:
        g = spot_graph(t.formula)
        assert (len(g.states), len(g.edges)) == sizes[t.title]
        assert t.sentence.endswith(".")
    if SPEC.is_file():
        spec = SPEC.read_text()
        assert all(f"`{t.formula}`" in spec for t in THESIS_TASKS)
    assert preset_by_title(scene, "Task 3") == THESIS_TASKS[2]
    assert preset_by_title(scene, CUSTOM) is None


@pytest.mark.parametrize("task", THESIS_TASKS, ids=lambda t: t.title)
def test_automaton_svg_is_well_formed_and_complete(task):
    g = spot_graph(task.formula)
    svg = automaton_svg(g, current=g.initial, run=(g.initial,))
    root = ET.fromstring(svg)  # parses: well-formed XML
    ns = {"s": "http://www.w3.org/2000/svg"}
    states = root.findall(".//s:g[@data-state]", ns)
    assert sorted(int(s.get("data-state")) for s in states) == list(g.states)
    assert len(root.findall(".//s:path[@class]", ns)) == len(g.merged)
    accepting = [s for s in states if "accepting" in s.get("class")]
    assert {int(s.get("data-state")) for s in accepting} == set(g.accepting)
    current = [s for s in states if "current" in s.get("class")]
    assert [int(s.get("data-state")) for s in current] == [g.initial]


@pytest.mark.parametrize("task", THESIS_TASKS, ids=lambda t: t.title)
def test_layout_sends_every_edge_down_without_overlap(task):
    g = spot_graph(task.formula)
    pos = layered_layout(g)
    assert set(pos) == set(g.states)
    assert len(set(pos.values())) == len(pos)
    top = min(y for _, y in pos.values())
    assert [s for s, (_, y) in pos.items() if y == top] == [g.initial]
    # these automata are acyclic but for self-loops: longest-path layers send every other edge down
    assert all(pos[d][1] > pos[s][1] for s, d in g.merged if s != d)
    per_row = {}
    for _, y in pos.values():
        per_row[y] = per_row.get(y, 0) + 1
    assert max(per_row.values()) <= MAX_LAYER_WIDTH  # task 4's 28 states wrap instead of one wide row


def test_run_edges_are_highlighted_and_labels_escaped():
    g = AutomatonGraph((0, 1, 2), 0, frozenset({2}), ((0, 0, "!a<b"), (0, 1, "a"), (1, 2, "b"), (1, 1, "!b")))
    svg = automaton_svg(g, current=1, run=(0, 1, 2))
    assert svg.count('class="edge run"') == 2
    assert "!a&lt;b" in svg and "!a<b" not in svg
    ET.fromstring(svg)


def test_graph_from_core_automaton():
    ltl = pytest.importorskip("core.planning.ltl")
    a = ltl.Automaton.from_formula(THESIS_TASKS[0].formula)
    g = graph_from_automaton(a)
    assert (len(g.states), len(g.edges), g.initial) == (3, 5, a.initial)


def test_state_machine_happy_path_and_refusals():
    m = RunStateMachine()
    with pytest.raises(Refused, match="no plan"):
        m.fire(Event.RUN)
    assert m.fire(Event.PLAN) is Phase.PLANNING
    with pytest.raises(Refused, match="already running"):
        m.fire(Event.PLAN)
    assert m.fire(Event.PLANNED) is Phase.READY
    assert m.fire(Event.STEP) is Phase.STEPPING
    assert m.fire(Event.ACTION_DONE) is Phase.PAUSED
    assert m.fire(Event.RUN) is Phase.RUNNING
    assert m.fire(Event.ACTION_DONE) is Phase.RUNNING
    assert m.fire(Event.DONE) is Phase.SUCCEEDED
    with pytest.raises(Refused, match="Reset"):
        m.fire(Event.RUN)
    assert m.fire(Event.RESET) is Phase.READY
    assert m.fire(Event.RUN) is Phase.RUNNING
    assert m.fire(Event.FAIL) is Phase.FAILED
    with pytest.raises(Refused, match="failed"):
        m.fire(Event.STEP)
    assert m.fire(Event.PLAN) is Phase.PLANNING
    assert m.fire(Event.CANCEL) is Phase.IDLE


def test_every_phase_can_be_left():
    reachable_from = {p for p, _ in TRANSITIONS}
    assert set(Phase) == reachable_from


def test_error_fragment_marks_the_position_and_escapes():
    formula = "F(meat.heat & <script>)"
    out = fragments.task_error(formula, "syntax error, unexpected '<'", 14, "check the brackets")
    assert "<script>" not in out
    marked = re.search(r"<mark[^>]*>(.*?)</mark>", out).group(1)
    assert marked == "&lt;"
    assert "at character 15" in out

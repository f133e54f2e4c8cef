"""Editing the scene in the page (studio.editor, studio.scene_edits): every edit validated like a
scene file, a refused edit changes nothing and says why at its field, Save round-trips in meaning."""

from __future__ import annotations

import copy
import tomllib

import numpy as np
import pytest
from test_studio_app import plan, server, studio  # noqa: F401 - fixtures

from core.planning import load_scene, scene_from_dict
from core.scene.writer import meaning
from studio.editor import EditRefused, SceneDraft, blank_data
from studio.run_state import Phase
from studio.tasks import CUSTOM


@pytest.fixture
def draft(scene):
    return SceneDraft(scene.data)


def test_edits_apply_whole_and_rename_the_presets(draft):
    draft.set_object("meat", new_name="steak", colour="#aa0000")
    assert draft.scene.object("steak").colour == "#aa0000" and "meat" not in draft.scene.object_names
    assert draft.scene.task("Task 1").formula == "F(steak.heat & salad.pers & X F steak.pers)"
    draft.set_location("heat", new_name="oven", label="heat")
    draft.set_location("prep", new_name="board")
    assert draft.scene.object("steak").initial == "board"  # objects follow a renamed location
    draft.add_location("shelf", "shelf", (0.3, 0.55))
    draft.set_object("pen", at="shelf")
    assert draft.scene.initial_placement["pen"] == "shelf" and "pen.shelf" in draft.scene.propositions
    draft.set_region_size("square", 0.18)
    assert draft.scene.square_side == pytest.approx(0.18)


def test_a_region_that_holds_several_objects(draft):
    draft.set_location("heat", size=("square", 0.26))
    draft.set_location("heat", size=("circle", 0.13))
    draft.set_location("heat", capacity=2)  # both shapes must hold two (the scene loader's packing bound)
    assert draft.scene.capacity_of("heat") == 2 and draft.scene.side_of("heat") == pytest.approx(0.26)
    draft.set_object("meat", at="heat")
    draft.set_object("salad", at="heat")
    assert [o.initial for o in draft.scene.objects][:2] == ["heat", "heat"]
    with pytest.raises(EditRefused) as e:  # a third does not fit
        draft.set_object("pen", at="heat")
    assert e.value.field == "object.at" and "capacity is 2" in str(e.value)
    with pytest.raises(EditRefused) as e:  # nor does a region too small for two
        draft.set_location("heat", size=("square", None))
    assert e.value.field == "location.capacity" and "do not surely fit" in str(e.value)
    draft.set_object("salad", at="wait")
    draft.set_location("heat", capacity=1, size=("square", None))
    draft.set_location("heat", size=("circle", None))
    assert "capacity" not in draft.data["locations"]["heat"] and "square_side" not in draft.data["locations"]["heat"]


@pytest.mark.parametrize(
    "edit, field, words",
    [
        (lambda d: d.set_object("pen", at="prep"), "object.at", "already holds"),
        (lambda d: d.set_object("pen", new_name="salad"), "object.name", "already an object"),
        (lambda d: d.set_object("pen", new_name="2pen"), "object.name", "bad object name"),
        (lambda d: d.set_object("pen", colour="red"), "object.colour", "#rrggbb"),
        (lambda d: d.remove_object("salad"), "object.name", "preset 'Task 1'"),
        (lambda d: d.set_location("heat", center=(3.0, 3.0)), "location.center", "off the table"),
        (lambda d: d.set_location("heat", label="two words"), "location.label", "label name"),
        (lambda d: d.set_location("heat", new_name="inter"), "location.name", "inter"),
        (lambda d: d.remove_location("prep"), "location.name", "move or remove it first"),
        (lambda d: d.set_region_size("square", 0.1), "regions.size", "no room"),
        (lambda d: d.set_location("heat", capacity=0), "location.capacity", "whole number"),
        (lambda d: d.add_location("heat", center=(0.3, 0.5)), "location.name", "already a location"),
        (lambda d: d.add_location("shelf", center=(0.3, 0.7)), "location.center", "off the table"),
    ],
)
def test_a_refused_edit_says_why_and_changes_nothing(draft, edit, field, words):
    before = copy.deepcopy(draft.data)
    with pytest.raises(EditRefused) as e:
        edit(draft)
    assert e.value.field == field and words in str(e.value)
    assert draft.data == before and meaning(draft.scene) == meaning(scene_from_dict(before, allow_empty=True))


def test_blank_scene_keeps_robot_and_table_only(scene):
    d = SceneDraft(blank_data(scene))
    assert d.scene.objects == () and d.scene.locations == () and d.scene.tasks == () and d.scene.walls == ()
    assert d.scene.robot is not None and d.scene.table is not None


def test_build_save_and_reload_a_scene_from_blank(studio, tmp_path):
    edits, ui = studio.edits, studio.editor
    edits._edit(edits.new_blank)
    assert studio.scene.objects == () and studio.machine.phase is Phase.IDLE
    assert "no objects" in studio.ui.propositions.content
    studio.commands["plan"]()  # refused, said in the page
    assert "no objects" in studio.ui.run_status.content
    for _ in range(3):
        edits._edit(edits.add_location)
    assert len(studio.scene.locations) == 3 and all(v.ok for v in studio.reach_view.verdicts.values())
    # rename and relabel the first location from the fields
    ui.location.value = studio.scene.location_names[0]
    ui.location_name.value, ui.location_label.value = "shelf", "shelf"
    edits._edit(edits.apply_location)
    ui.location.value = studio.scene.location_names[1]
    ui.location_name.value, ui.location_label.value = "pers", "pers"
    edits._edit(edits.apply_location)
    edits._edit(edits.add_object)
    edits._edit(edits.add_object)
    ui.object.value = studio.scene.object_names[0]
    ui.object_name.value, ui.object_colour.value, ui.object_at.value = "book", "#1f5bd6", "shelf"
    edits._edit(edits.apply_object)
    assert studio.scene.initial_placement["book"] == "shelf"
    # a refused edit is shown next to its field and nothing changes
    ui.object_name.value = "no good"
    edits._edit(edits.apply_object)
    assert 'data-field="object.name"' in ui.errors["object"].content and "book" in studio.scene.object_names

    sent = []
    studio.server.send_file_download = lambda name, content, **kw: sent.append((name, content))
    edits.save(None)
    name, content = sent[0]
    assert name.endswith(".toml")
    path = tmp_path / name
    path.write_bytes(content)
    back = load_scene(path)
    assert meaning(back) == meaning(scene_from_dict(tomllib.loads(content.decode())))
    want = meaning(studio.scene)
    assert {k: v for k, v in meaning(back).items() if k != "name"} == {k: v for k, v in want.items() if k != "name"}
    plan(studio, "F(book.pers)")
    assert studio.plan is not None and studio.plan.transfers[-1].object == "book" and studio.plan.transfers[-1].dst == "pers"


def test_out_of_reach_location_is_marked_before_planning(studio):
    ui, edits = studio.editor, studio.edits
    ui.location.value = "pen"
    ui.location_center.value = (0.75, -0.5)
    edits._edit(edits.apply_location)
    assert not studio.reach_view.verdicts["pen"].ok and "pen" in studio.reach_view.marks
    assert 'data-out-of-reach="pen"' in ui.reach.content and 'data-out="1"' in ui.reach.content
    ui.location_center.value = (0.289, -0.345)
    edits._edit(edits.apply_location)
    assert studio.reach_view.verdicts["pen"].ok and "pen" not in studio.reach_view.marks and 'data-out="0"' in ui.reach.content


def test_editing_the_formula_makes_the_choice_custom(studio):
    studio.task_tab.choose_preset("Task 2")
    studio.ui.preset.value = "Task 2"
    studio.task_tab.formula_edited(studio.ui.formula.value)  # unchanged: still the preset
    assert studio.ui.preset.value == "Task 2"
    studio.task_tab.formula_edited(studio.ui.formula.value + " & F pen.pen")
    assert studio.ui.preset.value == CUSTOM and "Type a co-safe" in studio.ui.sentence.content


def test_opening_a_scene_file_from_the_page(studio):
    studio.edits._edit(studio.edits.new_blank)
    studio.editor.scene_file.value = "assistive"
    studio.edits._edit(studio.edits.open_file)
    assert studio.scene.object_names == ("meat", "salad", "book", "pen")
    assert list(studio.ui.preset.options)[:4] == ["Task 1", "Task 2", "Task 3", "Task 4"]
    assert np.allclose(studio.handles.objects["meat"].position[:2], studio.scene.location("prep").center[:2])


def test_a_scene_saved_from_the_page_keeps_the_files_comments(studio):
    """Open a scene file, edit it in the page, Save: the download is that file with the edit, its
    comments and unchanged lines as they were (tomlkit), and it loads back with the edit."""
    studio.edits._edit(studio.edits.new_blank)
    studio.editor.scene_file.value = "assistive"
    studio.edits._edit(studio.edits.open_file)
    ui, edits = studio.editor, studio.edits
    ui.object.value = "pen"
    ui.object_name.value, ui.object_colour.value, ui.object_at.value = "pen", "#123456", "pen"
    edits._edit(edits.apply_object)
    sent = []
    studio.server.send_file_download = lambda name, content, **kw: sent.append((name, content))
    edits.save(None)
    text = sent[0][1].decode()
    assert "object_size = 0.08          # side l of every cuboid (§6.3.1)" in text
    assert "# World frame: origin at the robot base on the table top, z up, the person sits on the +x side." in text
    assert tomllib.loads(text)["objects"]["pen"]["colour"] == "#123456"
    back = scene_from_dict(tomllib.loads(text))
    assert next(o for o in back.objects if o.name == "pen").colour == "#123456"

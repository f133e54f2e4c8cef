"""Scene files written back (Save scene): TOML that tomllib reads back, equal in meaning; task presets
from the scene file, refused at load naming the file and the preset."""

from __future__ import annotations

import tomllib

import pytest

from core.planning import load_scene, scene_from_dict
from core.planning.planner import THESIS_TASKS
from core.scene import SceneError
from core.scene.writer import meaning, scene_data, scene_toml, to_toml


def test_saved_scene_loads_back_equal_in_meaning(tmp_path):
    scene = load_scene("assistive", regions="circle")
    text = scene_toml(scene, header="saved by a test\nsecond line")
    assert text.startswith("# saved by a test\n# second line\n")
    path = tmp_path / "mine.toml"
    path.write_text(text)
    back = load_scene(path)
    assert meaning(back) == meaning(scene)
    assert back.region_shape == "circle" and back.tasks == scene.tasks
    # the meaning check can fail: one moved region is a different scene
    data = scene_data(scene)
    data["locations"]["heat"]["center"] = [-0.2, 0.364]
    assert meaning(scene_from_dict(data)) != meaning(scene)


def test_a_saved_scene_is_accepted_by_the_plan_cli_and_the_studio_cli(tmp_path, capsys):
    from core.plan import main as plan_main
    from studio.__main__ import parse_args

    path = tmp_path / "saved.toml"
    path.write_text(scene_toml(load_scene("assistive")))
    assert plan_main(["--scene", str(path), "F meat.heat"]) == 0
    assert "move the meat from prep to heat" in capsys.readouterr().out
    assert parse_args(["--scene", str(path)]).scene == str(path)


def test_writer_is_read_back_by_tomllib_exactly():
    data = {
        "name": "odd",
        "description": 'quotes " and \\ backslash, tab\t, newline\n and ünïcode',
        "object_size": 0.08,
        "objects": {"a": {"at": "l1", "colour": "#123456"}},
        "locations": {"l1": {"label": "x", "center": [0.1, -2]}, "odd key": {"label": "y"}},
        "seat": [{"center": [1.0, 0.0, -0.3], "size": [0.1, 0.2, 0.3]}, {"center": [0, 0, 0], "size": [1, 1, 1]}],
        "tasks": [{"title": "T", "sentence": "", "formula": "F a.x"}],
        "flag": True,
        "empty": {},
    }
    assert tomllib.loads(to_toml(data)) == data
    with pytest.raises(ValueError, match="finite"):
        to_toml({"x": float("nan")})


def test_thesis_tasks_come_from_the_scene_file():
    scene = load_scene("assistive")
    thesis = [t for t in scene.tasks if t.title.startswith("Task ")]
    assert [t.title for t in thesis] == ["Task 1", "Task 2", "Task 3", "Task 4"]
    assert {int(t.title[-1]): t.formula for t in thesis} == THESIS_TASKS
    assert all(t.sentence for t in scene.tasks)


def _with_tasks(tasks):
    return {
        "objects": {"book": {"at": "shelf"}},
        "locations": {"shelf": {"label": "shelf"}, "pers": {"label": "pers"}},
        "tasks": tasks,
    }


def test_a_scenes_own_presets():
    s = scene_from_dict(_with_tasks([{"title": "Serve the book", "sentence": "Bring the book to the person.",
                                      "formula": "F(book.pers)"}]))
    assert s.task("Serve the book").formula == "F(book.pers)" and s.task("nope") is None


@pytest.mark.parametrize(
    "tasks, key, words",
    [
        ([{"title": "Oven", "formula": "F book.oven"}], "tasks.0.formula", "preset 'Oven'"),
        ([{"title": "Forever", "formula": "G F ghost.pers"}], "tasks.0.formula", "preset 'Forever'"),
        ([{"title": "Broken", "formula": "F(book.pers"}], "tasks.0.formula", "preset 'Broken'"),
        ([{"title": "A", "formula": "F book.pers"}, {"title": "A", "formula": "F book.shelf"}], "tasks.1.title", "twice"),
        ([{"formula": "F book.pers"}], "tasks.0.title", "missing"),
        ([{"title": "A", "formula": "F book.pers", "colour": 1}], "tasks.0", "unknown key"),
        ({"title": "A"}, "tasks", "array"),
    ],
)
def test_invalid_presets_are_refused_naming_file_and_preset(tasks, key, words):
    with pytest.raises(SceneError) as e:
        scene_from_dict(_with_tasks(tasks), source="mine.toml")
    msg = str(e.value)
    assert msg.startswith("mine.toml: ") and f"[{key}]" in msg and words in msg


def test_blank_scene_only_when_asked():
    with pytest.raises(SceneError, match=r"\[locations\]"):
        scene_from_dict({}, source="blank.toml")
    s = scene_from_dict({}, source="blank.toml", allow_empty=True)
    assert s.objects == () and s.locations == () and s.propositions == ()


def test_a_saved_scene_keeps_the_files_comments_and_layout():
    """tomlkit round-trips the file: every comment and unchanged line survives, the edit is made."""
    scene = load_scene("assistive")
    assert scene.text.startswith("# The assistive scene of the thesis")
    unchanged = tomllib.loads(scene_toml(scene)) == scene_data(scene)
    assert unchanged
    data = scene_data(scene)
    data["locations"]["heat"]["center"] = [-0.2, 0.364]
    data["objects"]["cup"] = {"at": "cool", "colour": "#ffffff"}
    del data["objects"]["pen"]["colour"]
    text = to_toml(data, base=scene.text)
    assert tomllib.loads(text) == data
    comments = [line for line in scene.text.splitlines() if line.lstrip().startswith("#") or "  #" in line]
    assert comments and all(c in text.splitlines() for c in comments if "heat" not in c)
    assert "object_size = 0.08          # side l of every cuboid (§6.3.1)" in text
    # the hand-written lines that did not change are there as written
    kept = [line for line in scene.text.splitlines() if line.startswith(("shape", "square_side", "circle_radius"))]
    assert kept and all(line in text.splitlines() for line in kept)
    # without a base the same data gives a fresh file, read back equal
    assert tomllib.loads(to_toml(data)) == data and "# The assistive scene" not in to_toml(data)

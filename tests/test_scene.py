"""The scene loader: the assistive scene of SPEC.md, derived sizes, and errors naming the key."""

import math

import pytest

from core.planning import load_scene, scene_from_dict
from core.scene import SceneError


def test_assistive_scene_matches_spec():
    s = load_scene("assistive")
    assert s.object_names == ("meat", "salad", "book", "pen")
    assert set(s.labels) == {"prep", "heat", "cool", "wait", "book", "pers", "pen"}
    assert s.initial_placement == {"meat": "prep", "salad": "wait", "book": "pers1", "pen": "pen"}
    assert [loc.name for loc in s.locations if loc.label == "pers"] == ["pers1", "pers2"]
    assert len(s.propositions) == 4 * 7 and "meat.heat" in s.propositions


def test_derived_sizes_are_computed_from_stated_ones():
    s = load_scene("assistive")
    assert s.target_side == pytest.approx(0.2 - 0.08 * math.sqrt(2))  # 0.086863 (§6.3.1)
    assert s.target_radius == pytest.approx(0.1 - 0.08 * math.sqrt(2) / 2)  # 0.0434315
    assert s.target_side == pytest.approx(0.086863, abs=1e-6)


def test_region_shape_override_and_constraint_planes():
    s = load_scene("assistive", regions="circle")
    assert s.region_shape == "circle" and s.region_size == pytest.approx(0.1)
    planes = {p.name: p for p in s.environment_planes}
    assert set(planes) == {"table", "right_wall", "front_wall"}
    # the grasp point over every region centre is on the free side of every keep-out plane
    for loc in s.locations:
        grasp = loc.center + [0.0, 0.0, s.robot.grasp_height]
        for p in planes.values():
            assert p.distance(grasp) > 0, (loc.name, p.name)
    with pytest.raises(SceneError, match="square, circle"):
        s.with_regions("hexagon")


def _minimal(**over):
    d = {
        "objects": {"a": {"at": "l1"}},
        "locations": {"l1": {"label": "x"}, "l2": {"label": "y"}},
    }
    d.update(over)
    return d


@pytest.mark.parametrize(
    "data, key",
    [
        (_minimal(objects={"a": {"at": "nowhere"}}), "objects.a.at"),
        (_minimal(objects={"a": {"at": "l1"}, "b": {"at": "l1"}}), "objects.b.at"),
        (_minimal(locations={"inter": {"label": "x"}}), "locations.inter"),
        (_minimal(locations={"l1": {"label": "x", "centre": [0, 0]}}), "locations.l1"),
        (_minimal(locations={"l1": {"label": "x", "center": [0, "a"]}}), "locations.l1.center"),
        (_minimal(regions={"shape": "hexagon"}), "regions.shape"),
        (_minimal(regions={"square_side": 0.1}), "regions.square_side"),
        (_minimal(colour=1), "scene"),
    ],
)
def test_bad_scene_names_the_offending_key(data, key):
    with pytest.raises(SceneError) as e:
        scene_from_dict(data, source="bad.toml")
    assert f"[{key}]" in str(e.value) and "bad.toml" in str(e.value)


def test_unknown_scene_lists_the_available_ones():
    with pytest.raises(SceneError, match="assistive"):
        load_scene("no-such-scene")


def test_planning_only_scene_needs_no_geometry():
    s = scene_from_dict(_minimal())
    assert not s.has_geometry and s.propositions == ("a.x", "a.y")

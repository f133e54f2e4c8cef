"""Object shapes drawn per campaign run (``--shapes``, issue 20): every kind drawn, each draw a scene the
scene loader itself accepts (its own refusals: gripper, region fit, packing), rebuilt from the row's
JSON, the same for the same (seed, index), and campaigns without ``--shapes`` unchanged."""

from __future__ import annotations

import json
import tomllib

import numpy as np
import pytest

from core.campaign import __main__ as campaign_cli
from core.campaign.shapes import OBJECT_KINDS, crowded, parse_kinds, with_shapes
from core.campaign.spec import CampaignSpec
from core.campaign.tasks import RandomTasks
from core.campaign.variants import Variant, draw_variant
from core.planning import load_scene, scene_from_dict
from core.scene import SCENES_DIR
from core.scene.arms import JACO_GRIPPER


def _spec(scene: str, kinds) -> CampaignSpec:
    path = SCENES_DIR / f"{scene}.toml"
    return CampaignSpec(path.read_text(), scene, seed=3, shuffle=True, shapes=("square", "circle"), object_kinds=kinds,
                        random=RandomTasks(1, 1, 1))


def _through_the_loader(scene_name: str, variant: Variant):
    """The variant's shapes written into the scene file's own data and read back by the loader."""
    data = tomllib.loads((SCENES_DIR / f"{scene_name}.toml").read_text())
    for name, keys in variant.objects.items():
        od = data["objects"][name]
        for k in ("shape", "size", "radius", "height", "mesh", "scale"):
            od.pop(k, None)
        od.update(keys)
        od["at"] = variant.placement[name]
    return scene_from_dict(data, source=str(SCENES_DIR / f"{scene_name}.toml"))


@pytest.mark.parametrize("scene_name", ["assistive", "tidy"])
def test_drawn_shapes_are_scenes_the_loader_accepts_and_rebuild_from_their_json(scene_name):
    spec = _spec(scene_name, OBJECT_KINDS)
    kinds_seen = set()
    for index in range(12):
        setup = spec.setup(index)
        variant = setup.variant
        assert set(variant.objects) == set(setup.scene.object_names)
        assert crowded(setup.scene) is None  # every shared region takes its capacity of the largest, in any order
        loaded = _through_the_loader(scene_name, variant)  # raises SceneError on a refused draw
        for obj in setup.scene.objects:
            kinds_seen.add("cube" if obj.shape is None else obj.geometry.kind)
            assert obj.geometry.describe() == loaded.object(obj.name).geometry.describe()
            assert obj.geometry.grasp_width <= JACO_GRIPPER.max_width
        again = Variant.from_json(json.loads(json.dumps(variant.to_json())))
        assert again == variant
        rebuilt = again.apply(spec.base_scene)
        assert [o.geometry.describe() for o in rebuilt.objects] == [o.geometry.describe() for o in setup.scene.objects]
        assert spec.setup(index).variant == variant  # (seed, index) fixes the draw
    assert kinds_seen == {"cube", "box", "cylinder", "mesh"}


def test_without_shapes_a_variant_and_its_row_are_as_before():
    scene = load_scene("assistive")
    a = draw_variant(scene, np.random.default_rng(5), 0.04, True, ("square",))
    b = draw_variant(scene, np.random.default_rng(5), 0.04, True, ("square",), None)
    assert a == b and a.objects == {} and "objects" not in a.to_json()
    assert "object_kinds" not in _spec("assistive", None).identity()
    assert _spec("assistive", ("box",)).identity()["object_kinds"] == ["box"]


def test_only_the_drawn_kinds_appear():
    spec = _spec("assistive", ("cylinder",))
    for index in range(4):
        assert {o.geometry.kind for o in spec.setup(index).scene.objects} == {"cylinder"}


def test_kinds_parse_and_a_bad_kind_is_refused_naming_the_valid_ones(tmp_path, capsys):
    assert parse_kinds("all") == OBJECT_KINDS
    assert parse_kinds("box, cylinder,box") == ("box", "cylinder")
    code = campaign_cli.main(["--runs", "2", "--shapes", "box,sphere", "--out", str(tmp_path / "o"), "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2 and "sphere" in err and "cylinder" in err and "Traceback" not in err


@pytest.mark.parametrize("regions", ["square", "circle"])
def test_a_shared_region_too_small_for_its_capacity_of_drawn_objects_is_found(regions):
    """The tray (capacity 2) with two objects whose centres must stand further apart than the relaxed
    target's diameter (its diagonal for the square) allows: no landing order can fit them, whatever
    the packing. Two thin pens fit."""
    scene = load_scene("tidy", regions=regions)
    side, radius = scene.side_of("tray"), scene.radius_of("tray")
    r = 0.08  # centres 2 r + margin apart, the target's diameter is 2 (R - r) or (L - 2 r) sqrt 2
    assert 2 * r > (2 * (radius - r) if regions == "circle" else (side - 2 * r) * np.sqrt(2))
    pens = {o.name: {"shape": "box", "size": [0.02, 0.02, 0.1]} for o in scene.objects}
    assert crowded(with_shapes(scene, pens)) is None
    big = {"shape": "cylinder", "radius": r, "height": 0.1}
    why = crowded(with_shapes(scene, pens | {"cup": big, "apple": big}))
    assert why is not None and "cup" in why and "apple" in why and "capacity" in why

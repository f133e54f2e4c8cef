"""``--robot NAME`` on core.plan, core.run and core.campaign (issue 21): the arm of any scene swapped,
its home found by IK, the locations it cannot serve listed before planning, bad choices refused with a
message (exit 2, no traceback)."""

import copy
import json
import tomllib
from pathlib import Path

import numpy as np
import pytest

from core import campaign as _campaign  # noqa: F401 (the package, for core.campaign.__main__)
from core import plan as plan_cli
from core import run as run_cli
from core.campaign.__main__ import build_parser, spec_from_args
from core.cli import RobotChoiceError, with_robot
from core.planning import load_scene, scene_from_dict
from core.robots import Arm
from core.scene import resolve_scene_path


def _small(tmp_path: Path, far: bool = False) -> Path:
    """The Jaco's assistive scene with 50 mm cuboids (the Panda's stroke takes them); ``far`` moves the
    pen's region 0.83 m out, beyond the Panda's reach."""
    data = tomllib.loads(resolve_scene_path("assistive").read_text())
    text = resolve_scene_path("assistive").read_text().replace("object_size = 0.08", "object_size = 0.05", 1)
    if far:
        pen = data["locations"]["pen"]["center"]
        text = text.replace(f"center = [{pen[0]}, {pen[1]}]", "center = [0.75, -0.345]", 1)
    path = tmp_path / ("far.toml" if far else "small.toml")
    path.write_text(text)
    return path


def test_an_unknown_robot_is_refused_naming_the_valid_ones(capsys):
    assert plan_cli.main(["--robot", "ur5", "F meat.heat"]) == 2
    err = capsys.readouterr().err
    assert "unknown robot 'ur5'; valid: kinova, panda" in err and "Traceback" not in err


def test_a_gripper_too_narrow_for_the_objects_is_refused(capsys):
    assert run_cli.main(["--robot", "panda", "F meat.heat"]) == 2
    err = capsys.readouterr().err
    assert "stroke is 80 mm, it cannot take objects 'meat' (80 mm)" in err and "Traceback" not in err


def test_the_swapped_arm_plans_with_its_home_found_by_ik(tmp_path, capsys):
    scene = with_robot(load_scene(str(_small(tmp_path))), "panda")
    assert scene.robot.model == "panda" and len(scene.robot.home) == 7
    ee = Arm.from_scene(scene).forward(scene.robot.home)
    assert np.allclose(ee.position, scene.robot.inter, atol=2e-3) and ee.approach[2] < -0.999
    assert plan_cli.main(["--scene", str(_small(tmp_path)), "--robot", "panda", "--json", "F meat.heat"]) == 0
    out = capsys.readouterr()
    assert json.loads(out.out)["plan"] is not None and "cannot serve" not in out.err


def test_unreachable_locations_are_listed_before_planning(tmp_path, capsys):
    assert plan_cli.main(["--scene", str(_small(tmp_path, far=True)), "--robot", "panda", "F meat.heat"]) == 0
    out = capsys.readouterr()
    assert "warning: the panda arm cannot serve 1 location(s)" in out.err
    assert "  pen: " in out.err and "prep" not in out.err.split("cannot serve")[1]
    assert out.out.startswith("formula:")  # listed first, then planned


def test_the_scenes_own_arm_is_untouched():
    jaco = load_scene("assistive")
    assert with_robot(jaco, None) is jaco
    again = with_robot(jaco, "kinova")
    assert again.robot.model == "kinova" and np.array_equal(again.robot.home, jaco.robot.home)


def test_a_scene_without_an_arm_is_refused():
    data = copy.deepcopy(load_scene("assistive").data)
    for key in ("robot", "table", "walls", "seat"):
        data.pop(key, None)
    for loc in data["locations"].values():
        loc.pop("center", None)
    bare = scene_from_dict(data, source="<bare>")
    with pytest.raises(RobotChoiceError, match="has no \\[robot\\] section"):
        with_robot(bare, "panda")


def test_a_campaign_on_a_swapped_arm_runs_every_variant_on_it(tmp_path):
    args = build_parser().parse_args(["--scene", str(_small(tmp_path)), "--robot", "panda", "--runs", "4", "--out",
                                      str(tmp_path / "c"), "--shuffle", "--random", "--regions", "both", "--workers", "1"])
    spec = spec_from_args(args)
    assert spec.robot == "panda" and spec.identity()["robot"] == "panda"
    for i in range(4):
        setup = spec.setup(i)
        assert setup.scene.robot.model == "panda" and len(setup.scene.robot.home) == 7
    own = spec_from_args(build_parser().parse_args(["--runs", "1", "--out", str(tmp_path / "d")]))
    assert own.robot is None and "robot" not in own.identity()  # older campaign directories resume

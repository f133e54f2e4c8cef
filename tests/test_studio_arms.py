"""The studio serves any described arm (issue 21): the Panda drawn from its URDF visuals, swapped in
and out with the scene, reach marks from its own kinematics; ``--robot`` refused with a message."""

from __future__ import annotations

import numpy as np
import pytest
import viser

from core.planning import load_scene
from core.robots import Arm
from studio.__main__ import main
from studio.app import Studio
from studio.browser import free_port
from studio.robot_view import urdf_visuals


@pytest.fixture
def server():
    s = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    yield s
    s.stop()


def test_the_panda_is_drawn_from_its_urdf_visuals(server):
    studio = Studio(server, load_scene("assistive_panda"), speed=8.0)
    try:
        robot = studio.robot
        assert robot.description.name == "panda" and robot.dof == 7 and len(robot.home) == 7
        visuals = urdf_visuals(robot.urdf_path)
        assert {"panda_link0", "panda_link7", "panda_hand", "panda_leftfinger"} <= {v.link for v in visuals}
        assert all(v.file.endswith(".obj") for v in visuals)  # the COLLADA visuals, converted
        assert set(studio.robot_view.frames) >= {"panda_link0", "panda_hand"} and studio.robot_view.meshes
        snap = studio.static_snapshot()
        assert np.allclose(snap.ee, studio.scene.robot.inter, atol=2e-3)  # the home IK found points at inter
        # the reach marks are the Panda's: every preset location served
        verdicts = studio.reach_view.verdicts
        assert set(verdicts) == set(studio.scene.location_names) and all(r.ok for r in verdicts.values())
        studio.replace_scene(load_scene("assistive"))  # back to the Jaco: its own meshes
        assert studio.robot.description.name == "kinova" and "j2s6s200_link_6" in studio.robot_view.frames
        assert "panda_hand" not in studio.robot_view.frames
        assert isinstance(studio.robot, Arm) and studio.robot.dof == 6
    finally:
        studio.close()


def test_studio_robot_option_refuses_a_gripper_too_narrow(capsys):
    assert main(["--robot", "panda", "--port", str(free_port())]) == 2
    err = capsys.readouterr().err
    assert "stroke is 80 mm" in err and "Traceback" not in err

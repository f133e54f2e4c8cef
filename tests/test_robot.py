"""Jaco kinematics: the URDF of example-robot-data, cos/sin joints, world-frame Jacobians by finite differences."""

import numpy as np
import pinocchio as pin
import pytest

from core.planning import load_scene
from core.robots import DOWN, EE_FRAME, Jaco, find_urdf, pointing_down

RNG = np.random.default_rng(7)


@pytest.fixture(scope="module")
def robot():
    return Jaco(base=(0.1, -0.2, 0.05), yaw=0.4)


def test_urdf_comes_from_the_installed_package():
    path = find_urdf()
    assert path.is_file() and path.name == "kinova.urdf"
    assert "example-robot-data" in str(path) and path.parent.parent.name == "kinova_description"
    assert Jaco.urdf_path == path


def test_model_has_six_joints_three_continuous(robot):
    assert robot.model.nq == 9 and robot.model.nv == 6
    assert robot.continuous.tolist() == [True, False, False, True, False, True]
    assert np.all(np.isinf(robot.lower[robot.continuous]))
    rev = ~robot.continuous
    assert np.all(robot.lower[rev] > 0) and np.all(robot.upper[rev] > robot.lower[rev])
    assert np.all(robot.velocity_limit > 0)
    assert robot.model.frames[robot.ee_id].name == EE_FRAME


def test_angles_round_trip_through_cos_sin(robot):
    for _ in range(20):
        q = robot.random_configuration(RNG)
        back = robot.angles(robot.configuration(q).copy())
        assert np.allclose(back, q, atol=1e-12)


def test_jacobian_matches_finite_differences(robot):
    h = 1e-6
    for _ in range(10):
        q = robot.random_configuration(RNG)
        ee = robot.forward(q)
        J, R0 = ee.jacobian.copy(), ee.rotation.copy()
        for i in range(6):
            dq = np.zeros(6)
            dq[i] = h
            e1 = robot.forward(q + dq)
            p1, R1 = e1.position.copy(), e1.rotation.copy()
            e2 = robot.forward(q - dq)
            p2, R2 = e2.position.copy(), e2.rotation.copy()
            assert np.allclose((p1 - p2) / (2 * h), J[:3, i], atol=1e-6)
            w = (pin.log3(R1 @ R0.T) - pin.log3(R2 @ R0.T)) / (2 * h)
            assert np.allclose(w, J[3:, i], atol=1e-6)


def test_forward_reads_the_placement_the_jacobian_pass_left(robot):
    """forward takes the end-effector pose from the placement computeFrameJacobian leaves in the data:
    to the bit what updateFramePlacement computes; its arrays are the data's, overwritten by the next call."""
    fresh = robot.model.createData()
    for _ in range(20):
        q = robot.random_configuration(RNG)
        ee = robot.forward(q)
        pin.forwardKinematics(robot.model, fresh, robot.configuration(q))
        M = pin.updateFramePlacement(robot.model, fresh, robot.ee_id)
        assert np.array_equal(ee.position, M.translation) and np.array_equal(ee.rotation, M.rotation)
        assert ee.xyz == M.translation.tolist() and ee.frame == M.rotation.tolist()
    before = ee.position.copy()
    after = robot.forward(robot.random_configuration(RNG))
    assert after.position is ee.position and not np.array_equal(ee.position, before)


def test_base_placement_is_folded_into_the_world_frame():
    at_origin, placed = Jaco(), Jaco(base=(0.3, 0.2, 0.1), yaw=0.7)
    c, s = np.cos(0.7), np.sin(0.7)
    Rb = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    q = at_origin.random_configuration(RNG)
    a, b = at_origin.forward(q), placed.forward(q)
    assert np.allclose(b.position, Rb @ a.position + [0.3, 0.2, 0.1])
    assert np.allclose(b.rotation, Rb @ a.rotation)
    assert np.allclose(b.jacobian[:3], Rb @ a.jacobian[:3]) and np.allclose(b.jacobian[3:], Rb @ a.jacobian[3:])
    links = placed.link_placements(q)
    assert np.allclose(links["base"][:3, 3], [0.3, 0.2, 0.1])
    assert np.allclose(links[EE_FRAME][:3, 3], b.position)


def test_scene_home_points_the_gripper_down_inside_the_limits():
    scene = load_scene("assistive")
    robot = Jaco.from_scene(scene)
    ee = robot.forward(scene.robot.home)
    assert robot.within_limits(scene.robot.home)
    assert np.degrees(np.arccos(ee.approach @ DOWN)) < 1.0
    assert ee.position[2] > 0.2
    # the approach axis is the frame's x axis: fingertips are further along it than the wrist
    links = robot.link_placements(scene.robot.home)
    wrist = links["j2s6s200_link_6"][:3, 3]
    assert (ee.position - wrist) @ ee.approach > 0.1


def test_pointing_down_is_a_rotation_with_the_approach_axis_down():
    for yaw in (0.0, 0.5, -2.0):
        R = pointing_down(yaw)
        assert np.allclose(R @ R.T, np.eye(3)) and np.isclose(np.linalg.det(R), 1.0)
        assert np.allclose(R[:, 0], DOWN)


def test_scene_without_robot_is_refused():
    scene = load_scene("assistive")
    import dataclasses

    with pytest.raises(ValueError, match="no \\[robot\\] section"):
        Jaco.from_scene(dataclasses.replace(scene, robot=None))

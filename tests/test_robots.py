"""Every described arm (issue 21): descriptions as data, finite-difference Jacobians, the TCP frame,
Pinocchio against MuJoCo, a home found by IK, the posture objective, reach, the gripper stroke."""

import copy

import numpy as np
import pinocchio as pin
import pytest

from core.control.controller import MotionController
from core.control.reach import unreachable
from core.planning import load_scene, scene_from_dict
from core.robots import Arm, RobotModelError, describe, robot_names
from core.robots.fit import fit_scene, home_by_ik
from core.scene import SceneError

RNG = np.random.default_rng(21)
ARMS = robot_names()


@pytest.fixture(scope="module", params=ARMS)
def arm(request):
    return Arm(describe(request.param), base=(0.1, -0.2, 0.05), yaw=0.4)


@pytest.fixture(scope="module")
def panda_scene():
    return fit_scene(load_scene("assistive_panda"))


def test_descriptions_are_data_with_the_urdf_limits():
    assert {"kinova", "panda"} <= set(ARMS)
    for name in ARMS:
        d = describe(name)
        robot = Arm(d)
        assert robot.dof == d.dof == len(d.arm_joints) and robot.joint_names == d.arm_joints
        assert robot.model.nv == d.dof
        assert np.all(robot.velocity_limit > 0) and d.gripper.stroke > 0
    panda = Arm(describe("panda"))
    assert panda.velocity_limit.tolist() == [2.175] * 4 + [2.61] * 3  # panda.urdf's, read not typed
    assert describe("panda").gripper.stroke == pytest.approx(0.08)
    with pytest.raises(RobotModelError, match="unknown robot 'ur5'; valid: .*panda"):
        describe("ur5")


def test_jacobian_matches_finite_differences(arm):
    h = 1e-6
    for _ in range(6):
        q = arm.random_configuration(RNG)
        ee = arm.forward(q)
        J, R0 = ee.jacobian.copy(), ee.rotation.copy()
        assert J.shape == (6, arm.dof)
        for i in range(arm.dof):
            dq = np.zeros(arm.dof)
            dq[i] = h
            e1 = arm.forward(q + dq)
            p1, R1 = e1.position.copy(), e1.rotation.copy()
            e2 = arm.forward(q - dq)
            p2, R2 = e2.position.copy(), e2.rotation.copy()
            assert np.allclose((p1 - p2) / (2 * h), J[:3, i], atol=1e-6)
            w = (pin.log3(R1 @ R0.T) - pin.log3(R2 @ R0.T)) / (2 * h)
            assert np.allclose(w, J[3:, i], atol=1e-6)


def test_the_tcp_has_taskrelax_axes_on_the_urdf_frame(arm):
    """x of the TCP is the description's approach axis of its URDF frame, y the closing axis."""
    d = arm.description
    q = arm.random_configuration(RNG)
    ee = arm.forward(q)
    links = arm.link_placements(q)
    frame = arm.model.frames[arm.model.getFrameId(d.tcp.frame)]
    pin.framesForwardKinematics(arm.model, arm.data, arm.configuration(q))
    M = arm.data.oMf[arm.model.getFrameId(d.tcp.frame)]
    assert np.allclose(ee.rotation[:, 0], M.rotation[:, d.tcp.approach], atol=1e-12)
    assert np.allclose(ee.rotation[:, 1], M.rotation[:, d.tcp.closing], atol=1e-12)
    assert np.allclose(ee.position, M.translation + M.rotation @ np.array(d.tcp.offset), atol=1e-12)
    assert np.isclose(np.linalg.det(ee.rotation), 1.0)
    assert d.hand in links and frame.name == d.tcp.frame


def test_panda_locks_its_fingers_and_keeps_seven_joints():
    robot = Arm(describe("panda"))
    assert robot.model.nq == robot.model.nv == 7
    assert not any("finger" in n for n in robot.joint_names)


def test_home_by_ik_points_down_at_inter_within_the_limits(panda_scene):
    robot = Arm.from_scene(panda_scene)
    home = panda_scene.robot.home
    assert home is not None and robot.within_limits(home)
    ee = robot.forward(home)
    assert np.allclose(ee.position, panda_scene.robot.inter, atol=2e-3)
    assert ee.approach @ np.array([0.0, 0.0, -1.0]) > np.cos(0.02)
    # the most centred of the yaws a cuboid allows: farther from the limits than the first found
    again = home_by_ik(robot, panda_scene.robot.inter)
    assert np.allclose(again, home)


def test_mujoco_tcp_is_pinocchios(panda_scene):
    from core.sim import SimWorld

    world = SimWorld(panda_scene)
    robot = Arm.from_scene(panda_scene)
    for _ in range(3):
        q = robot.random_configuration(RNG, margin=0.1)
        world.reset(q)
        p, R = world.ee_pose()
        ee = robot.forward(q)
        assert np.allclose(p, ee.position, atol=1e-9) and np.allclose(R, ee.rotation, atol=1e-9)
    assert world.finger_angles.tolist() == [0.04, 0.04]  # reset opens the fingers


def test_posture_lives_in_the_null_space_of_the_task(panda_scene):
    """The posture term of g has no part along the task's rows (J g_posture = 0): it never pulls
    against the pose task, and it points from the joint centres (descent lowers ||q - q_c||)."""
    ctrl = MotionController(panda_scene)
    robot = ctrl.robot
    for _ in range(5):
        q = robot.random_configuration(RNG, margin=0.2)
        J = robot.forward(q).jacobian.copy()
        g = ctrl._posture(q, J)
        assert np.linalg.norm(J @ g) < 1e-9 * max(1.0, np.linalg.norm(g))
        assert g @ (q - robot.centre) >= 0.0


def test_every_panda_location_is_in_reach(panda_scene):
    assert unreachable(panda_scene) == []


def test_a_scene_the_gripper_cannot_take_is_refused_at_load():
    data = copy.deepcopy(load_scene("assistive_panda").data)
    data["object_size"] = 0.09
    with pytest.raises(SceneError, match=r"stroke is 80 mm: it cannot take objects 'meat' \(90 mm\)"):
        scene_from_dict(data, source="<wide>")
    with pytest.raises(RobotModelError, match=r"stroke is 80 mm, it cannot take objects 'meat' \(80 mm\)"):
        fit_scene(load_scene("assistive"), "panda")


def test_swapping_the_arm_finds_its_home():
    jaco = load_scene("assistive")
    small = scene_from_dict({**copy.deepcopy(jaco.data), "object_size": 0.05}, source="<small>")
    swapped = fit_scene(small, "panda")
    assert swapped.robot.model == "panda" and len(swapped.robot.home) == 7
    assert fit_scene(jaco) is jaco  # the Jaco's own home, untouched
    assert np.allclose(Arm.from_scene(swapped).forward(swapped.robot.home).position, jaco.robot.inter, atol=2e-3)


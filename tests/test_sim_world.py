"""The MuJoCo world of the assistive scene: model structure, kinematics, servos, resting objects, grasp."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from core.planning import load_scene
from core.robots import Jaco, pointing_down
from core.sim import MeshError, SimWorld, converted_meshes
from core.sim.meshes import robot_urdf
from core.sim.world import ARM, ARM_JOINTS, FINGER_JOINTS, OBJECT, STATIC

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture()
def fresh(world):
    world.reset()
    return world


# ---- meshes -----------------------------------------------------------------------------------------


def test_meshes_are_converted_into_a_cache_outside_the_repository():
    out = converted_meshes()
    assert REPO not in out.resolve().parents
    sources = sorted((robot_urdf().parent.parent / "meshes").glob("*.dae"))
    assert sources and all((out / f"{s.stem}.obj").stat().st_size > 0 for s in sources)
    assert converted_meshes() == out  # cached, not converted again
    assert not list(REPO.rglob("*.obj"))


def test_a_directory_without_meshes_is_a_clear_error(tmp_path):
    with pytest.raises(MeshError, match="no .dae meshes"):
        converted_meshes(tmp_path)


# ---- model -------------------------------------------------------------------------------------------


def test_the_model_has_the_arm_actuated_fingers_free_objects_and_no_welds(world, scene):
    m = world.model
    for name in ARM_JOINTS + FINGER_JOINTS:
        assert m.jnt_type[m.joint(name).id] == mujoco.mjtJoint.mjJNT_HINGE
    for name in ARM_JOINTS:  # a position and a velocity servo on each arm joint
        assert m.actuator(f"{name}_pos").trnid[0] == m.joint(name).id
        assert m.actuator(f"{name}_vel").trnid[0] == m.joint(name).id
    for name in FINGER_JOINTS:
        assert m.actuator(f"{name}_servo").trnid[0] == m.joint(name).id
    for obj in scene.object_names:
        assert m.jnt_type[m.joint(f"{obj}_free").id] == mujoco.mjtJoint.mjJNT_FREE
    assert {int(t) for t in m.eq_type} == {int(mujoco.mjtEq.mjEQ_JOINT)}  # finger couplings only: no welds
    for loc in scene.location_names:  # regions are visual only
        g = m.geom(f"region_{loc}_area").id
        assert m.geom_contype[g] == 0 and m.geom_conaffinity[g] == 0


def _collide(m, a: int, b: int) -> bool:
    return bool((m.geom_contype[a] & m.geom_conaffinity[b]) or (m.geom_contype[b] & m.geom_conaffinity[a]))


def test_arm_links_collide_with_objects_only(world):
    m = world.model
    arm = [g for g in range(m.ngeom) if m.geom_contype[g] == ARM]
    table = m.geom("table").id
    meat = m.geom("meat_box").id
    assert len(arm) >= 7
    assert not any(_collide(m, a, b) for a, b in itertools.combinations(arm, 2))
    assert not any(_collide(m, a, table) for a in arm)
    assert all(_collide(m, a, meat) for a in arm)
    assert m.geom_contype[table] == STATIC and m.geom_contype[meat] == OBJECT


def test_mujoco_kinematics_match_pinocchio(world, scene):
    robot = Jaco.from_scene(scene)
    rng = np.random.default_rng(4)
    for _ in range(5):
        q = robot.random_configuration(rng)
        world.reset(q)
        p, R = world.ee_pose()
        ee = robot.forward(q)
        np.testing.assert_allclose(p, ee.position, atol=1e-9)
        np.testing.assert_allclose(R, ee.rotation, atol=1e-9)
    world.reset()


def test_a_scene_without_geometry_cannot_be_simulated(tmp_path):
    path = tmp_path / "bare.toml"
    path.write_text('[objects.a]\nat = "x"\n[locations.x]\nlabel = "x"\n')
    with pytest.raises(ValueError, match="no geometry"):
        SimWorld(load_scene(path))


# ---- physics -----------------------------------------------------------------------------------------


def test_objects_rest_on_the_table_and_the_arm_holds_still(fresh, scene):
    before = {n: p.copy() for n, (p, _) in fresh.object_poses().items()}
    q0 = fresh.q
    for _ in range(200):  # 1 s
        fresh.control_step(np.zeros(6))
    for name, (p, _) in fresh.object_poses().items():
        assert np.linalg.norm(p - before[name]) < 5e-4, name
        assert abs(p[2] - scene.object_size / 2) < 1e-3
        assert fresh.object_rotation(name)[2, 2] > math.cos(math.radians(0.5))
    assert np.abs(fresh.q - q0).max() < 2e-3  # gravity compensated, servo holds
    assert fresh.time == pytest.approx(1.0)
    # at rest the cuboids sleep (MuJoCo lists no contacts for them) and still count as on the table
    assert all(fresh.on_table(n) for n in scene.object_names)
    fresh.move_object("meat", before["meat"] + [0.0, 0.0, 0.1])  # held up in the air: awake, touching nothing
    fresh.step(1)
    assert not fresh.on_table("meat")


def test_the_servos_track_commanded_joint_velocities(fresh):
    q0 = fresh.q
    qdot = np.array([0.3, -0.2, 0.25, 0.4, -0.3, 0.5])
    for _ in range(100):  # 0.5 s
        fresh.control_step(qdot)
    np.testing.assert_allclose(fresh.q, q0 + qdot * 0.5, atol=0.01)
    np.testing.assert_allclose(fresh.qdot, qdot, atol=0.05)


def test_objects_and_regions_can_be_moved_and_reset(fresh, scene):
    fresh.move_object("pen", [0.3, -0.3, 0.04])
    p, quat = fresh.object_pose("pen")
    np.testing.assert_allclose(p, [0.3, -0.3, 0.04])
    fresh.move_region("heat", [-0.2, 0.3])
    np.testing.assert_allclose(fresh.region_centers["heat"], [-0.2, 0.3, scene.table_top])
    body = fresh.model.body("region_heat").id
    mujoco.mj_forward(fresh.model, fresh.data)
    np.testing.assert_allclose(fresh.data.xpos[body][:2], [-0.2, 0.3])
    with pytest.raises(KeyError, match="no region 'kitchen'"):
        fresh.move_region("kitchen", [0, 0])
    with pytest.raises(KeyError, match="no object 'cup'"):
        fresh.object_pose("cup")
    fresh.reset()
    np.testing.assert_allclose(fresh.object_pose("pen")[0][:2], scene.location("pen").center[:2])
    np.testing.assert_allclose(fresh.region_centers["heat"], scene.location("heat").center)
    poses = fresh.body_poses()
    assert {"j2s6s200_link_6", "meat", "region_prep"} <= set(poses)


# ---- grasp -------------------------------------------------------------------------------------------


def _servo_to(world: SimWorld, robot: Jaco, target: np.ndarray, speed: float = 0.2, log=None) -> None:
    """Resolved-rate motion of the end-effector to ``target`` (gripper down), independent of core.control.controller."""
    R_d = pointing_down(0.0)
    for _ in range(4000):
        ee = robot.forward(world.q)
        e_p = target - ee.position
        e_R = 0.5 * sum(np.cross(ee.rotation[:, i], R_d[:, i]) for i in range(3))
        if np.linalg.norm(e_p) < 1e-3 and np.linalg.norm(e_R) < 1e-3:
            return
        v = 4.0 * e_p
        n = np.linalg.norm(v)
        if n > speed:
            v *= speed / n
        J = ee.jacobian
        world.control_step(J.T @ np.linalg.solve(J @ J.T + 1e-4 * np.eye(6), np.r_[v, 4.0 * e_R]))
        if log is not None:
            log()
    raise AssertionError(f"could not reach {target}")


def test_a_closed_gripper_holds_a_cuboid_through_a_whole_transfer(fresh, scene):
    robot = Jaco.from_scene(scene)
    src, dst = scene.location("prep").center, scene.location("heat").center
    gh, top = scene.robot.grasp_height, scene.object_size
    start = {n: p.copy() for n, (p, _) in fresh.object_poses().items()}
    _servo_to(fresh, robot, src + [0, 0, top + scene.robot.approach_height])
    _servo_to(fresh, robot, src + [0, 0, gh], speed=0.1)
    fresh.set_gripper(True)
    fresh.hold(0.5)
    assert fresh.is_grasped("meat")
    assert not fresh.released("meat", 2.0)  # the fingers touch it, whatever the opening

    def relative():
        hp, hR = fresh.hand_pose()
        return hR.T @ (fresh.object_pose("meat")[0] - hp)

    grip = relative()
    drift = []

    def log():
        drift.append(np.linalg.norm(relative() - grip))
        assert fresh.is_grasped("meat")

    for waypoint, speed in (
        (src + [0, 0, 0.3], 0.25),
        (np.array(scene.robot.inter), 0.3),
        (dst + [0, 0, 0.3], 0.3),
        (dst + [0, 0, gh + 0.002], 0.1),
    ):
        _servo_to(fresh, robot, waypoint, speed, log)
    assert max(drift) < 0.005  # no slip: under 5 mm over the whole carry
    assert not fresh.released("meat", 0.1)
    fresh.set_gripper(False)
    fresh.hold(0.5)
    assert fresh.released("meat", 0.1)  # open, no finger on it, resting on the table
    _servo_to(fresh, robot, dst + [0, 0, 0.2])
    p, _ = fresh.object_pose("meat")
    assert np.linalg.norm(p[:2] - dst[:2]) < 0.02
    assert abs(p[2] - top / 2) < 1e-3
    assert fresh.object_rotation("meat")[2, 2] > math.cos(math.radians(5))
    for name in ("salad", "book", "pen"):
        assert np.linalg.norm(fresh.object_pose(name)[0] - start[name]) < 1e-3

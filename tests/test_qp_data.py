"""What a control step hands OSQP (core.control.qp.ControlQP._osqp_data), against its definition written out
plainly: unit rows, their bounds divided by the row norms, and a row the box alone keeps unbounded.
Also the box as JointBox writes it, the retry with a wider box (ControlQP.resolve), the lazy signed
distances and the end-effector's floats: the pieces of the per-step fast path (issue 10)."""

import numpy as np
import pytest

from core.control.constraints import (
    INF,
    JointBox,
    JointPositionLimits,
    JointVelocityLimits,
)
from core.control.controller import SignedDistances
from core.control.qp import BIG, ControlQP
from core.robots import EndEffector, Jaco

RNG = np.random.default_rng(10)


def plain_osqp_bounds(W, lower, upper, lo, hi):
    """The definition: unit rows (norm 1), bounds over the norm (infinite ones stay), and each side
    of a row that holds over the whole box lo <= qdot <= hi handed over as +-BIG."""
    norms = np.sqrt((W * W).sum(axis=1))
    unit = W / norms[:, None]
    c, r = (lo + hi) / 2, (hi - lo) / 2
    largest, least = W @ c + np.abs(W) @ r, W @ c - np.abs(W) @ r
    l = np.where(lower > -BIG, lower / norms, -BIG)
    u = np.where(upper < BIG, upper / norms, BIG)
    l = np.where(least >= lower, -BIG, l)
    u = np.where(largest <= upper, BIG, u)
    return unit, l, u


def random_qp(m, equalities=0, box=0.3, solver="osqp"):
    qp = ControlQP(m, solver=solver)
    qp.H[:] = np.eye(6)
    qp.g[:] = RNG.normal(size=6)
    lo = -box * RNG.random(6)
    qp.box_lo[:], qp.box_hi[:] = lo, lo + 2 * box * RNG.random(6)
    qp.W[:] = RNG.normal(size=(m, 6)) * RNG.random((m, 1)) * 3
    qp.upper[:] = RNG.normal(size=m) * 0.5  # about half the rows hold over the box
    qp.lower[:] = -INF
    qp.lower[:equalities] = qp.upper[:equalities]
    return qp


@pytest.mark.parametrize("equalities", [0, 2])
@pytest.mark.parametrize("box_ready", [False, True])
def test_osqp_gets_the_unit_rows_and_the_redundant_rows_unbounded(equalities, box_ready):
    for _ in range(50):
        qp = random_qp(9, equalities)
        qp.box_ready = box_ready
        qp.rows_bounded_below = None if box_ready else bool(equalities)
        W, lower, upper = qp.W.copy(), qp.lower.copy(), qp.upper.copy()
        qp._osqp_data()
        unit, l, u = plain_osqp_bounds(W, lower, upper, qp.box_lo, qp.box_hi)
        A = qp._Ax.reshape(6, 6 + 9).T  # CSC values of [I; W]: the columns one after the other
        assert np.allclose(A[:6], np.eye(6)) and np.allclose(A[6:], unit, rtol=1e-14, atol=0)
        assert np.allclose(qp._osqp_l[6:], l, rtol=1e-14) and np.allclose(qp._osqp_u[6:], u, rtol=1e-14)
        assert np.array_equal(qp._osqp_l[:6], qp.box_lo) and np.array_equal(qp._osqp_u[:6], qp.box_hi)
        # the QP's own rows stay as filled in
        assert np.array_equal(qp.W, W) and np.array_equal(qp.lower, lower) and np.array_equal(qp.upper, upper)
        assert qp.redundant_rows == int(np.count_nonzero((l == -BIG) & (u == BIG)))


def test_a_box_of_big_leaves_the_infinite_bounds_infinite():
    qp = random_qp(5)
    qp.box_lo[:], qp.box_hi[:] = -np.inf, np.inf  # written by hand; the QP clamps it to +-BIG
    qp._osqp_data()
    assert np.all(qp._osqp_l[6:] == -BIG) and np.all(qp._osqp_u[6:] < BIG)  # no row holds over an infinite box


def test_a_zero_row_is_relaxed_and_kept_as_it_is():
    qp = random_qp(3)
    qp.W[1] = 0.0
    qp.upper[1] = -0.2  # 0 <= -0.2: infeasible by construction
    qp._osqp_data()
    assert qp.relaxed_rows == 1 and qp._osqp_u[7] == BIG and np.all(qp._Ax.reshape(6, 9)[:, 7] == 0.0)


@pytest.mark.parametrize("solver", ["osqp", "daqp"])
def test_resolve_takes_the_unit_rows_of_the_solve_before(solver):
    """A retry with a wider box (the controller's, after an infeasible solve) re-solves the rows the
    solve before used: the same solution as a fresh QP filled in with those unit rows."""
    qp = random_qp(6, solver=solver)
    qp.box_lo[:], qp.box_hi[:] = -1.0, 1.0
    first = qp.solve()
    assert first.status == "solved"
    qp.box_lo[:], qp.box_hi[:] = -2.0, 2.0
    again = qp.resolve()
    norms = np.linalg.norm(qp.W, axis=1)
    assert np.allclose(norms, 1.0, atol=1e-12)  # W holds the unit rows now
    fresh = ControlQP(6, solver="daqp")
    fresh.H[:], fresh.g[:], fresh.W[:] = qp.H, qp.g, qp.W
    fresh.lower[:], fresh.upper[:] = qp.lower, qp.upper
    fresh.box_lo[:], fresh.box_hi[:] = -2.0, 2.0
    assert again.status == "solved" and np.allclose(again.x, fresh.solve().x, atol=1e-5)


def test_joint_box_is_the_limits_intersected_and_as_the_qp_takes_it():
    robot = Jaco()
    pos = JointPositionLimits(robot.lower, robot.upper, gain=0.1, beta=0.98, period=0.005)
    vel = JointVelocityLimits(robot.velocity_limit)
    box = JointBox(pos, vel)
    assert box.finite
    lo, hi = np.zeros(6), np.zeros(6)
    for k in range(200):
        q = robot.random_configuration(RNG, margin=-0.3)  # some beyond the limits: velocity wins
        prev = RNG.normal(size=6) * 0.5
        dv = None if k % 2 else 0.05
        box.write(q, lo, hi, prev, dv)
        want_lo, want_hi = np.full(6, -INF), np.full(6, INF)
        pos.bounds(q, want_lo, want_hi)
        vel.bounds(q, want_lo, want_hi)
        if dv is not None:
            want_lo = np.maximum(want_lo, np.minimum(prev - dv, want_hi))
            want_hi = np.minimum(want_hi, np.maximum(prev + dv, want_lo))
        want_hi = np.maximum(want_hi, want_lo)
        assert np.array_equal(lo, want_lo) and np.array_equal(hi, want_hi)
        assert np.all(lo <= hi) and np.all(np.abs(lo) < INF) and np.all(np.abs(hi) < INF)


def test_signed_distances_read_like_a_dict():
    d = SignedDistances(("table", "robot_axis"), [0.1, -0.002])
    assert d == {"table": 0.1, "robot_axis": -0.002} and dict(d) == {"table": 0.1, "robot_axis": -0.002}
    assert "table" in d and "wall" not in d and len(d) == 2 and d["robot_axis"] == -0.002
    assert list(d.items()) == [("table", 0.1), ("robot_axis", -0.002)] and d.get("wall") is None


def test_the_end_effector_floats_are_its_pose():
    robot = Jaco()
    ee = robot.forward(robot.random_configuration(RNG))
    assert ee.xyz == ee.position.tolist() and ee.frame == ee.rotation.tolist()
    made = EndEffector(np.array([0.1, 0.2, 0.3]), np.eye(3), np.eye(6))
    assert made.xyz == [0.1, 0.2, 0.3] and made.frame == np.eye(3).tolist()


def test_a_writer_puts_the_floats_where_numpy_would():
    from core.buffers import writer

    twist = np.full((5, 6), 7.0)
    rows = twist[1:4]  # a contiguous view, as the controller hands a constraint its rows
    values = RNG.normal(size=18).tolist()
    writer(rows)(*values)
    assert np.array_equal(rows, np.reshape(values, (3, 6))) and np.all(twist[[0, 4]] == 7.0)
    writer(rows, 3)(*values[:9])  # the linear parts, the rest of each row zero
    assert np.array_equal(rows[:, :3], np.reshape(values[:9], (3, 3))) and np.all(rows[:, 3:] == 0.0)
    strided = np.full((6, 5), 7.0).T[1:4]  # not contiguous: through numpy
    writer(strided, 3)(*values[:9])
    assert np.array_equal(strided[:, :3], np.reshape(values[:9], (3, 3))) and np.all(strided[:, 3:] == 0.0)
    box = np.zeros(6)
    writer(box)(*range(6))
    assert box.tolist() == [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]


@pytest.mark.parametrize("kind", ["move", "relaxed_hold"])
def test_a_control_step_hands_the_qp_each_constraints_own_rows(kind):
    """The controller stacks every constraint's rows over the twist and turns them into joint space in
    one product; an inequality's lower bound it writes once per action (Constraint.rows leaves it). Each
    block of W, lower and upper after a step is what the constraint's own write() gives at that pose."""
    from core.control.actions import WorldState
    from core.control.controller import MotionController
    from core.control.params import ControllerParams
    from core.planning import load_scene
    from core.steps import ActionKind, ExecutedAction

    scene = load_scene("assistive")
    world = WorldState.initial(scene)
    ctrl = MotionController(scene, params=ControllerParams(relax="place"))
    q = np.array(scene.robot.home, dtype=float)
    if kind == "move":  # down the centre line from above the object: its two equality rows
        location = scene.initial_placement["meat"]
        ctrl.begin(ExecutedAction(ActionKind.PRE_MOVE, "meat", location), q, world)
        for _ in range(2000):
            res = ctrl.step(q, world)
            q = q + res.qdot * ctrl.params.period
            if res.done:
                break
        assert res.status == "converged"
        action = ExecutedAction(ActionKind.MOVE, "meat", location)
    else:  # from the intermediate point, as python -m core.bench constraints times it
        from core.bench.constraints import _start_at_inter

        q = _start_at_inter(scene, ctrl.robot)
        world.held = "meat"
        action = ExecutedAction(ActionKind.RELAXED_HOLD, "meat", "heat")
    ctrl.begin(action, q, world)
    assert any(c.bounded_below for c in ctrl.constraints) == (kind == "move")
    checked = 0
    for _ in range(40):
        res = ctrl.step(q, world)
        assert res.status in ("running", "converged")
        ee = ctrl.robot.forward(q)
        qp = ctrl._qp
        q = q + res.qdot * ctrl.params.period
        if np.allclose(np.linalg.norm(qp.W, axis=1), 1.0, atol=1e-12):  # a retry with a wider box
            continue  # (ControlQP.resolve) divided the rows by their norms in place
        checked += 1
        for c, rows in ctrl._slices:
            A, lo, hi = np.full((c.n_rows, 6), 7.0), np.full(c.n_rows, 7.0), np.full(c.n_rows, 7.0)
            c.write(ee, A, lo, hi)
            assert np.array_equal(c._twist, ctrl._twist[rows]) and np.array_equal(hi, qp.upper[rows]), c.name
            assert np.allclose(A, qp.W[rows], rtol=1e-12, atol=1e-15), c.name  # one product of all rows, not of each
            assert np.array_equal(lo, qp.lower[rows]) and (c.bounded_below or np.all(lo == -INF)), c.name
    assert checked >= 20

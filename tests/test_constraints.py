"""VFI constraint rows (§4.2): Jacobians by finite differences, branch choices, joint limits, the QP."""

import numpy as np
import pytest

from core.control.constraints import (
    INF,
    ApproachCone,
    CentreLine,
    HeldObjectGuard,
    JointPositionLimits,
    JointVelocityLimits,
    ObjectCylinders,
    PlaneKeepOut,
    PointCone,
    RobotAxisCylinder,
    pyramid_planes,
)
from core.control.geometry import ConeTrunk, Plane, PyramidTrunk
from core.control.qp import ControlQP
from core.robots import EndEffector, Jaco

RNG = np.random.default_rng(11)
TARGET = Plane(np.array([0.0, 0.0, 1.0]), 0.06)


@pytest.fixture(scope="module")
def robot():
    return Jaco()


def rows(c, ee):
    A, lo, hi = np.zeros((c.n_rows, 6)), np.zeros(c.n_rows), np.zeros(c.n_rows)
    c.write(ee, A, lo, hi)
    return A, lo, hi


def constraints():
    start = np.array([0.3, 0.0, 0.35])
    pyramid = PyramidTrunk.around(TARGET, [-0.2, 0.35, 0], 0.087, start, anchor=0.009)
    cone = ConeTrunk.around(TARGET, [-0.2, 0.35, 0], 0.0434, start, anchor=0.009)
    env = [("table", [0, 0, 1], 0.005), ("right_wall", [0, 1, 0], -0.6), ("front_wall", [1, 0, 0], -0.43)]
    bases = np.array([[0.3, 0.1, 0.0], [0.0, 0.4, 0.0], [0.2, -0.35, 0.0]])
    return {
        "environment planes": (PlaneKeepOut("W(pi_1..3)", env, eta=5.0, safe=0.05), 5.0),
        "pyramid planes": (pyramid_planes(pyramid, eta=1.0, safe=0.0), 1.0),
        "object cylinders": (ObjectCylinders(["a", "b", "c"], bases, 0.0566, 0.15, 5.0, 5.0), 5.0),
        # the held object's centre 2 cm under the end-effector, off its axis, turning with the hand
        "held-object guard": (HeldObjectGuard(["a", "b", "c"], bases, [0.123, 0.2, 0.3], 0.13, 0.5, 5.0, 5.0,
                                              offset=[0.02, 0.015, -0.01]), 5.0),
        "robot axis": (RobotAxisCylinder(np.zeros(3), 0.15, 5.0), 5.0),
        "centre line": (CentreLine(np.array([0.3, 0.1, 0.0]), gain=10.0), 10.0),
        "approach cone": (ApproachCone(0.1, 50.0), 50.0),
        "point cone": (PointCone(cone, 50.0), 50.0),
        "approach cone, enforced inside": (ApproachCone(0.1, 50.0, safe=0.002), 50.0),
        "point cone, enforced inside": (PointCone(cone, 50.0, safe=0.001), 50.0),
        # a relaxed hold's cone trunk below a plane above the start (normal down, level "all")
        "point cone under a plane": (PointCone(ConeTrunk.around(Plane(np.array([0.0, 0.0, -1.0]), -0.5), [0.1, 0.3, 0], 0.0434,
                                                                start, margin=0.02, anchor=0.009), 50.0), 50.0),
        # a crossing step's lift cone: under its plane, widening upwards (tan phi < 0), 5 mm at the anchor
        "lift cone": (PointCone(ConeTrunk(Plane(np.array([0.0, 0.0, -1.0]), -0.5), np.array([0.3, 0.2, 0.5]), 0.005, -1.0, 1.5),
                                50.0, safe=0.001), 50.0),
    }


@pytest.mark.parametrize("name", list(constraints()))
def test_rows_are_minus_the_gradient_of_the_guarded_function(robot, name):
    """Every row has the VFI form -J_f qdot <= eta f(q) (equalities: = ), with f = upper / eta.

    Checked against central finite differences of f at random configurations."""
    c, eta = constraints()[name]
    h = 1e-6
    checked = 0
    for _ in range(25):
        q = robot.random_configuration(RNG)
        A, lo, hi = rows(c, robot.forward(q))
        assert np.all(hi < INF)
        fd = np.zeros_like(A)
        for i in range(6):
            dq = np.zeros(6)
            dq[i] = h
            up = rows(c, robot.forward(q + dq))[2] / eta
            down = rows(c, robot.forward(q - dq))[2] / eta
            fd[:, i] = -(up - down) / (2 * h)
        # the semi-infinite cylinder switches rows on a kink: skip samples that straddle it
        if name in ("object cylinders", "held-object guard"):
            def branch(qq):
                rows(c, robot.forward(qq))
                return c.on_line.copy()
            here = branch(q)
            if any(np.any(branch(q + s * h * e) != here) for e in np.eye(6) for s in (1, -1)):
                continue
        assert np.allclose(A, fd, atol=1e-5, rtol=1e-4), name
        checked += 1
    assert checked >= 15


def test_a_safety_margin_tightens_the_row_but_not_the_reported_distance():
    """``safe`` enforces a cone narrower than the one whose signed distance is reported: 0.5 mm inside
    the trunk (0.5 mrad inside the cone) is outside the enforced one, so the row pushes back in."""
    J = np.vstack([np.hstack([np.eye(3), np.zeros((3, 3))]), np.hstack([np.zeros((3, 3)), np.eye(3)])])
    trunk = ConeTrunk.around(TARGET, [0.0, 0.0, 0.0], 0.05, [0.0, 0.0, 0.3])  # a cylinder-like trunk of radius 0.05
    trunk = ConeTrunk(TARGET, trunk.center, 0.05, 0.0, 0.0)
    here = EndEffector(np.array([0.0495, 0.0, 0.2]), np.eye(3), J)
    for safe, pushes in ((0.0, False), (0.001, True)):
        c = PointCone(trunk, 50.0, safe=safe)
        _, _, hi = rows(c, here)
        assert c.values[0] == pytest.approx(0.0005)
        assert bool(hi[0] < 0) == pushes
    tilt = 0.1 - 0.0005  # the approach axis 0.5 mrad inside the 0.1 rad cone
    R = np.array([[np.sin(tilt), 0.0, np.cos(tilt)], [0.0, 1.0, 0.0], [-np.cos(tilt), 0.0, np.sin(tilt)]])
    for safe, pushes in ((0.0, False), (0.002, True)):
        c = ApproachCone(0.1, 50.0, safe=safe)
        _, _, hi = rows(c, EndEffector(np.zeros(3), R, J))
        assert c.values[0] == pytest.approx(0.0005)
        assert bool(hi[0] < 0) == pushes


def test_signed_distances_are_exposed_with_labels(robot):
    ee = robot.forward(robot.random_configuration(RNG))
    for name, (c, _) in constraints().items():
        rows(c, ee)
        assert len(c.labels) == len(c.values) or name in ("centre line",)
        assert np.all(np.isfinite(c.values))


def test_object_cylinder_uses_the_cut_plane_above_the_object_and_the_line_beside_it():
    cyl = ObjectCylinders(["box"], np.array([[0.0, 0.0, 0.0]]), 0.0566, 0.15, 5.0, 5.0)
    J = np.hstack([np.eye(3), np.zeros((3, 3))])
    J = np.vstack([J, np.zeros((3, 6))])  # qdot[0:3] = end-effector velocity
    above = EndEffector(np.array([0.01, 0.0, 0.2]), np.eye(3), J)
    A, _, hi = rows(cyl, above)
    assert np.allclose(A[0, :3], [0, 0, -1]) and hi[0] == pytest.approx(5.0 * 0.05)  # may not sink below the cut
    assert cyl.values[0] == pytest.approx(0.05)
    beside = EndEffector(np.array([0.1, 0.0, 0.06]), np.eye(3), J)
    A, _, hi = rows(cyl, beside)
    assert np.allclose(A[0, :3], [-0.2, 0, 0]) and hi[0] == pytest.approx(5.0 * (0.01 - 0.0566**2))
    assert cyl.values[0] == pytest.approx(0.1 - 0.0566)
    # far above and beside: whichever is safer guards; the bound is never negative outside the zone
    for p in ([0.3, 0.0, 0.4], [0.05, 0.05, 0.5], [0.2, 0.0, 0.1]):
        _, _, hi = rows(cyl, EndEffector(np.array(p), np.eye(3), J))
        assert hi[0] >= 0 and cyl.values[0] > 0


def test_centre_line_holds_position_on_the_line_and_pulls_back():
    line = CentreLine(np.array([0.1, 0.2, 0.0]), gain=10.0)
    J = np.vstack([np.hstack([np.eye(3), np.zeros((3, 3))]), np.zeros((3, 6))])
    on = EndEffector(np.array([0.1, 0.2, 0.3]), np.eye(3), J)
    A, lo, hi = rows(line, on)
    assert np.allclose(lo, hi) and np.allclose(hi, 0) and np.linalg.matrix_rank(A) == 2
    assert np.allclose(A[:, 2], 0)  # motion along the line is free
    off = EndEffector(np.array([0.11, 0.2, 0.3]), np.eye(3), J)
    A, lo, hi = rows(line, off)
    v = np.linalg.lstsq(A[:, :3], hi, rcond=None)[0]
    assert v[0] == pytest.approx(-0.1) and line.values[0] == pytest.approx(0.01)


def test_joint_limits_shrink_the_range_about_its_middle(robot):
    lim = JointPositionLimits(robot.lower, robot.upper, gain=0.1, beta=0.98, period=0.005)
    rev = ~robot.continuous
    lo_f, hi_f = np.where(rev, robot.lower, 0.0), np.where(rev, robot.upper, 0.0)
    mid, half = (lo_f + hi_f) / 2, (hi_f - lo_f) / 2
    assert np.allclose(lim.upper[rev], (mid + 0.98 * half)[rev]) and np.allclose(lim.lower[rev], (mid - 0.98 * half)[rev])
    assert np.all(lim.lower[rev] > robot.lower[rev])  # tighter than the URDF, never wider
    q = np.where(robot.continuous, 0.0, mid)
    lo, hi = np.full(6, -INF), np.full(6, INF)
    lim.bounds(q, lo, hi)
    assert np.allclose(hi[rev], (20.0 * (lim.upper - q))[rev]) and np.allclose(lo[rev], (20.0 * (lim.lower - q))[rev])
    assert np.all(hi[robot.continuous] >= 1e29)
    JointVelocityLimits(robot.velocity_limit).bounds(q, lo, hi)
    assert np.all(hi <= robot.velocity_limit) and np.all(lo >= -robot.velocity_limit)


@pytest.mark.parametrize("solver", ["osqp", "daqp"])
def test_qp_solves_and_reports_infeasibility_without_raising(solver):
    qp = ControlQP(2, solver=solver)
    qp.H[:] = np.eye(6)
    qp.g[:] = -np.ones(6)  # unconstrained optimum: all ones
    qp.box_lo[:], qp.box_hi[:] = -0.5, 0.5
    qp.W[0, 0], qp.lower[0], qp.upper[0] = 1.0, -INF, 0.2
    qp.W[1, 1], qp.lower[1], qp.upper[1] = 1.0, 0.1, 0.1  # equality
    res = qp.solve()
    assert res.status == "solved"
    # OSQP's first solve is the ADMM iterate (tolerance 1e-3); it then polishes while a constraint is active
    assert np.allclose(res.x, [0.2, 0.1, 0.5, 0.5, 0.5, 0.5], atol=3e-3)
    for _ in range(3):  # warm-started re-solves of an updated problem
        qp.upper[0] = 0.3
        res = qp.solve()
        assert res.status == "solved" and np.allclose(res.x, [0.3, 0.1, 0.5, 0.5, 0.5, 0.5], atol=1e-6)
    qp.lower[0], qp.upper[0] = 0.9, INF  # x0 >= 0.9 but |x0| <= 0.5
    res = qp.solve()
    assert res.status == "infeasible" and res.message and np.all(res.x == 0)


def test_qp_relaxes_zero_rows_that_exclude_zero():
    qp = ControlQP(1)
    qp.H[:] = np.eye(6)
    qp.g[:] = 0.0
    qp.box_lo[:], qp.box_hi[:] = -1, 1
    qp.W[0] = 0.0
    qp.lower[0], qp.upper[0] = -INF, -0.3  # 0 . qdot <= -0.3: infeasible by construction
    res = qp.solve()
    assert res.status == "solved" and qp.relaxed_rows == 1


def test_unknown_solver_is_refused():
    with pytest.raises(ValueError, match="unknown QP solver"):
        ControlQP(1, solver="gurobi")


def test_objective_jacobians_match_finite_differences(robot):
    from core.control.objectives import PlaneDistanceObjective, PoseObjective

    h = 1e-6
    for _ in range(10):
        q = robot.random_configuration(RNG)
        ee = robot.forward(q)
        plane = PlaneDistanceObjective(Plane(np.array([0.0, 0.6, 0.8]), 0.1))
        # a pose target close to the current pose, where d/dt log(R R_d^T) = w to first order
        pose = PoseObjective(ee.position + [0.1, 0.0, -0.05], ee.rotation @ pin_exp([1e-4, -2e-4, 1e-4]))
        held = PlaneDistanceObjective(Plane(np.array([0.0, 0.0, -1.0]), -0.3), rotation=ee.rotation @ pin_exp([2e-4, 1e-4, -1e-4]))
        # a crossing step's heading: height and rotation weighted against the horizontal distance
        heading = PoseObjective(ee.position + [0.1, 0.0, -0.05], ee.rotation @ pin_exp([1e-4, -2e-4, 1e-4]),
                                weights=(1.0, 1.0, 4.0, 4.0, 4.0, 4.0))
        for obj, atol in ((plane, 1e-6), (pose, 1e-3), (held, 1e-3), (heading, 4e-3)):
            err, J = obj.evaluate(robot.forward(q))
            J = J.copy()
            fd = np.zeros_like(J)
            for i in range(6):
                dq = np.zeros(6)
                dq[i] = h
                up = obj.evaluate(robot.forward(q + dq))[0].copy()
                down = obj.evaluate(robot.forward(q - dq))[0].copy()
                fd[:, i] = (up - down) / (2 * h)
            assert np.allclose(J, fd, atol=atol)
            if obj is pose or obj is heading:
                assert np.allclose(J[:3], fd[:3], atol=1e-6)  # the position part is exact
            if obj is held:
                assert np.allclose(J[:1], fd[:1], atol=1e-6)  # the distance row is exact


def pin_exp(w):
    import pinocchio as pin

    return pin.exp3(np.asarray(w, dtype=float))


def test_osqp_stopping_at_its_iteration_limit_is_finished_by_daqp(monkeypatch):
    import core.control.qp as qpmod

    monkeypatch.setitem(qpmod.OSQP_SETTINGS, "max_iter", 1)
    monkeypatch.setitem(qpmod.OSQP_SETTINGS, "polishing", False)
    qp = ControlQP(1)
    qp.H[:] = np.diag([1.0, 1e-3, 1e-3, 1e-3, 1e-3, 1e-3])
    qp.g[:] = -np.arange(1.0, 7.0)
    qp.box_lo[:], qp.box_hi[:] = -0.5, 0.5
    qp.W[0] = 1.0
    qp.lower[0], qp.upper[0] = -INF, 0.1
    res = qp.solve()
    assert res.status == "solved" and qp.fallbacks == 1 and "DAQP" in res.message
    assert qp.violation(res.x) < 1e-6


def test_osqp_chatter_is_dropped_and_other_output_kept(capsys):
    """A real OSQP solve with polishing and no active constraint prints its "Polishing not needed"
    line; inside without_solver_chatter only the other lines get through."""
    import osqp
    import scipy.sparse as sp

    from core.control.solver_output import without_solver_chatter

    def chatty_solve():
        s = osqp.OSQP()
        s.setup(sp.csc_matrix(np.eye(2)), np.ones(2), sp.csc_matrix(np.eye(2)), -10 * np.ones(2), 10 * np.ones(2),
                verbose=False, polishing=True)
        s.solve()

    chatty_solve()
    assert "Polishing not needed" in capsys.readouterr().out  # the oracle: OSQP does print it
    with without_solver_chatter():
        print("before")
        chatty_solve()
        print("after", end="")
    assert capsys.readouterr().out == "before\nafter"


def test_held_object_guard_is_evaluated_at_the_held_centre_and_its_roof_turns_a_descent_aside():
    J = np.vstack([np.hstack([np.eye(3), np.zeros((3, 3))]), np.hstack([np.zeros((3, 3)), np.eye(3)])])
    R = 0.123
    guard = HeldObjectGuard(["box"], np.array([[0.0, 0.0, 0.0]]), R, 0.13, 0.5, 5.0, 5.0, offset=[0.0, 0.0, -0.02])
    # the end-effector point is outside the ee cylinder radius (0.0566) but the held centre is within R
    beside = EndEffector(np.array([0.07, 0.0, 0.08]), np.eye(3), J)
    A, _, hi = rows(guard, beside)
    assert np.allclose(guard.centre(beside), [0.07, 0.0, 0.06])
    assert guard.values[0] == pytest.approx(0.07 - R) and guard.on_line[0]  # violated: push outward
    assert np.allclose(A[0, :3], [-0.14, 0, 0]) and hi[0] == pytest.approx(5.0 * (0.07**2 - R**2))
    # a rotation of the hand moves the held centre (w x R o): the row's angular part is 2 (r x R o)^T
    assert np.allclose(A[0, 3:], 2 * np.cross([0.07, 0.0, 0.0], [0.0, 0.0, -0.02]))
    # coming down from above: the roof row has an outward horizontal component (slope 0.5)
    above = EndEffector(np.array([0.03, 0.0, 0.26]), np.eye(3), J)
    A, _, hi = rows(guard, above)
    assert not guard.on_line[0]
    assert guard.values[0] == pytest.approx(0.24 - 0.13 + 0.5 * (0.03 - R))
    assert np.allclose(A[0, :3], [-0.5, 0.0, -1.0])
    # a start inside the guard is fitted to just outside it (no infeasible first step)
    assert guard.fit_start(beside) == ["box"]
    rows(guard, beside)
    assert guard.values[0] == pytest.approx(2e-3) and guard.radii[0] == pytest.approx(0.068)

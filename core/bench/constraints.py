"""``python -m core.bench constraints [--json] [--samples N] [--runs R]``: constraint and step cost.

Reproduces Table 6.4: over ``N`` (10 000) random joint configurations, the time to compute the
point-cone constraint (its Jacobian and signed squared distance, eq. 4.23) and the four plane
constraints of a square region (four Jacobians and distances, eq. 4.8), each including the
forward kinematics and end-effector Jacobian it needs. Then one full control step of the relaxed
hold into a square region (kinematics, every Table 4.1 row, the QP solve), timed over a closed-loop
run from the intermediate point (relax level ``place``: the thesis's relaxed hold), with OSQP
(default) and DAQP, and the peer measured in the same run: one step of pink (``pip install
pin-pink``, not a dependency of taskrelax) with DAQP on the same arm model (the Jaco by default, ``--robot NAME`` another), a pose task plus pink's
joint position and velocity limits, from the same start towards the grasp pose above the same
region (kinematics, the QP and its solve, integration). Without pink the benchmark says so. Medians
of per-call times, median over ``R`` runs; the machine is shared, so expect noise.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from core.control.actions import WorldState
from core.control.constraints import PlaneKeepOut, PointCone, pyramid_planes
from core.control.controller import MotionController
from core.control.geometry import ConeTrunk, Plane, PyramidTrunk
from core.control.params import ConstraintParams, ControllerParams
from core.control.solver_output import without_solver_chatter
from core.planning import load_scene
from core.robots import Arm
from core.robots.fit import fit_scene
from core.scene import SCENES_DIR
from core.steps import ActionKind, ExecutedAction

PINK_ABSENT = "pink is not installed (pip install pin-pink, with daqp): the peer was not measured"
THESIS_MS = {"point_cone": 0.0513916, "planes": 0.180781}  # Table 6.4 (C++, i7-8550U), means


def _time_constraint(robot: Arm, constraint, qs: np.ndarray, with_kinematics: bool = True) -> float:
    n = constraint.n_rows
    A, lo, hi = np.zeros((n, robot.dof)), np.zeros(n), np.zeros(n)
    times = np.empty(len(qs))
    clock = time.perf_counter
    if with_kinematics:
        for i, q in enumerate(qs):
            t = clock()
            ee = robot.forward(q)
            constraint.write(ee, A, lo, hi)
            times[i] = clock() - t
    else:  # the rows alone, at one configuration
        ee = robot.forward(qs[0])
        for i in range(len(qs)):
            t = clock()
            constraint.write(ee, A, lo, hi)
            times[i] = clock() - t
    return float(np.median(times) * 1e3)


def _time_step(scene, robot: Arm, solver: str, q: np.ndarray, max_steps: int = 1500):
    """Median and 99th percentile (ms) of the relaxed hold's steps from ``q``, QP rows, how it ended, DAQP
    fallbacks, and the end-effector poses it went through."""
    world = WorldState.initial(scene)
    world.held = "meat"
    ctrl = MotionController(scene, robot, params=ControllerParams(solver=solver, relax="place"))
    ctrl.begin(ExecutedAction(ActionKind.RELAXED_HOLD, "meat", "heat"), q, world)
    rows = ctrl._qp.m + ctrl._qp.n
    times, path = [], []
    clock = time.perf_counter
    for _ in range(max_steps):
        t = clock()
        res = ctrl.step(q, world)
        times.append(clock() - t)
        if res.done:
            break
        q = q + res.qdot * ctrl.params.period
        ee = robot.forward(q)
        path.append((ee.position.copy(), ee.rotation.copy()))
    t = np.asarray(times) * 1e3
    return float(np.median(t)), rows, res.status, float(np.percentile(t, 99)), ctrl._qp.fallbacks, path


def _has_pink() -> bool:
    try:
        import pink  # noqa: F401
        import qpsolvers

        return "daqp" in qpsolvers.available_solvers
    except ImportError:
        return False


def _start_at_inter(scene, robot: Arm, max_steps: int = 1500) -> np.ndarray:
    """Joint angles after the exact hold from home to the intermediate point."""
    world = WorldState.initial(scene)
    world.held = "meat"
    ctrl = MotionController(scene, robot, params=ControllerParams(relax="place"))
    q = np.array(scene.robot.home, dtype=float)
    ctrl.begin(ExecutedAction(ActionKind.HOLD, "meat", "inter"), q, world)
    for _ in range(max_steps):
        res = ctrl.step(q, world)
        if res.done:
            break
        q = q + res.qdot * ctrl.params.period
    return q


def _time_pink_step(robot: Arm, q: np.ndarray, path: list[tuple[np.ndarray, np.ndarray]]) -> tuple[float, float, int]:
    """The peer: median and 99th percentile (ms) of a pink + DAQP step, and its steps.

    pink's FrameTask on the same end-effector frame of the same Pinocchio model with its default
    limits (the URDF's configuration and velocity limits), tracking ``path``, the end-effector poses
    our relaxed hold went through, one per step from the same start: the same motion, one pose
    task. Per step ``set_target``, ``solve_ik`` and ``integrate_inplace`` (which runs the
    kinematics for the next step), the counterpart of one of our steps.
    """
    import pink
    import pinocchio as pin
    from pink.tasks import FrameTask

    conf = pink.Configuration(robot.model, robot.model.createData(), robot.configuration(q).copy())
    task = FrameTask(robot.ee_frame, position_cost=1.0, orientation_cost=1.0)
    period = ControllerParams().period
    targets = [pin.SE3(R, p) for p, R in path]
    times = []
    clock = time.perf_counter
    for target in targets:
        t = clock()
        task.set_target(target)
        v = pink.solve_ik(conf, [task], period, solver="daqp")
        conf.integrate_inplace(v, period)
        times.append(clock() - t)
    t = np.asarray(times) * 1e3
    return float(np.median(t)), float(np.percentile(t, 99)), len(times)


def bench_scene(robot: str | None = None):
    """The thesis's assistive scene served by ``robot`` (None: the Jaco's own): ``scenes/assistive_<robot>.toml``
    when there is one (the Panda's, with cuboids its stroke takes), else the Jaco's scene with the arm swapped."""
    if robot is None or robot == "kinova":
        return load_scene("assistive")
    own = SCENES_DIR / f"assistive_{robot}.toml"
    return fit_scene(load_scene(str(own))) if own.is_file() else fit_scene(load_scene("assistive"), robot)


def measure(samples: int = 10_000, runs: int = 3, seed: int = 0, robot_name: str | None = None) -> dict:
    scene = bench_scene(robot_name)
    robot = Arm.from_scene(scene)
    cp = ConstraintParams()
    rng = np.random.default_rng(seed)
    qs = np.array([robot.random_configuration(rng) for _ in range(samples)])
    start = robot.forward(np.array(scene.robot.home)).position.copy()
    centre = np.array(scene.location("heat").center)
    plane = Plane(np.array([0.0, 0.0, 1.0]), scene.table_top + scene.robot.grasp_height)
    cone = PointCone(ConeTrunk.around(plane, centre, scene.target_radius, start), cp.point_cone_eta)
    pyramid = PyramidTrunk.around(plane, centre, scene.target_side, start)
    planes = pyramid_planes(pyramid, cp.square_eta, cp.square_safe)
    single = [PlaneKeepOut.of(f"plane_{i}", [p], cp.square_eta, cp.square_safe) for i, p in enumerate(pyramid.planes)]

    class FourSingles:  # four separate plane constraints, one Jacobian and distance each
        n_rows = 4

        def write(self, ee, A, lo, hi):
            for i, c in enumerate(single):
                c.write(ee, A[i : i + 1], lo[i : i + 1], hi[i : i + 1])

    out = {k: [] for k in ("point_cone", "planes", "planes_separate", "point_cone_rows_only", "planes_rows_only",
                           "fk", "step_osqp", "step_daqp", "p99_osqp", "p99_daqp", "step_pink", "p99_pink")}
    pink = _has_pink()
    q_inter = _start_at_inter(scene, robot)
    rows = 0
    status, fallbacks = {}, 0
    for _ in range(runs):
        out["point_cone"].append(_time_constraint(robot, cone, qs))
        out["planes"].append(_time_constraint(robot, planes, qs))
        out["planes_separate"].append(_time_constraint(robot, FourSingles(), qs))
        out["point_cone_rows_only"].append(_time_constraint(robot, cone, qs, with_kinematics=False))
        out["planes_rows_only"].append(_time_constraint(robot, planes, qs, with_kinematics=False))
        t = np.empty(len(qs))
        for i, q in enumerate(qs):
            t0 = time.perf_counter()
            robot.forward(q)
            t[i] = time.perf_counter() - t0
        out["fk"].append(float(np.median(t) * 1e3))
        for solver in ("osqp", "daqp"):
            ms, rows, status[solver], p99, fb, path = _time_step(scene, robot, solver, q_inter)
            out[f"step_{solver}"].append(ms)
            out[f"p99_{solver}"].append(p99)
            fallbacks += fb
        if pink:
            ms, p99, _ = _time_pink_step(robot, q_inter, path)
            out["step_pink"].append(ms)
            out["p99_pink"].append(p99)
    med = {k: float(np.median(v)) if v else None for k, v in out.items()}
    med["pink"] = pink
    med["robot"] = robot.description.name
    med["step_rows"] = rows
    med["step_status"] = status
    med["fallbacks"] = fallbacks
    return med


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m core.bench constraints", description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--samples", type=int, default=10_000, help="random configurations (default 10000)")
    ap.add_argument("--runs", type=int, default=3, help="repetitions; the median is reported (default 3)")
    ap.add_argument("--robot", metavar="NAME", default=None,
                    help="the arm (default: the thesis's Jaco); its assistive scene (scenes/assistive_NAME.toml if any)")
    args = ap.parse_args(argv)
    if args.samples < 1 or args.runs < 1:
        ap.error("--samples and --runs must be positive")
    with without_solver_chatter():  # OSQP's "Polishing not needed" lines (core.control.solver_output)
        m = measure(args.samples, args.runs, robot_name=args.robot)
    if args.json:
        print(json.dumps({"robot": m["robot"], "point_cone_ms": round(m["point_cone"], 5), "planes_ms": round(m["planes"], 5),
                          "step_ms": round(m["step_osqp"], 5), "step_daqp_ms": round(m["step_daqp"], 5),
                          "step_rows": m["step_rows"],
                          "peer_pink_daqp_ms": round(m["step_pink"], 5) if m["pink"] else None,
                          "peer": "pink + DAQP, pose task and joint limits" if m["pink"] else PINK_ABSENT}))
        return 0
    ratio = m["planes"] / m["point_cone"]
    print(f"constraint cost on the {m['robot']} arm, median of {args.samples} random configurations (x{args.runs} runs), ms per call")
    print(f"{'':42s}{'ours':>10s}{'thesis (Table 6.4)':>20s}")
    print(f"{'point-cone (kinematics + row)':42s}{m['point_cone']:10.4f}{THESIS_MS['point_cone']:20.4f}")
    print(f"{'four planes (kinematics + 4 rows)':42s}{m['planes']:10.4f}{THESIS_MS['planes']:20.4f}")
    print(f"{'four planes, four separate constraints':42s}{m['planes_separate']:10.4f}")
    print(f"{'  of which kinematics (forward + Jacobian)':42s}{m['fk']:10.4f}")
    print(f"{'point-cone row alone':42s}{m['point_cone_rows_only']:10.4f}")
    print(f"{'four plane rows alone (vectorised)':42s}{m['planes_rows_only']:10.4f}")
    print(f"four planes / point-cone: {ratio:.2f}x here, {THESIS_MS['planes'] / THESIS_MS['point_cone']:.2f}x in the thesis")
    print(f"full relaxed-hold step ({m['step_rows']} QP rows incl. the joint bounds), median over a closed-loop run:")
    print(f"  OSQP {m['step_osqp']:.4f} ms (99th percentile {m['p99_osqp']:.3f})   "
          f"DAQP {m['step_daqp']:.4f} ms (99th percentile {m['p99_daqp']:.3f})")
    print(f"  runs ended: {m['step_status']}; OSQP solves finished by DAQP: {m['fallbacks']}")
    if m["pink"]:
        verdict = "no slower than" if m["step_osqp"] <= m["step_pink"] else "slower than"
        print(f"peer, same run: pink + DAQP step (pose task + joint limits, same arm) {m['step_pink']:.4f} ms "
              f"(99th percentile {m['p99_pink']:.3f}); our OSQP step is {verdict} it ({m['step_osqp'] / m['step_pink']:.2f}x)")
    else:
        print(f"peer: {PINK_ABSENT}")
    return 0

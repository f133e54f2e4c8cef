"""Command line: plan a task and execute it headless in MuJoCo.

    python -m core.run --scene assistive [--regions square|circle] [--relax place|all] [--json] [--trace FILE]
                       [--disturb T:OBJECT:WHERE ...] [--cycles N] FORMULA

Plans with :func:`core.planning.planner.plan_task`, then runs the plan's actions in closed loop with the task
loop (:class:`core.execution.taskloop.TaskLoop`: observe, compare, replan). ``--disturb T:OBJECT:WHERE``
(repeatable) is a person who, at simulated time T seconds, puts OBJECT down upright at WHERE (a
location's centre, or a point ``X,Y`` of the table), taking it out of the gripper if it is held.

A formula that is not co-safe is a standing order (SPEC.md): it is planned as a lasso and run by
:class:`core.execution.standing_loop.StandingLoop`, the prefix then the cycle again and again;
``--cycles N`` stops it after N turns of the cycle (default 1; ignored for a co-safe task).
``--json`` prints one object::

    {"satisfiable", "executed", "failure", "final_objects": {name: {"position", "location", "tilt_deg"}},
     "regions": {location: {"label", "center", "shape", "size"}}, "min_signed_distance": {constraint: m},
     "replans": [{"time", "cause", "placement", "automaton_state", "transfers", "seconds"}],
     "observed": [{"time", "placement": {object: location | null}}], "sim_seconds", "wall_seconds", "relax", ...}

and for a standing order also ``"standing": true``, ``"prefix"`` and ``"cycle"`` (the lasso followed
last, nodes in ``core.plan``'s format), ``"prefix_transfers"``, ``"cycle_transfers"``, ``"rest"``,
``"cycles"``, ``"cycles_done"``, ``"word"`` (the letters read: lists of true propositions),
``"turns"`` (``[start, end]`` word indices of each turn done), ``"automaton_states"`` and ``"lassos"``
(the lasso planned first and after each replan).

``--trace FILE`` (``.npz`` or ``.jsonl``) saves the per-step trace for ``python -m core.report``.

Exit status: 0 when the plan ran to the end (a standing order: its N turns), 1 when there is no plan or the execution failed (the
report names the action and why), 2 on invalid input (message on stderr, no traceback), 3 when the
planning time budget ran out.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
import time
from dataclasses import replace
from pathlib import Path

from core.cli import (
    EXIT_BAD_INPUT,
    EXIT_FAILED,
    EXIT_OK,
    EXIT_TIMEOUT,
    Parser,
    RobotChoiceError,
    add_robot_argument,
    report_task_error,
    with_robot,
)
from core.control.actions import RELAX_LEVELS
from core.control.controller import MotionController
from core.control.params import ControllerParams
from core.control.solver_output import without_solver_chatter
from core.execution.executor import ExecutionConfig
from core.execution.standing_loop import StandingLoop
from core.execution.taskloop import Disturbance, DisturbanceError, TaskLoop
from core.execution.trace import FORMATS, TraceError, unit_of
from core.planning import load_scene
from core.planning.ltl import TaskError
from core.planning.planner import plan_task
from core.scene import REGION_SHAPES, SceneError
from core.scene.room import start_room


def build_parser() -> argparse.ArgumentParser:
    p = Parser(
        prog="python -m core.run",
        description="Plan a pick-and-place task from an LTL formula and execute it in MuJoCo (headless): a co-safe task "
        "to its end, a standing order (e.g. 'G F book.pers') as a lasso, the prefix then the cycle again and again.",
        epilog="example: python -m core.run --scene assistive --regions circle --trace out/task1.npz "
        "'F(meat.heat & salad.pers & X F meat.pers)'",
    )
    p.add_argument("formula", metavar="FORMULA", help="LTL in Spot's syntax over object.label propositions")
    p.add_argument("--scene", default="assistive", help="a scene name in scenes/ or a path to a .toml (default: assistive)")
    add_robot_argument(p)
    p.add_argument("--regions", choices=REGION_SHAPES, default=None, help="region shape (default: the scene file's)")
    p.add_argument("--relax", choices=RELAX_LEVELS, default=ControllerParams.relax,
                   help="place: relax only the hold into the target region (the thesis); all: every step that can be "
                   f"relaxed (Table 4.1's relaxed column) (default: {ControllerParams.relax})")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a readable report")
    p.add_argument("--trace", metavar="FILE", default=None, help="save the per-step trace (.npz or .jsonl)")
    p.add_argument("--prune", action="store_true", help="prune impossible automaton edges before planning (§7.2)")
    p.add_argument("--time-budget", type=float, default=10.0, metavar="SECONDS", help="planning time budget (default: 10)")
    p.add_argument(
        "--disturb", action="append", default=[], metavar="T:OBJECT:WHERE",
        help="at simulated time T s a person puts OBJECT at WHERE (a location, or X,Y on the table); repeatable",
    )
    p.add_argument("--cycles", type=int, default=1, metavar="N",
                   help="a standing order stops after N turns of its cycle (default: 1; ignored for a co-safe task)")
    p.add_argument(
        "--action-time-limit", type=float, default=ExecutionConfig.action_time_limit, metavar="SECONDS",
        help=f"simulated seconds each action may take (default: {ExecutionConfig.action_time_limit:g})",
    )
    return p


@contextlib.contextmanager
def quiet_stdout():
    """Send anything libraries print while planning and executing to stderr, both Python-level and
    C-level (file descriptor 1), so that ``--json`` output stays parseable; OSQP's "Polishing not
    needed" lines are dropped (:mod:`core.control.solver_output`)."""
    sys.stdout.flush()
    try:
        fd = sys.stdout.fileno()
        saved = os.dup(fd)
    except (AttributeError, OSError, ValueError):  # no real file behind sys.stdout (captured)
        fd = saved = None
    try:
        if saved is not None:
            os.dup2(sys.stderr.fileno(), fd)
        with without_solver_chatter(sys.stderr):
            yield
    finally:
        sys.stdout.flush()
        if saved is not None:
            os.dup2(saved, fd)
            os.close(saved)


def run(scene, formula: str, prune: bool = False, time_budget: float = 10.0, config: ExecutionConfig = ExecutionConfig(),
        relax: str = ControllerParams.relax, disturbances=(), loop=None, on_sample=None, cycles: int | None = 1):
    """Plan ``formula`` in ``scene`` and execute the plan at relax level ``relax`` with the task loop
    (a standing order: ``cycles`` turns of its cycle, None until stopped); returns (planning result,
    execution result or None); the execution result carries ``replans`` and ``observed`` (and
    ``standing`` for a standing order). ``on_sample(sample)`` hears every recorded control step (a
    progress bar). The plan counts with the regions' room where the objects start
    (:func:`core.scene.room.start_room`)."""
    result = plan_task(scene, formula, prune=prune, time_budget=time_budget, room=start_room(scene))
    if result.plan is None:
        return result, None
    controller = MotionController(scene, params=ControllerParams(relax=relax))
    kw = {} if loop is None else {"loop": loop}
    if on_sample is not None:
        kw["on_sample"] = on_sample
    if result.lasso is not None:
        kw["cycles"] = cycles
    loop_class = StandingLoop if result.lasso is not None else TaskLoop
    executor = loop_class(scene, result, disturbances, controller=controller, config=config, prune=prune,
                          meta={"relax": relax}, **kw)
    return result, executor.run()


def report_json(scene, planning, execution, wall_seconds: float) -> dict:
    """The ``--json`` object (see the module docstring)."""
    out = {
        "formula": planning.formula,
        "satisfiable": planning.satisfiable,
        "executed": bool(execution is not None and execution.executed),
        "failure": None,
        "transfers": [t.to_json() for t in planning.plan.transfers] if planning.plan is not None else [],
        "actions": len(planning.plan.actions) if planning.plan is not None else 0,
        "actions_executed": 0,
        "final_objects": {},
        "regions": {},
        "min_signed_distance": {},
        "sim_seconds": 0.0,
        "wall_seconds": wall_seconds,
        "planning_seconds": planning.stats.get("seconds"),
    }
    if execution is None:
        out["failure"] = {"reason": planning.status, "message": f"no plan: {planning.reason}"}
        out["final_objects"] = {
            o.name: {"position": [*scene.location(o.initial).center[:2].tolist(), scene.table_top + o.height / 2],
                     "location": o.initial}
            for o in scene.objects
        }
        out["regions"] = {
            loc.name: {"label": loc.label, "center": loc.center.tolist(), "shape": scene.region_shape, "size": scene.region_size_of(loc.name)}
            for loc in scene.locations
        }
        return out
    out["failure"] = execution.failure.to_json() if execution.failure is not None else None
    out["actions_executed"] = sum(1 for r in execution.records if r.status == "done")
    out["final_objects"] = execution.final_objects
    out["regions"] = execution.regions
    out["min_signed_distance"] = execution.min_signed_distance
    out["sim_seconds"] = execution.sim_seconds
    out["execution_wall_seconds"] = execution.wall_seconds
    out["replans"] = execution.replans
    out["observed"] = execution.observed
    if execution.standing is not None:
        out["standing"] = True
        out.update(execution.standing)
    return out


def _readable(report: dict) -> str:
    lines = [f"formula:  {report['formula']}"]
    if not report["satisfiable"]:
        lines.append(report["failure"]["message"])
        return "\n".join(lines)
    lines.append(f"plan:     {len(report['transfers'])} transfers, {report['actions']} actions")
    for i, t in enumerate(report["transfers"], 1):
        lines.append(f"  {i}. {t['object']}: {t['from']} -> {t['to']}")
    for r in report.get("replans", []):
        moved = ", ".join(f"{t['object']} {t['from']} -> {t['to']}" for t in r["transfers"]) or "nothing to move"
        lines.append(f"  t={r['time']:.2f} s: {r['cause']}: replanned ({r['seconds'] * 1000:.1f} ms): {moved}")
    if report.get("standing"):
        cycle = ", ".join(f"{t['object']} {t['from']} -> {t['to']}" for t in report["cycle_transfers"]) or "rest"
        lines.append(f"cycle:    {cycle}; {report['cycles_done']}/{report['cycles']} turns done")
    status = "task done" if report["executed"] else "FAILED"
    if report.get("standing") and report["executed"]:
        status = "standing order kept"
    done = (f"{report['actions_executed']} actions" if report.get("standing")  # the plan's count is its prefix's
            else f"{report['actions_executed']}/{report['actions']} actions")
    lines.append(f"executed: {status}: {done}, {report['sim_seconds']:.1f} s simulated in {report['wall_seconds']:.1f} s")
    if report["failure"] is not None:
        lines.append(f"failure:  {report['failure']['message']}")
    lines.append("objects:")
    for name, o in report["final_objects"].items():
        x, y, z = o["position"]
        lines.append(f"  {name:8s} at ({x:+.3f}, {y:+.3f}, {z:+.3f})  in {o['location'] or '(no region)'}")
    worst = sorted(report["min_signed_distance"].items(), key=lambda kv: kv[1])[:4]
    if worst:
        lines.append("closest constraints: " + ", ".join(
            f"{k} {v * 1000:+.1f} {'mrad' if unit_of(k) == 'rad' else 'mm'}" for k, v in worst))
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.trace is not None and Path(args.trace).suffix not in FORMATS:
        print(f"error: --trace {args.trace}: use a {' or '.join(FORMATS)} file name", file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.cycles < 1:
        print(f"error: --cycles {args.cycles}: a standing order runs at least 1 turn of its cycle", file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.action_time_limit <= 0:
        print("error: --action-time-limit must be positive", file=sys.stderr)
        return EXIT_BAD_INPUT
    t0 = time.perf_counter()
    try:
        scene = load_scene(args.scene, regions=args.regions)
        if not scene.has_geometry:
            print(f"error: scene {scene.name!r} has no geometry ([robot], [table], location centres): it can be planned "
                  "(python -m core.plan) but not executed", file=sys.stderr)
            return EXIT_BAD_INPUT
        scene = with_robot(scene, args.robot)
        config = replace(ExecutionConfig(), action_time_limit=args.action_time_limit)
        disturbances = [Disturbance.parse(d, scene) for d in args.disturb]
        with quiet_stdout():
            planning, execution = run(scene, args.formula, args.prune, args.time_budget, config, args.relax, disturbances,
                                      cycles=args.cycles)
    except TaskError as e:
        return report_task_error(e, args.formula)
    except SceneError as e:
        print(f"error: invalid scene: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except (DisturbanceError, RobotChoiceError) as e:
        print(f"error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    report = report_json(scene, planning, execution, time.perf_counter() - t0)
    report["relax"] = args.relax
    report["robot"] = scene.robot.model
    if execution is not None and args.trace is not None:
        try:
            execution.trace.save(args.trace)
        except (TraceError, OSError) as e:
            print(f"error: cannot write the trace: {e}", file=sys.stderr)
            return EXIT_BAD_INPUT
    print(json.dumps(report, indent=2) if args.json else _readable(report))
    if execution is None:
        return EXIT_TIMEOUT if planning.status == "timeout" else EXIT_FAILED
    return EXIT_OK if execution.executed else EXIT_FAILED


if __name__ == "__main__":
    sys.exit(main())

"""``python -m core.bench execution [--json] [--runs R] [--regions square|circle] [--task N] [--relax place|all]``.

Thesis tasks 1-4 (eqs. 6.1-6.4), each planned once, executed in closed loop in MuJoCo ``R`` times (3
by default) per region shape and relax level: simulated seconds, wall seconds of the execution loop
(controller, servos, physics, trace; not the model build or the planning) and their ratio, the
real-time factor. Per level, the simulated seconds summed over the tasks and shapes, and the ratio
of level ``all`` to level ``place`` (goal: at most 0.70, with every run at least 10x faster than
real time). Medians over the runs; the machine is shared, so expect noise in the wall times (the
simulated times are deterministic). ``--json`` prints ``{"runs": [...], "levels": {...}, "ratio", "shapes": [...]}``; ``shapes``: a row per object
shape (:mod:`core.bench.shapes`, issue 20; ``--shapes without`` leaves them out, ``only`` runs them alone).

Where the time goes, per action kind and level (``actions`` in each run and level of the JSON, a
table in the text): the simulated seconds of the actions of that kind, and their *joint floor*: for
each action, the largest joint displacement over that joint's velocity limit, max_j |q_j(end) -
q_j(start)| / qdot_max,j — no controller moves the arm from where the action starts to where it ends
in less time. An action near its floor can only get faster by moving less (or at the same time as
another action), not by a looser objective.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np

from core.bench.shapes import print_rows, shape_rows
from core.control.actions import RELAX_LEVELS
from core.control.controller import MotionController
from core.control.params import ControllerParams
from core.execution.executor import Executor
from core.planning import load_scene
from core.planning.planner import THESIS_TASKS, plan_task
from core.run import quiet_stdout
from core.scene import REGION_SHAPES
from core.sim import SimWorld

TASKS = THESIS_TASKS
GOAL = 10.0
RATIO_GOAL = 0.70


def action_seconds(result, velocity_limit: np.ndarray) -> dict[str, dict[str, float | None]]:
    """Per action kind: simulated seconds and joint floor (None without a trace) of a run's actions."""
    out: dict[str, dict[str, float | None]] = {}
    trace = result.trace
    q = trace.arrays["q"] if trace is not None and len(trace) else None
    for rec in result.records:
        row = out.setdefault(rec.action.kind.value, {"seconds": 0.0, "joint_floor": 0.0 if q is not None else None})
        row["seconds"] += (rec.end if rec.end is not None else result.sim_seconds) - rec.start
        if q is not None:
            start, stop = trace.action_span(rec.index)
            if stop > start:
                end = q[stop] if stop < len(q) else q[stop - 1]
                row["joint_floor"] += float(np.max(np.abs(end - q[start]) / velocity_limit))
    return out


def _sum_actions(rows) -> dict[str, dict[str, float | None]]:
    out: dict[str, dict[str, float | None]] = {}
    for r in rows:
        for kind, v in r["actions"].items():
            acc = out.setdefault(kind, {"seconds": 0.0, "joint_floor": 0.0})
            acc["seconds"] += v["seconds"]
            acc["joint_floor"] = None if acc["joint_floor"] is None or v["joint_floor"] is None else acc["joint_floor"] + v["joint_floor"]
    return out


def measure(task: int = 2, regions: str = "square", runs: int = 3, record: bool = True, relax: str = ControllerParams.relax) -> dict:
    """Run thesis task ``task`` ``runs`` times at relax level ``relax``; medians of simulated and wall seconds,
    and where the last run's time went (:func:`action_seconds`)."""
    scene = load_scene("assistive", regions=regions)
    result = plan_task(scene, TASKS[task])
    if result.plan is None:
        raise RuntimeError(f"task {task} has no plan: {result.reason}")
    world = SimWorld(scene)
    sims, walls = [], []
    for _ in range(runs):
        world.reset()
        ctrl = MotionController(scene, params=ControllerParams(relax=relax))
        ex = Executor(scene, result.plan.actions, world=world, controller=ctrl, record=record)
        t0 = time.perf_counter()
        res = ex.run()
        walls.append(time.perf_counter() - t0)
        sims.append(res.sim_seconds)
        if not res.executed:
            raise RuntimeError(f"task {task} ({regions}, relax {relax}) did not run to the end: {res.failure}")
    actions = action_seconds(res, ctrl.robot.velocity_limit)
    sim, wall = statistics.median(sims), statistics.median(walls)
    return {
        "task": task,
        "regions": regions,
        "relax": relax,
        "runs": runs,
        "sim_seconds": sim,
        "wall_seconds": wall,
        "realtime_factor": sim / wall,
        "wall_seconds_all": walls,
        "goal": GOAL,
        "actions": actions,
    }


def compare(tasks, shapes, levels, runs: int = 3, record: bool = True) -> dict:
    """Every task in every shape at every level; per level the summed simulated seconds; the ratio."""
    rows = [measure(t, s, runs, record, level) for level in levels for t in tasks for s in shapes]
    sums = {level: sum(r["sim_seconds"] for r in rows if r["relax"] == level) for level in levels}
    walls = {level: sum(r["wall_seconds"] for r in rows if r["relax"] == level) for level in levels}
    out = {
        "runs": rows,
        "levels": {level: {"sim_seconds": sums[level], "wall_seconds": walls[level], "realtime_factor": sums[level] / walls[level],
                           "min_realtime_factor": min(r["realtime_factor"] for r in rows if r["relax"] == level),
                           "actions": _sum_actions([r for r in rows if r["relax"] == level])}
                   for level in levels},
        "ratio": sums["all"] / sums["place"] if {"all", "place"} <= set(levels) else None,
        "ratio_goal": RATIO_GOAL,
        "realtime_goal": GOAL,
        "default": ControllerParams.relax,
    }
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m core.bench execution", description=__doc__.split("\n\n")[1])
    p.add_argument("--json", action="store_true")
    p.add_argument("--runs", type=int, default=3)
    p.add_argument("--task", type=int, choices=sorted(TASKS), default=None, help="one task (default: all four)")
    p.add_argument("--regions", choices=REGION_SHAPES, default=None, help="one region shape (default: both)")
    p.add_argument("--relax", choices=RELAX_LEVELS, default=None, help="one relax level (default: both, and their ratio)")
    p.add_argument("--no-trace", action="store_true", help="do not record the per-step trace")
    p.add_argument("--shapes", choices=("with", "without", "only"), default="with",
                   help="the rows of one transfer per object shape (core.bench.shapes): with the thesis rows (default), "
                   "without them, or only them")
    args = p.parse_args(argv)
    if args.runs < 1:
        p.error("--runs must be at least 1")
    tasks = [args.task] if args.task else sorted(TASKS)
    shapes = [args.regions] if args.regions else list(REGION_SHAPES)
    levels = [args.relax] if args.relax else list(RELAX_LEVELS)
    try:
        with quiet_stdout():
            rows = shape_rows(shapes, args.runs, record=not args.no_trace) if args.shapes != "without" else None
            r = compare(tasks, shapes, levels, args.runs, record=not args.no_trace) if args.shapes != "only" else None
    except RuntimeError as e:
        print(f"error: {e}")
        return 1
    if r is None:
        if args.json:
            print(json.dumps({"shapes": rows}, indent=2))
        else:
            print_rows(rows, args.runs)
        return 0
    if rows is not None:
        r["shapes"] = rows
    if args.json:
        print(json.dumps(r, indent=2))
        return 0
    print(f"simulated seconds per task (median of {args.runs} runs; wall time and real-time factor of the execution loop)")
    print(f"{'task':6s}{'regions':9s}" + "".join(f"{lvl + ' sim s':>14s}{'x real time':>13s}" for lvl in levels)
          + (f"{'all/place':>11s}" if r["ratio"] is not None else ""))
    for t in tasks:
        for s in shapes:
            cells = {row["relax"]: row for row in r["runs"] if row["task"] == t and row["regions"] == s}
            line = f"{t:<6d}{s:9s}" + "".join(f"{cells[lvl]['sim_seconds']:14.2f}{cells[lvl]['realtime_factor']:12.1f}x" for lvl in levels)
            if r["ratio"] is not None:
                line += f"{cells['all']['sim_seconds'] / cells['place']['sim_seconds']:11.2f}"
            print(line)
    print(f"{'sum':15s}" + "".join(f"{r['levels'][lvl]['sim_seconds']:14.2f}{r['levels'][lvl]['realtime_factor']:12.1f}x" for lvl in levels)
          + (f"{r['ratio']:11.2f}" if r["ratio"] is not None else ""))
    slowest = min(v["min_realtime_factor"] for v in r["levels"].values())
    print(f"slowest run {slowest:.1f}x real time ({'meets' if slowest >= GOAL else 'misses'} the {GOAL:.0f}x goal)")
    print("where the time goes (simulated seconds per action kind, summed; joint floor: what the joint velocity limits allow)")
    kinds = [k for k in r["levels"][levels[0]]["actions"]]
    print(f"{'action':18s}" + "".join(f"{lvl + ' s':>10s}{'floor':>8s}" for lvl in levels))
    for kind in kinds:
        cells = [r["levels"][lvl]["actions"].get(kind, {"seconds": 0.0, "joint_floor": None}) for lvl in levels]
        print(f"{kind:18s}" + "".join(f"{c['seconds']:10.1f}" + (f"{c['joint_floor']:8.1f}" if c["joint_floor"] is not None else f"{'-':>8s}")
                                      for c in cells))
    if r["ratio"] is not None:
        print(f"all / place = {r['ratio']:.2f} ({'meets' if r['ratio'] <= RATIO_GOAL else 'misses'} the {RATIO_GOAL:.2f} goal); "
              f"default level: {r['default']}")
    if rows is not None:
        print_rows(rows, args.runs)
    return 0

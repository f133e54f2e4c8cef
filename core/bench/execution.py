"""``python -m core.bench execution [--json] [--runs R] [--regions square|circle] [--task N] [--relax place|all]``.

Thesis tasks 1-4 (eqs. 6.1-6.4), each planned once, executed in closed loop in MuJoCo ``R`` times (3
by default) per region shape and relax level: simulated seconds, wall seconds of the execution loop
(controller, servos, physics, trace; not the model build or the planning) and their ratio, the
real-time factor. Per level, the simulated seconds summed over the tasks and shapes, and the ratio
of level ``all`` to level ``place`` (goal: at most 0.70, with every run at least 10x faster than
real time). Medians over the runs; the machine is shared, so expect noise in the wall times (the
simulated times are deterministic). ``--json`` prints ``{"runs": [...], "levels": {...}, "ratio"}``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

from core.actions import RELAX_LEVELS
from core.controller import MotionController
from core.executor import Executor
from core.params import ControllerParams
from core.planner import THESIS_TASKS, plan_task
from core.run import quiet_stdout
from core.scene import REGION_SHAPES, load_scene
from core.sim import SimWorld

TASKS = THESIS_TASKS
GOAL = 10.0
RATIO_GOAL = 0.70


def measure(task: int = 2, regions: str = "square", runs: int = 3, record: bool = True, relax: str = ControllerParams.relax) -> dict:
    """Run thesis task ``task`` ``runs`` times at relax level ``relax``; medians of simulated and wall seconds."""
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
    sim, wall = statistics.median(sims), statistics.median(walls)
    return {
        "task": task,
        "regions": regions,
        "relax": relax,
        "runs": runs,
        "actions": len(result.plan.actions),
        "sim_seconds": sim,
        "wall_seconds": wall,
        "realtime_factor": sim / wall,
        "wall_seconds_all": walls,
        "goal": GOAL,
    }


def compare(tasks, shapes, levels, runs: int = 3, record: bool = True) -> dict:
    """Every task in every shape at every level; per level the summed simulated seconds; the ratio."""
    rows = [measure(t, s, runs, record, level) for level in levels for t in tasks for s in shapes]
    sums = {level: sum(r["sim_seconds"] for r in rows if r["relax"] == level) for level in levels}
    walls = {level: sum(r["wall_seconds"] for r in rows if r["relax"] == level) for level in levels}
    out = {
        "runs": rows,
        "levels": {level: {"sim_seconds": sums[level], "wall_seconds": walls[level], "realtime_factor": sums[level] / walls[level],
                           "min_realtime_factor": min(r["realtime_factor"] for r in rows if r["relax"] == level)}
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
    args = p.parse_args(argv)
    if args.runs < 1:
        p.error("--runs must be at least 1")
    tasks = [args.task] if args.task else sorted(TASKS)
    shapes = [args.regions] if args.regions else list(REGION_SHAPES)
    levels = [args.relax] if args.relax else list(RELAX_LEVELS)
    try:
        with quiet_stdout():
            r = compare(tasks, shapes, levels, args.runs, record=not args.no_trace)
    except RuntimeError as e:
        print(f"error: {e}")
        return 1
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
    if r["ratio"] is not None:
        print(f"all / place = {r['ratio']:.2f} ({'meets' if r['ratio'] <= RATIO_GOAL else 'misses'} the {RATIO_GOAL:.2f} goal); "
              f"default level: {r['default']}")
    return 0

"""``python -m core.bench execution [--json] [--runs R] [--regions square|circle] [--task 1|2]``.

Thesis task 2 (eq. 6.2) planned once, then executed in closed loop in MuJoCo ``R`` times (3 by
default): simulated seconds, wall seconds of the execution loop (controller, servos, physics,
trace; not the model build or the planning) and their ratio, the real-time factor. Medians over
the runs; the machine is shared, so expect noise. Goal: at least 10x faster than real time.
``--json`` prints ``{"sim_seconds", "wall_seconds", "realtime_factor", ...}``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

from core.executor import Executor
from core.planner import THESIS_TASKS, plan_task
from core.run import quiet_stdout
from core.scene import REGION_SHAPES, load_scene
from core.sim import SimWorld

TASKS = THESIS_TASKS
GOAL = 10.0


def measure(task: int = 2, regions: str = "square", runs: int = 3, record: bool = True) -> dict:
    """Run thesis task ``task`` ``runs`` times; medians of simulated and wall seconds."""
    scene = load_scene("assistive", regions=regions)
    result = plan_task(scene, TASKS[task])
    if result.plan is None:
        raise RuntimeError(f"task {task} has no plan: {result.reason}")
    world = SimWorld(scene)
    sims, walls, executed = [], [], []
    for _ in range(runs):
        world.reset()
        ex = Executor(scene, result.plan.actions, world=world, record=record)
        t0 = time.perf_counter()
        res = ex.run()
        walls.append(time.perf_counter() - t0)
        sims.append(res.sim_seconds)
        executed.append(res.executed)
        if not res.executed:
            raise RuntimeError(f"task {task} did not run to the end: {res.failure}")
    sim, wall = statistics.median(sims), statistics.median(walls)
    return {
        "task": task,
        "regions": regions,
        "runs": runs,
        "actions": len(result.plan.actions),
        "sim_seconds": sim,
        "wall_seconds": wall,
        "realtime_factor": sim / wall,
        "wall_seconds_all": walls,
        "goal": GOAL,
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m core.bench execution", description=__doc__.split("\n\n")[1])
    p.add_argument("--json", action="store_true")
    p.add_argument("--runs", type=int, default=3)
    p.add_argument("--task", type=int, choices=sorted(TASKS), default=2)
    p.add_argument("--regions", choices=REGION_SHAPES, default="square")
    p.add_argument("--no-trace", action="store_true", help="do not record the per-step trace")
    args = p.parse_args(argv)
    if args.runs < 1:
        p.error("--runs must be at least 1")
    try:
        with quiet_stdout():
            r = measure(args.task, args.regions, args.runs, record=not args.no_trace)
    except RuntimeError as e:
        print(f"error: {e}")
        return 1
    if args.json:
        print(json.dumps(r, indent=2))
    else:
        verdict = "meets" if r["realtime_factor"] >= GOAL else "misses"
        print(
            f"task {r['task']} ({r['regions']} regions, {r['actions']} actions): {r['sim_seconds']:.1f} s simulated in "
            f"{r['wall_seconds']:.2f} s wall (median of {r['runs']}): {r['realtime_factor']:.1f}x real time "
            f"({verdict} the {GOAL:.0f}x goal)"
        )
    return 0

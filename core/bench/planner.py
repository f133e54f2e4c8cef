"""``python -m core.bench planner [--json] [--runs N] [--reference]``: the planner next to Table 6.1.

Per thesis task 1-4: automaton size (and pruned size), explored search nodes, plan edges and the
median planning time (automaton + product search, fresh each run) next to the thesis's figures;
then the abstraction growth of §5.1: every region split into k in {1, 2, 4} locations of the same
label, with the abstraction's node count and the planning time of task 1; then regions that hold
several objects (:mod:`core.bench.shared_regions`); then planning at scale, N objects on generated
tables (:mod:`core.bench.scale`; ``--scale-only`` runs that section alone); then standing orders
planned as lassos, each next to the exhaustive lasso search in the same run (:mod:`core.bench.lasso`;
``--lasso-only`` runs that section alone). ``--reference`` also runs the exhaustive breadth-first
search (slow: seconds) and prints its explored product nodes.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import sys
import time

from core.bench.lasso import bench_lasso, render_lasso
from core.bench.scale import bench_scale, render_scale
from core.bench.shared_regions import bench_shared, render_shared
from core.planning import load_scene
from core.planning.abstraction import Abstraction
from core.planning.exhaustive import exhaustive_search
from core.planning.ltl import Automaton
from core.planning.planner import TABLE_6_1, THESIS_TASKS, plan_task
from core.scene import Location, ObjectSpec, Scene

SPLITS = (1, 2, 4)


def split_scene(scene: Scene, k: int) -> Scene:
    """Every location replaced by ``k`` locations ``name_1..name_k`` of the same label (§5.1);
    objects start on the first one of their location."""
    if k == 1:
        return scene
    locs = tuple(
        Location(f"{loc.name}_{i}", loc.label, loc.center, loc.colour) for loc in scene.locations for i in range(1, k + 1)
    )
    objs = tuple(ObjectSpec(o.name, f"{o.initial}_1", o.colour, o.size) for o in scene.objects)
    return dataclasses.replace(scene, locations=locs, objects=objs, name=f"{scene.name}-split{k}")


def bench(runs: int = 7, reference: bool = False) -> dict:
    scene = load_scene("assistive")
    plan_task(scene, THESIS_TASKS[1])  # warm-up: imports, Spot's first translation
    tasks = []
    for k, formula in THESIS_TASKS.items():
        secs, cpu = [], []
        for _ in range(runs):
            c0 = time.process_time()
            res = plan_task(scene, formula, time_budget=60.0)
            cpu.append(time.process_time() - c0)
            secs.append(res.stats["seconds"])
        pruned = plan_task(scene, formula, prune=True, time_budget=60.0)
        row = {
            "task": k,
            "states": res.automaton.num_states,
            "edges": res.automaton.num_edges,
            "pruned_states": pruned.automaton.num_states,
            "pruned_edges": pruned.automaton.num_edges,
            "explored": res.stats["explored"],
            "plan_edges": res.plan.edges,
            "transfers": len(res.plan.transfers),
            "seconds": statistics.median(secs),
            "seconds_min": min(secs),
            "cpu_seconds": statistics.median(cpu),
            "pruned_plan_edges": pruned.plan.edges,
            "thesis": TABLE_6_1[k],
        }
        if reference:
            t = time.perf_counter()
            ref = exhaustive_search(Abstraction(scene), Automaton.from_formula(formula))
            row["reference"] = {"explored": ref.explored, "plan_edges": ref.edges, "seconds": time.perf_counter() - t}
        tasks.append(row)
    growth = []
    for k in SPLITS:
        s = split_scene(scene, k)
        secs = []
        for _ in range(runs):
            res = plan_task(s, THESIS_TASKS[1], time_budget=60.0)
            secs.append(res.stats["seconds"])
        plain = plan_task(s, THESIS_TASKS[1], time_budget=60.0, heuristic=False)  # one run: slow at k=4
        growth.append({
            "k": k,
            "locations": len(s.locations),
            "abstraction_nodes": Abstraction(s).node_count(),
            "explored": res.stats["explored"],
            "plan_edges": res.plan.edges,
            "seconds": statistics.median(secs),
            "no_heuristic": {"explored": plain.stats["explored"], "seconds": plain.stats["seconds"]},
        })
    return {"runs": runs, "tasks": tasks, "abstraction_growth": growth, "shared_regions": bench_shared(runs, reference),
            "scale": bench_scale(), "lasso": bench_lasso(scene, runs)}


def render(data: dict) -> str:
    if "tasks" not in data:
        return "\n".join(render_scale(data["scale"]) if "scale" in data else render_lasso(data["lasso"], data["runs"]))
    lines = [f"planner: thesis tasks 1-4 on the assistive scene (median of {data['runs']} runs; "
             "time = automaton + product search)", ""]
    head = (f"{'task':>4}  {'states/edges':>12}  {'pruned':>8}  {'explored':>8}  {'plan edges':>10}  {'time':>9}  {'cpu':>8}"
            f"   | thesis: {'states/edges':>12}  {'explored':>8}  {'time':>7}")
    lines += [head, "-" * len(head)]
    for r in data["tasks"]:
        t = r["thesis"]
        lines.append(
            f"{r['task']:>4}  {r['states']:>5}/{r['edges']:<6}  {r['pruned_states']:>3}/{r['pruned_edges']:<4}"
            f"  {r['explored']:>8}  {r['plan_edges']:>10}  {r['seconds'] * 1000:>6.1f} ms  {r['cpu_seconds'] * 1000:>5.1f} ms"
            f"   |         {t['states']:>5}/{t['edges']:<6}  {t['explored']:>8}  {t['seconds']:>5.2f} s"
        )
    if any("reference" in r for r in data["tasks"]):
        lines += ["", "exhaustive breadth-first search of the full product (the optimality reference):"]
        for r in data["tasks"]:
            ref = r["reference"]
            lines.append(f"  task {r['task']}: {ref['explored']:>7} product nodes explored, plan edges {ref['plan_edges']}, "
                         f"{ref['seconds']:.2f} s")
    lines += ["", "time = wall-clock median (stats.seconds); cpu = process CPU time median (steadier on a busy machine)",
              "explored = decision points expanded by the A* search over macro edges (the thesis counts product nodes)",
              "pruned = automaton after dropping edges that need one object in two labels (§7.2); plans equally long",
              "", "abstraction growth when every region is split into k locations (§5.1), task 1:", ""]
    head = (f"{'k':>2}  {'locations':>9}  {'abstraction nodes':>17}  {'plan edges':>10}  {'explored':>8}  {'time':>9}"
            f"   | no heuristic (1 run): {'explored':>8}  {'time':>9}")
    lines += [head, "-" * len(head)]
    for g in data["abstraction_growth"]:
        nh = g["no_heuristic"]
        lines.append(f"{g['k']:>2}  {g['locations']:>9}  {g['abstraction_nodes']:>17,}  {g['plan_edges']:>10}  {g['explored']:>8}  "
                     f"{g['seconds'] * 1000:>6.1f} ms   |                       {nh['explored']:>8}  {nh['seconds'] * 1000:>6.0f} ms")
    lines += ["(split regions give more room, e.g. four 'pers' locations, so task 1 needs fewer transfers)"]
    lines += render_shared(data["shared_regions"])
    lines += render_scale(data["scale"])
    lines += render_lasso(data["lasso"], data["runs"])
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m core.bench planner", description=__doc__.splitlines()[0])
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--runs", type=int, default=7, help="runs per measurement (median; default 7, at least 5)")
    p.add_argument("--reference", action="store_true", help="also run the exhaustive BFS (slow)")
    p.add_argument("--scale-only", action="store_true", help="run only the scale section (generated tables, N objects)")
    p.add_argument("--lasso-only", action="store_true", help="run only the standing orders' lasso section (thesis scene)")
    args = p.parse_args(argv)
    if args.scale_only:
        data = {"scale": bench_scale()}
    elif args.lasso_only:
        data = {"runs": max(5, args.runs), "lasso": bench_lasso(load_scene("assistive"), max(5, args.runs))}
    else:
        data = bench(max(5, args.runs), args.reference)
    print(json.dumps(data, indent=2) if args.json else render(data))
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The shared-region section of ``python -m core.bench planner`` (thesis §7.2: regions that hold
several objects).

* the tidy scene's task presets (``scenes/tidy.toml``: a box of capacity 3, a bowl and a tray of 2);
* a sorting task: 6 objects into 2 regions of capacity 3 among 8 other locations;
* the §5.1 growth table with capacities: every assistive region holding k objects (one location
  each) next to the split of every region into k locations, task 1.

The fast search is exact (A* with an admissible heuristic; ``tests/test_capacity.py`` checks it
against the exhaustive search with capacities); ``--reference`` runs the exhaustive search here
too where it finishes in reasonable time (the tidy tasks).
"""

from __future__ import annotations

import dataclasses
import statistics
import time

from core.planning import load_scene
from core.planning.abstraction import Abstraction
from core.planning.exhaustive import exhaustive_search
from core.planning.ltl import Automaton
from core.planning.planner import THESIS_TASKS, plan_task
from core.scene import Location, ObjectSpec, Scene
from core.scene.packing import initial_layout
from core.scene.room import observed_room

SORT_FORMULA = "F(r1.red & r2.red & r3.red & b1.blue & b2.blue & b3.blue)"


def sorting_scene() -> Scene:
    """Six objects (three red, three blue) on spots s1..s6 of eight, two bins of capacity 3."""
    locs = (Location("red_bin", "red", capacity=3), Location("blue_bin", "blue", capacity=3),
            *(Location(f"s{i}", "spot") for i in range(1, 9)))
    objs = tuple(ObjectSpec(n, f"s{i}") for i, n in enumerate(("r1", "b1", "r2", "b2", "r3", "b3"), 1))
    return Scene("sorting", "6 objects into 2 bins of capacity 3", objs, locs)


def _median_plan(scene, formula, runs, poses=None):
    """Median planning seconds over ``runs`` and the last result; with ``poses`` ({object: (x, y)}) the
    regions' room computed from them every run and timed with the plan (issue 19)."""
    secs, res = [], None
    for _ in range(runs):
        t0 = time.perf_counter()
        room = None if poses is None else observed_room(scene, poses, scene.initial_placement)
        res = plan_task(scene, formula, time_budget=60.0, room=room)
        secs.append(time.perf_counter() - t0 if poses is not None else res.stats["seconds"])
    return statistics.median(secs), res


def apple_in_the_tray(shape: str) -> Scene:
    """tidy with the apple in the middle of the tray (issue 19): no room for the pear until it shifts."""
    tidy = load_scene("tidy").with_regions(shape)
    centre = tuple(float(v) for v in tidy.location("tray").center[:2])
    objects = tuple(dataclasses.replace(o, initial="tray", position=centre) if o.name == "apple" else o for o in tidy.objects)
    return dataclasses.replace(tidy, objects=objects)


def bench_shared(runs: int, reference: bool = False) -> dict:
    rows = []
    tidy = load_scene("tidy")
    cases = [(f"tidy: {t.title}", tidy, t.formula) for t in tidy.tasks]
    cases.append(("sorting: 6 objects into 2 bins of 3 (8 more spots)", sorting_scene(), SORT_FORMULA))
    poses = {}
    for shape in ("square", "circle"):
        scene = apple_in_the_tray(shape)
        what = f"tidy: apple mid-tray ({shape}), room from poses"
        cases.append((what, scene, "F(pear.tray & apple.tray)"))
        poses[what] = initial_layout(scene)
    for what, scene, formula in cases:
        t, res = _median_plan(scene, formula, runs, poses.get(what))
        row = {"case": what, "formula": formula, "status": res.status, "explored": res.stats["explored"],
               "plan_edges": res.plan.edges if res.plan else None,
               "transfers": len(res.plan.transfers) if res.plan else None, "seconds": t,
               "abstraction_nodes": Abstraction(scene, room=observed_room(scene, poses[what], scene.initial_placement)
                                                if what in poses else None).node_count()}
        if reference and scene is tidy:
            t0 = time.perf_counter()
            ref = exhaustive_search(Abstraction(scene), Automaton.from_formula(formula))
            row["reference"] = {"plan_edges": ref.edges, "explored": ref.explored, "seconds": time.perf_counter() - t0}
        rows.append(row)
    base = load_scene("assistive")
    growth = []
    for k in (1, 2, 4):
        s = dataclasses.replace(base, locations=tuple(dataclasses.replace(loc, capacity=k) for loc in base.locations),
                                name=f"assistive-capacity{k}")
        t, res = _median_plan(s, THESIS_TASKS[1], runs)
        growth.append({"capacity": k, "locations": len(s.locations), "abstraction_nodes": Abstraction(s).node_count(),
                       "plan_edges": res.plan.edges, "explored": res.stats["explored"], "seconds": t})
    return {"cases": rows, "capacity_growth": growth}


def render_shared(data: dict) -> list[str]:
    lines = ["", "shared regions (§7.2), median time; goal: each planned optimally in <= 100 ms:", ""]
    head = f"{'case':52s} {'nodes':>11} {'transfers':>9} {'edges':>5} {'explored':>8} {'time':>9}"
    lines += [head, "-" * len(head)]
    for r in data["cases"]:
        lines.append(f"{r['case']:52s} {r['abstraction_nodes']:>11,} {r['transfers'] or 0:>9} {r['plan_edges'] or 0:>5} "
                     f"{r['explored']:>8} {r['seconds'] * 1000:>6.1f} ms")
        if "reference" in r:
            ref = r["reference"]
            lines.append(f"{'  exhaustive search: plan edges':52s} {'':>11} {'':>9} {ref['plan_edges']:>5} {ref['explored']:>8} "
                         f"{ref['seconds'] * 1000:>6.0f} ms")
    lines += ["", "abstraction growth with capacities (§5.1), task 1: every region holds k objects (one location each)", ""]
    head = f"{'k':>2}  {'locations':>9}  {'abstraction nodes':>17}  {'plan edges':>10}  {'explored':>8}  {'time':>9}"
    lines += [head, "-" * len(head)]
    for g in data["capacity_growth"]:
        lines.append(f"{g['capacity']:>2}  {g['locations']:>9}  {g['abstraction_nodes']:>17,}  {g['plan_edges']:>10}  "
                     f"{g['explored']:>8}  {g['seconds'] * 1000:>6.1f} ms")
    lines += ["(a placement maps each object to a location: objects sharing a region are not ordered, so k objects in",
              " one region count once, not k! times; fewer nodes than k split locations, same room)"]
    return lines

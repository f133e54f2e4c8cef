"""``python -m core.bench replan [--json] [--runs N] [--states N] [--seed S]``: the task loop's
replanning step, observed state -> new plan (:func:`core.planning.planner.plan_task` with ``placement``,
``held``, ``automaton_state`` and the run's automaton reused, as :class:`core.execution.taskloop.TaskLoop`
calls it, after the run's first plan: a replan reuses that plan's heuristic when its relaxed graph
holds the new start, see ``core.planning.heuristic.cached_heuristic``).

Two sets of observed states on the assistive scene: the disturbance cases of the task-loop tests
(a person serves the salad first, takes back the placed book, takes the meat out of the gripper, puts
an object down between regions), and random states of tasks 1-4 (random placements, one object held
or loose at times, the automaton state reached by a random earlier letter). Each state is planned
``--runs`` times; the table gives the median per state's median and the worst. Goal: median <= 10 ms,
worst <= 50 ms.

The same on the largest case of the scale section (:mod:`core.bench.scale`, issue #24): the cyclic
permutation of 20 objects on 40 locations, planned once (optimally, by the placement bound); then
``--states`` observed states along that plan: at a random node of it (an object held at times) a
person moves one other object to a random free location (or puts it down between regions), the
automaton state the plan's word reached stepped by the new letter, planned again optimally.
"""

from __future__ import annotations

import argparse
import json
import random
import statistics
import sys
import time

from core.bench.scale import cyclic_case
from core.planning import load_scene
from core.planning.abstraction import LOOSE, Abstraction
from core.planning.ltl import Automaton
from core.planning.planner import THESIS_TASKS, plan_task
from core.scene import INTER

START = {"meat": "prep", "salad": "wait", "book": "pers1", "pen": "pen"}
DISTURBANCES = [
    ("salad served by a person while the book is carried", 1, {**START, "salad": "pers2"}, "book"),
    ("placed book taken back to pers1", 1, {**START, "book": "pers1", "salad": "pers2"}, None),
    ("meat taken out of the gripper, left between regions", 1, {**START, "meat": LOOSE, "book": "book", "salad": "pers2"}, None),
    ("salad put down between regions", 1, {**START, "salad": LOOSE}, None),
    ("meat put into heat by a person (task 2)", 2, {**START, "meat": "heat"}, None),
    ("pen served by a person (task 3)", 3, {**START, "pen": "pers2"}, None),
    ("book and pen moved by a person (task 4)", 4, {**START, "book": "book", "pen": "pers2"}, "salad"),
]


def _state(a: Automaton, scene, placement, held, earlier=None):
    A = Abstraction.for_state(scene, placement)
    start = A.initial_node({o: loc for o, loc in placement.items() if o != held}, held=held)
    z = a.step(a.initial, a.letter(A.true_propositions(A.initial_node(), a.propositions)))
    if earlier is not None and z is not None:
        z = a.step(z, earlier)
    return None if z is None else a.step(z, a.letter(A.true_propositions(start, a.propositions)))


def _time(scene, task, a, placement, held, z, runs):
    ts, res = [], None
    for _ in range(runs):
        t0 = time.perf_counter()
        res = plan_task(scene, THESIS_TASKS[task], placement={o: l for o, l in placement.items() if o != held}, held=held,
                        gripper=INTER, automaton_state=z, automaton=a, time_budget=10.0)
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts), res


def bench(runs: int = 5, states: int = 40, seed: int = 0) -> dict:
    scene = load_scene("assistive")
    automata = {t: Automaton.from_formula(f) for t, f in THESIS_TASKS.items()}
    for t, a in automata.items():  # the run's first plan, as the task loop has made it before any replan
        plan_task(scene, THESIS_TASKS[t], automaton=a)
    rows = []
    for what, task, placement, held in DISTURBANCES:
        a = automata[task]
        z = _state(a, scene, placement, held)
        if z is None or not a.can_reach_goal(z):
            continue
        t, res = _time(scene, task, a, placement, held, z, runs)
        rows.append({"case": what, "task": task, "ms": t * 1000, "status": res.status,
                     "transfers": len(res.plan.transfers) if res.plan else None, "kind": "disturbance"})
    rng = random.Random(seed)
    objs, locs = scene.object_names, scene.location_names
    tries = 0
    while sum(r["kind"] == "random" for r in rows) < states and tries < states * 50:
        tries += 1
        task = rng.choice(list(THESIS_TASKS))
        a = automata[task]
        placement = dict(zip(objs, rng.sample(locs, len(objs))))
        held = rng.choice(objs) if rng.random() < 0.4 else None
        if held is not None:
            placement[held] = None
        for o in objs:
            if o != held and rng.random() < 0.1:
                placement[o] = LOOSE
        earlier = a.letter(rng.sample(a.propositions, 2)) if rng.random() < 0.5 else None
        z = _state(a, scene, placement, held, earlier)
        if z is None or not a.can_reach_goal(z):
            continue
        t, res = _time(scene, task, a, placement, held, z, runs)
        rows.append({"case": f"random state (task {task})", "task": task, "ms": t * 1000, "status": res.status,
                     "transfers": len(res.plan.transfers) if res.plan else None, "kind": "random"})
    ms = [r["ms"] for r in rows]
    return {
        "runs": runs,
        "states": len(rows),
        "median_ms": statistics.median(ms),
        "p90_ms": sorted(ms)[int(0.9 * (len(ms) - 1))],
        "worst_ms": max(ms),
        "goal": {"median_ms": 10.0, "worst_ms": 50.0},
        "rows": rows,
    }


def bench_scale(runs: int = 5, states: int = 40, seed: int = 0) -> dict:
    """Replans on the largest scale case (module doc): median and worst of the states' medians."""
    what, scene, formula = cyclic_case(20)
    a = Automaton.from_formula(formula)
    first = plan_task(scene, formula, automaton=a, time_budget=10.0)  # the run's first plan
    plan = first.plan
    locs = scene.location_names
    caps = {loc.name: loc.capacity for loc in scene.locations}
    rng = random.Random(seed)
    rows = []
    tries = 0
    while len(rows) < states and tries < states * 50:
        tries += 1
        k = rng.randrange(len(plan.nodes) - 1)
        node = plan.nodes[k]
        placement = {o: (None if loc == INTER else loc) for o, loc in node.placement.items()}
        held = node.held
        person = rng.choice([o for o in placement if o != held])
        free = [loc for loc in locs if sum(v == loc for v in placement.values()) < caps[loc]]
        placement[person] = LOOSE if rng.random() < 0.1 else rng.choice(free)
        A = Abstraction.for_state(scene, placement)
        start = A.initial_node({o: loc for o, loc in placement.items() if o != held}, held=held)
        z = a.step(plan.dfa_run[k], a.letter(A.true_propositions(start, a.propositions)))
        if z is None or not a.can_reach_goal(z):
            continue
        ts, cpu, res = [], [], None
        for _ in range(runs):
            t0, c0 = time.perf_counter(), time.process_time()
            res = plan_task(scene, formula, placement={o: loc for o, loc in placement.items() if o != held}, held=held,
                            gripper=INTER, automaton_state=z, automaton=a, time_budget=10.0)
            ts.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
        rows.append({"node": k, "held": held, "person": person, "to": placement[person], "ms": statistics.median(ts) * 1000,
                     "cpu_ms": statistics.median(cpu) * 1000,
                     "status": res.status, "explored": res.stats["explored"], "gap": res.stats.get("gap"),
                     "transfers": len(res.plan.transfers) if res.plan else None})
    ms = [r["ms"] for r in rows]
    cpu_ms = sorted(r["cpu_ms"] for r in rows)
    return {"case": what, "cpu_median_ms": statistics.median(cpu_ms), "cpu_worst_ms": cpu_ms[-1], "first_plan_ms": first.stats["seconds"] * 1000, "plan_nodes": len(plan.nodes),
            "runs": runs, "states": len(rows), "median_ms": statistics.median(ms), "p90_ms": sorted(ms)[int(0.9 * (len(ms) - 1))],
            "worst_ms": max(ms), "optimal": all(r["gap"] == 1.0 for r in rows), "goal": {"median_ms": 10.0, "worst_ms": 50.0},
            "rows": rows}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m core.bench replan", description=__doc__.split("\n\n")[0])
    p.add_argument("--json", action="store_true")
    p.add_argument("--runs", type=int, default=5, help="plans per state (median taken)")
    p.add_argument("--states", type=int, default=40, help="random observed states")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    r = bench(args.runs, args.states, args.seed)
    big = bench_scale(args.runs, args.states, args.seed)
    if args.json:
        print(json.dumps({**r, "scale": big}, indent=2))
        return 0
    print("replanning (observed state -> new plan), assistive scene, median of", r["runs"], "runs per state\n")
    print(f"{'case':58s} {'status':8s} {'transfers':>9s} {'ms':>8s}")
    for row in r["rows"]:
        if row["kind"] == "disturbance":
            print(f"{row['case']:58s} {row['status']:8s} {row['transfers'] or 0:9d} {row['ms']:8.2f}")
    rnd = [row for row in r["rows"] if row["kind"] == "random"]
    if rnd:
        rms = sorted(row["ms"] for row in rnd)
        print(f"{f'{len(rnd)} random states of tasks 1-4 (median / worst)':58s} {'':8s} {'':9s} "
              f"{statistics.median(rms):8.2f} / {rms[-1]:.2f}")
    print(f"\nall {r['states']} states: median {r['median_ms']:.2f} ms, p90 {r['p90_ms']:.2f} ms, worst {r['worst_ms']:.2f} ms "
          f"(goal: median <= 10 ms, worst <= 50 ms)")
    print(f"\nreplanning on the largest scale case ({big['case']}, first plan {big['first_plan_ms']:.0f} ms, "
          f"{big['plan_nodes']} nodes): {big['states']} states along the plan, one object moved by a person")
    print(f"all {big['states']} states: median {big['median_ms']:.2f} ms, p90 {big['p90_ms']:.2f} ms, worst {big['worst_ms']:.2f} ms, "
          f"{'all proven optimal' if big['optimal'] else 'NOT all proven optimal'} (goal: median <= 10 ms, worst <= 50 ms)")
    print(f"process CPU time (steadier on a busy machine): median {big['cpu_median_ms']:.2f} ms, worst {big['cpu_worst_ms']:.2f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())

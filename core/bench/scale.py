"""The scale section of ``python -m core.bench planner`` (issue #24; thesis §7.2, the curse of
dimensionality): generated tables with N objects, planned exactly (and with ``--bound``).

* cyclic permutation: N objects on N of 2N single-object locations, each location its own label,
  "every object to the next one's place" ``F(o0.l1 & o1.l2 & ... & o(N-1).l0)``: N + 1 transfers;
* random permutation of the same table (seeded; its cycles each need one transfer more);
* clear the table: N objects on N table spots, each to one of three labels (``shelf``, ``bin``,
  ``box``, capacity 1 each, a few locations to spare);
* sorting with capacities: N objects, half red and half blue, the red ones in the blue bin and the
  blue ones in the red bin (one location each, capacity N/2), two free spots.

Each row: status, time, explored decision points, the plan's transfers against the lower bound on
transfers at the start (:func:`core.planning.placement_bound.transfer_lower_bound`) and, for a
bounded or anytime plan, its proven gap (cost over the proven lower bound on the optimum).
"""

from __future__ import annotations

import random
import statistics

from core.planning.planner import plan_task
from core.scene import Location, ObjectSpec, Scene

CYCLIC_N = (6, 8, 10, 12, 14, 16, 18, 20)
BOUNDED = ((20, 1.5),)
"""(N, W): cyclic permutations also planned with ``bound=W`` (weighted A*)."""
RANDOM_N = (12, 16, 20)
CLEAR_N = (12, 16, 20)
SORT_N = (8, 12, 16)
TIME_BUDGET = 10.0


def table_scene(n: int, name: str) -> Scene:
    """N objects o0..o(N-1) on l0..l(N-1) of 2N single-object locations l0..l(2N-1), each labelled
    by its own name (no geometry: planning only)."""
    locs = tuple(Location(f"l{j}", f"l{j}") for j in range(2 * n))
    objs = tuple(ObjectSpec(f"o{i}", f"l{i}") for i in range(n))
    return Scene(name, f"{n} objects on {2 * n} locations", objs, locs)


def permutation_formula(perm: list[int]) -> str:
    return "F(" + " & ".join(f"o{i}.l{j}" for i, j in enumerate(perm)) + ")"


def cyclic_case(n: int) -> tuple[str, Scene, str]:
    return f"cyclic permutation {n} x {2 * n}", table_scene(n, f"cyclic{n}"), permutation_formula([(i + 1) % n for i in range(n)])


def random_case(n: int, seed: int = 0) -> tuple[str, Scene, str]:
    rng = random.Random(seed * 1000 + n)
    perm = list(range(n))
    while any(i == j for i, j in enumerate(perm)):  # a derangement: every object moves
        rng.shuffle(perm)
    return f"random permutation {n} x {2 * n}", table_scene(n, f"random{n}"), permutation_formula(perm)


CLEAR_LABELS = ("shelf", "bin", "box")


def clear_case(n: int) -> tuple[str, Scene, str]:
    """N objects on table spots t0..; object i to label CLEAR_LABELS[i % 3], each label with a
    location to spare."""
    per = -(-n // len(CLEAR_LABELS)) + 1
    locs = (*(Location(f"t{i}", "table") for i in range(n)),
            *(Location(f"{lab}{k}", lab) for lab in CLEAR_LABELS for k in range(per)))
    objs = tuple(ObjectSpec(f"o{i}", f"t{i}") for i in range(n))
    formula = "F(" + " & ".join(f"o{i}.{CLEAR_LABELS[i % 3]}" for i in range(n)) + ")"
    return f"clear the table {n} -> 3 labels", Scene(f"clear{n}", "", objs, locs), formula


def sorting_case(n: int) -> tuple[str, Scene, str]:
    """N/2 red objects r* in the blue bin, N/2 blue objects b* in the red bin (capacity N/2 each),
    two free spots: each to the bin of its colour."""
    h = n // 2
    locs = (Location("red_bin", "red", capacity=h), Location("blue_bin", "blue", capacity=h),
            Location("s1", "spot"), Location("s2", "spot"))
    objs = (*(ObjectSpec(f"r{i}", "blue_bin") for i in range(h)), *(ObjectSpec(f"b{i}", "red_bin") for i in range(h)))
    formula = "F(" + " & ".join([f"r{i}.red" for i in range(h)] + [f"b{i}.blue" for i in range(h)]) + ")"
    return f"sorting {n} into 2 bins of {h} (swapped)", Scene(f"sorting{n}", "", objs, locs), formula


def cases() -> list[tuple[str, Scene, str, float | None]]:
    out = [(*cyclic_case(n), None) for n in CYCLIC_N]
    out += [(*cyclic_case(n), w) for n, w in BOUNDED]
    out += [(*random_case(n), None) for n in RANDOM_N]
    out += [(*clear_case(n), None) for n in CLEAR_N]
    out += [(*sorting_case(n), None) for n in SORT_N]
    return out


def _lower_bound(scene: Scene, res) -> int | None:
    try:
        from core.planning.placement_bound import transfer_lower_bound
    except ImportError:  # the code before issue #24
        return None
    return transfer_lower_bound(scene, res.automaton)


def _plan(scene, formula, bound):
    if bound is None:
        return plan_task(scene, formula, time_budget=TIME_BUDGET)
    try:
        return plan_task(scene, formula, time_budget=TIME_BUDGET, bound=bound)
    except TypeError:  # the code before issue #24: no bounded search
        return plan_task(scene, formula, time_budget=TIME_BUDGET)


def bench_scale(runs: int = 3) -> dict:
    rows = []
    for what, scene, formula, bound in cases():
        secs, res = [], None
        for _ in range(runs):
            res = _plan(scene, formula, bound)
            secs.append(res.stats["seconds"])
            if res.status not in ("plan", "no_plan") or res.stats["seconds"] > 2.0:
                break  # a timeout or a long run is not repeated
        stats = res.stats
        rows.append({
            "case": what, "objects": len(scene.objects), "locations": len(scene.locations), "bound": bound,
            "status": res.status, "seconds": statistics.median(secs), "runs": len(secs),
            "explored": stats["explored"],
            "transfers": len(res.plan.transfers) if res.plan else None,
            "plan_edges": res.plan.edges if res.plan else None,
            "transfer_lower_bound": _lower_bound(scene, res),
            "edge_lower_bound": stats.get("lower_bound"),
            "gap": stats.get("gap"),
        })
    return {"runs": runs, "time_budget": TIME_BUDGET, "rows": rows}


def render_scale(data: dict) -> list[str]:
    lines = ["", f"planning at scale (issue #24), median of up to {data['runs']} runs, time budget {data['time_budget']:g} s;",
             "goals: cyclic 16 x 32 optimal in <= 1 s, cyclic 20 x 40 within --bound 1.5 in <= 1 s", ""]
    head = (f"{'case':38s} {'bound':>5} {'status':>7} {'time':>10} {'explored':>9} {'transfers':>9} {'>= lb':>5}"
            f" {'edges':>5} {'>= lb':>5} {'gap':>6}")
    lines += [head, "-" * len(head)]
    for r in data["rows"]:
        def num(v, w):
            return f"{'-' if v is None else v:>{w}}"
        gap = "-" if r["gap"] is None else f"{r['gap']:.3f}"
        lines.append(f"{r['case']:38s} {'-' if r['bound'] is None else r['bound']:>5} {r['status']:>7} "
                     f"{r['seconds'] * 1000:>7.0f} ms {r['explored']:>9} {num(r['transfers'], 9)} {num(r['transfer_lower_bound'], 5)}"
                     f" {num(r['plan_edges'], 5)} {num(r['edge_lower_bound'], 5)} {gap:>6}")
    lines += ["transfers >= lb: the plan's transfers and the lower bound on transfers at the start (each misplaced object one,",
              " each closed set of objects that must swap places one more); edges >= lb: plan cost in product edges and the",
              " proven lower bound on the optimum; gap: cost / lower bound (1.000: proven optimal)"]
    return lines

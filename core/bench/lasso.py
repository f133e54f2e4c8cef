"""Lasso rows of ``python -m core.bench planner``: standing orders on the thesis scene, the fast lasso
search (:func:`core.planning.planner.plan_task`: Büchi automaton + :mod:`core.planning.lasso`)
against the exhaustive lasso search (:mod:`core.planning.exhaustive_lasso`), measured in the same run."""

from __future__ import annotations

import statistics
import time

from core.planning.abstraction import Abstraction
from core.planning.exhaustive_lasso import exhaustive_lasso
from core.planning.planner import plan_task

STANDING_ORDERS = (
    "G F book.pers",
    "G !(meat.pers & salad.pers)",
    "F G meat.heat",
    "G F meat.heat & G F meat.pers",
    "F salad.pers & G F meat.heat & G F meat.cool",
    "G F meat.heat & G F salad.heat",
    "G F(meat.pers & salad.pers & book.book) & G F(meat.heat & salad.cool)",
)
"""The benchmark's standing orders: the issue's three, a persistence, mixtures with a co-safe part,
and two alternations that need objects to make way for each other."""


def bench_lasso(scene, runs: int) -> list[dict]:
    rows = []
    for formula in STANDING_ORDERS:
        secs = []
        for _ in range(runs):
            res = plan_task(scene, formula, time_budget=60.0)
            secs.append(res.stats["seconds"])
        A = Abstraction(scene)
        t = time.perf_counter()
        cost, _ = exhaustive_lasso(A, res.automaton.spot, A.initial_node())
        ref_seconds = time.perf_counter() - t
        lasso = res.lasso
        rows.append({
            "formula": formula,
            "states": res.automaton.num_states,
            "deterministic": res.automaton.deterministic,
            "explored": res.stats["explored"],
            "prefix_edges": lasso.prefix_edges,
            "cycle_edges": lasso.cycle_edges,
            "cost": lasso.edges,
            "seconds": statistics.median(secs),
            "reference": {"cost": cost, "seconds": ref_seconds},
        })
    return rows


def render_lasso(rows: list[dict], runs: int) -> list[str]:
    lines = ["", f"standing orders planned as lassos (median of {runs} runs; exhaustive lasso search: 1 run, same machine, same run):", ""]
    head = (f"{'formula':<70}  {'states':>6}  {'explored':>8}  {'prefix+cycle':>12}  {'time':>9}"
            f"   | exhaustive: {'cost':>4}  {'time':>8}  {'speed-up':>8}")
    lines += [head, "-" * len(head)]
    for r in rows:
        ref = r["reference"]
        cycle = "rest" if r["cycle_edges"] == 0 else str(r["cycle_edges"])
        lines.append(
            f"{r['formula']:<70}  {r['states']:>5}{'' if r['deterministic'] else 'n'}  {r['explored']:>8}  "
            f"{r['prefix_edges']:>5}+{cycle:<6}  {r['seconds'] * 1000:>6.1f} ms   |             {ref['cost']:>4}  "
            f"{ref['seconds']:>6.2f} s  {ref['seconds'] / max(r['seconds'], 1e-9):>7.0f}x"
        )
    lines += ["(states: Büchi automaton states, n = nondeterministic; cost = prefix edges + cycle edges, a cycle where "
              "nothing moves (rest) costs 0; explored = product nodes expanded, cycle searches included)"]
    return lines

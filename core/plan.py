"""Command line: ``python -m core.plan --scene assistive [--json] [--prune] [--bound W] FORMULA``.

Exit status: 0 with a plan (also one found as the time budget ran low, with its proven gap), 1 when
no plan exists, 2 on invalid input (message on stderr, no traceback), 3 when the time budget ran
out before any plan.
"""

from __future__ import annotations

import argparse
import json
import sys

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
from core.planning import load_scene
from core.planning.ltl import TaskError
from core.planning.planner import optimality_text, plan_task
from core.scene import SceneError

EXIT_PLAN, EXIT_NO_PLAN = EXIT_OK, EXIT_FAILED


def build_parser() -> argparse.ArgumentParser:
    p = Parser(
        prog="python -m core.plan",
        description="Plan a pick-and-place task given as an LTL formula over object.label propositions: a co-safe one "
        "to a finite plan, any other (a standing order such as 'G F book.pers') to a lasso, a prefix then a cycle repeated forever.",
        epilog="example: python -m core.plan --scene assistive 'F(meat.heat & salad.pers & X F meat.pers)'",
    )
    p.add_argument("formula", metavar="FORMULA", help="LTL in Spot's syntax, e.g. 'F(meat.heat & X F meat.pers)' or 'G F book.pers'")
    p.add_argument("--scene", default="assistive", help="a scene name in scenes/ or a path to a scene .toml (default: assistive)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a readable summary")
    p.add_argument("--prune", action="store_true", help="drop automaton edges that need one object in two labels at once (§7.2)")
    p.add_argument("--time-budget", type=float, default=10.0, metavar="SECONDS", help="search time budget (default: 10)")
    p.add_argument("--bound", type=float, default=1.0, metavar="W",
                   help="weighted A*: a plan that costs at most W x the optimum, its proven gap reported (default: 1, optimal)")
    add_robot_argument(p)
    p.add_argument("--verbose", "-v", action="store_true", help="also list the automaton and the product path")
    return p


def _readable(result, verbose: bool) -> str:
    aut = result.automaton
    size = f"{aut.num_states} states, {aut.num_edges} edges"
    if aut.pruned:
        size += f" (pruned from {aut.full_states} states, {aut.full_edges} edges)"
    lines = [f"formula:   {result.formula}", f"automaton: {size}"]
    if verbose:
        lines += ["  " + line for line in aut.describe().splitlines()[1:]]
    stats = f"{result.stats['explored']} nodes explored in {result.stats['seconds'] * 1000:.1f} ms"
    if result.plan is None:
        lines.append(f"no plan: {result.reason} ({stats})")
        return "\n".join(lines)
    if result.lasso is not None:
        lasso = result.lasso
        cycle = "rest (0: nothing moves)" if lasso.rest else f"{lasso.cycle_edges}"
        lines.append(f"lasso:     {lasso.edges} product edges: prefix {lasso.prefix_edges}, cycle {cycle} ({stats})")
        lines += ["  " + line for line in lasso.summary().splitlines()]
        if verbose:
            for name, nodes in (("prefix", lasso.prefix), ("cycle", lasso.cycle)):
                lines.append(f"{name}:")
                lines += [_node_line(n) for n in nodes]
        return "\n".join(lines)
    plan = result.plan
    lines.append(f"plan:      {len(plan.transfers)} transfers, {plan.edges} product edges, {len(plan.actions)} actions ({stats})")
    lines.append(f"optimal:   {optimality_text(result.stats)}")
    for i, line in enumerate(plan.summary().splitlines(), 1):
        lines.append(f"  {i}. {line}")
    if verbose:
        lines.append("product path:")
        lines += [_node_line(n) for n in plan.nodes]
        lines.append("actions:")
        lines += [f"  {a}" for a in plan.actions]
    return "\n".join(lines)


def _node_line(n) -> str:
    held = n.held or "-"
    where = ", ".join(f"{o}@{loc}" for o, loc in n.placement.items())
    return f"  {n.action.value:5s} ee={n.ee_location:6s} held={held:6s} [{where}] z={n.dfa_state}"


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if not args.bound >= 1:
        print(f"error: --bound must be a number >= 1 (the plan costs at most W x the optimum), not {args.bound:g}", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        scene = with_robot(load_scene(args.scene), args.robot)
        result = plan_task(scene, args.formula, prune=args.prune, time_budget=args.time_budget, bound=args.bound)
    except TaskError as e:
        return report_task_error(e, args.formula)
    except SceneError as e:
        print(f"error: invalid scene: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except RobotChoiceError as e:
        print(f"error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.json:
        print(json.dumps(result.to_json(), indent=2))
        if result.plan is None:
            print(f"no plan: {result.reason}", file=sys.stderr)
    else:
        print(_readable(result, args.verbose))
    if result.status == "plan":
        return EXIT_PLAN
    if result.status == "no_plan":
        return EXIT_NO_PLAN
    return EXIT_TIMEOUT


if __name__ == "__main__":
    sys.exit(main())

"""Dispatch ``python -m core.bench NAME [options]`` to ``core.bench.NAME.main``."""

from __future__ import annotations

import importlib
import sys

from core.control.solver_output import without_solver_chatter

BENCHES = {
    "planner": "automaton sizes, explored product nodes and planning time for thesis tasks 1-4",
    "constraints": "point-cone vs four-plane constraint cost and one full relaxed-hold control step",
    "execution": "thesis task 2 in MuJoCo: simulated vs wall-clock seconds",
    "replan": "the task loop's replanning step: observed state -> new plan (disturbances, random states)",
    "shared_execution": "the tidy scene's shared-region presets in MuJoCo: gaps, tilt, pushes, worst constraint",
    "campaign": "campaign throughput with 1 and 2 local workers (runs per minute, speed-up)",
}


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] not in BENCHES:
        print("usage: python -m core.bench {%s} [--json]" % ",".join(BENCHES), file=sys.stderr)
        for name, what in BENCHES.items():
            print(f"  {name:12s} {what}", file=sys.stderr)
        return 2
    module = importlib.import_module(f"core.bench.{argv[0]}")
    with without_solver_chatter():  # OSQP's "Polishing not needed" lines (core.control.solver_output)
        return int(module.main(argv[1:]) or 0)


if __name__ == "__main__":
    sys.exit(main())

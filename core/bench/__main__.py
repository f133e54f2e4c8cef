"""Dispatch ``python -m core.bench NAME [options]`` to ``core.bench.NAME.main``."""

from __future__ import annotations

import importlib
import sys

from core.control.solver_output import without_solver_chatter

BENCHES = {
    "planner": "automaton sizes, explored product nodes and planning time for thesis tasks 1-4",
    "constraints": "point-cone vs four-plane constraint cost and one full relaxed-hold control step",
    "execution": "thesis tasks 1-4 in MuJoCo per relax level: simulated vs wall-clock seconds",
    "replan": "the task loop's replanning step: observed state -> new plan (disturbances, random states)",
    "shared_execution": "the tidy scene's shared-region presets in MuJoCo: gaps, tilt, pushes, worst constraint",
    "campaign": "campaign throughput with 1 and 2 local workers (runs per minute, speed-up)",
}


def usage(stream) -> None:
    print("usage: python -m core.bench {%s} [--json] [options]" % ",".join(BENCHES), file=stream)
    print("\nbenchmarks (medians of several runs; `python -m core.bench NAME --help` for a bench's options):", file=stream)
    for name, what in BENCHES.items():
        print(f"  {name:17s} {what}", file=stream)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in ("-h", "--help"):
        usage(sys.stdout)
        return 0
    if not argv or argv[0] not in BENCHES:
        if argv:
            print(f"python -m core.bench: unknown benchmark {argv[0]!r}", file=sys.stderr)
        usage(sys.stderr)
        return 2
    module = importlib.import_module(f"core.bench.{argv[0]}")
    with without_solver_chatter():  # OSQP's "Polishing not needed" lines (core.control.solver_output)
        return int(module.main(argv[1:]) or 0)


if __name__ == "__main__":
    sys.exit(main())

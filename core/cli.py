"""What the command lines (``core.plan``, ``core.run``, ``core.report``) share: exit codes, an
argument parser that exits 2 on bad arguments, and one way to report bad input on stderr."""

from __future__ import annotations

import argparse
import sys

from core.planning.ltl import TaskError

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_TIMEOUT = 0, 1, 2, 3
"""0 success; 1 no plan / execution failed; 2 invalid input (message on stderr); 3 planning timeout."""


class Parser(argparse.ArgumentParser):
    """``argparse`` whose own errors print the usage on stderr and exit with :data:`EXIT_BAD_INPUT`."""

    def error(self, message: str):
        self.print_usage(sys.stderr)
        print(f"error: {message}", file=sys.stderr)
        raise SystemExit(EXIT_BAD_INPUT)


def report_task_error(e: TaskError, formula: str) -> int:
    """Print an invalid formula's message, a caret under its position and the hint; return exit 2."""
    print(f"error: invalid formula: {e.message}", file=sys.stderr)
    pointer = e.pointer(formula)
    if pointer:
        print(pointer, file=sys.stderr)
    if e.hint:
        print(f"hint: {e.hint}", file=sys.stderr)
    return EXIT_BAD_INPUT

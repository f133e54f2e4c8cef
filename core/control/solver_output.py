"""Keep the QP solver's console chatter out of what the CLIs and the studio print.

OSQP 1.x writes "Polishing not needed - no active set detected at optimal point" to Python's
``sys.stdout`` whenever a polished solve finds no active constraint, whatever ``verbose`` says
(osqp/osqp#785). :class:`core.control.qp.ControlQP` polishes only after a solve with an active set, which
avoids most of these lines but not all (OSQP guesses the active set on its own scaled data).
:func:`without_solver_chatter` puts a :class:`ChatterFilter` in front of ``sys.stdout`` that passes
every line on except the solver's chatter.
"""

from __future__ import annotations

import contextlib
import sys
import threading
from typing import TextIO

CHATTER = ("Polishing not needed",)
"""Line prefixes dropped from the filtered output."""


class ChatterFilter:
    """A text stream that forwards whole lines to ``target`` and drops the solver's chatter lines."""

    def __init__(self, target: TextIO):
        self.target = target
        self._partial = ""
        self._lock = threading.Lock()

    def write(self, text: str) -> int:
        with self._lock:
            lines = (self._partial + text).split("\n")
            self._partial = lines.pop()
            kept = [line for line in lines if not line.startswith(CHATTER)]
            if kept:
                self.target.write("\n".join(kept) + "\n")
        return len(text)

    def flush(self) -> None:
        with self._lock:
            if self._partial and not self._partial.startswith(CHATTER):
                self.target.write(self._partial)
                self._partial = ""
        self.target.flush()

    def __getattr__(self, name):  # encoding, isatty, fileno, ... of the target
        return getattr(self.target, name)


@contextlib.contextmanager
def without_solver_chatter(target: TextIO | None = None):
    """Within the block, ``sys.stdout`` is ``target`` (default: the current ``sys.stdout``) less the
    solver's chatter lines."""
    stream = ChatterFilter(sys.stdout if target is None else target)
    try:
        with contextlib.redirect_stdout(stream):
            yield stream
    finally:
        stream.flush()

"""What every product search shares: its result, a time budget, cancellation and progress."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

from core.planning.abstraction import Node

ProgressFn = Callable[[int], None]

CHECK_EVERY = 512
"""Explored nodes between two checks of the time budget, the cancel event and progress."""


@dataclass
class SearchResult:
    """What a search returns: ``status`` is "plan", "no_plan", "cancelled" or "timeout"."""

    status: str
    path: list[tuple[Node, int]] | None = None
    """The product path (abstraction node, automaton state) from the initial node."""
    explored: int = 0
    """Search nodes expanded (decision points for :func:`search`, product nodes for the reference)."""
    reason: str | None = None
    extra: dict = field(default_factory=dict)

    @property
    def edges(self) -> int | None:
        return None if self.path is None else len(self.path) - 1


class Stop(Exception):
    def __init__(self, status: str):
        self.status = status


class Watch:
    """Time budget, cancellation and progress reporting, checked every CHECK_EVERY nodes."""

    def __init__(self, time_budget: float | None, cancel, progress: ProgressFn | None):
        self.deadline = None if time_budget is None else time.perf_counter() + time_budget
        self.cancel = cancel
        self.progress = progress

    def check(self, explored: int) -> None:
        if self.cancel is not None and self.cancel.is_set():
            raise Stop("cancelled")
        if self.deadline is not None and time.perf_counter() > self.deadline:
            raise Stop("timeout")
        if self.progress is not None:
            self.progress(explored)

    def done(self, explored: int) -> None:
        if self.progress is not None:
            self.progress(explored)

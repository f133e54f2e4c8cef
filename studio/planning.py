"""Planning off the GUI thread: one background search at a time, with progress and Cancel.

:class:`PlanningJob` calls ``core.planning.planner.plan_task(scene, formula, prune=..., cancel=Event,
progress=callback, placement=...)`` (thesis §3.3-3.5) in a daemon thread and hands the outcome to
``on_done``: a ``PlanResult`` or a ``core.planning.ltl.TaskError`` (bad input, with its position), or any
other exception (reported, never raised into the GUI).
"""

from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass
from typing import Any, Callable

from core.planning.ltl import TaskError
from core.planning.planner import plan_task
from core.scene import Scene

log = logging.getLogger("studio.planning")

TIME_BUDGET = 20.0
"""Seconds before a search gives up with status "timeout" (the thesis's task 4 took 32 s in C++)."""


@dataclass
class PlanningOutcome:
    """What one planning attempt gave: a result, a bad-input error, or an unexpected failure."""

    formula: str
    result: Any = None
    """``core.planning.planner.PlanResult`` (status plan/no_plan/cancelled/timeout)."""
    task_error: TaskError | None = None
    failure: str | None = None
    seconds: float = 0.0
    """Wall time from start to end of the attempt, as the studio saw it."""
    placement: dict | None = None


class PlanningJob:
    """At most one search in flight; ``start`` refuses a second one."""

    def __init__(self, on_done: Callable[[PlanningOutcome], None], on_progress: Callable[[int], None] | None = None):
        self.on_done = on_done
        self.on_progress = on_progress
        self._cancel = threading.Event()
        self._thread: threading.Thread | None = None
        self._lock = threading.Lock()
        self.explored = 0

    @property
    def busy(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def start(self, scene: Scene, formula: str, prune: bool = False, placement: dict | None = None,
              time_budget: float = TIME_BUDGET, bound: float = 1.0) -> bool:
        """Start a search; False when one is already running."""
        with self._lock:
            if self.busy:
                return False
            self._cancel = threading.Event()
            self.explored = 0
            self._thread = threading.Thread(
                target=self._work, args=(scene, formula, prune, placement, time_budget, self._cancel, bound),
                name="studio-planner", daemon=True,
            )
            self._thread.start()
            return True

    def cancel(self) -> None:
        self._cancel.set()

    def wait(self, timeout: float | None = None) -> None:
        t = self._thread
        if t is not None:
            t.join(timeout)

    def _progress(self, explored: int) -> None:
        self.explored = int(explored)
        if self.on_progress is not None:
            try:
                self.on_progress(self.explored)
            except Exception:  # a GUI hiccup must not kill the search
                log.exception("progress callback failed")

    def _work(self, scene, formula, prune, placement, time_budget, cancel, bound=1.0) -> None:
        out = PlanningOutcome(formula, placement=placement)
        t0 = time.perf_counter()
        try:
            out.result = plan_task(scene, formula, prune=prune, time_budget=time_budget, cancel=cancel,
                                   progress=self._progress, placement=placement, bound=bound)
        except TaskError as e:
            out.task_error = e
        except Exception as e:  # reported in the page, logged with the traceback
            log.exception("planning %r failed", formula)
            out.failure = f"{type(e).__name__}: {e}"
        out.seconds = time.perf_counter() - t0
        try:
            self.on_done(out)
        except Exception:
            log.exception("planning result handler failed")

"""Executing a plan live: MuJoCo steps in a background thread, paced to a speed factor.

:class:`LiveRun` owns one thread and a *runner* (see :class:`Runner`): an object that advances the
closed loop (read MuJoCo state, one controller step, feed the servos, step MuJoCo) by one control
period (5 ms, Table 6.3) and reports what happened. The thread keeps simulated time at ``speed``
times wall time (0.25x-8x), pauses, runs one action (Step) or to the end; the stream loop reads the
latest :class:`Snapshot` without blocking the simulation.
"""

from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass, field
from typing import Callable, Protocol

import numpy as np

log = logging.getLogger("studio.execution")

MAX_CATCH_UP = 0.05
"""Wall seconds of simulation debt forgiven at once: a slow machine runs slower, never spirals."""


@dataclass
class Snapshot:
    """What the viewer shows of the world at one instant."""

    time: float
    q: np.ndarray
    objects: dict[str, tuple[np.ndarray, np.ndarray]]
    """name -> (position, wxyz)."""
    ee: np.ndarray
    action_index: int | None = None
    dfa_state: int | None = None
    region_of_interest: object | None = None
    """``core.control.geometry.PyramidTrunk | ConeTrunk`` of the current relaxed hold (has ``.mesh()``)."""
    roi_key: object = None
    """Changes whenever ``region_of_interest`` does (the viewer re-sends the mesh then)."""
    constraints: tuple = ()
    """Active constraint objects of the current action (``core.control.constraints``)."""
    distances: dict[str, float] = field(default_factory=dict)
    """Signed distance of every active constraint, by name."""
    line_cone_angle: float | None = None
    line_cone_limit: float | None = None
    task_error: float | None = None
    links: dict[str, tuple[np.ndarray, np.ndarray]] | None = None
    """Simulated robot bodies, name -> (position, wxyz): fingers included (None: use ``q``)."""


@dataclass
class StepReport:
    """Outcome of one control period: ``status`` is running | action_done | done | failed."""

    status: str
    message: str = ""
    action_index: int | None = None


class Runner(Protocol):
    dt: float

    def advance(self) -> StepReport: ...

    def snapshot(self) -> Snapshot: ...

    def move_object(self, name: str, position: np.ndarray) -> None: ...

    def move_region(self, name: str, center: np.ndarray) -> None: ...


class LiveRun:
    """The background simulation thread around one runner.

    ``on_report(live_run, report)`` receives every non-``running`` :class:`StepReport` (action
    finished, run done, failure) from the simulation thread; it must not block.
    """

    def __init__(self, runner: Runner, on_report: Callable[["LiveRun", StepReport], None], speed: float = 1.0):
        self.runner = runner
        self.on_report = on_report
        self.speed = float(speed)
        self._lock = threading.Lock()
        self._go = threading.Event()
        self._stop = threading.Event()
        self._one_action = False
        self._snapshot = runner.snapshot()
        self.finished = False
        self.sim_time = 0.0
        self.steps = 0
        self._thread = threading.Thread(target=self._loop, name="studio-sim", daemon=True)
        self._thread.start()

    # ---- commands (from GUI callbacks) ----------------------------------------------------------
    def run(self) -> None:
        self._one_action = False
        self._go.set()

    def step_action(self) -> None:
        self._one_action = True
        self._go.set()

    def pause(self) -> None:
        self._go.clear()

    def set_speed(self, speed: float) -> None:
        self.speed = float(speed)

    def close(self) -> None:
        self._stop.set()
        self._go.set()
        self._thread.join(timeout=5.0)

    @property
    def moving(self) -> bool:
        return self._go.is_set() and not self.finished

    def move_object(self, name: str, position: np.ndarray) -> None:
        with self._lock:
            self.runner.move_object(name, position)

    def move_region(self, name: str, center: np.ndarray) -> None:
        with self._lock:
            self.runner.move_region(name, center)

    def with_runner(self, fn: Callable):
        """``fn(runner)`` between two control periods (e.g. to copy the trace while it grows)."""
        with self._lock:
            return fn(self.runner)

    def snapshot(self) -> Snapshot:
        """The world now (taken between two control periods)."""
        with self._lock:
            self._snapshot = self.runner.snapshot()
            return self._snapshot

    # ---- the thread -----------------------------------------------------------------------------
    def _loop(self) -> None:
        while not self._stop.is_set():
            if not self._go.wait(timeout=0.1):
                continue
            if self._stop.is_set() or self.finished:
                self._go.clear()
                continue
            wall0, sim0 = time.perf_counter(), self.sim_time
            while self._go.is_set() and not self._stop.is_set():
                target = sim0 + (time.perf_counter() - wall0) * self.speed
                if self.sim_time >= target:
                    time.sleep(min(0.004, (self.sim_time - target) / max(self.speed, 1e-3)))
                    continue
                if target - self.sim_time > MAX_CATCH_UP * self.speed:  # cannot keep up: drop the debt
                    wall0, sim0 = time.perf_counter(), self.sim_time
                report = self._advance()
                if report is None:
                    break
                if report.status != "running":
                    if report.status in ("done", "failed"):
                        self.finished = True
                        self._go.clear()
                    elif report.status == "action_done" and self._one_action:
                        self._go.clear()
                    self._notify(report)
                    if self.finished:
                        break
                # the speed may have changed: re-anchor the pacing every action
                if report.status == "action_done":
                    wall0, sim0 = time.perf_counter(), self.sim_time

    def _advance(self) -> StepReport | None:
        with self._lock:
            try:
                report = self.runner.advance()
            except Exception as e:  # the page must hear of it; the server keeps running
                log.exception("simulation step failed")
                report = StepReport("failed", f"the simulation raised {type(e).__name__}: {e}")
            self.sim_time += self.runner.dt
            self.steps += 1
        return report

    def _notify(self, report: StepReport) -> None:
        try:
            self.on_report(self, report)
        except Exception:
            log.exception("run report handler failed")

"""The studio's run state machine: what the page may do next, as one transition table.

::

    idle --plan--> planning --planned--> ready --run--> running --pause--> paused
                            --no_plan--> idle          --step--> stepping  --done--> succeeded
                            --cancel---> idle                             --fail--> failed

Every Run/Pause/Step/Reset/Plan press goes through :meth:`RunStateMachine.fire`, which refuses an
event the current phase does not allow with a message for the page instead of an exception.
"""

from __future__ import annotations

import threading
from enum import Enum


class Phase(str, Enum):
    IDLE = "idle"
    """No plan yet (or the last planning attempt gave none)."""
    PLANNING = "planning"
    READY = "ready"
    """A plan and a world at its initial state; Run or Step may start."""
    RUNNING = "running"
    PAUSED = "paused"
    STEPPING = "stepping"
    """Executing one action, then pausing."""
    SUCCEEDED = "succeeded"
    FAILED = "failed"


class Event(str, Enum):
    PLAN = "plan"
    PLANNED = "planned"
    NO_PLAN = "no_plan"
    CANCEL = "cancel"
    RUN = "run"
    PAUSE = "pause"
    STEP = "step"
    ACTION_DONE = "action_done"
    DONE = "done"
    FAIL = "fail"
    RESET = "reset"
    SCENE = "scene"
    """The scene changed (opened, edited, blank): the plan and the run are gone."""


P, E = Phase, Event
TRANSITIONS: dict[tuple[Phase, Event], Phase] = {
    (P.IDLE, E.PLAN): P.PLANNING,
    (P.READY, E.PLAN): P.PLANNING,
    (P.PAUSED, E.PLAN): P.PLANNING,
    (P.RUNNING, E.PLAN): P.PLANNING,
    (P.STEPPING, E.PLAN): P.PLANNING,
    (P.SUCCEEDED, E.PLAN): P.PLANNING,
    (P.FAILED, E.PLAN): P.PLANNING,
    (P.PLANNING, E.PLANNED): P.READY,
    (P.PLANNING, E.NO_PLAN): P.IDLE,
    (P.PLANNING, E.CANCEL): P.IDLE,
    (P.READY, E.RUN): P.RUNNING,
    (P.PAUSED, E.RUN): P.RUNNING,
    (P.STEPPING, E.RUN): P.RUNNING,
    (P.READY, E.STEP): P.STEPPING,
    (P.PAUSED, E.STEP): P.STEPPING,
    (P.RUNNING, E.PAUSE): P.PAUSED,
    (P.STEPPING, E.PAUSE): P.PAUSED,
    (P.STEPPING, E.ACTION_DONE): P.PAUSED,
    (P.RUNNING, E.ACTION_DONE): P.RUNNING,
    (P.RUNNING, E.DONE): P.SUCCEEDED,
    (P.STEPPING, E.DONE): P.SUCCEEDED,
    (P.RUNNING, E.FAIL): P.FAILED,
    (P.STEPPING, E.FAIL): P.FAILED,
    (P.PAUSED, E.ACTION_DONE): P.PAUSED,
    (P.PAUSED, E.DONE): P.SUCCEEDED,
    (P.PAUSED, E.FAIL): P.FAILED,
    (P.READY, E.RESET): P.READY,
    (P.RUNNING, E.RESET): P.READY,
    (P.PAUSED, E.RESET): P.READY,
    (P.STEPPING, E.RESET): P.READY,
    (P.SUCCEEDED, E.RESET): P.READY,
    (P.FAILED, E.RESET): P.READY,
    (P.IDLE, E.RESET): P.IDLE,
    **{(p, E.SCENE): P.IDLE for p in Phase if p is not P.PLANNING},
}

WHY_NOT: dict[Event, str] = {
    E.PLAN: "planning is already running; press Cancel first",
    E.RUN: "there is no plan to run: choose a task and press Plan",
    E.STEP: "there is no plan to step through: choose a task and press Plan",
    E.PAUSE: "nothing is running",
    E.CANCEL: "no planning is running",
    E.RESET: "planning is running; press Cancel first",
    E.SCENE: "planning is running: wait for it or press Cancel before changing the scene",
}

MOVING = frozenset({P.RUNNING, P.STEPPING})
"""Phases in which the simulation advances."""


class Refused(Exception):
    """An event the current phase does not allow; ``str()`` is the message for the page."""


class RunStateMachine:
    """Thread-safe current :class:`Phase`; :meth:`fire` applies :data:`TRANSITIONS`."""

    def __init__(self) -> None:
        self._phase = Phase.IDLE
        self._lock = threading.Lock()

    @property
    def phase(self) -> Phase:
        return self._phase

    def allows(self, event: Event) -> bool:
        return (self._phase, event) in TRANSITIONS

    def fire(self, event: Event) -> Phase:
        """Apply ``event``; raise :class:`Refused` (with the reason) when not allowed now."""
        with self._lock:
            nxt = TRANSITIONS.get((self._phase, event))
            if nxt is None:
                if event in (E.RUN, E.STEP) and self._phase is P.SUCCEEDED:
                    raise Refused("the run has finished: press Reset to run it again")
                if event in (E.RUN, E.STEP) and self._phase is P.FAILED:
                    raise Refused("the run failed: press Reset, or Plan again from the current state")
                if event is E.RUN and self._phase is P.RUNNING:
                    raise Refused("already running")
                if event in (E.RUN, E.STEP) and self._phase is P.PLANNING:
                    raise Refused("planning is still running")
                raise Refused(WHY_NOT.get(event, f"cannot {event.value} while {self._phase.value}"))
            self._phase = nxt
            return nxt

    def allowed_events(self) -> frozenset[Event]:
        return frozenset(e for (p, e) in TRANSITIONS if p is self._phase)

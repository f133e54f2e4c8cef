"""The task loop of a standing order: a lasso executed until stopped (SPEC.md "Task language").

A standing order (``G F book.pers``, ``G F meat.heat & G F meat.pers``, ``G !(meat.pers &
salad.pers)``) is planned as a lasso ``u · v^ω`` (:class:`core.planning.standing.LassoPlan`).
:class:`StandingLoop` is the :class:`~core.execution.taskloop.TaskLoop` that executes it: the lasso's
``lead`` (the prefix, up to the first time the hand lets go in the cycle), then its ``turn`` (once
around the cycle, back to where it began) again and again. It stops after :attr:`StandingLoop.cycles`
turns (None: never, until :meth:`StandingLoop.stop`). A cycle that moves nothing (the arm rests
while the order holds) turns once every :attr:`~core.execution.taskloop.LoopConfig.rest_seconds`.

The automaton is Spot's Büchi automaton (:class:`~core.planning.omega.BuchiAutomaton`), possibly
nondeterministic, so the loop tracks the *set* of states the word read so far reaches
(:attr:`StandingLoop.states`): each letter of the plan's word as its actions are done, and the letter
of each observed change. When a person changes which region holds what, the automaton reads the
observed letter; if no state of the set can still reach an accepting cycle, the run stops with
``violated`` naming what the order required, otherwise it replans a lasso from the observed
placement and the state set (:func:`core.planning.planner.plan_task` with ``automaton_state`` the
set) and goes on; no lasso from there also stops it with ``violated``. At most
:attr:`~core.execution.taskloop.LoopConfig.replan_limit` replans may happen within one turn.

The word read (:attr:`TaskLoop.word`) and the turns done (:attr:`StandingLoop.turns`: ``(start,
end)`` indices into the word, the turn's letters being ``word[start + 1 : end + 1]``) give the
observed lasso: ``word[:start + 1] · word[start + 1 : end + 1]^ω`` for the last turn, the word the
robot would go on making; Spot's verdict on it checks a run (tests, campaigns).
"""

from __future__ import annotations

from typing import Sequence

from core.execution.executor import ExecutionConfig, ExecutionResult, StepReport
from core.execution.taskloop import Disturbance, LoopConfig, TaskLoop
from core.planning.omega import orders_naming
from core.planning.planner import PlanResult


class StandingLoop(TaskLoop):
    """A task loop that runs a standing order's lasso until stopped (see the module doc)."""

    def __init__(
        self,
        scene,
        planning: PlanResult,
        disturbances: Sequence[Disturbance] = (),
        cycles: int | None = 1,
        loop: LoopConfig = LoopConfig(),
        config: ExecutionConfig = ExecutionConfig(),
        prune: bool = False,
        **kw,
    ):
        if planning.plan is not None and planning.lasso is None:
            raise ValueError(f"{planning.formula!r} is co-safe, not a standing order: run it with TaskLoop")
        if cycles is not None and cycles < 1:
            raise ValueError(f"cycles must be at least 1 (None: until stopped), not {cycles}")
        super().__init__(scene, planning, disturbances, loop=loop, config=config, prune=prune, **kw)
        self.lasso = planning.lasso
        self.cycles = cycles
        self.cycles_done = 0
        self.phase = "prefix"
        """``prefix``: executing the lasso's lead; ``cycle``: a turn of its cycle."""
        self.states = self.automaton.start_states(self.automaton.letter(self.word[0]))
        self.turns: list[tuple[int, int]] = []
        self.lassos: list[dict] = [self._lasso_json(0.0)]
        self._turn_start: int | None = None
        self._rest_since: float | None = None
        self._replans_at_turn = 0
        self._follow_plan()  # a lead without actions (nothing to move first) is read at once

    # ---- state -----------------------------------------------------------------------------------
    @property
    def states(self) -> frozenset[int]:
        """The set of automaton states the word read so far reaches (empty: violated)."""
        return self._states

    @states.setter
    def states(self, states: frozenset[int]) -> None:
        states = frozenset(states)
        if self.trace is not None and states != getattr(self, "_states", None):  # the replay reads it back
            self.trace.events.append({"time": float(self.world.time), "kind": "automaton", "state": min(states, default=None),
                                      "states": sorted(states), "action_index": int(self.index)})
        self._states = states

    @property
    def z(self) -> int | None:
        """One state of :attr:`states` (the least), for views that show one; None when violated."""
        return min(getattr(self, "_states", ()), default=None)

    @z.setter
    def z(self, state: int | None) -> None:
        """A co-safe loop's single state; a standing order follows :attr:`states` instead."""

    @property
    def state(self) -> str:
        if self.failure is None and self.outcome == "stopped":
            return "done"
        return super().state

    def stop(self, why: str = "stopped") -> None:
        """End the run now (the studio's Stop): the arm stays where it is."""
        if self.failure is None and self.outcome is None:
            self.outcome = "stopped"
            self.messages.append(f"{why} after {self.cycles_done} turn{'s' if self.cycles_done != 1 else ''} of the cycle")
            self.world.sync_reference()

    def automaton_done(self) -> bool:
        """A standing order is never done by its word: it runs until its turns are done or it is stopped."""
        return False

    def step(self) -> StepReport:
        if self.failure is None and self.outcome == "stopped":
            return StepReport("done", self.messages[-1], None)
        if self.failure is None and self.outcome == "done":
            return StepReport("done", f"{self.cycles_done} turns of the cycle done", None)
        return super().step()

    def result(self) -> ExecutionResult:
        res = super().result()
        res.executed = self.failure is None and self.outcome in ("done", "stopped")
        res.standing = self.summary()
        return res

    def summary(self) -> dict:
        """The run's standing-order part of ``core.run --json``: the lasso followed, turns, word."""
        lasso = self.lasso.to_json()
        return {
            "prefix": lasso["prefix"],
            "cycle": lasso["cycle"],
            "rest": lasso["rest"],
            "prefix_transfers": [t.to_json() for t in self.lasso.lead.transfers],
            "cycle_transfers": [t.to_json() for t in self.lasso.turn.transfers],
            "cycles": self.cycles,
            "cycles_done": self.cycles_done,
            "phase": self.phase,
            "stopped": self.outcome == "stopped",
            "word": [sorted(x) for x in self.word],
            "turns": [list(t) for t in self.turns],
            "automaton_states": sorted(self.states),
            "lassos": list(self.lassos),
        }

    def _lasso_json(self, seconds: float) -> dict:
        return {
            "time": self.world.time,
            "prefix_transfers": [t.to_json() for t in self.lasso.lead.transfers],
            "cycle_transfers": [t.to_json() for t in self.lasso.turn.transfers],
            "rest": self.lasso.rest,
            "edges": self.lasso.edges,
            "seconds": seconds,
        }

    # ---- following the lasso ---------------------------------------------------------------------
    def _follow_plan(self) -> None:
        """The automaton's state set reads the plan's letters up to the node the actions reached."""
        target = self._plan_target()
        if target is None:
            return
        if self.phase == "cycle" and not self.plan.actions and self._rest_since is not None:
            return  # a resting turn reads its letters when it ends (:meth:`_verify`)
        for node in range(self._node + 1, target + 1):
            letter = self._plan_letter(node)
            self.word.append(letter)
            self.states = self.automaton.step_set(self.states, letter)
        self._node = max(self._node, target)

    def _verify(self) -> StepReport:
        """The lead or a turn has no actions left: once the objects rest where planned, the next turn
        begins (a resting turn first waits ``rest_seconds``); otherwise the observation decides."""
        if self._verify_since is None:
            self._verify_since = self.world.time
        self._hold_still()
        as_planned = self.observer.settled and self.observer.stable == self._expected()
        if not as_planned:
            if self.world.time - self._verify_since > self.loop.verify_seconds:
                return self._deviation(force=True) or StepReport("running", "", None)
            return StepReport("running", "", None)
        if self.phase == "prefix":
            return self._begin_turn()
        if not self.plan.actions:  # resting: one turn per rest_seconds
            if self._rest_since is None:
                self._rest_since = self.world.time
            if self.world.time - self._rest_since < self.loop.rest_seconds:
                return StepReport("running", "", None)
            self._rest_since = None
            self._follow_plan()
        return self._end_turn()

    def _begin_turn(self) -> StepReport:
        self.phase = "cycle"
        self.plan = self.lasso.turn
        self._offset = self.index
        self._node = 0
        self._turn_start = len(self.word) - 1  # the turn's first node is the letter just read
        self._verify_since = None
        self._rest_since = self.world.time if not self.plan.actions else None
        self.splice(list(self.plan.actions))
        if self.trace is not None:
            self.trace.events.append({"time": self.world.time, "kind": "turn", "turn": self.cycles_done + 1,
                                      "action_index": self.index})
        return StepReport("action_done", f"turn {self.cycles_done + 1} of the cycle begins", None)

    def _end_turn(self) -> StepReport:
        self.cycles_done += 1
        self.turns.append((self._turn_start, len(self.word) - 1))
        self._replans_at_turn = len(self.replans)
        if self.trace is not None:
            self.trace.events.append({"time": self.world.time, "kind": "turn_done", "turn": self.cycles_done,
                                      "action_index": self.index})
        if self.cycles is not None and self.cycles_done >= self.cycles:
            self.outcome = "done"
            msg = f"{self.cycles_done} turn{'s' if self.cycles_done != 1 else ''} of the cycle done"
            self.messages.append(msg)
            return StepReport("done", msg, None)
        return self._begin_turn()

    # ---- an observed change ----------------------------------------------------------------------
    def _read_observed(self, letter: frozenset[str], cause: str) -> StepReport | None:
        before = self.states
        self.states = self.automaton.step_set(before, letter)
        if not self.automaton.alive(self.states):
            return self._stop("violated", f"{cause}: no continuation can keep the standing order any more; {self._required_of(before)}")
        return None

    def _required_of(self, states: frozenset[int]) -> str:
        """What the automaton allowed from ``states``: the labels of edges that keep the order alive."""
        live = sorted({e.label for s in states for e in self.automaton.out_edges(s) if e.dst in self.automaton.live})
        return "the order required: " + (" or ".join(f"({x})" for x in live) if live else "nothing possible")

    def _purpose(self, result: PlanResult) -> str:
        """Which of the standing order's orders (:func:`core.planning.omega.orders_naming`) the new
        lasso's first transfers serve: ", to keep G F book.pers"."""
        lasso = result.lasso
        transfers = list(lasso.lead.transfers) or list(lasso.turn.transfers)
        labels = {loc.name: loc.label for loc in self.scene.locations}
        served = orders_naming(self.formula, [f"{t.object}.{labels.get(t.dst, t.dst)}" for t in transfers])
        return f", to keep {' and '.join(served)}" if served else ""

    def _replans_counted(self) -> int:
        return len(self.replans) - self._replans_at_turn

    def _automaton_position(self, json: bool = False):
        return sorted(self.states) if json else frozenset(self.states)

    def _adopt(self, result: PlanResult) -> None:
        self.lasso = result.lasso
        self.plan = result.lasso.lead
        self.phase = "prefix"
        self._turn_start = None
        self._rest_since = None
        seconds = self.replans[-1]["seconds"] if self.replans else 0.0
        self.lassos.append(self._lasso_json(seconds))
        if self.replans:
            self.replans[-1]["cycle_transfers"] = [t.to_json() for t in result.lasso.turn.transfers]

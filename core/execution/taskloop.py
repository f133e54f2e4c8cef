"""The task loop: observe the abstract state from physics, compare it with the plan, replan.

The thesis adapts at the motion level only (§7.2: the scene is static unless tracked). Here the
executor also closes the loop at the task level. Every control period :class:`Observer` reads, for
each object, the region whose area holds it at rest on the table, ``None`` while the gripper holds
it, or :data:`~core.planning.abstraction.LOOSE` when it rests outside every region (debounced: a value counts
once it has held for :attr:`LoopConfig.settle_seconds` with the object at rest).

:class:`TaskLoop` is an :class:`~core.execution.executor.Executor` that follows the automaton along the
plan's run (``Plan.action_nodes``) as long as the observation is what the plan expects. When it
departs — a person moved an object, a grasp was lost, a place ended outside its region, an object
was knocked out — the loop lets a gripper action (grasp, place) finish, cuts the current motion
short (a held object is never put down: the new plan starts by lifting it to ``inter``), and the
automaton reads the observed placement's letter. Then, by the state it reaches:

* a goal state: the task is done (a person may finish it);
* a state from which no goal can be reached (or the rejecting sink): the run stops with reason
  ``violated``, naming the change that made the task impossible;
* otherwise it replans from the observed state (:func:`core.planning.planner.plan_task` with ``placement``,
  ``held`` and ``automaton_state``) and goes on; more than :attr:`LoopConfig.replan_limit` replans
  stop the run with ``replan_limit``.

The word the automaton has read (``TaskLoop.word``) is the plan's word while the plan is followed,
and one letter per observed change otherwise; ``TaskLoop.observed`` lists the observed placement at
the start and at each change; ``TaskLoop.replans`` records each replan.

A :class:`Disturbance` is a scripted person: at simulated time ``time`` it puts ``object`` down
upright at a location's centre or at a point of the table, taking it out of the gripper if held.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from core.execution.executor import ExecutionConfig, ExecutionResult, Executor, Failure, StepReport
from core.execution.resting import UPRIGHT_TOLERANCE, region_of, tilt
from core.execution.setdown import full_at, standing_at
from core.planning.abstraction import LOOSE, is_loose_location
from core.planning.ltl import Automaton
from core.planning.planner import PlanResult, plan_task
from core.scene import INTER, Scene
from core.scene.room import observed_room
from core.steps import ActionKind, ExecutedAction

ON_DEVIATION: dict[ActionKind, str] = {
    ActionKind.PRE_MOVE: "abort",
    ActionKind.MOVE: "retreat",
    ActionKind.GRASP: "finish",
    ActionKind.POST_GRASP_HOLD: "abort",
    ActionKind.HOLD: "abort",
    ActionKind.RELAXED_HOLD: "abort",
    ActionKind.PLACE: "finish",
    ActionKind.POST_PLACE_MOVE: "retreat",
}
"""What the loop does with the action under way when the observation departs from the plan.
``finish``: the fingers are moving (grasp, place), let them. ``abort``: cut the motion short; a held
object is never put down on a changed scene, the new plan starts by lifting it to ``inter``.
``retreat``: the empty hand is low beside an object (approaching a grasp, leaving a place): cut the
motion short and first rise straight up, clear of that object (a post-grasp hold with the object's
cylinder left out, Table 4.1), before the new plan's first pre-move."""

UNSETTLED = "unsettled"
"""Raw observation of an object in motion (or in the air) that the gripper does not hold."""


@dataclass(frozen=True)
class LoopConfig:
    """Task-loop settings (ours)."""

    settle_seconds: float = 0.15
    """An observed placement counts once it has held this long, the object at rest."""
    rest_speed: float = 0.02
    """Linear speed (m/s) below which an object is at rest."""
    replan_limit: int = 10
    """Most replans in one run before it stops with ``replan_limit`` (a standing order: in one turn of
    its cycle)."""
    replan_budget: float = 2.0
    """Planning time budget (s) of one replan."""
    verify_seconds: float = 1.0
    """After the last action, how long to wait for the objects to settle before judging the end."""
    rest_seconds: float = 1.0
    """A standing order whose cycle moves nothing (the arm rests while the order holds): how long one
    turn of that cycle lasts."""
    recheck_seconds: float = 0.5
    """After an action failure a change not yet seen could explain (:data:`RECHECK`), how long the arm
    holds still for the observation to settle before the failure stands."""


RECHECK = ("region_full", "stalled", "time_limit", "infeasible")
"""Action failures that a change the observation has not settled on yet can cause: a person put an
object into the region a relaxed hold goes to, or in the way of a motion, or took away the object a
grasp approach follows (its centre line jumps: no joint velocity meets it), moments before. The arm
holds still until the observation settles; a change it shows is a departure from the plan
(replanned from what is seen), otherwise the failure stands (ours)."""


class DisturbanceError(ValueError):
    """A malformed disturbance (``T:OBJECT:WHERE``)."""


@dataclass(frozen=True)
class Disturbance:
    """A person moves ``object`` at simulated time ``time`` to ``where``: a location name (its
    region's centre) or an (x, y) point on the table; the object is set down upright, unless another
    object stands there (then the person does not do it: :mod:`core.execution.setdown`)."""

    time: float
    object: str
    where: str | tuple[float, float]

    def __str__(self) -> str:
        where = self.where if isinstance(self.where, str) else f"({self.where[0]:.2f}, {self.where[1]:.2f})"
        return f"t={self.time:g} s: the {self.object} to {where}"

    def point(self, scene: Scene, world) -> np.ndarray:
        if isinstance(self.where, str):
            xy = np.asarray(world.region_centers[self.where][:2], dtype=float)
        else:
            xy = np.asarray(self.where, dtype=float)
        return np.array([xy[0], xy[1], scene.table_top + scene.object(self.object).height / 2.0 + 1e-4])

    @classmethod
    def parse(cls, text: str, scene: Scene) -> "Disturbance":
        """``T:OBJECT:WHERE`` with WHERE a location name or ``X,Y`` (metres, on the table)."""
        parts = str(text).split(":")
        if len(parts) != 3:
            raise DisturbanceError(f"--disturb {text!r}: write T:OBJECT:WHERE, e.g. 4.5:salad:pers2 or 4.5:salad:0.30,0.10")
        t_text, obj, where = (p.strip() for p in parts)
        try:
            t = float(t_text)
        except ValueError:
            raise DisturbanceError(f"--disturb {text!r}: the time {t_text!r} is not a number of seconds") from None
        if not math.isfinite(t) or t < 0:
            raise DisturbanceError(f"--disturb {text!r}: the time must be a finite number of seconds >= 0")
        if obj not in scene.object_names:
            raise DisturbanceError(f"--disturb {text!r}: no object {obj!r}; valid: {', '.join(scene.object_names)}")
        if where in scene.location_names:
            return cls(t, obj, where)
        if "," in where:
            try:
                x, y = (float(v) for v in where.split(","))
            except ValueError:
                raise DisturbanceError(f"--disturb {text!r}: {where!r} is not a point X,Y") from None
            lo, hi = _table_extent(scene)
            if not (math.isfinite(x) and math.isfinite(y)) or not (lo[0] <= x <= hi[0] and lo[1] <= y <= hi[1]):
                raise DisturbanceError(
                    f"--disturb {text!r}: the point ({x:g}, {y:g}) is not on the table, whose free top is "
                    f"x {lo[0]:.2f}..{hi[0]:.2f}, y {lo[1]:.2f}..{hi[1]:.2f}"
                )
            return cls(t, obj, (x, y))
        raise DisturbanceError(
            f"--disturb {text!r}: {where!r} is neither a location ({', '.join(scene.location_names)}) nor a point X,Y"
        )


def _table_extent(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    """Where an object's centre may be set down on the table (half a side in from its edges)."""
    t = scene.table
    half = np.asarray(t.size[:2]) / 2.0 - scene.object_size / 2.0
    return np.asarray(t.center[:2]) - half, np.asarray(t.center[:2]) + half


class Observer:
    """The abstract state read from MuJoCo, debounced (see the module doc)."""

    def __init__(self, scene: Scene, world, config: LoopConfig):
        self.scene, self.world, self.config = scene, world, config
        self.stable: dict[str, str | None] = {}
        self._raw: dict[str, tuple[str | None, float]] = {}

    def raw(self, name: str, held: str | None) -> str | None:
        if name == held:
            return None
        if self.world.object_speed(name) > self.config.rest_speed:
            return UNSETTLED
        loc = region_of(self.scene, self.world, name)
        return loc if loc is not None else LOOSE  # at rest outside every region (or tipped over)

    def reset(self, held: str | None) -> dict[str, str | None]:
        t = self.world.time
        self.stable = {n: self.raw(n, held) for n in self.scene.object_names}
        for n, v in self.stable.items():
            if v == UNSETTLED:
                self.stable[n] = LOOSE
        self._raw = {n: (v, t) for n, v in self.stable.items()}
        return dict(self.stable)

    def update(self, held: str | None) -> bool:
        """Read every object now; True when the stable placement changed."""
        t, changed = self.world.time, False
        for n in self.scene.object_names:
            v = self.raw(n, held)
            last, since = self._raw.get(n, (None, t))
            if v != last:
                self._raw[n] = (v, t)
                since = t
            if v == UNSETTLED or v == self.stable.get(n):
                continue
            if v is None or t - since >= self.config.settle_seconds:  # taking hold counts at once
                self.stable[n] = v
                changed = True
        return changed

    @property
    def settled(self) -> bool:
        """Every object's reading is its stable value: nothing is moving or about to count."""
        return all(self._raw[n][0] == v for n, v in self.stable.items())


def _where(loc: str | None) -> str:
    return {None: "the gripper", LOOSE: "a spot outside every region"}.get(loc, loc)


class TaskLoop(Executor):
    """An executor that observes, compares and replans (see the module doc)."""

    def __init__(
        self,
        scene: Scene,
        planning: PlanResult,
        disturbances: Sequence[Disturbance] = (),
        loop: LoopConfig = LoopConfig(),
        config: ExecutionConfig = ExecutionConfig(),
        prune: bool = False,
        **kw,
    ):
        if planning.plan is None:
            raise ValueError(f"no plan to execute: {planning.reason}")
        meta = {"formula": planning.formula, **kw.pop("meta", {})}
        super().__init__(scene, planning.plan.actions, config=config, meta=meta, **kw)
        self.formula = planning.formula
        self.automaton: Automaton = planning.automaton
        self.loop = loop
        self.prune = prune
        self.people = sorted(disturbances, key=lambda d: d.time)
        self._applied = 0
        self.plan = planning.plan
        # the plan may start from a moved state (an object lying loose is expected loose)
        self.placement = {o: (LOOSE if is_loose_location(loc) else loc) for o, loc in self.plan.nodes[0].placement.items()}
        self._offset = 0  # index in self.actions of the current plan's first action
        self._node = 0  # plan node the automaton has followed up to
        if self.trace is not None:
            self.trace.meta["prune"] = bool(prune)
        self.z: int | None = self.plan.dfa_run[0]
        self.word: list[frozenset[str]] = [self._plan_letter(0)]
        self.replans: list[dict] = []
        self.observer = Observer(scene, self.world, loop)
        self.observed: list[dict] = [{"time": self.world.time, "placement": self._public(self.observer.reset(None))}]
        self.outcome: str | None = None  # "done" once the goal is reached
        self._verify_since: float | None = None
        self._recheck: tuple | None = None  # (the failure, when the arm began to hold still)
        self._retreat: ExecutedAction | None = None  # a relaxed hold whose object was lost low: rise first
        self.messages: list[str] = []

    # ---- state -----------------------------------------------------------------------------------
    @property
    def z(self) -> int | None:
        """The automaton state of the word observed so far (None: the task was violated)."""
        return self._z

    @z.setter
    def z(self, state: int | None) -> None:
        if self.trace is not None and (not hasattr(self, "_z") or state != self._z):  # the replay reads it back
            self.trace.events.append({"time": float(self.world.time), "kind": "automaton", "state": state,
                                      "action_index": int(self.index)})
        self._z = state

    @property
    def state(self) -> str:
        if self.failure is not None:
            return "failed"
        if self.outcome == "done":
            return "done"
        return "running" if self._started or self.records or self.index >= len(self.actions) else "ready"

    @property
    def action(self):
        return self.actions[self.index] if self.index < len(self.actions) and self.outcome is None else None

    def result(self) -> ExecutionResult:
        res = super().result()
        res.executed = self.failure is None and self.outcome == "done"
        res.replans, res.observed = list(self.replans), list(self.observed)
        res.final_objects = {
            name: {**where, "tilt_deg": self._tilt(name)} for name, where in res.final_objects.items()
        }
        return res

    def _tilt(self, name: str) -> float:
        return math.degrees(tilt(self.world.object_rotation(name)))

    # ---- stepping --------------------------------------------------------------------------------
    def step(self) -> StepReport:
        if self.failure is not None:
            return StepReport("failed", str(self.failure), self.failure.action_index)
        if self.outcome == "done":
            return StepReport("done", "the task is done", None)
        t0 = _time.perf_counter()
        try:
            self._people()
            if self._recheck is not None:
                report = self._rechecking()
            elif self.index >= len(self.actions):
                report = self._verify()
            else:
                report = self._step()
                if report.status == "failed" and self.failure.reason in ("grasp_lost", "grasp_failed"):
                    report = self._lost_grasp()
                elif report.status == "failed" and self.failure.reason in RECHECK:
                    report = self._start_recheck()
                elif report.status in ("action_done", "done"):
                    self._follow_plan()
                    report = StepReport("action_done", report.message, report.action_index)
            if self.failure is None and self.outcome is None:
                report = self._compare() or report
        finally:
            self._wall += _time.perf_counter() - t0
        return report

    def run(self) -> ExecutionResult:
        while self.step().status in ("running", "action_done"):
            pass
        return self.result()

    def _people(self) -> None:
        while self._applied < len(self.people) and self.people[self._applied].time <= self.world.time + 1e-9:
            d = self.people[self._applied]
            self._applied += 1
            point = d.point(self.scene, self.world)
            there = self._standing_at(point, d.object)
            full = None if there is not None else full_at(self.scene, self.world, point, d.object)
            if there is not None or full is not None:  # nobody sets an object down into another (MuJoCo would
                # fling them apart) nor into a region that holds its capacity
                self.messages.append(f"{d}: not done, " + (f"the {there} stands there" if there is not None else full))
                if self.trace is not None:
                    self.trace.mark(self.world.time, "disturbance_skipped", d.object, self.index)
                continue
            self.world.move_object(d.object, point, [1.0, 0.0, 0.0, 0.0])
            if self.trace is not None:
                self.trace.mark(self.world.time, "disturbance", d.object, self.index)

    def _standing_at(self, point: np.ndarray, moved: str) -> str | None:
        """:func:`core.execution.setdown.standing_at` in this loop's world, with its held object."""
        return standing_at(self.scene, self.world, self.held, point, moved)

    def _start_recheck(self) -> StepReport:
        """An action failed in a way an unseen change could explain (:data:`RECHECK`): hold still and look."""
        self._recheck = (self.failure, self.world.time)
        self.failure = None
        if self.records:
            self.records[-1].status = "running"  # cut short by the replan if there is one (splice)
        self.world.sync_reference()
        return StepReport("running", f"{self._recheck[0].reason}: looking whether something moved", self.index)

    def _rechecking(self) -> StepReport:
        """Hold still while the observation settles: a change it shows is replanned (:meth:`_compare`;
        :meth:`_replan` ends the recheck); none within ``recheck_seconds`` lets the failure stand."""
        failure, since = self._recheck
        self._hold_still()
        report = self._compare()
        if report is not None:
            return report
        if self.world.time - since > self.loop.recheck_seconds:
            self._recheck = None
            self.failure = failure
            if self.records:
                rec = self.records[-1]
                rec.end, rec.status, rec.message = self.world.time, "failed", failure.message
            return StepReport("failed", str(failure), failure.action_index)
        return StepReport("running", "", self.index)

    def _hold_still(self) -> None:
        """One control period with the arm still (recorded in the trace)."""
        self._sample({})
        self.world.control_step(np.zeros(self.world.dof))

    def _verify(self) -> StepReport:
        """All actions done: hold still until the objects settle, then the end is judged."""
        if self._verify_since is None:
            self._verify_since = self.world.time
        self._hold_still()
        as_planned = self.observer.settled and self.observer.stable == self._expected()
        waited = self.world.time - self._verify_since > self.loop.verify_seconds
        if (as_planned or waited) and self.automaton_done():
            self.outcome = "done"
            return StepReport("done", "the task is done", None)
        if waited:  # the plan ended but the automaton is not in a goal state: the observation decides
            return self._deviation(force=True) or StepReport("running", "", None)
        return StepReport("running", "", None)

    def automaton_done(self) -> bool:
        return self.z in self.automaton.goal

    def _plan_letter(self, node: int) -> frozenset[str]:
        placement = self.plan.nodes[node].placement
        return self._letter_of({o: (None if loc == INTER else loc) for o, loc in placement.items()})

    def _letter_of(self, placement: dict[str, str | None]) -> frozenset[str]:
        props = self.automaton.propositions
        out = set()
        for o, loc in placement.items():
            if loc in (None, LOOSE, UNSETTLED) or is_loose_location(loc):
                continue
            p = f"{o}.{self.scene.label_of(loc)}"
            if p in props:
                out.add(p)
        return frozenset(out)

    def _plan_target(self) -> int | None:
        """The plan node the actions done so far have reached (None: a retreat before its first action)."""
        if self.index >= len(self.actions):
            return len(self.plan.nodes) - 1
        k = self.index - 1 - self._offset
        return None if k < 0 else self.plan.action_nodes[k]

    def _follow_plan(self) -> None:
        """An action of the current plan is done: the automaton follows the plan's run to its node."""
        target = self._plan_target()
        if target is None:
            return
        for node in range(self._node + 1, target + 1):
            self.word.append(self._plan_letter(node))
        if target > self._node:
            self._node = target
            self.z = self.plan.dfa_run[target]

    def _expected(self) -> dict[str, str | None]:
        return {o: (None if loc == INTER else LOOSE if is_loose_location(loc) else loc) for o, loc in self.placement.items()}

    def _public(self, placement: dict[str, str | None]) -> dict[str, str | None]:
        return {o: (None if loc in (None, LOOSE) else loc) for o, loc in placement.items()}

    def _compare(self) -> StepReport | None:
        if self.observer.update(self.held):
            self.observed.append({"time": self.world.time, "placement": self._public(self.observer.stable)})
        return self._deviation()

    def _deviation(self, force: bool = False) -> StepReport | None:
        expected, seen = self._expected(), self.observer.stable
        busy = None
        if self.index < len(self.actions) and self._started and self.actions[self.index].kind.is_gripper:
            busy = self.actions[self.index].object  # its grasp or place is under way: let it finish
        changed = [o for o in self.scene.object_names if seen[o] != expected[o] and o != busy]
        if not changed and not force:
            return None
        if busy is not None or not self.observer.settled:
            return None  # the fingers are moving (finish them) / wait until everything rests
        cause = "; ".join(self._cause(o, expected[o], seen[o]) for o in changed) or "the plan ended before the task was done"
        return self._replan(cause)

    def _cause(self, obj: str, expected: str | None, seen: str | None) -> str:
        if expected is None:
            return f"the {obj} left the gripper and came to rest at {_where(seen)}"
        if seen == LOOSE:
            return f"the {obj} was moved from {_where(expected)} to a spot outside every region"
        return f"the {obj} was moved from {_where(expected)} to {_where(seen)} by hand"

    def _lost_grasp(self) -> StepReport:
        """A grasp failed or was lost (a person took the object, it slipped): open the hand and let
        the observation decide what happens next."""
        obj = self.held or self.actions[self.index].object
        lost_at = self.actions[self.index]
        # lost on the way down into a region: the open hand is low beside the object, rise before the next plan
        self._retreat = lost_at if lost_at.kind is ActionKind.RELAXED_HOLD else None
        was_held = self.failure.reason == "grasp_lost"
        self.failure = None
        rec = self.records[-1] if self.records else None
        if rec is not None:
            rec.status = "aborted"
        self.held = None
        self._grip_rel = None
        self.world.set_gripper(False)
        self.world.sync_reference()
        self._started = False
        self.index = min(self.index + 1, len(self.actions))
        if was_held:  # expected in the hand: where it comes to rest is the change
            self.placement[obj] = INTER
        # everything after the lost action belongs to a plan that no longer holds
        self.actions = self.actions[: self.index]
        return StepReport("running", f"the {obj} left the gripper", None)

    def _replan(self, cause: str) -> StepReport:
        self._recheck = None  # what the observation shows decides now, whatever the failure held off
        seen = dict(self.observer.stable)
        prefix = []
        if self.index < len(self.actions):
            a = self.actions[self.index]
            # a post-place move not yet begun: the hand is still where the place left it, low beside the object
            # (a tall one reaches above the hand's fingers: the new plan's first pre-move from there knocked it over)
            if ON_DEVIATION[a.kind] == "retreat" and (self._started or a.kind is ActionKind.POST_PLACE_MOVE):
                prefix = [ExecutedAction(ActionKind.POST_GRASP_HOLD, a.object, a.location, a.transfer)]
        retreat, self._retreat = self._retreat, None
        if not prefix and retreat is not None:
            prefix = [ExecutedAction(ActionKind.POST_GRASP_HOLD, retreat.object, retreat.location, retreat.transfer)]
        self.splice([])
        # what the person did: the automaton reads the observed letter
        letter = self._letter_of(seen)
        self.word.append(letter)
        self.placement = {o: (INTER if loc is None else loc) for o, loc in seen.items()}
        held = self.held
        report = self._read_observed(letter, cause)
        if report is not None:
            return report
        count = self._replans_counted()
        if count >= self.loop.replan_limit:
            return self._stop("replan_limit", f"{cause}: already replanned {count} times (limit {self.loop.replan_limit})")
        t0 = _time.perf_counter()
        placement = {o: (LOOSE if loc is None else loc) for o, loc in seen.items() if o != held}
        room = observed_room(self.scene, {o: self.world.object_pose(o)[0] for o in placement}, placement)
        result = plan_task(self.scene, self.formula, prune=self.prune, time_budget=self.loop.replan_budget,
                           placement=placement, held=held, gripper=INTER, automaton_state=self._automaton_position(),
                           automaton=self.automaton, room=room)
        seconds = _time.perf_counter() - t0
        if result.plan is None:
            reason = "violated" if result.status == "no_plan" else "no_plan"
            return self._stop(reason, f"{cause}: no plan from the observed state: {result.reason}")
        plan = result.plan
        tipped = [t.object for t in plan.transfers if t.src != "hand" and self._tilt(t.object) > math.degrees(UPRIGHT_TOLERANCE)]
        if tipped:
            o = tipped[0]
            return self._stop("knocked_over", f"{cause}: the {o} lies tipped over ({self._tilt(o):.0f}° from upright) and cannot "
                              f"be grasped from above, but the task needs it moved ({len(plan.transfers)} transfers planned)")
        self.replans.append({
            "time": self.world.time,
            "cause": cause,
            "placement": self._public(seen),
            "held": held,
            "automaton_state": self._automaton_position(json=True),
            "transfers": [t.to_json() for t in plan.transfers],
            "seconds": seconds,
        })
        msg = f"{cause} — replanned: {len(plan.transfers)} transfer{'s' if len(plan.transfers) != 1 else ''}, {seconds * 1000:.0f} ms"
        msg += self._purpose(result)
        self.messages.append(msg)
        if self.trace is not None:
            self.trace.events.append({"time": self.world.time, "kind": "replan", "cause": cause, "transfers": len(plan.transfers),
                                      "action_index": self.index})
        self._adopt(result)
        self._offset = self.index + len(prefix)
        self._node = 0
        self._verify_since = None
        self.splice(prefix + list(plan.actions))
        if not plan.actions:
            self._follow_plan()
        return StepReport("running", msg, None)

    def _purpose(self, result: PlanResult) -> str:  # what a replan serves, said after it ("": the task)
        return ""

    # ---- what the automaton makes of an observed change (a standing order's loop overrides these) ----
    def _read_observed(self, letter: frozenset[str], cause: str) -> StepReport | None:
        """The automaton reads the letter of an observed change: the task may be done by it, or
        violated; None to replan."""
        before = self.z
        self.z = None if before is None else self.automaton.step(before, self.automaton.letter(letter))
        if self.z is not None and self.z in self.automaton.goal:
            self.outcome = "done"
            self.messages.append(f"{cause}: the task is done")
            return StepReport("done", f"{cause}: the task is done", None)
        if not self.automaton.can_reach_goal(self.z):
            return self._stop("violated", f"{cause}: the task can no longer be satisfied; {self._required(before)}")
        return None

    def _replans_counted(self) -> int:
        """The replans that count towards :attr:`LoopConfig.replan_limit`."""
        return len(self.replans)

    def _automaton_position(self, json: bool = False):
        """Where the automaton is: the state a replan starts from."""
        return self.z

    def _adopt(self, result: PlanResult) -> None:
        """Follow the plan of a replan from now on."""
        self.plan = result.plan

    def _required(self, state: int | None) -> str:
        """What the automaton allowed from ``state``: the labels of its edges that keep the task alive."""
        if state is None:
            return "it was already violated"
        live = [e.label for e in self.automaton.out_edges(state) if self.automaton.can_reach_goal(e.dst)]
        return "the task required: " + (" or ".join(f"({x})" for x in live) if live else "nothing possible")

    def _stop(self, reason: str, message: str) -> StepReport:
        idx = min(self.index, len(self.actions) - 1)
        action = self.actions[idx] if self.actions else ExecutedAction(ActionKind.HOLD, "-", INTER)
        self.failure = Failure(max(idx, 0), action, reason, message, self.world.time)
        self._trace_failure()
        self.messages.append(message)
        return StepReport("failed", str(self.failure), max(idx, 0))

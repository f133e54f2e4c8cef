"""The Task tab's callbacks: the formula box and its presets, Plan / Plan again / Cancel, and what a
planning outcome shows (the plan, the automaton with the run on it, the reason when there is none).

Like :mod:`studio.scene_edits` for the Scene tab: ``studio`` is the :class:`studio.app.Studio` that
owns the one world every tab shares; a method here changes that state and the page, nothing else.
"""

from __future__ import annotations

import time

from core.planning.abstraction import LOOSE
from core.planning.ltl import Automaton
from core.planning.planner import optimality_text
from studio import fragments
from studio.automaton_explorer import explorer_html
from studio.automaton_view import automaton_svg, graph_from_automaton
from studio.panels import CUSTOM_HINT
from studio.placement import dfa_state_after, placement_of
from studio.planning import PlanningOutcome
from studio.run_state import Event, Phase, Refused
from studio.tasks import CUSTOM, preset_by_title

MAX_FORMULA_CHARS = 2000
STOPPED_BY_PLAN = "stopped: a new plan was made"


class TaskTab:
    """One method per Task-tab control, and the planner thread's callbacks."""

    def __init__(self, studio):
        self.studio = studio

    def formula_edited(self, formula: str) -> None:
        """Typing in the formula box: a formula that is no longer the chosen preset's makes the choice
        Custom (and hides the preset's sentence)."""
        preset = preset_by_title(self.studio.scene, self.studio.ui.preset.value)
        if preset is not None and isinstance(formula, str) and formula.strip() != preset.formula:
            self.studio.ui.preset.value = CUSTOM
            self.studio.ui.sentence.content = CUSTOM_HINT

    def choose_preset(self, title: str) -> None:
        preset = preset_by_title(self.studio.scene, title)
        if preset is None:
            self.studio.ui.sentence.content = CUSTOM_HINT
            return
        self.studio.ui.sentence.content = f"*{preset.sentence}*"
        self.studio.ui.formula.value = preset.formula
        self.studio.ui.task_error.content = ""

    def press_plan(self, from_current: bool = False) -> None:
        formula = self.studio.ui.formula.value
        if not self.studio.scene.objects:
            raise Refused("the scene has no objects: add objects and locations in the Scene tab")
        if not isinstance(formula, str) or not formula.strip():
            self.studio.ui.task_error.content = fragments.task_error("", "the formula is empty", None, "pick a task or type a formula such as F meat.heat")
            return
        if len(formula) > MAX_FORMULA_CHARS:
            self.studio.ui.task_error.content = fragments.task_error(
                "", f"the formula has {len(formula)} characters, more than {MAX_FORMULA_CHARS}", None, "write a shorter task"
            )
            return
        # Plan: from where the objects stand at the start of the world (dragged there or not);
        # Plan again from the current state: from where they are now in the simulation.
        positions = self.studio.run_tab.current_positions() if from_current else {k: v.copy() for k, v in self.studio.start_positions.items()}
        placement = placement_of(self.studio.scene, positions, self.studio.region_centres)
        # an object outside every region lies loose: the plan picks it from there (never places there)
        placement = {o: (LOOSE if loc is None else loc) for o, loc in placement.items()}
        taken: dict[str, list[str]] = {}
        for o, loc in placement.items():
            if loc == LOOSE:
                continue
            taken.setdefault(loc, []).append(o)
            cap = self.studio.scene.capacity_of(loc)
            if len(taken[loc]) > cap:
                raise Refused(f"cannot plan from here: {', '.join(taken[loc])} are all in {loc}, which holds {cap}; "
                              "drag one out or press Reset")
        if placement == self.studio.scene.initial_placement:
            placement = None
        watched = self.studio.live is not None and self.studio.machine.phase in (Phase.RUNNING, Phase.STEPPING, Phase.PAUSED)
        self.studio.machine.fire(Event.PLAN)
        if self.studio.live is not None and self.studio.live.moving:
            self.studio.live.pause()
        self.studio._stopped_by_plan = watched
        if watched:  # every tab shares this world: say so in every tab, not only in the one that planned
            self.studio._say_run("planning", STOPPED_BY_PLAN)
            self.studio._notify_all(f"{STOPPED_BY_PLAN[0].upper()}{STOPPED_BY_PLAN[1:]} (the run was replaced)")
        self.studio.ui.task_error.content = ""
        self.studio.ui.planning_text.content = "Planning…"
        self.studio.ui.progress.visible = True
        self.studio._planning_t0 = time.perf_counter()
        self.studio.start_positions = positions
        started = self.studio.planning.start(self.studio.scene, formula.strip(), prune=bool(self.studio.ui.prune.value), placement=placement,
                                             bound=self.bound())
        if not started:  # pragma: no cover - the state machine prevents it
            self.studio.machine.fire(Event.CANCEL)
            raise Refused("planning is already running")

    def bound(self) -> float:
        """The Bound field's W (1 when absent or not a number >= 1: the optimal plan)."""
        field = self.studio.ui.bound
        try:
            w = float(field.value) if field is not None else 1.0
        except (TypeError, ValueError):
            return 1.0
        return w if w >= 1.0 else 1.0

    def press_cancel(self) -> None:
        if self.studio.machine.phase is not Phase.PLANNING:
            raise Refused("no planning is running")
        self.studio.planning.cancel()
        self.studio.ui.planning_text.content = "Cancelling…"

    def planning_progress(self, explored: int) -> None:
        self.studio.ui.planning_text.content = f"Planning… {explored:,} product nodes explored"

    def planning_done(self, out: PlanningOutcome) -> None:
        """From the planner thread: move the state machine, enable the buttons, then show the outcome
        (in that order: a page that sees the answer can press Plan again at once)."""
        with self.studio._lock:
            self.studio.ui.progress.visible = False
            self.studio.outcome = out
            if out.task_error is not None or out.failure is not None:
                self.studio.machine.fire(Event.NO_PLAN)
                self.studio._set_buttons()
                self.retire_plan()
                self.studio.ui.planning_text.content = ""
                if out.task_error is not None:
                    e = out.task_error
                    self.studio.ui.task_error.content = fragments.task_error(out.formula, e.message, e.position, e.hint)
                else:
                    self.studio.ui.task_error.content = fragments.notice("error", f"the planner failed: {out.failure}", "task-error")
            else:
                self.show_result(out)
            self.studio._set_buttons()

    def retire_plan(self) -> None:
        self.studio.plan = None
        self.studio.ui.plan_view.content = ""
        self.studio.run_tab.close_live()
        self.studio.stage.clear_trail()
        if self.studio._stopped_by_plan:
            self.studio._say_run("idle", STOPPED_BY_PLAN, "the new task has no plan: choose a task and press Plan")
        else:
            self.studio._say_run("idle", "choose a task and press Plan")
        self.studio._stopped_by_plan = False

    def show_result(self, out: PlanningOutcome) -> None:
        r = out.result
        a = r.automaton
        self.studio.automata = {a.pruned: a}
        stats = r.stats or {}
        size = f"automaton {a.num_states} states / {a.num_edges} edges"
        if a.pruned:
            size += f" (pruned from {a.full_states} / {a.full_edges})"
        stat_text = (
            f"{size}; {stats.get('explored', 0):,} product nodes explored; "
            f"planning {stats.get('seconds', out.seconds):.3f} s (wall time in the studio {out.seconds:.3f} s)"
        )
        if r.status == "plan" and optimality_text(stats):
            stat_text += f"; {optimality_text(stats)}"
        if r.status != "plan":
            self.studio.machine.fire(Event.CANCEL if r.status == "cancelled" else Event.NO_PLAN)
            self.studio._set_buttons()
            reason = {"cancelled": "planning was cancelled", "timeout": "planning ran out of time"}.get(r.status, "no plan")
            self.studio.ui.planning_text.content = ""
            self.studio.ui.task_error.content = fragments.notice(
                "warn", f"{reason}: {r.reason or ''}".rstrip(": ") + f" — {stat_text}", "task-error"
            )
            self.retire_plan()
            self.draw_automaton()
            return
        self.studio.plan = r.plan
        self.studio.plan_count += 1
        self.studio.plan_placement = out.placement
        self.studio.ui.planning_text.content = ""
        self.studio._stats_text = stat_text
        self.studio.run_tab.close_live()
        self.studio.machine.fire(Event.PLANNED)
        self.studio._set_buttons()
        self.studio.run_tab.restore_start_positions()
        self.studio.stage.clear_trail()  # the previous run's trail is not this plan's
        self.studio.plots.clear()
        self.render_plan(None, 0)
        self.draw_automaton()
        n = len(self.studio.plan.actions)
        ready = f"plan of {n} action{'s' if n != 1 else ''}: press Run or Step"
        if r.lasso is not None:
            m = len(r.lasso.turn.actions)
            ready = (f"standing order: {n} action{'s' if n != 1 else ''} first, then a cycle of {m} again and again "
                     "until you press Stop: press Run or Step")
        if self.studio._stopped_by_plan:
            self.studio._say_run("ready", STOPPED_BY_PLAN, ready)
        else:
            self.studio._say_run("ready", ready)
        self.studio._stopped_by_plan = False

    @property
    def standing(self) -> bool:
        """Whether the plan is a standing order's (a lasso: it runs until Stop)."""
        result = self.studio.outcome.result if self.studio.outcome is not None else None
        return self.studio.plan is not None and getattr(result, "lasso", None) is not None and result.plan is self.studio.plan

    def actions(self) -> list:
        """The actions of the run (replans and a standing order's turns spliced in), else the plan's."""
        live = self.studio.live
        if live is not None and hasattr(live.runner, "actions"):
            return live.with_runner(lambda r: r.actions)
        return list(self.studio.plan.actions) if self.studio.plan is not None else []

    def show_cycles(self) -> None:
        """A standing order's cycle counter: which part of the lasso runs and the turns done."""
        live = self.studio.live
        if not self.standing:
            self.studio.ui.cycles.content = ""
            return
        done, phase = (live.with_runner(lambda r: (r.cycles_done, r.phase)) if live is not None and hasattr(live.runner, "standing")
                       else (0, "prefix"))
        self.studio.ui.cycles.content = fragments.cycle_counter(phase, done)

    def render_plan(self, current: int | None, done_upto: int) -> None:
        if self.studio.plan is None:
            return
        result = self.studio.outcome.result if self.studio.outcome is not None else None
        lasso = result.lasso if self.standing else None
        summary = lasso.summary() if lasso is not None else self.studio.plan.summary()
        transfers = len(lasso.lead.transfers) + len(lasso.turn.transfers) if lasso is not None else len(self.studio.plan.transfers)
        self.studio.ui.plan_view.content = fragments.plan_view(
            summary, self.actions(), current, done_upto, self.studio._stats_text, self.studio.plan_count,
            transfers=transfers, summary_lines=lasso is not None,
        )
        self.show_cycles()

    def draw_automaton(self) -> None:
        if self.studio.outcome is None or self.studio.outcome.result is None:
            return
        want = bool(self.studio.ui.show_pruned.value)
        planned = self.studio.outcome.result.automaton
        if getattr(planned, "kind", None) == "buchi":
            want = planned.pruned  # a standing order's Büchi automaton is drawn as planned
        if want not in self.studio.automata:
            self.studio.automata[want] = Automaton.from_formula(self.studio.outcome.result.automaton.formula, prune=want)
        a = self.studio.automata[want]
        planned = self.studio.outcome.result.automaton
        run = tuple(self.studio.plan.dfa_run) if (self.studio.plan is not None and a is planned) else ()
        current = self.current_dfa_state() if a is planned else None
        cycle = self.automaton_cycle() if a is planned else ()
        title = f"{'pruned' if a.pruned else 'full'} automaton: {a.num_states} states, {a.num_edges} edges"
        if cycle:
            title = f"Büchi automaton: {a.num_states} states, {a.num_edges} edges; the accepting cycle in green"
        if a is not planned:
            title += " (not the one planned on)"
        graph = graph_from_automaton(a)
        svg = automaton_svg(graph, current=current, run=run, title=title, cycle=cycle)
        self.studio._svg = svg
        self.studio._drawings += 1
        self.studio.ui.automaton.content = explorer_html(svg, graph, self.studio._drawings)

    def automaton_cycle(self) -> tuple[int, ...]:
        """A standing order's accepting cycle as automaton states (the lasso's cycle, repeats merged;
        the last is followed by the first), from the lasso the run follows now."""
        if not self.standing:
            return ()
        lasso = self.studio.outcome.result.lasso
        live = self.studio.live
        if live is not None and hasattr(live.runner, "standing"):
            lasso = live.with_runner(lambda r: r.executor.lasso)
        states = [int(n.dfa_state) for n in lasso.cycle]
        merged = tuple(s for i, s in enumerate(states) if i == 0 or s != states[i - 1])
        if len(merged) > 1 and merged[0] == merged[-1]:
            merged = merged[:-1]
        return merged

    def current_dfa_state(self) -> int | None:
        """The automaton state of the observed run (the task loop's), else the one reached once the
        transfers completed so far are placed (on the plan's run)."""
        if self.studio.plan is None or not self.studio.plan.dfa_run:
            return None
        observed = getattr(self.studio.live.runner, "automaton_state", None) if self.studio.live is not None else None
        if observed is not None:
            return observed
        return dfa_state_after(self.studio.plan, self.transfers_done())

    def transfers_done(self) -> int:
        if self.studio.plan is None:
            return 0
        idx = self.action_index()
        if idx is None:
            return len(self.studio.plan.transfers) if self.studio.machine.phase is Phase.SUCCEEDED else 0
        return sum(1 for a in self.studio.plan.actions[:idx] if a.kind.value == "place")

    def action_index(self) -> int | None:
        if self.studio.live is None:
            return None
        return self.studio.live.snapshot().action_index

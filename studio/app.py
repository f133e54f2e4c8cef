"""The studio application: callbacks that change state, and one loop that streams it to browsers.

Like viser's examples: :func:`studio.__main__.main` builds a :class:`Studio` (scene, robot, panels),
then :meth:`Studio.serve` runs the stream loop, which at :data:`FPS` frames per second pushes the
robot and object poses, the region of interest, the trail and the plots to every client inside
``server.atomic()``. Planning runs in :class:`studio.planning.PlanningJob`, MuJoCo in
:class:`studio.execution.LiveRun`; GUI callbacks only validate, change state and start or stop
those. No browser input can raise out of a callback: every one goes through :meth:`Studio._guard`,
which reports the problem in the page.
"""

from __future__ import annotations

import copy
import functools
import logging
import os
import threading
import time
from collections import deque
from typing import Callable

import numpy as np
import viser

from core.planning.abstraction import LOOSE
from core.planning.ltl import Automaton
from core.robots import Jaco
from core.scene import REGION_SHAPES, Scene
from studio import downloads, fragments
from studio.automaton_explorer import explorer_html
from studio.automaton_view import automaton_svg, graph_from_automaton
from studio.editor import SceneDraft
from studio.editor_panel import build_editor
from studio.execution import LiveRun, Snapshot, StepReport
from studio.panels import CUSTOM_HINT, SPEEDS, build_panels
from studio.placement import dfa_state_after, placement_of
from studio.planning import PlanningJob, PlanningOutcome
from studio.plots import LivePlots
from studio.reach_view import ReachView
from studio.robot_view import RobotView
from studio.run_state import Event, Phase, Refused, RunStateMachine
from studio.scene_edits import SceneEdits, meaning_of_robot
from studio.scene_view import (
    FAST_MATERIAL,
    REGION_HANDLE_OFFSET,
    RICH_MATERIAL,
    add_gizmos,
    add_region,
    add_static_scene,
    configure_lighting,
    region_label,
    region_top,
    remove_scene,
    set_detailed_look,
)
from studio.sim_runner import ExecutionUnavailable, make_runner
from studio.stage import Stage
from studio.tasks import CUSTOM, preset_by_title, preset_titles

log = logging.getLogger("studio")

FPS = float(os.environ.get("STUDIO_FPS", "40"))
"""Stream loop rate (frames per second pushed to the browsers); ``STUDIO_FPS`` overrides."""
PLOT_HZ = 8.0
MAX_FORMULA_CHARS = 2000
STOPPED_BY_PLAN = "stopped: a new plan was made"


def _finite_position(event, what: str) -> np.ndarray:
    """The dragged pose's position, refused unless it is three finite numbers."""
    try:
        p = np.asarray(event.target.position, dtype=float).reshape(3)
    except (TypeError, ValueError):
        raise Refused(f"ignored a drag of {what}: its position is not three numbers") from None
    if not np.all(np.isfinite(p)):
        raise Refused(f"ignored a drag of {what}: its position is not finite")
    return p


class Studio:
    """One world, one run, shared by every connected browser tab."""

    def __init__(self, server: viser.ViserServer, scene: Scene, speed: float = 1.0,
                 runner_factory: Callable = make_runner):
        if not scene.has_geometry:
            raise ValueError(f"scene {scene.name!r} has no geometry ([robot], [table], location centres): the studio needs them")
        self.server = server
        self.scene = scene
        self.runner_factory = runner_factory
        self.robot = Jaco.from_scene(scene)
        self.machine = RunStateMachine()
        self.planning = PlanningJob(self._planning_done, self._planning_progress)
        self.live: LiveRun | None = None
        self.outcome: PlanningOutcome | None = None
        self.plan = None
        self.plan_placement: dict | None = None
        self.plan_count = 0
        self.automata: dict[bool, Automaton] = {}
        self._svg: str | None = None
        self._drawings = 0
        """The automaton drawing last shown (Download automaton SVG)."""
        self._last_trace = None
        self._stopped_by_plan = False
        """The trace of the last run, kept when a Reset or a new plan closes it."""
        self._lock = threading.RLock()
        self._stop = threading.Event()
        self.frames_sent = 0
        self.last_report: StepReport | None = None
        self._reports: deque[tuple[LiveRun | None, StepReport]] = deque()

        self._positions_from_scene()
        self.draft = SceneDraft(scene.data)
        """The scene file's data the page edits (studio.editor); ``self.scene`` is its validated scene."""
        self.reach_view = ReachView(server.scene)

        api = server.scene
        self.handles = add_static_scene(api, scene)
        add_gizmos(api, scene, self.handles)
        self.robot_view = RobotView(api, self.robot)
        self.stage = Stage(server, self.robot_view, self.handles)
        self._last_plot = 0.0
        self._last_action: int | None = -1
        self.speed = float(speed)

        server.initial_camera.position = (1.55, -1.05, 1.15)
        server.initial_camera.look_at = (0.15, 0.0, 0.05)
        self.ui = build_panels(server, scene, speed if speed in SPEEDS else 1.0)
        self.plots = LivePlots(server.gui, self.ui.plots_tab)
        self.editor = build_editor(server.gui, self.ui.scene_tab, scene)
        self.edits = SceneEdits(self)
        self._wire()
        self._wire_gizmos()
        self.edits.wire(self._guard)
        self._update_reach()
        self.editor.show(scene, self.region_centres, self.scene.initial_placement)
        self._set_buttons()

    def _positions_from_scene(self) -> None:
        scene = self.scene
        self.region_centres = {loc.name: np.array(loc.center, dtype=float) for loc in scene.locations}
        self.object_positions = {
            o.name: np.array([*scene.location(o.initial).center[:2], scene.table_top + o.size / 2]) for o in scene.objects
        }
        self.start_positions = {k: v.copy() for k, v in self.object_positions.items()}

    # ---- callbacks ------------------------------------------------------------------------------
    def _guard(self, fn: Callable) -> Callable:
        """Wrap a callback: a refusal or any error is shown in the page, never raised."""

        @functools.wraps(fn)
        def wrapper(*args, **kwargs):
            with self._lock:  # the buttons' state is sent under the lock too, or a planner thread's
                try:          # newer state could be overtaken by this callback's older one
                    return fn(*args, **kwargs)
                except Refused as e:
                    self._say_run("warn", str(e))
                except Exception as e:  # pragma: no cover - defensive: report, log, carry on
                    log.exception("callback %s failed", getattr(fn, "__name__", "callback"))
                    self._say_run("error", f"internal error: {type(e).__name__}: {e}")
                finally:
                    self._set_buttons()

        return wrapper

    def _wire(self) -> None:
        ui = self.ui
        g = self._guard
        self.commands: dict[str, Callable[[], None]] = {
            "plan": g(self.press_plan),
            "replan": g(functools.partial(self.press_plan, from_current=True)),
            "cancel": g(self.press_cancel),
            "run": g(self.press_run),
            "pause": g(self.press_pause),
            "step": g(self.press_step),
            "reset": g(self.press_reset),
            "person": g(lambda: self.move_by_hand(ui.person["object"].value, ui.person["to"].value)),
        }
        """Every button press, guarded: what the page and the tests call."""
        for name, button in [("plan", ui.plan), ("replan", ui.replan), ("cancel", ui.cancel), ("run", ui.run),
                             ("pause", ui.pause), ("step", ui.step), ("reset", ui.reset)]:
            button.on_click(lambda _, name=name: self.commands[name]())
        ui.person["move"].on_click(lambda _: self.commands["person"]())
        for kind, button in ui.downloads.items():
            button.on_click(g(lambda event, kind=kind: self.send_download(kind, event.client)))
        ui.preset.on_update(g(lambda _: self.choose_preset(ui.preset.value)))
        ui.speed.on_update(g(lambda _: self.set_speed(ui.speed.value)))
        ui.regions.on_update(g(lambda _: self.set_region_shape(ui.regions.value)))
        ui.show_pruned.on_update(g(lambda _: self._draw_automaton()))
        ui.drag_mode.on_update(g(lambda _: self._show_gizmos(ui.drag_mode.value)))
        ui.rich_lighting.on_update(g(lambda _: configure_lighting(self.server.scene, bool(ui.rich_lighting.value))))
        ui.detailed_look.on_update(g(lambda _: self.set_detailed_look(bool(ui.detailed_look.value))))
        ui.show_trail.on_update(g(lambda _: self._mark_dirty()))
        ui.show_trunk.on_update(g(lambda _: self._mark_dirty()))
        for cb in ui.primitives.values():
            cb.on_update(g(lambda _: self._mark_dirty()))
        ui.formula.on_update(g(lambda _: self.formula_edited(ui.formula.value)))

    def _wire_gizmos(self) -> None:
        g = self._guard
        for name, gizmo in self.handles.object_gizmos.items():
            gizmo.on_update(g(functools.partial(self.drag_object, name)))
        for name, gizmo in self.handles.region_gizmos.items():
            gizmo.on_update(g(functools.partial(self.drag_region, name)))

    def _mark_dirty(self) -> None:
        self.stage.redraw_trunk()

    def _material(self) -> str:
        return RICH_MATERIAL if bool(self.ui.detailed_look.value) else FAST_MATERIAL

    def set_detailed_look(self, detailed: bool) -> None:
        """PBR materials and the ground grid, or (default) toon materials without the grid."""
        set_detailed_look(self.handles, detailed)
        self.robot_view.set_material(self._material())

    def download(self, kind: str) -> downloads.Download:
        """The file of one Download button (``plan``, ``hoa``, ``svg``, ``trace``, ``report``)."""
        trace = self._last_trace
        if self.live is not None and kind in ("trace", "report"):
            trace = self.live.with_runner(lambda r: copy.deepcopy(getattr(r, "trace", None)))
        try:
            return downloads.make(kind, self.outcome.result if self.outcome is not None else None, self._svg, trace,
                                  downloads.safe_stem(self.scene.name))
        except downloads.NothingToDownload as e:
            raise Refused(str(e)) from None

    def send_download(self, kind: str, client) -> None:
        """Send one download to the tab that asked for it."""
        d = self.download(kind)
        (client or self.server).send_file_download(d.filename, d.content, save_immediately=True)

    def formula_edited(self, formula: str) -> None:
        """Typing in the formula box: a formula that is no longer the chosen preset's makes the choice
        Custom (and hides the preset's sentence)."""
        preset = preset_by_title(self.scene, self.ui.preset.value)
        if preset is not None and isinstance(formula, str) and formula.strip() != preset.formula:
            self.ui.preset.value = CUSTOM
            self.ui.sentence.content = CUSTOM_HINT

    # ---- the scene ---------------------------------------------------------------------------------
    def page_scene_data(self) -> dict:
        """The scene as the page shows it: the draft with the dragged region centres, the objects'
        start locations and the region shape in force (what Save scene writes)."""
        placement = placement_of(self.scene, self.start_positions, self.region_centres)
        self.draft.set_positions(self.region_centres, placement)
        data = dict(self.draft.data)
        data["regions"] = {**data.get("regions", {}), "shape": self.scene.region_shape}
        return data

    def replace_scene(self, scene: Scene) -> None:
        """Show ``scene`` instead of the current one: a new world, no plan, no run."""
        if self.machine.phase is Phase.PLANNING:
            raise Refused("planning is running: wait for it or press Cancel before changing the scene")
        if scene.robot is None or not scene.has_geometry:
            raise Refused(f"scene {scene.name!r} has no geometry ([robot], [table], location centres): the studio needs them")
        self._close_live()
        self._last_trace = None
        self.machine.fire(Event.SCENE)
        self.plan, self.outcome, self.automata, self._svg = None, None, {}, None
        robot_changed = meaning_of_robot(scene) != meaning_of_robot(self.scene)
        self.scene = scene
        self.ui.person["object"].options = scene.object_names or ("-",)
        self.ui.person["to"].options = scene.location_names or ("-",)
        if robot_changed:
            self.robot = Jaco.from_scene(scene)
            self.robot_view.robot = self.robot
            self.stage._last_q = None
        api = self.server.scene
        with self.server.atomic():
            remove_scene(self.handles)
            self.handles = add_static_scene(api, scene)
            add_gizmos(api, scene, self.handles, visible=bool(self.ui.drag_mode.value))
            self.stage.handles = self.handles
            self.stage.dragging.clear()
            self.stage.clear_trail()
            set_detailed_look(self.handles, bool(self.ui.detailed_look.value))
        self._wire_gizmos()
        self._positions_from_scene()
        self.plots.clear()
        ui = self.ui
        ui.preset.options = preset_titles(scene)
        first = scene.tasks[0] if scene.tasks else None
        ui.preset.value = first.title if first else CUSTOM
        ui.formula.value = first.formula if first else ""
        ui.sentence.content = f"*{first.sentence}*" if first else CUSTOM_HINT
        ui.propositions.content = fragments.propositions(scene.propositions)
        ui.task_error.content = ""
        ui.planning_text.content = ""
        ui.plan_view.content = ""
        ui.regions.value = scene.region_shape
        ui.automaton.content = '<div data-studio="automaton" style="color:#666">Plan a task to see its automaton.</div>'
        self._update_reach()
        self._say_run("idle", f"scene {scene.name}: {len(scene.objects)} objects, {len(scene.locations)} locations; "
                              "choose a task and press Plan")

    def _update_reach(self, only: str | None = None) -> None:
        """Decide which locations the arm serves and mark the others (studio.reach_view)."""
        self.reach_view.update(self.scene, self.robot, self.region_centres, only)
        self.editor.show_reach(self.reach_view.verdicts)

    def choose_preset(self, title: str) -> None:
        preset = preset_by_title(self.scene, title)
        if preset is None:
            self.ui.sentence.content = CUSTOM_HINT
            return
        self.ui.sentence.content = f"*{preset.sentence}*"
        self.ui.formula.value = preset.formula
        self.ui.task_error.content = ""

    def press_plan(self, from_current: bool = False) -> None:
        formula = self.ui.formula.value
        if not self.scene.objects:
            raise Refused("the scene has no objects: add objects and locations in the Scene tab")
        if not isinstance(formula, str) or not formula.strip():
            self.ui.task_error.content = fragments.task_error("", "the formula is empty", None, "pick a task or type a formula such as F meat.heat")
            return
        if len(formula) > MAX_FORMULA_CHARS:
            self.ui.task_error.content = fragments.task_error(
                "", f"the formula has {len(formula)} characters, more than {MAX_FORMULA_CHARS}", None, "write a shorter task"
            )
            return
        # Plan: from where the objects stand at the start of the world (dragged there or not);
        # Plan again from the current state: from where they are now in the simulation.
        positions = self._current_positions() if from_current else {k: v.copy() for k, v in self.start_positions.items()}
        placement = placement_of(self.scene, positions, self.region_centres)
        # an object outside every region lies loose: the plan picks it from there (never places there)
        placement = {o: (LOOSE if loc is None else loc) for o, loc in placement.items()}
        taken: dict[str, list[str]] = {}
        for o, loc in placement.items():
            if loc == LOOSE:
                continue
            taken.setdefault(loc, []).append(o)
            cap = self.scene.capacity_of(loc)
            if len(taken[loc]) > cap:
                raise Refused(f"cannot plan from here: {', '.join(taken[loc])} are all in {loc}, which holds {cap}; "
                              "drag one out or press Reset")
        if placement == self.scene.initial_placement:
            placement = None
        watched = self.live is not None and self.machine.phase in (Phase.RUNNING, Phase.STEPPING, Phase.PAUSED)
        self.machine.fire(Event.PLAN)
        if self.live is not None and self.live.moving:
            self.live.pause()
        self._stopped_by_plan = watched
        if watched:  # every tab shares this world: say so in every tab, not only in the one that planned
            self._say_run("planning", STOPPED_BY_PLAN)
            self._notify_all(f"{STOPPED_BY_PLAN[0].upper()}{STOPPED_BY_PLAN[1:]} (the run was replaced)")
        self.ui.task_error.content = ""
        self.ui.planning_text.content = "Planning…"
        self.ui.progress.visible = True
        self._planning_t0 = time.perf_counter()
        self.start_positions = positions
        started = self.planning.start(self.scene, formula.strip(), prune=bool(self.ui.prune.value), placement=placement)
        if not started:  # pragma: no cover - the state machine prevents it
            self.machine.fire(Event.CANCEL)
            raise Refused("planning is already running")

    def press_cancel(self) -> None:
        if self.machine.phase is not Phase.PLANNING:
            raise Refused("no planning is running")
        self.planning.cancel()
        self.ui.planning_text.content = "Cancelling…"

    def _planning_progress(self, explored: int) -> None:
        self.ui.planning_text.content = f"Planning… {explored:,} product nodes explored"

    def _planning_done(self, out: PlanningOutcome) -> None:
        """From the planner thread: move the state machine, enable the buttons, then show the outcome
        (in that order: a page that sees the answer can press Plan again at once)."""
        with self._lock:
            self.ui.progress.visible = False
            self.outcome = out
            if out.task_error is not None or out.failure is not None:
                self.machine.fire(Event.NO_PLAN)
                self._set_buttons()
                self._retire_plan()
                self.ui.planning_text.content = ""
                if out.task_error is not None:
                    e = out.task_error
                    self.ui.task_error.content = fragments.task_error(out.formula, e.message, e.position, e.hint)
                else:
                    self.ui.task_error.content = fragments.notice("error", f"the planner failed: {out.failure}", "task-error")
            else:
                self._show_result(out)
            self._set_buttons()

    def _retire_plan(self) -> None:
        self.plan = None
        self.ui.plan_view.content = ""
        self._close_live()
        self.stage.clear_trail()
        if self._stopped_by_plan:
            self._say_run("idle", STOPPED_BY_PLAN, "the new task has no plan: choose a task and press Plan")
        else:
            self._say_run("idle", "choose a task and press Plan")
        self._stopped_by_plan = False

    def _show_result(self, out: PlanningOutcome) -> None:
        r = out.result
        a = r.automaton
        self.automata = {a.pruned: a}
        stats = r.stats or {}
        size = f"automaton {a.num_states} states / {a.num_edges} edges"
        if a.pruned:
            size += f" (pruned from {a.full_states} / {a.full_edges})"
        stat_text = (
            f"{size}; {stats.get('explored', 0):,} product nodes explored; "
            f"planning {stats.get('seconds', out.seconds):.3f} s (wall time in the studio {out.seconds:.3f} s)"
        )
        if r.status != "plan":
            self.machine.fire(Event.CANCEL if r.status == "cancelled" else Event.NO_PLAN)
            self._set_buttons()
            reason = {"cancelled": "planning was cancelled", "timeout": "planning ran out of time"}.get(r.status, "no plan")
            self.ui.planning_text.content = ""
            self.ui.task_error.content = fragments.notice(
                "warn", f"{reason}: {r.reason or ''}".rstrip(": ") + f" — {stat_text}", "task-error"
            )
            self._retire_plan()
            self._draw_automaton()
            return
        self.plan = r.plan
        self.plan_count += 1
        self.plan_placement = out.placement
        self.ui.planning_text.content = ""
        self._stats_text = stat_text
        self._close_live()
        self.machine.fire(Event.PLANNED)
        self._set_buttons()
        self._restore_start_positions()
        self.stage.clear_trail()  # the previous run's trail is not this plan's
        self.plots.clear()
        self._render_plan(None, 0)
        self._draw_automaton()
        n = len(self.plan.actions)
        ready = f"plan of {n} action{'s' if n != 1 else ''}: press Run or Step"
        if self._stopped_by_plan:
            self._say_run("ready", STOPPED_BY_PLAN, ready)
        else:
            self._say_run("ready", ready)
        self._stopped_by_plan = False

    def _render_plan(self, current: int | None, done_upto: int) -> None:
        if self.plan is None:
            return
        self.ui.plan_view.content = fragments.plan_view(
            self.plan.summary(), list(self.plan.actions), current, done_upto, self._stats_text, self.plan_count,
            transfers=len(self.plan.transfers),
        )

    def _draw_automaton(self) -> None:
        if self.outcome is None or self.outcome.result is None:
            return
        want = bool(self.ui.show_pruned.value)
        if want not in self.automata:
            self.automata[want] = Automaton.from_formula(self.outcome.result.automaton.formula, prune=want)
        a = self.automata[want]
        planned = self.outcome.result.automaton
        run = tuple(self.plan.dfa_run) if (self.plan is not None and a is planned) else ()
        current = self._current_dfa_state() if a is planned else None
        title = f"{'pruned' if a.pruned else 'full'} automaton: {a.num_states} states, {a.num_edges} edges"
        if a is not planned:
            title += " (not the one planned on)"
        graph = graph_from_automaton(a)
        svg = automaton_svg(graph, current=current, run=run, title=title)
        self._svg = svg
        self._drawings += 1
        self.ui.automaton.content = explorer_html(svg, graph, self._drawings)

    def _current_dfa_state(self) -> int | None:
        """The automaton state of the observed run (the task loop's), else the one reached once the
        transfers completed so far are placed (on the plan's run)."""
        if self.plan is None or not self.plan.dfa_run:
            return None
        observed = getattr(self.live.runner, "automaton_state", None) if self.live is not None else None
        if observed is not None:
            return observed
        return dfa_state_after(self.plan, self._transfers_done())

    def _transfers_done(self) -> int:
        if self.plan is None:
            return 0
        idx = self._action_index()
        if idx is None:
            return len(self.plan.transfers) if self.machine.phase is Phase.SUCCEEDED else 0
        return sum(1 for a in self.plan.actions[:idx] if a.kind.value == "place")

    def _action_index(self) -> int | None:
        if self.live is None:
            return None
        return self.live.snapshot().action_index

    # ---- execution -------------------------------------------------------------------------------
    def _ensure_live(self) -> LiveRun:
        if self.live is None:
            if self.plan is None:
                raise Refused("there is no plan to run: choose a task and press Plan")
            try:
                runner = self.runner_factory(self.scene, self.plan, self.start_positions, self.region_centres,
                                             placement=self.plan_placement,
                                             planning=self.outcome.result if self.outcome is not None else None,
                                             relax=self.ui.relax.value)
            except ExecutionUnavailable as e:
                raise Refused(f"cannot execute: {e}") from None
            trace = getattr(runner, "trace", None)
            if trace is not None and self.outcome is not None:
                trace.meta["formula"] = self.outcome.formula
            self.live = LiveRun(runner, self._run_report, speed=self.speed)
            self.stage.clear_trail()
            self.plots.clear()
        return self.live

    def press_run(self) -> None:
        if not self.machine.allows(Event.RUN):
            self.machine.fire(Event.RUN)  # raises Refused with the reason
        live = self._ensure_live()
        self.machine.fire(Event.RUN)
        live.run()
        self._say_run("running", f"at {self.speed:g}× real time")

    def press_step(self) -> None:
        if not self.machine.allows(Event.STEP):
            self.machine.fire(Event.STEP)
        live = self._ensure_live()
        self.machine.fire(Event.STEP)
        live.step_action()
        self._say_run("stepping", "one action")

    def press_pause(self) -> None:
        self.machine.fire(Event.PAUSE)
        if self.live is not None:
            self.live.pause()
        self._say_run("paused", f"at t = {self.live.sim_time if self.live else 0:.2f} s")

    def press_reset(self) -> None:
        self.machine.fire(Event.RESET)
        self._close_live()
        self._restore_start_positions()
        self.stage.clear_trail()
        self.plots.clear()
        self._render_plan(None, 0)
        self._draw_automaton()
        if self.machine.phase is Phase.READY:
            self._say_run("ready", "back at the start: press Run or Step")

    def set_speed(self, label: str) -> None:
        try:
            speed = float(str(label).rstrip("×"))
        except ValueError:
            raise Refused(f"unknown speed {label!r}; choose one of {', '.join(f'{s:g}×' for s in SPEEDS)}") from None
        if speed not in SPEEDS:
            raise Refused(f"speed must be one of {', '.join(f'{s:g}×' for s in SPEEDS)}")
        self.speed = speed
        if self.live is not None:
            self.live.set_speed(speed)

    def set_region_shape(self, shape: str) -> None:
        if shape not in REGION_SHAPES:
            raise Refused(f"regions must be one of {', '.join(REGION_SHAPES)}, not {shape!r}")
        if shape == self.scene.region_shape:
            return
        if self.machine.phase is Phase.PLANNING:
            self.ui.regions.value = self.scene.region_shape
            raise Refused("wait for planning to finish before switching region shapes")
        self.scene = self.scene.with_regions(shape)
        self._close_live()
        for name, handle in self.handles.regions.items():
            handle.remove()
            self.handles.regions[name] = add_region(self.server.scene, self.scene, name, self.region_centres[name],
                                                    material=self._material(), labels=self.handles.region_labels)
        self._fill = None
        self._restore_start_positions()
        if self.machine.phase not in (Phase.IDLE, Phase.READY):
            self.machine.fire(Event.RESET)
        if self.machine.phase is Phase.READY:
            self._render_plan(None, 0)
            self._say_run("ready", f"{shape} regions: press Run or Step")
        self._mark_dirty()
        self.editor.region_size.value = float(self.scene.region_size)
        self._update_reach()

    def _run_report(self, live: LiveRun, report: StepReport) -> None:
        """From the simulation thread: queue the report; :meth:`pump` handles it (never block the
        simulation on the studio's lock: a Plan or Reset holding it waits for that thread to stop)."""
        self._reports.append((live, report))

    def pump(self) -> None:
        """Handle the queued run reports (action finished, run done, failure) on the caller's thread."""
        live = self.live
        news = getattr(live.runner, "news", None) if live is not None else None
        for msg in news() if news is not None else ():
            with self._lock:
                if live is self.live:
                    self._say_run("running", msg)
                    self._notify_all(msg)
                    self._draw_automaton()
        while self._reports:
            live, report = self._reports.popleft()
            with self._lock:
                if live is None or live is not self.live:  # a report of a run that was reset or replaced
                    continue
                self._handle_report(report)

    def _handle_report(self, report: StepReport) -> None:
        """Move the state machine on a run report and say it in the page."""
        self.last_report = report
        try:
            self._apply_report(report)
        except Refused:  # e.g. a report racing a Pause or a Plan: the phase the user chose stands
            log.info("run report %s ignored in phase %s", report.status, self.machine.phase.value)
        self._set_buttons()

    def _apply_report(self, report: StepReport) -> None:
        if report.status == "action_done":
            self.machine.fire(Event.ACTION_DONE)
            if self.machine.phase is Phase.PAUSED:
                self._say_run("paused", f"action {report.action_index + 1 if report.action_index is not None else ''} done: "
                              "press Step for the next or Run")
        elif report.status == "done":
            self.machine.fire(Event.DONE)
            t = self.live.sim_time if self.live else 0.0
            said = list(getattr(getattr(self.live.runner, "executor", None), "messages", ())) if self.live else []
            done = sum(1 for r in getattr(getattr(self.live.runner, "executor", None), "records", ()) if r.status == "done") \
                if self.live else len(self.plan.actions)
            self._say_run("succeeded", f"the task is done: {done} actions in {t:.1f} simulated seconds",
                          " · ".join([report.message, *said]))
        elif report.status == "failed":
            self.machine.fire(Event.FAIL)
            self._say_run("failed", report.message or "the run failed",
                          "press Reset to start again, or Plan again from the current state")
        self._set_buttons()

    def _close_live(self) -> None:
        if self.live is not None:
            live, self.live = self.live, None
            live.close()
            self._last_trace = getattr(live.runner, "trace", None)

    def _restore_start_positions(self) -> None:
        self.object_positions = {k: v.copy() for k, v in self.start_positions.items()}

    def _current_positions(self) -> dict[str, np.ndarray]:
        if self.live is not None:
            return {k: np.asarray(v[0], dtype=float).copy() for k, v in self.live.snapshot().objects.items()}
        return {k: v.copy() for k, v in self.object_positions.items()}

    # ---- dragging -------------------------------------------------------------------------------
    def _show_gizmos(self, visible: bool) -> None:
        for name, g in self.handles.object_gizmos.items():
            if visible:
                p = self._current_positions()[name]
                g.position = (p[0], p[1], p[2])
            g.visible = visible
        for g in self.handles.region_gizmos.values():
            g.visible = visible

    def move_by_hand(self, name: str, location: str) -> None:
        """A person puts object ``name`` down upright at the centre of ``location`` (the Run tab's
        "A person moves an object"): the same as a drag that ends there."""
        if name not in self.scene.object_names:
            raise Refused(f"no object {name!r} to move; objects: {', '.join(self.scene.object_names) or 'none'}")
        if location not in self.scene.location_names:
            raise Refused(f"no location {location!r}; locations: {', '.join(self.scene.location_names)}")
        if self.live is not None and getattr(self.live.runner, "executor", None) is not None:
            if name == self.live.runner.executor.held:
                raise Refused(f"the {name} is in the gripper: drag another object, or wait until it is placed")
        c = self.region_centres.get(location)
        c = np.asarray(c if c is not None else self.scene.location(location).center, dtype=float)
        self._put_object(name, np.array([c[0], c[1], self.scene.table_top + self.scene.object_size / 2]), final=True)

    def drag_object(self, name: str, event) -> None:
        """A transform handle moved object ``name``: the world follows at once (clamped to the table)."""
        self._put_object(name, _finite_position(event, f"the {name}"), final=getattr(event, "phase", "update") == "end")

    def _put_object(self, name: str, p: np.ndarray, final: bool) -> None:
        table = self.scene.table
        half = self.scene.object_size / 2  # the whole cuboid stays on the table
        lo, hi = table.center[:2] - table.size[:2] / 2 + half, table.center[:2] + table.size[:2] / 2 - half
        xy = np.clip(p[:2], lo, hi)
        z = self.scene.table_top + half
        pos = np.array([xy[0], xy[1], max(float(p[2]), z)])
        if final:
            self.stage.dragging.discard(name)
        else:
            self.stage.dragging.add(name)
        if self.live is not None:
            self.live.move_object(name, pos)
        else:
            self.object_positions[name] = pos
            if self.machine.phase in (Phase.IDLE, Phase.READY):
                self.start_positions[name] = pos.copy()
        self.handles.objects[name].position = tuple(pos)

    def drag_region(self, name: str, event) -> None:
        """A transform handle moved region ``name``: the controller and the simulation follow at once."""
        p = _finite_position(event, f"region {name}") - REGION_HANDLE_OFFSET
        table = self.scene.table
        half = self.scene.region_size_of(name) / (2 if self.scene.region_shape == "square" else 1)
        lo = table.center[:2] - table.size[:2] / 2 + half
        hi = table.center[:2] + table.size[:2] / 2 - half
        xy = np.clip(p[:2], lo, hi)
        centre = np.array([xy[0], xy[1], self.scene.table_top])
        self.region_centres[name] = centre
        self.handles.regions[name].position = (xy[0], xy[1], region_top(self.scene))
        if self.live is not None:
            self.live.move_region(name, centre)
        self.stage.redraw_trunk()
        if getattr(event, "phase", "end") == "end":  # IK for the verdict once the region is let go
            self._update_reach(only=name)

    # ---- the page ---------------------------------------------------------------------------------
    def _notify_all(self, text: str, colour: str = "yellow") -> None:
        try:
            self.server.add_notification("Studio", text, auto_close_seconds=6.0, color=colour)
        except Exception:  # pragma: no cover - notifications are a nicety
            pass

    def _say_run(self, kind: str, text: str, detail: str = "") -> None:
        phase = kind if kind in fragments.PHASE_COLOURS else self.machine.phase.value
        if kind in ("warn", "error"):
            self.ui.run_status.content = fragments.run_status(self.machine.phase.value, text, detail)
            self._notify_all(text, "yellow" if kind == "warn" else "red")
            return
        self.ui.run_status.content = fragments.run_status(phase, text, detail)

    def _set_buttons(self) -> None:
        ui, m = self.ui, self.machine
        planning = m.phase is Phase.PLANNING
        ui.plan.disabled = planning
        ui.replan.disabled = planning or self.plan is None
        ui.cancel.visible = planning
        ui.run.disabled = not m.allows(Event.RUN)
        ui.step.disabled = not m.allows(Event.STEP)
        ui.pause.disabled = not m.allows(Event.PAUSE)
        ui.reset.disabled = not m.allows(Event.RESET) or m.phase is Phase.IDLE

    # ---- the stream loop ----------------------------------------------------------------------------
    def static_snapshot(self) -> Snapshot:
        q = self.robot.home if self.robot.home is not None else np.zeros(6)
        return Snapshot(
            time=0.0,
            q=q,
            objects={k: (v, np.array([1.0, 0.0, 0.0, 0.0])) for k, v in self.object_positions.items()},
            ee=self.robot.forward(q).position.copy(),
        )

    def tick(self) -> None:
        """Push the current state to every browser (one frame)."""
        self.pump()
        with self._lock:
            self._frame()
            self._show_fill()
        self.frames_sent += 1

    def _show_fill(self) -> None:
        """Regions that hold several objects say how full they are ("box 2/3"), from where the
        objects are now (the run's observation, else their positions on the table)."""
        if not self.scene.shared_regions:
            return
        loop = getattr(getattr(self.live, "runner", None), "executor", None) if self.live is not None else None
        stable = getattr(getattr(loop, "observer", None), "stable", None)
        where = dict(stable) if stable else placement_of(self.scene, self._current_positions(), self.region_centres)
        fill = {loc.name: sum(1 for v in where.values() if v == loc.name) for loc in self.scene.locations if loc.capacity > 1}
        if fill != getattr(self, "_fill", None):
            self._fill = fill
            for name, n in fill.items():
                label = self.handles.region_labels.get(name)
                if label is not None:
                    label.text = region_label(self.scene, name, n)

    def _frame(self) -> None:
        live = self.live
        snap = live.snapshot() if live is not None else self.static_snapshot()
        with self.server.atomic():
            self.stage.frame(snap, live is not None, bool(self.ui.show_trail.value), bool(self.ui.show_trunk.value),
                             {k: bool(cb.value) for k, cb in self.ui.primitives.items()})
            if snap.action_index != self._last_action:
                self._last_action = snap.action_index
                if self.plan is not None and live is not None:
                    done = len(self.plan.actions) if self.machine.phase is Phase.SUCCEEDED else (snap.action_index or 0)
                    current = None if self.machine.phase is Phase.SUCCEEDED else snap.action_index
                    self._render_plan(current, done)
                    self._draw_automaton()
            self._update_plots(snap, live is not None)

    def _update_plots(self, snap: Snapshot, live: bool) -> None:
        now = time.perf_counter()
        if not live or now - self._last_plot < 1.0 / PLOT_HZ or self.plan is None or snap.action_index is None:
            return
        self._last_plot = now
        i = snap.action_index
        self.plots.update(snap, f"Action {i + 1}: {self.plan.actions[i]}")

    def serve(self, stop: threading.Event | None = None) -> None:
        """The stream loop: one :meth:`tick` every 1/FPS seconds until ``stop`` is set."""
        stop = stop or self._stop
        period = 1.0 / FPS
        nxt = time.perf_counter()
        while not stop.is_set():
            try:
                self.tick()
            except Exception:  # pragma: no cover - keep streaming whatever happens
                log.exception("frame failed")
                time.sleep(0.2)
            nxt += period
            delay = nxt - time.perf_counter()
            if delay > 0:
                stop.wait(delay)
            else:
                nxt = time.perf_counter()

    def close(self) -> None:
        self._stop.set()
        self.planning.cancel()
        self._close_live()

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

import functools
import logging
import os
import threading
import time
from collections import deque
from typing import Callable

import numpy as np
import viser

from core.planning.ltl import Automaton
from core.robots import Arm
from core.robots.fit import fit_scene
from core.scene import Scene
from studio import fragments
from studio.campaign_tab import CampaignTab
from studio.dragging import Dragging
from studio.editor import SceneDraft
from studio.editor_panel import build_editor
from studio.execution import LiveRun, Snapshot, StepReport
from studio.panels import CUSTOM_HINT, SPEEDS, build_panels
from studio.placement import placement_of
from studio.planning import PlanningJob, PlanningOutcome
from studio.plots import LivePlots
from studio.reach_view import ReachView
from studio.replay_tab import ReplayTab
from studio.robot_view import RobotView
from studio.run_state import Event, Phase, Refused, RunStateMachine
from studio.run_tab import RunTab
from studio.scene_edits import SceneEdits, meaning_of_robot
from studio.scene_view import (
    FAST_MATERIAL,
    RICH_MATERIAL,
    add_gizmos,
    add_static_scene,
    configure_lighting,
    region_label,
    remove_scene,
    set_detailed_look,
)
from studio.served import ServedFolders
from studio.sim_runner import make_runner
from studio.stage import Stage
from studio.task_tab import TaskTab
from studio.tasks import CUSTOM, preset_titles

log = logging.getLogger("studio")

FPS = float(os.environ.get("STUDIO_FPS", "40"))
"""Stream loop rate (frames per second pushed to the browsers); ``STUDIO_FPS`` overrides."""
PLOT_HZ = 8.0


class Studio:
    """One world, one run, shared by every connected browser tab."""

    def __init__(self, server: viser.ViserServer, scene: Scene, speed: float = 1.0,
                 runner_factory: Callable = make_runner, served: ServedFolders | None = None):
        if not scene.has_geometry:
            raise ValueError(f"scene {scene.name!r} has no geometry ([robot], [table], location centres): the studio needs them")
        scene = fit_scene(scene)  # an arm the scene gives no home gets the one IK finds (issue 21)
        self.server = server
        self.scene = scene
        self.runner_factory = runner_factory
        self.robot = Arm.from_scene(scene)
        self.machine = RunStateMachine()
        self.task_tab, self.run_tab, self.dragging = TaskTab(self), RunTab(self), Dragging(self)
        """The callbacks of the Task and Run tabs and of drag mode, beside their panels; the state they change is here."""
        self.planning = PlanningJob(self.task_tab.planning_done, self.task_tab.planning_progress)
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
        self.draft = SceneDraft(scene.data, text=scene.text)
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
        self.served = served or ServedFolders()
        """The folders a page may open runs from (studio.served)."""
        self.replay_tab = ReplayTab(self)
        self.campaign_tab = CampaignTab(self)
        self._wire()
        self.dragging.wire_gizmos()
        self.edits.wire(self._guard)
        self.replay_tab.wire(self._guard)
        self.campaign_tab.wire(self._guard)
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
            "plan": g(self.task_tab.press_plan),
            "replan": g(functools.partial(self.task_tab.press_plan, from_current=True)),
            "cancel": g(self.task_tab.press_cancel),
            "run": g(self.run_tab.press_run),
            "pause": g(self.run_tab.press_pause),
            "step": g(self.run_tab.press_step),
            "reset": g(self.run_tab.press_reset),
            "stop": g(self.run_tab.press_stop),
            "person": g(lambda: self.run_tab.move_by_hand(ui.person["object"].value, ui.person["to"].value)),
        }
        """Every button press, guarded: what the page and the tests call."""
        for name, button in [("plan", ui.plan), ("replan", ui.replan), ("cancel", ui.cancel), ("run", ui.run),
                             ("pause", ui.pause), ("step", ui.step), ("reset", ui.reset), ("stop", ui.stop)]:
            button.on_click(lambda _, name=name: self.commands[name]())
        ui.person["move"].on_click(lambda _: self.commands["person"]())
        for kind, button in ui.downloads.items():
            button.on_click(g(lambda event, kind=kind: self.run_tab.send_download(kind, event.client)))
        ui.preset.on_update(g(lambda _: self.task_tab.choose_preset(ui.preset.value)))
        ui.speed.on_update(g(lambda _: self.run_tab.set_speed(ui.speed.value)))
        ui.regions.on_update(g(lambda _: self.run_tab.set_region_shape(ui.regions.value)))
        ui.show_pruned.on_update(g(lambda _: self.task_tab.draw_automaton()))
        ui.drag_mode.on_update(g(lambda _: self.dragging.show_gizmos(ui.drag_mode.value)))
        ui.rich_lighting.on_update(g(lambda _: configure_lighting(self.server.scene, bool(ui.rich_lighting.value))))
        ui.detailed_look.on_update(g(lambda _: self.set_detailed_look(bool(ui.detailed_look.value))))
        ui.show_trail.on_update(g(lambda _: self._mark_dirty()))
        ui.show_trunk.on_update(g(lambda _: self._mark_dirty()))
        for cb in ui.primitives.values():
            cb.on_update(g(lambda _: self._mark_dirty()))
        ui.formula.on_update(g(lambda _: self.task_tab.formula_edited(ui.formula.value)))

    def _mark_dirty(self) -> None:
        self.stage.redraw_trunk()

    def _material(self) -> str:
        return RICH_MATERIAL if bool(self.ui.detailed_look.value) else FAST_MATERIAL

    def set_detailed_look(self, detailed: bool) -> None:
        """PBR materials and the ground grid, or (default) toon materials without the grid."""
        set_detailed_look(self.handles, detailed)
        self.robot_view.set_material(self._material())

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
        self.run_tab.close_live()
        self._last_trace = None
        self.machine.fire(Event.SCENE)
        self.plan, self.outcome, self.automata, self._svg = None, None, {}, None
        scene = fit_scene(scene)
        robot_changed = meaning_of_robot(scene) != meaning_of_robot(self.scene)
        model_changed = scene.robot.model != self.scene.robot.model
        self.scene = scene
        self.ui.person["object"].options = scene.object_names or ("-",)
        self.ui.person["to"].options = scene.location_names or ("-",)
        if robot_changed:
            self.robot = Arm.from_scene(scene)
            if model_changed:  # another arm: its own meshes
                self.robot_view.remove()
                self.robot_view = self.stage.robot_view = RobotView(self.server.scene, self.robot)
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
        self.dragging.wire_gizmos()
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
        ui.stop.visible = standing = self.task_tab.standing
        ui.stop.disabled = not (standing and self.live is not None and m.phase in (Phase.RUNNING, Phase.PAUSED, Phase.STEPPING))

    # ---- the stream loop ----------------------------------------------------------------------------
    def static_snapshot(self) -> Snapshot:
        q = self.robot.home if self.robot.home is not None else np.zeros(self.robot.dof)
        return Snapshot(
            time=0.0,
            q=q,
            objects={k: (v, np.array([1.0, 0.0, 0.0, 0.0])) for k, v in self.object_positions.items()},
            ee=self.robot.forward(q).position.copy(),
        )

    def tick(self) -> None:
        """Push the current state to every browser (one frame)."""
        self.run_tab.pump()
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
        where = dict(stable) if stable else placement_of(self.scene, self.run_tab.current_positions(), self.region_centres)
        fill = {loc.name: sum(1 for v in where.values() if v == loc.name) for loc in self.scene.locations if loc.capacity > 1}
        if fill != getattr(self, "_fill", None):
            self._fill = fill
            for name, n in fill.items():
                label = self.handles.region_labels.get(name)
                if label is not None:
                    label.text = region_label(self.scene, name, n)

    def _frame(self) -> None:
        live, replay = self.live, self.replay_tab.replay
        snap = self.replay_tab.snapshot() if replay is not None else live.snapshot() if live is not None else self.static_snapshot()
        with self.server.atomic():
            self.stage.frame(snap, live is not None and replay is None, bool(self.ui.show_trail.value), bool(self.ui.show_trunk.value),
                             {k: bool(cb.value) for k, cb in self.ui.primitives.items()})
            if replay is not None:  # the replay's own action list, automaton state, plots and ghost
                self.replay_tab.frame(snap)
                return
            if snap.action_index != self._last_action:
                self._last_action = snap.action_index
                if self.plan is not None and live is not None:
                    self.task_tab.show_cycles()
                    done = len(self.task_tab.actions()) if self.machine.phase is Phase.SUCCEEDED else (snap.action_index or 0)
                    current = None if self.machine.phase is Phase.SUCCEEDED else snap.action_index
                    self.task_tab.render_plan(current, done)
                    self.task_tab.draw_automaton()
            self._update_plots(snap, live is not None)

    def _update_plots(self, snap: Snapshot, live: bool) -> None:
        now = time.perf_counter()
        if not live or now - self._last_plot < 1.0 / PLOT_HZ or self.plan is None or snap.action_index is None:
            return
        self._last_plot = now
        i = snap.action_index
        actions = self.task_tab.actions()
        self.plots.update(snap, f"Action {i + 1}: {actions[i]}" if i < len(actions) else f"Action {i + 1}")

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
        self.run_tab.close_live()

"""The Run tab's callbacks: Run, Step, Pause, Reset, the speed and the region shape, a person moving an
object, the downloads, and the simulation thread's reports (queued, then handled by :meth:`RunTab.pump`
on the stream loop's thread).

``studio`` is the :class:`studio.app.Studio` that owns the one world every tab shares.
"""

from __future__ import annotations

import copy
import logging

import numpy as np

from core.scene import REGION_SHAPES
from studio import downloads
from studio.execution import LiveRun, StepReport
from studio.panels import SPEEDS
from studio.run_state import Event, Phase, Refused
from studio.scene_view import add_region
from studio.sim_runner import ExecutionUnavailable

log = logging.getLogger("studio")


class RunTab:
    """One method per Run-tab control, and the live run's reports."""

    def __init__(self, studio):
        self.studio = studio

    def download(self, kind: str) -> downloads.Download:
        """The file of one Download button (``plan``, ``hoa``, ``svg``, ``trace``, ``report``)."""
        trace = self.studio._last_trace
        if self.studio.live is not None and kind in ("trace", "report"):
            trace = self.studio.live.with_runner(lambda r: copy.deepcopy(getattr(r, "trace", None)))
        try:
            return downloads.make(kind, self.studio.outcome.result if self.studio.outcome is not None else None, self.studio._svg, trace,
                                  downloads.safe_stem(self.studio.scene.name))
        except downloads.NothingToDownload as e:
            raise Refused(str(e)) from None

    def send_download(self, kind: str, client) -> None:
        """Send one download to the tab that asked for it."""
        d = self.download(kind)
        (client or self.studio.server).send_file_download(d.filename, d.content, save_immediately=True)

    def ensure_live(self) -> LiveRun:
        if self.studio.live is None:
            if self.studio.plan is None:
                raise Refused("there is no plan to run: choose a task and press Plan")
            try:
                runner = self.studio.runner_factory(self.studio.scene, self.studio.plan, self.studio.start_positions, self.studio.region_centres,
                                             placement=self.studio.plan_placement,
                                             planning=self.studio.outcome.result if self.studio.outcome is not None else None,
                                             relax=self.studio.ui.relax.value)
            except ExecutionUnavailable as e:
                raise Refused(f"cannot execute: {e}") from None
            trace = getattr(runner, "trace", None)
            if trace is not None and self.studio.outcome is not None:
                trace.meta["formula"] = self.studio.outcome.formula
            self.studio.live = LiveRun(runner, self.run_report, speed=self.studio.speed)
            self.studio.stage.clear_trail()
            self.studio.plots.clear()
        return self.studio.live

    def press_run(self) -> None:
        if not self.studio.machine.allows(Event.RUN):
            self.studio.machine.fire(Event.RUN)  # raises Refused with the reason
        live = self.ensure_live()
        self.studio.replay_tab.close()  # the live view takes the stage back
        self.studio.machine.fire(Event.RUN)
        live.run()
        self.studio._say_run("running", f"at {self.studio.speed:g}× real time")

    def press_step(self) -> None:
        if not self.studio.machine.allows(Event.STEP):
            self.studio.machine.fire(Event.STEP)
        live = self.ensure_live()
        self.studio.replay_tab.close()
        self.studio.machine.fire(Event.STEP)
        live.step_action()
        self.studio._say_run("stepping", "one action")

    def press_pause(self) -> None:
        self.studio.machine.fire(Event.PAUSE)
        if self.studio.live is not None:
            self.studio.live.pause()
        self.studio._say_run("paused", f"at t = {self.studio.live.sim_time if self.studio.live else 0:.2f} s")

    def press_stop(self) -> None:
        """End a standing order's run (it never ends by itself): the arm stays where it is, the run
        counts as done after the turns of its cycle made so far."""
        live = self.studio.live
        if live is None or not getattr(live.runner, "standing", False):
            raise Refused("Stop ends a standing order's run; a task ends by itself (Pause or Reset stop it)")
        if self.studio.machine.phase not in (Phase.RUNNING, Phase.PAUSED, Phase.STEPPING):
            raise Refused(f"nothing to stop: the run is {self.studio.machine.phase.value}")
        live.pause()

        def end(runner) -> str:
            live.finished = True  # between two control periods: the thread advances it no more
            return runner.stop()

        said = live.with_runner(end)
        self.handle_report(StepReport("done", said, None))

    def press_reset(self) -> None:
        self.studio.machine.fire(Event.RESET)
        self.close_live()
        self.restore_start_positions()
        self.studio.stage.clear_trail()
        self.studio.plots.clear()
        self.studio.task_tab.render_plan(None, 0)
        self.studio.task_tab.draw_automaton()
        if self.studio.machine.phase is Phase.READY:
            self.studio._say_run("ready", "back at the start: press Run or Step")

    def set_speed(self, label: str) -> None:
        try:
            speed = float(str(label).rstrip("×"))
        except ValueError:
            raise Refused(f"unknown speed {label!r}; choose one of {', '.join(f'{s:g}×' for s in SPEEDS)}") from None
        if speed not in SPEEDS:
            raise Refused(f"speed must be one of {', '.join(f'{s:g}×' for s in SPEEDS)}")
        self.studio.speed = speed
        if self.studio.live is not None:
            self.studio.live.set_speed(speed)

    def set_region_shape(self, shape: str) -> None:
        if shape not in REGION_SHAPES:
            raise Refused(f"regions must be one of {', '.join(REGION_SHAPES)}, not {shape!r}")
        if shape == self.studio.scene.region_shape:
            return
        if self.studio.machine.phase is Phase.PLANNING:
            self.studio.ui.regions.value = self.studio.scene.region_shape
            raise Refused("wait for planning to finish before switching region shapes")
        self.studio.scene = self.studio.scene.with_regions(shape)
        self.close_live()
        for name, handle in self.studio.handles.regions.items():
            handle.remove()
            self.studio.handles.regions[name] = add_region(self.studio.server.scene, self.studio.scene, name, self.studio.region_centres[name],
                                                    material=self.studio._material(), labels=self.studio.handles.region_labels)
        self.studio._fill = None
        self.restore_start_positions()
        if self.studio.machine.phase not in (Phase.IDLE, Phase.READY):
            self.studio.machine.fire(Event.RESET)
        if self.studio.machine.phase is Phase.READY:
            self.studio.task_tab.render_plan(None, 0)
            self.studio._say_run("ready", f"{shape} regions: press Run or Step")
        self.studio._mark_dirty()
        self.studio.editor.region_size.value = float(self.studio.scene.region_size)
        self.studio._update_reach()

    def run_report(self, live: LiveRun, report: StepReport) -> None:
        """From the simulation thread: queue the report; :meth:`pump` handles it (never block the
        simulation on the studio's lock: a Plan or Reset holding it waits for that thread to stop)."""
        self.studio._reports.append((live, report))

    def pump(self) -> None:
        """Handle the queued run reports (action finished, run done, failure) on the caller's thread."""
        live = self.studio.live
        news = getattr(live.runner, "news", None) if live is not None else None
        for msg in news() if news is not None else ():
            with self.studio._lock:
                if live is self.studio.live:
                    self.studio._say_run("running", msg)
                    self.studio._notify_all(msg)
                    self.studio.task_tab.draw_automaton()
        while self.studio._reports:
            live, report = self.studio._reports.popleft()
            with self.studio._lock:
                if live is None or live is not self.studio.live:  # a report of a run that was reset or replaced
                    continue
                self.handle_report(report)

    def handle_report(self, report: StepReport) -> None:
        """Move the state machine on a run report and say it in the page."""
        self.studio.last_report = report
        try:
            self.apply_report(report)
        except Refused:  # e.g. a report racing a Pause or a Plan: the phase the user chose stands
            log.info("run report %s ignored in phase %s", report.status, self.studio.machine.phase.value)
        self.studio._set_buttons()

    def apply_report(self, report: StepReport) -> None:
        if report.status == "action_done":
            self.studio.machine.fire(Event.ACTION_DONE)
            if self.studio.machine.phase is Phase.PAUSED:
                self.studio._say_run("paused", f"action {report.action_index + 1 if report.action_index is not None else ''} done: "
                              "press Step for the next or Run")
        elif report.status == "done":
            self.studio.machine.fire(Event.DONE)
            t = self.studio.live.sim_time if self.studio.live else 0.0
            if self.studio.live is not None and getattr(self.studio.live.runner, "standing", False):
                n = self.studio.live.runner.cycles_done
                self.studio._say_run("succeeded", f"the standing order held for {n} turn{'s' if n != 1 else ''} of its cycle "
                                     f"in {t:.1f} simulated seconds", report.message)
                self.studio._set_buttons()
                return
            said = list(getattr(getattr(self.studio.live.runner, "executor", None), "messages", ())) if self.studio.live else []
            done = sum(1 for r in getattr(getattr(self.studio.live.runner, "executor", None), "records", ()) if r.status == "done") \
                if self.studio.live else len(self.studio.plan.actions)
            self.studio._say_run("succeeded", f"the task is done: {done} actions in {t:.1f} simulated seconds",
                          " · ".join([report.message, *said]))
        elif report.status == "failed":
            self.studio.machine.fire(Event.FAIL)
            self.studio._say_run("failed", report.message or "the run failed",
                          "press Reset to start again, or Plan again from the current state")
        self.studio._set_buttons()

    def close_live(self) -> None:
        if self.studio.live is not None:
            live, self.studio.live = self.studio.live, None
            live.close()
            self.studio._last_trace = getattr(live.runner, "trace", None)

    def restore_start_positions(self) -> None:
        self.studio.object_positions = {k: v.copy() for k, v in self.studio.start_positions.items()}

    def current_positions(self) -> dict[str, np.ndarray]:
        if self.studio.live is not None:
            return {k: np.asarray(v[0], dtype=float).copy() for k, v in self.studio.live.snapshot().objects.items()}
        return {k: v.copy() for k, v in self.studio.object_positions.items()}

    def move_by_hand(self, name: str, location: str) -> None:
        """A person puts object ``name`` down upright at the centre of ``location`` (the Run tab's
        "A person moves an object"): the same as a drag that ends there."""
        if name not in self.studio.scene.object_names:
            raise Refused(f"no object {name!r} to move; objects: {', '.join(self.studio.scene.object_names) or 'none'}")
        if location not in self.studio.scene.location_names:
            raise Refused(f"no location {location!r}; locations: {', '.join(self.studio.scene.location_names)}")
        if self.studio.live is not None and getattr(self.studio.live.runner, "executor", None) is not None:
            if name == self.studio.live.runner.executor.held:
                raise Refused(f"the {name} is in the gripper: drag another object, or wait until it is placed")
        c = self.studio.region_centres.get(location)
        c = np.asarray(c if c is not None else self.studio.scene.location(location).center, dtype=float)
        self.studio.dragging.put_object(name, np.array([c[0], c[1], self.studio.scene.table_top + self.studio.scene.object_height(name) / 2]), final=True)

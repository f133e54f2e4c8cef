"""The Replay tab's callbacks: open a run, scrub, play, pause, speeds, jump to a mark, a ghost, and
the replay's part of each frame (the stage at the time shown, the action list, the automaton state,
the plots' cursor, the ghost arm).

A replayed trace is read-only data: :func:`core.execution.trace_reader.read_trace` refuses a
malformed, truncated or older file with a message naming the line, which the tab shows; the studio
keeps serving. Paths a page sends go through :class:`studio.served.ServedFolders`. ``studio`` is the
:class:`studio.app.Studio` that owns the one world every tab shares.
"""

from __future__ import annotations

import logging
import time
from pathlib import Path

from core.execution.timeline import Timeline
from core.execution.trace import Trace, TraceError
from core.execution.trace_reader import read_trace
from core.planning.ltl import Automaton, TaskError
from studio import replay_fragments as rf
from studio.automaton_explorer import explorer_html
from studio.automaton_view import automaton_svg, graph_from_automaton
from studio.replay import REPLAY_SPEEDS, Ghost, Replay
from studio.replay_plots import ReplayPlots
from studio.robot_view import RobotView
from studio.run_state import MOVING, Refused
from studio.served import NotServed
from studio.timeline_view import NO_MARK, build_timeline

log = logging.getLogger("studio")

GHOST_COLOUR = (90, 160, 255)
GHOST_OPACITY = 0.35
SLIDER_HZ = 10.0
PLOT_HZ = 8.0


class ReplayTab:
    """One method per Replay-tab control, and :meth:`frame` for the stream loop."""

    def __init__(self, studio):
        self.studio = studio
        self.ui = build_timeline(studio.server.gui, studio.ui.tabs)
        self.plots = ReplayPlots(studio.server.gui, studio.ui.plots_tab)
        self.replay: Replay | None = None
        self.ghost_view: RobotView | None = None
        self._automata: dict[tuple, Automaton | None] = {}
        self._shown: tuple = ()
        self._slider_sent = 0.0
        self._slider_value = float("nan")
        """The time the slider was last set to (by the stream loop or a person)."""
        self._plot_sent = 0.0
        self._drawn: tuple = ()
        """What the plots and the status last showed (time, trace, ghost, action, playing)."""
        self._marks: dict[str, float] = {}
        self.opened_at: float | None = None
        """perf_counter() of the last open (the time to the first frame is measured from it)."""
        self.first_frame_seconds: float | None = None

    def wire(self, guard) -> None:
        ui = self.ui
        ui.open.on_click(guard(lambda _: self.open_text(ui.path.value)))
        ui.upload.on_upload(guard(lambda _: self.open_upload(ui.upload.value)))
        ui.current.on_click(guard(lambda _: self.open_current()))
        ui.close.on_click(guard(lambda _: self.close()))
        ui.play.on_click(guard(lambda _: self.play()))
        ui.pause.on_click(guard(lambda _: self.pause()))
        ui.speed.on_update(guard(lambda _: self.set_speed(ui.speed.value)))
        ui.jump.on_update(guard(lambda _: self.jump(ui.jump.value)))
        ui.ghost_open.on_click(guard(lambda _: self.open_ghost(ui.ghost_path.value)))
        ui.ghost_clear.on_click(guard(lambda _: self.clear_ghost()))

    # ---- opening ----------------------------------------------------------------------------------
    def say(self, kind: str, text: str, source: str = "") -> None:
        self.ui.status.content = rf.status(kind, source, text)
        if kind == "error":
            self.studio._notify_all(text, "red")

    def open_text(self, text: str) -> None:
        """The Open run control: a trace file or a campaign directory, in a served folder."""
        try:
            path = self.studio.served.resolve(text, want="any")
        except NotServed as e:
            self.say("error", str(e))
            return
        if path.is_dir():
            self.studio.campaign_tab.open_dir(path)
        else:
            self.open_file(path)

    def open_upload(self, upload) -> None:
        if upload is None or not upload.content:
            raise Refused("the upload is empty: choose a .jsonl or .npz trace")
        path = self.studio.served.save_upload(upload.name, upload.content)
        self.open_file(path, source=f"upload {upload.name}")

    def open_file(self, path: Path, source: str | None = None) -> bool:
        """Open the trace at ``path``; a bad file is refused in the page, naming the line."""
        t0 = time.perf_counter()
        try:
            timeline = Timeline(read_trace(path))
        except TraceError as e:
            self.say("error", f"cannot replay it: {e}")
            return False
        self.show(Replay(timeline, source or str(path)), t0)
        return True

    def open_current(self) -> None:
        """Scrub the Run tab's run: once it has ended, or while it is paused."""
        s = self.studio
        if s.live is not None and s.machine.phase in MOVING:
            raise Refused("the run is moving: press Pause (Run tab) to scrub it, or wait until it ends")
        trace = s.live.with_runner(lambda r: _frozen(getattr(r, "trace", None))) if s.live is not None else _frozen(s._last_trace)
        if trace is None or len(trace) == 0:
            raise Refused("there is no run to scrub yet: plan a task and press Run (or Step)")
        self.show(Replay(Timeline(trace), "the current run", live=True), time.perf_counter())

    def show(self, replay: Replay, t0: float | None = None) -> None:
        s = self.studio
        if s.live is not None and s.machine.phase in MOVING:
            s.run_tab.press_pause()  # a replay takes the stage: the live run waits
        ghost = self.replay.ghost if self.replay is not None and not replay.live else None
        self.replay = replay
        replay.ghost = ghost
        replay.speed = float(str(self.ui.speed.value).rstrip("×"))
        self.opened_at, self.first_frame_seconds = t0, None
        s.stage.clear_trail()
        s.plots.clear()
        s.plots.caption.content = ""  # the replay's plots have their own caption
        self._shown = self._drawn = ()
        self._rebuild_timeline()
        self.ui.close.visible = True
        self.ui.play.disabled = self.ui.pause.disabled = False
        tl = replay.timeline
        what = f"failed: {tl.failure.get('message', tl.failure.get('reason'))}" if tl.failure else "ended"
        self.say("replay", f"{len(tl.actions)} actions, {tl.duration:.2f} s, {what}; opened at t = {replay.time:.2f} s", replay.source)

    def _rebuild_timeline(self) -> None:
        r = self.replay
        marks = [m for m in r.timeline.marks if m.kind in ("disturbance", "disturbance_skipped", "replan", "failure")]
        slider = self.ui.set_slider(r.start, r.end, r.time, tuple((round(m.time, 3), rf.MARK_ICONS[m.kind]) for m in marks))
        slider.on_update(self.studio._guard(lambda _: self.scrub(slider.value)))
        self._slider_value = slider.value
        self._marks = {rf.mark_label(m): m.time for m in r.timeline.marks}
        self.ui.jump.options = [NO_MARK, *self._marks]
        self.ui.jump.value = NO_MARK

    # ---- the clock --------------------------------------------------------------------------------
    def _need(self) -> Replay:
        if self.replay is None:
            raise Refused("no run is open: open a trace file, a campaign run or the current run first")
        return self.replay

    def scrub(self, t: float) -> None:
        r = self._need()
        if abs(float(t) - self._slider_value) < 1e-9:
            return  # the value the stream loop just set: not a person dragging
        r.pause()
        self._slider_value = round(r.seek(float(t)), 3)

    def play(self) -> None:
        self._need().play()

    def pause(self) -> None:
        self._need().pause()

    def set_speed(self, label: str) -> None:
        try:
            speed = float(str(label).rstrip("×"))
        except ValueError:
            raise Refused(f"unknown replay speed {label!r}") from None
        if speed not in REPLAY_SPEEDS:
            raise Refused(f"replay speed must be one of {', '.join(f'{s:g}×' for s in REPLAY_SPEEDS)}")
        if self.replay is not None:
            self.replay.set_speed(speed)

    def jump(self, label: str) -> None:
        if label == NO_MARK or self.replay is None:
            return
        if label not in self._marks:
            raise Refused(f"no mark {label!r} on this timeline")
        self.replay.pause()
        self.replay.seek(self._marks[label])

    def close(self) -> None:
        """Back to the live view (the Run tab's world)."""
        if self.replay is None:
            return
        self.replay = None
        self.clear_ghost()
        self.plots.clear()
        self.studio.plots.clear()
        if self.ui.slider is not None:
            self.ui.slider.remove()
            self.ui.slider = None
        self.ui.close.visible = False
        self.ui.play.disabled = self.ui.pause.disabled = True
        self.ui.actions.content = ""
        self.say("idle", "Open a run: a trace file, a campaign directory, or the current run.")
        s = self.studio
        s._last_action = -1
        s.stage.redraw_trunk()
        s.task_tab.draw_automaton()

    # ---- the ghost --------------------------------------------------------------------------------
    def open_ghost(self, text: str) -> None:
        r = self._need()
        try:
            path = self.studio.served.resolve(text, want="file")
            timeline = Timeline(read_trace(path))
        except (NotServed, TraceError) as e:
            self.say("error", f"cannot overlay it: {e}")
            return
        self.set_ghost(Ghost(timeline, str(path)))
        self.say("replay", f"ghost: {path.name} ({timeline.duration:.2f} s) on the same timeline", r.source)

    def set_ghost(self, ghost: Ghost) -> None:
        r = self._need()
        r.ghost = ghost
        if self.ghost_view is None:
            s = self.studio
            self.ghost_view = RobotView(s.server.scene, s.robot, root="/ghost", colour=GHOST_COLOUR, opacity=GHOST_OPACITY)
        self.ui.ghost_clear.visible = True
        self._shown = self._drawn = ()
        self._rebuild_timeline()

    def clear_ghost(self) -> None:
        if self.replay is not None:
            self.replay.ghost = None
        if self.ghost_view is not None:
            self.ghost_view.remove()
            self.ghost_view = None
        self.ui.ghost_clear.visible = False
        self._shown = self._drawn = ()

    # ---- one frame ----------------------------------------------------------------------------------
    def snapshot(self):
        r = self.replay
        r.tick()
        return r.snapshot()

    def frame(self, snap) -> None:
        """The replay's part of a frame (the caller holds ``server.atomic()``)."""
        r = self.replay
        now = time.perf_counter()
        if self.ghost_view is not None and r.ghost is not None:
            self.ghost_view.update(r.ghost_state().q)
        slider = self.ui.slider
        shown_t = round(r.time, 3)
        if slider is not None and shown_t != self._slider_value and (now - self._slider_sent >= 1.0 / SLIDER_HZ or not r.playing):
            self._slider_value = shown_t  # sent once per change: a person typing a time is not overwritten
            if abs(slider.value - shown_t) > 1e-9:
                slider.value = shown_t
            self._slider_sent = now
        shown = (snap.action_index, snap.dfa_state, id(r), id(r.ghost))
        if shown != self._shown:
            self._shown = shown
            tl = r.timeline
            failed = tl.failure.get("action_index") if tl.failure else None
            self.ui.actions.content = rf.action_list(tl.actions, snap.action_index, tl.marks, failed)
            self._draw_automaton(tl, snap.dfa_state)
        drawn = (r.time, id(r), id(r.ghost), snap.action_index, r.playing)
        if drawn != self._drawn and (now - self._plot_sent >= 1.0 / PLOT_HZ or not r.playing):
            # plots and status only when what they show changed: a paused replay sends nothing per frame
            self._plot_sent, self._drawn = now, drawn
            tl = r.timeline
            title = f"Action {snap.action_index + 1}: {rf.action_text(tl.actions[snap.action_index])}" if snap.action_index is not None else "Replay"
            self.plots.show(tl, r.ghost.timeline if r.ghost else None, r.time, snap.action_index, title)
            act = rf.action_text(tl.actions[snap.action_index] if snap.action_index is not None else None)
            ghost = f" · ghost: {Path(r.ghost.source).name}" if r.ghost is not None else ""
            self.ui.status.content = rf.status("replay", r.source, f"t = {snap.time:.3f} s of {tl.end:.2f} s · {act}{ghost}"
                                               + (" · playing" if r.playing else ""), snap.time, snap.q, snap.action_index)
        if self.opened_at is not None and self.first_frame_seconds is None:
            self.first_frame_seconds = time.perf_counter() - self.opened_at
            log.info("replay %s: first frame %.3f s after opening", r.source, self.first_frame_seconds)

    def _draw_automaton(self, tl: Timeline, state: int | None) -> None:
        formula = tl.meta.get("formula")
        if not formula:
            return
        key = (formula, bool(tl.meta.get("prune")))
        if key not in self._automata:
            try:
                self._automata[key] = Automaton.from_formula(formula, prune=key[1])
            except (TaskError, ValueError, RuntimeError) as e:
                log.info("replay: no automaton for %r: %s", formula, e)
                self._automata[key] = None
        a = self._automata[key]
        if a is None:
            return
        graph = graph_from_automaton(a)
        svg = automaton_svg(graph, current=state, title=f"replay: {a.num_states} states, {a.num_edges} edges; now in state {state}")
        self.studio._drawings += 1
        self.studio.ui.automaton.content = explorer_html(svg, graph, self.studio._drawings)


def _frozen(trace: Trace | None) -> Trace | None:
    """A copy of a live trace's columns as they are now (the run may go on recording)."""
    if trace is None or len(trace) == 0:
        return None
    copy = Trace(dict(trace.meta), [dict(e) for e in trace.events])
    copy._arrays = {k: v.copy() for k, v in trace.arrays.items()}
    return copy

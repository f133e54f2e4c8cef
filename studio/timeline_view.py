"""The Replay tab's layout: open a run (a trace file, an upload, a campaign directory, or the current
run), the timeline slider with its marks, play / pause / speed, jump to a mark, the action list, the
ghost of a second trace, and the campaign browser. Only layout: :mod:`studio.replay_tab` and
:mod:`studio.campaign_tab` attach the callbacks.
"""

from __future__ import annotations

from dataclasses import dataclass

import viser

from core.campaign.index import COLUMNS
from studio import replay_fragments as rf
from studio.replay import REPLAY_SPEEDS

NO_MARK = "(jump to a mark)"
SORT_LABELS = {"index": "#", "formula": "formula", "shape": "shape", "transfers": "transfers", "reason": "reason",
               "worst_margin": "worst margin"}
"""The campaign's sort buttons, by column (core.campaign.index.COLUMNS)."""
SLIDER_ORDER = 10.0


@dataclass
class TimelinePanel:
    gui: viser.GuiApi
    tab: object
    path: viser.GuiTextHandle
    open: viser.GuiButtonHandle
    upload: viser.GuiUploadButtonHandle
    current: viser.GuiButtonHandle
    """Scrub the Run tab's run (ended or paused)."""
    close: viser.GuiButtonHandle
    status: viser.GuiHtmlHandle
    slider: viser.GuiSliderHandle | None
    play: viser.GuiButtonHandle
    pause: viser.GuiButtonHandle
    speed: viser.GuiDropdownHandle
    jump: viser.GuiDropdownHandle
    actions: viser.GuiHtmlHandle
    ghost_path: viser.GuiTextHandle
    ghost_open: viser.GuiButtonHandle
    ghost_clear: viser.GuiButtonHandle
    campaign: dict
    """The campaign browser: ``folder``, ``reason`` (dropdown), ``sort`` (button group), ``descending``,
    ``table`` (html), ``run`` (text: Run index), ``open`` (button), ``progress`` (bar), ``note`` (html)."""

    def set_slider(self, start: float, end: float, value: float, marks: tuple) -> viser.GuiSliderHandle:
        """A new timeline slider for ``[start, end]`` with ``marks`` ((time, label), ...) below it."""
        if self.slider is not None:
            self.slider.remove()
        end = max(end, start + 0.005)
        with self.tab:
            self.slider = self.gui.add_slider("Time [s]", min=round(start, 3), max=round(end, 3), step=0.005,
                                              initial_value=min(max(round(value, 3), round(start, 3)), round(end, 3)),
                                              marks=marks or None, order=SLIDER_ORDER,
                                              hint="drag to scrub the run; marks: ✋ a person, ↻ replan, ✖ failure")
        return self.slider


def build_timeline(gui: viser.GuiApi, tabs) -> TimelinePanel:
    tab = tabs.add_tab("Replay", viser.Icon.HISTORY)
    with tab:
        path = gui.add_text("Run file", "", order=1,
                            hint="a trace (.jsonl, .npz: core.run --trace, the Run tab's download, core.campaign --only) "
                                 "or a campaign directory, in a folder this studio serves")
        open_ = gui.add_button("Open run", icon=viser.Icon.FOLDER_OPEN, order=2)
        upload = gui.add_upload_button("Upload a trace", icon=viser.Icon.UPLOAD, order=3, hint="a .jsonl or .npz trace from this computer")
        current = gui.add_button("Scrub the current run", icon=viser.Icon.PLAYER_TRACK_PREV, order=4,
                                 hint="the Run tab's run, once it has ended or while it is paused")
        close = gui.add_button("Back to the live view", icon=viser.Icon.X, order=5, visible=False)
        status = gui.add_html(rf.status("idle", "", "Open a run: a trace file, a campaign directory, or the current run."), order=6)
        play = gui.add_button("Play", icon=viser.Icon.PLAYER_PLAY, order=11, disabled=True)
        pause = gui.add_button("Pause replay", icon=viser.Icon.PLAYER_PAUSE, order=12, disabled=True)
        speed = gui.add_dropdown("Replay speed", [f"{s:g}×" for s in REPLAY_SPEEDS], initial_value="1×", order=13)
        jump = gui.add_dropdown("Jump to", [NO_MARK], initial_value=NO_MARK, order=14)
        actions = gui.add_html("", order=15)
        with gui.add_folder("Ghost: a second run on the same timeline", expand_by_default=True, order=16):
            ghost_path = gui.add_text("Ghost file", "", hint="a second trace, drawn as a translucent arm (e.g. --relax place against all)")
            ghost_open = gui.add_button("Overlay ghost", icon=viser.Icon.GHOST)
            ghost_clear = gui.add_button("Remove ghost", icon=viser.Icon.X, visible=False)
        with gui.add_folder("Campaign", expand_by_default=True, order=17) as folder:
            campaign = {
                "folder": folder,
                "note": gui.add_html('<div data-studio="campaign-note" style="color:#666;font-size:0.85em">'
                                     "Open a campaign directory (python -m core.campaign --out DIR) to list its runs.</div>"),
                "reason": gui.add_dropdown("Reason", ["all"], initial_value="all"),
                "sort": gui.add_button_group("Sort by", [SORT_LABELS[c] for c in COLUMNS]),
                "descending": gui.add_checkbox("Descending", False),
                "run": gui.add_text("Run index", ""),
                "open": gui.add_button("Open run index", icon=viser.Icon.PLAYER_PLAY),
                "progress": gui.add_progress_bar(0.0, visible=False),
                "table": gui.add_html(""),
            }
    return TimelinePanel(gui, tab, path, open_, upload, current, close, status, None, play, pause, speed, jump, actions,
                         ghost_path, ghost_open, ghost_clear, campaign)

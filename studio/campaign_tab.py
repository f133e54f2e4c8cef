"""The campaign browser's callbacks: list a campaign directory's runs (``results.jsonl``, read-only,
:class:`core.campaign.index.CampaignIndex`), filter them by reason, sort them by any column, and
open one: its trace when ``--only`` wrote one, else a rerun through ``--only``
(:func:`core.campaign.campaign.only_run`) in a thread with a progress bar. The rows are
deterministic (a run is fixed by the scene, the seed and its index), so the rerun is that run.
"""

from __future__ import annotations

import html
import logging
import threading
import time
from pathlib import Path

from core.campaign.index import COLUMNS, FAILURES, CampaignIndex
from core.campaign.results import CampaignDirError
from studio import replay_fragments as rf
from studio.run_state import Refused
from studio.timeline_view import SORT_LABELS

log = logging.getLogger("studio")

ALL = "all"


class CampaignTab:
    """The campaign folder of the Replay tab (see the module docstring)."""

    def __init__(self, studio):
        self.studio = studio
        self.ui = studio.replay_tab.ui.campaign
        self.index: CampaignIndex | None = None
        self.sort = "index"
        self._reasons: dict[str, str | None] = {ALL: None}
        self.rerun: threading.Thread | None = None
        self.rerun_error: str | None = None

    def wire(self, guard) -> None:
        ui = self.ui
        ui["reason"].on_update(guard(lambda _: self.show()))
        ui["descending"].on_update(guard(lambda _: self.show()))
        ui["sort"].on_click(guard(lambda event: self.sort_by(event.target.value)))
        ui["open"].on_click(guard(lambda _: self.open_run(ui["run"].value)))

    def note(self, text: str, kind: str = "info") -> None:
        colour = {"info": "#555", "error": "#c0281e", "rerun": "#b07800"}[kind]
        self.ui["note"].content = f'<div data-studio="campaign-note" data-kind="{kind}" style="color:{colour};font-size:0.85em">{html.escape(text)}</div>'

    def open_dir(self, directory: Path) -> None:
        try:
            index = CampaignIndex.read(directory)
        except CampaignDirError as e:
            self.note(f"cannot open it: {e}", "error")
            self.studio.replay_tab.say("error", f"cannot open the campaign: {e}")
            return
        self.index = index
        self.studio.served.add(directory)
        counts = index.reasons
        failures = sum(n for r, n in counts.items() if r != "success")
        self._reasons = {ALL: None, f"failures ({failures})": FAILURES, **{f"{r} ({n})": r for r, n in counts.items()}}
        self.ui["reason"].options = list(self._reasons)
        self.ui["reason"].value = ALL
        skipped = f"; {'; '.join(index.skipped)}" if index.skipped else ""
        self.note(f"{directory}: {len(index.rows)} runs{skipped}")
        self.show()

    def sort_by(self, label: str) -> None:
        column = next((c for c in COLUMNS if SORT_LABELS[c] == label), None)
        if column is None:
            raise Refused(f"no column {label!r} to sort by; columns: {', '.join(SORT_LABELS.values())}")
        if column == self.sort:
            self.ui["descending"].value = not self.ui["descending"].value
        self.sort = column
        self.show()

    def selected(self):
        if self.index is None:
            return []
        label = self.ui["reason"].value
        if label not in self._reasons:
            raise Refused(f"no reason {label!r} in this campaign; choose one of {', '.join(self._reasons)}")
        return self.index.select(self._reasons[label], sort=self.sort, descending=bool(self.ui["descending"].value))

    def show(self) -> None:
        if self.index is None:
            return
        rows = self.selected()
        traced = {r.index for r in self.index.rows if self.index.trace_of(r.index) is not None}
        self.ui["table"].content = rf.campaign_table(rows, self.sort, bool(self.ui["descending"].value), traced,
                                                     len(self.index.rows), str(self.ui["reason"].value))

    def open_run(self, text) -> None:
        if self.index is None:
            raise Refused("no campaign is open: give a campaign directory to Open run (or start with --campaign DIR)")
        try:
            index = int(str(text).strip())
            row = self.index.row(index)
        except ValueError:
            raise Refused(f"{text!r} is not a run index: click a run in the table or type its number") from None
        except KeyError as e:
            raise Refused(str(e.args[0])) from None
        trace = self.index.trace_of(index)
        if trace is not None:
            self.studio.replay_tab.open_file(trace, source=f"campaign run {index}")
            return
        if self.rerun is not None and self.rerun.is_alive():
            raise Refused("a run is being rerun already: wait for its progress bar to finish")
        self.start_rerun(row)

    def start_rerun(self, row) -> None:
        """Rerun ``row`` through --only (its trace lands in DIR/runs/INDEX/), then open it."""
        try:
            spec = self.index.spec()
        except CampaignDirError as e:
            raise Refused(f"run {row.index} has no trace and cannot be rerun: {e}") from None
        bar = self.ui["progress"]
        bar.value, bar.visible = 0.0, True
        expected = max(float(row.sim_seconds or 0.0), 0.5)
        self.note(f"run {row.index} has no trace: rerunning it (python -m core.campaign --out {self.index.directory} --only {row.index})",
                  "rerun")
        directory = self.index.directory
        last = [0.0]

        def on_sample(sample) -> None:
            now = time.perf_counter()
            if now - last[0] > 0.2:
                last[0] = now
                bar.value = min(99.0, 100.0 * float(sample.get("time", 0.0)) / expected)

        def work() -> None:
            from core.campaign.campaign import only_run

            self.rerun_error = None
            try:
                only_run(spec, directory, row.index, on_sample=on_sample)  # its solver chatter goes to stderr (run_one)
            except Exception as e:  # the page hears of it; the server keeps serving
                log.exception("rerun of run %d failed", row.index)
                self.rerun_error = f"the rerun of run {row.index} failed: {type(e).__name__}: {e}"
            with self.studio._lock:
                bar.visible = False
                if self.rerun_error is not None:
                    self.note(self.rerun_error, "error")
                    return
                trace = self.index.trace_of(row.index) if self.index is not None else None
                if trace is None:
                    self.note(f"run {row.index} was rerun but wrote no trace (it has no plan to execute)", "error")
                    return
                self.show()
                self.studio.replay_tab.open_file(trace, source=f"campaign run {row.index} (rerun)")
                self.note(f"run {row.index} rerun through --only: {trace}")

        self.rerun = threading.Thread(target=work, name=f"studio-rerun-{row.index}", daemon=True)
        self.rerun.start()

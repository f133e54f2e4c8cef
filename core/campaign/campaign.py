"""Running a campaign into a directory, resuming it, writing its report, rerunning one run.

``DIR/campaign.json`` the options (a rerun with others is refused), ``DIR/results.jsonl`` one row a
run (:mod:`core.campaign.runner`), ``DIR/sessions.jsonl`` one line per invocation (engine, workers,
runs, elapsed seconds: the throughput), ``DIR/summary.md``, ``DIR/summary.json`` and the PNG plots, ``DIR/runs/INDEX/``
the trace and figures of a run rerun with ``--only``.
"""

from __future__ import annotations

import json
import time
from datetime import datetime, timezone
from pathlib import Path

from core.campaign.plots import write_plots
from core.campaign.progress import Progress
from core.campaign.results import ResultsFile, check_campaign
from core.campaign.runner import TIMING_FIELDS, run_one
from core.campaign.spec import CampaignSpec
from core.campaign.summary import markdown, succeeded, summarize

SESSIONS = "sessions.jsonl"


def comparable(row: dict) -> dict:
    """A row without the fields that measure the machine (equal for equal runs)."""
    return {k: v for k, v in row.items() if k not in TIMING_FIELDS}


def run_campaign(spec: CampaignSpec, out: Path, runs: int, engine, progress: bool = True) -> ResultsFile:
    """Run the runs ``0..runs-1`` not yet in ``out/results.jsonl`` on ``engine``; returns the results.
    Ctrl-C (KeyboardInterrupt) propagates after the rows so far are on disk."""
    check_campaign(out, spec.identity())
    results = ResultsFile(out)
    results.load()
    # longest first (longest-processing-time scheduling): the rows do not depend on the order they run in
    todo = sorted((i for i in range(runs) if i not in results.rows), key=spec.expected_transfers, reverse=True)
    done = results.ordered(runs)
    bar = Progress(runs, len(done), sum(succeeded(r) for r in done)) if progress else None
    t0, started = time.perf_counter(), datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M:%S")
    before = len(results.rows)

    def on_row(row: dict) -> None:
        results.append(row)
        if bar is not None:
            bar.update(succeeded(row))

    try:
        if todo:
            engine.run(spec, todo, on_row)
    finally:
        results.close()
        if bar is not None:
            bar.close()
        count = len(ResultsFile(out).load()) - before  # rows on disk, even if Ctrl-C came amid a write
        if count > 0:
            session = {"started": started, "engine": engine.name, "workers": engine.workers, "runs": count,
                       "elapsed": time.perf_counter() - t0}
            with open(out / SESSIONS, "a", encoding="utf-8") as fh:
                fh.write(json.dumps(session) + "\n")
    return results


def write_report(out: Path, rows: list[dict]) -> dict:
    """``summary.md`` and the plots for ``rows``; returns the summary (the ``--json`` object)."""
    campaign = json.loads((out / "campaign.json").read_text())
    sessions_file = out / SESSIONS
    sessions = [json.loads(x) for x in sessions_file.read_text().splitlines() if x.strip()] if sessions_file.exists() else []
    summary = summarize(rows, campaign, sessions)
    (out / "summary.md").write_text(markdown(summary))
    summary["plots"] = [str(p) for p in write_plots(summary, rows, out)]
    (out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    return summary


def only_run(spec: CampaignSpec, out: Path, index: int, on_sample=None) -> tuple[dict, dict | None, list[Path]]:
    """Rerun run ``index`` in this process with its trace and figures in ``out/runs/INDEX/``;
    returns (the row, the row recorded in results.jsonl or None, the files written). ``on_sample``
    hears every control step (the studio's progress bar)."""
    from core.execution.trace import Trace
    from core.report import write_figures

    check_campaign(out, spec.identity())
    recorded = ResultsFile(out).load().get(index)
    where = out / "runs" / str(index)
    where.mkdir(parents=True, exist_ok=True)
    trace_path = where / "trace.npz"
    row = run_one(spec, index, trace_path=trace_path, on_sample=on_sample)
    (where / "row.json").write_text(json.dumps(row, indent=1, sort_keys=True) + "\n")
    files = [where / "row.json"]
    if trace_path.exists():
        files += [trace_path, *write_figures(Trace.load(trace_path), where)]
    return row, recorded, files

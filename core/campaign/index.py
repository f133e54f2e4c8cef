"""A campaign directory read back for browsing: its runs as rows to filter and sort, their traces.

:class:`CampaignIndex` reads ``DIR/results.jsonl`` read-only (unlike
:class:`core.campaign.results.ResultsFile`, it never cuts a torn last line off the file: it skips it
and says so) into :class:`RunRow` s with the columns the studio's campaign browser lists
(:data:`COLUMNS`): index, formula, region shape, transfers, reason (``success`` for a run that
succeeded) and the worst margin (the smallest signed distance over the run's constraints, m, or rad
for the line-cone). :meth:`CampaignIndex.trace_of` finds the trace ``--only`` wrote into
``DIR/runs/INDEX/``; :meth:`CampaignIndex.spec` rebuilds the campaign from ``DIR/campaign.json``,
which is all :func:`core.campaign.campaign.only_run` needs to rerun a run without a trace: the rows
are deterministic, so that rerun is the recorded run.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

from core.campaign.results import CAMPAIGN, RESULTS, CampaignDirError
from core.campaign.spec import CampaignSpec
from core.campaign.tasks import RandomTasks

COLUMNS = ("index", "formula", "shape", "transfers", "reason", "worst_margin")
SUCCESS = "success"
FAILURES = "failures"
"""The filter that keeps every run that did not succeed."""
TRACE_NAMES = ("trace.npz", "trace.jsonl")


@dataclass(frozen=True)
class RunRow:
    """One run of the campaign as the browser lists it."""

    index: int
    formula: str
    shape: str
    transfers: int | None
    reason: str
    """``success``, or the row's failure reason (``stalled``, ``violated``, ``misplaced``, ...)."""
    message: str
    worst_margin: float | None
    worst_constraint: str | None
    sim_seconds: float | None

    @classmethod
    def from_row(cls, row: dict) -> "RunRow":
        margins = {k: float(v) for k, v in (row.get("min_signed_distance") or {}).items()
                   if isinstance(v, (int, float)) and math.isfinite(v)}
        worst = min(margins, key=margins.get) if margins else None
        variant = row.get("variant") or {}
        return cls(
            index=int(row["index"]),
            formula=str(row.get("formula") or ""),
            shape=str(variant.get("shape") or ""),
            transfers=row.get("transfers"),
            reason=SUCCESS if row.get("reason") is None else str(row["reason"]),
            message=str(row.get("message") or ""),
            worst_margin=margins[worst] if worst is not None else None,
            worst_constraint=worst,
            sim_seconds=row.get("sim_seconds"),
        )

    def value(self, column: str):
        """The sort key of ``column`` (missing numbers sort last)."""
        v = getattr(self, column)
        if column in ("transfers", "worst_margin", "index"):
            return (v is None, v if v is not None else 0)
        return (False, v)


class CampaignIndex:
    """The runs of one campaign directory (see the module docstring)."""

    def __init__(self, directory: Path, rows: list[RunRow], skipped: list[str]):
        self.directory = directory
        self.rows = rows
        self.skipped = skipped
        """Lines that were not read (a torn last line), each as a sentence."""

    @classmethod
    def read(cls, directory: str | Path) -> "CampaignIndex":
        """Read ``directory/results.jsonl``; raises :class:`CampaignDirError` naming the bad line."""
        d = Path(directory)
        path = d / RESULTS
        if not d.is_dir():
            raise CampaignDirError(f"{d} is not a directory: give a campaign's --out directory")
        if not path.is_file():
            raise CampaignDirError(f"{d} holds no {RESULTS}: not a campaign directory (python -m core.campaign --out {d} ...)")
        data = path.read_bytes()
        lines = data.split(b"\n")
        skipped = []
        if lines and lines[-1] == b"":
            lines.pop()
        elif lines:  # no newline at the end: a campaign stopped mid-write; the campaign reruns that one
            skipped.append(f"{path} line {len(lines)}: torn (the campaign stopped while writing it), skipped")
            lines.pop()
        rows: dict[int, RunRow] = {}
        for n, line in enumerate(lines, 1):
            if not line.strip():
                continue
            try:
                row = json.loads(line)
                run = RunRow.from_row(row)
            except (json.JSONDecodeError, UnicodeDecodeError, KeyError, TypeError, ValueError, AttributeError):
                raise CampaignDirError(f"{path} line {n} is not a campaign row: fix or remove it") from None
            rows[run.index] = run
        return cls(d, [rows[i] for i in sorted(rows)], skipped)

    # ---- browsing ---------------------------------------------------------------------------------
    @property
    def reasons(self) -> dict[str, int]:
        """How many runs end with each reason, most frequent first (``success`` included)."""
        count: dict[str, int] = {}
        for r in self.rows:
            count[r.reason] = count.get(r.reason, 0) + 1
        return dict(sorted(count.items(), key=lambda kv: (-kv[1], kv[0])))

    def select(self, reason: str | None = None, sort: str = "index", descending: bool = False) -> list[RunRow]:
        """The rows with ``reason`` (None or ``all``: every row; :data:`FAILURES`: every run that did
        not succeed), sorted by column ``sort``."""
        if sort not in COLUMNS:
            raise ValueError(f"no column {sort!r}; sort by one of {', '.join(COLUMNS)}")
        if reason in (None, "all"):
            rows = list(self.rows)
        elif reason == FAILURES:
            rows = [r for r in self.rows if r.reason != SUCCESS]
        else:
            rows = [r for r in self.rows if r.reason == reason]
        return sorted(rows, key=lambda r: r.value(sort), reverse=descending)  # stable: ties stay by index

    def row(self, index: int) -> RunRow:
        for r in self.rows:
            if r.index == index:
                return r
        raise KeyError(f"run {index} is not in {self.directory / RESULTS}")

    def run_dir(self, index: int) -> Path:
        return self.directory / "runs" / str(int(index))

    def trace_of(self, index: int) -> Path | None:
        """The trace ``--only INDEX`` wrote, if there is one."""
        for name in TRACE_NAMES:
            p = self.run_dir(index) / name
            if p.is_file():
                return p
        return None

    def spec(self) -> CampaignSpec:
        """The campaign of ``campaign.json`` (what ``--only`` reruns a run of)."""
        path = self.directory / CAMPAIGN
        try:
            d = json.loads(path.read_text())
            d["shapes"] = tuple(d["shapes"])
            d["tasks"] = None if d.get("tasks") is None else tuple(d["tasks"])
            d["random"] = None if d.get("random") is None else RandomTasks(**d["random"])
            return CampaignSpec(**d)
        except FileNotFoundError:
            raise CampaignDirError(f"{path} is missing: this campaign cannot be rerun") from None
        except (OSError, json.JSONDecodeError, KeyError, TypeError) as e:
            raise CampaignDirError(f"{path} does not describe a campaign ({type(e).__name__}: {e})") from None

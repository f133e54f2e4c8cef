"""The campaign directory: ``campaign.json`` (the options, to resume) and ``results.jsonl`` (the rows).

Only the parent process writes ``results.jsonl``: each row is one ``os.write`` of a whole line
followed by an fsync, so an interrupted campaign (Ctrl-C, a killed parent) leaves whole lines, except
at worst a torn last line if the machine itself stops mid-write; :meth:`ResultsFile.load` drops such
a line (and truncates it away before appending), and that run is simply run again.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

RESULTS, CAMPAIGN = "results.jsonl", "campaign.json"


class CampaignDirError(ValueError):
    """The output directory cannot hold this campaign (other options, unreadable files)."""


def check_campaign(out: Path, identity: dict) -> None:
    """Record the campaign's options in ``out/campaign.json``, or check that a campaign already
    there has the same ones (a rerun resumes it; ``--runs`` may grow)."""
    path = out / CAMPAIGN
    if path.exists():
        try:
            old = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError) as e:
            raise CampaignDirError(f"{path} is unreadable ({e}): remove it or use another --out") from None
        diff = sorted(k for k in set(old) | set(identity) if old.get(k) != identity.get(k))
        if diff:
            raise CampaignDirError(
                f"{out} holds a campaign with other options ({', '.join(diff)} differ): rerun it with the "
                "same options to resume, or use another --out"
            )
        return
    out.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(identity, indent=1) + "\n")


class ResultsFile:
    """``results.jsonl``: rows by index, appended one whole line at a time."""

    def __init__(self, out: Path):
        self.path = out / RESULTS
        self.rows: dict[int, dict] = {}
        self._fd = None

    def load(self) -> dict[int, dict]:
        """The rows already recorded (a torn last line is dropped and cut off the file)."""
        if not self.path.exists():
            return self.rows
        data = self.path.read_bytes()
        lines = data.splitlines(keepends=True)
        if lines and not lines[-1].endswith(b"\n"):  # torn by a stop mid-write: run that one again
            with open(self.path, "r+b") as fh:
                fh.truncate(len(data) - len(lines.pop()))
        for n, line in enumerate(lines, 1):
            try:
                row = json.loads(line)
                self.rows[int(row["index"])] = row
            except (json.JSONDecodeError, KeyError, TypeError, ValueError):
                raise CampaignDirError(f"{self.path} line {n} is not a campaign row: fix or remove it") from None
        return self.rows

    def append(self, row: dict) -> None:
        """One ``os.write`` of the whole line (a signal can only arrive before or after it), then fsync."""
        if self._fd is None:
            self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        data = (json.dumps(row, sort_keys=True) + "\n").encode()
        while data:
            data = data[os.write(self._fd, data):]
        os.fsync(self._fd)
        self.rows[int(row["index"])] = row

    def close(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def ordered(self, runs: int | None = None) -> list[dict]:
        """Rows by index (those below ``runs`` only, when given)."""
        return [self.rows[i] for i in sorted(self.rows) if runs is None or i < runs]

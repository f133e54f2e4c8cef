"""What the page lets a person keep: each download is a file name and its bytes, built from the
studio's state by a small pure function, and sent to the tab whose button was pressed.

* the scene (**Save scene**): the TOML of :func:`core.scene.writer.to_toml`, readable by
  ``python -m core.plan --scene FILE`` and ``python -m studio --scene FILE``;
* the plan: the ``python -m core.plan --json`` object;
* the automaton: Spot's HOA text and the SVG the Automaton panel shows;
* the run: its trace (``core.execution.trace``, JSON lines) and the PNG figures of ``core.report`` (a zip).
"""

from __future__ import annotations

import io
import json
import re
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

from core.scene.writer import to_toml

SVG_HEADER = '<?xml version="1.0" encoding="UTF-8"?>\n'


class NothingToDownload(Exception):
    """The thing asked for does not exist yet; ``str()`` says what to do first."""


@dataclass(frozen=True)
class Download:
    filename: str
    content: bytes


def safe_stem(name: str) -> str:
    """A file-name stem from a scene name: letters, digits, ``-`` and ``_`` only."""
    stem = re.sub(r"[^A-Za-z0-9_-]+", "-", name or "").strip("-")
    return stem or "scene"


def scene_download(data: dict, name: str, base: str = "") -> Download:
    """The scene file of the page; ``base``, the file it was opened from, keeps its comments."""
    header = ("Scene saved by the taskrelax studio. Open it with\n"
              f"  python -m studio --scene {safe_stem(name)}.toml\n  python -m core.plan --scene {safe_stem(name)}.toml FORMULA")
    return Download(f"{safe_stem(name)}.toml", to_toml(data, header, base=base).encode())


def plan_download(result, stem: str) -> Download:
    if result is None:
        raise NothingToDownload("there is no plan yet: choose a task and press Plan")
    return Download(f"{stem}-plan.json", (json.dumps(result.to_json(), indent=2) + "\n").encode())


def hoa_download(automaton, stem: str) -> Download:
    if automaton is None:
        raise NothingToDownload("there is no automaton yet: choose a task and press Plan")
    return Download(f"{stem}-automaton.hoa", automaton.spot.to_str("hoa").encode() + b"\n")


def svg_download(svg: str | None, stem: str) -> Download:
    if not svg:
        raise NothingToDownload("there is no automaton drawing yet: choose a task and press Plan")
    return Download(f"{stem}-automaton.svg", (SVG_HEADER + svg + "\n").encode())


def _need_samples(trace) -> None:
    if trace is None or len(trace) == 0:
        raise NothingToDownload("there is no run yet: press Run or Step, then download its trace")


def trace_download(trace, stem: str) -> Download:
    _need_samples(trace)
    with tempfile.TemporaryDirectory() as d:
        path = trace.save(Path(d) / f"{stem}-trace.jsonl")
        return Download(path.name, path.read_bytes())


def report_download(trace, stem: str) -> Download:
    """The PNG figures of ``python -m core.report`` for the run so far, in one zip."""
    _need_samples(trace)
    from core.report import write_figures

    buf = io.BytesIO()
    with tempfile.TemporaryDirectory() as d, zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        for path in write_figures(trace, Path(d)):
            z.write(path, path.name)
    return Download(f"{stem}-report.zip", buf.getvalue())


def make(kind: str, result, svg: str | None, trace, stem: str) -> Download:
    """One Download button's file: ``kind`` is plan | hoa | svg | trace | report."""
    makers = {
        "plan": lambda: plan_download(result, stem),
        "hoa": lambda: hoa_download(result.automaton if result is not None else None, stem),
        "svg": lambda: svg_download(svg, stem),
        "trace": lambda: trace_download(trace, stem),
        "report": lambda: report_download(trace, stem),
    }
    if kind not in makers:
        raise NothingToDownload(f"unknown download {kind!r}; one of {', '.join(makers)}")
    return makers[kind]()

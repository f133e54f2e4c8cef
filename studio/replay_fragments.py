"""HTML fragments of the Replay tab: the status line, the action list and the campaign table.

Like :mod:`studio.fragments`: everything from a file is escaped (``add_html`` is raw innerHTML), and
each fragment carries a ``data-studio`` attribute the browser tests read
(``[data-studio=replay-status]`` with ``data-time`` and ``data-q``, ``[data-studio=replay-actions]``
with the current action ``.current``, ``[data-studio=campaign]`` with one ``tr[data-run]`` a run).
"""

from __future__ import annotations

import html
import math

from core.execution.timeline import Mark
from studio.fragments import BOX

MARK_ICONS = {"disturbance": "✋", "disturbance_skipped": "✋", "replan": "↻", "failure": "✖", "grasp": "▲", "place": "▼"}


def action_text(action: dict | None) -> str:
    """``relaxed hold meat @ heat``: an action of the trace's header in words (like ``ExecutedAction``)."""
    if not action:
        return "—"
    kind = str(action.get("kind", "?")).replace("_", " ")
    return f"{kind} {action.get('object', '')} @ {action.get('location', '')}".strip()


def status(kind: str, source: str, text: str, time: float | None = None, q=None, action: int | None = None) -> str:
    """The replay's one-line status; ``data-time``/``data-q``/``data-action`` hold what the stage shows."""
    colour = {"replay": "#1f6fd6", "error": "#c0281e", "idle": "#666", "rerun": "#b07800"}.get(kind, "#666")
    attrs = f' data-kind="{html.escape(kind)}"'
    if time is not None:
        attrs += f' data-time="{time:.4f}"'
    if q is not None:
        attrs += f' data-q="{",".join(f"{float(v):.6f}" for v in q)}"'
    if action is not None:
        attrs += f' data-action="{action}"'
    head = f'<b style="color:{colour}">{html.escape(source)}</b> ' if source else ""
    return f'<div data-studio="replay-status"{attrs} style="{BOX};border:1px solid {colour}">{head}{html.escape(text)}</div>'


def action_list(actions: list[dict], current: int | None, marks: list[Mark], failed: int | None) -> str:
    """The trace's actions, the one at the cursor highlighted; marks (person, replan, failure) beside their action."""
    by_action: dict[int, list[Mark]] = {}
    for m in marks:
        if m.action_index is not None and m.kind in ("disturbance", "disturbance_skipped", "replan", "failure"):
            by_action.setdefault(int(m.action_index), []).append(m)
    out = [f'<div data-studio="replay-actions" style="{BOX};background:#f6f8fa;border:1px solid #e1e4e8;max-height:240px;overflow-y:auto">']
    for i, a in enumerate(actions):
        if i == current:
            style, lead = "background:#ffd24d;font-weight:600", "▶ "
        elif current is not None and i < current:
            style, lead = "color:#1a7a1a", "✓ "
        else:
            style, lead = "color:#444", "&nbsp;&nbsp;"
        if i == failed:
            style += ";outline:1px solid #c0281e"
        cls = ' class="current"' if i == current else ""
        notes = "".join(f' <span title="{html.escape(m.text)}">{MARK_ICONS.get(m.kind, "•")}</span>' for m in by_action.get(i, ()))
        out.append(f'<div{cls} data-action="{i}" style="{style};padding:0 3px">{lead}{i + 1}. {html.escape(action_text(a))}{notes}</div>')
    out.append("</div>")
    return "".join(out)


def mark_label(m: Mark) -> str:
    return f"{m.time:7.2f} s {MARK_ICONS.get(m.kind, '•')} {m.text}"[:90]


PICK_RUN = (
    "const p=this.closest('[role=tabpanel]')||document;"
    "const lab=[...p.querySelectorAll('label')].find(l=>l.textContent.trim()==='Run index');"
    "const box=lab&&lab.closest('.mantine-Flex-root')?.querySelector('input');if(!box)return;"
    "Object.getOwnPropertyDescriptor(HTMLInputElement.prototype,'value').set.call(box,this.dataset.run);"
    "box.dispatchEvent(new Event('input',{bubbles:true}));"
    "setTimeout(()=>{const b=[...p.querySelectorAll('button')].find(b=>b.textContent.trim()==='Open run index');if(b)b.click();},150);"
)
"""A row's click: put its index into the Run index box (native setter and an input event, so the page's
own state sees it), then press Open run index."""


def _cell(v, column: str) -> str:
    if v is None:
        return "—"
    if column == "worst_margin":
        return f"{v * 1000:+.2f}"
    return html.escape(str(v))


HEADERS = {"index": "#", "formula": "formula", "shape": "shape", "transfers": "tr.", "reason": "reason",
           "worst_margin": "worst (mm|mrad)"}


def campaign_table(rows, sort: str, descending: bool, traced: set[int], total: int, shown_reason: str) -> str:
    """The campaign's runs; a click on a row opens its replay (a run without a trace is rerun first)."""
    click = html.escape(PICK_RUN, quote=True)
    arrow = "▼" if descending else "▲"
    head = "".join(f'<th data-col="{c}" style="text-align:left;padding:1px 3px">{h}{" " + arrow if c == sort else ""}</th>'
                   for c, h in HEADERS.items())
    body = []
    for r in rows:
        colour = "#1a7a1a" if r.reason == "success" else "#c0281e"
        trace = "●" if r.index in traced else "○"
        title = html.escape(f"{r.formula}\n{r.message}" + (f"\nworst: {r.worst_constraint}" if r.worst_constraint else ""), quote=True)
        formula = html.escape(r.formula if len(r.formula) <= 28 else r.formula[:27] + "…")
        margin = _cell(r.worst_margin, "worst_margin") if r.worst_margin is not None and math.isfinite(r.worst_margin) else "—"
        body.append(
            f'<tr data-run="{r.index}" data-reason="{html.escape(r.reason)}" title="{title}" onclick="{click}" '
            f'style="cursor:pointer;border-top:1px solid #eee"><td>{trace} {r.index}</td><td style="font-family:monospace">{formula}</td>'
            f"<td>{html.escape(r.shape)}</td><td>{_cell(r.transfers, 'transfers')}</td>"
            f'<td style="color:{colour}">{html.escape(r.reason)}</td><td style="text-align:right">{margin}</td></tr>')
    note = (f'<div style="color:#555">{len(rows)} of {total} runs ({html.escape(shown_reason)}); ● has a trace, ○ is rerun '
            "through --only when opened; click a run to replay it</div>")
    return (f'<div data-studio="campaign" style="{BOX};font-size:0.78em;max-height:320px;overflow:auto">{note}'
            f'<table style="border-collapse:collapse;width:100%"><thead><tr>{head}</tr></thead><tbody>{"".join(body)}</tbody></table></div>')

"""HTML fragments for the panels. Everything a user typed is escaped: ``add_html`` is raw innerHTML.

Each fragment carries a stable ``data-studio`` attribute so that browser tests and measurements can
find it (``[data-studio=plan]``, ``[data-studio=task-error]``, ``[data-studio=run-status]``).
"""

from __future__ import annotations

import html

from core.steps import ExecutedAction

PHASE_COLOURS = {
    "idle": "#666",
    "planning": "#1f6fd6",
    "ready": "#2a7a2a",
    "running": "#1f6fd6",
    "paused": "#b07800",
    "stepping": "#1f6fd6",
    "succeeded": "#1a8a1a",
    "failed": "#c0281e",
}

BOX = "font-size:0.85em;line-height:1.35;padding:6px 8px;border-radius:6px;margin:2px 0"


def task_error(formula: str, message: str, position: int | None, hint: str | None) -> str:
    """The inline error: the formula with the offending character marked, the message and the hint."""
    parts = [f'<div data-studio="task-error" style="{BOX};background:#fdecea;border:1px solid #f5c2bd;color:#8a1c12">']
    parts.append(f"<b>Cannot plan:</b> {html.escape(message)}")
    if position is not None and 0 <= position <= len(formula):
        before, at, after = formula[:position], formula[position : position + 1] or " ", formula[position + 1 :]
        parts.append(
            '<pre data-studio="error-position" style="white-space:pre-wrap;word-break:break-all;'
            'margin:4px 0;background:#fff;padding:4px;border-radius:4px;font-size:0.95em">'
            f"{html.escape(before)}<mark style=\"background:#ffb3ab;outline:1px solid #c0281e\">"
            f"{html.escape(at)}</mark>{html.escape(after)}</pre>"
            f'<div style="color:#555">at character {position + 1}</div>'
        )
    if hint:
        parts.append(f'<div style="color:#555;margin-top:3px"><i>Hint:</i> {html.escape(hint)}</div>')
    parts.append("</div>")
    return "".join(parts)


def notice(kind: str, text: str, studio_id: str = "notice") -> str:
    """A coloured one-paragraph message (kind: info|ok|warn|error)."""
    colours = {
        "info": ("#eef4fd", "#c5d9f5", "#1d4f91"),
        "ok": ("#e9f7ea", "#b9e2bc", "#1c5e20"),
        "warn": ("#fff6e0", "#f0d58a", "#6b4e00"),
        "error": ("#fdecea", "#f5c2bd", "#8a1c12"),
    }
    bg, border, fg = colours[kind]
    return f'<div data-studio="{studio_id}" data-kind="{kind}" style="{BOX};background:{bg};border:1px solid {border};color:{fg}">{html.escape(text)}</div>'


INSERT_PROPOSITION = (
    "const t=(this.closest('[role=tabpanel]')||document).querySelector('textarea');if(!t)return;"
    "const p=this.dataset.prop,a=t.selectionStart??t.value.length,b=t.selectionEnd??a;"
    "const v=t.value.slice(0,a)+p+t.value.slice(b);"
    "Object.getOwnPropertyDescriptor(HTMLTextAreaElement.prototype,'value').set.call(t,v);"
    "t.dispatchEvent(new Event('input',{bubbles:true}));t.focus();t.setSelectionRange(a+p.length,a+p.length);"
)
"""A proposition button's click: insert its ``data-prop`` at the formula box's cursor (through the
native setter and an input event, so the page's own state sees the change)."""


def propositions(scene_propositions) -> str:
    """The scene's propositions as buttons, one row per object; a click inserts one at the cursor."""
    by_object: dict[str, list[str]] = {}
    for p in scene_propositions:
        by_object.setdefault(p.split(".")[0], []).append(p)
    if not by_object:
        return '<div data-studio="propositions" style="font-size:0.85em;color:#666">The scene has no objects yet: add some in the Scene tab.</div>'
    click = html.escape(INSERT_PROPOSITION, quote=True)
    style = ("font:inherit;font-size:0.8em;font-family:monospace;padding:0 4px;margin:1px 2px 1px 0;border:1px solid #c5d9f5;"
             "border-radius:4px;background:#eef4fd;cursor:pointer")
    rows = "".join(
        "<div>" + "".join(f'<button type="button" data-prop="{html.escape(p)}" style="{style}" onclick="{click}">{html.escape(p)}</button>'
                          for p in ps) + "</div>"
        for ps in by_object.values()
    )
    return f'<div data-studio="propositions" style="line-height:1.5">{rows}</div>'


def plan_view(summary: str, actions: list[ExecutedAction], current: int | None, done_upto: int, stats: str,
              plan_id: int = 0, transfers: int | None = None, summary_lines: bool = False) -> str:
    """The plan: the transfers in words, then the action list with the current action highlighted.

    ``transfers`` is the plan's transfer count (default: one per summary line); with none, the
    summary is a sentence ("nothing to do: ..."), not a numbered transfer. ``summary_lines``: the
    summary is shown line by line as it is (a standing order's lasso: "then again and again:").
    """
    lines = [s for s in summary.splitlines() if s.strip()]
    n = len(lines) if transfers is None else transfers
    if summary_lines:
        body = ('<div data-studio="transfers" style="margin:3px 0 4px 0;white-space:pre-wrap">'
                f'{html.escape(chr(10).join(lines))}</div>')
    elif n:
        body = f'<ol data-studio="transfers" style="margin:3px 0 4px 18px;padding:0">{"".join(f"<li>{html.escape(s)}</li>" for s in lines)}</ol>'
    else:
        body = f'<div data-studio="transfers" style="margin:3px 0 4px 0">{html.escape(" ".join(lines))}</div>'

    out = [
        f'<div data-studio="plan" data-plan-id="{plan_id}" style="{BOX};background:#f6f8fa;border:1px solid #e1e4e8">',
        f'<div><b>Plan</b> ({n} transfer{"s" if n != 1 else ""}, {len(actions)} action{"s" if len(actions) != 1 else ""})</div>',
        body,
        f'<div style="color:#555">{html.escape(stats)}</div>',
        '<div data-studio="actions" style="max-height:220px;overflow-y:auto;margin-top:4px;border-top:1px solid #e1e4e8">',
    ]
    for i, a in enumerate(actions):
        if i == current:
            style, mark = "background:#ffd24d;font-weight:600", "▶ "
        elif i < done_upto:
            style, mark = "color:#1a7a1a", "✓ "
        else:
            style, mark = "color:#444", "&nbsp;&nbsp;"
        cls = ' class="current"' if i == current else ""
        out.append(f'<div{cls} data-action="{i}" style="{style};padding:0 3px">{mark}{i + 1}. {html.escape(str(a))}</div>')
    out.append("</div></div>")
    return "".join(out)


def cycle_counter(phase: str | None, done: int) -> str:
    """A standing order's counter: the lasso's part running now and the turns of its cycle done."""
    part = "the prefix (what comes first)" if phase == "prefix" else f"turn {done + 1} of the cycle"
    return (f'<div data-studio="cycles" data-cycles="{int(done)}" data-phase="{html.escape(str(phase))}" '
            f'style="{BOX};border:1px solid #1a9c5b">Standing order: <b>{int(done)}</b> turn{"s" if done != 1 else ""} '
            f'of the cycle done; now {html.escape(part)}</div>')


def run_status(phase: str, text: str, detail: str = "") -> str:
    colour = PHASE_COLOURS.get(phase, "#666")
    extra = f'<div style="color:#444;margin-top:2px">{html.escape(detail)}</div>' if detail else ""
    return (
        f'<div data-studio="run-status" data-phase="{html.escape(phase)}" style="{BOX};border:1px solid {colour}">'
        f'<b style="color:{colour}">{html.escape(phase.upper())}</b> {html.escape(text)}{extra}</div>'
    )

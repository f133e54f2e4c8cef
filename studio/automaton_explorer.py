"""The Automaton panel as an explorer (thesis §3.3.3): the drawing of :mod:`studio.automaton_view`
with a toolbar to enlarge it to the whole page, pan (drag) and zoom (wheel, + and −), the full label
of the edge under the pointer, and, for a clicked state, the list of its outgoing edges.

It all happens in the browser tab, so each tab explores on its own while the server redraws the
automaton as the run moves: the view state (enlarged, zoom, pan, selected state) lives in
``window.TRXA`` and survives a redraw. ``add_html`` is raw innerHTML, where scripts do not run but
event attributes do: a hidden ``<img>`` whose ``onerror`` installs the handlers once and restores
the view after each redraw. The script is this module's constant; every text in the drawing comes
escaped from the automaton (``html.escape``), never evaluated.
"""

from __future__ import annotations

import html

from studio.automaton_view import AutomatonGraph

SCRIPT = r"""
if (!window.TRXA) window.TRXA = (function () {
  const st = {big: false, k: 1, x: 0, y: 0, sel: null, drag: null};
  const clamp = k => Math.min(12, Math.max(0.2, k));
  function panel() { return document.querySelector('[data-studio=automaton]'); }
  function full() { return document.querySelector('[data-studio=automaton-full]'); }
  function apply(r) {
    if (!r) return;
    const c = r.querySelector('.trx-canvas');
    if (c) c.style.transform = 'translate(' + st.x + 'px,' + st.y + 'px) scale(' + st.k + ')';
    const z = r.querySelector('[data-trx=zoom]');
    if (z) z.textContent = Math.round(st.k * 100) + '%';
    r.querySelectorAll('[data-out-of]').forEach(d => { d.hidden = d.dataset.outOf !== st.sel; });
    r.querySelectorAll('g.state').forEach(g => g.classList.toggle('selected', g.dataset.state === st.sel));
    const none = r.querySelector('[data-trx=no-state]');
    if (none) none.hidden = st.sel !== null && !!r.querySelector('[data-out-of="' + st.sel + '"]');
  }
  function sync() {
    const p = panel();
    let f = full();
    if (st.big && p) {
      if (!f) {
        f = document.createElement('div');
        f.dataset.studio = 'automaton-full';
        f.className = 'trx';
        f.style.cssText = 'position:fixed;inset:0;z-index:2147483000;background:#fff;padding:8px 12px;display:flex;flex-direction:column;font-family:sans-serif';
        document.body.appendChild(f);
      }
      if (f.dataset.src !== p.dataset.rev) {
        f.innerHTML = p.innerHTML;
        f.dataset.src = p.dataset.rev;
        const v = f.querySelector('.trx-view');
        v.style.flex = '1 1 auto'; v.style.minHeight = '0';
        f.querySelector('.trx-canvas').style.height = '100%';
        const svg = f.querySelector('svg');
        if (svg) { svg.style.maxHeight = 'none'; svg.style.height = '100%'; }
        const info = f.querySelector('.trx-info');
        info.style.maxHeight = '24vh'; info.style.overflowY = 'auto'; info.style.flex = '0 0 auto';
        f.querySelector('[data-trx=enlarge]').textContent = '✕ Close';
        f.querySelector('[data-trx=enlarge]').setAttribute('aria-label', 'Close the enlarged automaton');
      }
      apply(f);
    } else if (f) {
      f.remove();
    }
    apply(p);
  }
  function root(e) { return e.currentTarget.closest('.trx'); }
  return {
    st: st,
    restore: function () { sync(); },
    toggle: function () { st.big = !st.big; st.k = 1; st.x = 0; st.y = 0; sync(); },
    zoom: function (e, f) { st.k = clamp(st.k * f); apply(root(e)); },
    fit: function (e) { st.k = 1; st.x = 0; st.y = 0; apply(root(e)); },
    wheel: function (e) {
      e.preventDefault();
      const r = root(e), box = e.currentTarget.getBoundingClientRect();
      const mx = e.clientX - box.left, my = e.clientY - box.top;
      const k = clamp(st.k * (e.deltaY < 0 ? 1.15 : 1 / 1.15));
      st.x = mx - (mx - st.x) * k / st.k; st.y = my - (my - st.y) * k / st.k; st.k = k;
      apply(r);
    },
    down: function (e) {
      if (e.button !== 0 || e.target.closest('g.state')) return;
      st.drag = [e.clientX - st.x, e.clientY - st.y];
      e.currentTarget.setPointerCapture(e.pointerId);
    },
    move: function (e) {
      if (!st.drag) return;
      st.x = e.clientX - st.drag[0]; st.y = e.clientY - st.drag[1];
      apply(root(e));
    },
    up: function () { st.drag = null; },
    hover: function (e) {
      const hit = e.target.closest('[data-hit]');
      const out = root(e).querySelector('[data-studio=edge-label]');
      if (out) out.textContent = hit ? hit.dataset.hit : 'hover an edge for its full label; click a state for its outgoing edges';
    },
    click: function (e) {
      const g = e.target.closest('g.state');
      if (!g) return;
      st.sel = g.dataset.state;
      apply(root(e));
    }
  };
})();
window.TRXA.restore();
"""

BUTTON = ("font:inherit;font-size:0.85em;padding:1px 7px;margin-right:4px;border:1px solid #bbb;border-radius:4px;"
          "background:#f6f8fa;cursor:pointer")


def out_edges(graph: AutomatonGraph) -> dict[int, list[tuple[int, str]]]:
    """Every state's outgoing edges (destination, label), one per automaton edge, in order."""
    out: dict[int, list[tuple[int, str]]] = {s: [] for s in graph.states}
    for s, d, label in graph.edges:
        out[s].append((d, label))
    return out


def explorer_html(svg: str, graph: AutomatonGraph, revision: int) -> str:
    """The panel's HTML: toolbar, the pannable drawing, the hovered edge, the clicked state's edges.

    ``revision`` changes with every drawing so that an enlarged view follows the redraws.
    """
    lists = []
    for s, edges in out_edges(graph).items():
        items = "".join(f"<li><code>{s} → {d}</code>: {html.escape(label)}</li>" for d, label in edges)
        lists.append(
            f'<div data-out-of="{s}" data-studio="state-edges" hidden><b>state {s}</b>: {len(edges)} outgoing '
            f'edge{"s" if len(edges) != 1 else ""}<ol style="margin:2px 0 0 18px;padding:0;max-height:30vh;overflow-y:auto">{items}</ol></div>'
        )
    on = lambda call: html.escape(call, quote=True)  # noqa: E731 - attribute text of a constant call
    return (
        f'<div data-studio="automaton" data-rev="{revision}" class="trx">'
        '<style>.trx g.state{cursor:pointer}.trx g.state.selected circle{stroke:#c0281e;stroke-width:3}'
        '.trx [data-hit]:hover{stroke:rgba(31,111,214,0.25)}</style>'
        '<div style="display:flex;align-items:center;flex-wrap:wrap;gap:2px;margin-bottom:3px">'
        f'<button data-trx="enlarge" aria-label="Enlarge the automaton" style="{BUTTON}" onclick="{on("TRXA.toggle()")}">⤢ Enlarge</button>'
        f'<button data-trx="zoom-in" style="{BUTTON}" onclick="{on("TRXA.zoom(event, 1.25)")}">+</button>'
        f'<button data-trx="zoom-out" style="{BUTTON}" onclick="{on("TRXA.zoom(event, 0.8)")}">−</button>'
        f'<button data-trx="fit" style="{BUTTON}" onclick="{on("TRXA.fit(event)")}">Fit</button>'
        '<span data-trx="zoom" style="font-size:0.8em;color:#555">100%</span></div>'
        '<div class="trx-view" style="overflow:hidden;position:relative;border:1px solid #eee;border-radius:4px;touch-action:none;cursor:grab"'
        f' onwheel="{on("TRXA.wheel(event)")}" onpointerdown="{on("TRXA.down(event)")}" onpointermove="{on("TRXA.move(event)")}"'
        f' onpointerup="{on("TRXA.up(event)")}" onmouseover="{on("TRXA.hover(event)")}" onclick="{on("TRXA.click(event)")}">'
        f'<div class="trx-canvas" style="transform-origin:0 0">{svg}</div></div>'
        '<div data-studio="edge-label" style="font-size:0.8em;color:#333;min-height:1.3em;margin-top:3px;word-break:break-word">'
        'hover an edge for its full label; click a state for its outgoing edges</div>'
        f'<div class="trx-info" style="font-size:0.8em;line-height:1.35">{"".join(lists)}'
        '<div data-trx="no-state" style="color:#777"></div></div>'
        f'<img alt="" src="data:image/gif;base64,AA==" style="display:none" onerror="{on(SCRIPT)}">'
        "</div>"
    )

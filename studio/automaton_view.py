"""Drawing the task automaton (thesis §3.3.3) as inline SVG, with a layered layout in pure Python.

Graphviz is not pip-installable, so the layout is a small Sugiyama-style one: states are put in
layers, ordered inside a layer by the barycentre of their neighbours (a few up/down sweeps), and
edges are drawn as quadratic curves with their labels.
The drawing highlights the current automaton state and the accepting run of the plan.

Layers are breadth-first distances from the initial state when that sends every edge down (the most
compact drawing), else longest paths once a depth-first search has dropped the back edges; a layer
wider than :data:`MAX_LAYER_WIDTH` wraps onto more rows.
"""

from __future__ import annotations

import html
import math
from collections import defaultdict, deque
from dataclasses import dataclass, field

NODE_RADIUS = 16.0
LAYER_GAP = 92.0
NODE_GAP = 170.0
MARGIN = 34.0
MAX_LABEL_CHARS = 30
MAX_LAYER_WIDTH = 5
"""States per row; a wider layer wraps (task 4's automaton has 28 states)."""
HIT_WIDTH = 10
"""Width (px of the drawing) of the invisible stroke over each edge that a pointer hovers."""
MAX_DRAWN_LABELS = 40
"""Above this many edges the labels move into hover tooltips only (task 4 has 218 edges)."""

COLOURS = {
    "node": "#ffffff",
    "node_stroke": "#444444",
    "current": "#ffd24d",
    "visited": "#cfe8ff",
    "edge": "#9a9a9a",
    "run_edge": "#1f6fd6",
    "cycle_edge": "#1a9c5b",
    "label": "#333333",
    "initial": "#444444",
}


@dataclass(frozen=True)
class AutomatonGraph:
    """What the drawing needs of an automaton: states, initial and goal states, labelled edges.

    Parallel edges between the same two states are merged, their labels joined with ``|``.
    """

    states: tuple[int, ...]
    initial: int
    accepting: frozenset[int]
    edges: tuple[tuple[int, int, str], ...]
    merged: dict = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        by_pair: dict[tuple[int, int], list[str]] = defaultdict(list)
        for s, d, label in self.edges:
            by_pair[(s, d)].append(label)
        self.merged.update({k: " | ".join(dict.fromkeys(v)) for k, v in by_pair.items()})


def graph_from_automaton(automaton) -> AutomatonGraph:
    """An :class:`AutomatonGraph` from a ``core.planning.ltl.Automaton`` (pruned or not, §7.2; double
    circles: its goal states) or a standing order's ``core.planning.omega.BuchiAutomaton`` (double
    circles: its accepting states, visited forever)."""
    edges = tuple((int(e.src), int(e.dst), str(e.label)) for e in automaton.edges)
    accepting = automaton.accepting if getattr(automaton, "kind", None) == "buchi" else automaton.goal
    return AutomatonGraph(
        tuple(int(s) for s in automaton.states), int(automaton.initial), frozenset(int(s) for s in accepting), edges
    )


def _layers(graph: AutomatonGraph, succ: dict[int, list[int]]) -> dict[int, int]:
    """Longest-path layer of each state over the edges left when a DFS from the initial state drops
    the back edges (cycles); states the initial state does not reach go below the rest."""
    order, state, back = [], {}, set()
    stack = [(graph.initial, iter(succ[graph.initial]))]
    state[graph.initial] = 1
    while stack:
        v, it = stack[-1]
        for w in it:
            if state.get(w) == 1:
                back.add((v, w))
            elif w not in state:
                state[w] = 1
                stack.append((w, iter(succ[w])))
                break
        else:
            state[v] = 2
            order.append(v)
            stack.pop()
    depth = {v: 0 for v in order}
    for v in reversed(order):  # reverse post-order is a topological order of the forward edges
        for w in succ[v]:
            if (v, w) not in back:
                depth[w] = max(depth[w], depth[v] + 1)
    last = max(depth.values(), default=0)
    for s in graph.states:
        depth.setdefault(s, last + 1)
    return depth


def _bfs_layers(graph: AutomatonGraph, succ: dict[int, list[int]]) -> dict[int, int]:
    """Breadth-first distance from the initial state (the most compact layering when it works)."""
    depth = {graph.initial: 0}
    queue = deque([graph.initial])
    while queue:
        v = queue.popleft()
        for w in succ[v]:
            if w not in depth:
                depth[w] = depth[v] + 1
                queue.append(w)
    last = max(depth.values(), default=0)
    for s in graph.states:
        depth.setdefault(s, last + 1)
    return depth


def layered_layout(graph: AutomatonGraph, sweeps: int = 4) -> dict[int, tuple[float, float]]:
    """Positions (x, y) of every state: layers top to bottom (BFS, or longest path), at most
    :data:`MAX_LAYER_WIDTH` states per row (a wider layer wraps onto several rows)."""
    succ: dict[int, list[int]] = defaultdict(list)
    pred: dict[int, list[int]] = defaultdict(list)
    for s, d in graph.merged:
        if s != d:
            succ[s].append(d)
            pred[d].append(s)
    depth = _bfs_layers(graph, succ)
    if any(depth[d] <= depth[s] for s in succ for d in succ[s]):  # BFS would draw an edge sideways or up
        depth = _layers(graph, succ)
    layers: dict[int, list[int]] = defaultdict(list)
    for s in graph.states:
        layers[depth[s]].append(s)
    order = {s: i for layer in layers.values() for i, s in enumerate(layer)}

    def barycentre(s: int, neighbours: dict[int, list[int]]) -> float:
        ns = [order[n] for n in neighbours[s] if n in order]
        return sum(ns) / len(ns) if ns else order[s]

    keys = sorted(layers)
    for sweep in range(sweeps):
        down = sweep % 2 == 0
        for k in keys[1:] if down else keys[-2::-1]:
            neighbours = pred if down else succ
            layers[k].sort(key=lambda s: (barycentre(s, neighbours), s))
            order.update({s: i for i, s in enumerate(layers[k])})

    rows = [layer[i : i + MAX_LAYER_WIDTH] for k in keys for layer in [layers[k]] for i in range(0, len(layer), MAX_LAYER_WIDTH)]
    width = max(len(r) for r in rows)
    pos = {}
    for y, row in enumerate(rows):
        offset = (width - len(row)) * NODE_GAP / 2
        for i, s in enumerate(row):
            pos[s] = (MARGIN + 70.0 + NODE_RADIUS + offset + i * NODE_GAP, MARGIN + NODE_RADIUS + y * LAYER_GAP)
    return pos


def _short(label: str) -> str:
    return label if len(label) <= MAX_LABEL_CHARS else label[: MAX_LABEL_CHARS - 1] + "…"


def _edge_path(p: tuple[float, float], q: tuple[float, float], bend: float) -> tuple[str, tuple[float, float]]:
    """SVG path of a curve from circle p to circle q bent sideways by ``bend``; and its midpoint."""
    (x1, y1), (x2, y2) = p, q
    dx, dy = x2 - x1, y2 - y1
    dist = math.hypot(dx, dy) or 1.0
    nx, ny = -dy / dist, dx / dist
    cx, cy = (x1 + x2) / 2 + nx * bend, (y1 + y2) / 2 + ny * bend
    # Start and end on the circles, heading towards the control point.
    def on_circle(x, y, tx, ty):
        ux, uy = tx - x, ty - y
        n = math.hypot(ux, uy) or 1.0
        return x + ux / n * NODE_RADIUS, y + uy / n * NODE_RADIUS

    sx, sy = on_circle(x1, y1, cx, cy)
    ex, ey = on_circle(x2, y2, cx, cy)
    mid = (0.25 * sx + 0.5 * cx + 0.25 * ex, 0.25 * sy + 0.5 * cy + 0.25 * ey)
    return f"M{sx:.1f},{sy:.1f} Q{cx:.1f},{cy:.1f} {ex:.1f},{ey:.1f}", mid


def _curve_point(p, q, bend: float, t: float) -> tuple[float, float]:
    (x1, y1), (x2, y2) = p, q
    dist = math.hypot(x2 - x1, y2 - y1) or 1.0
    cx = (x1 + x2) / 2 - (y2 - y1) / dist * bend
    cy = (y1 + y2) / 2 + (x2 - x1) / dist * bend
    u = 1.0 - t
    return u * u * x1 + 2 * u * t * cx + t * t * x2, u * u * y1 + 2 * u * t * cy + t * t * y2


def _clear_bend(p, q, base: float, others: list[tuple[float, float]]) -> float:
    """The smallest extra bend (tried both ways) for which the curve from p to q passes no other
    state closer than a node radius and a half: long edges skip round the rows they cross."""
    clearance = NODE_RADIUS * 1.5
    for extra in (0.0, 35.0, -35.0, 70.0, -70.0, 105.0, -105.0, 140.0, -140.0):
        bend = base + extra
        pts = [_curve_point(p, q, bend, t / 16) for t in range(2, 15)]
        if all(math.hypot(x - ox, y - oy) >= clearance for x, y in pts for ox, oy in others):
            return bend
    return base


def _label_spot(p, q, bend: float, text: str, nodes: list[tuple[float, float]]):
    """A point along the curve where a label of ``text`` (9 px type) covers no state, or None."""
    half_w, half_h = 2.5 * len(text), 6.0
    for t in (0.5, 0.38, 0.62, 0.28, 0.72):
        x, y = _curve_point(p, q, bend, t)
        if all(abs(x - ox) > half_w + NODE_RADIUS or abs(y - 3 - oy) > half_h + NODE_RADIUS for ox, oy in nodes):
            return x, y
    return None


def _loop_path(p: tuple[float, float]) -> tuple[str, tuple[float, float]]:
    x, y = p
    r = NODE_RADIUS
    return (
        f"M{x + r * 0.8:.1f},{y - r * 0.6:.1f} C{x + r * 3.2:.1f},{y - r * 1.8:.1f} "
        f"{x + r * 3.2:.1f},{y + r * 1.8:.1f} {x + r * 0.8:.1f},{y + r * 0.6:.1f}",
        (x + r * 2.6, y + 3.0),
    )


def automaton_svg(
    graph: AutomatonGraph,
    current: int | None = None,
    run: tuple[int, ...] = (),
    title: str = "",
    cycle: tuple[int, ...] = (),
) -> str:
    """Inline SVG of ``graph``; ``current`` is filled, the edges along ``run`` are drawn in blue, those
    of a standing order's accepting ``cycle`` (states in order, the last followed by the first) in
    green (class ``edge cycle``).

    Initial state: an incoming arrow; goal states (a good prefix ends there): a double circle (thesis Fig. 3.4 style).
    Every edge has a ``<title>`` with its full label (hover tooltip).
    """
    pos = layered_layout(graph)
    cycle_edges = {(a, b) for a, b in zip(cycle, cycle[1:] + cycle[:1])}
    run_edges = {(a, b) for a, b in zip(run, run[1:])} | cycle_edges
    visited = set(run) | set(cycle)
    xs = [x for x, _ in pos.values()]
    ys = [y for _, y in pos.values()]
    w = max(xs) + NODE_RADIUS + MARGIN + 150
    h = max(ys) + NODE_RADIUS + MARGIN
    many = len(graph.merged) > MAX_DRAWN_LABELS
    out = [
        f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {w:.0f} {h:.0f}" width="100%" '
        f'style="max-height:70vh;font-family:sans-serif" data-states="{len(graph.states)}" '
        f'data-edges="{len(graph.edges)}" role="img" aria-label="task automaton">',
        "<defs>",
        *(
            f'<marker id="arrow-{name}" viewBox="0 0 10 10" refX="9" refY="5" markerWidth="8" '
            f'markerHeight="8" markerUnits="userSpaceOnUse" orient="auto-start-reverse"><path d="M0,0 L10,5 L0,10 z" fill="{COLOURS[name]}"/></marker>'
            for name in ("edge", "run_edge", "cycle_edge", "initial")
        ),
        "</defs>",
    ]
    if title:
        out.append(f'<text x="6" y="14" font-size="11" fill="#555">{html.escape(title)}</text>')
    labels, hits = [], []
    for (s, d), label in sorted(graph.merged.items(), key=lambda kv: (kv[0] in run_edges, kv[0])):
        on_run = (s, d) in run_edges
        if s == d:
            path, mid = _loop_path(pos[s])
        else:
            back = pos[d][1] <= pos[s][1]
            both = (d, s) in graph.merged
            bend = 0.0
            if back or both:
                bend = 22.0 if s < d else -22.0
            if pos[d][1] == pos[s][1]:
                bend += 28.0 if s < d else -28.0
            others = [xy for v, xy in pos.items() if v not in (s, d)]
            bend = _clear_bend(pos[s], pos[d], bend, others)
            path, mid = _edge_path(pos[s], pos[d], bend)
            mid = _label_spot(pos[s], pos[d], bend, _short(label), [xy for v, xy in pos.items()]) or mid
        kind = "cycle_edge" if (s, d) in cycle_edges else "run_edge" if on_run else "edge"
        colour, marker = COLOURS[kind], kind
        width = 2.6 if on_run else 1.2
        cls = "edge cycle" if kind == "cycle_edge" else "edge run" if on_run else "edge"
        out.append(
            f'<path class="{cls}" d="{path}" fill="none" stroke="{colour}" stroke-width="{width}" '
            f'marker-end="url(#arrow-{marker})"><title>{s} → {d}: {html.escape(label)}</title></path>'
        )
        hits.append(f'<path d="{path}" fill="none" stroke="transparent" stroke-width="{HIT_WIDTH}" '
                    f'data-hit="{s} → {d}: {html.escape(label)}"/>')
        if not many or on_run:
            anchor = "start" if s == d else "middle"
            labels.append(
                f'<text x="{mid[0]:.1f}" y="{mid[1]:.1f}" font-size="9" text-anchor="{anchor}" '
                f'fill="{colour if on_run else COLOURS["label"]}" paint-order="stroke" '
                f'stroke="#fff" stroke-width="3">{html.escape(_short(label))}<title>{html.escape(label)}</title></text>'
            )
    out.extend(hits)  # over the edges, under the states: hovering near an edge finds it (studio.automaton_explorer)
    ix, iy = pos[graph.initial]
    out.append(
        f'<path d="M{ix - NODE_RADIUS - 22:.1f},{iy:.1f} L{ix - NODE_RADIUS - 1:.1f},{iy:.1f}" '
        f'stroke="{COLOURS["initial"]}" stroke-width="1.5" marker-end="url(#arrow-initial)"/>'
    )
    for s in graph.states:
        x, y = pos[s]
        fill = COLOURS["current"] if s == current else COLOURS["visited"] if s in visited else COLOURS["node"]
        cls = "state" + (" current" if s == current else "") + (" accepting" if s in graph.accepting else "")
        out.append(f'<g class="{cls}" data-state="{s}">')
        out.append(
            f'<circle cx="{x:.1f}" cy="{y:.1f}" r="{NODE_RADIUS}" fill="{fill}" stroke="{COLOURS["node_stroke"]}" stroke-width="1.4"/>'
        )
        if s in graph.accepting:
            out.append(
                f'<circle cx="{x:.1f}" cy="{y:.1f}" r="{NODE_RADIUS - 4}" fill="none" stroke="{COLOURS["node_stroke"]}" stroke-width="1.2"/>'
            )
        out.append(f'<text x="{x:.1f}" y="{y + 4:.1f}" font-size="12" text-anchor="middle">{s}</text></g>')
    out.extend(labels)
    out.append("</svg>")
    return "".join(out)

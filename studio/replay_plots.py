"""The replay's plots, with a time cursor: the line-cone angle over the whole run, and the signed
distances of the constraint families of the action at the cursor (like the live plots and the
thesis's Figs. 6.5-6.9, one action at a time: an action keeps one set of constraints, Table 4.1).

A ghost trace (:class:`studio.replay.Ghost`) adds its curves, dashed, on the same clock: its
line-cone angle over the whole run, and the families it has active throughout the window. The
cursor is a vertical line at the time shown: a series on a scale of its own, fixed to [0, 1], that
sits below the plot (clipped) except for one vertical stroke, three points at the cursor's time
(uPlot has no cursor to set from the server, and cannot range series holding NaN, so every series
here is a real sample; where a family is inactive inside the window, e.g. after a failure, it holds
its nearest active sample).
"""

from __future__ import annotations

import math

import numpy as np
import viser

from core.execution.timeline import Timeline
from studio.plots import FAMILY_COLOURS

RUN_POINTS = 800
ACTION_POINTS = 500
CURSOR = {"label": "now", "stroke": "#111", "width": 1.5, "scale": "cursor"}
SCALES = {"x": {"time": False, "auto": True}, "y": {"auto": True}, "cursor": {"auto": False, "range": [0.0, 1.0]}}
GHOST_DASH = [6, 4]


def family_of(label: str, planes) -> str | None:
    """The plotted family of a recorded constraint label (Table 6.2), None for none."""
    if label in planes:
        return "planes"
    if label.startswith(("cylinder:", "guard:")):
        return "objects"
    if label == "robot_axis":
        return "z-cylinder"
    if label.startswith("line"):
        return "centre line"
    if label.startswith(("square", "point_cone", "free")):
        return "region"
    return None


def family_columns(tl: Timeline, idx: np.ndarray) -> dict[str, np.ndarray]:
    """Per family, the minimum signed distance over its constraints at the samples ``idx`` (NaN: inactive)."""
    planes = set((tl.meta.get("planes") or {}))
    out: dict[str, np.ndarray] = {}
    for label in tl.labels:
        fam = family_of(label, planes)
        if fam is None:
            continue
        col = tl.arrays[f"d:{label}"][idx]
        out[fam] = np.fmin(out[fam], col) if fam in out else col.copy()
    return out


def filled(col: np.ndarray) -> np.ndarray | None:
    """``col`` with each NaN (a sample where the family is inactive) taken from the nearest active
    sample; None when it is never active."""
    ok = np.isfinite(col)
    if not ok.any():
        return None
    if ok.all():
        return col
    i = np.arange(len(col))
    return np.interp(i, i[ok], col[ok])


def active_span(tl: Timeline, index: int) -> tuple[float, float]:
    """The first and last time of action ``index`` with a constraint active (a failed action's last
    samples, after the failure, hold none)."""
    lo, hi = tl.trace.action_span(index)
    if hi <= lo:
        return (math.nan, math.nan)
    active = np.zeros(hi - lo, dtype=bool)
    for label in tl.labels:
        active |= np.isfinite(tl.arrays[f"d:{label}"][lo:hi])
    if not active.any():
        return (math.nan, math.nan)
    k = np.flatnonzero(active)
    return float(tl.times[lo + k[0]]), float(tl.times[lo + k[-1]])


def with_cursor(x: np.ndarray, ys: list[np.ndarray], t: float) -> tuple:
    """``(x, *ys, cursor)`` with three points at time ``t`` (the cursor's stroke) inserted in order."""
    k = int(np.searchsorted(x, t))
    hold = max(k - 1, 0)
    xs = np.insert(x, k, [t, t, t])
    out = [xs]
    for y in ys:
        out.append(np.insert(y, k, [y[hold]] * 3))
    cursor = np.full(len(xs), -1.0)
    cursor[k + 1] = 2.0
    out.append(cursor)
    return tuple(out)


class ReplayPlots:
    """Two uPlot charts in ``container`` (the Plots tab), rebuilt per action, the cursor moved per frame."""

    def __init__(self, gui: viser.GuiApi, container):
        self.gui = gui
        self.container = container
        self.caption = None
        self.run_plot = None
        self.action_plot = None
        self._run = None
        self._action: tuple | None = None
        self._window = None

    def clear(self) -> None:
        for h in (self.caption, self.run_plot, self.action_plot):
            if h is not None:
                h.remove()
        self.caption = self.run_plot = self.action_plot = None
        self._run = self._action = self._window = None

    def show(self, timeline: Timeline, ghost: Timeline | None, t: float, action_index: int | None, title: str) -> None:
        """Draw (or move the cursor of) the plots for time ``t``."""
        if self._run is None or self._run[0] is not timeline or self._run[1] is not ghost:
            self._build_run(timeline, ghost)
        key = (id(timeline), id(ghost), action_index)
        if key != self._action:
            self._action = key
            self._build_action(timeline, ghost, action_index, title)
        _, _, x, ys = self._run
        self.run_plot.data = with_cursor(x, ys, t)
        if self.action_plot is not None and self._window is not None:
            x, ys = self._window
            self.action_plot.data = with_cursor(x, ys, min(max(t, x[0]), x[-1]))

    def _build_run(self, tl: Timeline, ghost: Timeline | None) -> None:
        self.clear()
        end = max(tl.end, ghost.end if ghost is not None else -math.inf)
        x = np.linspace(tl.start, end, RUN_POINTS)
        limit = math.degrees(float(tl.meta.get("cone_limit", 0.1)))
        ys = [np.degrees(tl.arrays["cone_angle"][np.searchsorted(tl.times, x, side="right") - 1]), np.full(len(x), limit)]
        series = [{"label": "angle", "stroke": "#d62728", "width": 1.5}, {"label": "limit", "stroke": "#7f7f7f", "width": 1}]
        if ghost is not None:
            gi = np.clip(np.searchsorted(ghost.times, x, side="right") - 1, 0, len(ghost.times) - 1)
            ys.append(np.degrees(ghost.arrays["cone_angle"][gi]))
            series.append({"label": "ghost angle", "stroke": "#ff9896", "width": 1.5, "dash": GHOST_DASH})
        with self.container:
            self.caption = self.gui.add_markdown("**Replay**", order=0)
            self.run_plot = self.gui.add_uplot(
                data=with_cursor(x, ys, tl.start), series=({"label": "t [s]"}, *series, CURSOR), title="Line-cone angle over the run [deg]",
                scales=SCALES, axes=({"label": "simulated time [s]"}, {"label": "angle [deg]"}), aspect=1.6, order=1)
        self._run = (tl, ghost, x, ys)

    def _build_action(self, tl: Timeline, ghost: Timeline | None, action_index: int | None, title: str) -> None:
        if self.action_plot is not None:
            self.action_plot.remove()
            self.action_plot = None
        self._window = None
        self.caption.content = f"**{title}**"
        if action_index is None:
            return
        t0, t1 = active_span(tl, action_index)
        if not (math.isfinite(t0) and t1 > t0):
            return  # a gripper action: no constraint is active
        x = np.linspace(t0, t1, min(ACTION_POINTS, int(round((t1 - t0) / 0.005)) + 1))
        idx = np.searchsorted(tl.times, x, side="right") - 1
        cols = {f: c for f, c in ((f, filled(c)) for f, c in family_columns(tl, idx).items()) if c is not None}
        if not cols:
            return
        series = [{"label": f, "stroke": FAMILY_COLOURS[f], "width": 1.5} for f in FAMILY_COLOURS if f in cols]
        ys = [cols[f] for f in FAMILY_COLOURS if f in cols]
        if ghost is not None:
            gi = np.clip(np.searchsorted(ghost.times, x, side="right") - 1, 0, len(ghost.times) - 1)
            for f, c in family_columns(ghost, gi).items():
                c = filled(c)
                if f in cols and c is not None:
                    series.append({"label": f"ghost {f}", "stroke": FAMILY_COLOURS[f], "width": 1.2, "dash": GHOST_DASH})
                    ys.append(c)
        with self.container:
            self.action_plot = self.gui.add_uplot(
                data=with_cursor(x, ys, t0), series=({"label": "t [s]"}, *series, CURSOR), title="Signed distances of this action [m]",
                scales=SCALES, axes=({"label": "simulated time [s]"}, {"label": "distance [m]"}), aspect=1.6, order=2)
        self._window = (x, ys)

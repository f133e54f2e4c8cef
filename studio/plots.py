"""Live plots (uPlot, ``add_uplot``) of the current action: signed distances, line-cone angle, task error.

The plots show one action at a time, like the thesis's Figs. 6.5-6.9 and 6.19-6.27 show one
snapshot: when a new motion action starts they are rebuilt with a series for each constraint family
that action uses (Table 4.1), so every plotted value is a real sample -- uPlot cannot draw or
auto-range series holding NaN, which is what a fixed set of series would need for the constraints an
action does not use. Gripper actions (grasp, place) leave the last plots in view.
"""

from __future__ import annotations

import math

import numpy as np
import viser

PLOT_WINDOW = 2000
"""Samples kept per action."""

FAMILY_COLOURS = {
    "planes": "#1f77b4",
    "objects": "#ff7f0e",
    "z-cylinder": "#2ca02c",
    "centre line": "#9467bd",
    "region": "#d62728",
}
FAMILY_OF_CLASS = {
    "ObjectCylinders": "objects",
    "RobotAxisCylinder": "z-cylinder",
    "CentreLine": "centre line",
    "PointCone": "region",
}


def family_minima(constraints) -> dict[str, float]:
    """Minimum signed distance per family over the active constraints (Table 6.2).

    Environment planes (eq. 4.8), object cylinders (eqs. 4.9-4.10), the robot z-axis cylinder
    (eq. 4.11), the centre line (eq. 4.12, distance to the line) and the region of interest (pyramid
    side planes, eq. 5.17, or point-cone, eq. 4.23). The line-cone has its own plot (an angle).
    """
    out: dict[str, float] = {}
    for c in constraints:
        kind = type(c).__name__
        if kind == "PlaneKeepOut":
            fam = "region" if any(label.startswith("square") for label in c.labels) else "planes"
        else:
            fam = FAMILY_OF_CLASS.get(kind)
        if fam is not None and len(c.values):
            out[fam] = min(out.get(fam, math.inf), float(np.min(c.values)))
    return out


def _axes(y_label: str) -> tuple:
    return ({"label": "simulated time [s]"}, {"label": y_label})


SCALES = {"x": {"time": False, "auto": True}, "y": {"auto": True}}


class LivePlots:
    """The three plots inside ``container`` (a tab), rebuilt per action."""

    def __init__(self, gui: viser.GuiApi, container):
        self.gui = gui
        self.container = container
        self.action: int | None = None
        self.rows: dict[str, list[float]] = {}
        self.families: tuple[str, ...] = ()
        self.cone = False
        with container:
            self.caption = gui.add_markdown("*Run a plan: the plots follow the current action.*", order=0)
        self.handles: dict[str, viser.GuiUplotHandle | None] = {"distances": None, "cone": None, "error": None}

    def _add(self, key: str, title: str, series: list[tuple[str, str]], y_label: str, order: float, data) -> None:
        old = self.handles.get(key)
        if old is not None:
            old.remove()
        with self.container:
            self.handles[key] = self.gui.add_uplot(
                data=data,
                series=({"label": "t [s]"}, *[{"label": n, "stroke": c, "width": 1.5} for n, c in series]),
                title=title, scales=SCALES, axes=_axes(y_label), aspect=1.6, order=order,
            )

    def _rebuild(self, snap, title: str) -> None:
        for key in ("distances", "cone", "error"):
            if self.handles[key] is not None:
                self.handles[key].remove()
                self.handles[key] = None
        self.caption.content = f"**{title}**"
        self.rows = {"t": [], "error": [], "angle": [], "limit": [], **{f: [] for f in self.families}}

    def update(self, snap, action_title: str) -> None:
        """Add the sample of ``snap``; rebuild when a new motion action has started."""
        if not snap.constraints or snap.task_error is None:
            return  # gripper action or between actions: keep the last plots
        if snap.action_index != self.action:
            self.action = snap.action_index
            self.families = tuple(f for f in FAMILY_COLOURS if f in family_minima(snap.constraints))
            self.cone = snap.line_cone_angle is not None
            self._rebuild(snap, action_title)
        r = self.rows
        if r["t"] and r["t"][-1] >= snap.time:
            return
        fam = family_minima(snap.constraints)
        r["t"].append(snap.time)
        r["error"].append(float(snap.task_error))
        for f in self.families:
            r[f].append(fam.get(f, math.nan))
        if self.cone:
            r["angle"].append(math.degrees(snap.line_cone_angle or 0.0))
            r["limit"].append(math.degrees(snap.line_cone_limit or 0.0))
        for v in r.values():
            del v[:-PLOT_WINDOW]
        if len(r["t"]) < 2:
            return
        t = np.asarray(r["t"])
        self._set("distances", "Signed distances [m]", [(f, FAMILY_COLOURS[f]) for f in self.families], "distance [m]", 1,
                  (t, *[np.asarray(r[f]) for f in self.families]))
        if self.cone:
            self._set("cone", "Line-cone angle [deg]", [("angle", "#d62728"), ("limit", "#7f7f7f")], "angle [deg]", 2,
                      (t, np.asarray(r["angle"]), np.asarray(r["limit"])))
        self._set("error", "Task error", [("‖e‖", "#1f77b4")], "error", 3, (t, np.asarray(r["error"])))

    def _set(self, key, title, series, y_label, order, data) -> None:
        if not series:
            return
        h = self.handles[key]
        if h is None:
            self._add(key, title, series, y_label, order, data)
        else:
            h.data = data

    def clear(self) -> None:
        for key, h in self.handles.items():
            if h is not None:
                h.remove()
                self.handles[key] = None
        self.action = None
        self.caption.content = "*Run a plan: the plots follow the current action.*"

"""Command line: figures of an execution trace, like the thesis's Figs. 6.4-6.27.

    python -m core.report TRACE --out DIR [--action INDEX]

Writes PNG files (matplotlib, Agg backend) into ``DIR``:

* ``path_<k>_<object>_<location>.png`` per relaxed hold ``k``: the end-effector path inside the
  region of interest (inverted pyramid trunk, eq. 5.17, or inverted cone trunk, eq. 5.18) in two
  lateral views (Figs. 6.4, 6.10, 6.16, 6.17);
* ``planes.png``: signed distances to the table and the walls (Figs. 6.5, 6.11, 6.18, 6.23);
* ``objects.png``: signed distances to the object cylinders (Figs. 6.6, 6.12, 6.19, 6.24);
* ``robot_axis.png``: signed distance to the robot z-axis cylinder (Figs. 6.7, 6.13, 6.20, 6.25);
* ``line_cone.png``: the approach axis' angle to the vertical against its limit (Figs. 6.8, 6.14, 6.21, 6.26);
* ``joints.png``: the joint angles against their limits (Figs. 6.9, 6.15, 6.22, 6.27);
* ``region.png``: signed distances to the target region's planes or point-cone.

Grasp and place instants are dotted black lines. ``--action INDEX`` restricts the time plots to one
action (0-based, as in the trace's action list), like the task-1 snapshots of Figs. 6.5-6.9.
Exit status: 0 on success, 2 on a missing or unreadable trace or a bad option.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from core.cli import EXIT_BAD_INPUT, EXIT_OK, Parser
from core.execution.trace import Trace, TraceError  # noqa: E402

PLANE_NAMES = {"table": "table top", "right_wall": "r. wall", "front_wall": "f. wall"}




def build_parser() -> argparse.ArgumentParser:
    p = Parser(prog="python -m core.report", description="PNG figures (like thesis Figs. 6.4-6.27) from an execution trace.")
    p.add_argument("trace", metavar="TRACE", help="a trace written by `python -m core.run --trace FILE` (.npz or .jsonl)")
    p.add_argument("--out", required=True, metavar="DIR", help="directory for the PNG files (created if missing)")
    p.add_argument("--action", type=int, default=None, metavar="INDEX", help="restrict the time plots to one action (0-based)")
    return p


# ---- helpers ------------------------------------------------------------------------------------------


def _window(trace: Trace, action: int | None) -> slice:
    if action is None:
        return slice(0, len(trace.arrays["time"]))
    start, stop = trace.action_span(action)
    return slice(start, stop)


def _events(trace: Trace, ax, t0: float, t1: float) -> None:
    """Dotted black lines at the grasp and place instants (as in Figs. 6.18-6.27)."""
    for ev in trace.events:
        if ev["kind"] in ("grasp", "place") and t0 <= ev["time"] <= t1:
            ax.axvline(ev["time"], color="black", linestyle=":", linewidth=1.0)


def _title(trace: Trace, what: str, action: int | None) -> str:
    shape = "plane constraints" if trace.meta.get("region_shape") == "square" else "point-cone constraint"
    if action is not None:
        a = trace.meta["actions"][action]
        return f"{what}\n{a['kind'].replace('_', ' ')} {a['object']} @ {a['location']} ({shape})"
    return f"{what} ({shape})"


def _time_plot(trace: Trace, labels: list[str], names: dict, path: Path, what: str, action: int | None,
               ylabel: str = "signed distance (m)", limit: float | None = None, limit_label: str = "") -> Path | None:
    a = trace.arrays
    w = _window(trace, action)
    t = a["time"][w]
    present = [lab for lab in labels if f"d:{lab}" in a and np.any(np.isfinite(a[f"d:{lab}"][w]))]
    if not present or len(t) == 0:
        return None
    fig, ax = plt.subplots(figsize=(7.5, 4.0))
    for lab in present:
        ax.plot(t, a[f"d:{lab}"][w], label=names.get(lab, lab), linewidth=1.2)
    ax.axhline(0.0, color="grey", linewidth=0.8)
    if limit is not None:
        ax.axhline(limit, color="red", linestyle="--", linewidth=1.0, label=limit_label)
    _events(trace, ax, t[0], t[-1])
    ax.set_xlabel("time (s)")
    ax.set_ylabel(ylabel)
    ax.set_title(_title(trace, what, action), fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


# ---- figures --------------------------------------------------------------------------------------------


def path_figures(trace: Trace, out: Path, only: int | None = None) -> list[Path]:
    """End-effector path in the region of interest, two lateral views, per relaxed hold (Fig. 6.4);
    ``only``: just the relaxed hold with that action index."""
    a = trace.arrays
    actions = trace.meta["actions"]
    rois = {ev["action_index"]: ev for ev in trace.events  # relaxed holds only (level "all" relaxes more steps)
            if ev["kind"] == "region_of_interest" and actions[ev["action_index"]]["kind"] == "relaxed_hold"}
    written = []
    for k, (index, roi) in enumerate(sorted(rois.items())):
        if only is not None and index != only:
            continue
        start, stop = trace.action_span(index)
        if stop - start < 2:
            continue
        p = a["ee_position"][start:stop]
        act = actions[index]
        c = np.array(roi["center"])
        plane = roi["plane_offset"]
        top = max(float(p[:, 2].max()), plane + 0.05) + 0.02
        heights = np.linspace(plane, top, 50)
        h = heights - plane
        if roi["shape"] == "square":
            half = roi["side"] / 2 + roi["slope"] * (h - roi["anchor"])
            target = roi["side"] / 2
            kind = "inverted pyramid trunk (eq. 5.17)"
        else:
            half = roi["radius"] + roi["tan_phi"] * (h - roi["anchor"])
            target = roi["radius"]
            kind = "inverted cone trunk (eq. 5.18)"
        valid = half >= 0
        fig, axes = plt.subplots(1, 2, figsize=(10, 4.6))
        for ax, dim, name in ((axes[0], 0, "x"), (axes[1], 1, "y")):
            ax.fill_betweenx(heights[valid], c[dim] - half[valid], c[dim] + half[valid], color="tab:blue", alpha=0.12,
                             label="region of interest")
            ax.plot(c[dim] - half[valid], heights[valid], color="tab:blue", linewidth=1.0)
            ax.plot(c[dim] + half[valid], heights[valid], color="tab:blue", linewidth=1.0)
            ax.plot([c[dim] - target, c[dim] + target], [plane, plane], color="tab:green", linewidth=3,
                    label="target region on the target plane")
            ax.plot(p[:, dim], p[:, 2], color="tab:red", linewidth=1.5, label="end-effector path")
            ax.plot(p[0, dim], p[0, 2], "o", color="tab:red", markersize=5, label="start")
            ax.plot(p[-1, dim], p[-1, 2], "s", color="black", markersize=5, label="end")
            ax.set_xlabel(f"{name} (m)")
            ax.set_ylabel("z (m)")
            ax.set_title(f"lateral view, {name}-z plane", fontsize=10)
            ax.grid(True, alpha=0.3)
            ax.set_aspect("equal", adjustable="datalim")
        axes[0].legend(fontsize=7, loc="upper left")
        fig.suptitle(f"{act['kind'].replace('_', ' ')} {act['object']} to {act['location']}: end-effector in the {kind}", fontsize=10)
        fig.tight_layout()
        path = out / f"path_{k + 1}_{act['object']}_{act['location']}.png"
        fig.savefig(path, dpi=120)
        plt.close(fig)
        written.append(path)
    return written


def joint_figure(trace: Trace, out: Path, action: int | None) -> Path:
    """Joint angles against their limits (Fig. 6.9)."""
    a = trace.arrays
    w = _window(trace, action)
    t, q = a["time"][w], a["q"][w]
    lower, upper = trace.meta["joint_lower"], trace.meta["joint_upper"]
    fig, axes = plt.subplots(2, 3, figsize=(11, 5.5), sharex=True)
    for j, ax in enumerate(axes.flat):
        ax.plot(t, q[:, j], color="tab:blue", linewidth=1.2, label=f"q{j + 1}")
        for lim in (lower[j], upper[j]):
            if lim is not None:
                ax.axhline(lim, color="red", linestyle="--", linewidth=1.0)
        if lower[j] is None:
            ax.text(0.02, 0.92, "continuous", transform=ax.transAxes, fontsize=7, color="grey")
        if len(t):
            _events(trace, ax, t[0], t[-1])
        ax.set_title(f"joint {j + 1}", fontsize=9)
        ax.grid(True, alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("time (s)")
    for ax in axes[:, 0]:
        ax.set_ylabel("angle (rad)")
    fig.suptitle(_title(trace, "W(qdot): joint angles and limits (red)", action), fontsize=10)
    fig.tight_layout()
    path = out / "joints.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def cone_figure(trace: Trace, out: Path, action: int | None) -> Path:
    """Angle between the end-effector approach axis and the vertical line, with phi_safe (Fig. 6.8)."""
    a = trace.arrays
    w = _window(trace, action)
    t = a["time"][w]
    angle = a["cone_angle"][w].copy()
    if "d:approach_cone" in a:
        angle[~np.isfinite(a["d:approach_cone"][w])] = np.nan  # only while the constraint is active
    fig, ax = plt.subplots(figsize=(7.5, 4.0))
    ax.plot(t, angle, label="angle between the approach axis and the vertical", linewidth=1.2)
    ax.axhline(trace.meta["cone_limit"], color="red", linestyle="--", label="safe angle (cone limit)")
    if len(t):
        _events(trace, ax, t[0], t[-1])
    ax.set_xlabel("time (s)")
    ax.set_ylabel("angle (rad)")
    ax.set_title(_title(trace, "W(l_z,cone): line-cone angle", action), fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = out / "line_cone.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def write_figures(trace: Trace, out: Path, action: int | None = None) -> list[Path]:
    """Every figure of the module docstring; returns the files written."""
    out.mkdir(parents=True, exist_ok=True)
    labels = trace.distance_labels
    objects = [lab for lab in labels if lab.startswith("cylinder:")]
    region = [lab for lab in labels if lab.startswith("square_") or lab == "point_cone"]
    written = path_figures(trace, out, only=action)
    for fig in (
        _time_plot(trace, list(PLANE_NAMES), PLANE_NAMES, out / "planes.png", "W(pi_1..3): end-effector to table and walls", action),
        _time_plot(trace, objects, {lab: lab.split(":", 1)[1] for lab in objects}, out / "objects.png",
                   "W(c_j): end-effector to the object cylinders", action),
        _time_plot(trace, ["robot_axis"], {"robot_axis": "robot z-axis cylinder"}, out / "robot_axis.png",
                   "W(l_z): end-effector to the robot z-axis cylinder", action),
        _time_plot(trace, region, {}, out / "region.png", "target region: plane or point-cone constraints", action),
        cone_figure(trace, out, action),
        joint_figure(trace, out, action),
    ):
        if fig is not None:
            written.append(fig)
    return written


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        trace = Trace.load(args.trace)
    except TraceError as e:
        print(f"error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    n_actions = len(trace.meta.get("actions", []))
    if args.action is not None and not 0 <= args.action < n_actions:
        print(f"error: --action {args.action}: the trace has actions 0..{n_actions - 1}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if len(trace) == 0:
        print(f"error: {args.trace} holds no samples", file=sys.stderr)
        return EXIT_BAD_INPUT
    for path in write_figures(trace, Path(args.out), args.action):
        print(path)
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())

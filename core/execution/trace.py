"""Execution traces: one sample per 5 ms control step, saved as ``.npz`` or JSON lines.

A sample holds the time, the joint angles, the end-effector pose, the action being executed, the
signed distance of every active constraint (NaN while a constraint is inactive), the line-cone angle
between the approach axis and the vertical (Fig. 6.8), every object's pose, the gripper state and the
region centres. Events mark the grasp and place instants (the dotted lines of Figs. 6.18-6.27).

``Trace.save(path)`` picks the format from the suffix (``.npz``: arrays; ``.jsonl``: one JSON object
per line, first a header); ``Trace.load(path)`` reads both back. The header carries
:data:`TRACE_FORMAT`; :mod:`core.execution.trace_reader` reads a trace strictly (line-numbered
errors, older formats refused) for the studio's replay.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

FORMATS = (".npz", ".jsonl")
TRACE_FORMAT = 2
"""Version of the trace layout written in the header. 2: the header says ``format``; the events hold
the automaton state (``kind: "automaton"``) whenever it changes and the failure (``kind: "failure"``);
the metadata says ``prune``. 1 (no ``format`` key): before that."""
ANGULAR = ("approach_cone",)
"""Constraint labels whose signed value is an angle (rad); all others are distances (m)."""


def unit_of(label: str) -> str:
    """``"rad"`` for angular constraint values, ``"m"`` for distances."""
    return "rad" if label in ANGULAR else "m"


class TraceError(ValueError):
    """A trace file that cannot be read or written; the message says why."""


@dataclass
class Trace:
    """Columns of a recorded run plus its metadata (scene, regions, actions, limits, events)."""

    meta: dict = field(default_factory=dict)
    """``scene``, ``region_shape``, ``formula``, ``objects`` (names), ``locations`` (names),
    ``actions`` (list of action dicts), ``joint_lower``/``joint_upper``, ``cone_limit`` (rad),
    ``regions`` (location -> label, shape, size, colour), ``planes`` ({name: [nx, ny, nz, offset]})."""
    events: list = field(default_factory=list)
    """``{"time", "kind": "grasp"|"place", "object", "action_index"}`` and
    ``{"time", "kind": "region_of_interest", "action_index", "shape", "center", ...}``,
    ``{"time", "kind": "automaton", "state", "action_index"}`` (the task loop's automaton state from then on),
    ``{"time", "kind": "replan" | "disturbance" | "disturbance_skipped", ...}`` and
    ``{"time", "kind": "failure", "reason", "message", "action_index"}``."""
    _rows: list = field(default_factory=list, repr=False)
    _arrays: dict | None = field(default=None, repr=False)

    # ---- recording -------------------------------------------------------------------------------
    def append(self, sample: dict) -> None:
        """Add one sample: ``time``, ``q`` (the arm's dof), ``ee_position`` (3), ``ee_rotation`` (3x3),
        ``action_index``, ``distances`` ({label: m}), ``cone_angle`` (rad), ``objects``
        ({name: (pos, quat)}), ``gripper_closed``, ``held`` (name or None), ``regions`` ({loc: centre})."""
        if self._arrays is not None and not self._rows and len(self._arrays.get("time", ())):
            raise TraceError("a trace loaded from .npz is read-only: record a new one")
        self._rows.append(sample)
        self._arrays = None

    def mark(self, time: float, kind: str, obj: str, action_index: int) -> None:
        self.events.append({"time": float(time), "kind": kind, "object": obj, "action_index": int(action_index)})

    def __len__(self) -> int:
        if self._rows:
            return len(self._rows)
        return len(self._arrays["time"]) if self._arrays else 0

    # ---- columns -----------------------------------------------------------------------------------
    @property
    def arrays(self) -> dict[str, np.ndarray]:
        """Column arrays: time (N), q (N, dof), ee_position (N,3), ee_rotation (N,3,3), action_index (N),
        cone_angle (N), gripper_closed (N), held (N, index into objects or -1), object_position
        (N,k,3), object_quaternion (N,k,4), region_center (N,m,3), and ``d:<label>`` (N) per constraint."""
        if self._arrays is None:
            self._arrays = self._columns()
        return self._arrays

    def _columns(self) -> dict[str, np.ndarray]:
        rows = self._rows
        objects = list(self.meta.get("objects", []))
        locations = list(self.meta.get("locations", []))
        n = len(rows)
        out = {
            "time": np.array([r["time"] for r in rows], dtype=float),
            "q": np.array([r["q"] for r in rows], dtype=float).reshape(n, len(self.meta.get("joint_names", ())) or 6),
            "ee_position": np.array([r["ee_position"] for r in rows], dtype=float).reshape(n, 3),
            "ee_rotation": np.array([r["ee_rotation"] for r in rows], dtype=float).reshape(n, 3, 3),
            "action_index": np.array([r["action_index"] for r in rows], dtype=int),
            "cone_angle": np.array([r["cone_angle"] for r in rows], dtype=float),
            "gripper_closed": np.array([bool(r["gripper_closed"]) for r in rows], dtype=bool),
            "held": np.array([objects.index(r["held"]) if r.get("held") in objects else -1 for r in rows], dtype=int),
            "object_position": np.array([[r["objects"][o][0] for o in objects] for r in rows], dtype=float).reshape(n, len(objects), 3),
            "object_quaternion": np.array([[r["objects"][o][1] for o in objects] for r in rows], dtype=float).reshape(n, len(objects), 4),
            "region_center": np.array([[r["regions"][loc] for loc in locations] for r in rows], dtype=float).reshape(n, len(locations), 3),
        }
        labels = list(dict.fromkeys(k for r in rows for k in r["distances"]))
        for label in labels:
            out[f"d:{label}"] = np.array([r["distances"].get(label, math.nan) for r in rows], dtype=float)
        return out

    @property
    def distance_labels(self) -> list[str]:
        return [k[2:] for k in self.arrays if k.startswith("d:")]

    def distance(self, label: str) -> np.ndarray:
        return self.arrays[f"d:{label}"]

    def min_distances(self) -> dict[str, float]:
        """Smallest signed distance of every constraint over the run (its active steps)."""
        out = {}
        for label in self.distance_labels:
            d = self.distance(label)
            if np.any(np.isfinite(d)):
                out[label] = float(np.nanmin(d))
        return out

    def action_span(self, index: int) -> tuple[int, int]:
        """Sample index range [start, stop) of action ``index``."""
        ai = self.arrays["action_index"]
        hits = np.flatnonzero(ai == index)
        return (int(hits[0]), int(hits[-1]) + 1) if len(hits) else (0, 0)

    # ---- files -------------------------------------------------------------------------------------
    def save(self, path: str | Path) -> Path:
        """Write the trace; ``.npz`` (compressed arrays + JSON metadata) or ``.jsonl`` (text)."""
        path = Path(path)
        if path.suffix not in FORMATS:
            raise TraceError(f"cannot save a trace as {path.name!r}: use a {' or '.join(FORMATS)} file name")
        path.parent.mkdir(parents=True, exist_ok=True)
        header = {"format": TRACE_FORMAT, "meta": self.meta, "events": self.events}
        if path.suffix == ".npz":
            np.savez_compressed(path, __header__=np.array(json.dumps(header, default=_json_default)), **self.arrays)
            return path
        a = self.arrays
        with open(path, "w") as f:
            f.write(json.dumps({"header": header}, default=_json_default) + "\n")
            labels = self.distance_labels
            objects = self.meta.get("objects", [])
            locations = self.meta.get("locations", [])
            for i in range(len(a["time"])):
                row = {
                    "time": a["time"][i],
                    "q": a["q"][i],
                    "ee_position": a["ee_position"][i],
                    "ee_rotation": a["ee_rotation"][i],
                    "action_index": int(a["action_index"][i]),
                    "cone_angle": a["cone_angle"][i],
                    "gripper_closed": bool(a["gripper_closed"][i]),
                    "held": objects[a["held"][i]] if a["held"][i] >= 0 else None,
                    "distances": {k: a[f"d:{k}"][i] for k in labels if math.isfinite(a[f"d:{k}"][i])},
                    "objects": {o: [a["object_position"][i, j], a["object_quaternion"][i, j]] for j, o in enumerate(objects)},
                    "regions": {loc: a["region_center"][i, j] for j, loc in enumerate(locations)},
                }
                f.write(json.dumps(row, default=_json_default) + "\n")
        return path

    @classmethod
    def load(cls, path: str | Path) -> "Trace":
        """Read a trace written by :meth:`save`."""
        path = Path(path)
        if not path.exists():
            raise TraceError(f"no trace file {str(path)!r}: record one with `python -m core.run --trace FILE ...`")
        if path.suffix not in FORMATS:
            raise TraceError(f"{path.name!r} is not a trace: expected a {' or '.join(FORMATS)} file")
        try:
            if path.suffix == ".npz":
                with np.load(path, allow_pickle=False) as z:
                    header = json.loads(str(z["__header__"]))
                    arrays = {k: z[k] for k in z.files if k != "__header__"}
                trace = cls(header["meta"], header["events"])
                trace._arrays = arrays
                return trace
            with open(path) as f:
                first = json.loads(f.readline())
                trace = cls(first["header"]["meta"], first["header"]["events"])
                for line in f:
                    if line.strip():
                        trace.append(json.loads(line))
            return trace
        except (KeyError, ValueError, OSError) as exc:
            raise TraceError(f"{path} is not a readable taskrelax trace ({type(exc).__name__}: {exc})") from None


def _json_default(x):
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (np.floating, np.integer, np.bool_)):
        return x.item()
    raise TypeError(f"cannot write {type(x).__name__} to JSON")

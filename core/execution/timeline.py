"""A recorded run as a timeline: the state at any time, and the marks worth jumping to.

:class:`Timeline` wraps a :class:`core.execution.trace.Trace` (read by
:func:`core.execution.trace_reader.read_trace`, or a live run's trace so far) and answers what the
studio's replay shows at time ``t``: the joint angles, the objects' poses, the action being executed,
the region of interest of that step (§5.4, the pyramid or cone trunk, eqs. 5.17-5.18, rebuilt from
the trace's event), the signed distance of each active constraint (its primitives), the automaton
state of the task loop, and where the disturbances, replans and the failure lie. Time ``t`` picks the
last sample at or before it (a sample holds the state at the start of its control period).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from core.control.geometry import ConeTrunk, Plane, PyramidTrunk
from core.execution.trace import Trace

MARK_KINDS = ("disturbance", "disturbance_skipped", "replan", "failure", "grasp", "place")
"""Events shown on the timeline."""


@dataclass(frozen=True)
class Mark:
    """One instant on the timeline worth seeing (a person, a replan, the failure, a grasp or place)."""

    time: float
    kind: str
    text: str
    action_index: int | None = None


@dataclass
class TimelineState:
    """The recorded world at one instant of the run."""

    time: float
    sample: int
    q: np.ndarray
    ee: np.ndarray
    ee_rotation: np.ndarray
    objects: dict[str, tuple[np.ndarray, np.ndarray]]
    """name -> (position, wxyz)."""
    action_index: int | None
    action: dict | None
    automaton_state: int | None
    region_of_interest: PyramidTrunk | ConeTrunk | None
    roi_key: object
    distances: dict[str, float] = field(default_factory=dict)
    """Signed distance (m, or rad for the line-cone) of every constraint active at that step."""
    cone_angle: float = 0.0
    held: str | None = None
    gripper_closed: bool = False
    region_centres: dict[str, np.ndarray] = field(default_factory=dict)


def trunk_of(event: dict) -> PyramidTrunk | ConeTrunk:
    """The region of interest a ``region_of_interest`` trace event describes (for drawing: ``.mesh()``)."""
    normal = np.asarray(event.get("plane_normal", (0.0, 0.0, 1.0)), dtype=float)
    plane = Plane(normal, float(event["plane_offset"]))
    centre = np.asarray(event["center"], dtype=float)
    anchor = float(event.get("anchor", 0.0))
    if event["shape"] == "square":
        return PyramidTrunk(plane, centre, float(event["side"]), float(event["slope"]), float(event.get("yaw", 0.0)), anchor)
    return ConeTrunk(plane, centre, float(event["radius"]), float(event["tan_phi"]), anchor)


def _mark_text(ev: dict, actions: list) -> str:
    kind = ev["kind"]
    if kind == "failure":
        return f"failure: {ev.get('reason', '?')}: {ev.get('message', '')}".rstrip(": ")
    if kind == "replan":
        n = ev.get("transfers", 0)
        return f"replan ({ev.get('cause', '')}): {n} transfer{'s' if n != 1 else ''}"
    if kind in ("disturbance", "disturbance_skipped"):
        verb = "moves" if kind == "disturbance" else "could not move"
        return f"a person {verb} the {ev.get('object', '?')}"
    return f"{kind} {ev.get('object', '')}".strip()


class Timeline:
    """State at any time of one trace (see the module docstring)."""

    def __init__(self, trace: Trace):
        if len(trace) == 0:
            raise ValueError("a timeline needs a trace with samples")
        self.trace = trace
        a = trace.arrays
        self.arrays = a
        self.times = a["time"]
        self.meta = trace.meta
        self.actions: list[dict] = list(trace.meta.get("actions", []))
        self.objects: list[str] = list(trace.meta.get("objects", []))
        self.locations: list[str] = list(trace.meta.get("locations", []))
        self.labels = trace.distance_labels
        events = sorted(trace.events, key=lambda e: e["time"])  # stable: same-time events keep their order
        self._automaton = [(e["time"], e.get("state")) for e in events if e["kind"] == "automaton"]
        self._automaton_t = np.array([t for t, _ in self._automaton], dtype=float)
        self._rois = [e for e in events if e["kind"] == "region_of_interest"]
        self._trunks: dict[int, PyramidTrunk | ConeTrunk] = {}
        self.marks: list[Mark] = [Mark(float(e["time"]), e["kind"], _mark_text(e, self.actions), e.get("action_index"))
                                  for e in events if e["kind"] in MARK_KINDS]
        fails = [e for e in events if e["kind"] == "failure"]
        self.failure: dict | None = fails[-1] if fails else None

    # ---- the span ---------------------------------------------------------------------------------
    @property
    def start(self) -> float:
        return float(self.times[0])

    @property
    def end(self) -> float:
        return float(self.times[-1])

    @property
    def duration(self) -> float:
        return self.end - self.start

    @property
    def opening_time(self) -> float:
        """Where a replay opens: at the failure of a failed run, else at the start."""
        if self.failure is not None:
            return min(max(float(self.failure["time"]), self.start), self.end)
        return self.start

    def clamp(self, t: float) -> float:
        t = float(t)
        if not math.isfinite(t):
            return self.start
        return min(max(t, self.start), self.end)

    def index_at(self, t: float) -> int:
        """The sample shown at time ``t``: the last one at or before it (the first before the start)."""
        i = int(np.searchsorted(self.times, self.clamp(t), side="right")) - 1
        return max(0, min(i, len(self.times) - 1))

    # ---- what holds at time t ---------------------------------------------------------------------
    def action_index_at(self, t: float) -> int | None:
        i = int(self.arrays["action_index"][self.index_at(t)])
        return i if 0 <= i < len(self.actions) else None

    def automaton_state_at(self, t: float) -> int | None:
        """The task loop's automaton state at ``t`` (the last ``automaton`` event at or before it)."""
        if not self._automaton:
            return None
        k = int(np.searchsorted(self._automaton_t, self.clamp(t), side="right")) - 1
        return self._automaton[max(k, 0)][1]

    def _roi_at(self, t: float, action_index: int | None) -> tuple[PyramidTrunk | ConeTrunk | None, object]:
        if action_index is None:
            return None, None
        chosen = None
        for k, e in enumerate(self._rois):
            if e["time"] > t:
                break
            if e["action_index"] == action_index:
                chosen = k
        if chosen is None:
            return None, None
        if chosen not in self._trunks:
            self._trunks[chosen] = trunk_of(self._rois[chosen])
        return self._trunks[chosen], ("replay", chosen)

    def state_at(self, t: float) -> TimelineState:
        """The recorded state at time ``t`` (clamped to the run)."""
        i = self.index_at(t)
        a = self.arrays
        time = float(self.times[i])
        ai = self.action_index_at(time)
        roi, key = self._roi_at(time, ai)
        held = int(a["held"][i])
        return TimelineState(
            time=time,
            sample=i,
            q=a["q"][i],
            ee=a["ee_position"][i],
            ee_rotation=a["ee_rotation"][i],
            objects={o: (a["object_position"][i, j], a["object_quaternion"][i, j]) for j, o in enumerate(self.objects)},
            action_index=ai,
            action=self.actions[ai] if ai is not None else None,
            automaton_state=self.automaton_state_at(time),
            region_of_interest=roi,
            roi_key=key,
            distances={lab: float(a[f"d:{lab}"][i]) for lab in self.labels if math.isfinite(a[f"d:{lab}"][i])},
            cone_angle=float(a["cone_angle"][i]),
            held=self.objects[held] if 0 <= held < len(self.objects) else None,
            gripper_closed=bool(a["gripper_closed"][i]),
            region_centres={loc: a["region_center"][i, j] for j, loc in enumerate(self.locations)},
        )

    def action_span(self, index: int) -> tuple[float, float]:
        """Start and end time of action ``index`` (its first and last sample)."""
        lo, hi = self.trace.action_span(index)
        if hi <= lo:
            return (math.nan, math.nan)
        return float(self.times[lo]), float(self.times[hi - 1])

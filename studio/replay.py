"""A replay's clock and what it shows: a :class:`core.execution.timeline.Timeline` played, paused,
scrubbed and turned into the :class:`studio.execution.Snapshot` the stage draws.

:class:`Replay` holds the timeline of one trace (a file, a campaign run, or a live run's trace so
far), the time shown, whether it plays and at which speed, and an optional *ghost*: a second trace
on the same clock (its arm drawn translucent, its curves beside the first's in the plots). Time is
the trace's simulated time; :meth:`Replay.tick` advances it by wall time times the speed while it
plays and stops at the end. Nothing here touches the page.
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass

import numpy as np

from core.execution.timeline import Timeline, TimelineState
from studio.execution import Snapshot
from studio.recorded_primitives import recorded_constraints

REPLAY_SPEEDS = (0.1, 0.25, 0.5, 1.0, 2.0, 4.0, 8.0)


@dataclass
class Ghost:
    """The second trace on the clock, and where it came from."""

    timeline: Timeline
    source: str


class Replay:
    """One trace on a clock (see the module docstring)."""

    def __init__(self, timeline: Timeline, source: str, live: bool = False):
        self.timeline = timeline
        self.source = source
        """Where the trace came from (a path, ``campaign run N``, ``the current run``)."""
        self.live = live
        """A live run's trace (the Run tab's run, ended or paused), not a file."""
        self.time = timeline.opening_time
        self.playing = False
        self.speed = 1.0
        self.ghost: Ghost | None = None
        self._wall: float | None = None
        self._cache: tuple[int, Snapshot] | None = None

    # ---- the clock --------------------------------------------------------------------------------
    @property
    def start(self) -> float:
        return self.timeline.start

    @property
    def end(self) -> float:
        """The last time on the clock: the longer of the trace and its ghost."""
        g = self.ghost.timeline.end if self.ghost is not None else -np.inf
        return max(self.timeline.end, g)

    def seek(self, t: float) -> float:
        t = float(t) if np.isfinite(t) else self.start
        self.time = min(max(t, self.start), self.end)
        return self.time

    def play(self) -> None:
        if self.time >= self.end:
            self.time = self.start  # Play at the end starts again
        self.playing = True
        self._wall = None

    def pause(self) -> None:
        self.playing = False
        self._wall = None

    def set_speed(self, speed: float) -> None:
        if speed not in REPLAY_SPEEDS:
            raise ValueError(f"replay speed must be one of {', '.join(f'{s:g}' for s in REPLAY_SPEEDS)}")
        self.speed = float(speed)

    def tick(self, now: float | None = None) -> bool:
        """Advance the clock while playing; True when the time shown changed."""
        if not self.playing:
            return False
        now = _time.perf_counter() if now is None else now
        if self._wall is None:
            self._wall = now
            return False
        dt, self._wall = now - self._wall, now
        before = self.time
        self.seek(self.time + dt * self.speed)
        if self.time >= self.end:
            self.playing = False
        return self.time != before

    # ---- what it shows ----------------------------------------------------------------------------
    def state(self) -> TimelineState:
        return self.timeline.state_at(self.time)

    def ghost_state(self) -> TimelineState | None:
        return self.ghost.timeline.state_at(self.time) if self.ghost is not None else None

    def snapshot(self) -> Snapshot:
        """The stage's frame at the time shown (cached per sample)."""
        i = self.timeline.index_at(self.time)
        if self._cache is not None and self._cache[0] == i:
            return self._cache[1]
        snap = snapshot_of(self.timeline, self.timeline.state_at(self.time))
        self._cache = (i, snap)
        return snap


def snapshot_of(timeline: Timeline, s: TimelineState) -> Snapshot:
    """A recorded state as the stage's :class:`Snapshot`: the arm at the recorded joint angles, the
    objects at their recorded poses, the step's region of interest and its constraint primitives."""
    meta = timeline.meta
    constraints = recorded_constraints(meta, s)
    cone = "approach_cone" in s.distances
    return Snapshot(
        time=s.time,
        q=np.asarray(s.q, dtype=float),
        objects={k: (np.asarray(p, dtype=float), np.asarray(w, dtype=float)) for k, (p, w) in s.objects.items()},
        ee=np.asarray(s.ee, dtype=float),
        action_index=s.action_index,
        dfa_state=s.automaton_state,
        region_of_interest=s.region_of_interest,
        roi_key=s.roi_key,
        constraints=constraints,
        distances=dict(s.distances),
        line_cone_angle=s.cone_angle if cone else None,
        line_cone_limit=float(meta.get("cone_limit", 0.1)) if cone else None,
    )

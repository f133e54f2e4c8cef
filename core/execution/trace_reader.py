"""Reading a trace strictly, for a replay: every problem is a :class:`TraceError` naming the line.

:meth:`core.execution.trace.Trace.load` reads what :meth:`Trace.save` wrote; :func:`read_trace`
reads a file the studio is *given* (``python -m studio --replay PATH``, the Open run control, a
campaign's ``runs/INDEX/trace.npz``), so it trusts nothing: a line that is not JSON, a file cut off
mid-line (a run killed while writing), a sample without joint angles, time running backwards, an
action index the header has no action for, or a trace of an older format (:data:`TRACE_FORMAT`) is
refused with a message that names the line (``.jsonl``) or the array (``.npz``) and says how to get
a good file.
"""

from __future__ import annotations

import json
import math
import zipfile
from pathlib import Path

import numpy as np

from core.execution.trace import FORMATS, TRACE_FORMAT, Trace, TraceError

RECORD_AGAIN = ("record it again: python -m core.run --trace FILE.jsonl ..., python -m core.campaign ... --only INDEX, "
                "or the studio's Run trace download")
HEADER_META = ("objects", "locations", "actions")
SAMPLE_SHAPES = {"q": (6,), "ee_position": (3,), "ee_rotation": (3, 3)}
"""Fields of a sample line with a fixed numeric shape."""
SAMPLE_FIELDS = ("time", "q", "ee_position", "ee_rotation", "action_index", "cone_angle", "gripper_closed",
                 "distances", "objects", "regions")


def read_trace(path: str | Path) -> Trace:
    """The trace at ``path`` (``.jsonl`` or ``.npz``), checked; raises :class:`TraceError`."""
    path = Path(path)
    if not path.is_file():
        raise TraceError(f"no trace file {str(path)!r}: {RECORD_AGAIN}")
    if path.suffix not in FORMATS:
        raise TraceError(f"{path.name!r} is not a trace: expected a {' or '.join(FORMATS)} file")
    try:
        return _read_npz(path) if path.suffix == ".npz" else _read_jsonl(path)
    except OSError as e:
        raise TraceError(f"{path}: cannot read it ({e.strerror or e})") from None


def _check_header(where: str, header, samples: int | None = None) -> tuple[dict, list]:
    if not isinstance(header, dict):
        raise TraceError(f"{where}: not a trace header (expected an object with 'format', 'meta' and 'events')")
    version = header.get("format", 1)
    if not isinstance(version, int):
        raise TraceError(f"{where}: the trace format {version!r} is not a number")
    if version < TRACE_FORMAT:
        raise TraceError(f"{where}: a trace of format {version}, older than this studio's {TRACE_FORMAT} "
                         f"(it lacks the automaton states and the failure time); {RECORD_AGAIN}")
    if version > TRACE_FORMAT:
        raise TraceError(f"{where}: a trace of format {version}, newer than this taskrelax reads ({TRACE_FORMAT}): update taskrelax")
    meta, events = header.get("meta"), header.get("events")
    if not isinstance(meta, dict) or not isinstance(events, list):
        raise TraceError(f"{where}: the header needs a 'meta' object and an 'events' list")
    missing = [k for k in HEADER_META if not isinstance(meta.get(k), list)]
    if missing:
        raise TraceError(f"{where}: the header's meta has no {', '.join(repr(k) for k in missing)} list")
    for n, ev in enumerate(events):
        if not isinstance(ev, dict) or not isinstance(ev.get("kind"), str) or not _finite(ev.get("time")):
            raise TraceError(f"{where}: event {n} needs a 'kind' and a finite 'time'")
    return meta, events


def _finite(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _read_jsonl(path: Path) -> Trace:
    data = path.read_bytes()
    lines = data.split(b"\n")
    torn = not data.endswith(b"\n")
    if lines and lines[-1] == b"":
        lines.pop()
    if not lines:
        raise TraceError(f"{path}: the file is empty; {RECORD_AGAIN}")
    last = len(lines)

    def parse(n: int, raw: bytes):
        try:
            return json.loads(raw)
        except (json.JSONDecodeError, UnicodeDecodeError) as e:
            if n == last and torn:
                raise TraceError(f"{path} line {n}: truncated: the file ends in the middle of this line "
                                 f"(the run was cut off while writing); {RECORD_AGAIN}") from None
            raise TraceError(f"{path} line {n}: not JSON ({getattr(e, 'msg', e)} at column {getattr(e, 'colno', '?')})") from None

    first = parse(1, lines[0])
    header = first.get("header") if isinstance(first, dict) else None
    meta, events = _check_header(f"{path} line 1", header)
    rows = []
    for n in range(2, last + 1):
        raw = lines[n - 1]
        if not raw.strip():
            continue
        rows.append((n, parse(n, raw)))
    if not rows:
        raise TraceError(f"{path}: the trace has a header but no samples (line 2 on); {RECORD_AGAIN}")
    objects, locations, actions = meta["objects"], meta["locations"], meta["actions"]
    trace = Trace(meta, events)
    previous = -math.inf
    for n, row in rows:
        _check_sample(f"{path} line {n}", row, objects, locations, len(actions), previous)
        previous = row["time"]
        trace.append(row)
    try:
        trace.arrays  # noqa: B018 - build the columns now: a bad value shows here, not in the page
    except (KeyError, TypeError, ValueError) as e:  # pragma: no cover - _check_sample catches what we know of
        raise TraceError(f"{path}: the samples do not form columns ({type(e).__name__}: {e})") from None
    return trace


def _check_sample(where: str, row, objects: list, locations: list, n_actions: int, previous: float) -> None:
    if not isinstance(row, dict):
        raise TraceError(f"{where}: a sample must be a JSON object, not {type(row).__name__}")
    missing = [k for k in SAMPLE_FIELDS if k not in row]
    if missing:
        raise TraceError(f"{where}: the sample has no {', '.join(repr(k) for k in missing)}")
    t = row["time"]
    if not _finite(t):
        raise TraceError(f"{where}: 'time' is {t!r}, not a finite number")
    if t < previous:
        raise TraceError(f"{where}: time runs backwards ({t:g} s after {previous:g} s)")
    for key, shape in SAMPLE_SHAPES.items():
        try:
            a = np.asarray(row[key], dtype=float)
        except (TypeError, ValueError):
            raise TraceError(f"{where}: {key!r} is not numbers") from None
        if a.shape != shape:
            raise TraceError(f"{where}: {key!r} has shape {a.shape}, need {shape}")
        if not np.all(np.isfinite(a)):
            raise TraceError(f"{where}: {key!r} holds a value that is not finite")
    ai = row["action_index"]
    if not isinstance(ai, int) or isinstance(ai, bool) or not 0 <= ai <= n_actions:
        raise TraceError(f"{where}: 'action_index' {ai!r} is not an action of the header (0..{n_actions})")
    if not isinstance(row["objects"], dict) or any(o not in row["objects"] for o in objects):
        raise TraceError(f"{where}: 'objects' must give the pose of every object ({', '.join(objects)})")
    for o in objects:
        pose = row["objects"][o]
        try:
            ok = len(pose) == 2 and np.asarray(pose[0], dtype=float).shape == (3,) and np.asarray(pose[1], dtype=float).shape == (4,)
        except (TypeError, ValueError):
            ok = False
        if not ok:
            raise TraceError(f"{where}: the pose of {o!r} must be [[x, y, z], [w, x, y, z]]")
    if not isinstance(row["regions"], dict) or any(loc not in row["regions"] for loc in locations):
        raise TraceError(f"{where}: 'regions' must give the centre of every location ({', '.join(locations)})")
    if not isinstance(row["distances"], dict) or not all(_finite(v) for v in row["distances"].values()):
        raise TraceError(f"{where}: 'distances' must map constraint labels to finite numbers")


NPZ_SHAPES = {"time": (), "q": (6,), "ee_position": (3,), "ee_rotation": (3, 3), "action_index": (), "cone_angle": (),
              "gripper_closed": (), "held": ()}


def _read_npz(path: Path) -> Trace:
    try:
        with np.load(path, allow_pickle=False) as z:
            if "__header__" not in z.files:
                raise TraceError(f"{path}: no '__header__' entry: not a taskrelax trace; {RECORD_AGAIN}")
            try:
                header = json.loads(str(z["__header__"]))
            except json.JSONDecodeError as e:
                raise TraceError(f"{path} entry '__header__': not JSON ({e.msg})") from None
            arrays = {k: z[k] for k in z.files if k != "__header__"}
    except TraceError:
        raise
    except (ValueError, OSError, EOFError, zipfile.BadZipFile) as e:  # a zip cut short, or not a zip at all
        raise TraceError(f"{path}: not a readable .npz archive, truncated or damaged ({e}); {RECORD_AGAIN}") from None
    meta, events = _check_header(f"{path} entry '__header__'", header)
    n = len(arrays.get("time", ()))
    if n == 0:
        raise TraceError(f"{path}: the trace has no samples (entry 'time' is empty or missing); {RECORD_AGAIN}")
    k, m = len(meta["objects"]), len(meta["locations"])
    shapes = {**NPZ_SHAPES, "object_position": (k, 3), "object_quaternion": (k, 4), "region_center": (m, 3)}
    for key, shape in shapes.items():
        a = arrays.get(key)
        if a is None:
            raise TraceError(f"{path}: no entry {key!r}; {RECORD_AGAIN}")
        if a.shape != (n, *shape):
            raise TraceError(f"{path} entry {key!r}: shape {a.shape}, need {(n, *shape)}")
    if np.any(np.diff(arrays["time"]) < 0):
        i = int(np.flatnonzero(np.diff(arrays["time"]) < 0)[0]) + 1
        raise TraceError(f"{path} entry 'time': time runs backwards at sample {i}")
    ai = arrays["action_index"]
    if ai.min() < 0 or ai.max() > len(meta["actions"]):
        raise TraceError(f"{path} entry 'action_index': values outside the header's actions (0..{len(meta['actions'])})")
    trace = Trace(meta, events)
    trace._arrays = arrays
    return trace

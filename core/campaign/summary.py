"""The campaign report: statistics of the rows, ``summary.md`` and the ``--json`` object.

* success rate with its 95% Wilson score interval (:func:`wilson`), overall, by region shape and by
  number of transfers;
* failures by reason, each with the count, the first run index and that run's message;
* per constraint, the worst signed distance over all runs (m, or rad for the line-cone) with the run
  that reached it, the median and 1st percentile of the per-run worst, and how many runs went below
  :data:`VIOLATION` (1 mm, or 1 mrad);
* percentiles of the worst tilt (end-effector approach axis to the vertical), of the simulated,
  planning and wall seconds per run, and the throughput of every session that ran part of it.
"""

from __future__ import annotations

import math
from collections import defaultdict

import numpy as np

from core.execution.trace import unit_of

Z95 = 1.959963984540054
"""Standard normal quantile of 0.975."""
VIOLATION = 1e-3
"""A constraint counts as violated in a run when its worst signed value is below -1 mm (-1 mrad)."""
PERCENTILES = (50, 90, 99)


def wilson(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (Wilson 1927); (0, 1) for n = 0."""
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return max(0.0, centre - half), min(1.0, centre + half)


def succeeded(row: dict) -> bool:
    return row.get("reason") is None


def _rate(rows: list[dict]) -> dict:
    k = sum(succeeded(r) for r in rows)
    lo, hi = wilson(k, len(rows))
    return {"runs": len(rows), "successes": k, "rate": k / len(rows) if rows else None, "ci95": [lo, hi]}


def _percentiles(values: list[float]) -> dict | None:
    if not values:
        return None
    a = np.asarray(values, dtype=float)
    out = {f"p{q}": float(np.percentile(a, q)) for q in PERCENTILES}
    out["max"] = float(a.max())
    return out


def transfers_of(row: dict):
    """The run's number of transfers (the planned one; the wanted one when it never planned)."""
    t = row.get("transfers")
    return t if t is not None and row.get("satisfiable") else row.get("wanted_transfers")


def margins(rows: list[dict]) -> dict[str, dict]:
    """Per constraint: worst value, the run reaching it, median and p1 of the per-run worst, violations."""
    per = defaultdict(list)
    for r in rows:
        for name, v in (r.get("min_signed_distance") or {}).items():
            per[name].append((v, r["index"]))
    out = {}
    for name in sorted(per, key=lambda n: min(v for v, _ in per[n])):
        vals = np.array([v for v, _ in per[name]])
        worst, index = min(per[name])
        out[name] = {
            "unit": unit_of(name),
            "min": float(worst),
            "index": index,
            "median": float(np.median(vals)),
            "p1": float(np.percentile(vals, 1)),
            "runs": len(vals),
            "violations": int(np.sum(vals < -VIOLATION)),
        }
    return out


def summarize(rows: list[dict], campaign: dict, sessions: list[dict]) -> dict:
    """The ``--json`` object (see the module docstring); ``campaign`` is ``campaign.json``."""
    failures: dict[str, dict] = {}
    for r in rows:
        if not succeeded(r):
            f = failures.setdefault(r["reason"], {"count": 0, "example": r["index"], "message": r.get("message")})
            f["count"] += 1
    by_shape = defaultdict(list)
    by_transfers = defaultdict(list)
    by_scene = defaultdict(list)
    by_capacity = defaultdict(list)
    for r in rows:
        by_shape[(r.get("variant") or {}).get("shape", "?")].append(r)
        by_transfers[transfers_of(r)].append(r)
        by_scene[r.get("scene") or campaign.get("scene_source") or "?"].append(r)
        by_capacity[r.get("capacity") or 0].append(r)
    tilt = [math.degrees(r["worst_tilt"]) for r in rows if r.get("worst_tilt") is not None]
    return {
        "scene": campaign.get("scene_source"),
        "seed": campaign.get("seed"),
        "options": {k: v for k, v in campaign.items() if k not in ("scene_text", "tasks")},
        "runs": len(rows),
        "success": _rate(rows),
        "failures": dict(sorted(failures.items(), key=lambda kv: -kv[1]["count"])),
        "by_shape": {k: _rate(v) for k, v in sorted(by_shape.items())},
        "by_transfers": {str(k): _rate(v) for k, v in sorted(by_transfers.items(), key=lambda kv: (kv[0] is None, kv[0] or 0))},
        "by_scene": {k: _rate(v) for k, v in sorted(by_scene.items())},
        "by_capacity": {str(k): _rate(v) for k, v in sorted(by_capacity.items())},
        "disturbed": _rate([r for r in rows if r.get("disturbances")]),
        "replans": {"runs": sum(1 for r in rows if r.get("replans")), "total": sum(r.get("replans") or 0 for r in rows)},
        "worst_margin": margins(rows),
        "tilt_deg": _percentiles(tilt),
        "timing": {
            key: _percentiles([r[key] for r in rows if r.get(key) is not None])
            for key in ("sim_seconds", "planning_seconds", "wall_seconds")
        },
        "sessions": sessions,
    }


# ---- markdown ----------------------------------------------------------------------------------------


def _pct(rate: dict) -> str:
    if not rate["runs"]:
        return "-"
    lo, hi = rate["ci95"]
    return f"{rate['successes']}/{rate['runs']} = {100 * rate['rate']:.1f}% [{100 * lo:.1f}, {100 * hi:.1f}]"


def _value(v: float, unit: str) -> str:
    return f"{v * 1000:+.2f} {'mrad' if unit == 'rad' else 'mm'}"


def _quantiles(p: dict | None, fmt: str) -> str:
    if p is None:
        return "- | - | - | -"
    return " | ".join(fmt.format(p[k]) for k in (*(f"p{q}" for q in PERCENTILES), "max"))


def markdown(s: dict) -> str:
    """``summary.md``: the same content as :func:`summarize`, as tables, with the plots linked."""
    o = s["options"]
    random = o.get("random")
    task = (f"random co-safe formulas (depth <= {random['depth']}, {random['min_transfers']}-{random['max_transfers']} transfers)"
            if random else "formulas of a tasks file")
    lines = [
        f"# Campaign: {s['runs']} runs on `{s['scene']}`, seed {s['seed']}",
        "",
        f"Regions {'/'.join(o['shapes'])}, jitter {o['jitter']} m, placement {'shuffled' if o['shuffle'] else 'as in the scene'}, "
        f"layout {o.get('layout', 'centres')}{', generated scenes' if o.get('generate') else ''}, disturbances {o.get('disturb_rate', 0)} per run, "
        f"{task}. Success = the plan ran to the end and every object rests in the region the plan put it in "
        "(read from MuJoCo). Intervals: 95% Wilson.",
        "",
        f"**Success: {_pct(s['success'])}**",
        "",
        "| failure reason | runs | example run | its message |",
        "| --- | ---: | ---: | --- |",
    ]
    lines += [f"| {k} | {f['count']} | {f['example']} | {(f['message'] or '').replace('|', '/')} |" for k, f in s["failures"].items()]
    if not s["failures"]:
        lines.append("| (none) | 0 | | |")
    if s["disturbed"]["runs"]:
        lines += ["", f"Runs with disturbances (a person moving an object): {_pct(s['disturbed'])}; "
                  f"{s['replans']['total']} replans in {s['replans']['runs']} runs."]
    lines += ["", "| region shape | success |", "| --- | --- |"]
    lines += [f"| {k} | {_pct(v)} |" for k, v in s["by_shape"].items()]
    lines += ["", "| transfers | success |", "| ---: | --- |"]
    lines += [f"| {k} | {_pct(v)} |" for k, v in s["by_transfers"].items()]
    if len(s.get("by_scene", {})) > 1:
        lines += ["", "| scene (generated: objects-locations-largest capacity) | success |", "| --- | --- |"]
        lines += [f"| {k} | {_pct(v)} |" for k, v in s["by_scene"].items()]
    if s.get("by_capacity"):
        lines += ["", "| largest capacity placed into (0: no place) | success |", "| ---: | --- |"]
        lines += [f"| {k} | {_pct(v)} |" for k, v in s["by_capacity"].items()]
    lines += [
        "",
        "Worst signed distance per constraint (negative: inside the keep-out side; runs below -1 mm / -1 mrad counted):",
        "",
        "| constraint | worst | in run | median of runs | p1 of runs | runs below -1 | runs |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for name, m in s["worst_margin"].items():
        lines.append(f"| {name} | {_value(m['min'], m['unit'])} | {m['index']} | {_value(m['median'], m['unit'])} | "
                     f"{_value(m['p1'], m['unit'])} | {m['violations']} | {m['runs']} |")
    head = " | ".join(f"p{q}" for q in PERCENTILES)
    lines += ["", f"| per run | {head} | max |", "| --- | ---: | ---: | ---: | ---: |",
              f"| worst tilt (deg) | {_quantiles(s['tilt_deg'], '{:.2f}')} |"]
    for key, p in s["timing"].items():
        lines.append(f"| {key.replace('_', ' ')} | {_quantiles(p, '{:.3g}')} |")
    if s["sessions"]:
        lines += ["", "| session | engine | workers | runs | elapsed (s) | runs/min |", "| --- | --- | ---: | ---: | ---: | ---: |"]
        for i, x in enumerate(s["sessions"], 1):
            rate = 60 * x["runs"] / x["elapsed"] if x["elapsed"] > 0 else float("nan")
            lines.append(f"| {i} ({x['started']}) | {x['engine']} | {x['workers']} | {x['runs']} | {x['elapsed']:.1f} | {rate:.1f} |")
    lines += ["", "![success by region shape and transfers](success.png)", "",
              "![worst constraint margins](margins.png)", ""]
    return "\n".join(lines)

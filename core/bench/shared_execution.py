"""``python -m core.bench shared_execution [--json] [--relax place,all]``.

The tidy scene's presets (``scenes/tidy.toml``: a box of 3, a bowl and a tray of 2; thesis §7.2)
planned and executed in MuJoCo with the task loop, in both region shapes, at each relax level. Per run,
read from physics at the end: whether the task finished, the least distance between the centres of
two objects resting in one region (they must stay at least one side apart), the worst tilt, the
farthest an object the task never moved was pushed, and the worst constraint signed distance of
the run (goal: every run finishes, centres >= l apart, tilt < 10°, pushed < 1 cm, no constraint below
-1 mm, the line-cone's in mrad). Simulated results are deterministic; the wall seconds are not.
"""

from __future__ import annotations

import argparse
import itertools
import json
import time

import numpy as np

from core.control.actions import WorldState
from core.planning import load_scene
from core.run import run
from core.scene import REGION_SHAPES


def measure(title: str, shape: str, relax: str) -> dict:
    scene = load_scene("tidy", regions=shape)
    t0 = time.perf_counter()
    planning, res = run(scene, scene.task(title).formula, relax=relax)
    wall = time.perf_counter() - t0
    row = {"task": title, "shape": shape, "relax": relax, "executed": bool(res is not None and res.executed),
           "failure": None if res is None or res.executed else str(res.failure), "wall_seconds": wall}
    if res is None:
        row["failure"] = planning.reason
        return row
    final = res.final_objects
    gaps = [float(np.linalg.norm(np.asarray(a["position"][:2]) - np.asarray(b["position"][:2])))
            for a, b in itertools.combinations(final.values(), 2)
            if a["location"] is not None and a["location"] == b["location"]]
    start = WorldState.initial(scene)
    moved = {o for seen in res.observed for o, loc in seen["placement"].items() if loc != scene.initial_placement[o]}
    pushed = [float(np.linalg.norm(np.asarray(w["position"]) - start.objects[o][:3, 3])) for o, w in final.items() if o not in moved]
    worst = min(res.min_signed_distance.items(), key=lambda kv: kv[1]) if res.min_signed_distance else (None, None)
    row.update({"sim_seconds": res.sim_seconds, "replans": len(res.replans),
                "least_gap": min(gaps) if gaps else None, "worst_tilt_deg": max(w["tilt_deg"] for w in final.values()),
                "most_pushed": max(pushed) if pushed else 0.0, "worst_constraint": worst[0], "worst_distance": worst[1]})
    return row


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m core.bench shared_execution", description=__doc__.split("\n\n")[1])
    p.add_argument("--json", action="store_true")
    p.add_argument("--relax", default="all,place", help="comma-separated relax levels (default: all,place)")
    args = p.parse_args(argv)
    titles = [t.title for t in load_scene("tidy").tasks]
    rows = [measure(t, s, r) for r in args.relax.split(",") for s in REGION_SHAPES for t in titles]
    done = [r for r in rows if r["executed"]]
    summary = {
        "runs": len(rows), "finished": len(done),
        "least_gap": min((r["least_gap"] for r in done if r["least_gap"] is not None), default=None),
        "worst_tilt_deg": max((r["worst_tilt_deg"] for r in done), default=None),
        "most_pushed": max((r["most_pushed"] for r in done), default=None),
        "worst_distance": min((r["worst_distance"] for r in done if r["worst_distance"] is not None), default=None),
    }
    if args.json:
        print(json.dumps({"rows": rows, "summary": summary}, indent=2))
        return 0
    print("tidy scene presets executed in MuJoCo with the task loop (physics read at the end)")
    head = f"{'task':16s} {'shape':7s} {'relax':6s} {'done':5s} {'sim s':>6s} {'gap mm':>7s} {'tilt°':>6s} {'pushed mm':>9s}  worst constraint"
    print(head)
    print("-" * len(head))
    for r in rows:
        if not r["executed"]:
            print(f"{r['task']:16s} {r['shape']:7s} {r['relax']:6s} {'NO':5s}  {r['failure']}")
            continue
        gap = f"{r['least_gap'] * 1000:7.1f}" if r["least_gap"] is not None else f"{'-':>7s}"
        unit = "mrad" if r["worst_constraint"] == "approach_cone" else "mm"
        print(f"{r['task']:16s} {r['shape']:7s} {r['relax']:6s} {'yes':5s} {r['sim_seconds']:6.1f} {gap} {r['worst_tilt_deg']:6.2f} "
              f"{r['most_pushed'] * 1000:9.2f}  {r['worst_constraint']} {r['worst_distance'] * 1000:+.2f} {unit}")
    s = summary
    print(f"\n{s['finished']}/{s['runs']} finished; least gap between objects sharing a region "
          f"{s['least_gap'] * 1000 if s['least_gap'] is not None else float('nan'):.1f} mm (object side 80 mm); worst tilt "
          f"{s['worst_tilt_deg']:.2f}°; most pushed {s['most_pushed'] * 1000:.2f} mm; worst constraint {s['worst_distance'] * 1000:+.2f}")
    return 0

"""``python -m core.bench campaign [--json] [--runs N] [--repeat R] [--workers 1,2]``.

Campaign throughput against the number of local worker processes: the same campaign of ``N`` runs
(20 by default: the assistive scene, both region shapes, shuffled, jitter 0.04 m, random tasks of 1-4
transfers, seed 1) run from scratch ``R`` times (3) with each worker count, the counts alternating
within a repeat so that they share the machine's moods. Per count: the median wall seconds of the
whole campaign (worker start-up included) and runs per minute; the speed-up of each count over the
first (goal for 2 workers over 1: at least 1.8). The rows of every repeat are checked to be the same.
``--json`` prints ``{"campaigns": [...], "counts": {...}, "speedup": {...}}``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

from core.campaign.campaign import comparable, run_campaign
from core.campaign.engines import LocalEngine
from core.campaign.spec import CampaignSpec
from core.campaign.tasks import RandomTasks
from core.scene import REGION_SHAPES, SCENES_DIR

GOAL = 1.8


def campaign_spec(seed: int = 1) -> CampaignSpec:
    return CampaignSpec((SCENES_DIR / "assistive.toml").read_text(), "assistive", seed=seed, jitter=0.04, shuffle=True,
                        shapes=REGION_SHAPES, random=RandomTasks(3, 1, 4))


def measure(spec: CampaignSpec, runs: int, workers: int) -> tuple[float, list[dict]]:
    """Wall seconds of a fresh campaign of ``runs`` on ``workers`` processes, and its rows."""
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        results = run_campaign(spec, Path(d), runs, LocalEngine(workers), progress=False)
        return time.perf_counter() - t0, results.ordered()


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m core.bench campaign", description=__doc__.split("\n\n")[1])
    p.add_argument("--json", action="store_true")
    p.add_argument("--runs", type=int, default=20)
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--workers", default="1,2", help="comma-separated worker counts (default: 1,2)")
    args = p.parse_args(argv)
    counts = [int(x) for x in args.workers.split(",")]
    if args.runs < 1 or args.repeat < 1 or min(counts) < 1:
        p.error("--runs, --repeat and every worker count must be at least 1")
    spec = campaign_spec()
    campaigns, reference = [], None
    for r in range(args.repeat):
        for k in (counts if r % 2 == 0 else counts[::-1]):
            seconds, rows = measure(spec, args.runs, k)
            same = [comparable(x) for x in rows]
            reference = reference or same
            campaigns.append({"repeat": r, "workers": k, "seconds": seconds, "runs_per_minute": 60 * args.runs / seconds,
                              "successes": sum(x["reason"] is None for x in rows), "same_rows": same == reference})
    per = {k: statistics.median(c["seconds"] for c in campaigns if c["workers"] == k) for k in counts}
    out = {
        "campaigns": campaigns,
        "counts": {k: {"median_seconds": s, "runs_per_minute": 60 * args.runs / s} for k, s in per.items()},
        "speedup": {k: per[counts[0]] / per[k] for k in counts},
        "goal": GOAL,
        "runs": args.runs,
    }
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    print(f"campaign of {args.runs} runs (assistive, both shapes, shuffled, jitter 0.04, 1-4 transfers), "
          f"median of {args.repeat} repeats")
    print(f"{'workers':>8s}{'seconds':>10s}{'runs/min':>10s}{'speed-up':>10s}")
    for k in counts:
        print(f"{k:8d}{per[k]:10.1f}{out['counts'][k]['runs_per_minute']:10.1f}{out['speedup'][k]:10.2f}")
    print("rows identical in every campaign: " + ("yes" if all(c["same_rows"] for c in campaigns) else "NO"))
    if 1 in counts and 2 in counts:
        s = per[1] / per[2]
        print(f"2 workers over 1: {s:.2f}x ({'meets' if s >= GOAL else 'misses'} the {GOAL}x goal)")
    return 0

"""Command line: ``python -m core.campaign --scene assistive --runs N --seed S --out DIR [options]``.

Runs N closed-loop runs of randomized variants of the scene (see :mod:`core.campaign`) on
``--workers`` local processes or a Ray cluster (``--ray ADDRESS``), one row each in
``DIR/results.jsonl``, then writes ``DIR/summary.md`` and the plots (``--json``: the summary on
stdout). Rerunning the same command resumes; ``--only INDEX`` reruns one run in the foreground with
its trace and figures.

Exit status: 0 when every run is recorded, 2 on invalid input (before anything runs), 130 when
interrupted by Ctrl-C or SIGTERM (the rows so far are kept; rerun to resume).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import re
import signal
import sys
import threading
from pathlib import Path

from core.campaign.campaign import comparable, only_run, run_campaign, write_report
from core.campaign.engines import EngineError, LocalEngine, RayEngine, import_ray
from core.campaign.generate import GenerationFailed
from core.campaign.lasso_check import STANDING_CYCLES
from core.campaign.results import CampaignDirError
from core.campaign.shapes import OBJECT_KINDS, ShapeDrawError, parse_kinds
from core.campaign.spec import CampaignSpec
from core.campaign.tasks import GenerationError, RandomTasks, TaskFileError, read_tasks
from core.campaign.variants import LAYOUTS, VariantError
from core.cli import EXIT_BAD_INPUT, EXIT_OK, Parser, RobotChoiceError, add_robot_argument, with_robot
from core.control.actions import RELAX_LEVELS
from core.control.params import ControllerParams
from core.execution.executor import ExecutionConfig
from core.planning import load_scene
from core.scene import REGION_SHAPES, SceneError, resolve_scene_path

EXIT_INTERRUPTED = 130
CRASH_ENV = "TASKRELAX_CAMPAIGN_CRASH"
"""Fault injection for tests: ``INDEX:exit`` or ``INDEX:raise`` crashes that run's worker."""
_TRANSFERS = re.compile(r"^(\d+)(?:-(\d+))?$")


def build_parser() -> argparse.ArgumentParser:
    p = Parser(
        prog="python -m core.campaign",
        description="Run the whole loop (plan, execute in MuJoCo) on many randomized variants of a scene, in parallel, "
        "with resumable results and a report.",
        epilog="example: python -m core.campaign --scene assistive --runs 300 --seed 1 --out out/c1 "
        "--regions both --shuffle --random --transfers 1-4",
    )
    p.add_argument("--scene", default="assistive", help="a scene name in scenes/ or a path to a .toml (default: assistive)")
    p.add_argument("--runs", type=int, required=True, metavar="N", help="number of runs (indices 0..N-1)")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="campaign seed; a run is fixed by (scene, S, index) (default: 0)")
    p.add_argument("--out", required=True, metavar="DIR", help="campaign directory: results.jsonl, summary.md, plots")
    p.add_argument("--jitter", type=float, default=0.04, metavar="M", help="move each region centre by up to M metres (default: 0.04)")
    p.add_argument("--shuffle", action="store_true", help="shuffle the initial placement of the objects")
    p.add_argument("--generate", action="store_true",
                   help="each run draws its own scene on the --scene's robot and table: 2-6 objects, 4-10 labelled locations, "
                   "capacities 1-3, own region sizes, validated by the scene loader")
    p.add_argument("--layout", choices=LAYOUTS, default="centres",
                   help="where objects start inside their regions: the scene's layout or random free spots; random also "
                   "sets disturbed objects down anywhere inside a region (default: centres)")
    add_robot_argument(p)
    p.add_argument("--regions", choices=(*REGION_SHAPES, "both"), default=None,
                   help="region shape of the runs; both: drawn per run (default: the scene file's)")
    p.add_argument("--shapes", default=None, metavar="KINDS",
                   help=f"draw every object's shape and size per run among KINDS, comma separated ({', '.join(OBJECT_KINDS)}) "
                   "or all (default: the scene file's shapes)")
    tasks = p.add_mutually_exclusive_group()
    tasks.add_argument("--tasks", metavar="FILE", help="formulas, one a line (# comments); run i takes line i mod count")
    tasks.add_argument("--random", action="store_true", help="random satisfiable co-safe formulas (the default)")
    p.add_argument("--standing", action="store_true",
                   help="with --random: random standing orders (G F, F G, safety parts: any LTL, planned as lassos); "
                        f"each run makes the prefix and {STANDING_CYCLES} turns of its cycle, judged by Spot on the observed lasso")
    p.add_argument("--depth", type=int, default=RandomTasks.depth, metavar="D",
                   help=f"nesting depth of random formulas, 1-4 (default: {RandomTasks.depth})")
    p.add_argument("--transfers", default=f"{RandomTasks.min_transfers}-{RandomTasks.max_transfers}", metavar="A-B",
                   help="number of transfers of a random formula's plan, drawn uniformly (default: 1-4)")
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1, metavar="K",
                   help="local worker processes, or the CPUs of --ray local (default: the number of cores)")
    p.add_argument("--ray", metavar="ADDRESS", default=None,
                   help="run on a Ray cluster: an address, 'auto' (the running one) or 'local' (a fresh local instance)")
    p.add_argument("--only", type=int, default=None, metavar="INDEX",
                   help="rerun one run in the foreground; writes DIR/runs/INDEX/ (row, trace, figures)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON on stdout")
    p.add_argument("--time-budget", type=float, default=10.0, metavar="SECONDS", help="planning time budget per run (default: 10)")
    p.add_argument("--action-time-limit", type=float, default=ExecutionConfig.action_time_limit, metavar="SECONDS",
                   help=f"simulated seconds each action may take (default: {ExecutionConfig.action_time_limit:g})")
    p.add_argument("--disturb-rate", type=float, default=0.0, metavar="R",
                   help="mean number of people per run who move a random object to a free location at a random time "
                   "(Poisson; the task loop replans) (default: 0)")
    p.add_argument("--relax", choices=RELAX_LEVELS, default=ControllerParams.relax,
                   help=f"relax level of the controller, as in core.run (default: {ControllerParams.relax})")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    return p


class BadInput(ValueError):
    pass


def _transfers(text: str) -> tuple[int, int]:
    m = _TRANSFERS.match(text.strip())
    if not m:
        raise BadInput(f"--transfers {text!r}: give a number or a range A-B, e.g. 1-4")
    lo = int(m.group(1))
    hi = int(m.group(2)) if m.group(2) else lo
    if not 1 <= lo <= hi:
        raise BadInput(f"--transfers {text!r}: need 1 <= A <= B")
    return lo, hi


def _crash() -> tuple[int, str] | None:
    value = os.environ.get(CRASH_ENV)
    if not value:
        return None
    index, _, kind = value.partition(":")
    return int(index), kind or "exit"


def spec_from_args(args) -> CampaignSpec:
    """Validate the options and build the campaign (raises BadInput, SceneError, TaskFileError)."""
    checks = [
        (args.runs <= 0, f"--runs {args.runs}: must be at least 1"),
        (args.seed < 0, f"--seed {args.seed}: must be 0 or more"),
        (not 0 <= args.jitter <= 0.2, f"--jitter {args.jitter}: give metres between 0 and 0.2"),
        (args.workers < 1, f"--workers {args.workers}: must be at least 1"),
        (not 1 <= args.depth <= 4, f"--depth {args.depth}: give 1 to 4"),
        (args.time_budget <= 0, "--time-budget must be positive"),
        (not 0 <= args.disturb_rate <= 10, f"--disturb-rate {args.disturb_rate}: give a mean number of disturbances per run, 0 to 10"),
        (args.action_time_limit <= 0, "--action-time-limit must be positive"),
        (args.standing and args.tasks is not None, "--standing draws random standing orders: use it with --random, not --tasks"),
        (args.only is not None and not 0 <= args.only < args.runs, f"--only {args.only}: the campaign has runs 0..{args.runs - 1}"),
        (args.generate and bool(args.tasks), "--generate draws its own scenes: their tasks are random (--random), not a --tasks file"),
    ]
    for bad, message in checks:
        if bad:
            raise BadInput(message)
    lo, hi = _transfers(args.transfers)
    try:
        kinds = None if args.shapes is None else parse_kinds(args.shapes)
    except ValueError as e:
        raise BadInput(str(e)) from None
    scene = load_scene(args.scene)
    if not scene.has_geometry:
        raise BadInput(f"scene {scene.name!r} has no geometry ([robot], [table], location centres): it cannot be executed")
    scene = with_robot(scene, args.robot)
    path = resolve_scene_path(args.scene)
    shapes = (scene.region_shape,) if args.regions is None else REGION_SHAPES if args.regions == "both" else (args.regions,)
    spec = CampaignSpec(
        scene_text=path.read_text(),
        scene_source=scene.name,
        seed=args.seed,
        jitter=args.jitter,
        shuffle=args.shuffle,
        shapes=tuple(shapes),
        object_kinds=kinds,
        tasks=tuple(read_tasks(args.tasks, scene)) if args.tasks else None,
        random=None if args.tasks else RandomTasks(args.depth, lo, hi, standing=args.standing),
        time_budget=args.time_budget,
        action_time_limit=args.action_time_limit,
        relax=args.relax,
        robot=args.robot,
        disturb_rate=args.disturb_rate,
        layout=args.layout,
        generate=args.generate,
        crash=_crash(),
    )
    spec.setup(args.only or 0)  # the variant rules and task options can be met at all
    return spec


def _headline(summary: dict) -> str:
    s = summary["success"]
    lo, hi = s["ci95"]
    fails = ", ".join(f"{k} {f['count']} (e.g. run {f['example']})" for k, f in summary["failures"].items()) or "none"
    return f"success {s['successes']}/{s['runs']} = {100 * s['rate']:.1f}% (95% CI {100 * lo:.1f}-{100 * hi:.1f}%); failures: {fails}"


def _only(spec: CampaignSpec, out: Path, index: int, as_json: bool) -> int:
    row, recorded, files = only_run(spec, out, index)
    if as_json:
        print(json.dumps({"row": row, "same_as_recorded": None if recorded is None else
                          comparable(json.loads(json.dumps(row))) == comparable(recorded)}, indent=1))
    else:
        print(f"run {index}: {row['formula']}")
        print(f"  {'success' if row['reason'] is None else row['reason']}: {row['message'] or 'ran to the end'}")
        if recorded is not None:
            same = comparable(json.loads(json.dumps(row))) == comparable(recorded)
            print(f"  {'same row as' if same else 'DIFFERENT row from'} the one in results.jsonl")
        for f in files:
            print(f"  {f}")
    return EXIT_OK


@contextlib.contextmanager
def _sigterm_as_ctrl_c():
    """SIGTERM (a batch system, ``kill``) stops a campaign like Ctrl-C: rows kept, exit 130."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def stop(signum, frame):
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, stop)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    out = Path(args.out)
    try:
        spec = spec_from_args(args)
        if args.ray is not None:
            import_ray()
        engine = RayEngine(args.ray, args.workers) if args.ray is not None else LocalEngine(args.workers)
        if args.only is not None:
            return _only(spec, out, args.only, args.json)
        with _sigterm_as_ctrl_c():
            results = run_campaign(spec, out, args.runs, engine, progress=not args.no_progress)
    except (BadInput, TaskFileError, CampaignDirError, EngineError, VariantError, ShapeDrawError, GenerationError,
            GenerationFailed, RobotChoiceError) as e:
        print(f"error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except SceneError as e:
        print(f"error: invalid scene: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print(f"\ninterrupted: the finished runs are in {out / 'results.jsonl'}; rerun the same command to resume",
              file=sys.stderr)
        return EXIT_INTERRUPTED
    summary = write_report(out, results.ordered(args.runs))
    print(json.dumps(summary, indent=1) if args.json else _headline(summary), file=sys.stdout)
    if not args.json:
        print(f"report: {out / 'summary.md'}", file=sys.stderr)
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())

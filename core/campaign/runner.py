"""One campaign run: set up the variant and task, plan and execute with ``core.run``, make the row.

A row (one line of ``results.jsonl``)::

    {"index", "seed", "formula", "variant": {"shape", "centers", "placement"[, "positions"]}, "wanted_transfers", "disturbances",
     "scene", "capacity" (the largest capacity of a region the plan places into, 0 for none),
     "satisfiable", "executed", "reason", "message", "transfers", "actions", "actions_executed",
     "replans", "min_signed_distance": {constraint: m or rad}, "worst_tilt", "misplaced",
     "sim_seconds", "planning_seconds", "wall_seconds"}

and for a standing order (``--random --standing``) also ``"standing": true``, ``"cycles_done"`` and
``"lasso_accepted"``: it runs the prefix and :data:`~core.campaign.lasso_check.STANDING_CYCLES`
turns of its cycle, and succeeds when Spot accepts the observed lasso
(:func:`~core.campaign.lasso_check.observed_lasso_accepted`; reason ``lasso_rejected`` otherwise).

``reason`` is None for a success, else the task loop's failure reason (``stalled``, ``time_limit``,
``violated``, ... see :mod:`core.execution.executor` and :mod:`core.execution.taskloop`), the planner's status
(``no_plan``, ``timeout``), ``misplaced`` (the plan ran to the end without a replan but an object
no person moved does not rest upright in the region the plan put it in, read from MuJoCo physics by
:func:`core.execution.executor.region_of`) or ``error`` (the run raised or killed its worker;
``message`` is the traceback's last line). ``worst_tilt`` is the largest angle (rad) of the
end-effector approach axis to the downward vertical over the run (the line-cone of Fig. 6.8).
Every field but ``planning_seconds`` and ``wall_seconds`` is the same whenever the run is repeated.
"""

from __future__ import annotations

import contextlib
import os
import time
import traceback
from dataclasses import replace

from core.campaign.lasso_check import STANDING_CYCLES, observed_lasso_accepted
from core.campaign.spec import CampaignSpec
from core.execution.executor import ExecutionConfig
from core.run import quiet_stdout, report_json, run
from core.scene import INTER

TIMING_FIELDS = ("planning_seconds", "wall_seconds")
"""Row fields that measure the machine, not the run (excluded when rows are compared)."""


def _misplaced(planning, report: dict, moved_by_hand=()) -> dict[str, list]:
    """Objects not where the plan leaves them: {object: [planned location, location in physics]}; an
    object a person moved is left to the task loop's own end check (the task was done, so where the
    person then put it cannot undo it)."""
    out = {}
    for obj, planned in planning.plan.final_placement.items():
        if obj in moved_by_hand:
            continue
        actual = report["final_objects"][obj]["location"]
        if planned != INTER and actual != planned:
            out[obj] = [planned, actual]
    return out


def run_one(spec: CampaignSpec, index: int, trace_path=None, stdout_guard=quiet_stdout, on_sample=None) -> dict:
    """Execute run ``index`` of the campaign and return its row (see the module docstring).
    ``trace_path``: also save the per-step trace there (``.npz`` or ``.jsonl``); ``stdout_guard``:
    where solver chatter goes (default: stderr, keeping stdout for JSON); ``on_sample``: hears every
    control step (:func:`core.run.run`)."""
    t0 = time.perf_counter()
    setup = spec.setup(index)
    if spec.crash is not None and spec.crash[0] == index:
        if spec.crash[1] == "exit":
            os._exit(70)
        raise RuntimeError(f"injected crash in run {index}")
    config = replace(ExecutionConfig(), action_time_limit=spec.action_time_limit)
    with stdout_guard():
        planning, execution = run(setup.scene, setup.formula, time_budget=spec.time_budget, config=config, relax=spec.relax,
                                  disturbances=setup.disturbances, on_sample=on_sample, cycles=STANDING_CYCLES)
    report = report_json(setup.scene, planning, execution, 0.0)
    failure = report["failure"]
    row = {
        "index": index,
        "seed": spec.seed,
        "formula": setup.formula,
        "variant": setup.variant.to_json(),
        "wanted_transfers": setup.wanted_transfers,
        "disturbances": [str(d) for d in setup.disturbances],
        "satisfiable": report["satisfiable"],
        "executed": report["executed"],
        "reason": None if failure is None else failure["reason"],
        "message": None if failure is None else failure["message"],
        "transfers": len(report["transfers"]),
        "scene": setup.scene.name,
        "capacity": max((setup.scene.capacity_of(t.dst) for t in getattr(planning.plan, "transfers", ())
                         if t.dst in setup.scene.location_names), default=0),
        "actions": report["actions"],
        "actions_executed": report["actions_executed"],
        "replans": 0 if execution is None else len(execution.replans),
        "min_signed_distance": report["min_signed_distance"],
        "worst_tilt": None,
        "misplaced": {},
        "sim_seconds": report["sim_seconds"],
        "planning_seconds": report["planning_seconds"],
        "wall_seconds": 0.0,
    }
    if planning.lasso is not None:
        _judge_standing(row, setup.formula, execution)
    if execution is not None:
        if execution.trace is not None and len(execution.trace):
            row["worst_tilt"] = float(execution.trace.arrays["cone_angle"].max())
            if trace_path is not None:
                execution.trace.save(trace_path)
        if execution.executed and not row["replans"] and planning.lasso is None:  # after a replan the task loop's own end check judges
            by_hand = {e["object"] for e in execution.trace.events if e["kind"] == "disturbance"} if execution.trace is not None else set()
            row["misplaced"] = _misplaced(planning, report, by_hand)
            if row["misplaced"]:
                row["reason"] = "misplaced"
                row["message"] = "ran to the end but " + "; ".join(
                    f"the {o} is in {actual or 'no region'}, not {planned}" for o, (planned, actual) in row["misplaced"].items()
                )
    row["wall_seconds"] = time.perf_counter() - t0
    return row


def _judge_standing(row: dict, formula: str, execution) -> None:
    """A standing order's row: the turns done and Spot's verdict on the observed lasso."""
    standing = getattr(execution, "standing", None) or {}
    row["standing"] = True
    row["cycles_done"] = int(standing.get("cycles_done", 0))
    row["lasso_accepted"] = bool(standing) and observed_lasso_accepted(formula, standing["word"], standing["turns"])
    if row["reason"] is None and not row["lasso_accepted"]:
        row["reason"] = "lasso_rejected"
        row["message"] = (f"ran {row['cycles_done']} turns of the cycle, but Spot rejects the observed lasso of the last "
                          "turn (the word read from where the objects rest)")


def error_row(spec: CampaignSpec, index: int, message: str) -> dict:
    """The row of a run that raised or killed its worker; the variant and formula are drawn again
    here (they depend on (seed, index) only) when that itself works."""
    row = {"index": index, "seed": spec.seed, "formula": None, "variant": None, "wanted_transfers": None,
           "satisfiable": None, "executed": False, "reason": "error", "message": message}
    try:
        setup = spec.setup(index)
        row.update(formula=setup.formula, variant=setup.variant.to_json(), wanted_transfers=setup.wanted_transfers)
    except Exception:  # noqa: BLE001 - the setup is what failed; the message already says so
        pass
    return row


def safe_run(spec: CampaignSpec, index: int) -> dict:
    """:func:`run_one` in a worker (its stdout is already silenced or logged), or an ``error`` row
    with the traceback's last line if it raises."""
    try:
        return run_one(spec, index, stdout_guard=contextlib.nullcontext)
    except Exception:  # noqa: BLE001 - a crashed run is a row, never a lost campaign
        last = traceback.format_exc().strip().splitlines()[-1]
        return error_row(spec, index, last)

"""Campaigns (``python -m core.campaign``): a small campaign end to end on 2 workers, determinism
(rerun, ``--only``, Ray), resume after Ctrl-C, crashed workers, bad options, and the parts
(variant rules, random co-safe formulas, Wilson intervals)."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import spot

from core.campaign import __main__ as campaign_cli
from core.campaign.campaign import comparable
from core.campaign.runner import safe_run
from core.campaign.spec import CampaignSpec
from core.campaign.summary import wilson
from core.campaign.tasks import RandomTasks, random_task
from core.campaign.variants import REGION_GAP, Variant, draw_variant
from core.execution.trace import Trace
from core.planning import load_scene
from core.planning.planner import plan_task
from core.run import run
from core.scene import SCENES_DIR

ROOT = Path(__file__).resolve().parent.parent
TASKS = "F meat.heat\nF pen.pers  # one transfer each: short runs\n"
SMALL = ["--runs", "6", "--seed", "7", "--regions", "both", "--shuffle", "--transfers", "1", "--depth", "1", "--no-progress"]
"""The CI campaign: 6 random one-transfer tasks on shuffled, jittered scenes of both shapes."""
ROW_KEYS = {"index", "seed", "formula", "variant", "wanted_transfers", "disturbances", "scene", "capacity", "satisfiable",
            "executed", "reason", "message", "transfers", "actions", "actions_executed", "replans", "min_signed_distance", "worst_tilt", "misplaced",
            "sim_seconds", "planning_seconds", "wall_seconds"}


def _main(argv, capsys):
    try:
        code = campaign_cli.main(argv)
    except SystemExit as e:  # argparse's own errors
        code = e.code
    out, err = capsys.readouterr()
    return code, out, err


def _rows(out: Path) -> list[dict]:
    return [json.loads(line) for line in (out / "results.jsonl").read_text().splitlines()]


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """The small campaign on 2 local workers: (directory, summary, rows by index)."""
    out = tmp_path_factory.mktemp("campaign") / "small"
    code = campaign_cli.main([*SMALL, "--workers", "2", "--out", str(out), "--json"])
    assert code == 0
    return out, json.loads((out / "summary.json").read_text()), {r["index"]: r for r in _rows(out)}


def test_a_small_campaign_has_complete_rows_and_a_summary_that_agrees_with_them(small):
    out, summary, rows = small
    assert sorted(rows) == list(range(6))
    for r in rows.values():
        assert set(r) == ROW_KEYS
        assert r["seed"] == 7 and r["transfers"] == r["wanted_transfers"] == 1
        assert r["variant"]["shape"] in ("square", "circle")
        assert r["sim_seconds"] > 1.0 and r["min_signed_distance"]
        assert 0.0 <= r["worst_tilt"] < math.pi / 2
    assert {r["variant"]["shape"] for r in rows.values()} == {"square", "circle"}
    ok = sum(r["reason"] is None for r in rows.values())
    assert summary["runs"] == 6 and summary["success"]["successes"] == ok
    lo, hi = summary["success"]["ci95"]
    assert lo <= ok / 6 <= hi
    assert sum(f["count"] for f in summary["failures"].values()) == 6 - ok
    for reason, f in summary["failures"].items():
        assert rows[f["example"]]["reason"] == reason
    assert sum(g["runs"] for g in summary["by_shape"].values()) == 6
    for name, m in summary["worst_margin"].items():
        worst = min(r["min_signed_distance"][name] for r in rows.values() if name in r["min_signed_distance"])
        assert m["min"] == worst and rows[m["index"]]["min_signed_distance"][name] == worst
    assert summary["tilt_deg"]["max"] == pytest.approx(max(math.degrees(r["worst_tilt"]) for r in rows.values()))
    text = (out / "summary.md").read_text()
    assert f"{ok}/6" in text and "Wilson" in text
    for png in ("success.png", "margins.png"):
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def _only(out: Path, index: int, capsys) -> dict:
    code, stdout, err = _main([*SMALL, "--out", str(out), "--only", str(index), "--json"], capsys)
    assert code == 0, err
    return json.loads(stdout)


def test_the_same_index_gives_the_same_row_on_a_rerun_and_through_only(small, tmp_path, capsys):
    out, _, rows = small
    again = tmp_path / "again"
    code, _, _ = _main(["--runs", "2", *SMALL[2:], "--workers", "1", "--out", str(again)], capsys)
    assert code == 0
    for r in _rows(again):
        assert comparable(r) == comparable(rows[r["index"]])
    base = load_scene("assistive")
    goals = {i: plan_task(Variant.from_json(r["variant"]).apply(base), r["formula"]).plan.transfers[0]
             for i, r in rows.items() if r["reason"] is None}
    index = max(i for i, t in goals.items() if t.dst is not None)  # not a task done while still holding
    only = _only(out, index, capsys)
    assert only["same_as_recorded"] is True
    assert comparable(only["row"]) == comparable(rows[index])
    # An oracle outside the executor's region test: the moved object's pose in MuJoCo at the end of
    # the trace lies upright inside the target region of the variant's (jittered) centre.
    trace = Trace.load(out / "runs" / str(index) / "trace.npz")
    assert (out / "runs" / str(index) / "planes.png").exists()
    variant, goal = Variant.from_json(rows[index]["variant"]), goals[index]
    end = trace.arrays["object_position"][-1, trace.meta["objects"].index(goal.object)]
    centre = np.array(variant.centers[goal.dst])
    limit = base.square_side / 2 if variant.shape == "square" else base.circle_radius
    assert np.linalg.norm(end[:2] - centre) < limit and abs(end[2] - base.object_size / 2) < 0.01


def test_ctrl_c_leaves_whole_lines_and_the_same_command_resumes(tmp_path, capsys):
    out = tmp_path / "resume"
    tasks = tmp_path / "tasks.txt"
    tasks.write_text(TASKS)
    argv = ["--runs", "3", "--seed", "1", "--tasks", str(tasks), "--workers", "2", "--out", str(out)]
    # Ctrl-C as a terminal sends it: SIGINT to the whole process group (the parent and its workers).
    proc = subprocess.Popen([sys.executable, "-m", "core.campaign", *argv], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    results = out / "results.jsonl"
    deadline = time.monotonic() + 240
    while not (results.exists() and results.read_text().count("\n") >= 1) and time.monotonic() < deadline:
        time.sleep(0.1)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "rerun the same command to resume" in err and "Traceback" not in err
    first = results.read_text()
    assert first.endswith("\n") and 1 <= len(first.splitlines()) < 3
    kept = [json.loads(line) for line in first.splitlines()]
    with results.open("a") as fh:  # a line torn by a machine that stopped mid-write
        fh.write('{"index": 2, "seed"')
    code, stdout, err = _main([*argv, "--json", "--no-progress"], capsys)
    assert code == 0, err
    rows = _rows(out)
    assert sorted(r["index"] for r in rows) == [0, 1, 2]
    assert rows[: len(kept)] == kept
    assert json.loads(stdout)["runs"] == 3
    sessions = [json.loads(x) for x in (out / "sessions.jsonl").read_text().splitlines()]
    assert sum(s["runs"] for s in sessions) == 3, sessions


def test_a_worker_that_dies_gives_an_error_row_and_the_campaign_goes_on(tmp_path, monkeypatch, capsys):
    out = tmp_path / "crash"
    tasks = tmp_path / "tasks.txt"
    tasks.write_text(TASKS)
    monkeypatch.setenv(campaign_cli.CRASH_ENV, "1:exit")
    code, _, _ = _main(["--runs", "3", "--seed", "1", "--tasks", str(tasks), "--workers", "2", "--out", str(out),
                        "--no-progress"], capsys)
    assert code == 0
    rows = {r["index"]: r for r in _rows(out)}
    assert sorted(rows) == [0, 1, 2]
    assert rows[1]["reason"] == "error" and "died" in rows[1]["message"] and "exit code 70" in rows[1]["message"]
    assert rows[1]["formula"] == "F pen.pers" and rows[1]["variant"] is not None
    assert rows[0]["reason"] is None and rows[2]["reason"] is None
    summary = (out / "summary.md").read_text()
    assert "| error | 1 | 1 |" in summary


def test_a_run_that_raises_is_an_error_row_with_the_tracebacks_last_line():
    spec = CampaignSpec((SCENES_DIR / "assistive.toml").read_text(), "assistive", seed=1, tasks=("F meat.heat",),
                        crash=(0, "raise"))
    row = safe_run(spec, 0)
    assert row["reason"] == "error" and row["message"] == "RuntimeError: injected crash in run 0"
    assert row["formula"] == "F meat.heat"


def _need_ray():
    try:
        import ray  # noqa: F401
    except ImportError:
        msg = "the Ray test needs the cluster extra: pip install -e '.[cluster]'"
        if os.environ.get("CI") == "true":
            pytest.fail(msg)
        pytest.skip(msg)


def test_ray_gives_the_same_rows_as_local_workers(small, tmp_path, capsys):
    _need_ray()
    _, _, rows = small
    out = tmp_path / "ray"
    code, _, err = _main([*SMALL, "--ray", "local", "--workers", "2", "--out", str(out)], capsys)
    assert code == 0, err
    ray_rows = {r["index"]: r for r in _rows(out)}
    assert sorted(ray_rows) == sorted(rows)
    for i, r in rows.items():
        assert comparable(ray_rows[i]) == comparable(r)
    assert json.loads((out / "sessions.jsonl").read_text())["engine"] == "ray"


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--runs", "0"], "--runs 0: must be at least 1"),
        (["--runs", "-3"], "must be at least 1"),
        (["--runs", "2", "--scene", "nowhere"], "invalid scene: no scene 'nowhere'"),
        (["--runs", "2", "--tasks", "/nonexistent/tasks.txt"], "cannot read the tasks file"),
        (["--runs", "2", "--tasks", "{bad}"], "line 3: invalid formula 'F(meat.heat'"),
        (["--runs", "2", "--tasks", "{bad_label}"], "line 1: invalid formula 'F meat.hot'"),
        (["--runs", "2", "--transfers", "3-1"], "need 1 <= A <= B"),
        (["--runs", "2", "--jitter", "-0.1"], "--jitter -0.1"),
        (["--runs", "2", "--only", "2"], "--only 2: the campaign has runs 0..1"),
        (["--runs", "2", "--regions", "hexagon"], "invalid choice"),
        (["--runs", "2", "--disturb-rate", "-1"], "--disturb-rate -1.0"),
    ],
)
def test_bad_options_exit_2_with_a_message_before_anything_runs(argv, message, tmp_path, capsys):
    bad = tmp_path / "bad.txt"
    bad.write_text("F meat.heat\n# a comment\nF(meat.heat\n")
    bad_label = tmp_path / "bad_label.txt"
    bad_label.write_text("F meat.hot\n")
    argv = [a.format(bad=bad, bad_label=bad_label) for a in argv]
    out = tmp_path / "out"
    code, _, err = _main([*argv, "--out", str(out)], capsys)
    assert code == 2
    assert message in err and "Traceback" not in err
    assert not (out / "results.jsonl").exists()


def test_a_directory_of_another_campaign_is_refused(small, capsys):
    out, _, _ = small
    code, _, err = _main(["--runs", "6", "--seed", "8", "--out", str(out)], capsys)
    assert code == 2 and "other options" in err and "seed" in err


# ---- the parts ---------------------------------------------------------------------------------------


def test_variants_keep_the_rules_and_rebuild_from_their_json(scene):
    rng = np.random.default_rng(0)
    for _ in range(200):
        v = draw_variant(scene, rng, 0.04, True, ("square", "circle"))
        v = Variant.from_json(json.loads(json.dumps(v.to_json())))
        varied = v.apply(scene)
        half = scene.square_side / 2
        xs = [loc.center[:2] for loc in varied.locations]
        for loc, home in zip(varied.locations, scene.locations):
            assert np.linalg.norm(loc.center[:2] - home.center[:2]) <= 0.04 + 1e-12
            lo = scene.table.center[:2] - scene.table.size[:2] / 2 + half
            hi = scene.table.center[:2] + scene.table.size[:2] / 2 - half
            assert np.all(lo <= loc.center[:2]) and np.all(loc.center[:2] <= hi)
        for i in range(len(xs)):
            for j in range(i):
                assert np.max(np.abs(xs[i] - xs[j])) >= scene.square_side + REGION_GAP
        starts = [o.initial for o in varied.objects]
        assert len(set(starts)) == len(starts) and varied.region_shape == v.shape


def test_random_tasks_are_co_safe_and_plan_with_the_drawn_number_of_transfers(scene):
    options = RandomTasks(depth=3, min_transfers=1, max_transfers=3)
    seen = set()
    for i in range(12):
        rng = np.random.default_rng([5, i])
        formula, k = random_task(scene, rng, options)
        assert (formula, k) == random_task(scene, np.random.default_rng([5, i]), options)  # deterministic
        f = spot.formula(formula)
        assert f.is_syntactic_guarantee() and spot.mp_class(f) == "G"  # Spot: a guarantee (co-safe) formula
        assert set(map(str, spot.atomic_prop_collect(f))) <= set(scene.propositions)
        result = plan_task(scene, formula)
        assert result.status == "plan" and len(result.plan.transfers) == k and 1 <= k <= 3
        seen.add(k)
    assert len(seen) >= 2


def test_the_transfers_a_run_will_ask_for_are_known_before_its_task_is_drawn():
    """The engines start long runs first by :meth:`CampaignSpec.expected_transfers`: it must be the number
    of transfers of the plan of the task that run then draws (checked by planning that task)."""
    spec = CampaignSpec((SCENES_DIR / "assistive.toml").read_text(), "assistive", seed=3, shuffle=True,
                        shapes=("square", "circle"), random=RandomTasks(3, 1, 4))
    counts = []
    for i in range(8):
        setup = spec.setup(i)
        counts.append(spec.expected_transfers(i))
        assert counts[-1] == setup.wanted_transfers == len(plan_task(setup.scene, setup.formula).plan.transfers)
    assert len(set(counts)) >= 2


@pytest.mark.parametrize(
    "k, n, expected",  # Newcombe (1998), Table I: Wilson score intervals without continuity correction
    [(81, 263, (0.2553, 0.3662)), (15, 148, (0.0624, 0.1605)), (0, 20, (0.0, 0.1611)), (1, 29, (0.0061, 0.1718))],
)
def test_wilson_interval_matches_published_values(k, n, expected):
    lo, hi = wilson(k, n)
    assert lo == pytest.approx(expected[0], abs=1e-4) and hi == pytest.approx(expected[1], abs=1e-4)


RUN_48 = {"centers": {"book": [0.29505, 0.38015], "cool": [-0.21987, -0.37834], "heat": [-0.20594, 0.38760],
                      "pen": [0.30611, -0.33991], "pers1": [0.48009, 0.11939], "pers2": [0.47479, -0.09071],
                      "prep": [0.01065, 0.42958], "wait": [-0.00056, -0.41246]},
          "placement": {"book": "pen", "meat": "heat", "pen": "book", "salad": "wait"}, "shape": "circle"}
"""Run 48 of the seed-1 assistive campaign: carrying the pen from book to cool passes by the salad at wait."""


def test_a_carried_object_keeps_clear_of_resting_ones(scene):
    """The failure class the first campaign found (the object cylinders guard the end-effector point
    only): carrying the pen knocked the salad off its region. The held-object guard W(c_j^held) keeps
    the salad where it was, read from MuJoCo."""

    varied = Variant.from_json(RUN_48).apply(scene)
    planning, execution = run(varied, "F pen.cool")
    assert execution.executed, execution.failure
    salad = np.array(execution.final_objects["salad"]["position"])
    assert np.linalg.norm(salad[:2] - np.array(RUN_48["centers"]["wait"])) < 1e-3
    assert execution.final_objects["salad"]["location"] == "wait"


def test_disturbances_are_drawn_per_run_at_free_locations():
    text = (SCENES_DIR / "assistive.toml").read_text()
    spec = CampaignSpec(text, "assistive", seed=3, shuffle=True, tasks=("F meat.heat",), disturb_rate=2.0)
    quiet = CampaignSpec(text, "assistive", seed=3, shuffle=True, tasks=("F meat.heat",))
    counts = []
    for i in range(40):
        setup = spec.setup(i)
        assert setup.disturbances == spec.setup(i).disturbances  # fixed by (seed, index)
        assert quiet.setup(i).variant == setup.variant and quiet.setup(i).disturbances == ()
        starts = set(setup.variant.placement.values())
        for d in setup.disturbances:
            assert 1.0 <= d.time <= 20.0 and d.object in setup.scene.object_names and d.where not in starts
        assert [d.time for d in setup.disturbances] == sorted(d.time for d in setup.disturbances)
        counts.append(len(setup.disturbances))
    assert 1.0 < np.mean(counts) < 3.0


def test_success_plots_take_groups_that_all_succeeded():
    """A group at 100% (the interval's end rounds just below the rate) is drawn, not refused."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from core.campaign.plots import _bars
    from core.campaign.summary import wilson

    groups = {n: {"rate": 1.0, "ci95": wilson(n, n), "successes": n, "runs": n} for n in (86, 144, 155)}
    fig, ax = plt.subplots()
    _bars(ax, groups, "all succeeded", "runs")
    plt.close(fig)


def test_an_object_a_person_moved_is_not_counted_misplaced(scene):
    """The physics check compares each object with where the plan leaves it, except what a person moved
    (the task loop's end check judges those): the meat found in cool instead of prep is misplaced,
    unless a person put it there."""
    from core.campaign.runner import _misplaced

    planning = plan_task(scene, "F(salad.pers)")
    final = {o: {"location": loc} for o, loc in planning.plan.final_placement.items()}
    final["meat"] = {"location": "cool"}
    report = {"final_objects": final}
    assert _misplaced(planning, report) == {"meat": [planning.plan.final_placement["meat"], "cool"]}
    assert _misplaced(planning, report, {"meat"}) == {}


def test_the_progress_bar_counts_runs_and_successes():
    import io

    from core.campaign.progress import Progress

    out = io.StringIO()
    bar = Progress(4, 1, 1, stream=out)
    for ok in (True, False, True):
        bar.update(ok)
    bar.close()
    last = out.getvalue().replace("\r", "\n").strip().splitlines()[-1]
    assert "4/4" in last and "3 ok (75.0%)" in last, last

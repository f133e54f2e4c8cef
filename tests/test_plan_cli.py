"""python -m core.plan: exit codes 0/1/2, --json object, --prune, scene by name or path, no tracebacks."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from core.plan import main
from core.planning.planner import THESIS_TASKS

ROOT = Path(__file__).resolve().parent.parent
KITCHEN = Path(__file__).parent / "scenes" / "kitchen3.toml"


def run(capsys, *argv):
    """main() in-process: (exit code, stdout, stderr); argparse's own errors exit via SystemExit."""
    try:
        code = main(list(argv))
    except SystemExit as e:
        code = e.code
    out = capsys.readouterr()
    return code, out.out, out.err


def test_plan_readable(capsys):
    code, out, err = run(capsys, "--scene", "assistive", THESIS_TASKS[1])
    assert code == 0 and err == ""
    assert "automaton: 3 states, 5 edges" in out
    assert "4 transfers, 29 product edges" in out and "move the meat from prep to heat" in out


def test_plan_json_object(capsys):
    code, out, _ = run(capsys, "--json", "--prune", THESIS_TASKS[4])
    assert code == 0
    j = json.loads(out)
    assert set(j) == {"formula", "satisfiable", "dfa", "plan", "stats"}
    assert j["satisfiable"] is True and j["dfa"] == {"states": 28, "edges": 128, "initial": 1, "goal": [0]}
    assert set(j["plan"]) == {"transfers", "nodes", "actions", "action_nodes"} and len(j["plan"]["nodes"]) == 58
    assert all(set(t) == {"object", "from", "to"} for t in j["plan"]["transfers"])
    assert set(j["stats"]) == {"explored", "seconds", "lower_bound", "gap", "bound"} and j["stats"]["seconds"] > 0


def test_prune_reports_both_sizes(capsys):
    code, out, _ = run(capsys, "--prune", THESIS_TASKS[4])
    assert code == 0 and "28 states, 128 edges (pruned from 28 states, 218 edges)" in out


def test_no_plan_exits_1(capsys):
    code, out, _ = run(capsys, "F(meat.heat & meat.cool)")
    assert code == 1 and "no plan: the formula needs the meat in two places at once" in out
    code, out, err = run(capsys, "--json", "F(meat.heat & meat.cool)")
    assert code == 1 and json.loads(out)["plan"] is None and "two places" in err


@pytest.mark.parametrize(
    "argv, message",
    [
        (["F(meat.heat &"], "syntax error"),
        (["F apple.heat"], "no object 'apple'"),
        (["F meat.hot"], "no label 'hot'"),
        (["F(" + " | ".join(["meat.heat"] * 300) + ")"], "characters"),
        (["--scene", "nowhere", "F meat.heat"], "no scene 'nowhere'"),
        (["--scene", str(ROOT / "pyproject.toml"), "F meat.heat"], "invalid scene"),
        ([], "required: FORMULA"),
        (["--frobnicate", "F meat.heat"], "unrecognized arguments"),
    ],
)
def test_bad_input_exits_2_with_a_message(capsys, argv, message):
    code, _, err = run(capsys, *argv)
    assert code == 2 and message in err and "Traceback" not in err


def test_syntax_error_points_at_spots_position(capsys):
    code, _, err = run(capsys, "F(meat-heat)")
    lines = err.splitlines()
    assert code == 2 and lines[1].strip() == "F(meat-heat)" and lines[2].index("^") - lines[1].index("F") == 6


def test_scene_path(capsys):
    code, out, _ = run(capsys, "--scene", str(KITCHEN), "F(cup.oven & X F plate.sink)")
    assert code == 0 and "move the cup from sink to oven" in out


def test_module_entry_point_has_no_traceback():
    for formula, want in [(THESIS_TASKS[1], 0), ("F(meat.heat & meat.cool)", 1), ("G meat.heat", 1), ("G F book.pers", 0), ("F(meat.heat", 2)]:
        p = subprocess.run([sys.executable, "-m", "core.plan", "--scene", "assistive", formula],
                           cwd=ROOT, capture_output=True, text=True, timeout=60)
        assert p.returncode == want and "Traceback" not in p.stderr
    p = subprocess.run([sys.executable, "-m", "core.plan", "--scene", "nowhere", "F meat.heat"],
                       cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and "no scene" in p.stderr and "Traceback" not in p.stderr

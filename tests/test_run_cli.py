"""``python -m core.run`` and ``python -m core.report``: the JSON contract, traces, figures, bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest

from core import report as report_cli
from core import run as run_cli
from core.execution.trace import Trace, TraceError

ONE_TRANSFER = "F meat.heat"


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """One headless run of a one-transfer task with its trace saved in both formats."""
    d = tmp_path_factory.mktemp("run")
    npz = d / "trace.npz"
    code = run_cli.main(["--json", "--regions", "circle", "--trace", str(npz), ONE_TRANSFER])
    trace = Trace.load(npz)
    jsonl = trace.save(d / "trace.jsonl")
    return code, npz, jsonl, trace


def test_run_json_has_the_contract_keys(capsys):
    code = run_cli.main(["--json", "--relax", "place", ONE_TRANSFER])
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out["relax"] == "place"
    for key in ("satisfiable", "executed", "failure", "final_objects", "regions", "min_signed_distance", "sim_seconds", "wall_seconds"):
        assert key in out
    assert out["satisfiable"] is True and out["executed"] is True and out["failure"] is None
    assert out["final_objects"]["meat"]["location"] == "heat"
    assert len(out["final_objects"]["meat"]["position"]) == 3
    assert out["final_objects"]["salad"]["location"] == "wait"
    assert set(out["regions"]) == {"prep", "heat", "cool", "wait", "book", "pers1", "pers2", "pen"}
    assert out["regions"]["pers2"] == {"label": "pers", "center": [0.464, -0.124, 0.0], "shape": "square", "size": 0.2}
    assert {"table", "right_wall", "front_wall", "robot_axis", "square_1"} <= set(out["min_signed_distance"])
    assert 5.0 < out["sim_seconds"] < 30.0 and out["wall_seconds"] > 0


def test_an_unsatisfiable_task_exits_1_with_the_reason(capsys):
    code = run_cli.main(["--json", "F(meat.heat & meat.pers)"])
    out = json.loads(capsys.readouterr().out)
    assert code == 1
    assert out["satisfiable"] is False and out["executed"] is False
    assert "two places at once" in out["failure"]["message"]
    assert out["final_objects"]["meat"]["location"] == "prep"


def test_an_execution_failure_names_the_action_and_the_reason(capsys):
    code = run_cli.main(["--action-time-limit", "0.2", ONE_TRANSFER])
    out = capsys.readouterr().out
    assert code == 1
    assert "FAILED" in out
    assert "action 1 (pre move meat @ prep)" in out and "ran out of time" in out


@pytest.mark.parametrize(
    "argv, message",
    [
        (["F(meat.hot)"], "no label 'hot'"),
        (["F(meat.heat"], "invalid formula"),
        (["--regions", "hexagon", "F meat.heat"], "invalid choice"),
        (["--trace", "out.csv", "F meat.heat"], "use a .npz or .jsonl"),
        (["--scene", "nowhere", "F meat.heat"], "invalid scene"),
        (["--action-time-limit", "0", "F meat.heat"], "must be positive"),
        (["--relax", "most", "F meat.heat"], "invalid choice"),
    ],
)
def test_bad_input_exits_2_with_a_message_and_no_traceback(argv, message, capsys):
    try:
        code = run_cli.main(argv)
    except SystemExit as e:  # argparse's own errors
        code = e.code
    assert code == 2
    err = capsys.readouterr().err
    assert message in err
    assert "Traceback" not in err


def test_traces_round_trip_through_npz_and_jsonl(recorded):
    code, npz, jsonl, trace = recorded
    assert code == 0
    a, b = Trace.load(npz), Trace.load(jsonl)
    assert a.meta == b.meta and a.events == b.events
    assert a.meta["formula"] == ONE_TRANSFER and a.meta["region_shape"] == "circle"
    for key in ("time", "q", "ee_position", "ee_rotation", "action_index", "cone_angle", "held", "object_position", "region_center"):
        np.testing.assert_allclose(a.arrays[key], b.arrays[key], err_msg=key)
    assert set(a.distance_labels) == set(b.distance_labels)
    for label in a.distance_labels:
        np.testing.assert_allclose(a.distance(label), b.distance(label), err_msg=label)
    kinds = [e["kind"] for e in a.events]
    assert kinds.count("grasp") == 1 and kinds.count("place") == 1 and "region_of_interest" in kinds
    t = a.arrays["time"]
    assert np.all(np.diff(t) >= 0) and t[-1] > 5.0 and len(t) == len(a)  # an action's last sample and the next's first share a time
    assert np.isnan(a.distance("point_cone")[0])  # inactive outside the relaxed hold
    with pytest.raises(TraceError, match="read-only"):
        a.append({})


def test_bad_trace_files_are_clear_errors(tmp_path):
    with pytest.raises(TraceError, match="no trace file"):
        Trace.load(tmp_path / "missing.npz")
    bad = tmp_path / "bad.jsonl"
    bad.write_text("not json\n")
    with pytest.raises(TraceError, match="not a readable taskrelax trace"):
        Trace.load(bad)
    with pytest.raises(TraceError, match="use a .npz or .jsonl"):
        Trace().save(tmp_path / "x.txt")


def test_report_writes_the_figures(recorded, tmp_path, capsys):
    _, npz, jsonl, _ = recorded
    out = tmp_path / "figs"
    assert report_cli.main([str(jsonl), "--out", str(out)]) == 0
    names = {p.name for p in out.glob("*.png")}
    assert {"path_1_meat_heat.png", "planes.png", "objects.png", "robot_axis.png", "line_cone.png", "joints.png", "region.png"} <= names
    assert all(p.stat().st_size > 10_000 for p in out.glob("*.png"))
    relaxed = Trace.load(npz).meta["actions"].index(
        {"kind": "relaxed_hold", "object": "meat", "location": "heat", "transfer": 0}
    )
    one = tmp_path / "one"
    assert report_cli.main([str(npz), "--out", str(one), "--action", str(relaxed)]) == 0
    assert (one / "path_1_meat_heat.png").exists()


def test_report_bad_input(tmp_path, capsys, recorded):
    assert report_cli.main([str(tmp_path / "none.npz"), "--out", str(tmp_path)]) == 2
    assert "no trace file" in capsys.readouterr().err
    assert report_cli.main([str(recorded[1]), "--out", str(tmp_path), "--action", "99"]) == 2
    assert "the trace has actions 0..7" in capsys.readouterr().err

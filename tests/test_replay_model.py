"""The replay's model without a browser: strict trace reading (malformed, truncated, older format:
refused naming the line), the timeline's state at any time against the recorded samples, a failed
run opening at its failure, and the campaign index (filter, sort, torn and bad lines)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from core import run as run_cli
from core.campaign.index import FAILURES, SUCCESS, CampaignIndex
from core.campaign.results import CampaignDirError
from core.execution.timeline import Timeline
from core.execution.trace import TRACE_FORMAT, Trace, TraceError
from core.execution.trace_reader import read_trace
from core.planning.ltl import Automaton

FORMULA = "F meat.heat"


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Two real headless runs of one transfer: one that succeeds, one that runs out of time in its
    first action; each with its --json report and its trace (.jsonl and .npz)."""
    d = tmp_path_factory.mktemp("replay")
    out = {}
    for name, extra in (("ok", []), ("fail", ["--action-time-limit", "1.0"])):
        jsonl = d / f"{name}.jsonl"
        report = d / f"{name}.json"
        import contextlib
        import io

        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            run_cli.main(["--json", "--trace", str(jsonl), *extra, FORMULA])
        report.write_text(buf.getvalue())
        npz = Trace.load(jsonl).save(d / f"{name}.npz")
        out[name] = (jsonl, npz, json.loads(buf.getvalue()))
    return out


def _lines(path: Path) -> list[str]:
    return path.read_text().splitlines(keepends=True)


def test_a_recorded_trace_says_its_format_and_reads_back_strictly(runs):
    jsonl, npz, _ = runs["ok"]
    assert json.loads(_lines(jsonl)[0])["header"]["format"] == TRACE_FORMAT
    a, b = read_trace(jsonl), read_trace(npz)
    assert len(a) == len(b) == len(Trace.load(jsonl))
    np.testing.assert_allclose(a.arrays["q"], b.arrays["q"])


def test_a_malformed_line_is_refused_naming_it(runs, tmp_path):
    lines = _lines(runs["ok"][0])
    bad = tmp_path / "malformed.jsonl"
    bad.write_text("".join(lines[:4] + ['{"time": 0.02, "q": [0, 0,\n'] + lines[5:]))
    with pytest.raises(TraceError, match=r"line 5: not JSON"):
        read_trace(bad)
    row = json.loads(lines[2])
    del row["q"]
    bad.write_text("".join(lines[:2] + [json.dumps(row) + "\n"] + lines[3:]))
    with pytest.raises(TraceError, match=r"line 3: the sample has no 'q'"):
        read_trace(bad)
    row = json.loads(lines[3])
    row["time"] = -1.0
    bad.write_text("".join(lines[:3] + [json.dumps(row) + "\n"] + lines[4:]))
    with pytest.raises(TraceError, match=r"line 4: time runs backwards"):
        read_trace(bad)
    row = json.loads(lines[3])
    row["action_index"] = 99
    bad.write_text("".join(lines[:3] + [json.dumps(row) + "\n"] + lines[4:]))
    with pytest.raises(TraceError, match=r"line 4: 'action_index' 99 is not an action"):
        read_trace(bad)


def test_a_truncated_trace_is_refused_naming_the_line_it_ends_in(runs, tmp_path):
    text = runs["ok"][0].read_text()
    lines = text.splitlines(keepends=True)
    cut = tmp_path / "truncated.jsonl"
    cut.write_text("".join(lines[:40]) + lines[40][: len(lines[40]) // 2])
    with pytest.raises(TraceError, match=r"line 41: truncated"):
        read_trace(cut)
    header_only = tmp_path / "header.jsonl"
    header_only.write_text(lines[0])
    with pytest.raises(TraceError, match="no samples"):
        read_trace(header_only)
    npz = runs["ok"][1].read_bytes()
    broken = tmp_path / "truncated.npz"
    broken.write_bytes(npz[: len(npz) // 2])
    with pytest.raises(TraceError, match="truncated or damaged"):
        read_trace(broken)


def test_a_trace_of_an_older_format_is_refused_at_line_1(runs, tmp_path):
    lines = _lines(runs["ok"][0])
    first = json.loads(lines[0])
    del first["header"]["format"]  # what every trace written before format 2 looks like
    old = tmp_path / "old.jsonl"
    old.write_text(json.dumps(first) + "\n" + "".join(lines[1:]))
    with pytest.raises(TraceError, match=r"line 1: a trace of format 1, older than this studio's 2"):
        read_trace(old)
    assert len(Trace.load(old)) == len(lines) - 1  # core.report still reads it
    # the same in an .npz
    header = np.load(runs["ok"][1])["__header__"]
    h = json.loads(str(header))
    del h["format"]
    old_npz = tmp_path / "old.npz"
    arrays = dict(np.load(runs["ok"][1]))
    arrays["__header__"] = np.array(json.dumps(h))
    np.savez_compressed(old_npz, **arrays)
    with pytest.raises(TraceError, match=r"entry '__header__': a trace of format 1"):
        read_trace(old_npz)


def test_the_state_at_any_time_is_the_recorded_sample_at_or_before_it(runs):
    trace = read_trace(runs["ok"][0])
    tl = Timeline(trace)
    a = trace.arrays
    rng = np.random.default_rng(3)
    for t in rng.uniform(tl.start, tl.end, 25):
        s = tl.state_at(t)
        i = int(np.flatnonzero(a["time"] <= t)[-1])
        assert s.sample == i and s.time <= t
        np.testing.assert_array_equal(s.q, a["q"][i])
        np.testing.assert_array_equal(s.objects["meat"][0], a["object_position"][i, trace.meta["objects"].index("meat")])
        assert s.action == trace.meta["actions"][a["action_index"][i]]
    assert tl.state_at(-5.0).sample == 0 and tl.state_at(1e9).sample == len(trace) - 1
    # the relaxed hold has its trunk, over the target region of the recorded event
    hold = next(i for i, act in enumerate(tl.actions) if act["kind"] == "relaxed_hold")
    t0, t1 = tl.action_span(hold)
    s = tl.state_at((t0 + t1) / 2)
    assert s.region_of_interest is not None
    heat = trace.meta["locations"].index("heat")
    off = np.asarray(s.region_of_interest.center[:2]) - a["region_center"][0, heat][:2]
    assert np.abs(off).max() < trace.meta["regions"]["heat"]["size"] / 2  # a target inside the region
    assert any(k.startswith(("square", "point_cone")) for k in s.distances)  # the trunk's constraint is active
    # the automaton: Spot's own automaton of the formula reads the goal at the end, not before
    aut = Automaton.from_formula(FORMULA, prune=bool(trace.meta.get("prune")))
    assert tl.automaton_state_at(tl.start) not in aut.goal
    assert tl.automaton_state_at(tl.end) in aut.goal


def test_a_failed_run_opens_at_its_failure_on_the_failed_action(runs):
    jsonl, _, report = runs["fail"]
    tl = Timeline(read_trace(jsonl))
    failure = report["failure"]
    assert tl.failure is not None and tl.failure["reason"] == failure["reason"] == "time_limit"
    assert tl.opening_time == pytest.approx(failure["time"])
    assert tl.state_at(tl.opening_time).action_index == failure["action_index"]
    assert [m.kind for m in tl.marks] == ["failure"]


def _row(index, reason, margin, shape="square", transfers=1):
    return {"index": index, "formula": f"F meat.heat & {index}", "variant": {"shape": shape}, "transfers": transfers,
            "reason": reason, "message": None if reason is None else f"{reason} msg",
            "min_signed_distance": {"table": 0.01, "approach_cone": margin}, "sim_seconds": 9.0}


def test_the_campaign_index_filters_by_reason_and_sorts_any_column(tmp_path):
    rows = [_row(0, None, 0.004), _row(1, "stalled", -0.002, "circle", 3), _row(2, None, 0.001, transfers=2),
            _row(3, "violated", 0.02, "circle")]
    (tmp_path / "results.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    idx = CampaignIndex.read(tmp_path)
    assert idx.reasons == {SUCCESS: 2, "stalled": 1, "violated": 1}
    assert [r.index for r in idx.select(FAILURES)] == [1, 3]
    assert [r.index for r in idx.select("stalled")] == [1]
    assert [r.index for r in idx.select(sort="worst_margin")] == [1, 2, 0, 3]
    assert [r.index for r in idx.select(sort="transfers", descending=True)] == [1, 2, 0, 3]
    assert [r.index for r in idx.select(sort="shape")][:2] == [1, 3]
    assert idx.row(1).worst_constraint == "approach_cone" and idx.row(1).worst_margin == -0.002
    with pytest.raises(ValueError, match="no column"):
        idx.select(sort="colour")
    assert idx.trace_of(1) is None
    (tmp_path / "runs" / "1").mkdir(parents=True)
    (tmp_path / "runs" / "1" / "trace.npz").write_bytes(b"")
    assert idx.trace_of(1) == tmp_path / "runs" / "1" / "trace.npz"


def test_the_campaign_index_skips_a_torn_last_line_without_touching_the_file_and_names_a_bad_one(tmp_path):
    text = json.dumps(_row(0, None, 0.1)) + "\n" + json.dumps(_row(1, None, 0.1))[:30]
    (tmp_path / "results.jsonl").write_text(text)
    idx = CampaignIndex.read(tmp_path)
    assert [r.index for r in idx.rows] == [0] and "line 2: torn" in idx.skipped[0]
    assert (tmp_path / "results.jsonl").read_text() == text  # read-only
    (tmp_path / "results.jsonl").write_text("not json\n")
    with pytest.raises(CampaignDirError, match="line 1 is not a campaign row"):
        CampaignIndex.read(tmp_path)
    (tmp_path / "empty").mkdir()
    with pytest.raises(CampaignDirError, match="holds no results.jsonl"):
        CampaignIndex.read(tmp_path / "empty")
    with pytest.raises(CampaignDirError, match="is not a directory"):
        CampaignIndex.read(tmp_path / "nowhere")

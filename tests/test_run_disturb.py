"""``python -m core.run --disturb``: a scripted person, the replans in the JSON, bad input exit 2."""

import json

import pytest

from core.run import main


@pytest.mark.parametrize("bad", ["junk", "x:salad:pers2", "-2:salad:pers2", "1:soup:pers2", "1:salad:moon", "1:salad:5,5"])
def test_a_malformed_disturbance_exits_2_before_anything_runs(capsys, bad):
    assert main([f"--disturb={bad}", "F salad.pers"]) == 2
    err = capsys.readouterr().err
    assert "--disturb" in err and "Traceback" not in err


@pytest.mark.sim
def test_a_disturbed_run_reports_its_replans_and_observations(capsys):
    code = main(["--json", "--disturb", "0.5:salad:pers2", "--disturb", "0.5:meat:heat", "F(meat.heat & salad.pers & X F meat.pers)"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out["executed"], out["failure"]
    r = out["replans"][0]
    assert set(r) >= {"time", "cause", "placement", "automaton_state", "transfers", "seconds"}
    assert "by hand" in r["cause"] and r["placement"]["salad"] == "pers2" and r["placement"]["meat"] == "heat"
    assert [t["object"] for t in r["transfers"]][-1] == "meat"  # only serving the meat is left (and making room)
    assert out["observed"][0]["placement"] == {"meat": "prep", "salad": "wait", "book": "pers1", "pen": "pen"}
    assert out["observed"][-1]["placement"]["meat"] == out["final_objects"]["meat"]["location"] in ("pers1", "pers2")
    assert all(o["tilt_deg"] < 10 for o in out["final_objects"].values())


@pytest.mark.sim
def test_a_violated_task_fails_with_exit_1(capsys):
    code = main(["--json", "--disturb", "0.3:meat:heat", "(!meat.heat U salad.pers) & F meat.heat"])
    out = json.loads(capsys.readouterr().out)
    assert code == 1 and out["failure"]["reason"] == "violated"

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


def test_cycles_below_one_exit_2(capsys):
    assert main(["--cycles", "0", "G F book.pers"]) == 2
    err = capsys.readouterr().err
    assert "--cycles 0" in err and "at least 1 turn" in err and "Traceback" not in err


@pytest.mark.sim
def test_a_standing_order_runs_its_cycles_and_reports_its_lasso_and_word(capsys):
    from oracles import lasso_satisfies

    formula = "G F book.pers"
    code = main(["--json", "--cycles", "2", "--disturb", "0.5:book:book", formula])
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out["executed"] and out["standing"], out["failure"]
    assert set(out) >= {"prefix", "cycle", "cycles_done", "word", "turns", "cycle_transfers", "automaton_states"}
    assert out["cycles_done"] == 2 and len(out["turns"]) == 2
    assert out["cycle"] and all(set(n) == {"action", "ee", "held", "placement", "dfa_state"} for n in out["prefix"] + out["cycle"])
    assert out["replans"][0]["cause"] == "the book was moved from pers1 to book by hand"
    assert [t["to"] for t in out["replans"][0]["transfers"]] in (["pers1"], ["pers2"])
    assert out["final_objects"]["book"]["location"] in ("pers1", "pers2")
    start, end = out["turns"][-1]
    word = [set(x) for x in out["word"]]
    assert lasso_satisfies(formula, word[: start + 1], word[start + 1 : end + 1])
    assert word[1] == set()  # the person's change, read as it was seen


@pytest.mark.sim
def test_a_violated_standing_order_fails_with_exit_1(capsys):
    argv = ["--json", "--cycles", "3", "--disturb", "0.2:book:book", "--disturb", "0.4:meat:pers1", "--disturb", "0.6:salad:pers2",
            "G !(meat.pers & salad.pers)"]
    code = main(argv)
    out = json.loads(capsys.readouterr().out)
    assert code == 1 and out["failure"]["reason"] == "violated" and out["cycles_done"] == 0
    assert out["word"][-1] == ["meat.pers", "salad.pers"]

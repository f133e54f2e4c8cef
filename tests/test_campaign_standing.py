"""Campaigns of standing orders (``--random --standing``, issue 22): random non-co-safe formulas,
each run the prefix and two turns of its cycle with people moving things, judged by Spot on the
observed lasso read from where MuJoCo has the objects resting."""

from __future__ import annotations

import numpy as np
import pytest
import spot
from oracles import physics_letters

from core.campaign import __main__ as campaign_cli
from core.campaign.lasso_check import STANDING_CYCLES, lasso_text, observed_lasso_accepted
from core.campaign.runner import run_one
from core.campaign.spec import CampaignSpec
from core.campaign.tasks import RandomTasks, random_task
from core.planning import load_scene
from core.planning.planner import plan_task
from core.run import run
from core.scene import SCENES_DIR


@pytest.fixture(scope="module")
def scene():
    return load_scene("assistive")


def test_random_standing_orders_are_not_co_safe_and_plan_as_lassos_of_the_drawn_size(scene):
    options = RandomTasks(depth=2, min_transfers=1, max_transfers=3, standing=True)
    for i in range(6):
        formula, k = random_task(scene, np.random.default_rng([9, i]), options)
        assert (formula, k) == random_task(scene, np.random.default_rng([9, i]), options)  # deterministic
        f = spot.formula(formula)
        assert not (f.is_syntactic_guarantee() or spot.mp_class(f) in ("G", "B")), formula  # Spot: not co-safe
        result = plan_task(scene, formula)
        assert result.lasso is not None
        assert len(result.lasso.lead.transfers) + len(result.lasso.turn.transfers) == k and 1 <= k <= 3


def test_the_lasso_verdict_is_spots_and_can_say_no():
    book = [{"book.pers"}]
    assert observed_lasso_accepted("G F book.pers", [set(), {"book.pers"}], [(0, 1)])
    assert not observed_lasso_accepted("G F book.pers", [{"book.pers"}, set()], [(0, 1)])  # the book left for good
    assert not observed_lasso_accepted("G F book.pers", book, [])  # no turn done: nothing observed to judge
    assert observed_lasso_accepted("G F book.pers", book, [(0, 0)])  # a resting turn keeps its letter
    assert not observed_lasso_accepted("G !(meat.pers & salad.pers)", [{"meat.pers", "salad.pers"}], [(0, 0)])
    assert lasso_text(["a", "b"], [{"a"}], [{"b"}, set()]) == "a & !b; cycle{!a & b; !a & !b}"


@pytest.mark.sim
def test_a_standing_run_makes_two_turns_with_a_person_and_spot_accepts_the_physics_lasso(tmp_path):
    spec = CampaignSpec(scene_text=(SCENES_DIR / "assistive.toml").read_text(), scene_source="assistive", seed=3,
                        shuffle=True, shapes=("square", "circle"), random=RandomTasks(2, 1, 3, standing=True),
                        disturb_rate=1.0)
    index = 1
    setup = spec.setup(index)
    assert setup.disturbances, "the test wants a person in this run"
    row = run_one(spec, index, trace_path=tmp_path / "t.jsonl")
    assert row["standing"] and row["reason"] is None, row["message"]
    assert row["cycles_done"] == STANDING_CYCLES and row["lasso_accepted"]
    # the oracle again, from physics alone: the letters where MuJoCo has the objects resting
    planning, res = run(setup.scene, setup.formula, disturbances=setup.disturbances, cycles=STANDING_CYCLES)
    props = sorted(str(p) for p in spot.atomic_prop_collect(spot.formula(setup.formula)))
    seen = [set(x) for _, x in physics_letters(res.trace, setup.scene, props)]
    start, end = res.standing["turns"][-1]
    word = [set(x) & set(props) for x in res.standing["word"]]
    destutter = [x for i, x in enumerate(word) if i == 0 or x != word[i - 1]]
    assert destutter == seen
    assert observed_lasso_accepted(setup.formula, word, res.standing["turns"])


def test_standing_with_a_tasks_file_is_refused(tmp_path, capsys):
    tasks = tmp_path / "t.txt"
    tasks.write_text("F meat.heat\n")
    code = campaign_cli.main(["--runs", "1", "--standing", "--tasks", str(tasks), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2 and "--standing draws random standing orders" in err and "Traceback" not in err


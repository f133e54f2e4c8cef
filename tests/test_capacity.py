"""Regions that hold several objects (thesis §7.2): the scene's capacities and the planner.

The planner is checked against the exhaustive search (optimality, plan / no plan) and Spot's
good-prefix verdict; the abstraction's state count against a breadth-first enumeration.
"""

import random
import tomllib
from pathlib import Path

import pytest
from oracles import is_good_prefix

from core.planning import load_scene, scene_from_dict
from core.planning.abstraction import Abstraction, placements
from core.planning.exhaustive import exhaustive_search
from core.planning.ltl import Automaton, TaskError, parse_task
from core.planning.planner import plan_task
from core.planning.product import search
from core.scene import SceneError, circle_fit, square_fit

SCENES = Path(__file__).parent / "scenes"


@pytest.fixture(scope="module")
def tidy():
    return load_scene(SCENES / "tidy_small.toml")


def letters(scene, plan):
    label = {loc.name: loc.label for loc in scene.locations}
    return [{f"{o}.{label[loc]}" for o, loc in n.placement.items() if loc in label} for n in plan.nodes]


# ---- scene ---------------------------------------------------------------------------------------


def _scene(**loc):
    data = tomllib.loads((SCENES / "tidy_small.toml").read_text())
    data["locations"]["box"].update(loc)
    return data


@pytest.mark.parametrize("bad, key", [(0, "capacity"), (1.5, "capacity"), (True, "capacity"), ("3", "capacity")])
def test_a_capacity_must_be_a_whole_number_of_at_least_one(bad, key):
    with pytest.raises(SceneError, match=rf"locations\.box\.{key}"):
        scene_from_dict(_scene(capacity=bad), "tidy.toml")


def test_a_capacity_that_cannot_fit_is_refused_naming_the_key():
    with pytest.raises(SceneError, match=r"locations\.box\.capacity.*do not surely fit"):
        scene_from_dict(_scene(capacity=5, square_side=0.30, circle_radius=0.15), "tidy.toml")
    # side 0.30: a 2 x 2 grid of half-diagonal disks (rho = 0.0566); radius 0.15 holds 4 (R >= 2.414 rho)
    assert square_fit(0.30, 0.08) == 4 and circle_fit(0.15, 0.08) == 4
    assert square_fit(0.20, 0.08) == 1 and circle_fit(0.10, 0.08) == 1  # the thesis's regions: one each
    scene_from_dict(_scene(capacity=4, square_side=0.30, circle_radius=0.15), "tidy.toml")


def test_more_objects_at_a_location_than_it_holds_are_refused():
    data = tomllib.loads((SCENES / "tidy_small.toml").read_text())
    for o in ("cup", "fork", "plate"):
        data["objects"][o]["at"] = "tray"
    with pytest.raises(SceneError, match=r"objects\.plate\.at.*already holds 'cup', 'fork' \(its capacity is 2\)"):
        scene_from_dict(data, "tidy.toml")
    data["objects"]["plate"]["at"] = "box"  # the box holds three: pen and plate fit
    s = scene_from_dict(data, "tidy.toml")
    assert s.initial_placement["plate"] == s.initial_placement["pen"] == "box"


def test_overlapping_regions_are_refused():
    data = tomllib.loads((Path(__file__).parents[1] / "scenes" / "assistive.toml").read_text())
    data["locations"]["heat"]["center"] = list(data["locations"]["cool"]["center"])
    data["locations"]["heat"]["center"][1] += 0.05
    with pytest.raises(SceneError, match="regions of heat and cool overlap"):
        scene_from_dict(data, "assistive.toml")


def test_per_location_sizes_default_to_the_scenes():
    s = load_scene("assistive")
    assert s.side_of("heat") == s.square_side and s.radius_of("heat") == s.circle_radius
    assert s.capacity_of("heat") == 1 and not s.shared_regions


# ---- planner -------------------------------------------------------------------------------------


def test_state_count_with_capacities_matches_breadth_first_search(tidy):
    A = Abstraction(tidy)
    assert A.node_count() == A.bfs_node_count()
    # objects in one region are not ordered: 4 objects over capacities 3, 2, 1, 1, 1
    assert placements([3, 2, 1, 1, 1], 4) == sum(1 for _ in _brute([3, 2, 1, 1, 1], 4))
    assert placements([1] * 8, 4) == 8 * 7 * 6 * 5


def _brute(caps, n):
    import itertools

    for assign in itertools.product(range(len(caps)), repeat=n):
        if all(assign.count(j) <= c for j, c in enumerate(caps)):
            yield assign


def test_a_region_takes_objects_up_to_its_capacity(tidy):
    res = plan_task(tidy, "F(cup.box & fork.box)")
    assert res.status == "plan" and len(res.plan.transfers) == 2  # the pen may stay: the box holds 3
    assert all(sum(1 for loc in n.placement.values() if loc == "box") <= 3 for n in res.plan.nodes)
    assert is_good_prefix("F(cup.box & fork.box)", letters(tidy, res.plan))
    res = plan_task(tidy, "F(cup.box & fork.box & plate.box & pen.box)")
    assert res.status == "no_plan" and "4 objects into box, which holds 3" in res.reason


def test_plans_with_capacities_are_optimal_against_the_exhaustive_search(tidy):
    A = Abstraction(tidy)
    props = list(tidy.propositions)
    rng = random.Random(11)
    checked = plans = 0
    while checked < 40:
        k = rng.randint(1, 3)
        parts = [f"{rng.choice(props)}" for _ in range(k)]
        text = rng.choice(["F({})", "F({}) & F(cup.tray)", "!cup.box U ({})", "F(({}) & X F pen.shelf)"]).format(" & ".join(parts))
        try:
            parse_task(text, tidy, cosafe=True)
        except TaskError:
            continue
        checked += 1
        a = Automaton.from_formula(text)
        ref = exhaustive_search(A, a)
        res = search(A, a)
        assert (res.status, res.edges) == (ref.status, ref.edges), text
        if res.status == "plan":
            plans += 1
            assert is_good_prefix(text, letters(tidy, plan_task(tidy, text).plan)), text
    assert plans >= 15


def test_replans_from_random_states_with_capacities_are_optimal(tidy):
    """Held and loose objects, shared regions, gripper anywhere: fast search == exhaustive search."""
    from core.planning.abstraction import LOOSE

    rng = random.Random(3)
    formulas = ["F(cup.box & fork.box & X F plate.tray)", "!pen.shelf U (cup.tray & fork.tray)", "F(pen.shelf & F(cup.box & plate.box))"]
    automata = {f: Automaton.from_formula(f) for f in formulas}
    objs, locs = tidy.object_names, tidy.location_names
    checked = 0
    for _ in range(60):
        text = rng.choice(formulas)
        a = automata[text]
        caps = {loc: tidy.capacity_of(loc) for loc in locs}
        placement = {}
        for o in objs:
            free = [loc for loc in locs if sum(1 for v in placement.values() if v == loc) < caps[loc]]
            placement[o] = rng.choice(free) if rng.random() > 0.15 else LOOSE
        held = rng.choice([None, None, *objs])
        if held:
            placement.pop(held)
        A = Abstraction.for_state(tidy, placement)
        start = A.initial_node(placement, held=held, gripper=rng.choice([*A.locations, "inter"]))
        z = a.step(a.initial, a.letter(A.true_propositions(start, a.propositions)))
        if z is None or not a.can_reach_goal(z):
            continue
        ref = exhaustive_search(A, a, start=start, state=z)
        res = search(A, a, start=start, state=z)
        assert (res.status, res.edges) == (ref.status, ref.edges), (text, placement, held)
        checked += 1
    assert checked >= 25

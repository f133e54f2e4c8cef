"""The tidy-up scene (scenes/tidy.toml, shared regions of thesis §7.2): its presets run end to end in
MuJoCo with the task loop, checked from physics (where the objects rest, upright, apart) and by
Spot's good-prefix verdict on the word the automaton read."""

import itertools

import numpy as np
import pytest
from oracles import is_good_prefix

from core.control.actions import WorldState
from core.planning import load_scene
from core.run import run

pytestmark = pytest.mark.sim

TITLES = ("Pens away", "Fruit, then cup", "Box of three")
CASES = [(title, shape, "all") for title in TITLES for shape in ("square", "circle")]
CASES += [("Box of three", "square", "place")]
"""Every preset in both region shapes at the default relax level, and the fullest one at the thesis's
level too (its exact hold to inter turns the gripper for the landing, :attr:`ActionSpec.turn_for_landing`)."""


@pytest.mark.parametrize("title, shape, relax", CASES)
def test_tidy_presets_run_to_the_end(title, shape, relax):
    scene = load_scene("tidy", regions=shape)
    task = scene.task(title)
    planning, res = run(scene, task.formula, relax=relax)
    assert res is not None and res.executed, res.failure if res is not None else planning.reason
    label = {loc.name: loc.label for loc in scene.locations}
    word = [{f"{o}.{label[loc]}" for o, loc in seen["placement"].items() if loc is not None} for seen in res.observed]
    assert is_good_prefix(task.formula, word)  # the placements observed in physics, in order, finish the task
    final = {f"{o}.{label[w['location']]}" for o, w in res.final_objects.items() if w["location"] is not None}
    assert final == word[-1]
    for name, w in res.final_objects.items():
        assert w["tilt_deg"] < 10.0, f"{name} tilted {w['tilt_deg']:.1f}°"
    # objects sharing a region rest at least one side apart, centre to centre
    for loc in scene.locations:
        inside = [np.asarray(w["position"]) for o, w in res.final_objects.items() if w["location"] == loc.name]
        assert len(inside) <= loc.capacity
        for a, b in itertools.combinations(inside, 2):
            assert np.linalg.norm(a[:2] - b[:2]) >= scene.object_size - 1e-3
    # what the task never moved stays where it stood, within 1 cm (the held-object guard keeps the carry clear)
    start = WorldState.initial(scene)
    moved = {o for seen in res.observed for o, loc in seen["placement"].items() if loc != scene.initial_placement[o]}
    for name, w in res.final_objects.items():
        if name not in moved:
            assert np.linalg.norm(np.asarray(w["position"]) - start.objects[name][:3, 3]) < 0.01, name
    worst = min(res.min_signed_distance.values())
    assert worst > -1e-3, res.min_signed_distance

"""The tidy-up scene (scenes/tidy.toml, shared regions of thesis §7.2): its presets run end to end in
MuJoCo with the task loop, checked from physics (where the objects rest, upright, apart) and by
Spot's good-prefix verdict on the word the automaton read."""

import itertools

import numpy as np
import pytest

from core.executor import region_of
from core.run import run
from core.scene import load_scene
from oracles import is_good_prefix

pytestmark = pytest.mark.sim

CASES = [("Fruit, then cup", "square"), ("Pens away", "circle")]
"""At the default relax level. Known to fail, named in the issue notes: "Pens away" with square regions
(the hold towards the box stalls on its point-cone), "Box of three" with circular ones (an object in
the box is knocked over and cannot be picked again) and with square ones (it finishes, but a
constraint reaches -1.4 mm and the approach cone -1.08 mrad); "Fruit, then cup" with circular ones
finishes with its free-space cone at -0.65 mm under MuJoCo 4.0.1 but -1.03 mm under 4.1.0."""


@pytest.mark.parametrize("title, shape", CASES)
def test_tidy_presets_run_to_the_end(title, shape):
    scene = load_scene("tidy", regions=shape)
    task = scene.task(title)
    planning, res = run(scene, task.formula)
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
    worst = min(res.min_signed_distance.values())
    assert worst > -1e-3, res.min_signed_distance

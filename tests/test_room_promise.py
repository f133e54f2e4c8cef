"""A plan keeps its promise of room (issue 19): on random starts of ``tidy`` (the apple somewhere in
the tray, the other objects at random spots of random locations, both region shapes) every plan the
planner returns with the room seen at the start is put down without ``region_full``.

The fast test walks each plan's transfers through the landing (:class:`LandingPlanner`, what the
relaxed hold lands in), every object coming to rest at the worst point of its free disk: the rim,
in a random direction. The MuJoCo test executes a few of these starts and reads the outcome from
physics.
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest

from core.campaign.tasks import RandomTasks, random_task
from core.control.actions import WorldState
from core.control.errors import RegionFull
from core.control.landing import LandingPlanner
from core.control.params import ConstraintParams
from core.planning import load_scene
from core.planning.planner import plan_task
from core.scene.packing import random_layout, random_point, target_distance
from core.scene.room import observed_room, start_room

L = 0.08


def random_start(seed: int):
    """tidy with random regions' shape, the apple in the tray and the others at distinct random
    locations (several may share a shared region), all at random free spots (:func:`random_layout`)."""
    rng = np.random.default_rng(seed)
    base = load_scene("tidy").with_regions(("square", "circle")[seed % 2])
    free = {loc.name: loc.capacity for loc in base.locations}
    free["tray"] -= 1
    at = {"apple": "tray"}
    for o in base.objects:
        if o.name == "apple":
            continue
        names = [n for n, c in free.items() if c > 0]
        at[o.name] = names[int(rng.integers(len(names)))]
        free[at[o.name]] -= 1
    scene = dataclasses.replace(base, objects=tuple(dataclasses.replace(o, initial=at[o.name]) for o in base.objects))
    layout = random_layout(scene, rng)
    scene = dataclasses.replace(scene, objects=tuple(dataclasses.replace(o, position=tuple(float(v) for v in layout[o.name]))
                                                     for o in scene.objects))
    return scene, rng


def walk(scene, plan, rng):
    """Put each transfer's object down where the landing sends it, at its free disk's rim (or anywhere
    in the whole target when the landing takes the thesis's relaxed hold); returns the final centres."""
    planner = LandingPlanner(scene, ConstraintParams())
    world = WorldState.initial(scene)
    for name, xy in start_layout(scene).items():
        world.objects[name][:2, 3] = xy
    for t in plan.transfers:
        world.held = t.object
        if t.dst is None:  # picked up and carried to the end
            del world.objects[t.object]
            break
        spot = planner.spot(t.dst, world)  # RegionFull: the plan promised room the geometry lacks
        if spot is None:
            size = scene.target_side_of(t.dst) if scene.region_shape == "square" else scene.target_radius_of(t.dst)
            xy = random_point(scene.region_shape, world.region(t.dst), size, rng)
        else:
            a = 2.0 * math.pi * float(rng.random())
            xy = spot.center[:2] + spot.radius * np.array([math.cos(a), math.sin(a)])
        world.objects[t.object][:2, 3] = xy
        world.placement[t.object] = t.dst
        world.held = None
    return {n: world.objects[n][:2, 3].copy() for n in scene.object_names if n in world.objects}


def start_layout(scene):
    return {o.name: np.array(o.position) for o in scene.objects}


@pytest.mark.parametrize("seed", range(32))
def test_a_plan_with_the_room_seen_never_runs_out_of_room(seed):
    scene, rng = random_start(seed)
    formula, _ = random_task(scene, rng, RandomTasks(3, 1, 4))
    for task in (formula, "F(pear.tray)", "F(pen.box & pencil.box & cup.box)", "F(apple.bowl & pear.bowl)"):
        res = plan_task(scene, task, room=start_room(scene), time_budget=20.0)
        if res.plan is None:
            assert res.status == "no_plan", res.reason
            continue
        try:
            final = walk(scene, res.plan, rng)
        except RegionFull as e:
            pytest.fail(f"{task}: the plan {[str(t) for t in res.plan.transfers]} ran out of room: {e}")
        for a, b in itertools.combinations(final, 2):  # footprints never overlap
            assert np.linalg.norm(final[a] - final[b]) >= L * math.sqrt(2) - 1e-9, (task, a, b)
        for o, loc in res.plan.final_placement.items():  # every centre inside its region's relaxed target
            if o not in final:
                continue
            size = scene.target_side_of(loc) if scene.region_shape == "square" else scene.target_radius_of(loc)
            assert target_distance(scene.region_shape, scene.location(loc).center, size, final[o][None])[0] <= 1e-9


def test_the_random_starts_include_the_apple_in_the_middle():
    """The starts draw the issue's case: some leave the tray no room beside the apple."""
    lacking = 0
    for seed in range(24):
        scene, _ = random_start(seed)
        rooms = observed_room(scene, start_layout(scene), scene.initial_placement)
        lacking += "tray" in rooms and rooms["tray"].now < rooms["tray"].capacity - 1
    assert lacking >= 3


CONTROL_CLASSES = ("stalled", "infeasible")
"""Failures of the approach beside a neighbour (issue 19, section 4), not of the room: a relaxed hold
wedged between a neighbour's guard and a narrow free disk's cone."""
SIM_SEEDS = (1, 2, 5, 6)
"""Random starts executed in MuJoCo (both shapes: odd seeds circle), the apple somewhere in the tray."""


@pytest.mark.sim
@pytest.mark.parametrize("seed", SIM_SEEDS)
def test_in_mujoco_a_plan_with_the_room_seen_puts_everything_down(seed):
    """The pear into the tray beside the apple wherever it lies, and a random task, executed: no
    ``region_full``, and from physics every object where the plan put it, footprints apart, upright,
    no constraint below -1 mm."""
    from core.run import run

    scene, rng = random_start(seed)
    formula, _ = random_task(scene, rng, RandomTasks(3, 1, 3))
    for task in ("F(pear.tray)", formula):
        planning, result = run(scene, task)
        assert planning.plan is not None, planning.reason
        assert result is not None
        if not result.executed:
            assert result.failure.reason != "region_full", f"{task}: the plan promised room: {result.failure}"
            if result.failure.reason in CONTROL_CLASSES:
                pytest.xfail(f"{task}: a known class of issue 19 section 4 (approaches between neighbours): {result.failure}")
            pytest.fail(f"{task}: {result.failure}")
        final = {n: np.array(o["position"][:2]) for n, o in result.final_objects.items()}
        for o, loc in planning.plan.final_placement.items():
            assert result.final_objects[o]["location"] == loc, (task, o)
        for a, b in itertools.combinations(final, 2):
            assert np.linalg.norm(final[a] - final[b]) >= L * math.sqrt(2) - 1e-3, (task, a, b)
        assert max(o["tilt_deg"] for o in result.final_objects.values()) < 2.0
        assert min(result.min_signed_distance.values()) >= -1e-3


def test_a_blocker_stays_while_an_object_put_down_beside_it_lies_there():
    """The apple in the tray leaves room for one; the pencil and the pear go in, the apple out. The
    pencil found its spot beside the apple, so the apple's leaving cannot promise the pear room:
    the apple goes first (the same number of transfers, the exhaustive search agrees)."""
    from core.planning.abstraction import Abstraction
    from core.planning.exhaustive import exhaustive_search
    from core.planning.ltl import Automaton, parse_task

    for shape in ("square", "circle"):
        scene = load_scene("tidy").with_regions(shape)
        scene = dataclasses.replace(scene, objects=tuple(dataclasses.replace(o, initial="tray" if o.name == "apple" else o.initial)
                                                         for o in scene.objects))
        rooms = start_room(scene)
        assert rooms["tray"].now == 1 and rooms["tray"].free[frozenset()] == 2 and not rooms["tray"].why
        a = Abstraction(scene, room=rooms)
        i = a.objects.index("apple")
        pl = a.placement()
        assert a.may_grasp(i, pl)
        beside = tuple("tray" if o == "pencil" else w for o, w in zip(a.objects, pl))
        assert not a.may_grasp(i, beside)  # the pencil lies where the apple left it room
        formula = "F(pencil.tray & pear.tray & apple.shelf)"
        res = plan_task(scene, "F(pencil.tray & pear.tray & !apple.tray)", room=rooms)
        assert res.plan.transfers[0].object == "apple", [str(t) for t in res.plan.transfers]
        for f in ("F(pencil.tray & pear.tray & !apple.tray)", formula):
            ref = exhaustive_search(a, Automaton.from_formula(parse_task(f, scene)))
            assert plan_task(scene, f, room=rooms).plan.edges == len(ref.path) - 1


def test_a_random_layout_campaign_starts_objects_anywhere_inside_and_replays_from_its_row():
    from core.campaign.spec import CampaignSpec
    from core.campaign.variants import Variant
    from core.scene import SCENES_DIR

    text = (SCENES_DIR / "tidy.toml").read_text()
    spec = CampaignSpec(text, "tidy", seed=7, shuffle=True, shapes=("square", "circle"), tasks=("F(pear.tray)",),
                        layout="random", disturb_rate=3.0)
    offsets, points = [], 0
    for index in range(12):
        setup = spec.setup(index)
        scene = setup.scene
        again = Variant.from_json(setup.variant.to_json()).apply(spec.base_scene)
        assert [o.position for o in again.objects] == [o.position for o in scene.objects]
        for o in scene.objects:
            loc = scene.location(o.initial)
            size = scene.target_side_of(loc.name) if scene.region_shape == "square" else scene.target_radius_of(loc.name)
            xy = np.array(o.position)
            assert target_distance(scene.region_shape, loc.center, size, xy[None])[0] <= 1e-9
            offsets.append(float(np.linalg.norm(xy - loc.center[:2])))
        for d in setup.disturbances:
            assert isinstance(d.where, tuple)
            points += 1
    assert max(offsets) > 0.03 and points > 0  # not the centres
    centres = CampaignSpec(text, "tidy", seed=7, shuffle=True, tasks=("F(pear.tray)",), disturb_rate=3.0)
    assert all(o.position is None for o in centres.setup(0).scene.objects)
    assert all(isinstance(d.where, str) for d in centres.setup(0).disturbances)


def test_generated_scenes_keep_the_ranges_are_valid_and_repeat():
    from core.campaign.generate import OBJECTS, GeneratorParams, generate_scene
    from core.campaign.spec import CampaignSpec
    from core.scene import SCENES_DIR
    from core.scene.writer import meaning

    base = load_scene("tidy")
    p = GeneratorParams()
    seen_caps, shapes_ok = set(), 0
    for seed in range(20):
        scene = generate_scene(base.data, np.random.default_rng(seed))
        assert p.objects[0] <= len(scene.objects) <= p.objects[1]
        assert p.locations[0] <= len(scene.locations) <= p.locations[1]
        assert set(scene.object_names) <= set(OBJECTS)
        assert len({loc.label for loc in scene.locations}) >= 2
        seen_caps |= {loc.capacity for loc in scene.locations}
        for shape in ("square", "circle"):  # both shapes hold the start (the loader checked it)
            scene.with_regions(shape)
            shapes_ok += 1
        again = generate_scene(base.data, np.random.default_rng(seed))
        assert meaning(again) == meaning(scene)
    assert seen_caps == {1, 2, 3} and shapes_ok == 40
    spec = CampaignSpec((SCENES_DIR / "tidy.toml").read_text(), "tidy", seed=7, generate=True, shapes=("square", "circle"),
                        random=RandomTasks(3, 1, 2), layout="random")
    names = {spec.setup(i).scene.name for i in range(3)}
    assert all(n.startswith("gen_") for n in names) and len(names) >= 2

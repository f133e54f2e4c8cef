"""Room from where objects really lie (issue 19): the room function against a brute-force packing
search, the abstraction's plans with it against the exhaustive search, the no-plan reason, the
scene validation of a start, and the landing's slot that keeps room.

The MuJoCo case (the apple in the middle of the tray) reads the outcome from physics.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import pathlib
import tomllib

import numpy as np
import pytest

from core.control.actions import WorldState
from core.control.landing import LANDING_FALLBACK
from core.control.params import ConstraintParams
from core.planning import load_scene, scene_from_dict
from core.planning.abstraction import Abstraction
from core.planning.exhaustive import exhaustive_search
from core.planning.ltl import Automaton, parse_task
from core.planning.planner import plan_task
from core.scene import SceneError
from core.scene.packing import (
    GUARD_MARGIN,
    LANDING_MIN,
    RoomGeometry,
    half_diagonal,
    initial_layout,
    keeping_slot,
    room,
    slot_grid,
)
from core.scene.room import observed_room

L = 0.08
R = half_diagonal(L)


def brute_force_room(shape, size, resting, geometry, limit, step):
    """Every subset of a coarse grid, checked pair by pair: the most pairwise-apart slots (up to limit)."""
    half = size / 2.0 if shape == "square" else size
    reach = half - geometry.landing
    n = int(math.floor(reach / step))  # the slot grid's points: multiples of step from the centre, and the edges
    ticks = sorted({*(np.arange(-n, n + 1) * step).tolist(), -reach, reach})
    pts = []
    for x in ticks:
        for y in ticks:
            if shape == "circle" and math.hypot(x, y) > reach + 1e-12:
                continue
            if all(math.hypot(x - p[0], y - p[1]) >= geometry.radius + R + geometry.margin + geometry.landing - 1e-12 for p in resting):
                pts.append((x, y))
    best = 0
    for k in range(1, limit + 1):
        if any(all(math.dist(a, b) >= geometry.pitch - 1e-12 for a, b in itertools.combinations(c, 2))
               for c in itertools.combinations(pts, k)):
            best = k
        else:
            break
    return best


@pytest.mark.parametrize("shape,size", [("square", 0.187), ("square", 0.147), ("circle", 0.093), ("circle", 0.0734)])
@pytest.mark.parametrize("resting", [[], [(0.0, 0.0)], [(0.03, 0.0)], [(0.05, 0.05)], [(-0.06, 0.02), (0.06, -0.02)]])
def test_room_is_the_brute_force_packing_on_small_grids(shape, size, resting):
    geometry = RoomGeometry(R, step=0.02)  # a coarse grid, so that every subset can be tried
    want = brute_force_room(shape, size, resting, geometry, 3, 0.02)
    got = room(shape, (0.0, 0.0), size, np.array(resting).reshape(-1, 2), [R] * len(resting), geometry, 3)
    if shape == "square":
        assert got == want
    else:  # a circle's slots add its rim, which the brute force does not sample: room only grows
        assert got >= want
        pts = [tuple(p) for p in slot_grid(shape, (0.0, 0.0), size, resting, [R] * len(resting), geometry)]
        exact = max((k for k in range(1, 4) for c in itertools.combinations(pts, k)
                     if all(math.dist(a, b) >= geometry.pitch - 1e-12 for a, b in itertools.combinations(c, 2))), default=0)
        assert got == exact


def test_room_geometry_is_the_landing_geometry():
    cp = ConstraintParams()
    assert GUARD_MARGIN == cp.guard_margin
    assert LANDING_MIN == pytest.approx(LANDING_FALLBACK[-1] * cp.landing_radius)


@pytest.mark.parametrize("shape", ["square", "circle"])
def test_a_slot_that_keeps_room_leaves_the_rest_of_the_capacity(shape):
    geometry = RoomGeometry(R)
    size = 0.30 - L * math.sqrt(2) if shape == "square" else 0.15 - L * math.sqrt(2) / 2
    resting = []
    for _ in range(3):
        keep = 3 - len(resting) - 1
        slot = keeping_slot(shape, (0.0, 0.0), size, resting, [R] * len(resting), geometry, keep, (0.3, 1.0), land=0.01)
        assert slot is not None
        # the object may land anywhere in its 10 mm disk: the rest must still fit from the disk's worst point
        for worst in (slot + [0.01, 0.0], slot - [0.0, 0.01]):
            assert room(shape, (0.0, 0.0), size, [*resting, worst], [R] * (len(resting) + 1), geometry, 3) >= keep
        resting.append(slot)
    assert min(np.linalg.norm(a - b) for a, b in itertools.combinations(resting, 2)) >= geometry.pitch - 1e-9


def tidy_with(shape: str, at: dict, positions: dict | None = None):
    scene = load_scene("tidy").with_regions(shape)
    objects = tuple(dataclasses.replace(o, initial=at.get(o.name, o.initial), position=(positions or {}).get(o.name))
                    for o in scene.objects)
    return dataclasses.replace(scene, objects=objects)


def middle_of_tray(shape: str):
    scene = tidy_with(shape, {"apple": "tray"}, {"apple": (0.06, -0.43)})
    return scene, observed_room(scene, initial_layout(scene), scene.initial_placement)


@pytest.mark.parametrize("shape", ["square", "circle"])
def test_an_apple_in_the_middle_of_the_tray_leaves_no_room_and_a_shift_makes_it(shape):
    scene, rooms = middle_of_tray(shape)
    assert set(rooms) == {"tray"} and rooms["tray"].now == 0
    assert "the apple lies in its middle" in rooms["tray"].why
    for formula in ("F(pear.tray)", "F(pear.tray & apple.tray)", "F(pen.tray & pear.tray)"):
        res = plan_task(scene, formula, room=rooms)
        aut = Automaton.from_formula(parse_task(formula, scene))
        ref = exhaustive_search(Abstraction(scene, room=rooms), aut)
        assert res.status == "plan" and ref.status == "plan"
        assert res.plan.edges == len(ref.path) - 1  # optimal
        # never two objects put into the tray with the apple left in its middle
        tray = [t for t in res.plan.transfers if t.dst == "tray"]
        assert tray[0].object == "apple" or any(t.object == "apple" for t in res.plan.transfers[: res.plan.transfers.index(tray[0])])
    shift = plan_task(scene, "F(pear.tray & apple.tray)", room=rooms).plan.transfers
    assert (shift[0].object, shift[0].src, shift[0].dst) == ("apple", "tray", "tray")
    # without the room the planner promises what the geometry lacks: the pear straight in
    assert [t.object for t in plan_task(scene, "F(pear.tray)").plan.transfers] == ["pear"]


def test_no_plan_names_the_geometry_when_the_room_truly_lacks():
    scene, rooms = middle_of_tray("square")
    res = plan_task(scene, "apple.tray U pear.tray", room=rooms)  # the apple may not be lifted first
    assert res.status == "no_plan"
    assert "the tray has room for 0 more (capacity 2): the apple lies in its middle" in res.reason
    assert plan_task(scene, "apple.tray U pear.tray").status == "plan"  # the count alone would promise it


def test_a_start_that_keeps_room_lacks_none():
    for shape in ("square", "circle"):
        scene = tidy_with(shape, {"apple": "tray", "pen": "box", "pencil": "box"})
        layout = initial_layout(scene)
        rooms = observed_room(scene, layout, scene.initial_placement)
        assert set(rooms) == {"tray", "box"} and all(not t.why for t in rooms.values())
        assert (rooms["tray"].now, rooms["box"].now) == (1, 1)
        assert observed_room(scene, {}, {}) == {}
        assert plan_task(scene, "F(pear.tray & cup.box)", room={}).plan.transfers[0].src != "tray"


def _tidy_data():
    return tomllib.loads((pathlib.Path(__file__).resolve().parents[1] / "scenes" / "tidy.toml").read_text())


def test_scene_validation_refuses_a_start_that_cannot_hold_what_the_file_claims():
    d = _tidy_data()
    d["objects"]["apple"] |= {"at": "tray", "position": [0.2, -0.43]}
    with pytest.raises(SceneError, match=r"objects\.apple\.position.*not inside tray"):
        scene_from_dict(d)
    d = _tidy_data()
    d["objects"]["apple"] |= {"at": "tray", "position": [0.06, -0.43]}
    d["objects"]["pear"] |= {"at": "tray", "position": [0.10, -0.43]}
    with pytest.raises(SceneError, match=r"objects\.(apple|pear)\.position.*stand on each other"):
        scene_from_dict(d)
    d = _tidy_data()
    d["locations"]["tray"] |= {"capacity": 3, "circle_radius": 0.125}
    with pytest.raises(SceneError, match=r"locations\.tray\.capacity"):
        scene_from_dict(d)
    d = _tidy_data()
    d["objects"]["apple"] |= {"at": "tray", "position": [0.06, -0.43]}
    assert scene_from_dict(d).objects[2].position == (0.06, -0.43)


def test_the_landing_takes_a_slot_that_keeps_room_in_the_box():
    from core.control.landing import LandingPlanner

    scene = tidy_with("circle", {})
    planner = LandingPlanner(scene, ConstraintParams())
    world = WorldState.initial(scene)
    world.held = "pen"
    spots = []
    for name in ("pen", "pencil", "cup"):
        world.held = name
        spot = planner.spot("box", world)
        assert spot is not None
        spots.append(spot.center[:2])
        T = np.eye(4)
        T[:3, 3] = [spot.center[0], spot.center[1], L / 2]
        world.objects[name] = T
        world.placement[name] = "box"
    assert min(np.linalg.norm(a - b) for a, b in itertools.combinations(spots, 2)) >= 2 * R + GUARD_MARGIN


@pytest.mark.sim
@pytest.mark.parametrize("shape", ["square", "circle"])
def test_the_pear_goes_into_the_tray_with_the_apple_in_its_middle(shape):
    """The issue's case, from physics (final poses and regions read from MuJoCo): both end inside the
    tray, apart and upright; nothing below -1 mm."""
    from core.run import run

    scene, _ = middle_of_tray(shape)
    planning, result = run(scene, "F(pear.tray & apple.tray)")
    assert result is not None and result.executed, result.failure
    assert [(t.object, t.src, t.dst) for t in planning.plan.transfers] == [("apple", "tray", "tray"), ("pear", "shelf4", "tray")]
    pos = {n: np.array(o["position"]) for n, o in result.final_objects.items()}
    assert all(result.final_objects[n]["location"] == "tray" for n in ("apple", "pear"))
    assert float(np.linalg.norm(pos["apple"][:2] - pos["pear"][:2])) >= L * math.sqrt(2)
    assert max(result.final_objects[n]["tilt_deg"] for n in ("apple", "pear")) < 1.0
    assert min(result.min_signed_distance.values()) >= -1e-3

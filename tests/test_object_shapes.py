"""Objects of any shape (issue 20): boxes of any size, cylinders and meshes in the scene file, the sizes
derived from each object (the cube unchanged), grasps from geometry, refusals at load, and the
finite-difference tests of the constraints whose geometry now depends on the object."""

from __future__ import annotations

import dataclasses
import math
import tomllib

import numpy as np
import pytest

from core.control import actions as A
from core.control.actions import WorldState
from core.control.constraints import INF, HeldObjectGuard, ObjectCylinders
from core.control.landing import LandingPlanner
from core.control.params import ConstraintParams
from core.planning import scene_from_dict
from core.robots import Jaco
from core.scene import SCENES_DIR, SceneError, load_scene
from core.scene.arms import JACO_GRIPPER
from core.scene.packing import initial_layout
from core.scene.shapes import ObjectShape

RNG = np.random.default_rng(20)


def assistive_data() -> dict:
    return tomllib.loads((SCENES_DIR / "assistive.toml").read_text())


def shaped(**objects) -> "object":
    """The assistive scene with some objects given a shape (keys of the scene file)."""
    data = assistive_data()
    for name, keys in objects.items():
        data["objects"][name].update(keys)
    return scene_from_dict(data, source=str(SCENES_DIR / "assistive.toml"))


BOX = {"shape": "box", "size": [0.10, 0.06, 0.07]}
CYLINDER = {"shape": "cylinder", "radius": 0.035, "height": 0.16}
MESH = {"mesh": "meshes/mug.stl"}


# ---- the scene file --------------------------------------------------------------------------------


def test_each_shape_is_read_from_the_scene_file_and_the_default_stays_the_cube():
    scene = shaped(meat=BOX, salad=CYLINDER, book=MESH)
    meat, salad, book, pen = (scene.object(n) for n in ("meat", "salad", "book", "pen"))
    assert meat.geometry.kind == "box" and meat.geometry.size == (0.10, 0.06, 0.07)
    assert salad.geometry.kind == "cylinder" and salad.height == 0.16 and salad.footprint_radius == 0.035
    assert book.geometry.kind == "mesh" and book.geometry.mesh == "meshes/mug.stl"
    # the mesh is centred on its bounding box: 0.09 x 0.07 x 0.095 (a 3.5 cm body with a handle)
    assert np.allclose(book.geometry.size, (0.09, 0.07, 0.095), atol=1e-6)
    assert np.allclose(book.geometry.vertices.min(axis=0), -np.array(book.geometry.size) / 2, atol=1e-9)
    assert pen.shape is None and pen.geometry.is_cube and pen.height == scene.object_size


def test_derived_sizes_come_from_each_object_and_the_cube_keeps_the_thesis_formulas():
    scene = shaped(meat=BOX, salad=CYLINDER)
    l = scene.object_size
    # the thesis's cube: L_d = L - l sqrt(2), r_d = R - l sqrt(2)/2 (§6.3.1), to the bit
    assert scene.target_side_of("heat", "pen") == scene.side_of("heat") - l * math.sqrt(2.0)
    assert scene.target_radius_of("heat", "pen") == scene.radius_of("heat") - l * math.sqrt(2.0) / 2.0
    assert scene.target_side_of("heat", "pen") == scene.target_side_of("heat")
    # a box: the circumradius of its footprint; a cylinder: its radius
    r_box = math.hypot(0.10, 0.06) / 2
    assert scene.target_side_of("heat", "meat") == pytest.approx(scene.side_of("heat") - 2 * r_box)
    assert scene.target_radius_of("heat", "salad") == pytest.approx(scene.radius_of("heat") - 0.035)
    # grasp heights: the cube's is the scene's; a tall object is grasped as deep under its top
    g = scene.robot.grasp_height
    assert scene.grasp_height_of("pen") == g and scene.grasp_height_of("meat") == g
    assert scene.grasp_height_of("salad") == pytest.approx(0.16 - (l - g))


def test_the_world_state_and_the_cut_heights_follow_each_object():
    scene = shaped(meat=BOX, salad=CYLINDER)
    world = WorldState.initial(scene)
    cp = ConstraintParams()
    assert world.object_base("salad")[2] == pytest.approx(scene.table_top)
    assert world.object_top("salad")[2] == pytest.approx(scene.table_top + 0.16)
    assert A.cut_height(world, "pen", cp) == cp.object_cut_height  # the thesis's d_pi,safe for the cube
    assert A.cut_height(world, "salad", cp) == pytest.approx(cp.object_cut_height + 0.16 - scene.object_size)
    assert world.radius("pen") == scene.object_size * math.sqrt(2) / 2


def test_an_object_that_tips_easily_narrows_the_line_cone_and_the_cube_keeps_table_6_2s():
    thin = {"shape": "box", "size": [0.02, 0.03, 0.15]}
    scene = shaped(meat=thin, salad=CYLINDER, book=MESH)
    world, cp = WorldState.initial(scene), ConstraintParams()
    # the tip-over angle: the centre of mass (half height) over the edge of the narrowest side
    assert scene.object("meat").geometry.tip_angle == pytest.approx(math.atan(0.02 / 0.15))
    assert scene.object("salad").geometry.tip_angle == pytest.approx(math.atan(0.07 / 0.16))
    assert ObjectShape.cube(0.08).tip_angle == pytest.approx(math.pi / 4)
    assert A.cone_angle(world, "pen", cp) == cp.cone_angle and A.cone_angle(world, None, cp) == cp.cone_angle
    assert A.cone_angle(world, "salad", cp) == cp.cone_angle  # 23.6° / 3 > 0.1 rad
    assert A.cone_angle(world, "meat", cp) == pytest.approx(math.atan(0.02 / 0.15) / 3)
    mug = scene.object("book").geometry
    assert 0.0 < A.cone_angle(world, "book", cp) <= cp.cone_angle and mug.least_width <= mug.grasp_width + 1e-9


TIDY_SHAPES = {
    "pen": {"shape": "box", "size": [0.022, 0.022, 0.14]},
    "pencil": {"shape": "box", "size": [0.02, 0.02, 0.15]},
    "apple": {"shape": "cylinder", "radius": 0.03, "height": 0.18},
    "pear": {"mesh": "meshes/mug.stl"},
    "cup": {"shape": "cylinder", "radius": 0.04, "height": 0.09},
}
"""The tidy scene's objects given shapes (a bottle, a mug)."""


def tidy_data() -> dict:
    data = tomllib.loads((SCENES_DIR / "tidy.toml").read_text())
    for name, keys in TIDY_SHAPES.items():
        data["objects"][name].update(keys)
    return data


def test_objects_in_one_region_are_packed_by_their_own_footprints():
    data = tidy_data()
    scene = scene_from_dict(data, source=str(SCENES_DIR / "tidy.toml"))
    names = scene.object_names[:3]
    moved = scene_from_dict({**data, "objects": {n: {**data["objects"][n], "at": "box"} for n in names}
                             | {n: data["objects"][n] for n in scene.object_names[3:]}}, source=str(SCENES_DIR / "tidy.toml"))
    layout = initial_layout(moved)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            gap = np.linalg.norm(layout[a] - layout[b])
            assert gap >= moved.footprint_radius(a) + moved.footprint_radius(b)  # footprints never touch


# ---- refusals -----------------------------------------------------------------------------------------


@pytest.mark.parametrize("keys, words", [
    ({"shape": "box", "size": [0.15, 0.12, 0.08]}, ["meat", "too wide", f"{JACO_GRIPPER.max_width:.3f}"]),
    ({"shape": "cylinder", "radius": 0.06, "height": 0.1}, ["meat", "too wide"]),
    ({"shape": "box", "size": [0.14, 0.02, 0.02]}, ["meat", "too flat", "0.065"]),  # a pen lying down
    ({"shape": "box", "size": [0.09, 0.09, 0.09], "density": 1200.0}, ["meat", "too heavy", f"{JACO_GRIPPER.max_mass:.3f} kg"]),
    ({"shape": "cone", "size": [0.1, 0.1, 0.1]}, ["objects.meat.shape", "box, cylinder, mesh"]),
    ({"shape": "box", "radius": 0.1}, ["objects.meat", "a box takes size"]),
    ({"size": [0.1, 0.1, 0.1]}, ["objects.meat.shape", "is missing"]),
    ({"shape": "box", "size": [0.1, -0.1, 0.1]}, ["objects.meat.size", "positive"]),
    ({"mesh": "meshes/none.stl"}, ["objects.meat.mesh", "no mesh file"]),
    ({"mesh": "../../../etc/passwd"}, ["objects.meat.mesh", "no mesh file"]),
    ({"shape": "cylinder", "radius": 0.04, "height": 0.1, "scale": 2.0}, ["objects.meat", "not scale"]),
])
def test_objects_the_gripper_cannot_take_or_a_bad_shape_are_refused_at_load_naming_object_and_limit(keys, words):
    with pytest.raises(SceneError) as err:
        shaped(meat=keys)
    for w in words:
        assert w in str(err.value), (w, str(err.value))


def test_a_footprint_too_large_for_a_region_is_refused():
    with pytest.raises(SceneError, match="footprint"):
        shaped(meat={"shape": "box", "size": [0.09, 0.2, 0.08]})


# ---- grasps from geometry -----------------------------------------------------------------------------


@pytest.mark.parametrize("shape, width", [
    (ObjectShape.cube(0.08), 0.08),
    (ObjectShape.box(0.10, 0.06, 0.07), 0.06),  # across its short side
    (ObjectShape.box(0.03, 0.09, 0.12), 0.03),
    (ObjectShape.cylinder(0.035, 0.16), 0.07),
])
def test_the_grasp_closes_across_the_narrowest_width_within_the_opening(shape, width):
    assert shape.grasp_width == pytest.approx(width)
    assert shape.grasp_width <= JACO_GRIPPER.max_width < JACO_GRIPPER.opening
    yaws = shape.grasp_yaws()
    if yaws is not None:
        assert all(shape.width(y) == pytest.approx(width) for y in yaws)
        # no other yaw is narrower
        assert min(shape.width(t) for t in np.linspace(0, np.pi, 181)) >= width - 1e-9


def test_a_mesh_grasp_is_the_antipodal_pair_of_least_width():
    mug = ObjectShape.from_mesh(SCENES_DIR / "meshes" / "mug.stl")
    yaw = mug.grasp_yaws()[0]
    widths = [mug.width(t) for t in np.linspace(-np.pi / 2, np.pi / 2, 721)]
    assert mug.width(yaw) <= min(widths) + 1e-3  # the least width over yaw, to 1 mm (a faceted body)
    assert mug.width(yaw) < mug.width(yaw + np.pi / 2) - 0.015  # not across the handle
    assert mug.grasp_width <= JACO_GRIPPER.max_width
    # the two pads touch the body on opposite sides: the extreme vertices along the closing direction
    f = np.array([-np.sin(yaw), np.cos(yaw)])
    proj = mug.vertices[:, :2] @ f
    assert proj.max() == pytest.approx(-proj.min(), abs=1e-3)


def test_grasp_yaws_box_across_its_short_side_cylinder_nearest_the_current_yaw():
    scene = shaped(meat=BOX, salad=CYLINDER)
    world = WorldState.initial(scene)
    here = 0.3
    box = A.grasp_yaws(world, "meat", here)
    assert len(box) == 2  # the two across the 6 cm side, a half turn apart
    for y in box:  # fingers at yaw y close along (-sin y, cos y): the object's y axis (6 cm)
        assert abs(np.cos(y - world.object_yaw("meat"))) == pytest.approx(1.0)
    assert A.grasp_yaws(world, "salad", here)[0] == here
    cube = A.grasp_yaws(world, "pen", here)
    assert len(cube) == 4


# ---- finite differences of the constraints that depend on the object ---------------------------------


def _rows(c, ee):
    G, lo, hi = np.zeros((c.n_rows, 6)), np.zeros(c.n_rows), np.zeros(c.n_rows)
    c.write(ee, G, lo, hi)
    return G, lo, hi


def _object_constraints():
    scene = shaped(meat=BOX, salad=CYLINDER, book=MESH)
    cp = ConstraintParams()
    world = WorldState.initial(scene)
    names = ["meat", "salad", "book", "pen"]
    bases = np.array([world.object_base(n) for n in names])
    cylinders = ObjectCylinders(names, bases, [world.radius(n) for n in names], [A.cut_height(world, n, cp) for n in names],
                                cp.object_eta_line, cp.object_eta_plane)
    world.held = "salad"  # the tall cylinder in the hand: guards of each resting object's footprint
    landing = LandingPlanner(scene, cp)
    resting = world.resting()
    guard = HeldObjectGuard(resting, np.array([world.object_base(n) for n in resting]), landing.separations(world, resting),
                            [world.height(n) + world.height("salad") / 2 + cp.guard_margin for n in resting],
                            cp.guard_slope, cp.guard_eta, cp.guard_eta, offset=[0.004, -0.003, -0.09])
    return {"object cylinders of shapes": (cylinders, cp.object_eta_line), "guard of a held bottle": (guard, cp.guard_eta)}


@pytest.mark.parametrize("name", list(_object_constraints()))
def test_shape_dependent_rows_are_minus_the_gradient_of_the_guarded_function(name):
    robot = Jaco()
    c, eta = _object_constraints()[name]
    assert len(set(c.radii.tolist())) > 1 and len(set(c.cut_heights.tolist())) > 1  # really per object
    h, checked = 1e-6, 0
    for _ in range(30):
        q = robot.random_configuration(RNG)
        G, _, hi = _rows(c, robot.forward(q))
        assert np.all(hi < INF)

        def branch(qq):
            _rows(c, robot.forward(qq))
            return c.on_line.copy()

        here = branch(q)
        if any(np.any(branch(q + s * h * e) != here) for e in np.eye(6) for s in (1, -1)):
            continue
        fd = np.zeros_like(G)
        for i in range(6):
            dq = np.zeros(6)
            dq[i] = h
            fd[:, i] = -(_rows(c, robot.forward(q + dq))[2] - _rows(c, robot.forward(q - dq))[2]) / eta / (2 * h)
        assert np.allclose(G, fd, atol=1e-5, rtol=1e-4), name
        checked += 1
    assert checked >= 15


def test_the_separations_are_the_footprint_radii_plus_the_margin_and_the_cube_keeps_the_guard_radius():
    scene = shaped(salad=CYLINDER)
    cp = ConstraintParams()
    world = WorldState.initial(scene)
    landing = LandingPlanner(scene, cp)
    world.held = "pen"
    assert landing.separations(world, ["meat"])[0] == landing.guard_separation  # cube and cube: the issue-9 radius
    world.held = "salad"
    assert landing.separations(world, ["meat"])[0] == pytest.approx(0.035 + scene.object_size * math.sqrt(2) / 2 + cp.guard_margin)


def test_load_scene_by_name_still_gives_cubes():
    scene = load_scene("assistive")
    assert all(o.shape is None for o in scene.objects)


@pytest.mark.parametrize("regions", ["square", "circle"])
def test_an_object_alone_in_a_shared_region_starts_where_it_keeps_room_for_another(regions):
    """The cup alone in the tray (capacity 2) stands off its centre: some point of the pear's (a mug mesh) relaxed
    target lies the two footprint radii and the guard margin away from it (checked on the target's
    outline, not by the packing code). At the centre it would leave none in the circle."""
    scene = scene_from_dict(tidy_data(), source=str(SCENES_DIR / "tidy.toml")).with_regions(regions)
    objects = tuple(dataclasses.replace(o, initial="tray") if o.name == "cup" else o for o in scene.objects)
    scene = dataclasses.replace(scene, objects=objects)
    cup = initial_layout(scene)["cup"]
    centre = np.asarray(scene.location("tray").center, dtype=float)[:2]
    assert np.linalg.norm(cup - centre) > 0.01
    sep = scene.footprint_radius("cup") + scene.footprint_radius("pear") + 0.01
    t = np.linspace(0, 2 * np.pi, 721)
    if regions == "square":
        h = scene.target_side_of("tray", "pear") / 2
        outline = centre + np.c_[np.clip(np.cos(t) * 2, -1, 1), np.clip(np.sin(t) * 2, -1, 1)] * h
    else:
        outline = centre + scene.target_radius_of("tray", "pear") * np.c_[np.cos(t), np.sin(t)]
    assert np.max(np.linalg.norm(outline - cup, axis=1)) >= sep

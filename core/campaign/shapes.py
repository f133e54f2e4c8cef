"""Object shapes and sizes drawn per campaign run (``--shapes``, issue 20).

With ``--shapes box,cylinder,mesh,cube`` every object of a run is given a shape drawn uniformly
among those kinds and a size drawn uniformly in :data:`RANGES`, as the scene-file keys of
:mod:`core.scene.loader` (plain data: JSON in the row's variant, so a run is rebuilt from its row):

* ``cube``: no keys, the scene's default cube of side ``object_size`` (the thesis's cuboid);
* ``box``: ``size = [x, y, z]``;
* ``cylinder``: ``radius``, ``height``;
* ``mesh``: the shipped mug (``scenes/meshes/mug.stl``) with a ``scale``.

A draw the scene loader would refuse is drawn again: an object the gripper cannot take
(:meth:`core.scene.shapes.ObjectShape.refusal`), a footprint that leaves no relaxed target in a
region (``L - 2 r``, ``R - r``), objects that do not pack into a shared region
(:func:`core.scene.packing.initial_layout`), or a shared region that cannot take its capacity of
them when they arrive one by one as the controller lands them (:func:`crowded`).
"""

from __future__ import annotations

import dataclasses
import itertools
from functools import lru_cache

import numpy as np

from core.control.landing import LANDING_FALLBACK
from core.control.params import ConstraintParams
from core.scene import Scene
from core.scene.arms import arm_data
from core.scene.loader import mesh_path
from core.scene.packing import free_spot, initial_layout
from core.scene.shapes import ObjectShape, default_density

OBJECT_KINDS = ("cube", "box", "cylinder", "mesh")
MESH = "meshes/mug.stl"
"""The mesh a drawn ``mesh`` object is (the one the repository ships)."""
RANGES = {
    "box.xy": (0.03, 0.09),
    "box.z": (0.065, 0.16),
    "cylinder.radius": (0.02, 0.045),
    "cylinder.height": (0.065, 0.18),
    "mesh.scale": (0.8, 1.1),
}
"""Uniform ranges (m; the mesh's scale) of a drawn shape: inside what the Jaco's gripper takes
(at most 10.4 cm across, at least 6.5 cm high at the assistive scene's grasp height) and small
enough that the keep-out disks of neighbours leave the arm its way between them."""
MAX_DRAWS = 200


class ShapeDrawError(ValueError):
    """No draw of the objects' shapes keeps the scene valid (the message says why)."""


def parse_kinds(text: str) -> tuple[str, ...]:
    """``"box,cylinder"`` -> ("box", "cylinder"); ``all``: every kind. Raises ValueError naming the valid kinds."""
    if text.strip() == "all":
        return OBJECT_KINDS
    kinds = tuple(k.strip() for k in text.split(",") if k.strip())
    bad = [k for k in kinds if k not in OBJECT_KINDS]
    if bad or not kinds:
        raise ValueError(f"--shapes {text!r}: give kinds among {', '.join(OBJECT_KINDS)} separated by commas, or all")
    return tuple(dict.fromkeys(kinds))


def _mm(x: float) -> float:
    return round(float(x), 3)


def draw_keys(kind: str, rng: np.random.Generator) -> dict:
    """The scene-file keys of one object of ``kind`` with sizes drawn in :data:`RANGES`."""
    if kind == "cube":
        return {}
    if kind == "box":
        return {"shape": "box", "size": [_mm(rng.uniform(*RANGES["box.xy"])), _mm(rng.uniform(*RANGES["box.xy"])),
                                         _mm(rng.uniform(*RANGES["box.z"]))]}
    if kind == "cylinder":
        return {"shape": "cylinder", "radius": _mm(rng.uniform(*RANGES["cylinder.radius"])),
                "height": _mm(rng.uniform(*RANGES["cylinder.height"]))}
    return {"mesh": MESH, "scale": round(float(rng.uniform(*RANGES["mesh.scale"])), 3)}


@lru_cache(maxsize=64)
def _mesh(name: str, scale: float) -> ObjectShape:
    path = mesh_path(name)
    if path is None:
        raise ShapeDrawError(f"no mesh file {name!r} in scenes/")
    return ObjectShape.from_mesh(path, scale, name=name)


def shape_of(keys: dict) -> ObjectShape | None:
    """The :class:`ObjectShape` the scene-file ``keys`` mean (None: the default cube)."""
    if not keys:
        return None
    if "mesh" in keys:
        return _mesh(keys["mesh"], float(keys.get("scale", 1.0)))
    if keys["shape"] == "box":
        return ObjectShape.box(*keys["size"])
    return ObjectShape.cylinder(keys["radius"], keys["height"])


def with_shapes(scene: Scene, shapes: dict[str, dict]) -> Scene:
    """``scene`` with the objects in ``shapes`` given those scene-file keys."""
    if not shapes:
        return scene
    objects = tuple(dataclasses.replace(o, shape=shape_of(shapes[o.name])) if o.name in shapes else o for o in scene.objects)
    return dataclasses.replace(scene, objects=objects)


def refusal(scene: Scene) -> str | None:
    """Why the scene loader would refuse ``scene``'s objects (gripper, region fit, packing), or None."""
    density = default_density(scene.object_size)
    limits = arm_data(scene.robot.model).limits
    for obj in scene.objects:
        if obj.shape is None:
            continue
        g = obj.geometry
        why = g.refusal(limits, scene.robot.grasp_height, g.volume * (obj.density or density))
        if why:
            return f"{obj.name}: {why}"
        for loc in scene.locations:
            if scene.side_of(loc.name) - 2 * g.radius <= 0 or scene.radius_of(loc.name) - g.radius <= 0:
                return f"{obj.name}: its footprint leaves no room in {loc.name}"
    try:
        initial_layout(scene)
    except ValueError as e:
        return str(e)
    return crowded(scene)


def crowded(scene: Scene, cp: ConstraintParams = ConstraintParams()) -> str | None:
    """Which shared region cannot take its capacity of the scene's largest objects, or None.

    The objects that start in the region stand where :func:`core.scene.packing.initial_layout` puts
    them (one alone at its centre); the rest of its capacity is filled with the largest other objects,
    landed one after another as :class:`core.control.landing.LandingPlanner` lands them: each at the
    free disk (radius ``landing_radius``) of its relaxed target (``L - 2 r``, ``R - r``) farthest
    along the way in from ``inter``, its centre ``r_i + r_j + guard_margin`` from each one there; the
    last at the least fallback disk. Every order must fit (a region's capacity is a count the
    planner trusts)."""
    inter = np.asarray(scene.robot.inter, dtype=float)[:2]
    layout = initial_layout(scene)
    square = scene.region_shape == "square"
    for loc in scene.locations:
        there = [o for o in scene.objects if o.initial == loc.name]
        others = sorted((o for o in scene.objects if o.initial != loc.name), key=lambda o: -o.footprint_radius)
        k = min(loc.capacity - len(there), len(others))
        if loc.capacity < 2 or k < 1:
            continue
        centre = np.asarray(loc.center, dtype=float)[:2]
        way_in = centre - inter
        for order in itertools.permutations(others[:k]):
            landed = [(np.asarray(layout[o.name][:2], dtype=float), o.footprint_radius) for o in there]
            for i, obj in enumerate(order):
                r = obj.footprint_radius
                size = scene.target_side_of(loc.name, obj.name) if square else scene.target_radius_of(loc.name, obj.name)
                landing = cp.landing_radius * (LANDING_FALLBACK[-1] if i == k - 1 else 1.0)
                spot = free_spot(scene.region_shape, centre, size, [c for c, _ in landed],
                                 [r + rj + cp.guard_margin for _, rj in landed], way_in, landing)
                if spot is None:
                    names = ", ".join(o.name for o in order)
                    start = f" beside {', '.join(o.name for o in there)}" if there else ""
                    return f"{loc.name} (capacity {loc.capacity}) cannot take {names}{start} landed in that order"
                landed.append((spot.center[:2], r))
    return None


def draw_shapes(scene: Scene, rng: np.random.Generator, kinds: tuple[str, ...]) -> dict[str, dict]:
    """Every object's shape keys, drawn (see the module docstring) until the scene is valid."""
    why = None
    for _ in range(MAX_DRAWS):
        shapes = {o.name: draw_keys(kinds[int(rng.integers(len(kinds)))], rng) for o in scene.objects}
        why = refusal(with_shapes(scene, shapes))
        if why is None:
            return shapes
    raise ShapeDrawError(f"no draw of the object shapes in {MAX_DRAWS} keeps the scene valid; the last: {why}")

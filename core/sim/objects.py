"""The scene's objects as MuJoCo free bodies (issue 20): a box, a cylinder or a mesh geom each
(MuJoCo collides a mesh's convex hull), its body frame at the centre of its bounding box, z up, as
:class:`core.scene.shapes.ObjectShape` has it; mass from volume times density, friction as for
the thesis's cuboid, no welds."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from core.scene import Scene
from core.scene.packing import initial_layout
from core.scene.shapes import ObjectShape

if TYPE_CHECKING:
    from core.sim.world import SimConfig


def rgba(colour: str, alpha: float = 1.0) -> list[float]:
    """``#rrggbb`` as MuJoCo's RGBA."""
    return [int(colour[i : i + 2], 16) / 255.0 for i in (1, 3, 5)] + [alpha]


def object_geom_name(name: str) -> str:
    """The MuJoCo geom of object ``name`` (``<name>_box`` for every shape: the thesis's name)."""
    return f"{name}_box"


def object_mass(obj, scene: Scene, config: "SimConfig") -> float:
    """Mass (kg) of ``obj``: ``config.object_mass`` for the default cube, else its volume times its
    density (the object's ``density`` key, or the default cube's mass over its volume)."""
    if obj.shape is None and obj.density is None:
        return config.object_mass
    density = obj.density if obj.density is not None else config.object_mass / scene.object_size**3
    return obj.geometry.volume * density


def add_objects(spec: mujoco.MjSpec, scene: Scene, config: "SimConfig", collides: tuple[int, int]) -> None:
    """Every object as a free body resting on the table at its initial layout
    (:func:`core.scene.packing.initial_layout`)."""
    layout = initial_layout(scene)
    for obj in scene.objects:
        c = layout[obj.name]
        shape = obj.geometry
        body = spec.worldbody.add_body(name=obj.name, pos=[c[0], c[1], scene.table_top + shape.height / 2])
        body.add_freejoint(name=f"{obj.name}_free")
        if shape.kind == "mesh":
            mesh = spec.add_mesh(name=f"{obj.name}_mesh", uservert=shape.vertices.ravel().tolist(),
                                 userface=shape.faces.ravel().tolist())
            mesh.inertia = mujoco.mjtMeshInertia.mjMESH_INERTIA_CONVEX
            kind, size = mujoco.mjtGeom.mjGEOM_MESH, [0.0, 0.0, 0.0]
        elif shape.kind == "cylinder":
            kind, size = mujoco.mjtGeom.mjGEOM_CYLINDER, [shape.radius, shape.height / 2, 0.0]
        else:
            kind, size = mujoco.mjtGeom.mjGEOM_BOX, [x / 2 for x in shape.size]
        g = body.add_geom(
            name=object_geom_name(obj.name), type=kind, size=size, rgba=rgba(obj.colour),
            mass=object_mass(obj, scene, config), friction=config.object_friction, condim=4, solref=config.contact_solref,
        )
        if shape.kind == "mesh":
            g.meshname = f"{obj.name}_mesh"
        g.contype, g.conaffinity = collides


def lowest_point(model: mujoco.MjModel, data: mujoco.MjData, geom: int, body: int, shape: ObjectShape) -> float:
    """Height of the lowest point of an object (its ``geom`` on its ``body``) now: a box's lowest
    corner, a cylinder's rim, a mesh's lowest vertex (``shape.vertices`` in the body frame: MuJoCo
    moves a mesh geom's own frame to the hull's inertial frame)."""
    R = data.geom_xmat[geom].reshape(3, 3)
    z = float(data.geom_xpos[geom][2])
    kind = model.geom_type[geom]
    if kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        r, half = model.geom_size[geom][:2]
        return z - abs(float(R[2, 2])) * half - r * math.sqrt(max(0.0, 1.0 - float(R[2, 2]) ** 2))
    if kind == mujoco.mjtGeom.mjGEOM_MESH:
        return float(data.xpos[body][2] + np.min(shape.vertices @ data.xmat[body].reshape(3, 3)[2]))
    return z - float(np.abs(R[2]) @ model.geom_size[geom])

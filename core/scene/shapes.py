"""Object shapes: boxes of any size, cylinders and meshes (issue 20; thesis §7.2, "cubes of one side").

The thesis's objects are cuboids of one side ``l`` (§6.3.1), and every equation with ``l`` uses one
of a few quantities of the object. An :class:`ObjectShape` names them:

* ``height``: the grasp and approach heights over the object's top (Fig. 3.5), the keep-out cut;
* ``radius``: the circumradius of the footprint, the disk that holds it at any yaw (``l sqrt(2)/2``
  for the cube): the keep-out cylinder W(c_j) (Table 6.2's R), the held-object guard, the relaxed
  target's inset ``L_d = L - 2 r``, ``r_d = R - r`` (§6.3.1) and the packing disks;
* :meth:`~ObjectShape.width`: the horizontal width across the fingers' closing direction, from which
  :meth:`~ObjectShape.grasp_yaws` picks where the fingers close (the narrowest width that fits);
* ``volume``: the mass (volume times the object's density) in the simulation.

The body frame of every shape is at the centre of its bounding box, z up, so an object's base is
its centre less half its height along its z axis, as for the thesis's cuboid. A mesh is read with
trimesh (STL, OBJ, PLY...), scaled, and moved so; MuJoCo takes its convex hull for contacts.

:class:`GripperLimits` says what the gripper can take; each arm's come from its description's
``[gripper]`` (:func:`core.scene.arms.arm_data`, :data:`core.scene.arms.JACO_GRIPPER`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

SHAPES = ("box", "cylinder", "mesh")

YAW_SAMPLES = 180
"""Yaws (over half a turn) a mesh's width is measured at."""


@dataclass(frozen=True)
class GripperLimits:
    """What a two-finger gripper can take, pointing down (an arm description's ``[gripper]``,
    :func:`core.scene.arms.arm_data`).

    ``opening``: the gap between the open pads' inner faces (m); an object is taken across a width
    at most ``opening - clearance``. ``pad_below``: how far the open pads reach below the
    end-effector point; an object must rise ``overlap`` above the pads' lowest point with the
    end-effector at the scene's grasp height (the table plane of Table 6.2 keeps it from going
    lower); None: not measured for this arm, no height check. ``max_mass``: the heaviest object
    taken (the Jaco's: a bound well below what friction on the pads holds at the finger torque limit,
    so a carry that turns fast keeps its object); None: no mass check.
    """

    opening: float
    clearance: float = 0.01
    pad_below: float | None = None
    overlap: float = 0.015
    max_mass: float | None = None

    @property
    def max_width(self) -> float:
        return self.opening - self.clearance

    def min_height(self, grasp_height: float) -> float:
        """The least height an object needs for the pads to close on it (m; 0 when ``pad_below`` is unknown)."""
        return 0.0 if self.pad_below is None else grasp_height - self.pad_below + self.overlap


@dataclass(frozen=True)
class ObjectShape:
    """A manipulable object's geometry in its body frame (centre of its bounding box, z up).

    ``kind``: ``box`` (``size`` its extents x, y, z), ``cylinder`` (``radius``, ``size[2]`` its
    height) or ``mesh`` (``mesh`` the file as the scene names it, ``scale``; ``vertices`` and
    ``faces`` the scaled, centred triangles).
    """

    kind: str
    size: tuple[float, float, float]
    radius_: float = 0.0
    mesh: str | None = None
    scale: float = 1.0
    vertices: np.ndarray | None = field(default=None, compare=False, repr=False)
    faces: np.ndarray | None = field(default=None, compare=False, repr=False)
    mesh_volume: float = 0.0

    # ---- the shapes ------------------------------------------------------------------------------
    @classmethod
    def cube(cls, side: float) -> "ObjectShape":
        """The thesis's cuboid of side ``l``."""
        s = float(side)
        return cls("box", (s, s, s))

    @classmethod
    def box(cls, x: float, y: float, z: float) -> "ObjectShape":
        return cls("box", (float(x), float(y), float(z)))

    @classmethod
    def cylinder(cls, radius: float, height: float) -> "ObjectShape":
        r = float(radius)
        return cls("cylinder", (2.0 * r, 2.0 * r, float(height)), radius_=r)

    @classmethod
    def from_mesh(cls, path: str | Path, scale: float = 1.0, name: str | None = None) -> "ObjectShape":
        """Read a mesh file (anything trimesh reads), scale it and centre its bounding box."""
        import trimesh

        mesh = trimesh.load(str(path), force="mesh")
        if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
            raise ValueError(f"{path}: no triangles in the mesh")
        v = np.asarray(mesh.vertices, dtype=float) * float(scale)
        lo, hi = v.min(axis=0), v.max(axis=0)
        v = v - (lo + hi) / 2.0
        faces = np.asarray(mesh.faces, dtype=np.int64)
        scaled = trimesh.Trimesh(v, faces, process=False)
        volume = float(abs(scaled.volume)) if scaled.is_watertight else float(scaled.convex_hull.volume)
        ext = hi - lo
        return cls("mesh", (float(ext[0]), float(ext[1]), float(ext[2])), mesh=str(name or path), scale=float(scale),
                   vertices=v, faces=faces, mesh_volume=volume)

    # ---- what the controller needs -----------------------------------------------------------------
    @property
    def height(self) -> float:
        return self.size[2]

    @property
    def is_cube(self) -> bool:
        return self.kind == "box" and self.size[0] == self.size[1] == self.size[2]

    @property
    def radius(self) -> float:
        """Circumradius of the footprint: the disk that holds it at any yaw (``l sqrt(2)/2`` for a cube)."""
        x, y, _ = self.size
        if self.kind == "cylinder":
            return self.radius_
        if self.kind == "box":
            return x * math.sqrt(2.0) / 2.0 if x == y else math.hypot(x, y) / 2.0
        return float(np.max(np.hypot(self.vertices[:, 0], self.vertices[:, 1])))

    @property
    def least_width(self) -> float:
        """The least horizontal width over yaw (a box's short side, a cylinder's diameter, a mesh's least width)."""
        if self.kind == "cylinder":
            return 2.0 * self.radius_
        if self.kind == "box":
            return min(self.size[0], self.size[1])
        return self.width(self.mesh_grasp_yaw())

    @property
    def tip_angle(self) -> float:
        """The tilt (rad) past which a solid of uniform density standing on its base falls over, its centre of
        mass at half height over the edge of its narrowest side: ``atan(w / h)`` (45° for the cube)."""
        return math.atan2(self.least_width, self.height)

    @property
    def extent(self) -> float:
        """The largest extent: how far a tracked object may be from where the hand holds it."""
        return max(self.size)

    @property
    def volume(self) -> float:
        x, y, z = self.size
        if self.kind == "cylinder":
            return math.pi * self.radius_**2 * z
        if self.kind == "box":
            return x * y * z
        return self.mesh_volume

    def width(self, yaw: float) -> float:
        """Horizontal width across the closing direction of fingers at ``yaw`` in the object frame
        (fingers at yaw 0 close along the object's y axis)."""
        s, c = abs(math.sin(yaw)), abs(math.cos(yaw))
        x, y, _ = self.size
        if self.kind == "cylinder":
            return 2.0 * self.radius_
        if self.kind == "box":
            return x * s + y * c
        f = np.array([-math.sin(yaw), math.cos(yaw)])
        proj = self.vertices[:, :2] @ f
        return float(proj.max() - proj.min())

    def grasp_yaws(self, max_width: float = math.inf) -> tuple[float, ...] | None:
        """The yaws (object frame, over a whole turn) the fingers close at: a box across its narrowest
        side (all four faces for a square footprint), a mesh at the top-down antipodal pair of least
        width over yaw (and the half turn); None for a cylinder, which any yaw takes."""
        if self.kind == "cylinder":
            return None
        x, y, _ = self.size
        if self.kind == "box":
            if x == y:
                return (0.0, math.pi / 2.0, -math.pi / 2.0, math.pi)
            return (0.0, math.pi) if y < x else (math.pi / 2.0, -math.pi / 2.0)
        best = self.mesh_grasp_yaw()
        return (best, best - math.pi if best > 0 else best + math.pi)

    def mesh_grasp_yaw(self) -> float:
        """The yaw of least width over half a turn (a mesh's antipodal pair pointing down); of those
        within 0.5 mm of the least, the nearest to the mesh's own x axis."""
        yaws = np.arange(YAW_SAMPLES) * (math.pi / YAW_SAMPLES) - math.pi / 2.0
        widths = np.array([self.width(float(t)) for t in yaws])
        least = yaws[widths <= widths.min() + 5e-4]  # a faceted round body: the one nearest the body's axes
        return float(least[int(np.argmin(np.abs(least)))])

    @property
    def grasp_width(self) -> float:
        """The width the fingers close across (:meth:`grasp_yaws`)."""
        yaws = self.grasp_yaws()
        return self.width(0.0) if yaws is None else self.width(yaws[0])

    def footprint(self) -> np.ndarray:
        """Points (k x 2, object frame) whose convex hull is the footprint: a box's four corners, 32 on
        a cylinder's rim, the hull of a mesh's vertices seen from above."""
        x, y, _ = self.size
        if self.kind == "box":
            return np.array([[sx * x / 2.0, sy * y / 2.0] for sx in (-1, 1) for sy in (-1, 1)])
        if self.kind == "cylinder":
            t = np.arange(32) * (2.0 * math.pi / 32)
            return self.radius_ * np.c_[np.cos(t), np.sin(t)]
        from scipy.spatial import ConvexHull

        xy = self.vertices[:, :2]
        return xy[ConvexHull(xy).vertices]

    def describe(self) -> str:
        x, y, z = self.size
        if self.kind == "cylinder":
            return f"cylinder of radius {self.radius_:g} m and height {z:g} m"
        if self.kind == "box":
            return f"box of {x:g} x {y:g} x {z:g} m"
        return f"mesh {self.mesh} ({x:.3f} x {y:.3f} x {z:.3f} m)"

    def refusal(self, gripper: GripperLimits, grasp_height: float, mass: float) -> str | None:
        """Why ``gripper`` cannot take this object (a sentence naming the limit), or None."""
        if self.grasp_width > gripper.max_width + 1e-12:
            return (f"is too wide for the gripper: it closes across {self.grasp_width:.3f} m, the gripper takes at most "
                    f"{gripper.max_width:.3f} m (opening {gripper.opening:.3f} m less {gripper.clearance:.3f} m clearance)")
        low = gripper.min_height(grasp_height)
        if gripper.pad_below is not None and self.height < low - 1e-12:
            return (f"is too flat for the gripper: {self.height:.3f} m high, the pads need at least {low:.3f} m "
                    f"(they reach {grasp_height - gripper.pad_below:.3f} m above the table at grasp height {grasp_height:g})")
        if gripper.max_mass is not None and mass > gripper.max_mass + 1e-12:
            return f"is too heavy for the finger force: {mass:.3f} kg, the gripper holds at most {gripper.max_mass:.3f} kg"
        return None


def grasp_depth_height(height: float, cube_side: float, grasp_height: float) -> float:
    """End-effector height over an object's base when grasping it: as deep under its top as the
    scene's ``grasp_height`` is under the default cube's (``cube_side - grasp_height``), never
    below ``grasp_height`` (Table 6.2's table plane keeps the end-effector up). The cube's is
    ``grasp_height``, the thesis's."""
    return grasp_height if height <= cube_side else height - (cube_side - grasp_height)


CUBE_VOLUME_MASS = 0.15
"""Mass (kg) of the thesis's cuboid in the simulation; the default density is this over its volume."""


def default_density(object_size: float) -> float:
    """kg/m^3 that gives the scene's default cube the simulation's cuboid mass."""
    return CUBE_VOLUME_MASS / object_size**3

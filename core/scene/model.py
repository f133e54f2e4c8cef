"""Scene descriptions: objects, locations, labels, initial placement and geometry.

One TOML file in ``scenes/`` drives planning, control, physics and the viewer. Planning needs only
``objects`` and ``locations``; the geometry sections (``robot``, ``table``, ``walls``, ``seat``) are
needed by the controller and the simulator. Derived sizes (the relaxed target square side
``L_d = L - l*sqrt(2)`` and radius ``r_d = R - l*sqrt(2)/2`` of §6.3.1, the constraint planes of
Fig. 4.2a) are computed here, never typed in the file.

>>> scene = load_scene("assistive")
>>> scene.propositions[:3]
('meat.prep', 'meat.heat', 'meat.cool')
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from core.scene.shapes import ObjectShape, grasp_depth_height

SCENES_DIR = Path(__file__).resolve().parents[2] / "scenes"
INTER = "inter"
"""Name of the intermediate location loc_inter (§3.3.2); no scene location may use it."""

REGION_SHAPES = ("square", "circle")


class SceneError(ValueError):
    """A scene file that cannot be used; the message names the file and the offending key."""


@dataclass(frozen=True)
class ObjectSpec:
    """A manipulable object and the location it starts at: ``shape`` its geometry (None: the
    scene's default cube of side ``size``, the thesis's cuboid); ``density`` in kg/m^3 (None: the
    simulation's cuboid mass for the default cube, that mass over the cube's volume otherwise);
    ``position`` (x, y) where its centre starts on the table (None: laid out by
    :func:`core.scene.packing.initial_layout`)."""

    name: str
    initial: str
    colour: str = "#888888"
    size: float = 0.08
    position: tuple[float, float] | None = None
    shape: ObjectShape | None = None
    density: float | None = None

    @property
    def geometry(self) -> ObjectShape:
        """The object's shape (:class:`core.scene.shapes.ObjectShape`), the default cube included."""
        return self.shape if self.shape is not None else ObjectShape.cube(self.size)

    @property
    def height(self) -> float:
        return self.size if self.shape is None else self.shape.height

    @property
    def footprint_radius(self) -> float:
        """Circumradius r of the footprint (``l sqrt(2)/2`` for the cube): the keep-out radius (§6.3.1)."""
        return self.size * math.sqrt(2.0) / 2.0 if self.shape is None else self.shape.radius


@dataclass(frozen=True)
class Location:
    """A location of interest with its label; ``center`` is on the table top (None: planning only).

    ``capacity`` objects fit in its region at once (thesis §7.2: regions that hold several objects;
    1 in the thesis). ``square_side`` / ``circle_radius`` are its own region sizes (None: the
    scene's ``[regions]`` values; use :meth:`Scene.side_of` and :meth:`Scene.radius_of`).
    """

    name: str
    label: str
    center: np.ndarray | None = None
    colour: str = "#888888"
    capacity: int = 1
    square_side: float | None = None
    circle_radius: float | None = None


@dataclass(frozen=True)
class TaskPreset:
    """A task the scene offers: a title, the sentence it says in words, and its co-safe LTL formula."""

    title: str
    sentence: str
    formula: str


@dataclass(frozen=True)
class Box:
    """Static visual/collision geometry: an axis-aligned box."""

    name: str
    center: np.ndarray
    size: np.ndarray
    colour: str = "#cccccc"


@dataclass(frozen=True)
class ConstraintPlane:
    """A keep-out plane n·p = d of eq. (4.8), ``normal`` pointing into the free workspace."""

    name: str
    normal: np.ndarray
    offset: float

    def distance(self, p: np.ndarray) -> float:
        """Signed distance of ``p`` to the plane (eq. 5.12), positive on the free side."""
        return float(self.normal @ p - self.offset)


@dataclass(frozen=True)
class RobotSpec:
    """Which arm (a description of ``core/robots/``), where it stands and the scene-level poses of
    Fig. 3.5; ``home`` None: found by inverse kinematics (:func:`core.robots.fit.fit_scene`)."""

    model: str
    base: np.ndarray
    yaw: float
    home: np.ndarray | None
    inter: np.ndarray
    grasp_height: float
    approach_height: float


@dataclass(frozen=True)
class Scene:
    """A whole scene. ``region_shape`` is the one in force (the file's default or the override)."""

    name: str
    description: str
    objects: tuple[ObjectSpec, ...]
    locations: tuple[Location, ...]
    object_size: float = 0.08
    region_shape: str = "square"
    square_side: float = 0.2
    circle_radius: float = 0.1
    robot: RobotSpec | None = None
    table_top: float = 0.0
    table: Box | None = None
    table_margin: float = 0.0
    walls: tuple[Box, ...] = ()
    wall_planes: tuple[ConstraintPlane, ...] = ()
    seat: tuple[Box, ...] = ()
    tasks: tuple[TaskPreset, ...] = ()
    """The scene's ``[[tasks]]`` presets, validated against its propositions at load."""
    source: str = ""
    data: dict = field(default_factory=dict, repr=False, compare=False)
    """The parsed TOML the scene was built from (what :mod:`core.scene.writer` writes back)."""
    text: str = field(default="", repr=False, compare=False)
    """The TOML text the scene was read from ('' when built from data): the writer edits it, so a
    saved scene keeps its file's comments and layout."""
    _loc_index: dict = field(default_factory=dict, repr=False, compare=False)

    # ---- names -------------------------------------------------------------------------------
    @property
    def object_names(self) -> tuple[str, ...]:
        return tuple(o.name for o in self.objects)

    @property
    def location_names(self) -> tuple[str, ...]:
        return tuple(loc.name for loc in self.locations)

    @property
    def labels(self) -> tuple[str, ...]:
        """Labels in order of first use by a location."""
        return tuple(dict.fromkeys(loc.label for loc in self.locations))

    @property
    def propositions(self) -> tuple[str, ...]:
        """Every atomic proposition ``object.label`` of the scene (§3.3.1)."""
        return tuple(f"{o}.{lab}" for o in self.object_names for lab in self.labels)

    def location(self, name: str) -> Location:
        try:
            return self.locations[self.location_names.index(name)]
        except ValueError:
            raise KeyError(f"no location {name!r}; valid: {', '.join(self.location_names)}") from None

    def object(self, name: str) -> ObjectSpec:
        try:
            return self.objects[self.object_names.index(name)]
        except ValueError:
            raise KeyError(f"no object {name!r}; valid: {', '.join(self.object_names)}") from None

    def label_of(self, location: str) -> str:
        return self.location(location).label

    @property
    def initial_placement(self) -> dict[str, str]:
        return {o.name: o.initial for o in self.objects}

    # ---- derived sizes (§6.3.1) ----------------------------------------------------------------
    def footprint_radius(self, obj: str | None = None) -> float:
        """Circumradius r of ``obj``'s footprint; the default cube's ``l sqrt(2)/2`` for None."""
        if obj is None:
            return self.object_size * math.sqrt(2.0) / 2.0
        return self.object(obj).footprint_radius

    def object_height(self, obj: str | None = None) -> float:
        """Height of ``obj`` (the default cube's side for None)."""
        return self.object_size if obj is None else self.object(obj).height

    def grasp_height_of(self, obj: str | None = None) -> float:
        """End-effector height over ``obj``'s base when it grasps it: as deep under its top as the
        scene's ``grasp_height`` is under the default cube's, never below ``grasp_height`` (the table
        plane of Table 6.2 keeps the end-effector up). The cube's is ``grasp_height``."""
        return grasp_depth_height(self.object_height(obj), self.object_size, self.robot.grasp_height)

    @property
    def target_side(self) -> float:
        """Relaxed target square side L_d = L - l*sqrt(2) (§6.3.1)."""
        return self.square_side - self.object_size * math.sqrt(2.0)

    @property
    def target_radius(self) -> float:
        """Relaxed target disk radius r_d = R - l*sqrt(2)/2 (§6.3.1)."""
        return self.circle_radius - self.object_size * math.sqrt(2.0) / 2.0

    @property
    def region_size(self) -> float:
        """Side (square) or radius (circle) of the regions in force."""
        return self.square_side if self.region_shape == "square" else self.circle_radius

    # ---- per-location sizes and capacities (§7.2) -----------------------------------------------
    def side_of(self, location: str) -> float:
        """Side L of ``location``'s square region (its own, else the scene's)."""
        loc = self.location(location)
        return self.square_side if loc.square_side is None else loc.square_side

    def radius_of(self, location: str) -> float:
        """Radius R of ``location``'s circular region (its own, else the scene's)."""
        loc = self.location(location)
        return self.circle_radius if loc.circle_radius is None else loc.circle_radius

    def region_size_of(self, location: str) -> float:
        """Side (square) or radius (circle) of ``location``'s region in the shape in force."""
        return self.side_of(location) if self.region_shape == "square" else self.radius_of(location)

    def target_side_of(self, location: str, obj: str | None = None) -> float:
        """Relaxed target square side L_d = L - 2 r of ``location`` for ``obj`` (§6.3.1; r = l*sqrt(2)/2
        of the default cube for None)."""
        if obj is None:
            return self.side_of(location) - self.object_size * math.sqrt(2.0)
        return self.side_of(location) - 2.0 * self.footprint_radius(obj)

    def target_radius_of(self, location: str, obj: str | None = None) -> float:
        """Relaxed target disk radius r_d = R - r of ``location`` for ``obj`` (§6.3.1)."""
        return self.radius_of(location) - self.footprint_radius(obj)

    def capacity_of(self, location: str) -> int:
        """How many objects ``location``'s region holds at once."""
        return self.location(location).capacity

    @property
    def shared_regions(self) -> bool:
        """Whether some region holds more than one object."""
        return any(loc.capacity > 1 for loc in self.locations)

    @property
    def has_geometry(self) -> bool:
        return self.robot is not None and all(loc.center is not None for loc in self.locations)

    @property
    def table_plane(self) -> ConstraintPlane:
        """The table keep-out plane, ``table_margin`` above the table top (Fig. 4.2a)."""
        return ConstraintPlane("table", np.array([0.0, 0.0, 1.0]), self.table_top + self.table_margin)

    @property
    def environment_planes(self) -> tuple[ConstraintPlane, ...]:
        """The planes W(pi_1..3) of eq. (4.8): table top and walls."""
        return (self.table_plane, *self.wall_planes)

    def with_regions(self, shape: str) -> "Scene":
        """The same scene with square or circular regions."""
        if shape not in REGION_SHAPES:
            raise SceneError(f"regions must be one of {', '.join(REGION_SHAPES)}, not {shape!r}")
        scene = dataclasses.replace(self, region_shape=shape)
        overlap = region_overlap(scene)
        if overlap:
            raise SceneError(f"{self.source or self.name}: with {shape} regions {overlap}")
        return scene

    def task(self, title: str) -> TaskPreset | None:
        """The preset titled ``title``, or None."""
        return next((t for t in self.tasks if t.title == title), None)


def region_overlap(scene: "Scene") -> str | None:
    """A sentence naming two regions that overlap in the shape in force, or None."""
    locs = [loc for loc in scene.locations if loc.center is not None]
    for i, a in enumerate(locs):
        for b in locs[i + 1 :]:
            d = a.center[:2] - b.center[:2]
            if scene.region_shape == "square":
                reach = (scene.side_of(a.name) + scene.side_of(b.name)) / 2.0
                hit = abs(d[0]) < reach - 1e-9 and abs(d[1]) < reach - 1e-9
            else:
                hit = float(np.hypot(*d)) < scene.radius_of(a.name) + scene.radius_of(b.name) - 1e-9
            if hit:
                return f"the regions of {a.name} and {b.name} overlap: move their centres apart or make them smaller"
    return None

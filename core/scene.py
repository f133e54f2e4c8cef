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
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

SCENES_DIR = Path(__file__).resolve().parent.parent / "scenes"
INTER = "inter"
"""Name of the intermediate location loc_inter (§3.3.2); no scene location may use it."""

REGION_SHAPES = ("square", "circle")
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_COLOUR = re.compile(r"^#[0-9a-fA-F]{6}$")


class SceneError(ValueError):
    """A scene file that cannot be used; the message names the file and the offending key."""


@dataclass(frozen=True)
class ObjectSpec:
    """A manipulable cuboid (side ``size``) and the location it starts at."""

    name: str
    initial: str
    colour: str = "#888888"
    size: float = 0.08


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
    """Where the Jaco stands and the scene-level poses of Fig. 3.5."""

    model: str
    base: np.ndarray
    yaw: float
    home: np.ndarray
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
    """The parsed TOML the scene was built from (what :mod:`core.scene_file` writes back)."""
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

    def target_side_of(self, location: str) -> float:
        """Relaxed target square side L_d = L - l*sqrt(2) of ``location`` (§6.3.1)."""
        return self.side_of(location) - self.object_size * math.sqrt(2.0)

    def target_radius_of(self, location: str) -> float:
        """Relaxed target disk radius r_d = R - l*sqrt(2)/2 of ``location`` (§6.3.1)."""
        return self.radius_of(location) - self.object_size * math.sqrt(2.0) / 2.0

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


# ---- shared regions: packing bounds and overlap (§7.2) ------------------------------------------

_CIRCLE_PACKING = (1.0, 2.0, 2.1547, 2.4142, 2.7013, 3.0, 3.0, 3.3048, 3.6131, 3.8130)
"""Smallest radius ratio R/rho holding n = 1..10 equal disks of radius rho (known optimal packings)."""


def square_fit(side: float, size: float) -> int:
    """How many cuboids of side ``size`` surely fit in a square region of side ``side``, whatever
    their yaw: each needs a disk of radius rho = size*sqrt(2)/2 (its half-diagonal); centres on a
    grid of pitch 2*rho within the square shrunk by rho give k*k of them, k = floor((side - 2 rho) /
    (2 rho)) + 1. A safe bound (a denser packing may exist), the one the validation uses."""
    d = size * math.sqrt(2.0)
    if side < d:
        return 0
    k = int(math.floor((side - d) / d + 1e-9)) + 1
    return k * k


def circle_fit(radius: float, size: float) -> int:
    """How many cuboids of side ``size`` surely fit in a circular region of radius ``radius``: equal
    disks of radius rho = size*sqrt(2)/2 in a circle, by the known optimal packings for n <= 10
    (R >= ratio(n) * rho), and the square grid bound beyond."""
    rho = size * math.sqrt(2.0) / 2.0
    n = sum(1 for ratio in _CIRCLE_PACKING if radius >= ratio * rho - 1e-9)
    if n == len(_CIRCLE_PACKING):
        n = max(n, square_fit(radius * math.sqrt(2.0), size))
    return n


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


# ---- loading ---------------------------------------------------------------------------------


def resolve_scene_path(name_or_path: str | Path) -> Path:
    """A scene name in ``scenes/`` (``assistive``) or a path to a TOML file."""
    p = Path(name_or_path)
    candidates = [p, p.with_suffix(".toml")] if p.suffix != ".toml" else [p]
    if not p.is_absolute() and len(p.parts) == 1:
        candidates += [SCENES_DIR / f"{p.stem}.toml"]
    for c in candidates:
        if c.is_file():
            return c
    available = sorted(f.stem for f in SCENES_DIR.glob("*.toml"))
    raise SceneError(
        f"no scene {str(name_or_path)!r}: give a scene name ({', '.join(available)}) or a path to a .toml file"
    )


def scene_files() -> tuple[Path, ...]:
    """The scene files of ``scenes/``, by name."""
    return tuple(sorted(SCENES_DIR.glob("*.toml")))


def load_scene(name_or_path: str | Path = "assistive", regions: str | None = None) -> Scene:
    """Read and validate a scene file; ``regions`` ('square'|'circle') overrides the file's shape."""
    path = resolve_scene_path(name_or_path)
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as e:
        raise SceneError(f"{path}: not valid TOML: {e}") from None
    scene = scene_from_dict(data, source=str(path))
    if regions is not None:
        scene = scene.with_regions(regions)
    return scene


class _Reader:
    """Typed access to the parsed TOML with errors that name the key."""

    def __init__(self, source: str):
        self.source = source

    def fail(self, key: str, msg: str):
        raise SceneError(f"{self.source}: [{key}] {msg}")

    def table(self, d: dict, key: str, required: bool = True) -> dict:
        v = d.get(key.rsplit(".", 1)[-1])
        if v is None:
            if required:
                self.fail(key, "is missing")
            return {}
        if not isinstance(v, dict):
            self.fail(key, f"must be a table, got {type(v).__name__}")
        return v

    def number(self, d: dict, key: str, default=None, positive: bool = False) -> float:
        short = key.rsplit(".", 1)[-1]
        if short not in d:
            if default is None:
                self.fail(key, "is missing")
            return float(default)
        v = d[short]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            self.fail(key, f"must be a number, got {v!r}")
        if positive and v <= 0:
            self.fail(key, f"must be positive, got {v!r}")
        return float(v)

    def vector(self, d: dict, key: str, n: int, default=None) -> np.ndarray:
        short = key.rsplit(".", 1)[-1]
        if short not in d:
            if default is None:
                self.fail(key, f"is missing (a list of {n} numbers)")
            return np.asarray(default, dtype=float)
        v = d[short]
        if (
            not isinstance(v, list)
            or len(v) != n
            or not all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in v)
        ):
            self.fail(key, f"must be a list of {n} numbers, got {v!r}")
        return np.asarray(v, dtype=float)

    def string(self, d: dict, key: str, default=None, pattern: re.Pattern | None = None, what="") -> str:
        short = key.rsplit(".", 1)[-1]
        if short not in d:
            if default is None:
                self.fail(key, "is missing")
            return default
        v = d[short]
        if not isinstance(v, str) or (pattern is not None and not pattern.match(v)):
            self.fail(key, f"must be {what or 'a string'}, got {v!r}")
        return v

    def colour(self, d: dict, key: str) -> str:
        return self.string(d, key, default="#888888", pattern=_COLOUR, what='a colour "#rrggbb"')

    def unknown(self, d: dict, key: str, allowed: set[str]):
        extra = sorted(set(d) - allowed)
        if extra:
            self.fail(key, f"unknown key(s) {', '.join(extra)}; allowed: {', '.join(sorted(allowed))}")


SCENE_KEYS = ("name", "description", "object_size", "regions", "objects", "locations", "robot", "table", "walls",
              "seat", "tasks")


def scene_from_dict(data: dict, source: str = "<scene>", allow_empty: bool = False) -> Scene:
    """Build a validated :class:`Scene` from parsed TOML (see ``scenes/assistive.toml``).

    ``allow_empty`` accepts a scene without objects or locations (a blank scene being edited);
    a scene file needs at least one of each.
    """
    r = _Reader(source)
    r.unknown(data, "scene", set(SCENE_KEYS))
    name = r.string(data, "name", default=Path(source).stem)
    size = r.number(data, "object_size", default=0.08, positive=True)

    regions = r.table(data, "regions", required=False)
    r.unknown(regions, "regions", {"shape", "square_side", "circle_radius"})
    shape = r.string(regions, "regions.shape", default="square")
    if shape not in REGION_SHAPES:
        r.fail("regions.shape", f"must be one of {', '.join(REGION_SHAPES)}, got {shape!r}")
    side = r.number(regions, "regions.square_side", default=0.2, positive=True)
    radius = r.number(regions, "regions.circle_radius", default=0.1, positive=True)
    if side - size * math.sqrt(2) <= 0:
        r.fail("regions.square_side", f"{side} leaves no room for a cuboid of side {size}: need L > l*sqrt(2)")
    if radius - size * math.sqrt(2) / 2 <= 0:
        r.fail("regions.circle_radius", f"{radius} leaves no room for a cuboid of side {size}: need R > l*sqrt(2)/2")

    locs_raw = r.table(data, "locations", required=not allow_empty)
    if not locs_raw and not allow_empty:
        r.fail("locations", "must name at least one location")
    locations = []
    for lname, ld in locs_raw.items():
        key = f"locations.{lname}"
        if not _NAME.match(lname) or lname == INTER:
            r.fail(key, f"bad location name {lname!r}: use letters, digits and _, and not {INTER!r}")
        if not isinstance(ld, dict):
            r.fail(key, "must be a table with at least `label`")
        r.unknown(ld, key, {"label", "center", "colour", "capacity", "square_side", "circle_radius"})
        label = r.string(ld, f"{key}.label", pattern=_NAME, what="a label name (letters, digits, _)")
        center = None
        if "center" in ld:
            xy = r.vector(ld, f"{key}.center", 2)
            center = np.array([xy[0], xy[1], 0.0])
        capacity = ld.get("capacity", 1)
        if isinstance(capacity, bool) or not isinstance(capacity, int) or capacity < 1:
            r.fail(f"{key}.capacity", f"must be a whole number >= 1, got {capacity!r}")
        own_side = r.number(ld, f"{key}.square_side", default=None, positive=True) if "square_side" in ld else None
        own_radius = r.number(ld, f"{key}.circle_radius", default=None, positive=True) if "circle_radius" in ld else None
        l_side, l_radius = own_side or side, own_radius or radius
        if l_side - size * math.sqrt(2) <= 0:
            r.fail(f"{key}.square_side", f"{l_side} leaves no room for a cuboid of side {size}: need L > l*sqrt(2)")
        if l_radius - size * math.sqrt(2) / 2 <= 0:
            r.fail(f"{key}.circle_radius", f"{l_radius} leaves no room for a cuboid of side {size}: need R > l*sqrt(2)/2")
        for shape_key, fits in (("square_side", square_fit(l_side, size)), ("circle_radius", circle_fit(l_radius, size))):
            if capacity > fits:
                what = f"side {l_side:g}" if shape_key == "square_side" else f"radius {l_radius:g}"
                r.fail(f"{key}.capacity", f"{capacity} cuboids of side {size:g} do not surely fit in a {shape_key.split('_')[0]} "
                       f"region of {what} (at most {fits}: each needs a disk of radius l*sqrt(2)/2 = {size * math.sqrt(2) / 2:.3f}); "
                       f"make `{shape_key}` larger or the capacity smaller")
        locations.append(Location(lname, label, center, r.colour(ld, f"{key}.colour"), capacity, own_side, own_radius))

    objs_raw = r.table(data, "objects", required=not allow_empty)
    if not objs_raw and not allow_empty:
        r.fail("objects", "must name at least one object")
    room = sum(loc.capacity for loc in locations)
    if len(objs_raw) > room:
        r.fail("objects", f"{len(objs_raw)} objects do not fit in {len(locations)} locations, which hold {room} in all")
    loc_names = [loc.name for loc in locations]
    objects, taken = [], {}
    for oname, od in objs_raw.items():
        key = f"objects.{oname}"
        if not _NAME.match(oname):
            r.fail(key, f"bad object name {oname!r}: use letters, digits and _")
        if not isinstance(od, dict):
            r.fail(key, "must be a table with at least `at`")
        r.unknown(od, key, {"at", "colour"})
        at = r.string(od, f"{key}.at")
        if at not in loc_names:
            r.fail(f"{key}.at", f"unknown location {at!r}; valid: {', '.join(loc_names)}")
        cap = locations[loc_names.index(at)].capacity
        if len(taken.get(at, [])) >= cap:
            held = ", ".join(repr(o) for o in taken[at])
            r.fail(f"{key}.at", f"location {at!r} already holds {held} (its capacity is {cap})")
        taken.setdefault(at, []).append(oname)
        objects.append(ObjectSpec(oname, at, r.colour(od, f"{key}.colour"), size))

    scene = Scene(
        name=name,
        description=r.string(data, "description", default=""),
        objects=tuple(objects),
        locations=tuple(locations),
        object_size=size,
        region_shape=shape,
        square_side=side,
        circle_radius=radius,
        source=source,
        data=data,
    )
    scene = dataclasses.replace(scene, tasks=_tasks(scene, data, r))
    if "robot" not in data:
        return scene
    return _with_geometry(scene, data, r)


def _tasks(scene: Scene, data: dict, r: _Reader) -> tuple[TaskPreset, ...]:
    """The ``[[tasks]]`` presets, each formula checked like a typed one (syntax, co-safety, the
    scene's propositions: ``core.ltl.parse_task``); a bad one is refused naming the preset."""
    raw = data.get("tasks", [])
    if not isinstance(raw, list):
        r.fail("tasks", "must be an array of tables [[tasks]] with title, sentence and formula")
    from core.ltl import TaskError, parse_task  # core.ltl does not import the scene module

    out: list[TaskPreset] = []
    for i, td in enumerate(raw):
        key = f"tasks.{i}"
        if not isinstance(td, dict):
            r.fail(key, "must be a table with title, sentence and formula")
        r.unknown(td, key, {"title", "sentence", "formula"})
        title = r.string(td, f"{key}.title")
        if not title.strip():
            r.fail(f"{key}.title", "must not be empty")
        if any(t.title == title for t in out):
            r.fail(f"{key}.title", f"preset {title!r} is defined twice; give each preset its own title")
        formula = r.string(td, f"{key}.formula")
        try:
            parse_task(formula, scene)
        except TaskError as e:
            r.fail(f"{key}.formula", f"preset {title!r}: {e.message}" + (f" ({e.hint})" if e.hint else ""))
        out.append(TaskPreset(title, r.string(td, f"{key}.sentence", default=""), formula))
    return tuple(out)


def _with_geometry(scene: Scene, data: dict, r: _Reader) -> Scene:
    missing = [loc.name for loc in scene.locations if loc.center is None]
    if missing:
        r.fail(f"locations.{missing[0]}.center", "is missing: a scene with a robot needs every location's centre")
    rd = r.table(data, "robot")
    r.unknown(rd, "robot", {"model", "base", "yaw", "home", "inter", "grasp_height", "approach_height"})
    model = r.string(rd, "robot.model", default="kinova")
    if model != "kinova":
        r.fail("robot.model", f"unknown robot {model!r}; valid: kinova")
    robot = RobotSpec(
        model=model,
        base=r.vector(rd, "robot.base", 3, default=[0, 0, 0]),
        yaw=r.number(rd, "robot.yaw", default=0.0),
        home=r.vector(rd, "robot.home", 6),
        inter=r.vector(rd, "robot.inter", 3),
        grasp_height=r.number(rd, "robot.grasp_height", positive=True),
        approach_height=r.number(rd, "robot.approach_height", positive=True),
    )

    td = r.table(data, "table")
    r.unknown(td, "table", {"top", "x", "y", "thickness", "colour", "margin"})
    top = r.number(td, "table.top", default=0.0)
    tx = r.vector(td, "table.x", 2)
    ty = r.vector(td, "table.y", 2)
    thick = r.number(td, "table.thickness", default=0.04, positive=True)
    if tx[1] <= tx[0] or ty[1] <= ty[0]:
        r.fail("table", "x and y must be [min, max] with min < max")
    table = Box(
        "table",
        np.array([(tx[0] + tx[1]) / 2, (ty[0] + ty[1]) / 2, top - thick / 2]),
        np.array([tx[1] - tx[0], ty[1] - ty[0], thick]),
        r.colour(td, "table.colour"),
    )
    overlap = region_overlap(scene)
    if overlap:
        r.fail("locations", overlap)
    for loc in scene.locations:
        half = scene.side_of(loc.name) / 2
        c = loc.center
        if not (tx[0] + half <= c[0] <= tx[1] - half and ty[0] + half <= c[1] <= ty[1] - half):
            r.fail(f"locations.{loc.name}.center", f"{c[:2].tolist()} puts the region off the table")

    walls, planes = [], []
    for wname, wd in r.table(data, "walls", required=False).items():
        key = f"walls.{wname}"
        if not isinstance(wd, dict):
            r.fail(key, "must be a table")
        r.unknown(wd, key, {"center", "size", "normal", "colour", "margin"})
        center = r.vector(wd, f"{key}.center", 3)
        wsize = r.vector(wd, f"{key}.size", 3)
        normal = r.vector(wd, f"{key}.normal", 3)
        if np.linalg.norm(normal) < 1e-9:
            r.fail(f"{key}.normal", "must not be zero")
        normal = normal / np.linalg.norm(normal)
        margin = r.number(wd, f"{key}.margin", default=0.02)
        face = center + normal * (0.5 * float(np.abs(normal) @ wsize))
        walls.append(Box(wname, center, wsize, r.colour(wd, f"{key}.colour")))
        planes.append(ConstraintPlane(wname, normal, float(normal @ face) + margin))

    seat = []
    seat_raw = data.get("seat", [])
    if not isinstance(seat_raw, list):
        r.fail("seat", "must be an array of tables [[seat]]")
    for i, sd in enumerate(seat_raw):
        key = f"seat.{i}"
        if not isinstance(sd, dict):
            r.fail(key, "must be a table")
        r.unknown(sd, key, {"center", "size", "colour"})
        seat.append(Box(f"seat{i}", r.vector(sd, f"{key}.center", 3), r.vector(sd, f"{key}.size", 3), r.colour(sd, f"{key}.colour")))

    return dataclasses.replace(
        scene,
        robot=robot,
        table_top=top,
        table=table,
        table_margin=r.number(td, "table.margin", default=0.005),
        walls=tuple(walls),
        wall_planes=tuple(planes),
        seat=tuple(seat),
    )

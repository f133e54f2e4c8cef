"""Reading a scene file: typed access to the TOML with errors that name the key, the whole
scene validated (names, colours, capacities that fit, regions apart, geometry), derived sizes
computed (§6.3.1), presets read.

>>> scene = load_scene("assistive")
>>> scene.propositions[:3]
('meat.prep', 'meat.heat', 'meat.cool')
"""

from __future__ import annotations

import dataclasses
import math
import re
import tomllib
from pathlib import Path
from typing import Callable

import numpy as np

from core.scene.arms import arm_data, arm_names, stroke_refusal
from core.scene.model import (
    INTER,
    REGION_SHAPES,
    SCENES_DIR,
    Box,
    ConstraintPlane,
    Location,
    ObjectSpec,
    RobotSpec,
    Scene,
    SceneError,
    TaskPreset,
    region_overlap,
)
from core.scene.packing import (
    RoomGeometry,
    circle_fit,
    half_diagonal,
    initial_layout,
    square_fit,
    target_distance,
)
from core.scene.packing import room as packing_room
from core.scene.shapes import SHAPES, ObjectShape, default_density

TaskCheck = Callable[[str, Scene], "str | None"]
"""What is wrong with a preset's formula on a scene (a sentence), or None when it is a valid task."""

_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_COLOUR = re.compile(r"^#[0-9a-fA-F]{6}$")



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


def load_scene(name_or_path: str | Path = "assistive", regions: str | None = None,
               check_task: TaskCheck | None = None) -> Scene:
    """Read and validate a scene file; ``regions`` ('square'|'circle') overrides the file's shape.
    ``check_task`` checks each preset's formula (the planning layer's :func:`core.planning.load_scene`
    passes the task parser; this layer knows no formulas)."""
    path = resolve_scene_path(name_or_path)
    text = path.read_text()
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise SceneError(f"{path}: not valid TOML: {e}") from None
    scene = dataclasses.replace(scene_from_dict(data, source=str(path), check_task=check_task), text=text)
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


def scene_from_dict(data: dict, source: str = "<scene>", allow_empty: bool = False,
                    check_task: TaskCheck | None = None) -> Scene:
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
            what = f"side {l_side:g}" if shape_key == "square_side" else f"radius {l_radius:g}"
            if capacity > 1 and fits >= capacity:  # the landing's room (issue 19): what the robot can really put down
                shape_name = "square" if shape_key == "square_side" else "circle"
                target = l_side - size * math.sqrt(2) if shape_name == "square" else l_radius - size * math.sqrt(2) / 2
                geometry = RoomGeometry(half_diagonal(size))
                landed = packing_room(shape_name, (0.0, 0.0), target, [], [], geometry, capacity)
                if capacity > landed:
                    r.fail(f"{key}.capacity", f"{capacity} cuboids of side {size:g} cannot be put down one by one in a "
                           f"{shape_name} region of {what}: the landing keeps their centres {geometry.pitch:.3f} m apart "
                           f"inside the relaxed target, which takes {landed}; make `{shape_key}` larger or the capacity smaller")
            if capacity > fits:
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
        r.unknown(od, key, set(OBJECT_KEYS))
        at = r.string(od, f"{key}.at")
        position = tuple(float(v) for v in r.vector(od, f"{key}.position", 2)) if "position" in od else None
        if at not in loc_names:
            r.fail(f"{key}.at", f"unknown location {at!r}; valid: {', '.join(loc_names)}")
        cap = locations[loc_names.index(at)].capacity
        if len(taken.get(at, [])) >= cap:
            held = ", ".join(repr(o) for o in taken[at])
            r.fail(f"{key}.at", f"location {at!r} already holds {held} (its capacity is {cap})")
        taken.setdefault(at, []).append(oname)
        geometry = _object_shape(od, key, r, source)
        density = r.number(od, f"{key}.density", positive=True) if "density" in od else None
        objects.append(ObjectSpec(oname, at, r.colour(od, f"{key}.colour"), size, position, geometry, density))
    _check_fit(objects, locations, side, radius, r)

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
    scene = dataclasses.replace(scene, tasks=_tasks(scene, data, r, check_task))
    if "robot" not in data:
        return scene
    scene = _with_geometry(scene, data, r)
    _check_start(scene, r)
    return scene


def _check_start(scene: Scene, r: _Reader) -> None:
    """The start must hold what the file claims (issue 19): a given ``position`` lies inside its
    location's region (the relaxed target, in both shapes) and clear of every other footprint, and the
    objects of a location can be laid out (:func:`core.scene.packing.initial_layout`)."""
    l = scene.object_size
    given = [o for o in scene.objects if o.position is not None]
    for o in given:
        loc = scene.location(o.initial)
        for shape in ("square", "circle"):
            size = scene.target_side_of(loc.name) if shape == "square" else scene.target_radius_of(loc.name)
            if target_distance(shape, loc.center, size, np.array([o.position]))[0] > 1e-9:
                where = f"the square of side {size:.3f} m" if shape == "square" else f"the disk of radius {size:.3f} m"
                r.fail(f"objects.{o.name}.position", f"{list(o.position)} is not inside {loc.name}'s {shape} region: "
                       f"the centre must lie in {where} around {loc.center[:2].tolist()} (the relaxed target), so the footprint stays in")
    for shape in ("square", "circle"):
        try:
            layout = initial_layout(scene, shape)
        except ValueError as e:
            loc = str(e).split("'")[1]
            first = next(o for o in scene.objects if o.initial == loc)
            r.fail(f"objects.{first.name}.at", f"with {shape} regions {e}")
        for i, a in enumerate(scene.objects):
            for b in scene.objects[i + 1:]:
                if a.position is None and b.position is None:
                    continue
                if float(np.linalg.norm(layout[a.name] - layout[b.name])) < l * math.sqrt(2) - 1e-9:
                    o = a if a.position is not None else b
                    r.fail(f"objects.{o.name}.position", f"the {a.name} and the {b.name} would stand on each other "
                           f"(centres closer than l*sqrt(2) = {l * math.sqrt(2):.3f} m)")


OBJECT_KEYS = ("at", "colour", "position", "shape", "size", "radius", "height", "mesh", "scale", "density")


def _object_shape(od: dict, key: str, r: _Reader, source: str) -> ObjectShape | None:
    """The object's ``shape`` (box: ``size = [x, y, z]``; cylinder: ``radius``, ``height``; mesh:
    ``mesh = "PATH"``, ``scale``), or None for the scene's default cube."""
    kind = r.string(od, f"{key}.shape", default="mesh" if "mesh" in od else "")
    if not kind:
        extra = sorted(k for k in ("size", "radius", "height", "scale") if k in od)
        if extra:
            r.fail(f"{key}.shape", f"is missing: {', '.join(extra)} need a shape ({', '.join(SHAPES)})")
        return None
    if kind not in SHAPES:
        r.fail(f"{key}.shape", f"must be one of {', '.join(SHAPES)}, got {kind!r}")
    allowed = {"box": {"size"}, "cylinder": {"radius", "height"}, "mesh": {"mesh", "scale"}}[kind]
    wrong = sorted(k for k in ("size", "radius", "height", "mesh", "scale") if k in od and k not in allowed)
    if wrong:
        r.fail(key, f"a {kind} takes {', '.join(sorted(allowed))}, not {', '.join(wrong)}")
    if kind == "box":
        size = r.vector(od, f"{key}.size", 3)
        if np.any(size <= 0):
            r.fail(f"{key}.size", f"must be three positive extents [x, y, z] (m), got {size.tolist()}")
        return ObjectShape.box(*size)
    if kind == "cylinder":
        return ObjectShape.cylinder(r.number(od, f"{key}.radius", positive=True), r.number(od, f"{key}.height", positive=True))
    name = r.string(od, f"{key}.mesh", what="a mesh file path")
    path = mesh_path(name, source)
    if path is None:
        r.fail(f"{key}.mesh", f"no mesh file {name!r} beside the scene or in {SCENES_DIR / 'meshes'}")
    scale = r.number(od, f"{key}.scale", default=1.0, positive=True)
    try:
        return ObjectShape.from_mesh(path, scale, name=name)
    except Exception as e:  # trimesh raises many kinds on a bad file
        r.fail(f"{key}.mesh", f"cannot read {name!r} as a mesh (STL, OBJ, PLY): {e}")


def mesh_path(name: str, source: str = "") -> Path | None:
    """The file a scene's ``mesh = "name"`` means: beside the scene file, else in ``scenes/`` (for
    example ``meshes/mug.stl``); None when there is none. Only files under those folders count."""
    p = Path(name)
    bases = [Path(source).resolve().parent] if source and Path(source).is_file() else []  # a file's folder, not the cwd
    bases.append(SCENES_DIR.resolve())
    for base in bases:
        c = (base / p).resolve()
        if c.is_file() and (c.is_relative_to(base) or c.is_relative_to(SCENES_DIR.resolve())):
            return c
    return None


def _check_fit(objects: list[ObjectSpec], locations: list[Location], side: float, radius: float, r: _Reader) -> None:
    """Every object's footprint fits in every region (L > 2 r, R > r: the relaxed target keeps room)."""
    for obj in objects:
        rho = obj.footprint_radius
        for loc in locations:
            L, R = loc.square_side or side, loc.circle_radius or radius
            if L - 2.0 * rho <= 0 or R - rho <= 0:
                r.fail(f"objects.{obj.name}", f"its footprint (circumradius {rho:.3f} m) leaves no room in the region of "
                       f"{loc.name} (square side {L:g}, radius {R:g}): need L > 2 r and R > r; make the object smaller")


def _check_gripper(scene: Scene, r: _Reader) -> None:
    """Refuse an object of its own shape the arm's gripper cannot take (too wide, too flat, too heavy:
    :attr:`core.scene.arms.ArmData.limits`), naming the limit. The default cube keeps the stroke check
    of :func:`core.scene.arms.stroke_refusal` alone (the thesis's scenes as they were)."""
    g = scene.robot.grasp_height
    dflt = default_density(scene.object_size)
    limits = arm_data(scene.robot.model).limits
    for obj in scene.objects:
        if obj.shape is None:
            continue
        why = obj.geometry.refusal(limits, g, obj.geometry.volume * (obj.density or dflt))
        if why:
            r.fail(f"objects.{obj.name}", f"the {obj.geometry.describe()} {why}")


def _tasks(scene: Scene, data: dict, r: _Reader, check_task: TaskCheck | None) -> tuple[TaskPreset, ...]:
    """The ``[[tasks]]`` presets; with ``check_task`` each formula is checked like a typed one
    (syntax, co-safety, the scene's propositions) and a bad one is refused naming the preset."""
    raw = data.get("tasks", [])
    if not isinstance(raw, list):
        r.fail("tasks", "must be an array of tables [[tasks]] with title, sentence and formula")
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
        problem = None if check_task is None else check_task(formula, scene)
        if problem:
            r.fail(f"{key}.formula", f"preset {title!r}: {problem}")
        out.append(TaskPreset(title, r.string(td, f"{key}.sentence", default=""), formula))
    return tuple(out)


def _with_geometry(scene: Scene, data: dict, r: _Reader) -> Scene:
    missing = [loc.name for loc in scene.locations if loc.center is None]
    if missing:
        r.fail(f"locations.{missing[0]}.center", "is missing: a scene with a robot needs every location's centre")
    rd = r.table(data, "robot")
    r.unknown(rd, "robot", {"model", "base", "yaw", "home", "inter", "grasp_height", "approach_height"})
    model = r.string(rd, "robot.model", default="kinova")
    arm = arm_data(model)
    if arm is None:
        r.fail("robot.model", f"unknown robot {model!r}; valid: {', '.join(arm_names())}")
    refusal = stroke_refusal(arm, {o.name: o.geometry.grasp_width for o in scene.objects})  # a cube's: its side
    if refusal:
        r.fail("robot.model", refusal)
    robot = RobotSpec(
        model=model,
        base=r.vector(rd, "robot.base", 3, default=[0, 0, 0]),
        yaw=r.number(rd, "robot.yaw", default=0.0),
        home=r.vector(rd, "robot.home", arm.dof) if "home" in rd else None,  # None: found by IK (core.robots.fit)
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

    scene = dataclasses.replace(
        scene,
        robot=robot,
        table_top=top,
        table=table,
        table_margin=r.number(td, "table.margin", default=0.005),
        walls=tuple(walls),
        wall_planes=tuple(planes),
        seat=tuple(seat),
    )
    _check_gripper(scene, r)
    return scene

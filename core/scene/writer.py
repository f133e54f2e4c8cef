"""Writing a scene back as a TOML file with tomlkit: what the studio's **Save scene** downloads, and
what ``python -m core.plan --scene FILE`` and ``python -m studio --scene FILE`` read.

:func:`scene_data` is the scene's data as a scene file states it (the parsed TOML it was built from,
with the region shape in force); :func:`to_toml` writes any such data: tables, arrays of tables
(``[[seat]]``, ``[[tasks]]``), strings, numbers, booleans and lists of them. Given the text of the
file the data came from, it edits that file (tomlkit round-trips comments, key order and formatting),
so a scene saved from the page keeps its file's comments.
"""

from __future__ import annotations

import copy
import math

import tomlkit
import tomlkit.items

from core.scene import SCENE_KEYS, Scene


def scene_data(scene: Scene) -> dict:
    """A deep copy of the scene's file data, with the region shape in force (``--regions``)."""
    data = copy.deepcopy(scene.data)
    data.setdefault("regions", {})["shape"] = scene.region_shape
    data.setdefault("name", scene.name)
    return data


def _plain(v):
    """``v`` as TOML-ready Python data: numpy values as lists and floats, non-finite numbers refused."""
    if hasattr(v, "tolist") and not isinstance(v, (bool, int, float, str)):  # numpy scalars and arrays
        v = v.tolist()
    if isinstance(v, float) and not math.isfinite(v):
        raise ValueError(f"a scene file holds finite numbers only, got {v!r}")
    if isinstance(v, dict):
        for k in v:
            if not isinstance(k, str):
                raise TypeError(f"TOML keys are strings, got {k!r}")
        return {k: _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if v is None or not isinstance(v, (bool, int, float, str)):
        raise TypeError(f"cannot write {type(v).__name__} {v!r} to TOML")
    return v


def _is_table_array(v) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)


def _merge(container, data: dict) -> None:
    """Make the tomlkit ``container`` (a document or table) hold exactly ``data``, keeping every key
    that did not change as it was written (its comments, formatting and place) and adding new ones
    after the others."""
    for k in [k for k in container if k not in data]:
        del container[k]
    for k, v in data.items():
        old = container.get(k)
        if isinstance(v, dict) and isinstance(old, dict) and not isinstance(old, tomlkit.items.InlineTable):
            _merge(old, v)
        elif old is None or _unwrapped(old) != v:
            container[k] = _item(v)


def _unwrapped(item):
    return item.unwrap() if hasattr(item, "unwrap") else item


def _item(v):
    if isinstance(v, dict):
        table = tomlkit.table()
        for k, x in v.items():
            table[k] = _item(x)
        return table
    if _is_table_array(v):
        aot = tomlkit.aot()
        for x in v:
            aot.append(_item(x))
        return aot
    return v


def to_toml(data: dict, header: str = "", base: str = "") -> str:
    """TOML text of ``data`` (``tomllib.loads`` gives ``data`` back), written with tomlkit.

    ``base`` is the text of the file the data was read from: what did not change keeps its comments,
    key order and formatting. ``header`` becomes comments at the top (unless ``base`` already starts
    with them)."""
    data = _plain(data)
    doc = tomlkit.parse(base) if base else tomlkit.document()
    ordered = data if base else ({k: data[k] for k in SCENE_KEYS if k in data} | data)
    _merge(doc, ordered)
    text = tomlkit.dumps(doc)
    comments = "".join(f"# {line}".rstrip() + "\n" for line in header.splitlines())
    if comments and not text.startswith(comments):
        text = comments + ("\n" if base else "") + text
    return text.lstrip("\n") if not comments else text


def scene_toml(scene: Scene, header: str = "") -> str:
    """The scene as a scene file: the file it was read from, comments kept, with what changed."""
    return to_toml(scene_data(scene), header, base=scene.text)


def meaning(scene: Scene) -> dict:
    """What a scene says, comments and key order aside: equal for two scenes exactly when they plan,
    move and look the same (numbers rounded to 0.1 mm / 1e-6)."""

    def num(v):
        return [round(float(x), 6) for x in v] if v is not None and hasattr(v, "__len__") else (
            None if v is None else round(float(v), 6))

    robot = scene.robot
    return {
        "name": scene.name,
        "description": scene.description,
        "objects": [(o.name, o.initial, o.colour.lower(), num(o.size), num(o.position), o.geometry.kind, num(o.geometry.size),
                     o.geometry.mesh, num(o.density)) for o in scene.objects],
        "locations": [(loc.name, loc.label, num(loc.center), loc.colour.lower(), loc.capacity, num(loc.square_side),
                       num(loc.circle_radius)) for loc in scene.locations],
        "regions": (scene.region_shape, num(scene.square_side), num(scene.circle_radius)),
        "robot": None if robot is None else (robot.model, num(robot.base), num(robot.yaw), num(robot.home), num(robot.inter),
                                             num(robot.grasp_height), num(robot.approach_height)),
        "table": None if scene.table is None else (num(scene.table.center), num(scene.table.size), scene.table.colour.lower(),
                                                   num(scene.table_top), num(scene.table_margin)),
        "walls": [(w.name, num(w.center), num(w.size), w.colour.lower()) for w in scene.walls],
        "wall_planes": [(p.name, num(p.normal), num(p.offset)) for p in scene.wall_planes],
        "seat": [(b.name, num(b.center), num(b.size), b.colour.lower()) for b in scene.seat],
        "tasks": [(t.title, t.sentence, t.formula) for t in scene.tasks],
    }

"""Writing a scene back as a TOML file (``tomllib`` only reads): what the studio's **Save scene**
downloads, and what ``python -m core.plan --scene FILE`` and ``python -m studio --scene FILE`` read.

:func:`scene_data` is the scene's data as a scene file states it (the parsed TOML it was built from,
with the region shape in force); :func:`to_toml` writes any such data: tables, arrays of tables
(``[[seat]]``, ``[[tasks]]``), strings, numbers, booleans and lists of them.
"""

from __future__ import annotations

import copy
import json
import math
import re

from core.scene import SCENE_KEYS, Scene

_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def scene_data(scene: Scene) -> dict:
    """A deep copy of the scene's file data, with the region shape in force (``--regions``)."""
    data = copy.deepcopy(scene.data)
    data.setdefault("regions", {})["shape"] = scene.region_shape
    data.setdefault("name", scene.name)
    return data


def _key(k: str) -> str:
    if not isinstance(k, str):
        raise TypeError(f"TOML keys are strings, got {k!r}")
    return k if _BARE_KEY.match(k) else json.dumps(k, ensure_ascii=False)


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError(f"a scene file holds finite numbers only, got {v!r}")
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)  # JSON's escapes are TOML basic-string escapes
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + "}"
    if hasattr(v, "tolist"):  # numpy scalars and arrays
        return _value(v.tolist())
    raise TypeError(f"cannot write {type(v).__name__} {v!r} to TOML")


def _is_table_array(v) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)


def _emit(table: dict, path: tuple[str, ...], out: list[str]) -> None:
    scalars = {k: v for k, v in table.items() if not isinstance(v, dict) and not _is_table_array(v)}
    if path and (scalars or not table):
        out.append(f"\n[{'.'.join(_key(p) for p in path)}]")
    out.extend(f"{_key(k)} = {_value(v)}" for k, v in scalars.items())
    for k, v in table.items():
        if isinstance(v, dict):
            _emit(v, (*path, k), out)
    for k, v in table.items():
        if _is_table_array(v):
            for item in v:
                out.append(f"\n[[{'.'.join(_key(p) for p in (*path, k))}]]")
                out.extend(f"{_key(ik)} = {_value(iv)}" for ik, iv in item.items())


def to_toml(data: dict, header: str = "") -> str:
    """TOML text of ``data`` (``tomllib.loads`` gives ``data`` back); ``header`` becomes comments."""
    ordered = {k: data[k] for k in SCENE_KEYS if k in data} | {k: v for k, v in data.items() if k not in SCENE_KEYS}
    out = [f"# {line}".rstrip() for line in header.splitlines()]
    _emit(ordered, (), out)
    return "\n".join(out).lstrip("\n") + "\n"


def scene_toml(scene: Scene, header: str = "") -> str:
    """The scene as a scene file."""
    return to_toml(scene_data(scene), header)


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
        "objects": [(o.name, o.initial, o.colour.lower(), num(o.size)) for o in scene.objects],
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

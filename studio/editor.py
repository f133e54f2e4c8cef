"""Editing the scene in the page: every edit is a change to the scene file's data, validated by the
same :func:`core.scene.scene_from_dict` as a file, and applied whole or not at all.

:class:`SceneDraft` holds the data; each edit method copies it, changes the copy, validates it and,
only when the scene loader accepts it, keeps it and returns the new :class:`core.scene.Scene`. A
refused edit raises :class:`EditRefused` naming the field (for the message next to it) and leaves
the draft as it was. Renaming an object rewrites the scene's task presets (``meat.heat`` becomes
``steak.heat``); removing one that a preset uses is refused naming the preset.
"""

from __future__ import annotations

import copy
import re

import numpy as np

from core.planning import scene_from_dict
from core.scene import Scene, SceneError

SOURCE = "the page"
PALETTE = ("#d62728", "#2ca02c", "#1f5bd6", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22")


SHAPE_KEYS = ("shape", "size", "radius", "height", "mesh", "scale")
"""An object's shape keys in the scene file (the object's others: at, colour, density)."""


class EditRefused(ValueError):
    """An edit the scene loader refuses: ``field`` is where the page shows ``str(self)``."""

    def __init__(self, field: str, message: str):
        super().__init__(message)
        self.field = field


def _message(e: SceneError) -> str:
    text = str(e)
    return text[len(SOURCE) + 2:] if text.startswith(SOURCE + ": ") else text


_KEY = re.compile(r"^\[(objects|locations)\.[^.\]]+\.(\w+)\]")
_FIELD_NAMES = {"objects": "object", "locations": "location"}


def _field_of(message: str, default: str) -> str:
    """The field a loader message is about (``[locations.heat.center] ...`` -> ``location.center``)."""
    m = _KEY.match(message)
    if m:
        return f"{_FIELD_NAMES[m.group(1)]}.{m.group(2)}"
    if message.startswith("[regions."):
        return "regions.size"
    return default


def blank_data(scene: Scene) -> dict:
    """A new scene: the robot and the table of ``scene`` (and its region sizes), no objects, no
    locations, no walls, no tasks."""
    d = scene.data
    out = {"name": "blank", "description": "A new scene made in the studio.",
           "object_size": d.get("object_size", scene.object_size)}
    for key in ("regions", "robot", "table"):
        if key in d:
            out[key] = copy.deepcopy(d[key])
    out["regions"] = {**out.get("regions", {}), "shape": scene.region_shape}
    out["objects"], out["locations"] = {}, {}
    return out


class SceneDraft:
    """The scene being edited, as scene-file data; ``scene`` is its validated :class:`Scene`."""

    def __init__(self, data: dict, source: str = SOURCE, text: str = ""):
        self.source = source
        self.text = text
        """The file the draft was opened from: Save edits it (comments kept); '' for a new scene."""
        self.data = copy.deepcopy(data)
        self.scene = self._validate(self.data, "scene")

    def _validate(self, data: dict, field: str) -> Scene:
        try:
            return scene_from_dict(data, source=SOURCE, allow_empty=True)
        except SceneError as e:
            raise EditRefused(_field_of(_message(e), field), _message(e)) from None

    def _apply(self, field: str, change) -> Scene:
        """Change a copy of the data; keep it only when the scene loader accepts it."""
        data = copy.deepcopy(self.data)
        data.setdefault("objects", {})
        data.setdefault("locations", {})
        change(data)
        scene = self._validate(data, field)
        self.data, self.scene = data, scene
        return scene

    # ---- names -------------------------------------------------------------------------------
    def free_name(self, stem: str, taken) -> str:
        i = 1
        while f"{stem}{i}" in taken:
            i += 1
        return f"{stem}{i}"

    # ---- objects -----------------------------------------------------------------------------
    def add_object(self, name: str | None = None, colour: str | None = None, at: str | None = None) -> Scene:
        objects = self.data.get("objects", {})
        name = name or self.free_name("object", objects)
        if name in objects:
            raise EditRefused("object.name", f"there is already an object {name!r}; choose another name")
        if at is None:
            taken = {o.get("at") for o in objects.values()}
            free = [n for n in self.data.get("locations", {}) if n not in taken]
            if not free:
                raise EditRefused("object.at", "every location holds an object: add a location first")
            at = free[0]
        colour = colour or PALETTE[len(objects) % len(PALETTE)]
        return self._apply("object.name", lambda d: d["objects"].__setitem__(name, {"at": at, "colour": colour}))

    def set_object(self, name: str, *, new_name: str | None = None, colour: str | None = None, at: str | None = None,
                   shape: dict | None = None) -> Scene:
        """Rename, recolour, move the start of or reshape object ``name`` (one validated edit).

        ``shape``: the object's shape keys of the scene file (issue 20): ``{"shape": "box", "size":
        [x, y, z]}``, ``{"shape": "cylinder", "radius": r, "height": h}``, ``{"mesh": "meshes/mug.stl",
        "scale": s}``, or ``{}`` for the scene's default cube; validated like a file (a mesh only from
        ``scenes/``, an object the gripper cannot take refused naming the limit)."""
        self._need("objects", name, "object.name")
        field = ("object.name" if new_name not in (None, name) else "object.shape" if shape is not None
                 else "object.colour" if colour is not None else "object.at")

        def change(d):
            entry = dict(d["objects"][name])
            if colour is not None:
                entry["colour"] = colour
            if at is not None:
                entry["at"] = at
            if shape is not None:
                entry = {k: v for k, v in entry.items() if k not in SHAPE_KEYS} | shape
            if new_name not in (None, name):
                if new_name in d["objects"]:
                    raise EditRefused("object.name", f"there is already an object {new_name!r}; choose another name")
                d["objects"] = {(new_name if k == name else k): (entry if k == name else v) for k, v in d["objects"].items()}
                for t in d.get("tasks", []):
                    if isinstance(t, dict) and isinstance(t.get("formula"), str):
                        t["formula"] = re.sub(rf"\b{re.escape(name)}\.", f"{new_name}.", t["formula"])
            else:
                d["objects"][name] = entry

        return self._apply(field, change)

    def remove_object(self, name: str) -> Scene:
        self._need("objects", name, "object.name")
        return self._apply("object.name", lambda d: d["objects"].pop(name))

    # ---- locations ---------------------------------------------------------------------------
    def add_location(self, name: str | None = None, label: str | None = None, center=None) -> Scene:
        locations = self.data.get("locations", {})
        name = name or self.free_name("loc", locations)
        if name in locations:
            raise EditRefused("location.name", f"there is already a location {name!r}; choose another name")
        entry = {"label": label or name}
        if center is not None:
            entry["center"] = [round(float(v), 4) for v in center[:2]]
        entry["colour"] = "#9a9a9a"
        return self._apply("location.name", lambda d: d["locations"].__setitem__(name, entry))

    def set_location(self, name: str, *, new_name: str | None = None, label: str | None = None, center=None,
                     capacity: int | None = None, size: tuple[str, float | None] | None = None) -> Scene:
        """Rename, relabel, move location ``name``, set how many objects its region holds and its own
        region size (``size = (shape, value)``; value None: the scene's ``[regions]`` size). Objects
        starting there follow a rename."""
        self._need("locations", name, "location.name")
        field = ("location.name" if new_name not in (None, name) else "location.label" if label is not None
                 else "location.center")

        def change(d):
            entry = dict(d["locations"][name])
            if label is not None:
                entry["label"] = label
            if center is not None:
                entry["center"] = [round(float(v), 4) for v in center[:2]]
            if capacity is not None:
                entry["capacity"] = capacity
                if capacity == 1:
                    entry.pop("capacity")
            if size is not None:
                key = {"square": "square_side", "circle": "circle_radius"}.get(size[0])
                if key is None:
                    raise EditRefused("location.size", f"regions are square or circle, not {size[0]!r}")
                if size[1] is None:
                    entry.pop(key, None)
                else:
                    entry[key] = size[1]
            if new_name not in (None, name):
                if new_name in d["locations"]:
                    raise EditRefused("location.name", f"there is already a location {new_name!r}; choose another name")
                d["locations"] = {(new_name if k == name else k): (entry if k == name else v) for k, v in d["locations"].items()}
                for o in d["objects"].values():
                    if isinstance(o, dict) and o.get("at") == name:
                        o["at"] = new_name
            else:
                d["locations"][name] = entry

        return self._apply(field, change)

    def remove_location(self, name: str) -> Scene:
        self._need("locations", name, "location.name")
        held = [o for o, od in self.data.get("objects", {}).items() if isinstance(od, dict) and od.get("at") == name]
        if held:
            raise EditRefused("location.name", f"{held[0]!r} starts at {name!r}: move or remove it first")
        return self._apply("location.name", lambda d: d["locations"].pop(name))

    # ---- regions -----------------------------------------------------------------------------
    def set_region_size(self, shape: str, size: float) -> Scene:
        """The side L of square regions or the radius R of circular ones (§6.3.1)."""
        key = {"square": "square_side", "circle": "circle_radius"}.get(shape)
        if key is None:
            raise EditRefused("regions.size", f"regions are square or circle, not {shape!r}")
        return self._apply("regions.size", lambda d: d.setdefault("regions", {}).__setitem__(key, size))

    def set_positions(self, centres: dict[str, np.ndarray], placement: dict[str, str | None]) -> Scene:
        """Fold the page's dragged region centres and objects' start locations into the data."""

        def change(d):
            for name, c in centres.items():
                if name in d["locations"]:
                    d["locations"][name]["center"] = [round(float(c[0]), 4), round(float(c[1]), 4)]
            for obj, loc in placement.items():
                if loc is not None and obj in d["objects"]:
                    d["objects"][obj]["at"] = loc

        return self._apply("scene", change)

    def _need(self, table: str, name: str, field: str) -> None:
        if name not in self.data.get(table, {}):
            what = table[:-1]
            have = ", ".join(self.data.get(table, {})) or "none"
            raise EditRefused(field, f"there is no {what} {name!r} (have: {have})")

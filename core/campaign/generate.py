"""Generated scenes (``--generate``, issue 19): each run draws its own scene, so generality is measured
on scenes nobody tuned for.

A draw keeps the base scene's robot, table and object size and draws everything else:

* 2-6 objects (``GeneratorParams.objects``), 4-10 locations (``locations``), at least one more place
  than objects (the planner needs a free spot to move through);
* each location a capacity of 1-3 (``capacities``) and its own region size: side and radius of the
  capacity's base size (:data:`BASE_SIZE`, the sizes of ``tidy``) times a factor drawn in
  :data:`SIZE_FACTOR`;
* labels from :data:`LABELS`, 2 to 5 of them, several locations sharing one;
* centres in the annulus round the robot base where ``tidy``'s and ``assistive``'s regions lie
  (:data:`REACH`, angles within :data:`SPREAD` of the robot's forward axis: reachable with a grasp
  from above), every region's square on the table and :data:`GAP` clear of the others;
* the objects at random locations within their capacities.

Every draw is validated by the scene loader (:func:`core.scene.loader.scene_from_dict`: capacities
that fit in both shapes, the landing's room, the start); a draw it refuses is drawn again.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from core.scene import Scene, SceneError

LABELS = ("shelf", "box", "bowl", "tray", "bin", "plate")
"""Labels a generated location may carry."""
OBJECTS = ("pen", "pencil", "apple", "pear", "cup", "mug")
COLOURS = ("#ff7f0e", "#8c564b", "#d62728", "#bcbd22", "#1f77b4", "#9467bd")
BASE_SIZE = {1: (0.20, 0.10), 2: (0.26, 0.13), 3: (0.30, 0.15)}
"""(square side, circle radius) of a region of each capacity before the size factor (``tidy``'s)."""
SIZE_FACTOR = (1.0, 1.1)
REACH = (0.36, 0.62)
"""Distances (m) of a region centre from the robot base (``tidy``: 0.42-0.64, ``assistive`` alike)."""
SPREAD = math.radians(125.0)
"""Largest angle of a region centre from the robot's forward axis (``tidy``'s shelves: 120 degrees)."""
GAP = 0.01
"""Least clearance (m) between two generated regions' squares."""
MAX_DRAWS = 500


class GenerationFailed(RuntimeError):
    """No valid scene within :data:`MAX_DRAWS` draws (the message says what was asked)."""


@dataclass(frozen=True)
class GeneratorParams:
    """Ranges (inclusive) of a generated scene."""

    objects: tuple[int, int] = (2, 6)
    locations: tuple[int, int] = (4, 10)
    capacities: tuple[int, int] = (1, 3)


def _on_table(data: dict, xy: np.ndarray, half: float) -> bool:
    t = data["table"]
    m = float(t.get("margin", 0.0))
    return (t["x"][0] + half + m <= xy[0] <= t["x"][1] - half - m) and (t["y"][0] + half + m <= xy[1] <= t["y"][1] - half - m)


def draw_scene_data(base: dict, rng: np.random.Generator, params: GeneratorParams = GeneratorParams()) -> dict | None:
    """One draw of a scene's data (a scene file's dict) on ``base``'s robot and table, or None when its
    regions do not fit on the table (draw again)."""
    n_obj = int(rng.integers(params.objects[0], params.objects[1] + 1))
    n_loc = int(rng.integers(max(params.locations[0], 2), params.locations[1] + 1))
    caps = [int(rng.integers(params.capacities[0], params.capacities[1] + 1)) for _ in range(n_loc)]
    if sum(caps) < n_obj + 1:
        return None
    n_labels = int(rng.integers(2, min(n_loc, 5) + 1))
    labels = list(rng.permutation(LABELS)[:n_labels])
    label_of = labels + [labels[int(rng.integers(n_labels))] for _ in range(n_loc - n_labels)]
    label_of = [str(x) for x in rng.permutation(label_of)]
    robot = base["robot"]
    origin, yaw = np.asarray(robot.get("base", [0, 0, 0]), dtype=float)[:2], float(robot.get("yaw", 0.0))
    locations, squares = {}, []
    for i in range(n_loc):
        side, radius = (v * float(rng.uniform(*SIZE_FACTOR)) for v in BASE_SIZE[caps[i]])
        for _ in range(200):
            r, a = float(rng.uniform(*REACH)), yaw + float(rng.uniform(-SPREAD, SPREAD))
            xy = origin + r * np.array([math.cos(a), math.sin(a)])
            if _on_table(base, xy, side / 2.0) and all(float(np.max(np.abs(xy - c))) >= (side + s) / 2.0 + GAP for c, s in squares):
                break
        else:
            return None
        squares.append((xy, side))
        locations[f"{label_of[i]}{i + 1}"] = {"label": label_of[i], "center": [round(float(xy[0]), 4), round(float(xy[1]), 4)],
                                              "capacity": caps[i], "square_side": round(side, 4), "circle_radius": round(radius, 4)}
    free = {name: d["capacity"] for name, d in locations.items()}
    objects = {}
    for k in range(n_obj):
        names = [n for n, c in free.items() if c > 0]
        at = names[int(rng.integers(len(names)))]
        free[at] -= 1
        objects[OBJECTS[k]] = {"at": at, "colour": COLOURS[k]}
    name = f"gen_{n_obj}o_{n_loc}l_c{max(caps)}"
    data = {k: v for k, v in base.items() if k in ("object_size", "regions", "robot", "table", "walls", "seat")}
    return data | {"name": name, "description": f"generated: {n_obj} objects, {n_loc} locations, capacities {min(caps)}-{max(caps)}",
                   "objects": objects, "locations": locations}


def generate_scene(base: dict, rng: np.random.Generator, params: GeneratorParams = GeneratorParams()) -> Scene:
    """A generated scene that the scene loader accepts (see the module docstring); deterministic given ``rng``."""
    from core.planning import scene_from_dict  # the planning layer's loader checks presets (none here)

    last = "no draw fitted on the table"
    for _ in range(MAX_DRAWS):
        data = draw_scene_data(base, rng, params)
        if data is None:
            continue
        try:
            return scene_from_dict(data, source=f"<generated {data['name']}>")
        except SceneError as e:
            last = str(e)
    raise GenerationFailed(f"no valid scene with {params} in {MAX_DRAWS} draws; the last refusal: {last}")

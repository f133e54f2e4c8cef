"""Randomized variants of a scene: region centres jittered, the initial placement shuffled, a region shape.

A :class:`Variant` is plain data (JSON in every ``results.jsonl`` row) and :meth:`Variant.apply`
rebuilds the varied :class:`~core.scene.Scene` from the base scene, so a run can be looked at again
from its row alone. :func:`draw_variant` draws one from a seeded generator:

* every region centre moves by at most ``jitter`` metres (a point drawn uniformly in the disk of that
  radius around the file's centre);
* every region stays on the table (its whole square of side L inside the table top, the rule
  :func:`core.scene.load_scene` applies to the file) and apart from the others (the squares of side
  L, which hold the circles of radius R <= L/2, at least :data:`REGION_GAP` apart); a draw that breaks
  a rule is drawn again;
* with ``shuffle`` the objects start at distinct locations drawn uniformly among all locations;
* the region shape is one of ``shapes`` drawn uniformly;
* with ``layout="random"`` every object starts at a random free spot inside its region
  (:func:`core.scene.packing.random_layout`), not at the centre or the packing's slots.
* with ``object_kinds`` (``--shapes``) every object's shape and size is drawn
  (:func:`core.campaign.shapes.draw_shapes`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from core.campaign.shapes import draw_shapes, with_shapes
from core.scene import Scene
from core.scene.packing import random_layout

REGION_GAP = 0.005
"""Least clearance (m) between two regions' squares in a variant (ours)."""
MAX_DRAWS = 1000
"""Draws of one region's centre before :func:`draw_variant` gives up (the jitter cannot fit)."""


class VariantError(ValueError):
    """The scene's regions cannot be jittered under the rules (the message says which region)."""


@dataclass(frozen=True)
class Variant:
    """A scene variant: region shape, region centres ``{location: (x, y)}``, placement ``{object: location}``,
    and ``objects``: ``{object: scene-file shape keys}`` for the objects given a drawn shape (``--shapes``)."""

    shape: str
    centers: dict[str, tuple[float, float]]
    placement: dict[str, str]
    positions: dict[str, tuple[float, float]] | None = None
    """Where each object's centre starts (``--layout random``); None: the scene's layout."""
    objects: dict[str, dict] = field(default_factory=dict)

    def apply(self, scene: Scene) -> Scene:
        """The base ``scene`` with this variant's regions, centres, initial placement and positions."""
        locations = tuple(
            dataclasses.replace(loc, center=np.array([*self.centers[loc.name], 0.0])) for loc in scene.locations
        )
        at = self.positions or {}
        objects = tuple(dataclasses.replace(o, initial=self.placement[o.name], position=at.get(o.name, o.position))
                        for o in scene.objects)
        varied = dataclasses.replace(scene.with_regions(self.shape), locations=locations, objects=objects)
        return with_shapes(varied, self.objects)

    def to_json(self) -> dict:
        d = {
            "shape": self.shape,
            "centers": {k: [float(v[0]), float(v[1])] for k, v in self.centers.items()},
            "placement": dict(self.placement),
        }
        if self.positions is not None:
            d["positions"] = {k: [float(v[0]), float(v[1])] for k, v in self.positions.items()}
        if self.objects:  # a campaign without --shapes keeps its rows as they were
            d["objects"] = {k: dict(v) for k, v in self.objects.items()}
        return d

    @classmethod
    def from_json(cls, d: dict) -> "Variant":
        positions = d.get("positions")
        return cls(d["shape"], {k: (float(v[0]), float(v[1])) for k, v in d["centers"].items()}, dict(d["placement"]),
                   None if positions is None else {k: (float(v[0]), float(v[1])) for k, v in positions.items()},
                   {k: dict(v) for k, v in (d.get("objects") or {}).items()})


def _on_table(scene: Scene, xy: np.ndarray) -> bool:
    half = scene.square_side / 2.0
    lo = scene.table.center[:2] - scene.table.size[:2] / 2.0 + half
    hi = scene.table.center[:2] + scene.table.size[:2] / 2.0 - half
    return bool(np.all(lo <= xy) and np.all(xy <= hi))


def _apart(scene: Scene, xy: np.ndarray, others: list[np.ndarray]) -> bool:
    """Axis-aligned squares of side L at least REGION_GAP apart (Chebyshev distance of the centres)."""
    return all(float(np.max(np.abs(xy - o))) >= scene.square_side + REGION_GAP for o in others)


LAYOUTS = ("centres", "random")
"""Where objects start: the scene's layout (a region's centre, a shared region's slots) or random spots."""


def draw_variant(scene: Scene, rng: np.random.Generator, jitter: float, shuffle: bool, shapes: tuple[str, ...],
                 layout: str = "centres", object_kinds: tuple[str, ...] | None = None) -> Variant:
    """One variant of ``scene`` (see the module docstring); deterministic given ``rng``'s state."""
    shape = shapes[int(rng.integers(len(shapes)))]
    placed: list[np.ndarray] = []
    centers: dict[str, tuple[float, float]] = {}
    for loc in scene.locations:
        home = loc.center[:2]
        for _ in range(MAX_DRAWS):
            r, a = jitter * math.sqrt(float(rng.random())), 2.0 * math.pi * float(rng.random())
            xy = home + r * np.array([math.cos(a), math.sin(a)])
            if _on_table(scene, xy) and _apart(scene, xy, placed):
                break
        else:
            raise VariantError(
                f"region {loc.name!r} found no centre within {jitter} m of {home.tolist()} that keeps it on the "
                f"table and {REGION_GAP} m clear of the others: use a smaller --jitter"
            )
        placed.append(xy)
        centers[loc.name] = (float(xy[0]), float(xy[1]))
    if shuffle:
        spots = rng.permutation(len(scene.locations))[: len(scene.objects)]
        placement = {o.name: scene.locations[int(i)].name for o, i in zip(scene.objects, spots)}
    else:
        placement = dict(scene.initial_placement)
    variant = Variant(shape, centers, placement)
    if object_kinds:  # the shapes first: a random layout keeps each object's own footprint
        variant = dataclasses.replace(variant, objects=draw_shapes(variant.apply(scene), rng, tuple(object_kinds)))
    if layout == "random":
        drawn = random_layout(variant.apply(scene), rng)
        variant = dataclasses.replace(variant, positions={k: (float(v[0]), float(v[1])) for k, v in drawn.items()})
    return variant

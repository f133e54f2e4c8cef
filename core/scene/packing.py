"""Where a cuboid fits in a region that already holds others (issue 9; thesis §7.2, §6.3.1).

A region of capacity N holds up to N cuboids. The controller guards the held object against every
resting one with a vertical cylinder of radius ``r_held + r_j + margin`` around the resting object's
centre line, evaluated at the held object's centre (:class:`core.control.constraints.HeldObjectGuard`; r is
the half-diagonal l sqrt(2)/2 of a cuboid's footprint, the radius of the disk that holds it at any
yaw). Two centres at least that far apart can never make the footprints touch, whatever their yaws.

The relaxed target of §6.3.1 (side L_d = L - l sqrt(2), radius r_d = R - l sqrt(2)/2) is where the
held object's *centre* may land so that its footprint stays in the region. With resting objects in
or beside the region, the free part of that target is the target minus the guard disks: not convex,
so no trunk of §5.4 describes it. :func:`free_spot` picks one point of it with a disk of radius
``landing`` around it that is wholly free; the controller steers the held object into that disk
(a narrow cone trunk inside the region's own trunk) and the guard keeps it clear of the others.

Which free point: the one farthest along ``direction``, the way the held object comes in (from the
intermediate location ``inter`` through the region's centre): a shared region fills from its far
side, like a shelf loaded from the back, so the way down to the next free disk never passes over
or between the objects already there. (Nearest-first packing, the thesis's relaxed landing at the
near edge, left the last free disk behind the first two, and the descent to it stalled between them.)
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull, QhullError

GRID_STEP = 0.0025
"""Spacing (m) of the candidate centres searched in the target region."""
ROOM_STEP = 0.005
"""Spacing (m) of the slot grid on which :func:`room` and :func:`keeping_slots` search packings."""
GUARD_MARGIN = 0.01
"""The held-object guard's margin (m): ``ConstraintParams.guard_margin`` (a test keeps them equal)."""
LANDING_MIN = 0.002
"""The narrowest free disk (m) a relaxed hold lands in: ``LANDING_FALLBACK[-1] * landing_radius`` of
:mod:`core.control.landing` (a test keeps them equal)."""


def half_diagonal(size: float) -> float:
    """Radius l sqrt(2)/2 of the disk that holds a cuboid's footprint at any yaw."""
    return size * math.sqrt(2.0) / 2.0


def guard_radius(held_size: float, resting_size: float, margin: float) -> float:
    """Least distance between the centre lines of a held and a resting cuboid: r_held + r_j + margin."""
    return half_diagonal(held_size) + half_diagonal(resting_size) + margin


@dataclass(frozen=True)
class FreeSpot:
    """A disk of the target region, free of every guard disk: ``center`` (x, y, z on the table)."""

    center: np.ndarray
    radius: float


def target_distance(shape: str, center: np.ndarray, size: float, xy: np.ndarray) -> np.ndarray:
    """Distance (m) from points ``xy`` (k x 2) to the target region (0 inside): square of side
    ``size`` or disk of radius ``size`` around ``center``."""
    d = _xy(xy) - np.asarray(center, dtype=float)[:2]
    if shape == "square":
        return np.linalg.norm(np.maximum(np.abs(d) - size / 2.0, 0.0), axis=1)
    return np.maximum(np.linalg.norm(d, axis=1) - size, 0.0)


def _candidates(shape: str, center: np.ndarray, size: float, inset: float, step: float = GRID_STEP) -> np.ndarray:
    """Grid points (k x 2) of the target region shrunk by ``inset``."""
    half = size / 2.0 if shape == "square" else size
    reach = half - inset
    if reach < 0:
        return np.zeros((0, 2))
    n = int(math.floor(reach / step))
    ticks = np.arange(-n, n + 1) * step
    if n * step < reach - 1e-9:
        ticks = np.r_[-reach, ticks, reach]
    gx, gy = np.meshgrid(ticks, ticks)
    pts = np.c_[gx.ravel(), gy.ravel()]
    if shape != "square":
        pts = pts[np.hypot(pts[:, 0], pts[:, 1]) <= reach + 1e-12]
    return pts + np.asarray(center, dtype=float)[:2]


def free_spot(shape: str, center: np.ndarray, size: float, others: np.ndarray, separation, direction,
              landing: float) -> FreeSpot | None:
    """The free disk (radius ``landing``) of the target region farthest along ``direction`` (x, y), or None.

    ``shape``/``center``/``size``: the target region (square side or disk radius of the relaxed
    target); ``others``: resting centres (k x 2 or k x 3); ``separation``: least centre distance to
    each (scalar or k). A disk is free when it lies in the target and every point of it is at least
    ``separation`` from every resting centre.
    """
    pts = _candidates(shape, center, size, landing)
    others = _xy(others)
    if len(others) and len(pts):
        sep = np.broadcast_to(np.asarray(separation, dtype=float), (len(others),))
        gap = np.linalg.norm(pts[:, None, :] - others[None, :, :], axis=2) - sep[None, :]
        pts = pts[np.all(gap >= landing, axis=1)]
    if not len(pts):
        return None
    best = pts[int(np.argmax(pts @ np.asarray(direction, dtype=float)[:2]))]
    return FreeSpot(np.array([best[0], best[1], float(np.asarray(center)[2]) if np.size(center) > 2 else 0.0]), float(landing))


def reaching(shape: str, center: np.ndarray, size: float, others: np.ndarray, separation) -> np.ndarray:
    """Which resting centres (bool, k) have a guard disk that reaches into the target region."""
    others = _xy(others)
    return target_distance(shape, center, size, others) < np.broadcast_to(np.asarray(separation, float), (len(others),))


def _xy(points) -> np.ndarray:
    """Points as a (k x 2) array of their x, y (k may be 0)."""
    a = np.asarray(points, dtype=float)
    return a.reshape(-1, a.shape[-1])[:, :2] if a.size else np.zeros((0, 2))


# ---- room: how many more objects a region takes, where the others really are (issue 19) ---------


@dataclass(frozen=True)
class RoomGeometry:
    """What the landing keeps between objects (:mod:`core.control.landing`): an incoming object's
    footprint ``radius`` (its half-diagonal), the guard ``margin`` and the narrowest landing disk
    ``landing``. A new centre lies in the relaxed target shrunk by ``landing``, at least
    ``radius + r_j + margin + landing`` from every resting centre j (the free disk it lands in), and
    two new centres at least ``2 radius + margin + 2 landing`` apart (each lands anywhere in its disk)."""

    radius: float
    margin: float = GUARD_MARGIN
    landing: float = LANDING_MIN
    step: float = ROOM_STEP

    def clearance(self, resting_radii) -> np.ndarray:
        """Least distance from a new slot centre to each resting centre."""
        return self.radius + np.asarray(resting_radii, dtype=float) + self.margin + self.landing

    @property
    def pitch(self) -> float:
        """Least distance between two new slot centres."""
        return 2.0 * self.radius + self.margin + 2.0 * self.landing


def slot_grid(shape: str, center, size: float, resting, resting_radii, geometry: RoomGeometry) -> np.ndarray:
    """The slot centres (k x 2) of a target region (``shape``, ``center``, ``size`` as in
    :func:`free_spot`) that are clear of the ``resting`` centres (k x 2 or 3, radii ``resting_radii``)."""
    pts = _candidates(shape, center, size, geometry.landing, geometry.step)
    reach = size - geometry.landing
    if shape != "square" and reach > 0:  # the rim, where a circle's packings lie
        k = max(8, int(math.ceil(2.0 * math.pi * reach / geometry.step)))
        a = np.arange(k) * (2.0 * math.pi / k)
        pts = np.r_[pts, np.asarray(center, dtype=float)[:2] + reach * np.c_[np.cos(a), np.sin(a)]]
    resting = _xy(resting)
    if len(resting) and len(pts):
        need = np.broadcast_to(geometry.clearance(resting_radii), (len(resting),))
        gap = np.linalg.norm(pts[:, None, :] - resting[None, :, :], axis=2) - need[None, :]
        pts = pts[np.all(gap >= -1e-12, axis=1)]
    return pts


def _diameter(pts: np.ndarray) -> float:
    """The largest distance between two of the points (k x 2, k >= 1): over their convex hull's vertices."""
    if len(pts) > 24:
        try:
            pts = pts[ConvexHull(pts).vertices]
        except QhullError:  # all on one line: its two ends
            d = pts - pts[0]
            axis = d[int(np.argmax(np.einsum("ij,ij->i", d, d)))]
            t = d @ axis
            pts = pts[[int(np.argmin(t)), int(np.argmax(t))]]
    d = pts[:, None, :] - pts[None, :, :]
    return float(np.sqrt(np.max(np.einsum("ijk,ijk->ij", d, d))))


def _packing_size(pts: np.ndarray, pitch: float, limit: int) -> int:
    """The most of the points ``pts`` (k x 2) pairwise ``pitch`` apart, up to ``limit``. Exact: a pair
    exists iff their diameter reaches ``pitch``; a larger packing is searched over its first point,
    the points farthest from their centroid first (packings lie on the rim)."""
    if limit <= 0 or not len(pts):
        return 0
    if limit == 1 or len(pts) == 1 or _diameter(pts) < pitch - 1e-12:
        return 1
    if limit == 2:
        return 2
    d = pts - pts.mean(axis=0)
    pts = pts[np.argsort(-np.einsum("ij,ij->i", d, d), kind="stable")]
    best = 2
    for a in range(len(pts)):
        rest = pts[a + 1:]
        rest = rest[np.linalg.norm(rest - pts[a], axis=1) >= pitch - 1e-12]
        if len(rest) + 1 <= best:
            continue
        best = max(best, 1 + _packing_size(rest, pitch, limit - 1))
        if best >= limit:
            return limit
    return best


def room(shape: str, center, size: float, resting, resting_radii, geometry: RoomGeometry, limit: int) -> int:
    """How many more objects (footprint ``geometry.radius``) a target region takes beside the
    ``resting`` ones, up to ``limit``: the largest set of :func:`slot_grid` slots pairwise
    ``geometry.pitch`` apart (exact on the slot grid)."""
    if limit <= 0:
        return 0
    if not len(_xy(resting)):
        return _empty_room(shape, round(float(size), 9), geometry, limit)
    return _packing_size(slot_grid(shape, center, size, resting, resting_radii, geometry), geometry.pitch, limit)


@functools.lru_cache(maxsize=256)
def _empty_room(shape: str, size: float, geometry: RoomGeometry, limit: int) -> int:
    """:func:`room` of a region that holds nothing (it depends on its shape and size alone)."""
    return _packing_size(slot_grid(shape, (0.0, 0.0), size, [], [], geometry), geometry.pitch, limit)


def keeping_slot(shape: str, center, size: float, resting, resting_radii, geometry: RoomGeometry, keep: int,
                 direction, land=None) -> np.ndarray | None:
    """The slot (x, y) farthest along ``direction`` that an object may land in so that ``keep`` more
    still fit after it (the first slot of a packing of ``1 + keep``), or None. ``land`` (default
    ``geometry.landing``) is the radius of the disk it lands in around that slot; the slots kept for
    the others are :func:`slot_grid`'s, at least ``pitch + land - landing`` from it."""
    land = geometry.landing if land is None else float(land)
    first = slot_grid(shape, center, size, resting, resting_radii, dataclasses.replace(geometry, landing=land))
    if not len(first):
        return None
    order = np.argsort(-(first @ np.asarray(direction, dtype=float)[:2]), kind="stable")
    if keep <= 0:
        return first[order[0]].copy()
    later = slot_grid(shape, center, size, resting, resting_radii, geometry)
    if not len(later):
        return None
    reach = geometry.pitch + land - geometry.landing
    for i in order:
        near = later[np.linalg.norm(later - first[i], axis=1) >= reach - 1e-12]
        if _packing_size(near, geometry.pitch, keep) >= keep:
            return first[i].copy()
    return None


def initial_layout(scene, shape: str | None = None, geometry: RoomGeometry | None = None) -> dict[str, np.ndarray]:
    """Starting centres (x, y) of every object: its scene ``position`` if the file gives one; alone in
    a location of capacity 1 at its centre; in a shared region (capacity > 1) at slots that keep the
    room for the whole capacity (:func:`keeping_slots`), each the one farthest towards the region's
    (+x, +y) corner, in scene order. Raises ValueError naming the location when they do not fit.

    Every object keeps its own footprint (issue 20): ``geometry``'s radius is the circumradius of
    the object being placed (``scene.footprint_radius``, ``l sqrt(2)/2`` for the cube), the placed
    ones keep theirs, and its centre stays in its own relaxed target (``L - 2 r``, ``R - r``)."""
    shape = shape or scene.region_shape
    l = scene.object_size
    base = geometry or RoomGeometry(half_diagonal(l))
    out: dict[str, np.ndarray] = {o.name: np.array(o.position[:2], dtype=float)
                                  for o in scene.objects if getattr(o, "position", None) is not None}
    for loc in scene.locations:
        names = [o.name for o in scene.objects if o.initial == loc.name and o.name not in out]
        if not names:
            continue
        c = np.asarray(loc.center, dtype=float)
        if loc.capacity <= 1 and len(names) == 1 and not any(o.initial == loc.name for o in scene.objects if o.name in out):
            out[names[0]] = c[:2].copy()
            continue
        placed = [out[o.name] for o in scene.objects if o.initial == loc.name and o.name in out]
        radii = [scene.footprint_radius(o.name) for o in scene.objects if o.initial == loc.name and o.name in out]
        keep_total = max(loc.capacity, len(names) + len(placed))
        for name in names:
            r = scene.footprint_radius(name)
            size = scene.target_side_of(loc.name, name) if shape == "square" else scene.target_radius_of(loc.name, name)
            geometry = dataclasses.replace(base, radius=r)
            keep, best = keep_total - len(placed) - 1, None
            while keep >= 0 and best is None:  # a tighter start (less room kept) before giving up
                best = keeping_slot(shape, c, size, placed, radii, geometry, keep, (1.0, 1.0))
                keep -= 1
            if best is None:
                raise ValueError(f"location {loc.name!r}: {len(names) + len(placed)} objects "
                                 f"({', '.join(names)}) do not fit in its region")
            out[name] = best
            placed.append(best)
            radii.append(r)
    return out


RANDOM_GAP = 0.005
"""Least gap (m) between two footprint disks in a :func:`random_layout` (ours: they never touch)."""
RANDOM_DRAWS = 200
"""Draws of one object's centre before :func:`random_layout` falls back to :func:`initial_layout`'s."""


def random_point(shape: str, center, size: float, rng: np.random.Generator) -> np.ndarray:
    """A centre (x, y) drawn uniformly in a relaxed target (``shape``, ``center``, ``size`` as in
    :func:`free_spot`): the footprint of an object standing there lies in the region."""
    c = np.asarray(center, dtype=float)[:2]
    if shape == "square":
        return c + rng.uniform(-size / 2.0, size / 2.0, 2)
    r, a = size * math.sqrt(float(rng.random())), 2.0 * math.pi * float(rng.random())
    return c + r * np.array([math.cos(a), math.sin(a)])


def _keeps_room(xy, placed, grid: np.ndarray, apart: float, later: int) -> bool:
    """Whether a centre ``xy`` stands ``apart`` from the ``placed`` ones and leaves ``later`` grid slots
    pairwise ``apart`` beside it."""
    if placed and float(np.min(np.linalg.norm(np.array(placed) - xy, axis=1))) < apart:
        return False
    rest = grid[np.linalg.norm(grid - xy, axis=1) >= apart - 1e-12]
    return later == 0 or _packing_size(rest, apart, later) >= later


def random_layout(scene, rng: np.random.Generator, shape: str | None = None, gap: float = RANDOM_GAP) -> dict[str, np.ndarray]:
    """Starting centres (x, y) drawn where a person would put things (issue 19): each object uniformly
    in its location's relaxed target, its footprint disk ``gap`` clear of those already drawn and
    leaving room for the objects of its location still to come (on a grid of :data:`ROOM_STEP`); after
    :data:`RANDOM_DRAWS` misses at a random grid point that does. Deterministic given ``rng``; raises
    ValueError naming the location when its objects cannot stand apart."""
    shape = shape or scene.region_shape
    apart = 2.0 * half_diagonal(scene.object_size) + gap
    spacing = RoomGeometry(apart / 2.0, margin=0.0, landing=0.0)  # pitch = apart, slots on the target
    out: dict[str, np.ndarray] = {}
    for loc in scene.locations:
        names = [o.name for o in scene.objects if o.initial == loc.name]
        size = scene.target_side_of(loc.name) if shape == "square" else scene.target_radius_of(loc.name)
        placed: list[np.ndarray] = []
        for k, name in enumerate(names):
            later = len(names) - k - 1
            grid = slot_grid(shape, loc.center, size, placed, [apart / 2.0] * len(placed), spacing)
            draws = (random_point(shape, loc.center, size, rng) for _ in range(RANDOM_DRAWS))
            xy = next((p for p in draws if _keeps_room(p, placed, grid, apart, later)), None)
            if xy is None:
                xy = next((grid[i] for i in rng.permutation(len(grid)) if _keeps_room(grid[i], placed, grid, apart, later)), None)
            if xy is None:
                raise ValueError(f"location {loc.name!r}: {len(names)} objects of side {scene.object_size} cannot stand "
                                 f"{gap * 1000:.0f} mm apart in its region")
            placed.append(np.asarray(xy, dtype=float))
            out[name] = placed[-1]
    return out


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

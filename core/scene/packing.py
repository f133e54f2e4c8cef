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

import math
from dataclasses import dataclass

import numpy as np

GRID_STEP = 0.0025
"""Spacing (m) of the candidate centres searched in the target region."""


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


def _candidates(shape: str, center: np.ndarray, size: float, inset: float) -> np.ndarray:
    """Grid points (k x 2) of the target region shrunk by ``inset``."""
    half = size / 2.0 if shape == "square" else size
    reach = half - inset
    if reach < 0:
        return np.zeros((0, 2))
    n = int(math.floor(reach / GRID_STEP))
    ticks = np.arange(-n, n + 1) * GRID_STEP
    if n * GRID_STEP < reach - 1e-9:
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


def initial_layout(scene, shape: str | None = None, margin: float = 0.01, landing: float = 0.01) -> dict[str, np.ndarray]:
    """Starting centres (x, y) of every object: alone at its location's centre; several in one
    location packed by :func:`free_spot` from the region's (+x, +y) corner, in scene order, as far
    apart as they fit: the guard radius plus the landing disk (what the controller keeps), else the
    sum of the half-diagonals (footprints never touch), else one side plus 2 mm."""
    shape = shape or scene.region_shape
    out: dict[str, np.ndarray] = {}
    for loc in scene.locations:
        names = [o.name for o in scene.objects if o.initial == loc.name]
        c = np.asarray(loc.center, dtype=float)
        if len(names) == 1:
            out[names[0]] = c[:2].copy()
            continue
        size = scene.target_side_of(loc.name) if shape == "square" else scene.target_radius_of(loc.name)
        l = scene.object_size
        for sep in (guard_radius(l, l, margin) + landing, 2 * half_diagonal(l), l + 0.002):
            placed: list[np.ndarray] = []
            for _ in names:
                spot = free_spot(shape, c, size, placed, sep, (1.0, 1.0), 0.0)
                if spot is None:
                    break
                placed.append(spot.center[:2])
            if len(placed) == len(names):
                break
        else:
            raise ValueError(f"location {loc.name!r}: {len(names)} objects of side {l} do not fit in its region")
        out.update(zip(names, placed))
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

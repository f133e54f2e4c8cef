"""The held object among the objects already resting (issue 9; thesis §7.2, §6.3.1).

:class:`LandingPlanner` answers, for the motion controller (:mod:`core.control.controller`) and the regions
of interest it sets up (:mod:`core.control.regions_of_interest`), where the held object is and where it may
go down:

* where it sits in the hand: its horizontal offset from the end-effector (:meth:`~LandingPlanner.grasp_offset`,
  for which the relaxed region of interest is shifted) and its centre in the end-effector frame
  (:meth:`~LandingPlanner.held_offset`, J_c = J_p - [R o]x J_w);
* its guard along the carry, W(c_j^held): every resting object's cylinder of radius
  ``r_held + r_j + guard_margin`` on the held object's centre (:meth:`~LandingPlanner.held_guard`);
* the free disk of a region's relaxed target it lands in, in a region of capacity > 1 or one a
  resting object's guard reaches into (:meth:`~LandingPlanner.spot`, :func:`core.scene.packing.free_spot`),
  or :class:`~core.control.errors.RegionFull`; and the yaw it lands with there, so the open fingers
  miss the neighbours (:meth:`~LandingPlanner.yaw`, :func:`core.control.actions.landing_yaw`).

Nothing here depends on the action being run beyond the next relaxed hold, passed in: one planner
serves every action of a controller.
"""

from __future__ import annotations

import math

import numpy as np

from core.control import actions as A
from core.control.actions import WorldState
from core.control.constraints import HeldObjectGuard
from core.control.errors import RegionFull
from core.control.params import ConstraintParams
from core.scene.packing import (
    FreeSpot,
    RoomGeometry,
    free_spot,
    guard_radius,
    keeping_slot,
    reaching,
    room,
    target_distance,
)
from core.steps import ActionKind, ExecutedAction

__all__ = ["LandingPlanner", "LANDING_FALLBACK"]

LANDING_FALLBACK = np.array([1.0, 0.5, 0.2])
"""Free-disk radii tried, as fractions of ``landing_radius``, before a region counts as full (ours)."""
LANDING_CLEAR = np.array([(2.0, 1.0), *((f, f) for f in LANDING_FALLBACK)])
"""(clear radius, disk radius) of the slots a shared region's landing tries, as fractions of
``landing_radius`` (ours): a disk first with as much free space again round it, then the free disks
of :data:`LANDING_FALLBACK`. A disk tangent to a neighbour's guard cylinder wedged the held object
between the guard and the free-space cone 9 mm above the table (a random layout of ``tidy``)."""


class LandingPlanner:
    """Where the held object is, what guards it and where it lands in ``scene`` (Table 6.2 ``cp``)."""

    def __init__(self, scene, cp: ConstraintParams):
        self.scene = scene
        self.cp = cp

    @property
    def guard_separation(self) -> float:
        """Least distance between a held and a resting default cube's centres (core.scene.packing.guard_radius)."""
        l = self.scene.object_size
        return guard_radius(l, l, self.cp.guard_margin)

    def separations(self, world: WorldState, names) -> np.ndarray:
        """Least distance between the held object's centre and each resting one's in ``names``:
        r_held + r_j + margin (footprint circumradii; :func:`core.scene.packing.guard_radius` for cubes)."""
        r_held, margin = world.radius(world.held), self.cp.guard_margin
        return np.array([r_held + world.radius(n) + margin for n in names])

    # ---- the held object -----------------------------------------------------------------------
    def grasp_offset(self, ee, world: WorldState) -> np.ndarray:
        """Horizontal offset of the end-effector from the held object's centre (ours).

        §6.3.1 sizes the relaxed target (L_d, r_d) for the *object's* centre; a real grasp holds it
        a few mm off the end-effector, so the region of interest is shifted by that offset and the
        object, not the end-effector, lands inside the target. Only a tracked object (its centre
        within one cuboid side of the end-effector) counts; otherwise no shift.
        """
        held = world.held
        if held is None or held not in world.objects:
            return np.zeros(3)
        offset = ee.position - world.objects[held][:3, 3]
        offset[2] = 0.0
        return offset if float(np.linalg.norm(offset)) < world.shape(held).extent else np.zeros(3)

    def held_guard(self, ee, world: WorldState) -> list:
        """W(c_j^held): every resting object's cylinder on the held object's centre (none with nothing held)."""
        held = world.held
        names = world.resting() if held in world.objects else []
        if not names:
            return []
        cp, half = self.cp, world.height(held) / 2.0
        cuts = [world.height(n) + half + cp.guard_margin for n in names]
        guard = HeldObjectGuard(names, np.array([world.object_base(n) for n in names]), self.separations(world, names),
                                cuts, cp.guard_slope, cp.guard_eta, cp.guard_eta,
                                offset=self.held_offset(ee, world))
        guard.fit_start(ee)
        return [guard]

    def held_offset(self, ee, world: WorldState) -> tuple[float, float, float]:
        """The held object's centre in the end-effector frame, as measured now (it turns with the hand);
        the nominal grasp (its grasp height less half its height below the end-effector) when the object
        is not tracked within its largest extent of that."""
        held = world.held
        l = world.shape(held).extent
        drop = world.grasp_height(held, self.scene.robot.grasp_height) - world.height(held) / 2.0  # nominal centre: p - (0, 0, drop)
        T = world.objects.get(held)
        # plain floats: this runs every step of a held transfer
        if T is None:
            dx, dy, dz = 0.0, 0.0, -drop
        else:
            tx, ty, tz = T.item(3), T.item(7), T.item(11)  # the translation column of the 4x4 pose
            px, py, pz = ee.xyz
            dx, dy, dz = tx - px, ty - py, tz - pz
        if math.hypot(dx, dy, dz + drop) > l:
            dx, dy, dz = 0.0, 0.0, -drop
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = ee.frame
        return r00 * dx + r10 * dy + r20 * dz, r01 * dx + r11 * dy + r21 * dz, r02 * dx + r12 * dy + r22 * dz

    # ---- where it lands --------------------------------------------------------------------------
    def spot(self, location: str, world: WorldState) -> FreeSpot | None:
        """The free disk of ``location``'s relaxed target the held object lands in (core.scene.packing): in a
        region of capacity > 1, or one a resting object's guard reaches into, the disk farthest along
        the way in (from ``inter`` through the region's centre), so the region fills from its far
        side; None otherwise (the thesis's relaxed hold into the whole target).
        Raises :class:`RegionFull` when the free space left cannot take the held object."""
        names = world.resting()
        scene, cp = self.scene, self.cp
        shape = scene.region_shape
        size = self.target_size(location, world)
        centre = world.region(location)
        centres = np.array([world.objects[n][:3, 3] for n in names]).reshape(-1, 3)
        sep = self.separations(world, names)
        near = reaching(shape, centre, size, centres, sep + cp.landing_radius)
        if not near.any() and scene.capacity_of(location) <= 1:
            return None
        way_in = centre[:2] - np.asarray(world.regions.get("inter", scene.robot.inter), dtype=float)[:2]
        slot = self.keeping_spot(location, world, centres[near], way_in, np.array([world.radius(n) for n in names])[near])
        if slot is not None:
            return slot
        for landing in LANDING_FALLBACK * cp.landing_radius:  # a smaller free disk before giving up
            spot = free_spot(shape, centre, size, centres[near], sep[near], way_in, float(landing))
            if spot is not None:
                break
        if spot is None:
            inside, beside = self.occupants(location, world)
            raise RegionFull(
                f"the free space left in {location} cannot take the {world.held or 'object'}: {location} holds "
                f"{_names(inside) or 'nothing'} ({len(inside)} of capacity {scene.capacity_of(location)})"
                + (f" and {_names(beside)} stand{'s' if len(beside) == 1 else ''} beside it" if beside else "")
                + f"; a centre needs {float(np.max(sep)):.3f} m from each and a free disk of at least {LANDING_FALLBACK[-1] * cp.landing_radius:.3f} m inside the target")
        return FreeSpot(np.array([spot.center[0], spot.center[1], centre[2]]), spot.radius)

    def keeping_spot(self, location: str, world: WorldState, resting: np.ndarray, way_in, resting_radii=None) -> FreeSpot | None:
        """In a shared region, the free disk that keeps room for the rest of its capacity (issue 19): the
        slot farthest along the way in whose object leaves as many more slots as the region still
        takes (:func:`core.scene.packing.keeping_slot`, the geometry the planner's room counts with,
        :func:`core.scene.room.observed_room`: its slots, a circle's rim included), the widest disk
        first; keeping fewer before none. None in a region of capacity 1 or when no slot is free."""
        scene, cp = self.scene, self.cp
        inside, _ = self.occupants(location, world)
        if scene.capacity_of(location) <= 1:
            return None
        keep = max(scene.capacity_of(location) - len(inside) - 1, 0)
        shape = scene.region_shape
        size = self.target_size(location, world)  # for the held object's own footprint (issue 20)
        centre = world.region(location)
        r = world.radius(world.held)  # the cube's half-diagonal l sqrt(2)/2
        geometry = RoomGeometry(r, cp.guard_margin, float(LANDING_FALLBACK[-1] * cp.landing_radius))
        radii = [r] * len(resting) if resting_radii is None else list(resting_radii)  # each its own footprint
        keep = max(min(keep, room(shape, centre, size, resting, radii, geometry, keep + 1) - 1), 0)
        for k in range(keep, -1, -1):
            for clear, landing in LANDING_CLEAR * cp.landing_radius:
                slot = keeping_slot(shape, centre, size, resting, radii, geometry, k, way_in, land=float(clear))
                if slot is not None:
                    return FreeSpot(np.array([slot[0], slot[1], centre[2]]), float(landing))
        return None
    def target_size(self, location: str, world: WorldState) -> float:
        """Side L_d = L - 2 r or radius r_d = R - r of ``location``'s relaxed target for the held object (§6.3.1)."""
        held = world.held if world.held in world.shapes else None
        if self.scene.region_shape == "square":
            return self.scene.target_side_of(location, held)
        return self.scene.target_radius_of(location, held)

    def occupants(self, location: str, world: WorldState) -> tuple[list[str], list[str]]:
        """Resting objects whose centre lies in ``location``'s region, and those whose guard reaches into it."""
        scene = self.scene
        shape = scene.region_shape
        centre = world.region(location)
        names = world.resting()
        if not names:
            return [], []
        centres = np.array([world.objects[n][:3, 3] for n in names])
        inside = target_distance(shape, centre, scene.region_size_of(location), centres) <= 0.0
        near = reaching(shape, centre, self.target_size(location, world), centres, self.separations(world, names))
        return [n for n, i in zip(names, inside) if i], [n for n, i, r in zip(names, inside, near) if r and not i]

    def placing(self, location: str, world: WorldState) -> str:
        """For a stalled relaxed hold into ``location``: which objects it holds or has beside it ("" for
        none; the free space may not take the held object)."""
        inside, beside = self.occupants(location, world)
        if not inside and not beside:
            return ""
        return (f"; placing into {location}, which holds {_names(inside) or 'nothing'}"
                + (f" with {_names(beside)} beside it" if beside else "") + ": its free space may not take the object")

    def next_landing(self, then: ExecutedAction | None, world: WorldState) -> tuple[str, FreeSpot | None] | None:
        """Where ``then``, a relaxed hold, goes down into: its location and free disk (:meth:`spot`);
        None if ``then`` is not one, or when that region is full (the relaxed hold will say so, from
        where it starts)."""
        if then is None or then.kind is not ActionKind.RELAXED_HOLD or then.location not in world.regions:
            return None
        try:
            return then.location, self.spot(then.location, world)
        except RegionFull:
            return None

    def lands_whole(self, then: ExecutedAction | None, world: WorldState) -> bool:
        """Whether the relaxed hold ``then`` puts its object down in the whole target, no free disk of a
        region that holds objects (:meth:`spot`)."""
        landing = self.next_landing(then, world)
        return landing is not None and landing[1] is None

    def yaw(self, spot: FreeSpot, ee, world: WorldState) -> float:
        """The yaw to put the held object down with in ``spot`` (:func:`core.control.actions.landing_yaw`)."""
        return A.landing_yaw(A.ee_yaw(ee.rotation), spot.center, *A.neighbours(world, spot.center), A.fingers(self.scene))

    def turn(self, then: ExecutedAction | None, ee, world: WorldState) -> float | None:
        """The yaw the relaxed hold ``then`` lands with when it goes into a region that holds objects (None
        otherwise, or when that region is full: the relaxed hold will say so)."""
        landing = self.next_landing(then, world)
        return None if landing is None or landing[1] is None else self.yaw(landing[1], ee, world)


def _names(names) -> str:
    return ", ".join(names)

"""Table 4.1 as one table: the constraints and the control objective of each executed action.

:data:`TABLE_4_1` maps every :class:`~core.steps.ActionKind` to an :class:`ActionSpec` that names the
objective ("pose", "plane" or None for gripper actions), the constraint families it switches on and
which object the object cylinders leave out. Pose targets and the target plane are computed from
the *current* :class:`WorldState` (:func:`pose_target`, :func:`target_plane`), so the controller
follows objects and regions that move.

Targets (Fig. 3.5):

* pre-move: on the object's vertical centre line, ``approach_height`` above its top, pointing down;
* move: on the centre line at ``grasp_height`` above the object's base (the grasp pose);
* post-grasp hold: ``approach_height`` above the top the object had at the source, same x, y;
* hold: the intermediate point ``inter`` of the scene;
* relaxed hold: distance 0 to the horizontal target plane ``grasp_height`` above the region centre
  (where the held object touches the table), inside the region of interest;
* post-place move: on the placed object's centre line, ``approach_height`` above its top, with the
  rotation the place left (a relaxed hold rotates freely and may end tilted up to the line-cone's
  angle; turning the gripper upright low beside the object swung the open fingers into it).

Pose targets point the gripper down with the yaw that lines the fingers up with a face of the
object for pre-move and move (of the four, the one whose open fingers keep clear of neighbouring
objects, then the one closest to the current yaw: :func:`clear_yaw`), and keep the current yaw for
the other actions.

The second column, :attr:`ActionSpec.relaxed` (§7.2, Table 5.1: "most steps could be relaxed by
controlling the end-effector distance to a plane"), is what an action becomes at relax level
``all``; at level ``place`` only the relaxed hold is relaxed, as in the thesis. A relaxed step has
the distance-to-plane objective (eq. 4.24), or for a *crossing* step a pose objective ended by that
plane, and a region of interest of §5.4, both named by a :class:`Relaxation`:

* post-grasp hold: a *crossing* step, a plane crossed on the way: a pose objective towards where
  the hold after it goes (the disk above the destination at ``inter``'s height, or ``inter``), its
  height and rotation weighted ``lift_weight`` times the horizontal distance, inside a *lift cone*
  around the start (``lift_radius`` there, widening by ``lift_slope`` per metre risen); it ends as
  the end-effector crosses the plane at its exact pose's height. The object leaves its source
  upwards, and the base joint starts the carry's turn while the arm still rises;
* hold: a plane (:func:`carry_height` into an empty region, the height of ``inter`` into one that
  holds objects; §3.3.2: the intermediate location stays in the abstraction), inside a cone trunk
  whose disk on that plane lies *ahead*, above the destination the next relaxed hold places into;
  ``inter`` becomes a safe height crossed on the way. Into a region that holds objects the relaxed
  hold that follows starts inside its own free disk's cone and goes straight down; into an empty
  region the disk is widened by ``ConstraintParams.ahead_lean`` times the height still to go down,
  so the relaxed hold goes down its leaning trunk (the thesis's, set up from where the hold ends)
  while the base joint still turns;
* post-place move: a crossing step like the post-grasp hold's, heading for the next pre-move's pose
  above the next object and keeping the rotation the place left (:attr:`Relaxation.keep_tilt`),
  up to the *clear* height: ``clear_margin`` above the cut plane of the object cylinders W(c_j)
  (eq. 4.10, ``object_cut_height`` above the object's base), where no object cylinder can hold the
  end-effector back — never above the exact pose's height. The exact pre-move that follows goes on
  towards the same pose, its base joint already turning;
* relaxed hold: the thesis's step; at level ``all`` its target is inset by ``landing_inset`` when it
  lands in the whole target (:attr:`Relaxation.inset`), and a square target's planes take the gain
  of the other relaxed regions (:attr:`Relaxation.relaxed_gain`);
* pre-move and move stay exact: the move's centre line (eq. 4.12) must hold from its first step and
  the fingers must line up with a face before they reach the object (Table 5.1's "No" for the move;
  the pre-move is what the move needs). A relaxed pre-move would also buy no time: the exact one
  already takes within 6% of its joint floor (the base joint turns at its velocity limit, 87 of the
  93 s of the pre-moves of ``python -m core.bench execution``);
* place: ends on *release* (:attr:`ActionSpec.ends_on_release`): as soon as the fingers have let go
  of the object (neither touches it, it rests on the table, both are open within
  ``ExecutionConfig.release_opening``), read from the simulation, not after the fixed opening time
  ``release_seconds``. What a place must achieve is the release; the crossing step after it then
  lifts the open gripper straight up while the fingers finish opening;
* grasp stays exact: the fingers close for ``grasp_seconds``, and the grasp counts only if both
  touch the object.

Every relaxed step keeps all the constraints of its exact row and adds its region.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from core.control.geometry import Plane
from core.control.params import ConstraintParams
from core.robots import EndEffector, describe, pointing_down
from core.robots.jaco import JACO
from core.scene.packing import initial_layout
from core.scene.shapes import ObjectShape, grasp_depth_height
from core.steps import ActionKind

# constraint families (rows of Table 4.1)
VELOCITY = "W(qdot)"  # joint velocity and position limits
ENVIRONMENT = "W(pi_1..3)"  # table and walls
OBJECTS = "W(c_j)"  # semi-infinite object cylinders
HELD_GUARD = "W(c_j^held)"  # the resting objects' cylinders on the held object's centre (ours, issue 9)
ROBOT_AXIS = "W(l_z)"  # cylinder about the robot z axis
CENTRE_LINE = "W(l_object)"  # object centre line
APPROACH_CONE = "W(l_z,cone)"  # end-effector axis line-cone
REGION = "region"  # W(pi_4..7) for square regions, W(l_cone^point) for circular regions

EXCLUDE_NONE = "none"
EXCLUDE_ACTION_OBJECT = "action object"  # the object approached (move) or just placed (post-place move)
EXCLUDE_HELD = "held"  # j != o_gripper

RELAX_LEVELS = ("place", "all")
"""``place``: only the relaxed hold, the thesis's one relaxed step; ``all``: the relaxed column."""

# target planes of relaxed steps
PLANE_TARGET = "target"  # grasp_height above the region centre (the held object touches the table)
PLANE_LIFT = "lift"  # through the exact step's pose target, horizontal
PLANE_CLEAR = "clear"  # clear_margin above the object cylinders' cut plane, at most PLANE_LIFT's height
PLANE_CARRY = "carry"  # carry_height into a whole empty target, the height of inter into a region that holds objects
# regions of interest of relaxed steps
REGION_TARGET = "target"  # the relaxed target square (pyramid trunk) or disk (cone trunk) of §6.3.1
REGION_AHEAD = "ahead"  # cone trunk over the next relaxed hold's target disk
REGION_LIFT = "lift"  # upward-opening cone around the start: lift_radius there, widening by lift_slope per metre risen


@dataclass(frozen=True)
class Relaxation:
    """How a relaxed step is set up: which target plane (eq. 4.24) and which region of interest (§5.4)."""

    plane: str
    region: str
    keep_orientation: bool = False
    """Also hold the gripper pointing down with the yaw it starts with (eq. 4.1's rotation part), so
    that the free rotation does not tilt the gripper against the line-cone into a local minimum (ours)."""
    keep_tilt: bool = False
    """Hold the whole rotation the step starts with, tilt included (ours): see the post-place move."""
    inset: bool = False
    """Shrink the relaxed target by ``ConstraintParams.landing_inset`` on every side (ours): after a
    carry that turned while it rose, the held object swings in the fingers and lands up to a few
    millimetres beyond where the end-effector put it."""
    relaxed_gain: bool = False
    """The target region's rows take ``ConstraintParams.relaxed_region_eta``, the gain of every other
    relaxed step's region, in place of Table 6.2's ``square_eta`` (ours): with the pyramid planes'
    gain 1 a descent that leans in from beside the region was throttled to a crawl."""


@dataclass(frozen=True)
class ActionSpec:
    """One row of Table 4.1."""

    objective: str | None
    constraints: tuple[str, ...] = ()
    exclude: str = EXCLUDE_NONE
    lateral_tolerance: float | None = None
    """If set, the action converges only once the end-effector is also within this horizontal
    distance (m) of its target (ours): the pre-move ends on the object's centre line, so the move's
    line constraint (eq. 4.12) holds to 1 mm from its first step."""
    relaxation: Relaxation | None = None
    """Target plane and region of interest of a distance-to-plane step."""
    relaxed: "ActionSpec | None" = None
    """The second column: this action at relax level ``all`` (None: it stays as it is)."""
    turn_for_landing: bool = False
    """A pose step followed by a relaxed hold into a region that holds objects ends turned to the
    yaw that hold lands with (:func:`landing_yaw`, ours, issue 9): the turn happens up at ``inter``
    where nothing stands near, and the relaxed hold then only keeps that yaw on its way down, so the
    fingers open clear of the neighbours."""

    ends_on_release: bool = False
    """A place that ends as soon as the fingers have let go of the object (neither touches it, it
    rests on the table, both fingers open within ``ExecutionConfig.release_opening``), measured in
    the simulation, instead of after ``ExecutionConfig.release_seconds`` of opening (ours, level
    ``all``): what a place must achieve is the release, not a settled, fully open gripper."""

    def at(self, level: str) -> "ActionSpec":
        """This row at relax level ``level`` (one of :data:`RELAX_LEVELS`)."""
        if level not in RELAX_LEVELS:
            raise ValueError(f"unknown relax level {level!r}; choose one of {', '.join(RELAX_LEVELS)}")
        return self.relaxed if level == "all" and self.relaxed is not None else self


_COMMON = (VELOCITY, ENVIRONMENT, OBJECTS, ROBOT_AXIS, APPROACH_CONE)
_RELAXED = _COMMON + (REGION,)
_CARRY = _COMMON + (HELD_GUARD,)  # an object in the gripper: guard it along the whole carry
_RELAXED_CARRY = _CARRY + (REGION,)
_LIFT = Relaxation(PLANE_LIFT, REGION_LIFT, keep_orientation=True)
_LIFT_OFF = Relaxation(PLANE_CLEAR, REGION_LIFT, keep_orientation=True, keep_tilt=True)

TABLE_4_1: dict[ActionKind, ActionSpec] = {
    ActionKind.PRE_MOVE: ActionSpec("pose", _COMMON, EXCLUDE_NONE, lateral_tolerance=5e-4),
    ActionKind.MOVE: ActionSpec("pose", _COMMON + (CENTRE_LINE,), EXCLUDE_ACTION_OBJECT),
    ActionKind.GRASP: ActionSpec(None),
    ActionKind.POST_GRASP_HOLD: ActionSpec("pose", _CARRY, EXCLUDE_HELD,
                                           relaxed=ActionSpec("crossing", _RELAXED_CARRY, EXCLUDE_HELD, relaxation=_LIFT)),
    ActionKind.HOLD: ActionSpec("pose", _CARRY, EXCLUDE_HELD, turn_for_landing=True,
                                relaxed=ActionSpec("plane", _RELAXED_CARRY, EXCLUDE_HELD,
                                                   relaxation=Relaxation(PLANE_CARRY, REGION_AHEAD, keep_orientation=True))),
    ActionKind.RELAXED_HOLD: ActionSpec("plane", _RELAXED_CARRY, EXCLUDE_HELD, relaxation=Relaxation(PLANE_TARGET, REGION_TARGET),
                                        relaxed=ActionSpec("plane", _RELAXED_CARRY, EXCLUDE_HELD,
                                                           relaxation=Relaxation(PLANE_TARGET, REGION_TARGET, inset=True, relaxed_gain=True))),
    ActionKind.PLACE: ActionSpec(None, relaxed=ActionSpec(None, ends_on_release=True)),
    ActionKind.POST_PLACE_MOVE: ActionSpec("pose", _COMMON, EXCLUDE_ACTION_OBJECT,
                                           relaxed=ActionSpec("crossing", _RELAXED, EXCLUDE_ACTION_OBJECT, relaxation=_LIFT_OFF)),
}
"""Table 4.1, with the relaxed column (:attr:`ActionSpec.relaxed`) beside it. The move excludes the
approached object's cylinder (the end-effector must enter it) and the post-place move the placed
one (it starts inside it); the region family is the four planes W(pi_4..7) for the relaxed hold into
a square region and the point-cone W(l_cone^point) for a circular one and for every other relaxed
step (a lift cone or a cone trunk). The three actions that carry an object also guard it
(W(c_j^held), :class:`core.control.constraints.HeldObjectGuard`, ours): the resting objects become
cylinders on the held object's centre, so it neither knocks over an object beside its way nor lands
on one in a region that holds several."""


@dataclass
class WorldState:
    """What the controller reads from the world each step.

    ``objects``: name -> 4x4 pose of the object's geometric centre (world); ``held``: the object in
    the gripper or None; ``regions``: location name -> region centre on the table top (3,), plus the
    scene's ``inter`` point under the name ``"inter"``; ``shapes``: name -> its
    :class:`~core.scene.shapes.ObjectShape` (a name not there is the default cube of side
    ``object_size``, the thesis's cuboid).
    """

    objects: dict[str, np.ndarray]
    regions: dict[str, np.ndarray]
    held: str | None = None
    object_size: float = 0.08
    placement: dict[str, str] = field(default_factory=dict)
    shapes: dict[str, ObjectShape] = field(default_factory=dict)

    def shape(self, name: str | None) -> ObjectShape:
        """The shape of object ``name`` (the default cube for None or a name without one)."""
        s = self.shapes.get(name)
        return s if s is not None else ObjectShape.cube(self.object_size)

    def height(self, name: str | None) -> float:
        s = self.shapes.get(name)
        return self.object_size if s is None else s.height

    def radius(self, name: str | None) -> float:
        """Footprint circumradius r of ``name`` (``l sqrt(2)/2`` for the cube)."""
        s = self.shapes.get(name)
        return self.object_size * np.sqrt(2.0) / 2.0 if s is None else s.radius

    def grasp_height(self, name: str | None, grasp_height: float) -> float:
        """End-effector height over ``name``'s base when grasping it (:func:`core.scene.shapes.grasp_depth_height`)."""
        return grasp_depth_height(self.height(name), self.object_size, grasp_height)

    @classmethod
    def initial(cls, scene, placement: dict[str, str] | None = None) -> "WorldState":
        """Objects resting at the centres of their locations (the scene's initial placement by default)."""
        placement = dict(placement or scene.initial_placement)
        regions = {loc.name: np.array(loc.center, dtype=float) + [0.0, 0.0, scene.table_top] for loc in scene.locations}
        if scene.robot is not None:
            regions["inter"] = np.array(scene.robot.inter, dtype=float)
        shapes = {o.name: o.geometry for o in scene.objects}
        shared = dataclasses.replace(scene, objects=tuple(dataclasses.replace(o, initial=placement[o.name])
                                                          for o in scene.objects if o.name in placement))
        layout = initial_layout(shared)  # several objects in one location stand apart (core.scene.packing)
        objects = {}
        for name, loc in placement.items():
            T = np.eye(4)
            half = (shapes[name].height if name in shapes else scene.object_size) / 2.0
            T[:3, 3] = [*layout.get(name, regions[loc][:2]), regions[loc][2] + half]
            objects[name] = T
        return cls(objects, regions, None, scene.object_size, placement, shapes)

    def object_base(self, name: str) -> np.ndarray:
        """Centre of the object's bottom face."""
        T = self.objects[name]
        return T[:3, 3] - T[:3, 2] * (self.height(name) / 2.0)

    def object_top(self, name: str) -> np.ndarray:
        T = self.objects[name]
        return T[:3, 3] + T[:3, 2] * (self.height(name) / 2.0)

    def object_yaw(self, name: str) -> float:
        R = self.objects[name][:3, :3]
        return float(np.arctan2(R[1, 0], R[0, 0]))

    def resting(self) -> list[str]:
        """The objects not in the gripper."""
        return [n for n in self.objects if n != self.held]

    def region(self, location: str) -> np.ndarray:
        try:
            return self.regions[location]
        except KeyError:
            raise KeyError(f"no region {location!r} in the world state; known: {', '.join(self.regions)}") from None


def ee_yaw(rotation: np.ndarray) -> float:
    """Yaw of a (roughly) downward-pointing end-effector frame, inverse of :func:`pointing_down`."""
    y = rotation[:, 1]
    return float(np.arctan2(-y[0], y[1]))


def face_yaw(object_yaw: float, current: float) -> float:
    """The yaw among object_yaw + k pi/2 closest to ``current`` (a cuboid looks the same every 90°)."""
    k = np.round((current - object_yaw) / (np.pi / 2.0))
    return float(object_yaw + k * np.pi / 2.0)


FINGER_REACH = JACO.gripper.reach
"""How far (m) the open finger pads reach from the end-effector along the closing direction (the
frame's y axis), measured on the MuJoCo model's pads; a cuboid's half-diagonal farther is clear (the
Jaco's: every arm's is its description's ``[gripper] reach``, :func:`fingers`)."""
FINGER_BAND = JACO.gripper.band
"""Half width (m) of a finger pad across the closing direction (``[gripper] band``)."""


def fingers(scene) -> tuple[float, float]:
    """(reach, band) of the open finger pads of the arm of ``scene`` (its description's gripper)."""
    g = describe(scene.robot.model).gripper if scene.robot is not None else JACO.gripper
    return g.reach, g.band


def finger_clearance(yaw: float, centre, neighbours, radius, pads: tuple[float, float] = (FINGER_REACH, FINGER_BAND)) -> float:
    """How far the nearest neighbour keeps from the open fingers of a gripper pointing down at ``yaw``
    above ``centre``: the least distance across the closing axis of the neighbours within the fingers'
    reach along it, less the band the pads and a footprint (``radius``: each neighbour's footprint
    circumradius, the half-diagonal of a cube) need; inf when none is near.
    ``pads`` is the gripper's (reach, band), :func:`fingers`."""
    reach, band = pads
    f = np.array([-np.sin(yaw), np.cos(yaw)])  # the closing direction: the y axis of pointing_down(yaw)
    v = np.asarray(neighbours, dtype=float).reshape(-1, 2) - np.asarray(centre, dtype=float)[:2]
    r = np.asarray(radius, dtype=float) if np.ndim(radius) else float(radius)
    along, across = np.abs(v @ f), np.abs(v @ np.array([-f[1], f[0]]))
    near = along < reach + r
    if not near.any():
        return np.inf
    return float(np.min(across[near] - band - (r[near] if np.ndim(r) else r)))


def clear_yaw(candidates, current: float, centre, neighbours, radius,
              pads: tuple[float, float] = (FINGER_REACH, FINGER_BAND)) -> float:
    """Among ``candidates`` the yaw whose open fingers keep farthest from the neighbours (ours, issue 9);
    all that keep clear (or tie within 1 mm) go by the least turn from ``current``."""
    candidates = list(candidates)
    if not len(neighbours):
        return min(candidates, key=lambda y: abs(_turn(y, current)))
    score = {y: min(finger_clearance(y, centre, neighbours, radius, pads), 0.05) for y in candidates}
    best = max(score.values())
    return min((y for y in candidates if score[y] >= best - 1e-3), key=lambda y: abs(_turn(y, current)))


def _turn(yaw: float, current: float) -> float:
    return float((yaw - current + np.pi) % (2 * np.pi) - np.pi)


def landing_yaw(current: float, centre, neighbours, radius, pads: tuple[float, float] = (FINGER_REACH, FINGER_BAND)) -> float:
    """The yaw to put a held object down with at ``centre``: within 90° of ``current`` (5° steps), the
    fingers opening away from the neighbours (:func:`clear_yaw`)."""
    return clear_yaw(current + np.radians(np.arange(-90, 91, 5)), current, centre, neighbours, radius, pads)


def neighbour_centres(world: "WorldState", centre, skip=(), within: float = 0.25) -> np.ndarray:
    """Centres (k x 2) of the resting objects within ``within`` of ``centre``, but those in ``skip``."""
    return neighbours(world, centre, skip, within)[0]


def neighbours(world: "WorldState", centre, skip=(), within: float = 0.25) -> tuple[np.ndarray, np.ndarray]:
    """Centres (k x 2) and footprint radii (k) of the resting objects within ``within`` of ``centre``,
    but those in ``skip``."""
    names = [n for n in world.resting() if n not in skip]
    pts = np.array([world.objects[n][:2, 3] for n in names]).reshape(-1, 2)
    radii = np.array([world.radius(n) for n in names])
    near = np.linalg.norm(pts - np.asarray(centre, dtype=float)[:2], axis=1) < within
    return pts[near], radii[near]


def grasp_yaws(world: "WorldState", obj: str, here: float) -> list[float]:
    """The yaws the fingers may close on ``obj`` at, the nearest to ``here`` first (grasps from geometry):
    a cube's four faces, a box's two across its narrowest side, a mesh's least-width antipodal pair
    and its half turn, and for a cylinder any yaw (``here`` and every 15° within 90° of it)."""
    shape, oy = world.shape(obj), world.object_yaw(obj)
    if shape.is_cube:
        return [face_yaw(oy, here) + k * np.pi / 2.0 for k in (0, 1, -1, 2)]
    yaws = shape.grasp_yaws()
    if yaws is None:
        return [here + float(np.radians(a)) for a in (0, 15, -15, 30, -30, 45, -45, 60, -60, 75, -75, 90, -90)]
    out = [here + _turn(oy + a, here) for a in yaws]
    return sorted(out, key=lambda y: abs(y - here))


def pose_target(kind: ActionKind, obj: str, location: str, world: WorldState, scene, ee: EndEffector,
                start: EndEffector | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(position, rotation) of the pose objective of ``kind`` from the current world and end-effector.

    ``start`` is the end-effector at the action's start (used to keep the yaw and the x, y of the
    post-grasp hold); defaults to ``ee``.
    """
    start = start or ee
    spec = scene.robot
    keep = pointing_down(ee_yaw(start.rotation))
    if kind in (ActionKind.PRE_MOVE, ActionKind.MOVE):
        base, top = world.object_base(obj), world.object_top(obj)
        here = ee_yaw(start.rotation)
        faces = grasp_yaws(world, obj, here)
        rot = pointing_down(clear_yaw(faces, here, base, *neighbours(world, base, skip=(obj,)), fingers(scene)))
        if kind is ActionKind.PRE_MOVE:
            return np.array([base[0], base[1], top[2] + spec.approach_height]), rot
        return np.array([base[0], base[1], base[2] + world.grasp_height(obj, spec.grasp_height)]), rot
    if kind is ActionKind.POST_GRASP_HOLD:
        z = start.position[2] - world.grasp_height(obj, spec.grasp_height) + world.height(obj) + spec.approach_height
        return np.array([start.position[0], start.position[1], z]), keep
    if kind is ActionKind.HOLD:
        return np.array(world.regions.get("inter", spec.inter), dtype=float), keep
    if kind is ActionKind.POST_PLACE_MOVE:  # up off the placed object with the tilt the place left: straightening
        base, top = world.object_base(obj), world.object_top(obj)  # the gripper there swung the open fingers into it
        return np.array([base[0], base[1], top[2] + spec.approach_height]), start.rotation.copy()
    raise ValueError(f"{kind.title} has no pose target (Table 4.1)")


def target_plane(location: str, world: WorldState, scene, obj: str | None = None) -> Plane:
    """The relaxed hold's target plane: horizontal, the grasp height of ``obj`` (default: the held
    object) above the region centre, where it touches the table (eq. 4.24)."""
    c = world.region(location)
    return Plane(np.array([0.0, 0.0, 1.0]), float(c[2] + world.grasp_height(obj or world.held, scene.robot.grasp_height)))


def relaxed_plane(relaxation: Relaxation, action, world: WorldState, scene, ee: EndEffector,
                  start: EndEffector, constraint_params: ConstraintParams | None = None, low: bool = False) -> Plane:
    """The horizontal target plane of a relaxed step, its normal pointing to the side the step starts on.

    ``target``: :func:`target_plane`; ``lift``: through the exact step's pose target (eq. 4.24 with
    the height of Table 4.1's pose); ``clear``: ``clear_margin`` above the cut plane of the object
    cylinders (eq. 4.10: ``object_cut_height`` above the base of the object the step leaves, which
    lies ``approach_height + l`` below the exact pose), at most the exact pose's height; ``carry``:
    :func:`carry_height` if ``low`` (the relaxed hold after it lands in a whole target), else the
    height of the intermediate location.
    """
    rule = relaxation.plane
    if rule == PLANE_TARGET:
        return target_plane(action.location, world, scene, action.object)
    if rule in (PLANE_LIFT, PLANE_CLEAR):
        height = float(pose_target(action.kind, action.object, action.location, world, scene, ee, start)[0][2])
        if rule == PLANE_CLEAR:
            cp = constraint_params or ConstraintParams()
            base = height - scene.robot.approach_height - world.height(action.object)
            height = min(height, base + cut_height(world, action.object, cp) + cp.clear_margin)
    elif rule == PLANE_CARRY and not low:
        height = float(np.asarray(world.regions.get("inter", scene.robot.inter), dtype=float)[2])
    elif rule == PLANE_CARRY:
        height = carry_height(world, scene, constraint_params)
    else:
        raise ValueError(f"unknown relaxed plane {rule!r}")
    up = 1.0 if start.position[2] >= height else -1.0
    return Plane(np.array([0.0, 0.0, up]), up * height)


def carry_height(world: WorldState, scene, constraint_params: ConstraintParams | None = None) -> float:
    """Height of the plane a relaxed hold carries an object at into an empty region (ours):
    ``carry_rise`` above the exact post-grasp pose (``approach_height`` above the top of an object
    resting on the table), never above the intermediate location ``inter`` (§3.3.2). Any higher
    only makes the relaxed hold that follows go farther down; the resting objects' cylinders W(c_j)
    and guards W(c_j^held) keep the carry clear of them at any height. Into a region that holds
    objects the carry stays at ``inter``'s height: the narrow cone over the free disk, set up from
    lower down, is flat, and the tidy scene's cup slipped from the fingers on its way down one."""
    cp = constraint_params or ConstraintParams()
    inter = float(np.asarray(world.regions.get("inter", scene.robot.inter), dtype=float)[2])
    return min(inter, scene.table_top + world.height(world.held) + scene.robot.approach_height + cp.carry_rise)


def cone_angle(world: WorldState, name: str | None, cp: ConstraintParams) -> float:
    """The line-cone W(l_z,cone)'s angle while object ``name`` is handled: Table 6.2's ``cone_angle``, narrowed
    to ``cone_tip_fraction`` of the tip-over angle of an object that falls over more easily (the cube keeps it)."""
    if name is None or name not in world.shapes:
        return cp.cone_angle
    return min(cp.cone_angle, cp.cone_tip_fraction * world.shape(name).tip_angle)


def cut_height(world: WorldState, name: str, cp: ConstraintParams) -> float:
    """Height of W(c_j)'s cut plane above object ``name``'s base (eq. 4.10): Table 6.2's
    ``object_cut_height`` for the cube, as far above a taller object's top as above the cube's."""
    return cp.object_cut_height + max(world.height(name) - world.object_size, 0.0)


def cylinder_objects(spec: ActionSpec, obj: str, world: WorldState) -> list[str]:
    """Objects that get a cylinder W(c_j) in this action."""
    skip = {EXCLUDE_NONE: None, EXCLUDE_ACTION_OBJECT: obj, EXCLUDE_HELD: world.held or obj}[spec.exclude]
    return [name for name in world.objects if name != skip and name != world.held]

"""Vector-field-inequality constraints of thesis §4.2, one small class each.

Every constraint writes its rows of ``lower <= W qdot <= upper`` into buffers handed to it by the QP
(:meth:`Constraint.write`), so that a control step allocates nothing. It computes them over the
end-effector twist [v; w] (:meth:`Constraint.rows`: a row G with W = G J, J the 6x6 end-effector
Jacobian), so that the controller turns the rows of all constraints into joint space in one product. An inequality of the thesis's
form ``W qdot <= w`` has ``lower = -inf``; an equality has ``lower = upper``. The constraint keeps
the signed distances it guards from its last evaluation (``values``, named by ``labels``; positive
means safe) for traces and the viewer, and its geometry (``geometry``) for drawing.

Joint position and velocity limits are bounds on qdot itself (:class:`JointPositionLimits`,
:class:`JointVelocityLimits`); the QP intersects them into one box.

All point Jacobians are those of the end-effector position p: ``J_p`` (3x6) with dp/dt = J_p qdot,
except the held-object guard's, which is that of the held object's centre (:class:`HeldObjectGuard`).
"""

from __future__ import annotations

import math
from typing import Protocol, Sequence

import numpy as np

from core.buffers import writer
from core.geometry import ConeTrunk, Cylinder, Line, Plane, PyramidTrunk
from core.robot import DOWN, EndEffector

INF = 1e30
"""An absent bound; both QP solvers read |bound| >= 1e30 as infinite."""


class Constraint(Protocol):
    """What the QP needs from a constraint."""

    name: str
    n_rows: int
    labels: tuple[str, ...]
    values: np.ndarray
    bounded_below: bool
    """Whether a row's ``lower`` can be above -INF (an equality); False: always -INF."""

    def rows(self, ee: EndEffector, G: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> None:
        """Write this constraint's ``n_rows`` rows over the end-effector twist into the views ``G``
        (n_rows x 6, W = G J), ``lower``, ``upper``. Every entry of ``G`` it ever makes nonzero it writes on
        every call; the others it leaves alone or writes 0.0 (zero when ``G`` came zeroed). ``lower`` it
        writes only when :attr:`bounded_below` (equalities); an inequality's is -INF, written by the
        caller once for all the calls that hand the same view (:meth:`TwistRows.write` every call)."""

    def write(self, ee: EndEffector, A: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> None:
        """Write this constraint's ``n_rows`` rows into the views ``A`` (n_rows x 6), ``lower``, ``upper``."""


class TwistRows:
    """:meth:`write` from :meth:`rows`: the rows over the twist times the end-effector Jacobian."""

    _twist = None
    bounded_below = False  # inequalities W qdot <= w: lower = -INF (not written by rows())
    _rows_buffer = _rows_write = None

    def write(self, ee: EndEffector, A: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> None:
        """This constraint's ``n_rows`` rows of W (= G J) into ``A`` (n_rows x 6), ``lower``, ``upper``."""
        if self._twist is None:
            self._twist = np.zeros((self.n_rows, 6))
        if not self.bounded_below:
            lower.fill(-INF)  # rows() leaves an inequality's lower bound to its caller
        self.rows(ee, self._twist, lower, upper)
        self._twist.dot(ee.jacobian, out=A)

    def _rows_writer(self, G: np.ndarray, columns: int | None = None):
        """:func:`core.buffers.writer` for ``G``, kept while the rows come in the same view (the controller
        hands the same one every period)."""
        if G is not self._rows_buffer:
            self._rows_write, self._rows_buffer = writer(G, columns), G
        return self._rows_write


class BoxLimit(Protocol):
    """A limit that bounds qdot directly."""

    name: str

    def bounds(self, q: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> None:
        """Tighten ``lower <= qdot <= upper`` in place (intersect with this limit)."""


# ---- planes -------------------------------------------------------------------------------------


class PlaneKeepOut(TwistRows):
    """Plane constraints W(pi_i) (eq. 4.8): -J_{p,n_pi} qdot <= eta_pi (d_{p,n_pi} - d_pi,safe).

    ``planes`` have normals pointing to the allowed side; one row per plane, all computed together.
    Used for the table and walls (W(pi_1..3)) and for the four side planes of the pyramid trunk
    (W(pi_4..7)).
    """

    def __init__(self, name: str, planes: Sequence[tuple[str, np.ndarray, float]], eta: float, safe: float):
        self.name = name
        self.labels = tuple(p[0] for p in planes)
        self.n_rows = len(planes)
        self.normals = np.array([np.asarray(p[1], dtype=float) for p in planes]).reshape(-1, 3)
        self.offsets = np.array([float(p[2]) for p in planes]) + safe
        self.eta = float(eta)
        self.safe = float(safe)
        self.values = np.zeros(self.n_rows)
        self._minus_normals = -self.normals
        self._written = None  # the twist rows last written (constant until the planes move)
        self._eta = np.full(self.n_rows, self.eta)  # numpy takes a Python float argument at a cost

    @classmethod
    def of(cls, name: str, planes: Sequence, eta: float, safe: float, labels: Sequence[str] | None = None) -> "PlaneKeepOut":
        """From objects with ``normal`` and ``offset`` (``geometry.Plane`` or ``scene.ConstraintPlane``)."""
        labels = labels or [getattr(p, "name", f"{name}_{i + 1}") for i, p in enumerate(planes)]
        return cls(name, [(lab, p.normal, p.offset) for lab, p in zip(labels, planes)], eta, safe)

    def set_planes(self, planes: Sequence) -> None:
        """Move the planes (same count) without rebuilding the QP."""
        self.normals[:] = [p.normal for p in planes]
        self.offsets[:] = [p.offset + self.safe for p in planes]
        np.negative(self.normals, out=self._minus_normals)
        self._written = None

    @property
    def geometry(self) -> tuple[Plane, ...]:
        return tuple(Plane(n.copy(), float(d - self.safe)) for n, d in zip(self.normals, self.offsets))

    def rows(self, ee, G, lower, upper):
        self.normals.dot(ee.position, out=self.values)  # the method: np.dot's dispatch costs more than the product
        np.subtract(self.values, self.offsets, out=self.values)  # d~ = d - d_safe
        if G is not self._written:  # -J_{p,n} = -n^T J_p: constant while the planes stay
            G[:, :3] = self._minus_normals
            self._written = G
        np.multiply(self.values, self._eta, out=upper)


# ---- cylinders ----------------------------------------------------------------------------------


class ObjectCylinders(TwistRows):
    """Semi-infinite cylinders around non-manipulated objects, cut by a plane (eqs. 4.9-4.10).

    The restricted zone of object j is {p : D_{p,l_j} < R^2 and p_z < z_cut,j}: within R of the
    object's vertical centre line and below the horizontal cut plane ``cut_height`` above the
    object's base (our reading of d_pi,safe = 0.15 m of Table 6.2). The end-effector is safe if it is
    outside the radius *or* above the cut plane; the guarded signed distance is
    d~_j = max(d_{p,l_j} - R, p_z - z_cut,j). One row per object, chosen like eq. 4.10: below the cut
    plane (more precisely, where the radial term is the larger of the two) the cylinder row
    -J_{p,l_j} qdot <= eta_l (D_{p,l_j} - R^2); otherwise the plane row -J_{p,n_pi_j} qdot <=
    eta_pi (p_z - z_cut,j). This never emits eq. 4.10's zero Jacobian with the negative bound
    eta_l (D - R^2) that a literal reading gives above the object.

    ``radius`` may be one value or one per object. ``slope`` s > 0 (ours, used by
    :class:`HeldObjectGuard`) replaces the flat cut by a conical roof, z_cut,j + s (R - d_{p,l_j})
    over the cylinder: the top term becomes p_z - z_cut,j + s (d_{p,l_j} - R), with gradient
    (s r/d, 1), so a point coming straight down onto the zone slides off it outward instead of
    resting on a flat cut (a local minimum of a vertical descent). ``slope = 0`` is the thesis's cut.
    """

    def __init__(self, names: Sequence[str], bases: np.ndarray, radius, cut_height: float,
                 eta_line: float, eta_plane: float, name: str = "W(c_j)", slope: float = 0.0):
        self.name = name
        self.objects = tuple(names)
        self.labels = tuple(f"cylinder:{n}" for n in names)
        self.n_rows = len(self.objects)
        self.radii = np.broadcast_to(np.asarray(radius, dtype=float), (self.n_rows,)).copy()
        self.cut_heights = np.full(self.n_rows, float(cut_height))
        self.slope = float(slope)
        self.eta_line = float(eta_line)
        self.eta_plane = float(eta_plane)
        self.values = np.zeros(self.n_rows)
        self.on_line = np.zeros(self.n_rows, dtype=bool)  # which row each object used at the last write
        self.set_bases(bases)

    @property
    def radius(self) -> float:
        """The largest cylinder radius (all are equal for the thesis's cylinders)."""
        return float(self.radii.max()) if self.n_rows else 0.0

    @property
    def cut_height(self) -> float:
        return float(self.cut_heights.max()) if self.n_rows else 0.0

    def set_bases(self, bases) -> None:
        """Object base centres (k x 3, an array or a list of triples) from the current world state."""
        rows = bases.tolist() if isinstance(bases, np.ndarray) else bases
        if len(rows) != self.n_rows:
            raise ValueError(f"{self.name}: {len(rows)} object bases for {self.n_rows} objects")
        self._geom = [(float(x), float(y), float(z) + float(h), float(R))  # scalars: k is small
                      for (x, y, z), h, R in zip(rows, self.cut_heights.tolist(), self.radii.tolist())]

    @property
    def bases(self) -> np.ndarray:
        return np.array([(x, y, z - h) for (x, y, z, _), h in zip(self._geom, self.cut_heights)]).reshape(self.n_rows, 3)

    @property
    def geometry(self) -> tuple[tuple[Cylinder, Plane], ...]:
        """Each object's cylinder and its cut plane (the rim of the roof when ``slope`` > 0)."""
        return tuple(
            (Cylinder(Line.through(b, (0, 0, 1)), float(R)), Plane(np.array([0.0, 0, 1]), float(b[2] + h)))
            for b, R, h in zip(self.bases, self.radii, self.cut_heights)
        )

    def rows(self, ee, G, lower, upper):
        write = self._rows_write if G is self._rows_buffer else self._rows_writer(G, 3)
        write(*self._gradients(ee.xyz, upper))  # the rows' linear parts; no angular part

    def _gradients(self, point, upper, lever=None) -> list[float]:
        """Each row's gradient g over the guarded point ``point`` (three floats), the rows one after the
        other in one list, and its bound into ``upper``. With ``lever`` v (three floats), each row is
        [g; v x g] over the twist (the guard's, :class:`HeldObjectGuard`), else g alone."""
        px, py, pz = point
        s, values, on_line = self.slope, self.values, self.on_line
        eta_line, eta_plane = self.eta_line, self.eta_plane
        if lever is not None:
            vx, vy, vz = lever
        grads = []  # each row's gradient over p
        i = 0
        for bx, by, cut, R in self._geom:  # k is small: scalar arithmetic beats numpy here
            rx, ry = px - bx, py - by  # offset from the vertical centre line
            D = rx * rx + ry * ry
            d = math.sqrt(D)
            radial = d - R
            vertical = pz - cut + s * radial if s else pz - cut
            if radial >= vertical:  # cylinder row: -J_{p,l} qdot <= eta_l (D - R^2), J_{p,l} = 2 r^T J_p
                on_line[i] = True
                gx, gy, gz = -2.0 * rx, -2.0 * ry, 0.0
                upper[i] = eta_line * (D - R * R)
                values[i] = radial
            else:  # cut-plane (or roof) row: -grad(vertical)^T J_p qdot <= eta_pi vertical
                on_line[i] = False
                k = s / d if (s and d > 1e-12) else 0.0
                gx, gy, gz = -k * rx, -k * ry, -1.0
                upper[i] = eta_plane * vertical
                values[i] = vertical
            if lever is None:
                grads += (gx, gy, gz)
            else:
                grads += (gx, gy, gz, vy * gz - vz * gy, vz * gx - vx * gz, vx * gy - vy * gx)
            i += 1
        return grads


class HeldObjectGuard(ObjectCylinders):
    """The resting objects as constraints on the *held* object W(c_j^held) (ours, issue 9; eqs. 4.9-4.10).

    The guarded point is the held cuboid's centre c = p + R o: the end-effector point p plus the
    grasp offset o measured in the end-effector frame (so it turns with the hand), with Jacobian
    J_c = J_p - [R o]x J_w (dc/dt = v + w x R o). Around every resting cuboid j stands a vertical
    cylinder of radius r_held + r_j + margin (r = l sqrt(2)/2, the half-diagonal: the disk that holds
    a footprint at any yaw, so two centres that far apart never touch, whatever the yaws; see
    :func:`core.packing.guard_radius`), up to ``cut_height`` above j's base = j's height plus half
    the held cuboid plus the margin: above it the held cuboid passes over j. The cut is a conical
    roof (``slope``), so a held cuboid lowered onto a guard slides off it rather than hovering.

    Why cylinders on the held object and not only the end-effector's W(c_j): the end-effector point
    sits l/2 + (grasp height - l) above the held cuboid's centre and its cylinders have radius R = r_j
    only, so a held cuboid may sweep within 2 r of a resting one while the point keeps clear — it
    knocks it over. Rows and branch choice are those of :class:`ObjectCylinders` at c.

    A start already inside a guard (a person put an object closer than the guard radius) would make
    the QP infeasible: :meth:`fit_start` shrinks that guard (or lowers its roof) to just outside the
    start, like the region of interest's ``region_margin``.
    """

    def __init__(self, names: Sequence[str], bases: np.ndarray, radius, cut_height: float, slope: float,
                 eta_line: float, eta_plane: float, offset=(0.0, 0.0, 0.0), name: str = "W(c_j^held)"):
        super().__init__(names, bases, radius, cut_height, eta_line, eta_plane, name=name, slope=slope)
        self.labels = tuple(f"guard:{n}" for n in names)
        self.set_offset(offset)

    def set_offset(self, offset) -> None:
        """The held object's centre in the end-effector frame (three floats, or an array)."""
        if offset.__class__ is tuple:  # three floats already (the controller's, every step)
            self._o = offset
            return
        ox, oy, oz = np.asarray(offset, dtype=float).reshape(3).tolist() if isinstance(offset, np.ndarray) else offset
        self._o = (float(ox), float(oy), float(oz))

    @property
    def offset(self) -> np.ndarray:
        return np.array(self._o)

    def centre(self, ee) -> np.ndarray:
        """The guarded point c = p + R o."""
        return ee.position + ee.rotation @ self.offset

    def rows(self, ee, G, lower, upper):
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = ee.frame  # plain floats: every step
        ox, oy, oz = self._o
        vx, vy, vz = r00 * ox + r01 * oy + r02 * oz, r10 * ox + r11 * oy + r12 * oz, r20 * ox + r21 * oy + r22 * oz  # R o
        px, py, pz = ee.xyz
        # over the twist, g^T J_c = g^T J_p - g^T [R o]x J_w = [g; (R o) x g]^T [J_p; J_w]
        write = self._rows_write if G is self._rows_buffer else self._rows_writer(G)
        write(*self._gradients((px + vx, py + vy, pz + vz), upper, (vx, vy, vz)))

    def fit_start(self, ee, clearance: float = 2e-3) -> list[str]:
        """Shrink the guards the start lies in (or within ``clearance`` of) to ``clearance`` outside
        it; returns the objects whose guard was shrunk."""
        scratch = np.zeros((self.n_rows, 6)), np.zeros(self.n_rows), np.zeros(self.n_rows)
        self.write(ee, *scratch)
        shrunk = []
        c, bases = self.centre(ee), self.bases
        for i in np.flatnonzero(self.values < clearance):
            b = bases[i]
            if self.on_line[i]:
                self.radii[i] = max(float(np.hypot(c[0] - b[0], c[1] - b[1])) - clearance, 0.0)
            else:
                self.cut_heights[i] += float(self.values[i]) - clearance
            shrunk.append(self.objects[i])
        self.set_bases(bases)
        return shrunk


class RobotAxisCylinder(TwistRows):
    """Infinite cylinder about the robot base z axis (eq. 4.11): -J_{p,l_z} qdot <= eta_l (D_{p,l_z} - R_z^2)."""

    n_rows = 1

    def __init__(self, base: np.ndarray, radius: float, eta: float, name: str = "W(l_z)"):
        self.name = name
        self.labels = ("robot_axis",)
        self.base = np.asarray(base, dtype=float).reshape(3).copy()
        self._bx, self._by = float(self.base[0]), float(self.base[1])
        self.radius = float(radius)
        self.eta = float(eta)
        self.values = np.zeros(1)

    @property
    def geometry(self) -> Cylinder:
        return Cylinder(Line.through(self.base, (0, 0, 1)), self.radius)

    def rows(self, ee, G, lower, upper):
        px, py, _ = ee.xyz
        rx, ry = px - self._bx, py - self._by
        D = rx * rx + ry * ry
        self.values[0] = math.sqrt(D) - self.radius
        G[0, 0], G[0, 1] = -2.0 * rx, -2.0 * ry  # -J_{p,l_z} = -2 r^T J_p
        upper[0] = self.eta * (D - self.radius**2)


# ---- lines --------------------------------------------------------------------------------------


class CentreLine(TwistRows):
    """Object centre-line constraint W(l_object) (eq. 4.12), as two equality rows.

    Eq. 4.12 reads J_{p,l} qdot = 0 with J_{p,l} = 2 r^T J_p the gradient of the squared distance
    D_{p,l}; on the line r = 0, so that row is zero and constrains nothing. Instead the velocity
    components along two unit vectors e_1, e_2 perpendicular to the line are fixed:
    e_i^T J_p qdot = -k e_i^T r, which keeps the end-effector on the line and pulls it back with gain
    k (``line_gain``) if it is off. ``values`` holds the distance to the line d_{p,l} (eq. 5.11).
    """

    n_rows = 2
    bounded_below = True  # equalities

    def __init__(self, point: np.ndarray, direction=(0.0, 0.0, 1.0), gain: float = 10.0, object_name: str = "",
                 name: str = "W(l_object)"):
        self.name = name
        self.labels = (f"line:{object_name}" if object_name else "line",)
        self.gain = float(gain)
        self.values = np.zeros(1)
        self._perp = np.zeros((2, 3))
        self.set_line(point, direction)

    def set_line(self, point: np.ndarray, direction=(0.0, 0.0, 1.0)) -> None:
        self.line = Line.through(point, direction)
        self._point = self.line.point
        l = self.line.direction
        ref = np.array([1.0, 0.0, 0.0]) if abs(l[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        e1 = ref - (ref @ l) * l
        e1 /= np.linalg.norm(e1)
        self._perp[0] = e1
        self._perp[1] = np.cross(l, e1)

    @property
    def geometry(self) -> Line:
        return self.line

    def rows(self, ee, G, lower, upper):
        off = self._perp @ (ee.position - self._point)  # perpendicular components of r
        self.values[0] = np.sqrt(off @ off)
        G[:, :3] = self._perp  # e_i^T J_p
        np.multiply(off, -self.gain, out=upper)
        lower[:] = upper


class ApproachCone(TwistRows):
    """Line-cone W(l_z,cone) (Quiroz-Omaña and Adorno 2019): the approach axis within phi_safe of ``axis``.

    With a the end-effector approach axis and t the cone axis (down), the distance
    D = ||a - t||^2 = 2 - 2 cos(phi) must stay below D_safe = 2 - 2 cos(phi_safe):
    J_D qdot <= eta (D_safe - D), with J_D = -2 (a x t)^T J_w since da/dt = w x a.
    ``values`` holds phi_safe - phi (rad). ``safe`` (rad, ours) enforces the cone ``safe`` narrower than
    phi_safe, as d_pi,safe does for planes (eq. 4.8): the servoed arm lags the commanded velocity by a
    few periods, and an axis that rides the boundary at speed overshoots the enforced angle by about
    1-3 mrad; ``values`` stay measured against phi_safe itself.
    """

    n_rows = 1

    def __init__(self, angle: float, eta: float, axis: np.ndarray = DOWN, name: str = "W(l_z,cone)", safe: float = 0.0):
        self.name = name
        self.labels = ("approach_cone",)
        self.angle = float(angle)
        self.eta = float(eta)
        self.safe = float(safe)
        self.axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
        self.d_safe = 2.0 - 2.0 * np.cos(self.angle - self.safe)
        self.values = np.zeros(1)
        self._t = tuple(self.axis.tolist())

    @property
    def geometry(self) -> tuple[np.ndarray, float]:
        return self.axis, self.angle

    def rows(self, ee, G, lower, upper):
        (ax, _, _), (ay, _, _), (az, _, _) = ee.frame  # approach axis a: the first column
        tx, ty, tz = self._t
        c = ax * tx + ay * ty + az * tz
        self.values[0] = self.angle - math.acos(c if -1.0 <= c <= 1.0 else (1.0 if c > 1.0 else -1.0))
        # J_D = -2 (a x t)^T J_w: the angular part of the twist row (entry by entry: cheaper than a slice)
        G[0, 3] = -2.0 * (ay * tz - az * ty)
        G[0, 4] = -2.0 * (az * tx - ax * tz)
        G[0, 5] = -2.0 * (ax * ty - ay * tx)
        upper[0] = self.eta * (self.d_safe - (2.0 - 2.0 * c))


# ---- regions of interest ------------------------------------------------------------------------


class PointCone(TwistRows):
    """Point-cone constraint W(l_cone^point) (eq. 4.23) keeping p inside the inverted cone trunk.

    Set-up (eqs. 4.13-4.15) is :meth:`ConeTrunk.around`, done once per action. Per step (eqs.
    4.16-4.17): h_c = d^pi_{p,pi}, R'^2 = ((h + h_c) tan phi)^2 = (r + (h_c - anchor) tan phi)^2,
    D~_l = R'^2 - D^2 with D^2 the squared distance to the axis, and the row
    [J_{p,l} - 2 tan(phi) R' J_{p,pi}] qdot <= eta_l D~_l  (2 tan^2(phi)(h + h_c) = 2 tan(phi) R').
    ``values`` holds the signed distance to the cone's surface, (R' - D) cos(phi) (m), positive
    inside: like the planes' values it is measured perpendicular to the boundary, so a flat cone
    (large phi) does not report a tracking error along its axis as a large radial one. ``safe`` (m,
    ours) enforces the trunk ``safe`` narrower, R' - safe in place of R' (as d_pi,safe does for planes,
    eq. 4.8), against the servos' lag; ``values`` stay measured against the trunk itself.
    """

    n_rows = 1

    def __init__(self, trunk: ConeTrunk, eta: float, name: str = "W(l_cone^point)", safe: float = 0.0):
        self.name = name
        self.labels = ("point_cone",)
        self.eta = float(eta)
        self.safe = float(safe)
        self.values = np.zeros(1)
        self.set_trunk(trunk)

    def set_trunk(self, trunk: ConeTrunk) -> None:
        self.trunk = trunk
        self._n = trunk.target_plane.normal.copy()
        self._d = float(trunk.target_plane.offset)
        self._c = trunk.center.copy()
        self._r = trunk.radius
        self._tan = trunk.tan_phi
        self._cos = 1.0 / math.sqrt(1.0 + trunk.tan_phi**2)
        self._anchor = trunk.anchor
        self._nt = tuple(self._n.tolist())
        self._ct = tuple(self._c.tolist())
        self._c_height = float(self._n @ self._c) - self._d  # height of the axis point (0: on the plane)

    @property
    def geometry(self) -> ConeTrunk:
        return self.trunk

    def rows(self, ee, G, lower, upper):
        px, py, pz = ee.xyz
        nx, ny, nz = self._nt
        vx, vy, vz = px - self._ct[0], py - self._ct[1], pz - self._ct[2]
        along = vx * nx + vy * ny + vz * nz
        h_c = along + self._c_height  # d^pi_{p,pi}: height over the target plane
        ux, uy, uz = vx - along * nx, vy - along * ny, vz - along * nz  # perpendicular offset from the axis
        D2 = ux * ux + uy * uy + uz * uz
        R1 = self._r + self._tan * (h_c - self._anchor)  # R' (eq. 4.16)
        self.values[0] = (R1 - math.sqrt(D2)) * self._cos
        R1 = max(R1 - self.safe, 0.0)  # the enforced trunk
        k = 2.0 * self._tan * R1  # 2 tan^2(phi) (h + h_c)
        # J_cone,p = (2 u - k n)^T J_p (eq. 4.23): the linear part of the twist row
        write = self._rows_write if G is self._rows_buffer else self._rows_writer(G, 3)
        write(2.0 * ux - k * nx, 2.0 * uy - k * ny, 2.0 * uz - k * nz)
        upper[0] = self.eta * (R1 * R1 - D2)  # eta_l D~_l (eqs. 4.17, 4.23)


def pyramid_planes(trunk: PyramidTrunk, eta: float, safe: float) -> PlaneKeepOut:
    """The four side planes W(pi_4..7) of an inverted pyramid trunk (eq. 5.17) as plane constraints."""
    return PlaneKeepOut.of("W(pi_4..7)", trunk.planes, eta, safe, labels=[f"square_{i}" for i in range(1, 5)])


# ---- joint limits -------------------------------------------------------------------------------


class JointPositionLimits:
    """Joint position limits, part of W(qdot) (Quiroz-Omaña and Adorno 2018, §4.1.2; Table 6.2).

    k (q_max' - q) / T >= qdot >= k (q_min' - q) / T for the revolute joints, with the range shrunk by
    beta about its middle: q_max', q_min' = m +- beta (q_max - q_min) / 2, m = (q_max + q_min) / 2.
    (beta q_max, beta q_min taken literally would *widen* a positive lower limit such as the Jaco's
    0.82 rad.) Continuous joints are unlimited.
    """

    def __init__(self, lower: np.ndarray, upper: np.ndarray, gain: float, beta: float, period: float,
                 name: str = "W(q)"):
        self.name = name
        lower, upper = np.asarray(lower, float), np.asarray(upper, float)
        finite = np.isfinite(lower) & np.isfinite(upper)
        lo, hi = np.where(finite, lower, 0.0), np.where(finite, upper, 0.0)
        mid = (lo + hi) / 2.0
        half = np.where(finite, beta * (hi - lo) / 2.0, INF)
        self.lower = np.where(finite, mid - half, -INF)
        self.upper = np.where(finite, mid + half, INF)
        self.rate = gain / period
        # k (q' - q) / T = k q' / T - (k / T) q; an unlimited joint gets rate 0 and keeps its bound of INF
        self._rates = np.where(finite, self.rate, 0.0)
        self._rate_lower = np.where(finite, self.rate * self.lower, -INF)
        self._rate_upper = np.where(finite, self.rate * self.upper, INF)
        self._tmp = np.zeros(len(lower))
        self._scaled = np.zeros(len(lower))

    def bounds(self, q, lower, upper):
        t, rq = self._tmp, self._scaled
        np.multiply(q, self._rates, out=rq)
        np.subtract(self._rate_lower, rq, out=t)
        np.maximum(lower, t, out=lower)
        np.subtract(self._rate_upper, rq, out=t)
        np.minimum(upper, t, out=upper)


class JointVelocityLimits:
    """Joint velocity limits, part of W(qdot): -qdot_max <= qdot <= qdot_max."""

    def __init__(self, limit: np.ndarray, name: str = "W(qdot)"):
        self.name = name
        self.limit = np.asarray(limit, dtype=float).copy()
        self._minus = -self.limit

    def bounds(self, q, lower, upper):
        np.maximum(lower, self._minus, out=lower)
        np.minimum(upper, self.limit, out=upper)


class JointBox:
    """W(qdot) as one box: :class:`JointPositionLimits` intersected with :class:`JointVelocityLimits`.

    The same bounds as starting from an unbounded box and tightening it with each limit in turn,
    max(k (q_min' - q) / T, -qdot_max) <= qdot <= min(k (q_max' - q) / T, qdot_max), optionally
    intersected with the acceleration bound |qdot - qdot_prev| <= dv (ours, see
    :class:`core.params.ControllerParams`), and already as the QP takes a box
    (:attr:`core.qp.ControlQP.box_ready`): upper >= lower (where the position limit asks for more
    than the velocity limit allows, the velocity limit wins: upper = lower), no bound beyond +-INF,
    and finite with finite velocity limits (:attr:`finite`). In plain floats: six joints, every control period (a numpy call costs about as much as the
    whole loop).
    """

    name = "W(q) & W(qdot)"

    def __init__(self, position: JointPositionLimits, velocity: JointVelocityLimits):
        self.position, self.velocity = position, velocity
        self._joints = list(zip(position._rates.tolist(), position._rate_lower.tolist(), position._rate_upper.tolist(),
                                np.maximum(velocity._minus, -INF).tolist(), np.minimum(velocity.limit, INF).tolist()))
        self.finite = bool(np.all(velocity.limit < INF))
        """Whether every box it writes is finite (the velocity limits are): what
        :attr:`core.qp.ControlQP.box_ready` asks for."""
        self._buffers = self._write_lower = self._write_upper = None

    def write(self, q, lower, upper, previous=None, dv: float | None = None):
        """Overwrite ``lower`` and ``upper`` with the box at ``q``; with ``previous`` and ``dv``, also
        lower = max(lower, min(previous - dv, upper)), then upper = min(upper, max(previous + dv, lower));
        last upper = max(upper, lower)."""
        lo, hi = [], []  # comparisons, not min()/max(): a builtin call costs more than the arithmetic
        bounded = dv is not None
        for qi, pi, (k, a, b, vmin, vmax) in zip(q.tolist(), (previous if bounded else q).tolist(), self._joints):
            kq = k * qi
            l, h = a - kq, b - kq
            if l < vmin:
                l = vmin
            if h > vmax:
                h = vmax
            if bounded:
                t = pi - dv  # l = max(l, min(previous - dv, h))
                if t > h:
                    t = h
                if t > l:
                    l = t
                t = pi + dv  # h = min(h, max(previous + dv, l))
                if t < l:
                    t = l
                if t < h:
                    h = t
            lo.append(l)
            hi.append(h if h > l else l)
        if self._buffers is None or lower is not self._buffers[0] or upper is not self._buffers[1]:
            self._buffers, self._write_lower, self._write_upper = (lower, upper), writer(lower), writer(upper)
        self._write_lower(*lo)  # struct on the arrays' memory: a third of numpy's cost from a list
        self._write_upper(*hi)

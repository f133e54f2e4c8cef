"""Geometric primitives and the two regions of interest of thesis §5.4, in vector form.

The thesis writes these with dual quaternions; here a point is a 3-vector, a Plücker line is the
pair (l, m) with m = p_l x l (Def. 5.3), a plane is (n, d) with n·p = d (Def. 5.4). Distances follow
§5.4.2. The two regions of interest are the inverted pyramid trunk (eq. 5.17) and the inverted cone
trunk (eq. 5.18); both are set up once per action from the end-effector start position (the
analogue of eqs. 4.13-4.15) and give membership, a signed distance (positive inside) and a triangle
mesh for the viewer.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

Z = np.array([0.0, 0.0, 1.0])


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    n = np.linalg.norm(v)
    if n < 1e-12:
        raise ValueError("a direction or normal must not be the zero vector")
    return v / n


# ---- primitives ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class Plane:
    """Plane n·p = d (Def. 5.4); ``normal`` is a unit vector pointing to the half-space A_pi."""

    normal: np.ndarray
    offset: float

    @classmethod
    def through(cls, point, normal) -> "Plane":
        n = _unit(normal)
        return cls(n, float(n @ np.asarray(point, dtype=float)))

    def distance(self, p: np.ndarray) -> float:
        """Signed distance d^pi_{p,pi} = <p, n> - d (eq. 5.12), positive in A_pi."""
        return float(self.normal @ p - self.offset)

    def above(self, p: np.ndarray, tol: float = 0.0) -> bool:
        """Membership of the half-space A_pi (eq. 5.6), with tolerance."""
        return self.distance(p) >= -tol

    def project(self, p: np.ndarray) -> np.ndarray:
        return np.asarray(p, dtype=float) - self.distance(p) * self.normal


@dataclass(frozen=True)
class Line:
    """Plücker line l + eps m (Def. 5.3): unit direction ``direction``, moment m = p_l x l."""

    direction: np.ndarray
    moment: np.ndarray

    @classmethod
    def through(cls, point, direction) -> "Line":
        l = _unit(direction)
        return cls(l, np.cross(np.asarray(point, dtype=float), l))

    @property
    def point(self) -> np.ndarray:
        """The point of the line closest to the origin, l x m."""
        return np.cross(self.direction, self.moment)

    def squared_distance(self, p: np.ndarray) -> float:
        """D_{p,l} = ||p x l - m||^2 (eq. 5.10)."""
        v = np.cross(p, self.direction) - self.moment
        return float(v @ v)

    def distance(self, p: np.ndarray) -> float:
        """d_{p,l} = ||p x l - m|| (eq. 5.11)."""
        return float(np.sqrt(self.squared_distance(p)))

    def perpendicular(self, p: np.ndarray) -> np.ndarray:
        """Vector from the line to ``p``, perpendicular to the line; D_{p,l} is its squared norm and
        its double is the gradient of D_{p,l} with respect to p."""
        r = np.asarray(p, dtype=float) - self.point
        return r - (r @ self.direction) * self.direction


@dataclass(frozen=True)
class Cylinder:
    """Infinite solid cylinder c(l, R) = {p : d_{p,l} <= R} (Def. 5.9)."""

    axis: Line
    radius: float

    def contains(self, p: np.ndarray, tol: float = 0.0) -> bool:
        return self.axis.distance(p) <= self.radius + tol

    def signed_distance(self, p: np.ndarray) -> float:
        """Distance to the surface, positive outside."""
        return self.axis.distance(p) - self.radius


@dataclass(frozen=True)
class Disk:
    """Disk C(p_pi, R) on the plane through ``center`` with normal ``normal`` (Def. 5.11)."""

    center: np.ndarray
    normal: np.ndarray
    radius: float

    @property
    def plane(self) -> Plane:
        return Plane.through(self.center, self.normal)

    def contains(self, p: np.ndarray, tol: float = 1e-9) -> bool:
        return abs(self.plane.distance(p)) <= tol and np.linalg.norm(p - self.center) <= self.radius + tol


@dataclass(frozen=True)
class Cone:
    """Solid right cone with apex ``apex`` over the base disk ``base`` (Def. 5.12, eq. 5.16)."""

    apex: np.ndarray
    base: Disk

    def contains(self, p: np.ndarray, tol: float = 0.0) -> bool:
        axis = self.base.center - self.apex
        height = float(np.linalg.norm(axis))
        a = axis / height
        t = float((np.asarray(p) - self.apex) @ a)
        if t < -tol or t > height + tol:
            return False
        radial = np.linalg.norm((np.asarray(p) - self.apex) - t * a)
        return radial <= self.base.radius * max(t, 0.0) / height + tol


# ---- regions of interest ------------------------------------------------------------------------

Mesh = tuple[np.ndarray, np.ndarray]
"""(vertices (n, 3) float, faces (m, 3) int) of a triangle mesh, faces counter-clockwise from outside."""


@dataclass(frozen=True)
class PyramidTrunk:
    """Inverted pyramid trunk I_Q = A_pi_t ∩ A_pi_1 ∩ ... ∩ A_pi_4 (eq. 5.17).

    The four side planes pass through the edges of the target square (centre ``center`` above the
    target plane, side ``side``, edges along ``yaw``) and lean outward by the same angle, with
    ``slope`` = horizontal widening per metre of height, so that the start position lies inside: the
    square analogue of the point-cone set-up (eqs. 4.13-4.15). A start already above the target
    square gives slope 0: four vertical planes.

    The target square is the trunk's cross-section at ``anchor`` above the target plane (the height
    at which the distance objective counts as converged): every point of the trunk at or below that
    height projects into the target square. ``anchor = 0`` is the thesis's literal set-up.
    """

    target_plane: Plane
    center: np.ndarray
    side: float
    slope: float
    yaw: float = 0.0
    anchor: float = 0.0
    sides: tuple[Plane, ...] = field(default=(), compare=False)

    @classmethod
    def around(cls, target_plane: Plane, center, side: float, start, yaw: float = 0.0, margin: float = 1e-3,
               anchor: float = 0.0) -> "PyramidTrunk":
        """Set up once per action: the trunk through the target square that contains ``start``.

        ``margin`` widens the trunk at the start height so that the start is strictly inside.
        """
        if side <= 0:
            raise ValueError(f"the target square side must be positive, got {side}")
        n = target_plane.normal
        c = target_plane.project(center)
        start = np.asarray(start, dtype=float)
        h_c = target_plane.distance(start)
        axes = _square_axes(n, yaw)
        offset = start - c
        half = side / 2.0
        reach = max(abs(float(offset @ axes[0])), abs(float(offset @ axes[1]))) + margin  # Chebyshev "R"
        rise = h_c - anchor
        slope = (reach - half) / rise if (rise > 1e-9 and reach > half) else 0.0
        sides = _pyramid_sides(n, c + anchor * n, half, slope, axes)
        return cls(target_plane, c, float(side), float(slope), float(yaw), float(anchor), sides)

    @property
    def planes(self) -> tuple[Plane, ...]:
        """The four side planes W(pi_4..7), normals pointing into the trunk."""
        return self.sides

    def half_width(self, height: float) -> float:
        """Half side of the trunk's square cross-section at ``height`` above the target plane."""
        return self.side / 2.0 + self.slope * (height - self.anchor)

    @property
    def bottom(self) -> float:
        """Lowest height of the trunk above the target plane (0, or the apex if it is higher)."""
        return max(0.0, self.anchor - self.side / 2.0 / self.slope) if self.slope > 0 else 0.0

    def signed_distance(self, p: np.ndarray) -> float:
        """min over the target plane and the four side planes of the signed distance, positive inside."""
        p = np.asarray(p, dtype=float)
        return min(self.target_plane.distance(p), *(s.distance(p) for s in self.sides))

    def side_distance(self, p: np.ndarray) -> float:
        """Signed distance to the four side planes only (positive inside)."""
        return min(s.distance(p) for s in self.sides)

    def contains(self, p: np.ndarray, tol: float = 0.0) -> bool:
        return self.signed_distance(p) >= -tol

    def in_target(self, p: np.ndarray, tol: float = 0.0) -> bool:
        """Whether the projection of ``p`` on the target plane lies in the target square."""
        axes = _square_axes(self.target_plane.normal, self.yaw)
        r = np.asarray(p, dtype=float) - self.center
        return max(abs(float(r @ axes[0])), abs(float(r @ axes[1]))) <= self.side / 2.0 + tol

    def mesh(self, height: float = 0.3) -> Mesh:
        """Closed triangle mesh of the trunk from the target square up to ``height`` above it."""
        n = self.target_plane.normal
        axes = _square_axes(n, self.yaw)
        corners = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]], dtype=float)
        rings = []
        for h in (self.bottom, max(height, self.bottom + 1e-6)):
            w = max(self.half_width(h), 1e-6)
            rings.append(self.center + h * n + w * (corners[:, :1] * axes[0] + corners[:, 1:] * axes[1]))
        return _prism_mesh(rings[0], rings[1])


@dataclass(frozen=True)
class ConeTrunk:
    """Inverted cone trunk I_C = A_pi_t ∩ cone (eq. 5.18) over the target disk.

    Set up once per action from the start position (eqs. 4.13-4.15): the cone axis is the vertical
    line through the disk centre, the cone radius at height h_c above the target plane is
    R'(h_c) = r + tan(phi) h_c (equal to (h + h_c) tan(phi) of eq. 4.16, written without the apex
    distance h = h_c r / (R - r) of eq. 4.14 so that R <= r needs no division by R - r). A start
    already above the target disk (R <= r) gives tan(phi) = 0: a vertical cylinder of radius r.
    As for :class:`PyramidTrunk`, the target disk is the cross-section at ``anchor`` above the target
    plane (``anchor = 0``: the thesis's literal set-up), so R'(h_c) = r + tan(phi) (h_c - anchor).
    A negative tan(phi) is a *lift cone* (ours, a crossing step of relax level ``all``): below a plane
    the end-effector rises to, radius r at the start (``anchor`` below the plane), widening as it
    rises; its mesh ends at the start.
    """

    target_plane: Plane
    center: np.ndarray
    radius: float
    tan_phi: float
    anchor: float = 0.0

    @classmethod
    def around(cls, target_plane: Plane, center, radius: float, start, margin: float = 1e-3,
               anchor: float = 0.0) -> "ConeTrunk":
        """Set up once per action (eqs. 4.13-4.15): the trunk through the target disk containing ``start``."""
        if radius <= 0:
            raise ValueError(f"the target radius must be positive, got {radius}")
        c = target_plane.project(center)
        start = np.asarray(start, dtype=float)
        h_c = target_plane.distance(start)
        R = Line.through(c, target_plane.normal).distance(start) + margin
        rise = h_c - anchor
        tan_phi = (R - radius) / rise if (rise > 1e-9 and R > radius) else 0.0  # eq. 4.15 with eq. 4.14
        return cls(target_plane, c, float(radius), float(tan_phi), float(anchor))

    @property
    def axis(self) -> Line:
        return Line.through(self.center, self.target_plane.normal)

    @property
    def apex_distance(self) -> float:
        """h of eq. 4.14: distance from the target disk down to the apex (inf for a cylinder)."""
        return self.radius / self.tan_phi if self.tan_phi > 0 else np.inf

    @property
    def bottom(self) -> float:
        """Lowest height of the trunk above the target plane (0, or the apex if it is higher)."""
        return max(0.0, self.anchor - self.apex_distance)

    def radius_at(self, height: float) -> float:
        """R' = (h + h_c) tan(phi) (eq. 4.16), the cone radius at ``height`` over the target plane."""
        return self.radius + self.tan_phi * (height - self.anchor)

    def signed_distance(self, p: np.ndarray) -> float:
        """min(distance above the target plane, R' - d_{p,l}), positive inside."""
        h = self.target_plane.distance(p)
        return min(h, self.radius_at(h) - self.axis.distance(p))

    def side_distance(self, p: np.ndarray) -> float:
        h = self.target_plane.distance(p)
        return self.radius_at(h) - self.axis.distance(p)

    def contains(self, p: np.ndarray, tol: float = 0.0) -> bool:
        return self.signed_distance(p) >= -tol

    def in_target(self, p: np.ndarray, tol: float = 0.0) -> bool:
        return self.axis.distance(p) <= self.radius + tol

    def mesh(self, height: float = 0.3, segments: int = 48) -> Mesh:
        """Closed triangle mesh of the trunk from the target disk up to ``height`` above it."""
        n = self.target_plane.normal
        a, b = _square_axes(n, 0.0)
        t = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
        ring = np.cos(t)[:, None] * a + np.sin(t)[:, None] * b
        h0 = self.bottom
        h1 = max(height if self.tan_phi >= 0 else min(height, self.anchor), h0 + 1e-6)  # a lift cone: down to its start
        bottom = self.center + h0 * n + max(self.radius_at(h0), 1e-6) * ring
        top = self.center + h1 * n + max(self.radius_at(h1), 1e-6) * ring
        return _prism_mesh(bottom, top)


def _square_axes(normal: np.ndarray, yaw: float) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors spanning the plane with ``normal``, turned by ``yaw`` (x, y for z up)."""
    ref = np.array([1.0, 0.0, 0.0]) if abs(normal[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = ref - (ref @ normal) * normal
    u /= np.linalg.norm(u)
    v = np.cross(normal, u)
    c, s = np.cos(yaw), np.sin(yaw)
    return c * u + s * v, -s * u + c * v


def _pyramid_sides(n, c, half, slope, axes) -> tuple[Plane, ...]:
    """The four side planes through the square's edges, leaning outward by ``slope``."""
    sides = []
    for u in (axes[0], -axes[0], axes[1], -axes[1]):
        inward = _unit(-u + slope * n)  # perpendicular to the edge and to the leaning direction u*slope + n
        sides.append(Plane.through(c + half * u, inward))
    return tuple(sides)


def _prism_mesh(bottom: np.ndarray, top: np.ndarray) -> Mesh:
    """Triangles of a closed prism between two rings of k vertices each (counter-clockwise about the axis)."""
    k = len(bottom)
    vertices = np.vstack([bottom, top, bottom.mean(0), top.mean(0)])
    faces = []
    for i in range(k):
        j = (i + 1) % k
        faces += [(i, j, k + j), (i, k + j, k + i)]
        faces += [(2 * k, j, i), (2 * k + 1, k + i, k + j)]
    return vertices, np.asarray(faces, dtype=np.int64)

"""Cylinders: the object keep-outs cut by a plane, the held-object guard, the robot z-axis cylinder
(thesis eqs. 4.9–4.12, §7.2)."""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from core.control.constraints.base import TwistRows
from core.control.geometry import Cylinder, Line, Plane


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

    ``radius`` and ``cut_height`` may be one value or one per object (an object's footprint
    circumradius, and a cut as far above a tall object's top as above the cube's: issue 20). ``slope`` s > 0 (ours, used by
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
        self.cut_heights = np.broadcast_to(np.asarray(cut_height, dtype=float), (self.n_rows,)).copy()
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
    :func:`core.scene.packing.guard_radius`), up to ``cut_height`` above j's base = j's height plus half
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
        scratch = np.zeros((self.n_rows, ee.jacobian.shape[1])), np.zeros(self.n_rows), np.zeros(self.n_rows)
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

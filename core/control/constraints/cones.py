"""The point-cone that keeps the end-effector inside a cone trunk, the region of interest of a circular
region (thesis eqs. 4.20–4.23, §5.4)."""

from __future__ import annotations

import math

import numpy as np

from core.control.constraints.base import TwistRows
from core.control.geometry import ConeTrunk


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

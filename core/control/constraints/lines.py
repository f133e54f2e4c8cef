"""Lines: the object centre line and the approach line-cone (thesis eqs. 4.13–4.19)."""

from __future__ import annotations

import math

import numpy as np

from core.control.constraints.base import TwistRows
from core.control.geometry import Line
from core.robots import DOWN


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

"""Control objectives of thesis §4.3: pose control (eq. 4.1) and distance-to-plane control (eq. 4.24).

Each objective gives the task error x~ = x - x_d and task Jacobian J for the current end-effector;
the QP cost ||J qdot + eta x~||^2 + lambda ||qdot||^2 becomes 1/2 qdot^T H qdot + g^T qdot with
H = J^T J + lambda I and g = eta J^T x~ (the same minimiser, halved).

Pose error: x~ = [p - p_d; log(R R_d^T)] (m, rad), with the world-frame geometric Jacobian, whose
rows match d/dt x~ to first order. Its norm is close to twice the norm of the thesis's
dual-quaternion error vec8(x - x_d) (whose rotation part is about |angle|/2 and translation part
about |p - p_d|/2), so the stop criterion 0.009 of Table 6.3 is about twice as strict here.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from core.control.geometry import Plane
from core.robots import EndEffector


class PoseObjective:
    """Pose control (eq. 4.1): drive the end-effector to ``position``, ``rotation`` (world)."""

    kind = "pose"
    size = 6

    def __init__(self, position: np.ndarray, rotation: np.ndarray, weights=None, dof: int = 6):
        self.error = np.zeros(6)
        self.weights = None if weights is None else np.asarray(weights, dtype=float).reshape(6, 1)
        self._J = np.zeros((6, dof))
        self.set_target(position, rotation)

    def set_target(self, position: np.ndarray, rotation: np.ndarray) -> None:
        self.position = np.asarray(position, dtype=float).reshape(3).copy()
        self.rotation = np.asarray(rotation, dtype=float).reshape(3, 3).copy()
        self._rot_t = self.rotation.T.copy()

    def evaluate(self, ee: EndEffector) -> tuple[np.ndarray, np.ndarray]:
        """(x~, J): task error and Jacobian."""
        np.subtract(ee.position, self.position, out=self.error[:3])
        self.error[3:] = pin.log3(ee.rotation @ self._rot_t)
        if self.weights is None:
            return self.error, ee.jacobian
        self.error *= self.weights[:, 0]
        np.multiply(self.weights, ee.jacobian, out=self._J)
        return self.error, self._J


class PlaneDistanceObjective:
    """Distance-to-plane control (eq. 4.24): d~ = d_{eff,n_pi} - d_desired, J = n^T J_p.

    With ``rotation``, the task also holds that end-effector orientation: x~ = [d~; log(R R_d^T)],
    J = [n^T J_p; J_w] (the rotation rows of the pose objective, eq. 4.1), 4 DOF instead of 1.
    """

    kind = "plane"

    def __init__(self, plane: Plane, desired: float = 0.0, rotation: np.ndarray | None = None, dof: int = 6):
        self.size = 1 if rotation is None else 4
        self.error = np.zeros(self.size)
        self._J = np.zeros((self.size, dof))
        self.desired = float(desired)
        self._rot_t = None if rotation is None else np.asarray(rotation, dtype=float).reshape(3, 3).T.copy()
        self.set_plane(plane)

    def set_plane(self, plane: Plane) -> None:
        self.plane = plane
        self._n = np.asarray(plane.normal, dtype=float).copy()
        self._d = float(plane.offset)
        self._nt = tuple(self._n.tolist())
        self._J0 = self._J[0]

    @property
    def distance_error(self) -> float:
        """|d~| of the last :meth:`evaluate`, the distance-to-plane part alone (eq. 4.24), without the
        rotation rows: what a relaxed hold's touchdown asks (:meth:`core.execution.executor.Executor._touched_down`)."""
        return abs(float(self.error[0]))

    def evaluate(self, ee: EndEffector) -> tuple[np.ndarray, np.ndarray]:
        nx, ny, nz = self._nt
        px, py, pz = ee.xyz
        self.error[0] = nx * px + ny * py + nz * pz - self._d - self.desired
        self._n.dot(ee.jacobian[:3], out=self._J0)  # the method: np.dot's dispatch costs more than the product
        if self._rot_t is not None:
            self.error[1:] = pin.log3(ee.rotation @ self._rot_t)
            self._J[1:] = ee.jacobian[3:]
        return self.error, self._J

"""Plane keep-outs (thesis eq. 4.8) and the planes of an inverted pyramid trunk (§5.4)."""

from __future__ import annotations

from typing import Sequence

import numpy as np

from core.control.constraints.base import TwistRows
from core.control.geometry import Plane, PyramidTrunk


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


def pyramid_planes(trunk: PyramidTrunk, eta: float, safe: float) -> PlaneKeepOut:
    """The four side planes W(pi_4..7) of an inverted pyramid trunk (eq. 5.17) as plane constraints."""
    return PlaneKeepOut.of("W(pi_4..7)", trunk.planes, eta, safe, labels=[f"square_{i}" for i in range(1, 5)])

"""Drawing the constraint primitives of the current action (thesis §4.2, Table 6.2).

Each family reads the ``geometry`` of the active ``core.control.constraints`` objects: the walls and table
planes (eq. 4.8) as translucent patches, the object cylinders cut by their planes (eqs. 4.9-4.10),
the robot z-axis cylinder (eq. 4.11), the object centre line (eq. 4.12) and the line-cone about the
approach axis, and the held-object guards (the resting objects' cylinders on the held object, issue 9)
like the object cylinders. A family is drawn only while its toggle is on, and redrawn only when it changes.
"""

from __future__ import annotations

import numpy as np
import viser
import viser.transforms as vtf

PLANE_PATCH = 0.6
COLOURS = {
    "planes": (255, 120, 40),
    "cylinders": (255, 170, 0),
    "guards": (0, 170, 200),
    "z_cylinder": (60, 200, 90),
    "centre_line": (150, 60, 200),
    "line_cone": (230, 40, 40),
}


def _quat_z_to(v: np.ndarray) -> np.ndarray:
    """wxyz of the rotation taking +z onto the unit vector ``v``."""
    v = np.asarray(v, dtype=float) / np.linalg.norm(v)
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(z, v)
    s, c = np.linalg.norm(axis), float(z @ v)
    if s < 1e-9:
        return np.array([1.0, 0, 0, 0]) if c > 0 else np.array([0.0, 1.0, 0, 0])
    return vtf.SO3.exp(axis / s * np.arctan2(s, c)).wxyz


def _cone_mesh(apex: np.ndarray, axis: np.ndarray, angle: float, length: float = 0.12, n: int = 32):
    a = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    ref = np.array([1.0, 0, 0]) if abs(a[0]) < 0.9 else np.array([0, 1.0, 0])
    u = np.cross(a, ref)
    u /= np.linalg.norm(u)
    v = np.cross(a, u)
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    r = length * np.tan(angle)
    ring = apex + length * a + r * (np.cos(t)[:, None] * u + np.sin(t)[:, None] * v)
    verts = np.vstack([apex[None], ring]).astype(np.float32)
    faces = np.array([[0, 1 + i, 1 + (i + 1) % n] for i in range(n)], dtype=np.uint32)
    return verts, faces


def families(constraints) -> dict[str, list]:
    """Active constraints grouped by the drawing families, by class name (``core.control.constraints``)."""
    out: dict[str, list] = {k: [] for k in COLOURS}
    for c in constraints:
        kind = type(c).__name__
        if kind == "PlaneKeepOut" and not any(l.startswith("square") for l in c.labels):
            out["planes"].append(c)
        elif kind == "ObjectCylinders":
            out["cylinders"].append(c)
        elif kind == "HeldObjectGuard":  # the resting objects' cylinders on the held object (issue 9)
            out["guards"].append(c)
        elif kind == "RobotAxisCylinder":
            out["z_cylinder"].append(c)
        elif kind == "CentreLine":
            out["centre_line"].append(c)
        elif kind == "ApproachCone":
            out["line_cone"].append(c)
    return out


class PrimitiveView:
    """Scene nodes under ``/primitives/<family>``, rebuilt when the family's geometry changes."""

    def __init__(self, api: viser.SceneApi):
        self.api = api
        self._nodes: dict[str, list] = {k: [] for k in COLOURS}
        self._keys: dict[str, object] = {k: None for k in COLOURS}

    def clear(self, family: str) -> None:
        for h in self._nodes[family]:
            h.remove()
        self._nodes[family] = []
        self._keys[family] = None

    def update(self, snap, enabled: dict[str, bool]) -> None:
        groups = families(getattr(snap, "constraints", ()) or ())
        for fam, items in groups.items():
            if not enabled.get(fam) or not items:
                if self._nodes[fam]:
                    self.clear(fam)
                continue
            key = self._key(fam, items, snap)
            if key == self._keys[fam]:
                if fam == "line_cone":  # the cone rides on the end-effector: move it, do not rebuild it
                    for node in self._nodes[fam]:
                        node.position = tuple(float(v) for v in snap.ee)
                continue
            self.clear(fam)
            self._keys[fam] = key
            self._nodes[fam] = list(self._draw(fam, items, snap))

    @staticmethod
    def _key(fam: str, items: list, snap) -> object:
        parts = []
        for c in items:
            g = c.geometry
            if fam == "planes":
                parts.append(tuple(np.round(np.concatenate([p.normal for p in g] + [[p.offset for p in g]]), 4)))
            elif fam in ("cylinders", "guards"):
                parts.append(tuple(np.round(c.bases.ravel(), 3)))
            elif fam == "z_cylinder":
                parts.append(float(c.radius))
            elif fam == "centre_line":
                parts.append(tuple(np.round(g.point, 3)))
            elif fam == "line_cone":
                parts.append((tuple(np.round(g[0], 4)), round(float(g[1]), 5)))
        return tuple(parts)

    def _draw(self, fam: str, items: list, snap):
        api, col = self.api, COLOURS[fam]
        ee = np.asarray(snap.ee, dtype=float)
        for i, c in enumerate(items):
            g = c.geometry
            if fam == "planes":
                for j, plane in enumerate(g):
                    n = np.asarray(plane.normal, dtype=float)
                    centre = ee - (float(n @ ee) - plane.offset) * n
                    yield api.add_box(f"/primitives/planes/{i}_{j}", col, (PLANE_PATCH, PLANE_PATCH, 0.001), position=centre,
                                      wxyz=_quat_z_to(n), opacity=0.25, cast_shadow=False, receive_shadow=False)
            elif fam in ("cylinders", "guards"):  # a guard is drawn up to its roof's rim
                for j, (cyl, cut) in enumerate(g):
                    base = np.asarray(cyl.axis.point, dtype=float)
                    base = np.array([base[0], base[1], c.bases[j][2]])
                    h = float(cut.offset - base[2])
                    yield api.add_cylinder(f"/primitives/{fam}/{i}_{j}", radius=cyl.radius, height=h, color=col,
                                           position=base + [0, 0, h / 2], opacity=0.25, cast_shadow=False, receive_shadow=False)
            elif fam == "z_cylinder":
                b = np.asarray(g.axis.point, dtype=float)
                yield api.add_cylinder(f"/primitives/z_cylinder/{i}", radius=g.radius, height=0.7, color=col,
                                       position=(b[0], b[1], 0.35), opacity=0.12, cast_shadow=False, receive_shadow=False)
            elif fam == "centre_line":
                p, d = np.asarray(g.point, dtype=float), np.asarray(g.direction, dtype=float)
                pts = np.array([[p - 0.05 * d, p + 0.45 * d]], dtype=np.float32)
                yield api.add_line_segments(f"/primitives/centre_line/{i}", pts, col, thickness=4.0, thickness_units="screen")
            elif fam == "line_cone":
                axis, angle = g
                verts, faces = _cone_mesh(np.zeros(3), axis, angle)
                yield api.add_mesh_simple(f"/primitives/line_cone/{i}", verts, faces, color=col, opacity=0.3, side="double",
                                          cast_shadow=False, receive_shadow=False, position=tuple(ee))

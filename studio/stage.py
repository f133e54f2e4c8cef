"""The moving part of the 3D view, one frame at a time: robot, objects, end-effector trail, the
relaxed hold's region of interest (§5.4, the pyramid or cone trunk) and the constraint primitives.

:class:`Stage` is what :meth:`studio.app.Studio.tick` calls at :data:`studio.app.FPS`; it only
sends what changed (poses moved, the trail grew, the trunk changed) inside ``server.atomic()``.
"""

from __future__ import annotations

import time

import numpy as np
import viser

from studio.execution import Snapshot
from studio.primitives import PrimitiveView
from studio.robot_view import RobotView
from studio.scene_view import SceneHandles

TRAIL_MIN_STEP = 0.004
"""Metres the end-effector must move before a new trail point is recorded."""
TRAIL_MAX_POINTS = 4000
TRAIL_PERIOD = 0.25
"""Seconds between two re-sends of the trail (it grows; re-sending it every frame costs the page)."""
TRAIL_COLOUR = (230, 0, 150)


class Stage:
    """Pushes a :class:`Snapshot` to the browsers; remembers what it sent to send only changes."""

    def __init__(self, server: viser.ViserServer, robot_view: RobotView, handles: SceneHandles):
        self.server = server
        self.robot_view = robot_view
        self.handles = handles
        self.primitives = PrimitiveView(server.scene)
        self.dragging: set[str] = set()
        """Objects whose handle a person is holding (the frame leaves those handles alone)."""
        self.trail: list[np.ndarray] = []
        self.trail_handle = None
        self._trail_sent = 0
        self._trail_time = 0.0
        self.trunk_handle = None
        self._roi_key = None
        self._last_q: np.ndarray | None = None

    def clear_trail(self) -> None:
        """Forget the end-effector trail (a new run or a new plan) and take it off the page."""
        self.trail.clear()
        self._trail_sent = -1
        if self.trail_handle is not None:
            self.trail_handle.remove()
            self.trail_handle = None

    def redraw_trunk(self) -> None:
        self._roi_key = object()

    def frame(self, snap: Snapshot, live: bool, show_trail: bool, show_trunk: bool, primitives: dict[str, bool]) -> None:
        """One frame: the caller holds ``server.atomic()``."""
        if snap.links is not None:
            self.robot_view.set_links(snap.links, snap.q)
            self._last_q = None
        elif self._last_q is None or not np.array_equal(self._last_q, snap.q):
            self.robot_view.update(snap.q)
            self._last_q = np.array(snap.q, copy=True)
        for name, (pos, wxyz) in snap.objects.items():
            box = self.handles.objects.get(name)
            if box is None:
                continue
            if not np.allclose(box.position, pos, atol=1e-5) or not np.allclose(box.wxyz, wxyz, atol=1e-5):
                box.position = tuple(float(v) for v in pos)
                box.wxyz = tuple(float(v) for v in wxyz)
            gizmo = self.handles.object_gizmos.get(name)
            if (gizmo is not None and gizmo.visible and name not in self.dragging
                    and not np.allclose(gizmo.position, pos, atol=1e-3)):
                gizmo.position = tuple(float(v) for v in pos)  # the handle follows a carried object
        self._update_trail(snap, live, show_trail)
        self._update_trunk(snap, show_trunk)
        self.primitives.update(snap, primitives)

    def _update_trail(self, snap: Snapshot, live: bool, show: bool) -> None:
        if live and (not self.trail or np.linalg.norm(self.trail[-1] - snap.ee) > TRAIL_MIN_STEP):
            self.trail.append(np.asarray(snap.ee, dtype=float).copy())
            del self.trail[:-TRAIL_MAX_POINTS]
        if not show or len(self.trail) < 2:
            if self.trail_handle is not None:
                self.trail_handle.remove()
                self.trail_handle = None
            self._trail_sent = -1
            return
        now = time.perf_counter()
        if len(self.trail) == self._trail_sent or now - self._trail_time < TRAIL_PERIOD:
            return
        pts = np.asarray(self.trail, dtype=np.float32)
        segs = np.stack([pts[:-1], pts[1:]], axis=1)
        if self.trail_handle is not None:
            self.trail_handle.remove()
        self.trail_handle = self.server.scene.add_line_segments("/trail", segs, TRAIL_COLOUR, thickness=3.0, thickness_units="screen")
        self._trail_sent = len(self.trail)
        self._trail_time = now

    def _update_trunk(self, snap: Snapshot, show: bool) -> None:
        roi = snap.region_of_interest if show else None
        key = (id(roi), snap.roi_key) if roi is not None else None
        if key == self._roi_key:
            return
        self._roi_key = key
        if self.trunk_handle is not None:
            for h in self.trunk_handle:
                h.remove()
            self.trunk_handle = None
        if roi is None:
            return
        verts, faces = roi.mesh()
        verts, faces = np.asarray(verts, dtype=np.float32), np.asarray(faces, dtype=np.uint32)
        api = self.server.scene
        self.trunk_handle = (
            api.add_mesh_simple("/region_of_interest/solid", verts, faces, color=(0, 140, 255), opacity=0.3,
                                side="double", cast_shadow=False, receive_shadow=False),
            api.add_mesh_simple("/region_of_interest/edges", verts, faces, color=(0, 90, 200), wireframe=True,
                                cast_shadow=False, receive_shadow=False),
        )

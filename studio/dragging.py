"""Drag mode (View tab): transform handles on the objects and the regions. A dragged object is a
person moving it (the live run sees it and replans); a dragged region moves its centre for the
controller, the simulation and the reach check at once.

``studio`` is the :class:`studio.app.Studio` that owns the one world every tab shares.
"""

from __future__ import annotations

import functools

import numpy as np

from studio.run_state import Phase, Refused
from studio.scene_view import REGION_HANDLE_OFFSET, region_top


def _finite_position(event, what: str) -> np.ndarray:
    """The dragged pose's position, refused unless it is three finite numbers."""
    try:
        p = np.asarray(event.target.position, dtype=float).reshape(3)
    except (TypeError, ValueError):
        raise Refused(f"ignored a drag of {what}: its position is not three numbers") from None
    if not np.all(np.isfinite(p)):
        raise Refused(f"ignored a drag of {what}: its position is not finite")
    return p


class Dragging:
    """The handles' callbacks."""

    def __init__(self, studio):
        self.studio = studio

    def wire_gizmos(self) -> None:
        g = self.studio._guard
        for name, gizmo in self.studio.handles.object_gizmos.items():
            gizmo.on_update(g(functools.partial(self.drag_object, name)))
        for name, gizmo in self.studio.handles.region_gizmos.items():
            gizmo.on_update(g(functools.partial(self.drag_region, name)))

    def show_gizmos(self, visible: bool) -> None:
        for name, g in self.studio.handles.object_gizmos.items():
            if visible:
                p = self.studio.run_tab.current_positions()[name]
                g.position = (p[0], p[1], p[2])
            g.visible = visible
        for g in self.studio.handles.region_gizmos.values():
            g.visible = visible

    def drag_object(self, name: str, event) -> None:
        """A transform handle moved object ``name``: the world follows at once (clamped to the table)."""
        self.put_object(name, _finite_position(event, f"the {name}"), final=getattr(event, "phase", "update") == "end")

    def put_object(self, name: str, p: np.ndarray, final: bool) -> None:
        table = self.studio.scene.table
        scene = self.studio.scene
        obj = scene.object(name)  # the whole cuboid stays on the table; a shape's footprint at any yaw
        reach = obj.size / 2 if obj.shape is None else obj.footprint_radius
        lo, hi = table.center[:2] - table.size[:2] / 2 + reach, table.center[:2] + table.size[:2] / 2 - reach
        xy = np.clip(p[:2], lo, hi)
        z = scene.table_top + scene.object_height(name) / 2
        pos = np.array([xy[0], xy[1], max(float(p[2]), z)])
        if final:
            self.studio.stage.dragging.discard(name)
        else:
            self.studio.stage.dragging.add(name)
        if self.studio.live is not None:
            self.studio.live.move_object(name, pos)
        else:
            self.studio.object_positions[name] = pos
            if self.studio.machine.phase in (Phase.IDLE, Phase.READY):
                self.studio.start_positions[name] = pos.copy()
        self.studio.handles.objects[name].position = tuple(pos)

    def drag_region(self, name: str, event) -> None:
        """A transform handle moved region ``name``: the controller and the simulation follow at once."""
        p = _finite_position(event, f"region {name}") - REGION_HANDLE_OFFSET
        table = self.studio.scene.table
        half = self.studio.scene.region_size_of(name) / (2 if self.studio.scene.region_shape == "square" else 1)
        lo = table.center[:2] - table.size[:2] / 2 + half
        hi = table.center[:2] + table.size[:2] / 2 - half
        xy = np.clip(p[:2], lo, hi)
        centre = np.array([xy[0], xy[1], self.studio.scene.table_top])
        self.studio.region_centres[name] = centre
        self.studio.handles.regions[name].position = (xy[0], xy[1], region_top(self.studio.scene))
        if self.studio.live is not None:
            self.studio.live.move_region(name, centre)
        self.studio.stage.redraw_trunk()
        if getattr(event, "phase", "end") == "end":  # IK for the verdict once the region is let go
            self.studio._update_reach(only=name)

"""The Scene tab's callbacks: read the fields of :class:`studio.editor_panel.EditorPanel`, make one
:class:`studio.editor.SceneDraft` edit, and on success show the new scene
(:meth:`studio.app.Studio.replace_scene`); on a refusal say why next to the field, changing nothing.
"""

from __future__ import annotations

import numpy as np

from core.planning import load_scene, scene_from_dict
from core.scene import SceneError
from studio import downloads
from studio.editor import EditRefused, SceneDraft, blank_data
from studio.editor_panel import NONE
from studio.placement import placement_of
from studio.reach import reach_of

FREE_SPOT_STEP = 0.05
"""Metres between the candidate centres tried for a new location."""


def meaning_of_robot(scene) -> tuple:
    r = scene.robot
    return () if r is None else (r.model, tuple(np.round(r.base, 6)), round(r.yaw, 6),
                                 None if r.home is None else tuple(np.round(r.home, 6)))


class SceneEdits:
    """One method per Scene-tab button; ``studio`` is the :class:`studio.app.Studio`."""

    def __init__(self, studio):
        self.studio = studio
        self.ui = studio.editor

    def wire(self, guard) -> None:
        ui = self.ui
        buttons = [
            (ui.open, self.open_file), (ui.blank, self.new_blank), (ui.object_apply, self.apply_object),
            (ui.object_add, self.add_object), (ui.object_remove, self.remove_object), (ui.location_apply, self.apply_location),
            (ui.location_add, self.add_location), (ui.location_remove, self.remove_location),
            (ui.region_apply, self.apply_region_size),
        ]
        for button, fn in buttons:
            button.on_click(guard(lambda _, fn=fn: self._edit(fn)))
        ui.save.on_click(guard(lambda event: self.save(event.client)))
        ui.object.on_update(guard(lambda _: ui.show_object(self.studio.scene, self._placement())))
        ui.location.on_update(guard(lambda _: ui.show_location(self.studio.scene, self.studio.region_centres)))

    # ---- helpers -----------------------------------------------------------------------------
    def _placement(self) -> dict:
        s = self.studio
        return placement_of(s.scene, s.start_positions, s.region_centres)

    def _edit(self, fn) -> None:
        try:
            fn()
        except EditRefused as e:
            self.ui.say(e.field, str(e))
            return
        self.ui.say(None, "")

    def _show(self, keep=(None, None)) -> None:
        s = self.studio
        s.replace_scene(s.draft.scene)
        self.ui.show(s.scene, s.region_centres, s.scene.initial_placement, keep)

    def _fold_page(self) -> None:
        """The draft takes the page's dragged positions before an edit (nothing dragged is lost)."""
        self.studio.page_scene_data()

    # ---- files -------------------------------------------------------------------------------
    def open_file(self) -> None:
        name = self.ui.scene_file.value
        try:
            scene = load_scene(name)
        except SceneError as e:
            raise EditRefused("scene", str(e)) from None
        self.studio.draft = SceneDraft(scene.data, text=scene.text)
        self._show()

    def new_blank(self) -> None:
        self.studio.draft = SceneDraft(blank_data(self.studio.scene))
        self._show()

    def save(self, client) -> None:
        """Download the scene the page shows as a scene file (refused while it has no object)."""
        try:
            data = self.studio.page_scene_data()
        except EditRefused as e:  # e.g. two objects dragged into one region
            self.ui.say("scene", f"cannot save yet: {e}")
            return
        try:
            scene_from_dict(data, source="the saved scene")
        except SceneError as e:
            self.ui.say("scene", f"cannot save yet: {e}".replace("the saved scene: ", ""))
            return
        self.ui.say(None, "")
        d = downloads.scene_download(data, self.studio.scene.name, base=self.studio.draft.text)
        (client or self.studio.server).send_file_download(d.filename, d.content, save_immediately=True)

    # ---- objects -----------------------------------------------------------------------------
    def apply_object(self) -> None:
        ui, name = self.ui, self.ui.object.value
        self._fold_page()
        new = str(ui.object_name.value).strip()
        self.studio.draft.set_object(name, new_name=new, colour=str(ui.object_colour.value).strip(), at=ui.object_at.value,
                                     shape=ui.shape_keys())
        self._show((new, None))

    def add_object(self) -> None:
        self._fold_page()
        d = self.studio.draft
        d.add_object()
        self._show((d.scene.object_names[-1], None))

    def remove_object(self) -> None:
        self._fold_page()
        self.studio.draft.remove_object(self.ui.object.value)
        self._show()

    # ---- locations ---------------------------------------------------------------------------
    def apply_location(self) -> None:
        ui, name = self.ui, self.ui.location.value
        self._fold_page()
        new = str(ui.location_name.value).strip()
        capacity, size = ui.location_capacity.value, float(ui.location_size.value)
        if isinstance(capacity, float) and capacity.is_integer():
            capacity = int(capacity)
        self.studio.draft.set_location(name, new_name=new, label=str(ui.location_label.value).strip(),
                                       center=tuple(float(v) for v in ui.location_center.value), capacity=capacity,
                                       size=(self.studio.scene.region_shape, size if size > 0 else None))
        self._show((None, new))

    def add_location(self) -> None:
        self._fold_page()
        d = self.studio.draft
        d.add_location(center=self.free_spot())
        self._show((None, d.scene.location_names[-1]))

    def remove_location(self) -> None:
        if self.ui.location.value == NONE:
            raise EditRefused("location.name", "there is no location to remove")
        self._fold_page()
        self.studio.draft.remove_location(self.ui.location.value)
        self._show()

    def apply_region_size(self) -> None:
        self._fold_page()
        self.studio.draft.set_region_size(self.studio.scene.region_shape, float(self.ui.region_size.value))
        self._show()

    def free_spot(self) -> tuple[float, float]:
        """A centre on the table clear of every region, nearest the arm's comfortable ring: the
        first candidate the reach check accepts, else the first clear one."""
        s = self.studio
        scene, table = s.scene, s.scene.table
        half = scene.square_side / 2 if scene.region_shape == "square" else scene.circle_radius
        gap = 2 * half + 0.02
        lo = table.center[:2] - table.size[:2] / 2 + scene.square_side / 2
        hi = table.center[:2] + table.size[:2] / 2 - scene.square_side / 2
        xs, ys = np.arange(lo[0], hi[0] + 1e-9, FREE_SPOT_STEP), np.arange(lo[1], hi[1] + 1e-9, FREE_SPOT_STEP)
        base = s.robot.base[:2]
        spots = sorted(((x, y) for x in xs for y in ys), key=lambda p: (abs(np.hypot(p[0] - base[0], p[1] - base[1]) - 0.4), p))
        clear = [p for p in spots if all(max(abs(p[0] - c[0]), abs(p[1] - c[1])) >= gap for c in s.region_centres.values())]
        if not clear:
            raise EditRefused("location.name", "the table has no free room for another region: remove or move one")
        for p in clear[:12]:
            if reach_of(scene, s.robot, "new", np.array(p)).ok:
                return (round(float(p[0]), 3), round(float(p[1]), 3))
        return (round(float(clear[0][0]), 3), round(float(clear[0][1]), 3))

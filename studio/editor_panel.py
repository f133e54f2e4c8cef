"""The Scene tab: open a scene file of ``scenes/``, start a blank one, save what the page shows, and
edit objects, locations and the region size. Layout and field reading only: every edit goes to
:class:`studio.editor.SceneDraft` through the callbacks :mod:`studio.app` attaches, and a refusal is
shown next to the fields it concerns (``[data-studio=edit-error][data-field=...]``).
"""

from __future__ import annotations

import html
from dataclasses import dataclass

import viser

from core.scene import Scene, scene_files
from studio import fragments

NONE = "(none)"
CUBE = "cube"
"""The shape choice of an object without its own: the scene's default cube (``object_size``)."""
FIELDS = ("object", "location", "regions", "scene")


@dataclass
class EditorPanel:
    scene_file: viser.GuiDropdownHandle
    open: viser.GuiButtonHandle
    blank: viser.GuiButtonHandle
    save: viser.GuiButtonHandle
    reach: viser.GuiHtmlHandle
    object: viser.GuiDropdownHandle
    object_name: viser.GuiTextHandle
    object_colour: viser.GuiTextHandle
    object_at: viser.GuiDropdownHandle
    object_shape: viser.GuiDropdownHandle
    object_size: viser.GuiVector3Handle
    object_cylinder: viser.GuiVector2Handle
    object_mesh: viser.GuiTextHandle
    object_scale: viser.GuiNumberHandle
    object_apply: viser.GuiButtonHandle
    object_add: viser.GuiButtonHandle
    object_remove: viser.GuiButtonHandle
    location: viser.GuiDropdownHandle
    location_name: viser.GuiTextHandle
    location_label: viser.GuiTextHandle
    location_center: viser.GuiVector2Handle
    location_capacity: viser.GuiNumberHandle
    location_size: viser.GuiNumberHandle
    location_apply: viser.GuiButtonHandle
    location_add: viser.GuiButtonHandle
    location_remove: viser.GuiButtonHandle
    region_size: viser.GuiNumberHandle
    region_apply: viser.GuiButtonHandle
    errors: dict[str, viser.GuiHtmlHandle]

    # ---- showing the scene -------------------------------------------------------------------
    def show(self, scene: Scene, centres: dict, placement: dict, keep: tuple[str | None, str | None] = (None, None)) -> None:
        """Fill the fields from ``scene`` (keeping the selected object and location when they exist)."""
        objects = list(scene.object_names) or [NONE]
        locations = list(scene.location_names) or [NONE]
        self.object.options = objects
        self.object.value = keep[0] if keep[0] in objects else objects[0]
        self.location.options = locations
        self.location.value = keep[1] if keep[1] in locations else locations[0]
        self.object_at.options = locations
        self.show_object(scene, placement)
        self.show_location(scene, centres)
        self.region_size.value = float(scene.region_size)

    def show_object(self, scene: Scene, placement: dict) -> None:
        name = self.object.value
        has = name in scene.object_names
        for h in (self.object_name, self.object_colour, self.object_at, self.object_shape, self.object_size, self.object_cylinder,
                  self.object_mesh, self.object_scale, self.object_apply, self.object_remove):
            h.disabled = not has
        if has:
            o = scene.object(name)
            self.object_name.value = name
            self.object_colour.value = o.colour
            at = placement.get(name) or o.initial
            self.object_at.value = at if at in self.object_at.options else self.object_at.options[0]
            g = o.geometry
            self.object_shape.value = CUBE if o.shape is None else g.kind
            self.object_size.value = tuple(round(float(v), 4) for v in g.size)
            self.object_cylinder.value = (round(float(g.radius), 4), round(float(g.height), 4))
            self.object_mesh.value = g.mesh or ""
            self.object_scale.value = float(g.scale)
        else:
            self.object_name.value = ""
            self.object_colour.value = ""

    def shape_keys(self) -> dict:
        """The scene-file keys of the shape the fields show (:meth:`studio.editor.SceneDraft.set_object`)."""
        kind = self.object_shape.value
        if kind == "box":
            return {"shape": "box", "size": [float(v) for v in self.object_size.value]}
        if kind == "cylinder":
            r, h = self.object_cylinder.value
            return {"shape": "cylinder", "radius": float(r), "height": float(h)}
        if kind == "mesh":
            out = {"mesh": str(self.object_mesh.value).strip()}
            return out | ({"scale": float(self.object_scale.value)} if float(self.object_scale.value) != 1.0 else {})
        return {}

    def show_location(self, scene: Scene, centres: dict) -> None:
        name = self.location.value
        has = name in scene.location_names
        for h in (self.location_name, self.location_label, self.location_center, self.location_capacity, self.location_size,
                  self.location_apply, self.location_remove):
            h.disabled = not has
        if has:
            loc = scene.location(name)
            self.location_name.value = name
            self.location_label.value = loc.label
            c = centres.get(name, loc.center)
            self.location_center.value = (round(float(c[0]), 4), round(float(c[1]), 4))
            self.location_capacity.value = int(loc.capacity)
            own = loc.square_side if scene.region_shape == "square" else loc.circle_radius
            self.location_size.value = float(own) if own is not None else 0.0
        else:
            self.location_name.value = ""
            self.location_label.value = ""

    def say(self, field: str | None, message: str = "") -> None:
        """Show ``message`` next to ``field``'s inputs (and clear the others)."""
        group = (field or "scene").split(".")[0]
        group = group if group in self.errors else "scene"
        for g, h in self.errors.items():
            h.content = (fragments.notice("error", message, "edit-error").replace(
                'data-studio="edit-error"', f'data-studio="edit-error" data-field="{html.escape(field or g)}"')
                if g == group and message else "")

    def show_reach(self, verdicts: dict) -> None:
        bad = [v for v in verdicts.values() if not v.ok]
        if not verdicts:
            self.reach.content = '<div data-studio="reach" style="font-size:0.85em;color:#666">No locations yet.</div>'
            return
        if not bad:
            self.reach.content = (f'<div data-studio="reach" data-out="0" style="font-size:0.85em;color:#1c5e20">'
                                  f'The arm reaches all {len(verdicts)} locations.</div>')
            return
        rows = "".join(f'<li data-out-of-reach="{html.escape(v.location)}"><b>{html.escape(v.location)}</b>: '
                       f'{html.escape(v.reason)}</li>' for v in bad)
        self.reach.content = (f'<div data-studio="reach" data-out="{len(bad)}" style="font-size:0.85em;background:#fdecea;'
                              f'border:1px solid #f5c2bd;color:#8a1c12;padding:4px 6px;border-radius:6px">'
                              f'<b>Out of reach of the arm</b> (marked ✕ in the view):<ul style="margin:2px 0 0 16px;padding:0">{rows}</ul></div>')


def scene_choices() -> list[str]:
    return [p.stem for p in scene_files()]


def build_editor(gui: viser.GuiApi, tab, scene: Scene) -> EditorPanel:
    """The Scene tab's inputs, inside ``tab``."""
    with tab:
        choices = scene_choices() or [NONE]
        scene_file = gui.add_dropdown("Scene file", choices, initial_value=scene.name if scene.name in choices else choices[0],
                                      hint="the scene files in scenes/")
        open_ = gui.add_button("Open", icon=viser.Icon.FOLDER_OPEN)
        blank = gui.add_button("New blank scene", icon=viser.Icon.FILE_PLUS, hint="the robot and the table, no objects")
        save = gui.add_button("Save scene", icon=viser.Icon.DEVICE_FLOPPY, hint="download the scene as a TOML file")
        errors = {"scene": gui.add_html("")}
        reach = gui.add_html("")
        with gui.add_folder("Objects"):
            obj = gui.add_dropdown("Object", [NONE])
            object_name = gui.add_text("Object name", "")
            object_colour = gui.add_text("Colour", "", hint='"#rrggbb"')
            object_at = gui.add_dropdown("Starts at", [NONE])
            object_shape = gui.add_dropdown("Shape", (CUBE, "box", "cylinder", "mesh"), initial_value=CUBE,
                                            hint="cube: the scene's object size; box, cylinder or a mesh file of scenes/")
            object_size = gui.add_vector3("Box size (x, y, z)", (0.08, 0.08, 0.08), step=0.005, hint="metres (shape box)")
            object_cylinder = gui.add_vector2("Radius, height", (0.04, 0.08), step=0.005, hint="metres (shape cylinder)")
            object_mesh = gui.add_text("Mesh file", "", hint="an STL, OBJ or PLY in scenes/, e.g. meshes/mug.stl (shape mesh)")
            object_scale = gui.add_number("Mesh scale", 1.0, min=0.001, step=0.01, hint="the mesh's units to metres")
            object_apply = gui.add_button("Apply object")
            object_add = gui.add_button("Add object", icon=viser.Icon.PLUS)
            object_remove = gui.add_button("Remove object", icon=viser.Icon.TRASH, color="red")
            errors["object"] = gui.add_html("")
        with gui.add_folder("Locations"):
            loc = gui.add_dropdown("Location", [NONE])
            location_name = gui.add_text("Location name", "")
            location_label = gui.add_text("Label", "", hint="propositions are object.label")
            location_center = gui.add_vector2("Centre (x, y)", (0.0, 0.0), step=0.01, hint="metres, on the table top")
            location_capacity = gui.add_number("Capacity", 1, min=1, step=1, hint="how many objects the region holds at once")
            location_size = gui.add_number("Own region size (m)", 0.0, min=0.0, step=0.005,
                                           hint="this region's side (square) or radius (circle); 0: the scene's size")
            location_apply = gui.add_button("Apply location")
            location_add = gui.add_button("Add location", icon=viser.Icon.PLUS)
            location_remove = gui.add_button("Remove location", icon=viser.Icon.TRASH, color="red")
            errors["location"] = gui.add_html("")
        with gui.add_folder("Regions"):
            region_size = gui.add_number("Region size (m)", float(scene.region_size), step=0.005,
                                         hint="side L of square regions or radius R of circular ones (§6.3.1)")
            region_apply = gui.add_button("Apply size")
            errors["regions"] = gui.add_html("")
    return EditorPanel(scene_file, open_, blank, save, reach, obj, object_name, object_colour, object_at, object_shape,
                       object_size, object_cylinder, object_mesh, object_scale, object_apply,
                       object_add, object_remove, loc, location_name, location_label, location_center, location_capacity,
                       location_size, location_apply,
                       location_add, location_remove, region_size, region_apply, errors)

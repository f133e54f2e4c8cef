"""The static part of the 3D view, drawn from the scene file (thesis §6.2, Fig. 6.1).

Table, walls and seat as boxes; the regions as thin coloured squares or discs on the table top with
their labels; the objects as boxes, cylinders or meshes (their shapes) that the stream loop moves; a transform handle per object and per
region (shown in *drag mode*) so that a person can move them and the scene reacts.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import viser

from core.scene import Scene

REGION_THICKNESS = 0.002
FAST_MATERIAL = "toon3"
"""Material of every box and robot mesh by default. Software WebGL (SwiftShader) spends most of a
frame shading pixels: at 822x900 one frame of the studio scene took 53 ms with viser's ``standard``
(PBR) material and the ground grid, 47 ms with ``toon3``, 40 ms without the grid (median of
``gl.render`` + ``readPixels``). The PBR look and the grid stay one View toggle away.

Measured and not worth changing (same method): dropping one of the default lights or the hemisphere
light, opaque walls, and 25-30 instead of 40 pose updates per second (the page renders continuously
while updates arrive, so the rate of updates does not change the cost of a frame). Unlit materials
would save another ~10 ms but viser's boxes and meshes do not offer them; viser's own background
quad (~4 ms) and multisampling are not configurable from Python."""
RICH_MATERIAL = "standard"
LABEL_HEIGHT = 0.012
REGION_HANDLE_OFFSET = np.array([-0.065, 0.065, 0.0])
"""Where a region's drag handle sits relative to its centre: off the centre, where the object's
handle is, and inside both a square (side 0.2) and a disc (radius 0.1)."""


def rgb(colour: str) -> tuple[int, int, int]:
    """``"#rrggbb"`` to an RGB tuple (the scene loader has validated the format)."""
    return tuple(int(colour[i : i + 2], 16) for i in (1, 3, 5))  # type: ignore[return-value]


@dataclass
class SceneHandles:
    """Handles the stream loop and the drag callbacks need."""

    objects: dict[str, viser.SceneNodeHandle] = field(default_factory=dict)
    """Each object as a box, a cylinder or a mesh (:func:`add_object`)."""
    boxes: list[viser.BoxHandle] = field(default_factory=list)
    """Table, walls and seat (their material follows the detailed-look toggle)."""
    grid: viser.SceneNodeHandle | None = None
    object_labels: dict[str, viser.LabelHandle] = field(default_factory=dict)
    regions: dict[str, viser.SceneNodeHandle] = field(default_factory=dict)
    region_labels: dict[str, viser.LabelHandle] = field(default_factory=dict)
    """Each region's label (its text shows the fill of a region that holds several objects)."""
    object_gizmos: dict[str, viser.TransformControlsHandle] = field(default_factory=dict)
    region_gizmos: dict[str, viser.TransformControlsHandle] = field(default_factory=dict)


def region_top(scene: Scene) -> float:
    return scene.table_top + REGION_THICKNESS / 2


def configure_lighting(api: viser.SceneApi, rich: bool) -> None:
    """Rich: viser's environment map and shadows. Plain (default): two lights, no environment map,
    no shadows -- the environment map alone costs software WebGL (SwiftShader) most of its frame
    rate when the table fills the view (measured 1.5 fps rich vs 49 fps plain at 1280x720)."""
    api.configure_environment_map(hdri="warehouse" if rich else None, environment_intensity=1.0)
    api.configure_default_lights(True, cast_shadow=rich)


def set_detailed_look(handles: "SceneHandles", detailed: bool) -> None:
    """PBR materials and the ground grid (detailed) or toon materials and no grid (default, fast)."""
    material = RICH_MATERIAL if detailed else FAST_MATERIAL
    for box in [*handles.boxes, *handles.regions.values(), *handles.objects.values()]:
        if box.material != material:
            box.material = material
    if handles.grid is not None:
        handles.grid.visible = detailed


def add_static_scene(api: viser.SceneApi, scene: Scene) -> SceneHandles:
    """Add every scene-file element under ``/world``; return the handles of the movable ones."""
    api.set_up_direction("+z")
    configure_lighting(api, rich=False)
    api.add_light_hemisphere("/lights/hemisphere", sky_color=(255, 255, 255), ground_color=(120, 110, 100), intensity=1.2)
    handles = SceneHandles()
    handles.grid = api.add_grid("/world/grid", width=3.0, height=3.0, cell_size=0.1, position=(0.2, 0.0, scene.table_top - 0.25),
                                visible=False)
    m = FAST_MATERIAL
    if scene.table is not None:
        handles.boxes.append(api.add_box("/world/table", rgb(scene.table.colour), tuple(scene.table.size),
                                         position=tuple(scene.table.center), material=m))
    for wall in scene.walls:
        handles.boxes.append(api.add_box(f"/world/walls/{wall.name}", rgb(wall.colour), tuple(wall.size),
                                         position=tuple(wall.center), opacity=0.35, material=m))
    for part in scene.seat:
        handles.boxes.append(api.add_box(f"/world/seat/{part.name}", rgb(part.colour), tuple(part.size),
                                         position=tuple(part.center), material=m))

    for loc in scene.locations:
        if loc.center is None:
            continue
        handles.regions[loc.name] = add_region(api, scene, loc.name, loc.center, labels=handles.region_labels)
    placement = scene.initial_placement
    for obj in scene.objects:
        center = scene.location(placement[obj.name]).center
        z = scene.table_top + obj.height / 2
        pos = (0.0, 0.0, z) if center is None else (center[0], center[1], z)
        handles.objects[obj.name] = add_object(api, obj, pos, m)
        handles.object_labels[obj.name] = api.add_label(
            f"/world/objects/{obj.name}/label", obj.name, position=(0.0, 0.0, obj.height / 2 + 0.01), anchor="bottom-center",
            font_screen_scale=0.8,
        )
    return handles


def add_object(api: viser.SceneApi, obj, position, material: str = FAST_MATERIAL) -> viser.SceneNodeHandle:
    """Object ``obj`` drawn as what it is (issue 20): a box of its size, a cylinder, or its mesh
    (the triangles the simulation reads), its frame at the centre of its bounding box like MuJoCo's."""
    shape, name, colour = obj.geometry, f"/world/objects/{obj.name}", rgb(obj.colour)
    if shape.kind == "cylinder":
        return api.add_cylinder(name, radius=shape.radius, height=shape.height, color=colour, radial_segments=32,
                                position=position, material=material)
    if shape.kind == "mesh":
        return api.add_mesh_simple(name, shape.vertices.astype(np.float32), shape.faces.astype(np.uint32), color=colour,
                                   position=position, material=material, flat_shading=False)
    return api.add_box(name, colour, tuple(shape.size), position=position, material=material)


def region_label(scene: Scene, name: str, count: int) -> str:
    """A region's label: its name (and label), and its fill for a region that holds several
    objects ("box 2/3")."""
    loc = scene.location(name)
    text = name if name == loc.label else f"{name} ({loc.label})"
    return f"{text} {count}/{loc.capacity}" if loc.capacity > 1 else text


def add_region(api: viser.SceneApi, scene: Scene, name: str, center: np.ndarray,
               material: str = FAST_MATERIAL, labels: dict | None = None) -> viser.SceneNodeHandle:
    """A region as a thin square (side L) or disc (radius R) on the table (§6.3.1), with its label."""
    loc = scene.location(name)
    colour = rgb(loc.colour)
    pos = (float(center[0]), float(center[1]), region_top(scene))
    side, radius = scene.side_of(name), scene.radius_of(name)
    if scene.region_shape == "square":
        node = api.add_box(f"/world/regions/{name}", colour, (side, side, REGION_THICKNESS), position=pos,
                           material=material)
    else:
        node = api.add_cylinder(
            f"/world/regions/{name}", radius=radius, height=REGION_THICKNESS, color=colour, radial_segments=48,
            position=pos, material=material,
        )
    label = api.add_label(  # a child: it moves with the region
        f"/world/regions/{name}/label",
        region_label(scene, name, sum(1 for o in scene.objects if o.initial == name)),
        position=(0.0, -scene.region_size_of(name) / (2 if scene.region_shape == "square" else 1) - 0.005, LABEL_HEIGHT),
        anchor="top-center",
        font_screen_scale=0.8,
    )
    if labels is not None:
        labels[name] = label
    return node


def region_handle_position(scene: Scene, center: np.ndarray) -> np.ndarray:
    return np.array([center[0], center[1], region_top(scene) + 0.003]) + REGION_HANDLE_OFFSET


def add_gizmos(api: viser.SceneApi, scene: Scene, handles: SceneHandles, visible: bool = False) -> None:
    """Transform handles (translation in the table plane only) for every object and region."""
    for loc in scene.locations:
        if loc.center is None:
            continue
        handles.region_gizmos[loc.name] = api.add_transform_controls(
            f"/gizmos/regions/{loc.name}",
            scale=0.09,
            active_axes=(True, True, False),
            disable_rotations=True,
            position=tuple(region_handle_position(scene, loc.center)),
            visible=visible,
            depth_test=False,
        )
    for name, box in handles.objects.items():
        handles.object_gizmos[name] = api.add_transform_controls(
            f"/gizmos/objects/{name}",
            scale=0.1,
            active_axes=(True, True, False),
            disable_rotations=True,
            position=tuple(box.position),
            visible=visible,
            depth_test=False,
        )


OUT_OF_REACH = (220, 30, 30)


def add_reach_mark(api: viser.SceneApi, scene: Scene, name: str, center: np.ndarray) -> list:
    """A translucent red plate over a region the arm cannot serve, with "✕ out of reach" over it
    (the label is a child of the plate: removing the plate removes both)."""
    size = 2 * scene.region_size_of(name) if scene.region_shape == "circle" else scene.region_size_of(name)
    pos = (float(center[0]), float(center[1]), region_top(scene) + 0.003)
    plate = api.add_box(f"/world/reach/{name}", OUT_OF_REACH, (size + 0.03, size + 0.03, 0.004), position=pos, opacity=0.6,
                        material=FAST_MATERIAL)
    label = api.add_label(f"/world/reach/{name}/label", f"✕ {name}: out of reach", position=(0.0, 0.0, 0.03),
                          anchor="bottom-center", font_screen_scale=0.9)
    return [plate, label]


def remove_scene(handles: SceneHandles) -> None:
    """Take every element :func:`add_static_scene` and :func:`add_gizmos` added off the page."""
    for h in [*handles.boxes, *handles.regions.values(), *handles.objects.values(),  # labels go with their parents
              *handles.object_gizmos.values(), *handles.region_gizmos.values()]:
        h.remove()
    if handles.grid is not None:
        handles.grid.remove()

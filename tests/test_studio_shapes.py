"""Object shapes in the studio (issue 20): each shape drawn as what it is (a viser box, cylinder or
mesh of the object's size), and the Scene tab's shape, size and mesh fields edited like every edit:
validated by the scene loader, a refused one says why at its field and changes nothing."""

from __future__ import annotations

import copy
import tomllib

import numpy as np
import pytest
import viser
from test_studio_app import server, studio  # noqa: F401 - fixtures

from core.planning import scene_from_dict
from core.scene.writer import meaning
from studio.editor import SHAPE_KEYS, EditRefused, SceneDraft
from studio.editor_panel import CUBE


@pytest.fixture
def draft(scene):
    return SceneDraft(scene.data)


def test_shape_edits_give_each_kind_and_back_to_the_cube(draft):
    draft.set_object("meat", shape={"shape": "cylinder", "radius": 0.03, "height": 0.15})
    g = draft.scene.object("meat").geometry
    assert g.kind == "cylinder" and g.radius == 0.03 and g.height == 0.15
    draft.set_object("meat", shape={"shape": "box", "size": [0.09, 0.05, 0.07]})
    assert draft.scene.object("meat").geometry.size == (0.09, 0.05, 0.07)
    assert "radius" not in draft.data["objects"]["meat"]  # the cylinder's keys went with it
    draft.set_object("meat", shape={"mesh": "meshes/mug.stl", "scale": 0.9})
    g = draft.scene.object("meat").geometry
    assert g.kind == "mesh" and g.scale == 0.9 and g.height == pytest.approx(0.095 * 0.9)
    draft.set_object("meat", shape={})
    assert draft.scene.object("meat").shape is None and set(draft.data["objects"]["meat"]) == {"at", "colour"}


@pytest.mark.parametrize(
    "shape, words",
    [
        ({"shape": "box", "size": [0.15, 0.12, 0.08]}, "too wide for the gripper"),
        ({"shape": "box", "size": [0.06, 0.06, 0.02]}, "too flat for the gripper"),
        ({"shape": "cylinder", "radius": 0.06, "height": 0.1}, "too wide"),
        ({"shape": "cylinder", "radius": -0.02, "height": 0.1}, "positive"),
        ({"shape": "sphere", "radius": 0.03}, "must be one of box, cylinder, mesh"),
        ({"mesh": "meshes/nowhere.stl"}, "no mesh file 'meshes/nowhere.stl'"),
        ({"mesh": "../../../../etc/hostname"}, "no mesh file"),  # only files under scenes/
        ({"mesh": "assistive.toml"}, "cannot read 'assistive.toml' as a mesh"),
    ],
)
def test_a_refused_shape_edit_says_why_at_a_shape_field_and_changes_nothing(draft, shape, words):
    before = copy.deepcopy(draft.data)
    with pytest.raises(EditRefused) as e:
        draft.set_object("meat", shape=shape)
    assert e.value.field in {f"object.{k}" for k in SHAPE_KEYS}  # shown beside the object's shape fields
    assert words in str(e.value) and "meat" in str(e.value)
    assert draft.data == before


def _node_kinds(studio):
    return {n: type(h) for n, h in studio.handles.objects.items()}


def test_the_page_draws_each_shape_and_its_fields_edit_it(studio):
    ui, edits = studio.editor, studio.edits
    assert set(_node_kinds(studio).values()) == {viser.BoxHandle}  # the thesis's cubes
    ui.object.value = "meat"
    ui.show_object(studio.scene, edits._placement())
    assert ui.object_shape.value == CUBE
    ui.object_shape.value, ui.object_cylinder.value = "cylinder", (0.035, 0.16)
    edits._edit(edits.apply_object)
    assert studio.scene.object("meat").geometry.kind == "cylinder"
    h = studio.handles.objects["meat"]
    assert isinstance(h, viser.CylinderHandle) and h.radius == pytest.approx(0.035) and h.height == pytest.approx(0.16)
    assert h.position[2] == pytest.approx(studio.scene.table_top + 0.08)  # its centre half its height over the table
    ui.object.value = "salad"
    ui.object_shape.value, ui.object_mesh.value, ui.object_scale.value = "mesh", "meshes/mug.stl", 1.0
    edits._edit(edits.apply_object)
    h = studio.handles.objects["salad"]
    assert isinstance(h, viser.MeshHandle)
    assert np.allclose(np.ptp(h.vertices, axis=0), studio.scene.object("salad").geometry.size, atol=1e-6)
    # a refused size is said at the shape field; the scene keeps the mesh
    ui.object_shape.value, ui.object_size.value = "box", (0.12, 0.11, 0.1)
    edits._edit(edits.apply_object)
    assert 'data-field="object.shape"' in ui.errors["object"].content and "too wide" in ui.errors["object"].content
    assert studio.scene.object("salad").geometry.kind == "mesh"
    # the fields show the object chosen, and Save writes the shapes back
    ui.object.value = "meat"
    ui.show_object(studio.scene, edits._placement())
    assert ui.object_shape.value == "cylinder" and tuple(ui.object_cylinder.value) == (0.035, 0.16)
    sent = []
    studio.server.send_file_download = lambda name, content, **kw: sent.append((name, content))
    edits.save(None)
    data = tomllib.loads(sent[0][1].decode())
    assert data["objects"]["meat"] | {} == {"at": "prep", "colour": "#d62728", "shape": "cylinder", "radius": 0.035, "height": 0.16}
    assert data["objects"]["salad"]["mesh"] == "meshes/mug.stl"
    assert meaning(scene_from_dict(data))["objects"] == meaning(studio.scene)["objects"]

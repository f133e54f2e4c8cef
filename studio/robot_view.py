"""The scene's arm drawn from its URDF meshes, placed by ``core.robots.Arm.link_placements(q)``.

A small loader instead of ``viser.extras.ViserUrdf`` (which needs yourdfpy): the URDF's ``<visual>``
elements name a mesh per link inside example-robot-data; a COLLADA one (the Jaco's, the Panda's)
``core.sim.meshes`` has converted once to ``.obj`` in a cache, which trimesh reads quickly, others are
read where they are. Each link is one scene frame whose pose the stream loop sets. Any described arm
(issue 21): the URDF is its description's.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np
import trimesh
import viser
import viser.transforms as vtf

from core.robots import Arm
from core.sim.meshes import converted_meshes

ROBOT_COLOUR = (60, 64, 72)
RING_COLOUR = (170, 170, 178)


@dataclass(frozen=True)
class LinkVisual:
    """One ``<visual>`` of a link: the mesh file stem, its placement in the link frame and the file
    to read (``.obj``: a COLLADA mesh converted in the cache)."""

    link: str
    mesh: str
    origin: np.ndarray
    file: str = ""


def _origin(el: ET.Element | None) -> np.ndarray:
    T = np.eye(4)
    if el is None:
        return T
    xyz = [float(v) for v in el.get("xyz", "0 0 0").split()]
    rpy = [float(v) for v in el.get("rpy", "0 0 0").split()]
    T[:3, :3] = vtf.SO3.from_rpy_radians(*rpy).as_matrix()
    T[:3, 3] = xyz
    return T


PACKAGE = "package://example-robot-data/robots/"


def mesh_file(urdf: Path, filename: str) -> str:
    """The file to read for a URDF mesh ``filename`` (``package://example-robot-data/robots/...`` or
    relative to the URDF): a ``.dae`` as its converted ``.obj``."""
    if filename.startswith(PACKAGE):  # example-robot-data's robots/ folder: the URDF's ancestor that holds it
        relative = filename[len(PACKAGE):]
        path = next((p / relative for p in urdf.parents if (p / relative).is_file()), urdf.parent / relative)
    else:
        path = urdf.parent / filename
    if path.suffix.lower() == ".dae":
        path = converted_meshes(path.parent) / f"{path.stem}.obj"
    return str(path)


def urdf_visuals(urdf: Path) -> tuple[LinkVisual, ...]:
    """Every mesh visual of the URDF (primitives are skipped: the described arms have none)."""
    root = ET.parse(urdf).getroot()
    out = []
    for link in root.iter("link"):
        for vis in link.findall("visual"):
            mesh = vis.find("geometry/mesh")
            if mesh is None:
                continue
            name = mesh.get("filename", "")
            out.append(LinkVisual(link.get("name"), Path(name).stem, _origin(vis.find("origin")), mesh_file(urdf, name)))
    return tuple(out)


MESH_CELL = 0.010
"""Vertex-clustering cell (m) for the viewer's copy of the meshes. The URDF meshes have ~110k
triangles; software WebGL (SwiftShader) renders the moving arm at about 14 fps with them clustered at
6 mm (15k triangles) and 24 fps at 12 mm (5.5k); at 10 mm (7.7k) the links keep their shape."""


def decimate(vertices: np.ndarray, faces: np.ndarray, cell: float) -> tuple[np.ndarray, np.ndarray]:
    """Vertex clustering: merge the vertices in each ``cell``-sized grid cube into their mean, then
    drop the faces that collapsed and the duplicates (orientation of the kept faces unchanged)."""
    key = np.floor(vertices / cell).astype(np.int64)
    _, cluster = np.unique(key, axis=0, return_inverse=True)
    cluster = cluster.reshape(-1)
    n = int(cluster.max()) + 1
    merged = np.zeros((n, 3))
    np.add.at(merged, cluster, vertices)
    merged /= np.bincount(cluster, minlength=n)[:, None]
    f = cluster[faces]
    f = f[(f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])]
    _, first = np.unique(np.sort(f, axis=1), axis=0, return_index=True)
    return merged, f[np.sort(first)]


@cache
def load_mesh(stem: str, cell: float = MESH_CELL) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and faces of the mesh ``stem`` (a file path, or the stem of a converted Jaco mesh),
    clustered to ``cell`` (cached per process)."""
    path = Path(stem) if Path(stem).suffix else converted_meshes() / f"{stem}.obj"
    mesh = trimesh.load(path, force="mesh")
    v, f = np.asarray(mesh.vertices, dtype=float), np.asarray(mesh.faces, dtype=np.int64)
    if cell > 0:
        v, f = decimate(v, f, cell)
    return v.astype(np.float32), f.astype(np.uint32)


def pose_of(T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(wxyz, position) of a 4x4 homogeneous transform."""
    return vtf.SO3.from_matrix(T[:3, :3]).wxyz, T[:3, 3]


class RobotView:
    """The robot in the viewer: one frame per link, meshes as its children."""

    def __init__(self, api: viser.SceneApi, robot: Arm, root: str = "/robot", material: str = "toon3",
                 colour: tuple[int, int, int] | None = None, opacity: float | None = None):
        """``colour`` and ``opacity`` draw every link alike (the replay's translucent ghost arm)."""
        self.robot = robot
        self.root = root
        self.frames: dict[str, viser.FrameHandle] = {}
        self.meshes: list[viser.MeshHandle] = []
        visuals = urdf_visuals(robot.urdf_path)
        placements = robot.link_placements(robot.home if robot.home is not None else np.zeros(robot.dof))
        for link in dict.fromkeys(v.link for v in visuals):
            if link not in placements:
                continue
            wxyz, pos = pose_of(placements[link])
            self.frames[link] = api.add_frame(f"{root}/{link}", show_axes=False, wxyz=wxyz, position=pos)
        for i, v in enumerate(visuals):
            if v.link not in self.frames:
                continue
            verts, faces = load_mesh(v.file or v.mesh)
            wxyz, pos = pose_of(v.origin)
            self.meshes.append(api.add_mesh_simple(
                f"{root}/{v.link}/mesh{i}",
                verts,
                faces,
                color=colour or (RING_COLOUR if v.mesh.startswith("ring") else ROBOT_COLOUR),
                opacity=opacity,
                wxyz=wxyz,
                position=pos,
                cast_shadow=False,
                receive_shadow=False,
                material=material,
            ))

    def remove(self) -> None:
        """Take the robot off the page."""
        for frame in self.frames.values():
            frame.remove()
        self.frames.clear()
        self.meshes.clear()

    def set_material(self, material: str) -> None:
        """``standard`` (PBR) or ``toon3`` (cheaper to shade in software WebGL) for every link mesh."""
        for mesh in self.meshes:
            if mesh.material != material:
                mesh.material = material

    def set_links(self, links: dict[str, tuple[np.ndarray, np.ndarray]], q: np.ndarray) -> None:
        """Place the link frames at simulated body poses (position, wxyz), fingers included; links the
        simulation merged away are placed by forward kinematics at ``q``."""
        kinematic = None
        for link, frame in self.frames.items():
            pose = links.get(link)
            if pose is None:
                kinematic = kinematic if kinematic is not None else self.robot.link_placements(q)
                pose = pose_of(kinematic[link])[::-1]
            frame.position = pose[0]
            frame.wxyz = pose[1]

    def update(self, q: np.ndarray) -> None:
        """Move every link frame to its placement at joint angles ``q``."""
        placements = self.robot.link_placements(q)
        for link, frame in self.frames.items():
            wxyz, pos = pose_of(placements[link])
            frame.wxyz = wxyz
            frame.position = pos

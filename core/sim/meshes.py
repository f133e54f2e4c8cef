"""Mesh cache: the robot's COLLADA (``.dae``) meshes converted once to ``.obj`` for MuJoCo.

MuJoCo cannot read COLLADA, so each ``.dae`` of the example-robot-data package is loaded with
trimesh and written as a Wavefront ``.obj`` into a cache directory *outside* the repository
(``$TASKRELAX_CACHE``, else ``$XDG_CACHE_HOME/taskrelax``, else ``~/.cache/taskrelax``). The cache
key is a digest of the source files' bytes, so a new package version converts again; nothing is
ever written next to the sources or into the repository.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path

import trimesh

from core.robots import RobotModelError, find_urdf

CONVERTER_VERSION = "1"
"""Bump to invalidate every cached conversion."""


class MeshError(RuntimeError):
    """The robot description or its meshes cannot be found or converted."""


def robot_urdf() -> Path:
    """Path of ``kinova_description/robots/kinova.urdf`` inside the installed example-robot-data."""
    try:
        return find_urdf()
    except RobotModelError as exc:
        raise MeshError(str(exc)) from None


def cache_root() -> Path:
    """The taskrelax cache directory (created on demand)."""
    if os.environ.get("TASKRELAX_CACHE"):
        return Path(os.environ["TASKRELAX_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "taskrelax"


def _digest(sources: list[Path]) -> str:
    h = hashlib.sha256(CONVERTER_VERSION.encode())
    for src in sources:
        h.update(src.name.encode())
        h.update(src.read_bytes())
    return h.hexdigest()[:16]


def _write_atomic(path: Path, text: str) -> None:
    """Write ``text`` so that a concurrent reader never sees a partial file."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    with os.fdopen(fd, "w") as f:
        f.write(text)
    os.chmod(tmp, 0o644)
    os.replace(tmp, path)


def convert_mesh(src: Path, dst: Path) -> Path:
    """Convert one mesh file (anything trimesh reads) into a single-object ``.obj`` at ``dst``."""
    try:
        mesh = trimesh.load(src, force="mesh")
    except Exception as exc:  # trimesh raises many types for unreadable files
        raise MeshError(f"cannot read mesh {src}: {exc}") from exc
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise MeshError(f"mesh {src} has no triangles")
    text = trimesh.exchange.obj.export_obj(mesh, include_normals=False, include_color=False, include_texture=False)
    _write_atomic(dst, text)
    return dst


def converted_meshes(mesh_dir: Path | None = None) -> Path:
    """Directory holding one ``<stem>.obj`` per ``.dae`` of ``mesh_dir`` (the Jaco's by default).

    Converts on first use only; later calls return the cached directory at once.
    """
    mesh_dir = Path(mesh_dir) if mesh_dir is not None else robot_urdf().parent.parent / "meshes"
    sources = sorted(mesh_dir.glob("*.dae"))
    if not sources:
        raise MeshError(f"no .dae meshes in {mesh_dir}")
    out = cache_root() / "meshes" / _digest(sources)
    done = out / ".complete"
    if done.exists():
        return out
    out.mkdir(parents=True, exist_ok=True)
    for src in sources:
        convert_mesh(src, out / f"{src.stem}.obj")
    _write_atomic(done, "\n".join(s.name for s in sources))
    return out

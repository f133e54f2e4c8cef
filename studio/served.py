"""The folders a page may open files from: a path typed in the page is confined to them.

A browser can send any text; the studio opens only files under the folders it serves (DEVELOPERS.md):
the scenes folder, the ``--scene`` file's folder, the ``--replay`` file's folder, the ``--campaign``
directory and the folder uploads are written to. :meth:`ServedFolders.resolve` turns a page's path
(relative to the first folder that holds it, or absolute) into a real path inside one of them, after
following symbolic links and ``..``, or refuses it with a message that names the served folders.
"""

from __future__ import annotations

import tempfile
from pathlib import Path


class NotServed(ValueError):
    """A path outside every served folder, or one that does not exist; ``str()`` says which folders are served."""


class ServedFolders:
    """The roots a page's path must lie under (see the module docstring)."""

    def __init__(self, *roots: str | Path | None):
        self.roots: list[Path] = []
        for r in roots:
            if r is not None:
                self.add(r)
        self._uploads: Path | None = None

    def add(self, root: str | Path) -> Path:
        p = Path(root).expanduser().resolve()
        if p.is_file():
            p = p.parent
        if p not in self.roots:
            self.roots.append(p)
        return p

    @property
    def uploads(self) -> Path:
        """Where files uploaded through the page are written (a served folder of their own)."""
        if self._uploads is None:
            self._uploads = self.add(tempfile.mkdtemp(prefix="taskrelax-uploads-"))
        return self._uploads

    def describe(self) -> str:
        return ", ".join(str(r) for r in self.roots) or "none"

    def resolve(self, text: str, want: str = "file") -> Path:
        """The served path ``text`` names (``want``: ``file``, ``dir`` or ``any``); raises :class:`NotServed`."""
        if not isinstance(text, str) or not text.strip():
            raise NotServed("give a path: a trace file (.jsonl, .npz) or a campaign directory")
        if "\x00" in text:
            raise NotServed("the path holds a NUL character")
        raw = Path(text.strip()).expanduser()
        candidates = [raw] if raw.is_absolute() else [root / raw for root in self.roots]
        for c in candidates:
            try:
                real = c.resolve()
            except (OSError, RuntimeError):
                continue
            if not any(real == root or real.is_relative_to(root) for root in self.roots):
                continue
            if not real.exists():
                continue
            if want == "file" and not real.is_file():
                continue
            if want == "dir" and not real.is_dir():
                continue
            return real
        inside = raw.is_absolute() and any(raw.resolve().is_relative_to(r) for r in self.roots)
        if raw.is_absolute() and not inside:
            raise NotServed(f"{text.strip()!r} is outside the folders this studio serves ({self.describe()}); "
                            "start it with --replay PATH or --campaign DIR there, or upload the file")
        raise NotServed(f"no {'file' if want == 'file' else 'directory' if want == 'dir' else 'file or directory'} "
                        f"{text.strip()!r} in the folders this studio serves ({self.describe()})")

    def save_upload(self, name: str, content: bytes) -> Path:
        """Write an uploaded file into :attr:`uploads` under a safe name; returns its path."""
        stem = "".join(ch if ch.isalnum() or ch in "-_." else "-" for ch in Path(name or "upload").name).lstrip(".") or "upload"
        path = self.uploads / stem
        path.write_bytes(content)
        return path

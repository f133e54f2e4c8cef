"""The reach verdicts of :mod:`studio.reach` shown in the 3D view: a red plate with "✕ out of
reach" over every region the arm cannot serve, kept in step with edits, drags and region shapes."""

from __future__ import annotations

import numpy as np
import viser

from core.robots import Arm
from core.scene import Scene
from studio.reach import Reach, reach_of
from studio.scene_view import add_reach_mark


class ReachView:
    def __init__(self, api: viser.SceneApi):
        self.api = api
        self.verdicts: dict[str, Reach] = {}
        self.marks: dict[str, viser.SceneNodeHandle] = {}

    def update(self, scene: Scene, robot: Arm, centres: dict[str, np.ndarray], only: str | None = None) -> None:
        """Decide again for ``only`` (a location just moved) or for every location."""
        names = [only] if only is not None else list(centres)
        for name in names:
            self.verdicts[name] = reach_of(scene, robot, name, centres[name])
        for name in [n for n in self.verdicts if n not in centres]:
            del self.verdicts[name]
        for name in [n for n in self.marks if only is None or n == only]:
            self.marks.pop(name).remove()  # the plate; its label is a child
        for name in names:
            if not self.verdicts[name].ok:
                self.marks[name] = add_reach_mark(self.api, scene, name, centres[name])[0]

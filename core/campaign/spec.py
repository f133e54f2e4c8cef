"""What fixes a campaign and each of its runs.

A :class:`CampaignSpec` is plain, picklable data (it travels to worker processes and Ray nodes): the
base scene as TOML text (so a cluster node needs no scene file), the campaign seed and the options of
the variants and tasks. :meth:`CampaignSpec.setup` turns a run index into the varied scene, the
variant and the formula; it depends on nothing but (spec, index), which is what makes a run the
same in any process, engine or rerun.
"""

from __future__ import annotations

import tomllib
from dataclasses import asdict, dataclass, field
from functools import lru_cache

import numpy as np

from core.campaign.tasks import RandomTasks, random_task
from core.campaign.variants import Variant, draw_variant
from core.params import ControllerParams
from core.scene import Scene, scene_from_dict

VARIANT_STREAM, TASK_STREAM = 0, 1
"""Independent random streams of a run (so a task never shifts when the variant rules change)."""


@lru_cache(maxsize=4)
def _base_scene(text: str, source: str) -> Scene:
    return scene_from_dict(tomllib.loads(text), source=source)


@dataclass(frozen=True)
class RunSetup:
    """One run before it executes: its varied scene, the variant and the task."""

    index: int
    scene: Scene
    variant: Variant
    formula: str
    wanted_transfers: int | None


@dataclass(frozen=True)
class CampaignSpec:
    """Everything that determines the rows of a campaign (not how or where it runs)."""

    scene_text: str
    scene_source: str
    seed: int
    jitter: float = 0.04
    shuffle: bool = False
    shapes: tuple[str, ...] = ("square",)
    tasks: tuple[str, ...] | None = None
    random: RandomTasks | None = None
    time_budget: float = 10.0
    action_time_limit: float = 30.0
    relax: str = ControllerParams.relax
    crash: tuple[int, str] | None = field(default=None, compare=False)
    """Fault injection for tests: (index, "exit" | "raise") makes that run kill or fail its worker."""

    @property
    def base_scene(self) -> Scene:
        return _base_scene(self.scene_text, self.scene_source)

    def rngs(self, index: int) -> tuple[np.random.Generator, np.random.Generator]:
        """The variant and task generators of run ``index``, seeded by (seed, index)."""
        children = np.random.SeedSequence([self.seed, index]).spawn(2)
        return np.random.default_rng(children[VARIANT_STREAM]), np.random.default_rng(children[TASK_STREAM])

    def setup(self, index: int) -> RunSetup:
        """The varied scene, variant and formula of run ``index`` (deterministic)."""
        base = self.base_scene
        variant_rng, task_rng = self.rngs(index)
        variant = draw_variant(base, variant_rng, self.jitter, self.shuffle, self.shapes)
        scene = variant.apply(base)
        if self.tasks is not None:
            return RunSetup(index, scene, variant, self.tasks[index % len(self.tasks)], None)
        formula, wanted = random_task(scene, task_rng, self.random)
        return RunSetup(index, scene, variant, formula, wanted)

    def identity(self) -> dict:
        """The options that must match for a rerun to resume (``campaign.json``)."""
        d = asdict(self)
        d.pop("crash")
        d["scene_text"] = self.scene_text
        d["shapes"] = list(self.shapes)
        d["tasks"] = None if self.tasks is None else list(self.tasks)
        return d

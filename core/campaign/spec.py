"""What fixes a campaign and each of its runs.

A :class:`CampaignSpec` is plain, picklable data (it travels to worker processes and Ray nodes): the
base scene as TOML text (so a cluster node needs no scene file), the campaign seed and the options of
the variants and tasks. :meth:`CampaignSpec.setup` turns a run index into the varied scene, the
variant and the formula; it depends on nothing but (spec, index), which is what makes a run the
same in any process, engine or rerun.
"""

from __future__ import annotations

import tomllib
from collections import Counter
from dataclasses import asdict, dataclass, field
from functools import lru_cache

import numpy as np

from core.campaign.generate import generate_scene
from core.campaign.tasks import RandomTasks, drawn_transfers, random_task
from core.campaign.variants import Variant, draw_variant
from core.control.params import ControllerParams
from core.execution.taskloop import Disturbance
from core.planning import scene_from_dict
from core.robots.fit import fit_scene
from core.scene import Scene
from core.scene.packing import random_point

VARIANT_STREAM, TASK_STREAM, DISTURB_STREAM = 0, 1, 2
"""Independent random streams of a run (so a task never shifts when the variant rules change)."""
DISTURB_WINDOW = (1.0, 20.0)
"""Simulated seconds within which a drawn disturbance happens (uniformly)."""


@lru_cache(maxsize=4)
def _base_scene(text: str, source: str, robot: str | None = None) -> Scene:
    scene = scene_from_dict(tomllib.loads(text), source=source)
    return scene if robot is None else fit_scene(scene, robot)  # --robot NAME: the arm swapped, its home by IK


@dataclass(frozen=True)
class RunSetup:
    """One run before it executes: its varied scene, the variant and the task."""

    index: int
    scene: Scene
    variant: Variant
    formula: str
    wanted_transfers: int | None
    disturbances: tuple[Disturbance, ...] = ()


@dataclass(frozen=True)
class CampaignSpec:
    """Everything that determines the rows of a campaign (not how or where it runs)."""

    scene_text: str
    scene_source: str
    seed: int
    jitter: float = 0.04
    shuffle: bool = False
    shapes: tuple[str, ...] = ("square",)
    object_kinds: tuple[str, ...] | None = None
    """Object shapes drawn per run (``--shapes``, :mod:`core.campaign.shapes`); None: the scene file's."""
    tasks: tuple[str, ...] | None = None
    random: RandomTasks | None = None
    time_budget: float = 10.0
    action_time_limit: float = 30.0
    relax: str = ControllerParams.relax
    robot: str | None = None
    """The arm serving the scene (``--robot NAME``); None: the scene file's own."""
    disturb_rate: float = 0.0
    """Mean number of disturbances (a person moving an object, :class:`core.execution.taskloop.Disturbance`) per run."""
    generate: bool = False
    """Each run draws its own scene on the base scene's robot and table (:mod:`core.campaign.generate`)."""
    layout: str = "centres"
    """Where objects start (:data:`core.campaign.variants.LAYOUTS`); ``random`` also sets disturbed
    objects down at random spots inside a region, shared or not."""
    crash: tuple[int, str] | None = field(default=None, compare=False)
    """Fault injection for tests: (index, "exit" | "raise") makes that run kill or fail its worker."""

    @property
    def base_scene(self) -> Scene:
        return _base_scene(self.scene_text, self.scene_source, self.robot)

    def rngs(self, index: int) -> tuple[np.random.Generator, ...]:
        """The variant, task and disturbance generators of run ``index``, seeded by (seed, index)."""
        return tuple(np.random.default_rng(c) for c in np.random.SeedSequence([self.seed, index]).spawn(3))

    def disturbances(self, scene: Scene, rng: np.random.Generator) -> tuple[Disturbance, ...]:
        """Poisson(``disturb_rate``) people, each moving a random object at a uniform time of
        :data:`DISTURB_WINDOW` to a location that no object starts at (its centre); with the random
        layout to a random spot inside a region that starts with fewer objects than its capacity
        (:func:`core.scene.packing.random_point` in its relaxed target: anywhere the footprint stays in)."""
        count = Counter(scene.initial_placement.values())
        spread = self.layout == "random"
        free = [loc.name for loc in scene.locations if count[loc.name] < (loc.capacity if spread else 1)]
        if self.disturb_rate <= 0 or not free:
            return ()
        out = []
        for _ in range(int(rng.poisson(self.disturb_rate))):
            t = float(rng.uniform(*DISTURB_WINDOW))
            obj = scene.object_names[int(rng.integers(len(scene.object_names)))]
            loc = free[int(rng.integers(len(free)))]
            where = loc
            if spread:
                size = scene.target_side_of(loc) if scene.region_shape == "square" else scene.target_radius_of(loc)
                xy = random_point(scene.region_shape, scene.location(loc).center, size, rng)
                where = (round(float(xy[0]), 4), round(float(xy[1]), 4))
            out.append(Disturbance(round(t, 3), obj, where))
        return tuple(sorted(out, key=lambda d: d.time))

    def expected_transfers(self, index: int) -> int:
        """How many transfers run ``index``'s task asks for, without drawing the task (the first number
        its task stream draws, :func:`core.campaign.tasks.random_task`); 1 for a tasks-file line. Run
        length grows with it, so the engines start the long runs first (fewer idle workers at the end)."""
        if self.tasks is not None or self.random is None:
            return 1
        return drawn_transfers(self.rngs(index)[TASK_STREAM], self.random)

    def setup(self, index: int) -> RunSetup:
        """The varied scene, variant and formula of run ``index`` (deterministic)."""
        base = self.base_scene
        variant_rng, task_rng, disturb_rng = self.rngs(index)
        if self.generate:
            base = generate_scene(base.data, variant_rng)
            if self.robot is not None:  # drawn on the file's [robot]: the swapped arm serves it
                base = fit_scene(base, self.robot)
        variant = draw_variant(base, variant_rng, self.jitter, self.shuffle, self.shapes, self.layout, self.object_kinds)
        scene = variant.apply(base)
        people = self.disturbances(scene, disturb_rng)
        if self.tasks is not None:
            return RunSetup(index, scene, variant, self.tasks[index % len(self.tasks)], None, people)
        formula, wanted = random_task(scene, task_rng, self.random)
        return RunSetup(index, scene, variant, formula, wanted, people)

    def identity(self) -> dict:
        """The options that must match for a rerun to resume (``campaign.json``)."""
        d = asdict(self)
        d.pop("crash")
        if d["robot"] is None:  # the scene's own arm: campaign directories from before --robot resume
            d.pop("robot")
        d["scene_text"] = self.scene_text
        d["shapes"] = list(self.shapes)
        if self.object_kinds is None:  # campaigns without --shapes resume as before
            d.pop("object_kinds")
        else:
            d["object_kinds"] = list(self.object_kinds)
        d["tasks"] = None if self.tasks is None else list(self.tasks)
        return d

"""The shape rows of ``python -m core.bench execution`` (issue 20): one transfer per object shape.

The assistive scene's meat given a shape (the rows of :data:`SHAPES`: the thesis's cube, a box, a
tall cylinder, the shipped mug mesh) carried from prep into the free person spot, ``F(meat.pers)``,
in closed loop in MuJoCo, per region shape: simulated seconds, wall seconds of the execution loop
and their ratio, the least signed distance of any constraint, and the object's tilt at the end read
from MuJoCo. The thesis rows of :mod:`core.bench.execution` do not depend on these (the cube row
here is the same transfer as a cube, for the ratio).
"""

from __future__ import annotations

import math
import statistics
import time
import tomllib

from core.control.controller import MotionController
from core.control.params import ControllerParams
from core.execution.executor import Executor, region_of, tilt
from core.planning import scene_from_dict
from core.planning.planner import plan_task
from core.scene import SCENES_DIR
from core.sim import SimWorld

SHAPES = {
    "cube": {},
    "box": {"shape": "box", "size": [0.10, 0.06, 0.07]},
    "cylinder": {"shape": "cylinder", "radius": 0.03, "height": 0.18},
    "mesh": {"mesh": "meshes/mug.stl"},
}
TASK = "F(meat.pers)"


def shaped_scene(shape: str, regions: str):
    """The assistive scene with the meat as ``shape`` (a key of :data:`SHAPES`)."""
    path = SCENES_DIR / "assistive.toml"
    data = tomllib.loads(path.read_text())
    data["objects"]["meat"].update(SHAPES[shape])
    return scene_from_dict(data, source=str(path)).with_regions(regions)


def measure_shape(shape: str, regions: str = "square", runs: int = 3, record: bool = True,
                  relax: str = ControllerParams.relax) -> dict:
    """:data:`TASK` with the meat as ``shape``, ``runs`` times: medians, the worst constraint distance,
    where the meat ended and its tilt (from MuJoCo)."""
    scene = shaped_scene(shape, regions)
    result = plan_task(scene, TASK)
    if result.plan is None:
        raise RuntimeError(f"{TASK} with a {shape} has no plan: {result.reason}")
    world = SimWorld(scene)
    sims, walls, worst = [], [], []
    for _ in range(runs):
        world.reset()
        ctrl = MotionController(scene, params=ControllerParams(relax=relax))
        ex = Executor(scene, result.plan.actions, world=world, controller=ctrl, record=record)
        t0 = time.perf_counter()
        res = ex.run()
        walls.append(time.perf_counter() - t0)
        sims.append(res.sim_seconds)
        if not res.executed:
            raise RuntimeError(f"{TASK} with a {shape} ({regions}, relax {relax}) did not run to the end: {res.failure}")
        worst.append(min(res.min_signed_distance.values(), default=math.nan))  # nan without a trace
    sim, wall = statistics.median(sims), statistics.median(walls)
    return {
        "shape": shape,
        "object": scene.object("meat").geometry.describe(),
        "regions": regions,
        "relax": relax,
        "runs": runs,
        "sim_seconds": sim,
        "wall_seconds": wall,
        "realtime_factor": sim / wall,
        "min_signed_distance": min(worst),
        "location": region_of(scene, world, "meat"),
        "tilt_deg": float(tilt(world.object_rotation("meat"))) * 180.0 / math.pi,
    }


def shape_rows(regions, runs: int = 3, record: bool = True) -> list[dict]:
    return [measure_shape(s, r, runs, record) for s in SHAPES for r in regions]


def print_rows(rows: list[dict], runs: int) -> None:
    print(f"one transfer per object shape, {TASK} (median of {runs} runs; the least constraint distance over them)")
    print(f"{'shape':10s}{'regions':9s}{'sim s':>8s}{'x real time':>13s}{'min dist mm':>13s}{'tilt deg':>10s}  ends in   object")
    for r in rows:
        print(f"{r['shape']:10s}{r['regions']:9s}{r['sim_seconds']:8.2f}{r['realtime_factor']:12.1f}x{1000 * r['min_signed_distance']:13.2f}"
              f"{r['tilt_deg']:10.2f}  {str(r['location']):9s}{r['object']}")

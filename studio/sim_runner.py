"""The studio's runner: the task loop (``core.execution.taskloop.TaskLoop``, an ``Executor`` that observes and
replans) on a fresh MuJoCo world, seen by the viewer. Dragging an object during a run is a person
moving it: the loop observes the change and replans; :meth:`ExecutorRunner.news` hands the page
what happened.

The executor is steppable (one 5 ms control period per :meth:`Executor.step`, thesis §3.5, Fig. 3.5,
Table 4.1), so :class:`studio.execution.LiveRun` can pace it, pause it and run single actions. This
module only builds it where the studio has the objects and regions (dragged or not) and turns its
state into a :class:`studio.execution.Snapshot` for the stream loop.
"""

from __future__ import annotations

import numpy as np

from core.control.controller import MotionController
from core.control.params import ControllerParams
from core.execution.executor import Executor, cone_angle
from core.execution.standing_loop import StandingLoop
from core.execution.taskloop import TaskLoop
from core.scene import Scene
from core.sim.world import SimWorld
from studio.execution import Snapshot

UPRIGHT = np.array([1.0, 0.0, 0.0, 0.0])


class ExecutionUnavailable(RuntimeError):
    """The simulation cannot be built (bad scene, missing model); the message says why."""


def make_runner(scene: Scene, plan, start_positions: dict[str, np.ndarray] | None = None,
                region_centres: dict[str, np.ndarray] | None = None,
                placement: dict[str, str] | None = None, planning=None,
                relax: str = ControllerParams.relax) -> "ExecutorRunner":
    """A runner for ``plan`` with objects at ``start_positions`` and regions at ``region_centres``, at
    relax level ``relax`` (``core.control.actions.RELAX_LEVELS``).

    A standing order's ``planning`` (``planning.lasso``) gets the :class:`StandingLoop`, which runs
    its cycle until :meth:`ExecutorRunner.stop`.

    ``placement`` (object -> location) is where the plan starts, when it was planned from a moved
    state (``plan_task(..., placement=...)``); the scene's initial placement otherwise. With
    ``planning`` (the ``PlanResult`` of ``plan``) the runner is the task loop, which replans when
    the observation departs from the plan; without it, a plain executor.
    """
    try:
        world = SimWorld(scene)
        for name, c in (region_centres or {}).items():
            world.move_region(name, c)
        for name, p in (start_positions or {}).items():
            world.move_object(name, p, UPRIGHT)
        controller = MotionController(scene, params=ControllerParams(relax=relax))
        if planning is not None and planning.plan is plan and planning.lasso is not None:
            executor = StandingLoop(scene, planning, cycles=None, world=world, controller=controller, record=True)
        elif planning is not None and planning.plan is plan:
            executor = TaskLoop(scene, planning, world=world, controller=controller, record=True)
        else:
            executor = Executor.from_plan(scene, plan, world=world, controller=controller, record=True)
    except Exception as e:
        raise ExecutionUnavailable(f"building the MuJoCo world failed: {type(e).__name__}: {e}") from e
    if placement:
        executor.placement = dict(placement)
    return ExecutorRunner(executor)


class ExecutorRunner:
    """:class:`studio.execution.Runner` over a :class:`core.execution.executor.Executor`."""

    def __init__(self, executor: Executor):
        self.executor = executor
        self.dt = float(executor.dt)
        self.cone_limit = float(executor.controller.cp.cone_angle)
        self._told = 0

    @property
    def automaton_state(self) -> int | None:
        """The automaton state of the word observed so far (task loop), None for a plain executor."""
        return getattr(self.executor, "z", None) if isinstance(self.executor, TaskLoop) else None

    @property
    def standing(self) -> bool:
        """Whether this run is a standing order's (runs until :meth:`stop`)."""
        return isinstance(self.executor, StandingLoop)

    @property
    def automaton_states(self) -> frozenset[int]:
        """The set of automaton states the observed word reaches (one for a task's loop)."""
        if isinstance(self.executor, StandingLoop):
            return frozenset(self.executor.states)
        z = self.automaton_state
        return frozenset() if z is None else frozenset({z})

    @property
    def cycles_done(self) -> int:
        """Turns of a standing order's cycle done so far (0 for a task)."""
        return int(getattr(self.executor, "cycles_done", 0))

    @property
    def phase(self) -> str | None:
        """A standing order's ``prefix`` or ``cycle``; None for a task."""
        return self.executor.phase if isinstance(self.executor, StandingLoop) else None

    @property
    def actions(self) -> list:
        """The actions executed and to come (the task loop splices replans and turns in)."""
        return list(self.executor.actions)

    def stop(self) -> str:
        """End a standing order's run now (the page's Stop); returns what the loop said."""
        if not isinstance(self.executor, StandingLoop):
            raise ValueError("only a standing order is stopped: a task ends when it is done")
        self.executor.stop("stopped by the Stop button")
        return self.executor.messages[-1]

    def news(self) -> list[str]:
        """What the task loop did since the last call ("the salad was moved ... — replanned: ...")."""
        msgs = getattr(self.executor, "messages", [])
        out, self._told = msgs[self._told :], len(msgs)
        return list(out)

    @property
    def trace(self):
        """The run's ``core.execution.trace.Trace`` so far (what Download trace and report write)."""
        return self.executor.trace

    def advance(self):
        return self.executor.step()

    def move_object(self, name: str, position: np.ndarray) -> None:
        if name == self.executor.held:
            return  # in the gripper: dragging it would tear it out of the fingers
        self.executor.move_object(name, position)

    def move_region(self, name: str, center: np.ndarray) -> None:
        self.executor.move_region(name, center)

    def snapshot(self) -> Snapshot:
        ex = self.executor
        world, ctrl = ex.world, ex.controller
        action = ex.action
        moving = action is not None and ex._started and not action.kind.is_gripper and ex.failure is None
        ee_pos, ee_rot = world.ee_pose()
        res = ex.last
        roi = ctrl.region_of_interest if moving else None  # every relaxed step's, drawn like the relaxed hold's trunk
        uses_cone = moving and any(type(c).__name__ == "ApproachCone" for c in ctrl.constraints)
        return Snapshot(
            time=world.time,
            q=world.q,
            objects=world.object_poses(),
            ee=ee_pos,
            action_index=ex.index if action is not None else None,
            region_of_interest=roi,
            roi_key=(ex.index, None if roi is None else tuple(np.round(roi.center, 4))),
            constraints=tuple(ctrl.constraints) if moving else (),
            distances=dict(res.distances) if (moving and res is not None) else {},
            line_cone_angle=cone_angle(ee_rot) if uses_cone else None,
            line_cone_limit=self.cone_limit if uses_cone else None,
            task_error=float(res.task_error) if (moving and res is not None) else None,
            links={k: (v.position, v.quaternion) for k, v in world.body_poses().items()},
        )

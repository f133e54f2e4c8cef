"""What the command lines (``core.plan``, ``core.run``, ``core.report``) share: exit codes, an
argument parser that exits 2 on bad arguments, and one way to report bad input on stderr."""

from __future__ import annotations

import argparse
import sys

from core.planning.ltl import TaskError

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_TIMEOUT = 0, 1, 2, 3
"""0 success; 1 no plan / execution failed; 2 invalid input (message on stderr); 3 planning timeout."""


class Parser(argparse.ArgumentParser):
    """``argparse`` whose own errors print the usage on stderr and exit with :data:`EXIT_BAD_INPUT`."""

    def error(self, message: str):
        self.print_usage(sys.stderr)
        print(f"error: {message}", file=sys.stderr)
        raise SystemExit(EXIT_BAD_INPUT)


def report_task_error(e: TaskError, formula: str) -> int:
    """Print an invalid formula's message, a caret under its position and the hint; return exit 2."""
    print(f"error: invalid formula: {e.message}", file=sys.stderr)
    pointer = e.pointer(formula)
    if pointer:
        print(pointer, file=sys.stderr)
    if e.hint:
        print(f"hint: {e.hint}", file=sys.stderr)
    return EXIT_BAD_INPUT


class RobotChoiceError(ValueError):
    """``--robot NAME`` cannot serve the scene: an unknown arm, a scene without ``[robot]``, objects wider
    than the gripper's stroke, or no home within the joint limits (the message says which)."""


def add_robot_argument(p: argparse.ArgumentParser) -> None:
    """The ``--robot NAME`` option every command shares (issue 21)."""
    from core.scene.arms import arm_names  # the descriptions' names, without the kinematics

    p.add_argument("--robot", metavar="NAME", default=None,
                   help=f"swap the scene's arm for this one ({', '.join(arm_names())}): its home is found by IK, "
                        "the locations it cannot serve are listed before planning (default: the scene's own)")


def with_robot(scene, name: str | None, report=None):
    """``scene`` served by the arm ``name`` (None: its own), fitted by :func:`core.robots.fit.fit_scene`
    (stroke checked, home found by inverse kinematics). The locations the arm cannot serve
    (:func:`core.control.reach.unreachable`) are listed by ``report`` (default: on stderr) before anyone
    plans; raises :class:`RobotChoiceError` when the arm cannot take the scene at all."""
    if name is None:
        return scene
    from core.control.reach import unreachable
    from core.robots import RobotModelError
    from core.robots.fit import fit_scene

    if scene.robot is None:
        raise RobotChoiceError(f"--robot {name}: scene {scene.name!r} has no [robot] section to put an arm in")
    try:
        fitted = fit_scene(scene, name)
    except RobotModelError as e:
        raise RobotChoiceError(f"--robot {name}: {e}") from None
    missing = unreachable(fitted)
    if missing:
        say = report or (lambda line: print(line, file=sys.stderr))
        say(f"warning: the {name} arm cannot serve {len(missing)} location(s) of {scene.name!r}:")
        for r in missing:
            say(f"  {r.location}: {r.reason}")
    return fitted

"""The tasks of a campaign: formulas read from a file, random satisfiable co-safe formulas, or
random standing orders (``--random --standing``).

Random formulas come from a small grammar in positive normal form over the scene's ``object.label``
propositions, with negation on atoms only and the operators ``F``, ``X``, ``U``, ``&``, ``|``; such
formulas are syntactic guarantee (co-safe) formulas, so a finite plan can finish them (§3.1)::

    goal(d)  := F(state)  |  (!atom U state)                       d = 1
              | F(state & X goal(d-1))                             a sequence
              | goal(d-1) & goal(d')  |  goal(d-1) | goal(d')      d' in 1..d-1
    state    := literal  |  literal & literal                      literal := atom | !atom

Random standing orders (not co-safe, planned as lassos, issue 22) come from the orders people give::

    order    := G F state                      recurrence: "keep bringing it back"
              | G F state & G F state          alternation
              | F G literal                    persistence (a nondeterministic automaton)
              | G !(atom & atom) & order'      a safety part beside a liveness part
              | goal(d) & G F state            a co-safe part beside a recurrence
    order'   := G F state | goal(d)

For a standing order the transfers counted are the lasso's: its prefix's and one turn of its cycle.

A draw counts only if the planner (:func:`core.planning.planner.plan_task`, Spot's automaton and the product
search) finds a plan of exactly the drawn number of transfers from the variant's initial placement:
formulas that already hold, that no placement can satisfy, that the planner cannot decide within
:data:`PLANNING_BUDGET`, or that need a different number of transfers are drawn again. The draws
come from a generator seeded by (campaign seed, run index), so a run's formula is fixed by its index.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from core.planning.ltl import TaskError, parse_task
from core.planning.planner import plan_task
from core.scene import Scene
from core.scene.room import start_room

PLANNING_BUDGET = 5.0
"""Planning time budget (s) for a drawn formula; the bounded depth keeps real draws far below it."""
MAX_DRAWS = 2000
"""Formulas drawn for one run before :func:`random_task` gives up."""
POSITIVE = 0.75
"""Probability that a literal is an atom rather than a negated atom."""
SHAPES = {"seq": 3.0, "and": 1.5, "or": 0.5}
"""Relative weights of the grammar's compound rules."""


class TaskFileError(ValueError):
    """A tasks file that cannot be used; the message names the file and the line."""


class GenerationError(RuntimeError):
    """No formula with the wanted number of transfers was drawn within :data:`MAX_DRAWS`."""


@dataclass(frozen=True)
class RandomTasks:
    """Options of the random formulas: grammar depth and the range of transfers of their plans."""

    depth: int = 3
    min_transfers: int = 1
    max_transfers: int = 4
    standing: bool = False
    """Draw standing orders (any LTL, planned as lassos) instead of co-safe tasks."""


def read_tasks(path: str | Path, scene: Scene) -> list[str]:
    """The formulas of a tasks file (one a line; blank lines and ``#`` comments skipped), each
    checked against ``scene``; raises :class:`TaskFileError` naming the first bad line."""
    p = Path(path)
    try:
        text = p.read_text()
    except (OSError, UnicodeDecodeError) as e:
        raise TaskFileError(f"cannot read the tasks file {str(p)!r}: {e}") from None
    tasks = []
    for n, line in enumerate(text.splitlines(), 1):
        formula = line.split("#", 1)[0].strip()
        if not formula:
            continue
        try:
            parse_task(formula, scene)
        except TaskError as e:
            raise TaskFileError(f"{p} line {n}: invalid formula {formula!r}: {e}") from None
        tasks.append(formula)
    if not tasks:
        raise TaskFileError(f"the tasks file {str(p)!r} holds no formula (one a line, # starts a comment)")
    return tasks


class _Grammar:
    def __init__(self, scene: Scene, rng: np.random.Generator):
        self.atoms = scene.propositions
        self.rng = rng

    def atom(self) -> str:
        return self.atoms[int(self.rng.integers(len(self.atoms)))]

    def literal(self, atom: str) -> str:
        return atom if self.rng.random() < POSITIVE else f"!{atom}"

    def state(self) -> str:
        if self.rng.random() < 0.6:
            return self.literal(self.atom())
        a, b = self.rng.choice(len(self.atoms), size=2, replace=False)
        return f"{self.literal(self.atoms[int(a)])} & {self.literal(self.atoms[int(b)])}"

    def goal(self, depth: int) -> str:
        if depth <= 1:
            return f"F({self.state()})" if self.rng.random() < 0.8 else f"(!{self.atom()} U ({self.state()}))"
        rules = list(SHAPES)
        w = np.array([SHAPES[r] for r in rules])
        rule = rules[int(self.rng.choice(len(rules), p=w / w.sum()))]
        if rule == "seq":
            return f"F({self.state()} & X {self.goal(depth - 1)})"
        other = self.goal(int(self.rng.integers(1, depth)))
        return f"({self.goal(depth - 1)} {'&' if rule == 'and' else '|'} {other})"

    def recurrence(self) -> str:
        return f"G F({self.state()})"

    def order(self, depth: int) -> str:
        """A random standing order (see the module doc)."""
        rule = int(self.rng.integers(5))
        if rule == 0:
            return self.recurrence()
        if rule == 1:
            return f"{self.recurrence()} & {self.recurrence()}"
        if rule == 2:
            return f"F G {self.literal(self.atom())}"
        if rule == 3:
            a, b = self.rng.choice(len(self.atoms), size=2, replace=False)
            live = self.recurrence() if self.rng.random() < 0.5 else self.goal(max(1, depth - 1))
            return f"G !({self.atoms[int(a)]} & {self.atoms[int(b)]}) & {live}"
        return f"{self.goal(max(1, depth - 1))} & {self.recurrence()}"


def plan_transfers(result) -> int | None:
    """Transfers of a planning result: a plan's, or a lasso's prefix plus one turn of its cycle."""
    if result.lasso is not None:
        return len(result.lasso.lead.transfers) + len(result.lasso.turn.transfers)
    return None if result.plan is None else len(result.plan.transfers)


def drawn_transfers(rng: np.random.Generator, options: RandomTasks) -> int:
    """The number of transfers a random task asks for: the first number :func:`random_task` draws."""
    return int(rng.integers(options.min_transfers, options.max_transfers + 1))


def random_task(scene: Scene, rng: np.random.Generator, options: RandomTasks) -> tuple[str, int]:
    """A formula whose plan from ``scene``'s initial placement has a number of transfers drawn
    uniformly in ``[min_transfers, max_transfers]``, and that number; deterministic given ``rng``."""
    want = drawn_transfers(rng, options)
    grammar = _Grammar(scene, rng)
    room = start_room(scene)  # the room where the objects start (issue 19), as the run plans with
    for _ in range(MAX_DRAWS):
        depth = int(rng.integers(1, options.depth + 1))
        formula = grammar.order(depth) if options.standing else grammar.goal(depth)
        try:
            result = plan_task(scene, formula, time_budget=PLANNING_BUDGET, room=room)
        except TaskError:
            continue
        if (result.lasso is not None) == options.standing and plan_transfers(result) == want:
            return formula, want
    kind = "standing order" if options.standing else "formula"
    raise GenerationError(
        f"no {kind} of depth <= {options.depth} with a {want}-transfer plan in {MAX_DRAWS} draws: "
        "raise --depth or narrow --transfers"
    )

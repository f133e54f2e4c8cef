"""Task formulas and their automata (thesis §3.1, §3.3.3, §7.2).

A task is an LTL formula in Spot's syntax over propositions ``object.label`` ("the object is
in a location labelled ``label``"). :func:`parse_task` checks it (syntax, size, the scene's objects
and labels) and raises :class:`TaskError` on bad input; :func:`is_cosafe` says whether a finite
plan finishes it (here) or it is a standing order, planned as a lasso (:mod:`core.planning.omega`). :class:`Automaton` wraps
Spot's deterministic translation (``spot.translate(f, "BA", "deterministic", "sbacc")``, the sizes of
Table 6.1) and can prune the edges whose condition needs one object in two labels at once (§7.2).

A finite plan is done when its word is a *good prefix* of the formula: every infinite continuation
satisfies it (Kupferman & Vardi 2001). Spot's ``state_is_accepting`` is not that: in a state-based
Büchi automaton a state on no cycle may be marked accepting at no cost (every state of
``X(book.prep)``'s automaton is). :attr:`Automaton.goal` is the set of states whose language is
universal, the states a good prefix ends in; :attr:`Automaton.accepting` stays Spot's marking.

Letters are integer bit masks: bit ``i`` is proposition ``automaton.propositions[i]``.

>>> a = Automaton.from_formula("F(meat.heat & salad.pers & X F meat.pers)")
>>> (a.num_states, a.num_edges, a.initial, sorted(a.goal))
(3, 5, 1, [0])
>>> a.step(a.initial, a.letter({"meat.heat", "salad.pers"}))
2
"""

from __future__ import annotations

import re
import subprocess
import sys
from dataclasses import dataclass
from typing import Iterable

import spot
from spot import buddy

MAX_FORMULA_CHARS = 2000
"""Longest accepted formula text."""
MAX_PROPOSITIONS = 24
"""Most distinct propositions in one formula (letters are bit masks over them)."""
MAX_AUTOMATON_STATES = 5000
"""Largest automaton the planner accepts."""
MAX_TEMPORAL_OPERATORS = 40
"""Most temporal operators (X, F, G, U, R, W, M) in one formula."""
IN_PROCESS_OPERATORS = 10
"""Formulas with at most this many temporal operators (tasks 1-4 have 3-9) are classified and
translated in this process; larger ones in a child process with a time and memory limit, because
Spot's deterministic translation and classification can take exponential time and memory."""
GUARD_SECONDS = 10.0
GUARD_MEMORY = 2 << 30

GUARANTEE_CLASSES = {"B", "G"}
"""Spot's Manna-Pnueli classes that are co-safe: bottom (safety and guarantee) and guarantee."""

_CLASS_NAMES = {
    "S": "a safety property",
    "O": "an obligation property",
    "P": "a persistence property",
    "R": "a recurrence property",
    "T": "a reactivity property",
}


class TaskError(ValueError):
    """A task formula the planner cannot take.

    ``message`` says what is wrong, ``position`` is the 0-based character offset in the formula
    (or None) and ``hint`` says what to write instead (or None).
    """

    def __init__(self, message: str, position: int | None = None, hint: str | None = None):
        self.message = message
        self.position = position
        self.hint = hint
        super().__init__(str(self))

    def __str__(self) -> str:
        s = self.message
        if self.position is not None:
            s += f" (at character {self.position})"
        if self.hint:
            s += f"\n  hint: {self.hint}"
        return s

    def pointer(self, formula: str) -> str:
        """The formula with a caret under ``position`` (empty string without a position)."""
        if self.position is None:
            return ""
        return f"  {formula}\n  {' ' * self.position}^"


# ---- parsing ---------------------------------------------------------------------------------

_CARET = re.compile(r"^>>> (?P<text>.*)\n(?P<marks>\s*\^+)\n(?P<msg>.*)$", re.M)


def _syntax_error(text: str, err: SyntaxError) -> TaskError:
    """Spot's first syntax error, with its position, as a TaskError."""
    report = str(err)
    m = _CARET.search(report)
    if m is None:
        return TaskError(f"syntax error: {report.strip()}")
    pos = len(m.group("marks")) - len(m.group("marks").lstrip()) - 4
    msg = m.group("msg").strip()
    if msg.startswith("syntax error, "):
        msg = msg[len("syntax error, ") :]
    return TaskError(
        f"syntax error: {msg}",
        position=max(pos, 0),
        hint="write propositions as object.label and use F, G, X, U, R, !, &, |, -> and parentheses",
    )


def parse_formula(text: str) -> spot.formula:
    """Parse ``text`` with Spot; raise TaskError on a syntax error or an over-long formula."""
    if not isinstance(text, str):
        raise TaskError(f"the formula must be a string, not {type(text).__name__}")
    if len(text) > MAX_FORMULA_CHARS:
        raise TaskError(
            f"the formula has {len(text)} characters, more than the limit of {MAX_FORMULA_CHARS}",
            hint="split the task into shorter tasks",
        )
    if not text.strip():
        raise TaskError("the formula is empty", position=0, hint="for example: F meat.heat")
    try:
        return spot.formula(text)
    except SyntaxError as e:
        raise _syntax_error(text, e) from None


def formula_propositions(f: spot.formula) -> tuple[str, ...]:
    """The atomic propositions of ``f`` in order of first appearance."""
    return tuple(str(p) for p in spot.atomic_prop_collect(f))


def check_cosafe(f: spot.formula, text: str, cls: str | None = None) -> None:
    """Raise TaskError unless ``f`` is a guarantee (co-safe) formula (§3.1); ``cls`` is its
    Manna-Pnueli class if already known."""
    if cls is None:
        if f.is_syntactic_guarantee():
            return
        cls = spot.mp_class(f)
    if cls in GUARANTEE_CLASSES:
        return
    what = _CLASS_NAMES.get(cls, f"of Manna-Pnueli class {cls}")
    props = formula_propositions(f) or ("meat.heat",)
    a = props[0]
    b = props[1] if len(props) > 1 else "salad.pers"
    raise TaskError(
        f"the formula is not co-safe: {text.strip()!r} is {what}, a condition on the whole infinite "
        f"future that no finite plan can ever finish (as 'G {a}' asks for {a} forever)",
        hint=(
            f"ask for what must eventually hold: 'F {a}' instead of 'G {a}', or a bounded form such as "
            f"'{a} U {b}' (until) instead of 'G {a}' or '{a} W {b}'"
        ),
    )


def check_propositions(f: spot.formula, text: str, objects: Iterable[str], labels: Iterable[str]) -> None:
    """Raise TaskError unless every proposition is ``object.label`` of the scene."""
    objects, labels = tuple(objects), tuple(labels)
    valid = f"objects: {', '.join(objects)}; labels: {', '.join(labels)}"
    for p in formula_propositions(f):
        pos = _find_prop(text, p)
        if p.count(".") != 1:
            raise TaskError(
                f"proposition {p!r} is not of the form object.label",
                position=pos,
                hint=f"write e.g. {objects[0]}.{labels[0]}; {valid}",
            )
        obj, lab = p.split(".")
        if obj not in objects:
            raise TaskError(f"proposition {p!r}: the scene has no object {obj!r}", position=pos, hint=valid)
        if lab not in labels:
            raise TaskError(f"proposition {p!r}: the scene has no label {lab!r}", position=pos, hint=valid)


def _find_prop(text: str, p: str) -> int | None:
    m = re.search(r"(?<![\w.])" + re.escape(p) + r"(?![\w.])", text)
    if m is None:
        i = text.find(p)
        return i if i >= 0 else None
    return m.start()


def temporal_operators(f: spot.formula) -> int:
    """Number of temporal operators in ``f``."""
    n = 1 if f.kind() in _TEMPORAL else 0
    return n + sum(temporal_operators(c) for c in f)


_TEMPORAL = {spot.op_X, spot.op_F, spot.op_G, spot.op_U, spot.op_R, spot.op_W, spot.op_M}


def parse_task(text: str, scene=None, seconds: float = GUARD_SECONDS, cosafe: bool = False) -> spot.formula:
    """Parse and validate a task formula; ``scene`` (a core.scene.Scene) checks the propositions.
    Any LTL formula is a task (a co-safe one is planned to a finite plan, any other to a lasso:
    :func:`is_cosafe`); with ``cosafe`` a formula that is not co-safe is refused. ``seconds`` bounds
    the co-safety check of a large formula (see IN_PROCESS_OPERATORS)."""
    f = parse_formula(text)
    props = formula_propositions(f)
    if len(props) > MAX_PROPOSITIONS:
        raise TaskError(
            f"the formula uses {len(props)} propositions, more than the limit of {MAX_PROPOSITIONS}",
            hint="split the task into shorter tasks",
        )
    ops = temporal_operators(f)
    if ops > MAX_TEMPORAL_OPERATORS:
        raise TaskError(
            f"the formula has {ops} temporal operators, more than the limit of {MAX_TEMPORAL_OPERATORS}",
            hint="split the task into shorter tasks",
        )
    if scene is not None:
        check_propositions(f, text, scene.object_names, scene.labels)
    if cosafe:
        check_cosafe(f, text, manna_pnueli_class(f, seconds))
    return f


def manna_pnueli_class(f: spot.formula, seconds: float = GUARD_SECONDS) -> str:
    """Spot's Manna-Pnueli class of ``f`` ("G" for a syntactic guarantee without asking Spot); a
    large formula is classified in a child process limited in time and memory."""
    if f.is_syntactic_guarantee():
        return "G"
    if temporal_operators(f) <= IN_PROCESS_OPERATORS:
        return spot.mp_class(f)
    cls, _ = _guarded(f, translate=False, seconds=seconds)
    return cls


def is_cosafe(f: spot.formula, seconds: float = GUARD_SECONDS) -> bool:
    """Whether ``f`` is co-safe (a guarantee formula, §3.1): a finite plan can finish it. Any other
    formula is a standing order, planned as a lasso (:mod:`core.planning.omega`)."""
    return manna_pnueli_class(f, seconds) in GUARANTEE_CLASSES


_CHILD = r"""
import resource, sys
memory = int(sys.argv[3])
resource.setrlimit(resource.RLIMIT_AS, (memory, memory))
import spot
f = spot.formula(sys.stdin.read())
level, want = sys.argv[1], sys.argv[2]
cls = "G" if f.is_syntactic_guarantee() else spot.mp_class(f)
print(cls, flush=True)
if want == "translate" and cls in "BG":
    print(spot.translate(f, "BA", "deterministic", "sbacc", level).to_str("hoa"))
"""


def _guarded(f: spot.formula, translate: bool, level: str = "medium", seconds: float = GUARD_SECONDS):
    """Classify (and translate) ``f`` in a child process limited in time and memory.

    Returns (Manna-Pnueli class, automaton or None); raises TaskError when the limits are hit.
    """

    what = "automaton" if translate else "classification"
    try:
        out = subprocess.run(
            [sys.executable, "-c", _CHILD, level, "translate" if translate else "classify", str(GUARD_MEMORY)],
            input=str(f),
            capture_output=True,
            text=True,
            timeout=seconds,
        )
    except subprocess.TimeoutExpired:
        raise TaskError(
            f"the formula is too large: its {what} takes more than {seconds:g} s",
            hint="split the task into shorter tasks",
        ) from None
    if out.returncode != 0 or not out.stdout:
        raise TaskError(
            f"the formula is too large: its {what} needs more than {GUARD_MEMORY >> 30} GB",
            hint="split the task into shorter tasks",
        )
    cls, _, hoa = out.stdout.partition("\n")
    aut = spot.automaton(hoa) if translate and hoa.strip() else None
    return cls.strip(), aut


# ---- automaton -------------------------------------------------------------------------------


@dataclass(frozen=True)
class Edge:
    """An automaton edge: ``label`` is Spot's readable condition, ``cubes`` its letters as
    (positive mask, negative mask) pairs: a letter ``x`` satisfies the edge iff for some cube
    ``x & pos == pos and x & neg == 0``."""

    src: int
    dst: int
    label: str
    cubes: tuple[tuple[int, int], ...]

    def accepts(self, letter: int) -> bool:
        return any(letter & p == p and not letter & n for p, n in self.cubes)


def _cubes(cond, var_bit: dict[int, int]) -> tuple[tuple[int, int], ...]:
    """The irredundant sum of products of a BDD as (pos, neg) bit masks."""
    out = []
    isop = spot.minato_isop(cond)
    while True:
        cube = isop.next()
        if cube == buddy.bddfalse:
            break
        pos = neg = 0
        while cube != buddy.bddtrue:
            bit = 1 << var_bit[buddy.bdd_var(cube)]
            low = buddy.bdd_low(cube)
            if low == buddy.bddfalse:
                pos |= bit
                cube = buddy.bdd_high(cube)
            else:
                neg |= bit
                cube = low
        out.append((pos, neg))
    return tuple(out)


def universal_states(aut) -> frozenset[int]:
    """The states of a deterministic automaton from which every infinite word is accepted.

    A word read from the initial state is a good prefix iff it ends in one of these. Computed on
    Spot's SCCs in reverse topological order: a non-trivial accepting SCC whose states read every
    letter into itself or into universal states is universal; a state on no cycle is universal
    iff every letter leads it into a universal state (its edges' conditions cover ``true``). A
    state in a rejecting cycle never is. The tests check this against Spot's own language
    inclusion, state by state.
    """
    si = spot.scc_info(aut)
    good: set[int] = set()
    for c in range(si.scc_count()):  # successors have smaller numbers
        states = list(si.states_of(c))
        members = set(states)
        if si.is_trivial(c):
            allowed = good
        elif si.is_accepting_scc(c):
            allowed = good | members
        else:
            continue
        if all(_covers(aut, s, allowed) for s in states):
            good |= members
    return frozenset(good)


def _covers(aut, s: int, targets: set[int]) -> bool:
    cond = buddy.bddfalse
    for e in aut.out(s):
        if e.dst in targets:
            cond = cond | e.cond
    return cond == buddy.bddtrue


class Automaton:
    """A deterministic automaton of a co-safe formula, terminal in Spot's sense.

    ``states`` are 0..n-1, ``initial`` the initial state, ``goal`` the states a good prefix ends in
    (:func:`universal_states`; final: every letter keeps a goal state in ``goal``), ``accepting``
    Spot's accepting marking (a superset of ``goal``: it may include states on no cycle), ``edges``
    the :class:`Edge` list, ``propositions`` the bit order of letters. With ``pruned``,
    ``full_states``/``full_edges`` give the size before pruning.
    """

    def __init__(
        self,
        formula: str,
        aut,
        pruned: bool = False,
        full_size: tuple[int, int] | None = None,
        goal: frozenset[int] | None = None,
    ):
        self.formula = formula
        self.spot = aut
        self.pruned = pruned
        self.unpruned: Automaton | None = None
        """The automaton before pruning (None when not pruned)."""
        d = aut.get_dict()
        self.propositions: tuple[str, ...] = tuple(str(p) for p in aut.ap())
        var_bit = {d.varnum(p): i for i, p in enumerate(aut.ap())}
        self.num_states = aut.num_states()
        self.states = tuple(range(self.num_states))
        self.initial = aut.get_init_state_number()
        self.accepting = frozenset(s for s in self.states if aut.state_is_accepting(s))
        self.goal = universal_states(aut) if goal is None else frozenset(goal)
        self.edges: tuple[Edge, ...] = tuple(
            Edge(e.src, e.dst, spot.bdd_format_formula(d, e.cond), _cubes(e.cond, var_bit)) for e in aut.edges()
        )
        self.num_edges = len(self.edges)
        self.full_states, self.full_edges = full_size or (self.num_states, self.num_edges)
        self._out: list[list[Edge]] = [[] for _ in self.states]
        for e in self.edges:
            self._out[e.src].append(e)
        self._bit = {p: 1 << i for i, p in enumerate(self.propositions)}
        self._delta: dict[int, int] = {}
        self._shift = len(self.propositions)
        self._live: frozenset[int] | None = None

    # ---- construction ----
    @classmethod
    def from_formula(
        cls, formula: str | spot.formula, prune: bool = False, level: str = "medium", seconds: float = GUARD_SECONDS
    ) -> "Automaton":
        """Spot's deterministic state-based Büchi automaton of ``formula`` (optionally pruned).

        ``level`` is Spot's optimisation level: "high" (the default of ``spot.translate``),
        "medium" or "low". We default to "medium": on the thesis's tasks 1-4 it yields exactly the
        automata sizes of Table 6.1 (3/5, 8/20, 4/7, 28/218, checked in the tests) at a fifth of the
        translation time (task 4: about 7 ms instead of 38 ms). ``seconds`` bounds the translation
        of a large formula.
        """
        f = formula if isinstance(formula, spot.formula) else parse_formula(formula)
        if temporal_operators(f) <= IN_PROCESS_OPERATORS:
            aut = spot.translate(f, "BA", "deterministic", "sbacc", level)
        else:
            _, aut = _guarded(f, translate=True, level=level, seconds=seconds)
        if aut.num_states() > MAX_AUTOMATON_STATES:
            raise TaskError(
                f"the automaton has {aut.num_states()} states, more than the limit of {MAX_AUTOMATON_STATES}",
                hint="split the task into shorter tasks",
            )
        if not spot.is_terminal_automaton(aut):  # pragma: no cover - Spot gives terminal automata for guarantee formulas
            raise TaskError("the formula's automaton is not terminal: accepting states would not be final")
        a = cls(str(f), aut)
        return a.prune() if prune else a

    def prune(self) -> "Automaton":
        """A copy without the edges that need one object in two labels at once (§7.2).

        An edge is kept iff some cube of its condition asks at most one label true per object
        (negative literals can always be met). Unreachable states are then removed. Goal states
        are the unpruned automaton's: a pruned edge reads only letters no placement can produce,
        so it does not change which words are good prefixes of the physical problem.
        """
        groups = _object_groups(self.propositions)
        aut = spot.make_twa_graph(self.spot.get_dict())
        aut.copy_ap_of(self.spot)
        aut.new_states(self.num_states)
        aut.set_init_state(self.initial)
        aut.set_buchi()
        aut.prop_state_acc(True)
        for e in self.spot.edges():
            edge = self.edges[self.spot.edge_number(e) - 1]
            if any(_one_label_each(p, groups) for p, _ in edge.cubes):
                aut.new_edge(e.src, e.dst, e.cond, e.acc)
        aut.set_state_names([str(q) for q in self.states])
        aut.purge_unreachable_states()
        old = [int(name) for name in aut.get_state_names()]
        goal = frozenset(q for q, o in enumerate(old) if o in self.goal)
        pruned = Automaton(self.formula, aut, pruned=True, full_size=(self.full_states, self.full_edges), goal=goal)
        pruned.unpruned = self
        return pruned

    # ---- letters and runs ----
    def letter(self, true_props: Iterable[str]) -> int:
        """The letter (bit mask) in which exactly ``true_props`` hold; others are ignored."""
        m = 0
        for p in true_props:
            m |= self._bit.get(p, 0)
        return m

    def letter_props(self, letter: int) -> tuple[str, ...]:
        return tuple(p for i, p in enumerate(self.propositions) if letter >> i & 1)

    def step(self, state: int, letter: int | Iterable[str]) -> int | None:
        """The successor of ``state`` on ``letter`` (a mask or proposition names), None if none."""
        if not isinstance(letter, int):
            letter = self.letter(letter)
        key = state << self._shift | letter
        try:
            return self._delta[key]
        except KeyError:
            pass
        nxt = None
        for e in self._out[state]:
            if e.accepts(letter):
                nxt = e.dst
                break
        self._delta[key] = nxt
        return nxt

    def run(self, word: Iterable[int | Iterable[str]], start: int | None = None) -> list[int | None]:
        """States after each letter of ``word`` from ``start`` (the initial state by default)."""
        z = self.initial if start is None else start
        out = []
        for x in word:
            z = None if z is None else self.step(z, x)
            out.append(z)
        return out

    def out_edges(self, state: int) -> list[Edge]:
        return list(self._out[state])

    def describe(self) -> str:
        """A readable listing: size, initial and accepting states, one line per edge."""
        head = f"{self.num_states} states, {self.num_edges} edges"
        if self.pruned:
            head += f" (pruned from {self.full_states} states, {self.full_edges} edges)"
        goal = ", ".join(map(str, sorted(self.goal))) or "none"
        lines = [head, f"initial {self.initial}; goal (good prefix done) {goal}"]
        lines += [f"  {e.src} -> {e.dst}: {e.label}" for e in self.edges]
        return "\n".join(lines)

    def can_reach_goal(self, state: int | None) -> bool:
        """Whether some word leads ``state`` into a goal state (False for None, the rejecting sink)."""
        if state is None:
            return False
        live = self._live
        if live is None:
            live = set(self.goal)
            changed = True
            while changed:
                changed = False
                for e in self.edges:
                    if e.dst in live and e.src not in live:
                        live.add(e.src)
                        changed = True
            self._live = live = frozenset(live)
        return state in live

    def to_json(self) -> dict:
        return {
            "states": self.num_states,
            "edges": self.num_edges,
            "initial": self.initial,
            "goal": sorted(self.goal),
        }


def _object_groups(props: tuple[str, ...]) -> list[int]:
    """One mask per object: the bits of its propositions."""
    by_obj: dict[str, int] = {}
    for i, p in enumerate(props):
        by_obj[p.split(".", 1)[0]] = by_obj.get(p.split(".", 1)[0], 0) | 1 << i
    return list(by_obj.values())


def _one_label_each(pos: int, groups: list[int]) -> bool:
    return all((pos & g) & ((pos & g) - 1) == 0 for g in groups)

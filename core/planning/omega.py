"""The ω-automaton of a standing order: any LTL formula that is not co-safe (SPEC.md "Task language").

A co-safe task is done by a finite plan (:class:`core.planning.ltl.Automaton`, good prefixes). Every
other formula — ``G F book.pers``, ``G !(meat.pers & salad.pers)``, ``F G meat.heat`` — is planned
as a *lasso* ``u · v^ω`` over Spot's state-based Büchi automaton (``spot.translate(f, "BA",
"sbacc", "deterministic", "medium")``: deterministic where Spot can, nondeterministic where it must,
as for ``F G``). :class:`BuchiAutomaton` gives the successors of a state on a letter as a tuple (a
run is a set of states), the accepting states, and the *live* states: those from which some
accepting cycle can be reached (a run outside them is lost for good).

Letters are the integer bit masks of :class:`~core.planning.ltl.Automaton` (bit ``i`` is
``propositions[i]``).

>>> a = BuchiAutomaton.from_formula("G F meat.heat & G F meat.pers")
>>> a.num_states, sorted(a.accepting), a.deterministic
(3, [0], True)
>>> BuchiAutomaton.from_formula("F G meat.heat").deterministic
False
"""

from __future__ import annotations

import re
import subprocess
import sys
from typing import Iterable

import spot

from core.planning.ltl import (
    GUARD_MEMORY,
    GUARD_SECONDS,
    IN_PROCESS_OPERATORS,
    MAX_AUTOMATON_STATES,
    Edge,
    TaskError,
    _cubes,
    parse_formula,
    temporal_operators,
)

_CHILD = r"""
import resource, sys
memory = int(sys.argv[1])
resource.setrlimit(resource.RLIMIT_AS, (memory, memory))
import spot
f = spot.formula(sys.stdin.read())
print(spot.translate(f, "BA", "sbacc", "deterministic", "medium").to_str("hoa"))
"""


def translate_buchi(f: spot.formula, seconds: float = GUARD_SECONDS):
    """Spot's state-based Büchi automaton of ``f``; a large formula is translated in a child process
    limited in time and memory (as :func:`core.planning.ltl.Automaton.from_formula` does)."""
    if temporal_operators(f) <= IN_PROCESS_OPERATORS:
        return spot.translate(f, "BA", "sbacc", "deterministic", "medium")
    try:
        out = subprocess.run([sys.executable, "-c", _CHILD, str(GUARD_MEMORY)], input=str(f), capture_output=True,
                             text=True, timeout=seconds)
    except subprocess.TimeoutExpired:
        raise TaskError(f"the formula is too large: its automaton takes more than {seconds:g} s",
                        hint="split the task into shorter tasks") from None
    if out.returncode != 0 or not out.stdout.strip():
        raise TaskError(f"the formula is too large: its automaton needs more than {GUARD_MEMORY >> 30} GB",
                        hint="split the task into shorter tasks")
    return spot.automaton(out.stdout)


class BuchiAutomaton:
    """A state-based Büchi automaton of a standing order (see the module doc).

    ``states`` are 0..n-1, ``initial`` the initial state, ``accepting`` Spot's accepting states,
    ``live`` the states that can reach an accepting cycle, ``edges`` the :class:`Edge` list,
    ``propositions`` the bit order of letters; ``deterministic`` says whether every run is one state.
    """

    kind = "buchi"

    def __init__(self, formula: str, aut):
        self.formula = formula
        self.spot = aut
        self.pruned = False
        self.unpruned = None
        d = aut.get_dict()
        self.propositions: tuple[str, ...] = tuple(str(p) for p in aut.ap())
        var_bit = {d.varnum(p): i for i, p in enumerate(aut.ap())}
        self.num_states = aut.num_states()
        self.states = tuple(range(self.num_states))
        self.initial = aut.get_init_state_number()
        self.accepting = frozenset(s for s in self.states if aut.state_is_accepting(s))
        self.edges: tuple[Edge, ...] = tuple(
            Edge(e.src, e.dst, spot.bdd_format_formula(d, e.cond), _cubes(e.cond, var_bit)) for e in aut.edges()
        )
        self.num_edges = len(self.edges)
        self.full_states, self.full_edges = self.num_states, self.num_edges
        self.deterministic = bool(spot.is_deterministic(aut))
        self._out: list[list[Edge]] = [[] for _ in self.states]
        for e in self.edges:
            self._out[e.src].append(e)
        self._bit = {p: 1 << i for i, p in enumerate(self.propositions)}
        self._delta: dict[int, tuple[int, ...]] = {}
        self._shift = len(self.propositions)
        self.live = self._live_states(aut)

    @classmethod
    def from_formula(cls, formula: str | spot.formula, seconds: float = GUARD_SECONDS) -> "BuchiAutomaton":
        f = formula if isinstance(formula, spot.formula) else parse_formula(formula)
        aut = translate_buchi(f, seconds)
        if aut.num_states() > MAX_AUTOMATON_STATES:
            raise TaskError(
                f"the automaton has {aut.num_states()} states, more than the limit of {MAX_AUTOMATON_STATES}",
                hint="split the task into shorter tasks",
            )
        return cls(str(f), aut)

    def _live_states(self, aut) -> frozenset[int]:
        """States from which an accepting cycle is reachable (Spot's accepting SCCs, then backwards)."""
        si = spot.scc_info(aut)
        live = {s for c in range(si.scc_count()) if si.is_accepting_scc(c) for s in si.states_of(c)}
        changed = True
        while changed:
            changed = False
            for e in self.edges:
                if e.dst in live and e.src not in live:
                    live.add(e.src)
                    changed = True
        return frozenset(live)

    # ---- letters and runs ----
    def letter(self, true_props: Iterable[str]) -> int:
        """The letter (bit mask) in which exactly ``true_props`` hold; others are ignored."""
        m = 0
        for p in true_props:
            m |= self._bit.get(p, 0)
        return m

    def letter_props(self, letter: int) -> tuple[str, ...]:
        return tuple(p for i, p in enumerate(self.propositions) if letter >> i & 1)

    def successors(self, state: int, letter: int) -> tuple[int, ...]:
        """The states ``state`` may go to on ``letter`` (empty: the run dies)."""
        key = state << self._shift | letter
        out = self._delta.get(key)
        if out is None:
            out = self._delta[key] = tuple(sorted({e.dst for e in self._out[state] if e.accepts(letter)}))
        return out

    def step_set(self, states: Iterable[int], letter: int | Iterable[str]) -> frozenset[int]:
        """The set of states a set of runs reaches on one more letter."""
        if not isinstance(letter, int):
            letter = self.letter(letter)
        return frozenset(q for s in states for q in self.successors(s, letter))

    def start_states(self, letter: int) -> frozenset[int]:
        """The states after reading the first letter of a word."""
        return frozenset(self.successors(self.initial, letter))

    def out_edges(self, state: int) -> list[Edge]:
        return list(self._out[state])

    def alive(self, states: Iterable[int]) -> bool:
        """Whether some run among ``states`` can still be accepting."""
        return any(s in self.live for s in states)

    def describe(self) -> str:
        acc = ", ".join(map(str, sorted(self.accepting))) or "none"
        kind = "deterministic" if self.deterministic else "nondeterministic"
        lines = [f"{self.num_states} states, {self.num_edges} edges ({kind} Büchi)",
                 f"initial {self.initial}; accepting (visited forever) {acc}"]
        lines += [f"  {e.src} -> {e.dst}: {e.label}" for e in self.edges]
        return "\n".join(lines)

    def to_json(self) -> dict:
        return {
            "kind": self.kind,
            "states": self.num_states,
            "edges": self.num_edges,
            "initial": self.initial,
            "accepting": sorted(self.accepting),
            "deterministic": self.deterministic,
        }


def readable(f: spot.formula) -> str:
    """Spot's text of ``f`` with a space after each prefix operator (``G F book.pers``, not
    ``GFbook.pers``), as a person would type it."""
    text, before = str(f), None
    while text != before:
        before, text = text, re.sub(r"(?<![\w.])([GFX])(?=[GFX!(\w])", r"\1 ", text)
    return text


def orders(formula: str | spot.formula) -> tuple[str, ...]:
    """The orders a standing order gives: its top-level conjuncts (``G F book.pers & G !(meat.pers &
    salad.pers)`` gives two), each :func:`readable`."""
    f = formula if isinstance(formula, spot.formula) else spot.formula(formula)
    parts = list(f) if f.kind() == spot.op_And else [f]
    return tuple(readable(p) for p in parts)


def orders_naming(formula: str | spot.formula, propositions: Iterable[str]) -> tuple[str, ...]:
    """The orders of ``formula`` (:func:`orders`) that name any of ``propositions``: which order a
    transfer to ``book.pers`` serves (``G F book.pers``)."""
    f = formula if isinstance(formula, spot.formula) else spot.formula(formula)
    parts = list(f) if f.kind() == spot.op_And else [f]
    want = set(propositions)
    return tuple(readable(p) for p in parts if want & {str(a) for a in spot.atomic_prop_collect(p)})

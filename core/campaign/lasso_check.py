"""Spot's verdict on a standing-order run: the observed lasso (issue 22).

A standing order's run (:class:`core.execution.standing_loop.StandingLoop`) reads one letter per
placement the observation settles on (the objects resting in regions, from MuJoCo). Its last turn of
the cycle ``(start, end)`` makes the observed lasso ``word[:start + 1] · word[start + 1 : end + 1]^ω``:
the word the robot would go on making. The run succeeds when Spot accepts it: the lasso word's
automaton (``spot.parse_word``) does not meet the automaton of the formula's negation. This knows no
planner and no executor code: only the letters and Spot.
"""

from __future__ import annotations

from typing import Sequence

import spot

STANDING_CYCLES = 2
"""Turns of the cycle a campaign's standing-order run makes (the prefix, then two turns)."""


def lasso_text(props: Sequence[str], prefix: Sequence[set[str]], cycle: Sequence[set[str]]) -> str:
    """Spot's word syntax for ``prefix · cycle^ω`` (every letter a full assignment of ``props``)."""
    def letter(x) -> str:
        return " & ".join(p if p in x else f"!{p}" for p in props) or "1"

    head = "".join(f"{letter(x)}; " for x in prefix)
    return f"{head}cycle{{{'; '.join(letter(x) for x in cycle)}}}"


def observed_lasso_accepted(formula: str, word: Sequence[Sequence[str]], turns: Sequence[Sequence[int]]) -> bool:
    """Whether Spot accepts the lasso of the last turn (see the module doc); False with no turn done."""
    if not turns:
        return False
    start, end = turns[-1]
    cycle = [set(x) for x in word[start + 1 : end + 1]] or [set(word[end])]  # a resting turn repeats its letter
    phi = spot.formula(formula)
    props = sorted(str(p) for p in spot.atomic_prop_collect(phi))
    w = spot.parse_word(lasso_text(props, [set(x) for x in word[: start + 1]], cycle)).as_automaton()
    return w.intersecting_word(spot.translate(spot.formula.Not(phi))) is None

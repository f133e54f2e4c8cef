"""Oracles that know no planner: Spot's own verdict on a finite word."""

from __future__ import annotations

import spot


def word_formula(letters: list[set[str]], props) -> spot.formula:
    """``L0 & X(L1 & X(... Ln))``: the infinite words that begin with ``letters`` (each letter the
    set of true propositions; every other proposition of ``props`` false)."""
    f = spot.formula.tt()
    for x in reversed(letters):
        lits = [spot.formula.ap(p) if p in x else spot.formula.Not(spot.formula.ap(p)) for p in props]
        now = spot.formula.And(lits)
        f = now if f.is_tt() else spot.formula.And([now, spot.formula.X(f)])
    return f


def is_good_prefix(formula: str, letters: list[set[str]]) -> bool:
    """Whether every infinite continuation of ``letters`` satisfies ``formula`` (Kupferman & Vardi):
    ``word -> formula`` is valid, i.e. Spot finds the automaton of its negation empty."""
    phi = spot.formula(formula)
    props = [str(p) for p in spot.atomic_prop_collect(phi)]
    if not letters:
        return spot.translate(spot.formula.Not(phi)).is_empty()
    w = word_formula([set(x) for x in letters], props)
    return spot.translate(spot.formula.Not(spot.formula.Implies(w, phi))).is_empty()


def is_extendable(formula: str, letters: list[set[str]]) -> bool:
    """Whether some infinite continuation of ``letters`` satisfies ``formula``."""
    phi = spot.formula(formula)
    props = [str(p) for p in spot.atomic_prop_collect(phi)]
    w = word_formula([set(x) for x in letters], props) if letters else spot.formula.tt()
    return not spot.translate(spot.formula.And([w, phi])).is_empty()


def lasso_word(props, prefix: list[set[str]], cycle: list[set[str]]) -> str:
    """The lasso word ``u · v^ω`` in Spot's syntax, ``"L0; L1; cycle{L2; L3}"`` (each letter the set
    of true propositions, every other proposition of ``props`` false)."""

    def lit(x: set[str]) -> str:
        return " & ".join(f'"{p}"' if p in x else f'!"{p}"' for p in props) or "1"

    return "".join(f"{lit(x)}; " for x in prefix) + "cycle{" + "; ".join(lit(x) for x in cycle) + "}"


def lasso_satisfies(formula: str, prefix: list[set[str]], cycle: list[set[str]]) -> bool:
    """Spot's verdict on the lasso word ``u · v^ω``: its automaton (``spot.parse_word``) intersected
    with the automaton of the formula's negation is empty."""
    phi = spot.formula(formula)
    props = [str(p) for p in spot.atomic_prop_collect(phi)]
    w = spot.parse_word(lasso_word(props, prefix, cycle)).as_automaton()
    return w.intersecting_word(spot.translate(spot.formula.Not(phi))) is None

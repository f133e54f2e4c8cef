"""Oracles that know no planner: Spot's own verdict on a finite word or a lasso word; a run's letters read from physics."""

from __future__ import annotations

import math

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


def physics_letters(trace, scene, props) -> list[tuple[float, frozenset[str]]]:
    """The letters of a run read from physics alone: for each trace sample, ``object.label`` for each
    object whose centre rests on the table top (within 5 mm of ``table_top + l/2``, within 10° of
    upright) inside a region (the square of side L or the circle of radius R around its centre, as
    the trace recorded it), restricted to ``props``; consecutive repeats dropped. Returns
    ``(time, letter)`` at each change. Knows no executor: only sample positions and the scene."""
    a = trace.arrays
    objects, locations = list(trace.meta["objects"]), list(trace.meta["locations"])
    rest_z = scene.table_top + scene.object_size / 2.0
    out: list[tuple[float, frozenset[str]]] = []
    for i, t in enumerate(a["time"]):
        letter = set()
        for k, o in enumerate(objects):
            p, q = a["object_position"][i, k], a["object_quaternion"][i, k]
            up_z = 1.0 - 2.0 * (q[1] ** 2 + q[2] ** 2)  # the body z axis's vertical component
            if abs(p[2] - rest_z) > 0.005 or up_z < math.cos(math.radians(10.0)):
                continue
            for j, loc in enumerate(locations):
                d = p[:2] - a["region_center"][i, j, :2]
                inside = (max(abs(d)) <= scene.side_of(loc) / 2.0 if scene.region_shape == "square"
                          else math.hypot(*d) <= scene.radius_of(loc))
                if inside:
                    letter.add(f"{o}.{scene.label_of(loc)}")
                    break
        x = frozenset(letter) & frozenset(props)
        if not out or out[-1][1] != x:
            out.append((float(t), x))
    return out

"""Planning at scale (issue #24): the placement bound is admissible (never above the exhaustive
distance), the search it guides (with the symmetry of empty locations) stays optimal against the
exhaustive search, ``bound`` plans keep their bound and anytime plans report a proven gap."""

import random
import re

import pytest

import core.planning.anytime as anytime
import core.planning.product as product
from core.bench.scale import cyclic_case, random_case, sorting_case, table_scene
from core.plan import main as plan_cli
from core.planning.abstraction import LOOSE, Abstraction
from core.planning.encoding import Encoding
from core.planning.exhaustive import exhaustive_search
from core.planning.ltl import Automaton
from core.planning.placement_bound import PlacementBound, transfer_lower_bound
from core.planning.planner import THESIS_TASKS, optimality_text, plan_task
from core.planning.product import search
from core.scene import INTER, Location, ObjectSpec, Scene


@pytest.fixture
def placement_only(monkeypatch):
    """The search guided by the placement bound alone (as on large tables), symmetry pruning on."""
    monkeypatch.setattr(product, "RELAXED_LIMIT", -1)


def small_sorting(h: int = 2) -> tuple[Scene, str]:
    """2h objects, the red ones in the blue bin and the blue ones in the red bin (capacity h)."""
    _, scene, formula = sorting_case(2 * h)
    return scene, formula


def random_formula(rng: random.Random, n: int) -> str:
    """Permutations, negative literals, sequences and disjunctions over table_scene(n)."""
    perm = list(range(n))
    rng.shuffle(perm)
    goal = " & ".join(f"o{i}.l{j}" for i, j in enumerate(perm) if rng.random() < 0.8) or "o0.l1"
    a, b = rng.sample(range(n), 2)
    return rng.choice([
        "F({})", "F(({}) & !o{a}.l{a})", "!o{a}.l{b} U ({})", "F(o{a}.l{b} & X F({}))", "F({}) | F(o{b}.l{a} & o{a}.l{b})",
        "F(!o{a}.l{a} & !o{b}.l{b} & X F({}))",
    ]).format(goal, a=a, b=b)


def random_state(rng, scene, a: Automaton):
    """A random decision point of the fast search: placement (some loose), held object (just grasped
    at a location or at inter), gripper location, the automaton state after a random earlier letter."""
    objs, locs = scene.object_names, scene.location_names
    caps = {loc.name: loc.capacity for loc in scene.locations}
    held = rng.choice([None, None, *objs])
    placement = {}
    for o in objs:
        if o == held:
            continue
        free = [loc for loc in locs if sum(1 for v in placement.values() if v == loc) < caps[loc]]
        placement[o] = rng.choice(free) if rng.random() > 0.1 else LOOSE
    A = Abstraction.for_state(scene, placement)
    gripper = rng.choice([*A.locations, INTER])
    start = A.initial_node(placement, held=held, gripper=gripper)
    z = a.step(a.initial, a.letter(A.true_propositions(A.initial_node(), a.propositions)))
    if z is not None and rng.random() < 0.5:
        z = a.step(z, a.letter(rng.sample(a.propositions, min(2, len(a.propositions)))))
    z = None if z is None else a.step(z, a.letter(A.true_propositions(start, a.propositions)))
    return A, start, z


def bound_of(A, a, start, z) -> int:
    enc = Encoding(A, a)
    pl = tuple(enc.loc_index[loc] for loc in start.placement)
    return PlacementBound(enc).value(0 if start.held is None else 1, pl, enc.loc_index[start.ee], z)


# ---- admissibility ---------------------------------------------------------------------------------


def _check_admissible(rng, scene, formulas, states):
    automata = {f: Automaton.from_formula(f) for f in formulas}
    checked = tight = positive = 0
    while checked < states:
        text = rng.choice(formulas)
        a = automata[text]
        A, start, z = random_state(rng, scene, a)
        if z is None or z in a.goal or not a.can_reach_goal(z):
            continue
        ref = exhaustive_search(A, a, start=start, state=z, time_budget=30.0)
        if ref.status != "plan":
            continue
        h = bound_of(A, a, start, z)
        assert h <= ref.edges, (text, start, z, h, ref.edges)
        checked += 1
        positive += h > 0
        tight += h == ref.edges
    return positive, tight


def test_the_placement_bound_never_exceeds_the_exhaustive_distance_on_tables():
    rng = random.Random(5)
    scene = table_scene(3, "t3")
    formulas = [random_formula(rng, 3) for _ in range(12)]
    positive, tight = _check_admissible(rng, scene, formulas, 60)
    assert positive >= 40 and tight >= 10


def test_the_placement_bound_is_admissible_with_capacities_and_on_the_thesis_tasks(scene):
    rng = random.Random(8)
    sorting, formula = small_sorting(2)
    positive, _ = _check_admissible(rng, sorting, [formula, "F(r0.red & X F b1.spot)", "!b0.blue U (r1.red & r0.spot)"], 30)
    assert positive >= 20
    positive, _ = _check_admissible(rng, scene, [THESIS_TASKS[1], THESIS_TASKS[2], THESIS_TASKS[3]], 12)
    assert positive >= 8


def test_the_transfer_lower_bound_counts_one_more_transfer_per_cycle():
    _, s, f = cyclic_case(12)
    assert transfer_lower_bound(s, Automaton.from_formula(f)) == 13
    two_cycles = "F(o0.l1 & o1.l0 & o2.l3 & o3.l2 & o4.l4)"  # two swaps, o4 already in place
    assert transfer_lower_bound(table_scene(5, "t5"), Automaton.from_formula(two_cycles)) == 6
    s, f = small_sorting(3)  # both bins full of the other colour: one closed set
    assert transfer_lower_bound(s, Automaton.from_formula(f)) == 7


# ---- optimality ------------------------------------------------------------------------------------


def test_search_with_the_placement_bound_is_optimal_against_the_exhaustive_search(placement_only):
    rng = random.Random(2)
    plans = 0
    cases = [(table_scene(3, "t3"), random_formula(rng, 3)) for _ in range(14)]
    cases += [(table_scene(4, "t4"), random_case(4, seed=s)[2]) for s in range(3)]
    cases += [small_sorting(2), (small_sorting(2)[0], "F(r0.red & b0.blue & X F r1.spot)")]
    for scene, text in cases:
        a = Automaton.from_formula(text)
        A = Abstraction(scene)
        ref = exhaustive_search(A, a, time_budget=60.0)
        res = search(A, a, time_budget=60.0)
        assert (res.status, res.edges) == (ref.status, ref.edges), text
        if res.status == "plan":
            plans += 1
            assert res.extra["gap"] == 1.0 and res.extra["lower_bound"] == res.edges
    assert plans >= 14


def test_replans_with_the_placement_bound_are_optimal_from_random_states(placement_only):
    rng = random.Random(4)
    scene = table_scene(3, "t3")
    formulas = [random_formula(rng, 3) for _ in range(8)]
    automata = {f: Automaton.from_formula(f) for f in formulas}
    checked = 0
    while checked < 30:
        text = rng.choice(formulas)
        a = automata[text]
        A, start, z = random_state(rng, scene, a)
        if z is None or z in a.goal or not a.can_reach_goal(z):
            continue
        ref = exhaustive_search(A, a, start=start, state=z)
        res = search(A, a, start=start, state=z)
        assert (res.status, res.edges) == (ref.status, ref.edges), (text, start, z)
        checked += 1


def test_empty_locations_alike_are_tried_once_and_the_plan_stays_optimal(placement_only):
    # four empty unnamed locations: one kind, so a place tries one of them (and the start's own)
    locs = (Location("a", "a"), Location("b", "b"), *(Location(f"f{i}", "free") for i in range(4)))
    objs = (ObjectSpec("x", "a"), ObjectSpec("y", "b"))
    s = Scene("swap", "", objs, locs)
    a = Automaton.from_formula("F(x.b & y.a)")
    res = search(Abstraction(s), a)
    ref = exhaustive_search(Abstraction(s), a)
    assert (res.edges, res.extra["gap"]) == (ref.edges, 1.0)


def random_scene(rng: random.Random) -> tuple[Scene, list[str]]:
    """2-4 objects on n+1..n+2 locations with shared labels (several locations per label), some of
    capacity 2; the objects placed at random."""
    n = rng.randint(2, 4)
    labels = ["a", "b", "c", "d"][: rng.randint(2, 4)]
    locs = tuple(Location(f"p{j}", rng.choice(labels), capacity=rng.choice([1, 1, 1, 2])) for j in range(rng.randint(n + 1, n + 2)))
    slots = [loc.name for loc in locs for _ in range(loc.capacity)]
    rng.shuffle(slots)
    return Scene("random", "", tuple(ObjectSpec(f"o{i}", slots[i]) for i in range(n)), locs), labels


def random_scene_formula(rng: random.Random, scene: Scene, labels: list[str]) -> str:
    """Conjunctions of literals (the last object often named by none) in F, U, X, | shapes."""
    objs = [o.name for o in scene.objects]

    def lit() -> str:
        o = rng.choice(objs[:-1] if rng.random() < 0.5 else objs)
        return ("!" if rng.random() < 0.25 else "") + f"{o}.{rng.choice(labels)}"

    shape = rng.choice(["F({})", "F({}) & F({})", "!{} U ({})", "F(({}) & X F({}))", "F({}) | F({})", "F({} & X({}))",
                        "F(({}) & X X({}))"])
    return shape.format(*[" & ".join(lit() for _ in range(rng.randint(1, 3))) for _ in range(shape.count("{}"))])


def test_random_small_scenes_are_planned_optimally_from_their_start_and_random_states(placement_only):
    """Random scenes (shared labels, capacities, unnamed objects) and formulas: the search against
    the exhaustive search from the start and from random states, where also h <= the distance."""
    rng = random.Random(17)
    cases = states = 0
    while cases < 60:
        scene, labels = random_scene(rng)
        text = random_scene_formula(rng, scene, labels)
        a = Automaton.from_formula(text)
        A = Abstraction(scene)
        ref = exhaustive_search(A, a, time_budget=60.0)
        res = search(A, a, time_budget=60.0)
        assert (res.status, res.edges) == (ref.status, ref.edges), (text, scene)
        cases += 1
        for _ in range(3):
            A2, start, z = random_state(rng, scene, a)
            if z is None or z in a.goal or not a.can_reach_goal(z):
                continue
            ref = exhaustive_search(A2, a, start=start, state=z, time_budget=60.0)
            res = search(A2, a, start=start, state=z, time_budget=60.0)
            assert (res.status, res.edges) == (ref.status, ref.edges), (text, start, z)
            if ref.status == "plan":
                assert bound_of(A2, a, start, z) <= ref.edges, (text, start, z)
                states += 1
    assert states >= 30


def test_an_object_no_proposition_names_is_not_carried_between_locations_alike(placement_only, monkeypatch):
    """Unnamed objects on unnamed spots, one named object to swap: with the dominance pruning the
    search explores fewer nodes and finds the exhaustive optimum; without it, the same optimum."""
    locs = (Location("a", "a"), Location("b", "b"), *(Location(f"s{i}", "spot") for i in range(5)))
    objs = (ObjectSpec("x", "a"), ObjectSpec("y", "b"), *(ObjectSpec(f"u{i}", f"s{i}") for i in range(3)))
    s = Scene("clutter", "", objs, locs)
    for text in ("F(x.b & y.a)", "F(u0.b & X F(x.b & y.a))", "F(x.spot & y.spot) & !x.b U y.a"):
        a = Automaton.from_formula(text)
        ref = exhaustive_search(Abstraction(s), a)
        pruned = search(Abstraction(s), a)
        monkeypatch.setattr(product, "SYMMETRY", False)
        plain = search(Abstraction(s), a)
        monkeypatch.setattr(product, "SYMMETRY", True)
        assert pruned.edges == plain.edges == ref.edges and ref.status == "plan", text
        assert pruned.explored <= plain.explored, text
    assert pruned.explored < plain.explored


# ---- bounded and anytime plans ---------------------------------------------------------------------


@pytest.mark.parametrize("w", [1.5, 2.0, 3.0])
def test_bounded_plans_cost_at_most_w_times_the_optimum(w, placement_only):
    rng = random.Random(int(w * 10))
    cases = [small_sorting(3), cyclic_case(8)[1:], random_case(8, seed=1)[1:]]
    cases += [(table_scene(3, "t3"), random_formula(rng, 3)) for _ in range(4)]
    for scene, text in cases:
        a = Automaton.from_formula(text)
        A = Abstraction(scene)
        opt = search(A, a, time_budget=None)
        res = search(A, a, bound=w, time_budget=None)
        assert res.status == opt.status
        if res.status != "plan" or res.edges == 0:
            continue
        assert opt.edges <= res.edges <= w * opt.edges, text
        lb, gap = res.extra["lower_bound"], res.extra["gap"]
        assert lb <= opt.edges and gap == pytest.approx(res.edges / lb) and gap <= w


def test_a_search_that_runs_low_on_time_turns_greedy_and_proves_its_gap(monkeypatch, placement_only):
    scene, text = small_sorting(4)
    a = Automaton.from_formula(text)
    optimum = search(Abstraction(scene), a, time_budget=None).edges
    monkeypatch.setattr(anytime, "ANYTIME_SHARE", 0.0)  # greedy from the first check on
    monkeypatch.setattr(product, "SYMMETRY", False)  # with its orbits it ends before the first check
    res = search(Abstraction(scene), a, time_budget=120.0)
    assert res.status == "plan" and res.extra["greedy"]
    lb = res.extra["lower_bound"]
    assert 0 < lb <= optimum <= res.edges and res.extra["gap"] == pytest.approx(res.edges / lb)
    r = plan_task(scene, text, time_budget=120.0)
    assert r.status == "plan" and r.stats["budget_ended"] and r.stats["lower_bound"] <= optimum
    assert "time budget ran low" in optimality_text(r.stats)


def test_the_cli_takes_a_bound_and_says_how_optimal_the_plan_is(capsys):
    assert plan_cli([THESIS_TASKS[1]]) == 0
    out = capsys.readouterr().out
    assert "29 product edges" in out and "optimal:   proven optimal" in out
    assert plan_cli(["--bound", "2", THESIS_TASKS[1]]) == 0
    out = capsys.readouterr().out
    edges = int(re.search(r"(\d+) product edges", out)[1])
    assert 29 <= edges <= 58 and "optimal:   bound 2: within" in out
    assert plan_cli(["--bound", "0.5", THESIS_TASKS[1]]) == 2
    assert "--bound must be a number >= 1" in capsys.readouterr().err


def test_large_tables_are_planned_optimally():
    """The scale benchmark's goal rows, without timing: N = 16 optimal, N = 20 within 1.5."""
    _, s, f = cyclic_case(16)
    r = plan_task(s, f, time_budget=None)
    assert r.status == "plan" and len(r.plan.transfers) == 17 and r.stats["gap"] == 1.0
    _, s, f = cyclic_case(20)
    r = plan_task(s, f, time_budget=None, bound=1.5)
    assert r.status == "plan" and r.stats["gap"] <= 1.5 and len(r.plan.transfers) >= 21


def test_the_permutation_fast_path_counts_as_the_general_closed_sets(monkeypatch):
    """Placements of permutation tasks counted by the fast path (one allowed location each) and by
    the general greatest closed set and sink components (the fast path switched off)."""
    rng = random.Random(11)
    for n in (4, 6, 9):
        scene = table_scene(n, f"t{n}")
        for _ in range(6):
            perm = list(range(2 * n))
            rng.shuffle(perm)
            a = Automaton.from_formula("F(" + " & ".join(f"o{i}.l{perm[i]}" for i in range(n)) + ")")
            enc = Encoding(Abstraction(scene), a)
            pb = PlacementBound(enc)
            (t,) = pb.targets(a.step(a.initial, 0))
            assert t.single is not None
            for _ in range(20):
                pl = tuple(rng.sample(range(2 * n), n))
                fast = pb._count(t, pl)
                t.single = None
                slow = pb._count(t, pl)
                t.single = tuple((i, ds[0]) for i, ds in t.pos.items())
                assert fast[0] == slow[0] and set(fast[2]) == set(slow[2]) and set(fast[3]) == set(slow[3])
                assert fast[4] == slow[4]


def test_the_bound_after_a_grasp_counted_from_the_placement_before_equals_the_full_count():
    """grasp_value (the count before the grasp, updated in O(1) on permutation cubes) against
    value on the placement after it, on permutations with negative literals and unnamed objects."""
    rng = random.Random(12)
    checked = 0
    for n in (4, 6, 9):
        scene = table_scene(n, f"t{n}")
        for _ in range(6):
            perm = rng.sample(range(2 * n), n)
            lits = [f"o{i}.l{perm[i]}" for i in range(n - 2)] + [f"!o{n - 2}.l{perm[n - 2]}"]  # o(n-1) unnamed
            a = Automaton.from_formula("F(" + " & ".join(lits) + ")")
            enc = Encoding(Abstraction(scene), a)
            pb = PlacementBound(enc)
            z = a.step(a.initial, 0)
            for _ in range(20):
                pl = tuple(rng.sample(range(2 * n), n))
                for i in range(n):
                    child = pl[:i] + (enc.m,) + pl[i + 1 :]
                    assert pb.grasp_value(pl, i, z) == pb.value(1, child, pl[i], z), (perm, pl, i)
                    checked += 1
    assert checked > 1000


def _classes(scene, text):
    from core.planning.symmetry import ObjectClasses

    return ObjectClasses(Encoding(Abstraction(scene), Automaton.from_formula(text))).classes


def test_objects_the_task_treats_alike_are_interchangeable_and_no_others():
    sorting, formula = small_sorting(2)  # r0 r1 b0 b1
    assert _classes(sorting, formula) == ((0, 1), (2, 3))
    assert _classes(sorting, "F(r0.red & X F r1.red)") == ((2, 3),)  # r0 before r1: not alike (b0, b1 unnamed)
    assert _classes(sorting, "F(r0.red & r1.red) & !b0.blue U r0.red") == ()  # r0 named apart, b0 named, b1 alone
    assert _classes(sorting, "F(r0.red & r1.red) & !b0.blue U (r0.red | r1.red)") == ((0, 1),)
    assert _classes(table_scene(4, "t4"), "F(o0.l1 & o1.l0)") == ((2, 3),)  # the unnamed ones


def test_sorting_with_interchangeable_objects_is_optimal_and_explores_less(placement_only, monkeypatch):
    """One state per orbit of interchangeable objects: the exhaustive optimum on small sorting tasks,
    fewer explored nodes than without the symmetry; the large sorting rows proven optimal."""
    for scene, text in (small_sorting(2), (small_sorting(2)[0], "F(r0.red & r1.red & b0.spot) & F(b1.spot)")):
        a = Automaton.from_formula(text)
        ref = exhaustive_search(Abstraction(scene), a, time_budget=60.0)
        orbits = search(Abstraction(scene), a)
        monkeypatch.setattr(product, "SYMMETRY", False)
        plain = search(Abstraction(scene), a)
        monkeypatch.setattr(product, "SYMMETRY", True)
        assert orbits.edges == plain.edges == ref.edges and ref.status == "plan", text
        assert orbits.explored < plain.explored, text
    _, s, f = sorting_case(12)
    r = plan_task(s, f, time_budget=None)
    assert r.status == "plan" and r.stats["gap"] == 1.0 and len(r.plan.transfers) == transfer_lower_bound(s, r.automaton)

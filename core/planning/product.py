"""The product graph P = R x A (thesis §3.3.4) and its shortest path to a good prefix (§3.3.5, §3.4).

A product node is ``(v, z)``; there is an edge ``(v, z) -> (v', z')`` iff ``(v, v')`` is an
abstraction edge and ``z' = delta(z, L(v'))``. The word of a path ``v0 .. vn`` is
``L(v0) L(v1) .. L(vn)`` (the initial node is labelled too, as in LTL semantics). A path is a plan
when its word is a *good prefix*: its automaton state is a goal state (:attr:`Automaton.goal`, the
states whose language is universal; final). A formula whose one-letter word L(v0) is already a good
prefix has the empty plan. A search may start from any observed state: a start node (possibly
holding an object, at any gripper location) and the automaton state reached by the word so far.

:func:`search` is the fast planner; :func:`core.planning.exhaustive.exhaustive_search` the plain breadth-first search over
the product built node by node with the six edge rules of :mod:`core.planning.abstraction` (the reference
that the tests compare plan lengths against).

How :func:`search` stays exact and fast. The letter of a node depends only on the placement, which
changes on two kinds of edges only: GRASP -> HOLD (the object goes to the gripper) and
PLACE -> MOVE (it lands). Between two such edges the robot only moves (MOVE/HOLD self-loops
included) and the automaton reads one letter repeatedly. The search therefore works on *decision
points*: "empty gripper at e" (a MOVE node) and "just grasped at s" (a HOLD node). From a decision
point a macro edge does one whole half transfer (reach the object and grasp it, or carry it to a free
location and place it) and costs its number of abstraction edges, ``dist + 2`` on the star; the
automaton is stepped once per abstraction edge, so an automaton that advances on a repeated letter
(``X``) is followed exactly. A "wait" macro edge (a location self-loop, cost 1) reads the current
letter once more. Every other abstraction path is dominated by these (same letters, no fewer
edges), so the shortest macro path has exactly as many edges as the shortest product path; a test
checks this against :func:`exhaustive_search`. Costs are small integers: A* with a bucket queue,
guided by an admissible heuristic: the relaxed graph of :class:`Heuristic` (exact distances that
forget where objects lie; consistent) when its graph is small (:data:`RELAXED_LIMIT`: the thesis's
searches, unchanged), else the placement bound of :mod:`core.planning.placement_bound` (what must
still move; admissible, not always consistent, so a node found again at a lower cost is reopened
and the first goal popped stays optimal).

**Symmetry and dominance** (with the placement bound only; the thesis's searches are unchanged).
Two placeable locations are of one *kind* when they have the same capacity and every object's
letter bits there are equal; swapping two such locations, both empty, is an automorphism sigma of
the product (star location graph, same capacities, same letters, costs kept) that fixes a state in
which neither holds anything nor the gripper. Two prunings of the place step follow, each keeping
an optimal path (by induction on the remaining distance: a pruned successor is replaced by a kept
path of no greater cost to a state of equal distance):

1. *Empty locations alike are tried once*: of the empty locations d != e of one kind only one
   (sigma maps the others' successors onto its successor).
2. *No move to an equal location*: holding object i at a location e that is now empty, carrying it
   to an empty d != e of e's kind (HOLD to inter, HOLD to d, PLACE, MOVE: letters x, x, x, x') is
   dominated by two waits and putting it back (HOLD wait, HOLD wait, PLACE, MOVE at e: the same
   letters x, x, x, x', the same cost), which ends in sigma of the pruned successor (sigma swapping
   e and d). In particular an object that no proposition names need not move between locations
   that no proposition names. (It may still have to move *off* a location that some object must
   reach, or to free a location of another kind, so that case is not pruned.)

3. *Interchangeable objects are searched once per orbit*: objects that the automaton cannot tell
   apart (:mod:`core.planning.symmetry`, e.g. the red objects of a sorting task) are swapped by an
   automorphism of the product that fixes every automaton state, so a state's key sorts each
   class's locations and the plan is mapped back to the real objects step by step.
"""

from __future__ import annotations

from core.planning.abstraction import Abstraction, Motion, Node
from core.planning.anytime import Weights, optimality
from core.planning.budget import CHECK_EVERY, ProgressFn, SearchResult, Stop, Watch  # noqa: F401 (SearchResult: re-exported)
from core.planning.encoding import Encoding
from core.planning.heuristic import RELAXED_LIMIT, Heuristic, cached_heuristic, relaxed_size, remember
from core.planning.ltl import Automaton
from core.planning.placement_bound import placement_bound
from core.planning.symmetry import object_classes
from core.scene import INTER

SYMMETRY = True
"""The symmetry and dominance prunings of the module doc (with the placement bound); off only to
measure them (the tests compare the explored counts and the optimum with and without)."""


def start_state(automaton: Automaton, abstraction: Abstraction, start: Node, state: int | None = None) -> int | None:
    """The automaton state a search starts in: ``state`` (reached by an observed word that ends
    with the start's letter), or the initial state after reading L(v0)."""
    if state is not None:
        if state not in automaton.states:
            raise ValueError(f"automaton state {state} does not exist (states 0..{automaton.num_states - 1})")
        return state
    return automaton.step(automaton.initial, automaton.letter(abstraction.true_propositions(start, automaton.propositions)))


def search(
    abstraction: Abstraction,
    automaton: Automaton,
    placement: tuple[str, ...] | None = None,
    time_budget: float | None = 10.0,
    cancel=None,
    progress: ProgressFn | None = None,
    heuristic: bool = True,
    start: Node | None = None,
    state: int | None = None,
    bound: float = 1.0,
    anytime: bool = True,
) -> SearchResult:
    """Shortest path to a goal state in the product from ``(v0, z0)`` (see module doc).

    ``v0`` is ``start`` (a MOVE node, or a HOLD node with an object in the gripper, at any
    location), else the empty gripper at ``inter`` over ``placement`` (default: the scene's).
    ``z0`` is ``state`` (the automaton state reached by the word so far, which ends with L(v0)),
    else ``delta(initial, L(v0))``. ``explored`` counts expanded decision points. ``cancel`` is a
    ``threading.Event``; ``progress`` is called with the explored count every CHECK_EVERY
    expansions and at the end.

    ``bound`` W >= 1 runs weighted A* (priority g + W h, nodes reopened): the plan costs at most W
    times the optimum. With ``anytime`` and a time budget, once :data:`ANYTIME_SHARE` of the budget
    is spent without a plan the search turns greedy (priority g + 5 h) to find one in the rest.
    A plan's ``extra`` holds its ``cost``, a proven ``lower_bound`` on the optimum and their ratio
    ``gap`` (:mod:`core.planning.anytime`); a timeout's ``extra`` the lower bound reached.
    """
    watch = Watch(time_budget, cancel, progress)
    weights = Weights(bound, watch, anytime)
    enc = Encoding(abstraction, automaton)
    n, m, inter = enc.n, enc.m, enc.inter
    B = m + 1
    nz = max(1, automaton.num_states)
    step = automaton.step
    goals = automaton.goal
    bits = enc.bits
    if start is None:
        start = Node(Motion.MOVE, INTER, None, tuple(placement or abstraction.placement()))
    if start.action not in (Motion.MOVE, Motion.HOLD) or (start.action is Motion.HOLD) != (start.held is not None):
        raise ValueError(f"a search starts from an empty MOVE node or a HOLD node with an object, not {start}")
    pl0 = tuple(enc.loc_index[loc] for loc in start.placement)
    e0 = enc.loc_index[start.ee]
    ph0 = 0 if start.held is None else 1
    x0 = enc.letter(pl0)
    z0 = start_state(automaton, abstraction, start, state)
    start_node = start
    if z0 is None:
        what = "the initial placement" if state is None else "the word so far"
        return SearchResult("no_plan", explored=0, reason=f"{what} already violates the formula")
    if z0 in goals:
        return SearchResult("plan", path=[(start_node, z0)], explored=0, extra=optimality(0, 0, bound))
    if ph0 == 0:
        aux0 = pl0.index(e0) if e0 in pl0 else n
        hkey0 = (0, z0, x0, aux0)
    else:
        i0 = abstraction.objects.index(start.held)
        aux0 = i0 * (len(automaton.propositions) + 1) + bits[i0][e0].bit_length()
        hkey0 = (4, z0, x0, i0) if e0 == inter else (1, z0, x0, aux0)

    heur = None
    if heuristic and relaxed_size(enc) <= RELAXED_LIMIT:
        try:
            heur = cached_heuristic(enc, hkey0) or Heuristic(enc, hkey0, watch=watch)
        except Stop as stop:
            return SearchResult(stop.status, explored=0)
        if heur.table is not None:
            remember(enc, heur)
    htab = heur.table if heur is not None else None
    # the relaxed graph when it is small (the thesis's searches, unchanged), else the placement
    # bound and the symmetry of empty locations (issue #24); not with resting locations (issue 19):
    # the bound counts a grasp where the object's location is, not the region it lies in
    pb = placement_bound(enc) if heuristic and htab is None and not abstraction.site else None
    pbound = pb.value if pb is not None else None
    pgrasp = pb.grasp_value if pb is not None else None
    K = len(automaton.propositions)
    HA = heur.A if heur is not None else 1
    INF = 1 << 30
    if htab is not None and heur.start not in htab:
        watch.done(0)
        return SearchResult("no_plan", explored=0, extra={"relaxation": True})
    placeable = [j for j, loc in enumerate(abstraction.locations) if loc in abstraction.placeable]
    cap = [abstraction.capacity[loc] for loc in abstraction.locations]
    # empty locations that no object's letter and no capacity tells apart are interchangeable: a
    # place tries one of each kind (the last, as the search without this pruning would pop first);
    # a region whose room the geometry decides (issue 19) is a kind of its own
    kind = [(cap[d], tuple(bits[i][d] for i in range(n)),
             abstraction.locations[d] if abstraction.locations[d] in abstraction.room else None) for d in range(m)]
    placeable_set = frozenset(placeable)
    prune = SYMMETRY and pbound is not None
    site, rooms, may_place, may_grasp = enc.site, enc.rooms, enc.may_place, enc.may_grasp
    pinning = bool(abstraction.room)
    # interchangeable objects (core.planning.symmetry): one state per orbit, keyed by its sorted code;
    # not where a region's room depends on which objects lie in it (issue 19)
    orbit = object_classes(enc) if prune and not pinning else None
    orbit = orbit if orbit else None

    powB = [B**i for i in range(n)]
    code0 = sum(j * powB[i] for i, j in enumerate(pl0))
    best: dict[int, int] = {}  # key -> best g so far
    hval: dict[int, int] = {}  # key -> its heuristic value
    info: dict[int, tuple] = {}  # key -> (phase, placement, code, ee, z, letter, parent key, macro edge)

    def relax(ph, pl, code, e, z, x, aux, g, parent, edge, grasped=None) -> None:
        k = (((code if orbit is None else orbit.code(pl, code, powB)) * B + e) * nz + z) * 2 + ph
        old = best.get(k)
        if old is not None and old <= g:
            return
        hv = hval.get(k)
        if hv is None:
            hv = 0
            if htab is not None:
                if ph == 1 and e == inter:  # holding at inter: only a replan's start and its waits
                    hk = ((((z << K) | x) * HA) + pl.index(inter)) << 3 | 4
                else:
                    hk = ((((z << K) | x) * HA) + aux) << 3 | ph
                hv = htab.get(hk, INF)
            elif pbound is not None:  # object `grasped` just taken from the parent's placement
                hv = pbound(ph, pl, e, z) if grasped is None else pgrasp(info[parent][1], grasped, z)
            hval[k] = hv
        if hv >= INF:
            return
        best[k] = g
        # the last entry: the placement the edge was taken from (the parent's, in the parent's orbit)
        info[k] = (ph, pl, code, e, z, x, aux, parent, edge, None if parent is None else info[parent][1])
        weights.push(g, hv, (g, k))

    def goal_at(c, k, edge) -> None:
        weights.push(c, 0, (-1, (k, edge, c, info[k][1])))

    relax(ph0, pl0, code0, e0, z0, x0, aux0, 0, None, None)
    h_start = hval.get((((code0 if orbit is None else orbit.code(pl0, code0, powB)) * B + e0) * nz + z0) * 2 + ph0, 0)
    explored = 0
    goal = None
    try:
        while True:
            item = weights.pop()
            if item is None:
                break
            g, k = item
            if g < 0:  # a goal entry (-1, (parent key, macro edge, cost))
                goal = k
                break
            if best[k] != g:
                continue
            explored += 1
            if explored % CHECK_EVERY == 0:
                weights.check(explored, best, hval)
            ph, pl, code, e, z, x, aux = info[k][:7]
            # wait: read the current letter once more (a location self-loop), if that changes z
            z1 = step(z, x)
            if z1 is not None and z1 != z:
                if z1 in goals:
                    goal_at(g + 1, k, ("wait",))
                else:
                    relax(ph, pl, code, e, z1, x, aux, g + 1, k, ("wait",))
            if ph == 0:
                # empty gripper at e: reach object i at s (dist moves), GRASP at s, HOLD at s; the
                # moves all read the letter x: the state after 1, 2, 3 of them (stopped at a dead end
                # or a goal) once for all objects
                reach = []
                zz, c = z, g
                for _ in range(3):
                    if zz is not None and zz not in goals:
                        zz = step(zz, x)
                        c += 1
                    reach.append((zz, c))
                for i in range(n):
                    r = pl[i]
                    s = site[r]  # where the gripper grasps it (its own resting location lies in a region)
                    zz, c = reach[0 if e == s else (1 if e == inter else 2)]
                    if zz is None:
                        continue
                    edge = ("grasp", i)
                    if zz in goals:
                        goal_at(c, k, edge)
                        continue
                    if pinning and not may_grasp(i, pl):
                        continue
                    x2 = x & ~bits[i][r]
                    zz = step(zz, x2)
                    if zz is None:
                        continue
                    if zz in goals:
                        goal_at(c + 1, k, edge)
                        continue
                    aux2 = i * (K + 1) + bits[i][r].bit_length()
                    relax(1, pl[:i] + (inter,) + pl[i + 1 :], code + (inter - r) * powB[i], s, zz, x2, aux2, c + 1, k, edge, i)
            else:
                # object i just grasped at e: carry it to a free location d, PLACE, MOVE (empty) at d
                i = pl.index(inter)
                seen_kinds = set()
                targets = []
                # carrying it from an empty location e to another empty one of e's kind is dominated
                # by putting it back (two waits, then place at e: the same letters; see module doc)
                back = kind[e] if prune and e in placeable_set and e not in pl else None
                for d in reversed(placeable):
                    here = pl.count(d)
                    if (not may_place(d, pl)) if rooms else here >= cap[d]:
                        continue
                    if here == 0 and d != e and prune:
                        if kind[d] == back or kind[d] in seen_kinds:
                            continue
                        seen_kinds.add(kind[d])
                    targets.append(d)
                for d in reversed(targets):
                    hops = 1 if d == e else (2 if e == inter else 3)
                    zz, c = z, g
                    for _ in range(hops):
                        zz = step(zz, x)
                        c += 1
                        if zz is None or zz in goals:
                            break
                    if zz is None:
                        continue
                    edge = ("place", d)
                    if zz in goals:
                        goal_at(c, k, edge)
                        continue
                    x2 = x | bits[i][d]
                    zz = step(zz, x2)
                    if zz is None:
                        continue
                    if zz in goals:
                        goal_at(c + 1, k, edge)
                        continue
                    relax(0, pl[:i] + (d,) + pl[i + 1 :], code + (d - inter) * powB[i], d, zz, x2, i, c + 1, k, edge)
    except Stop as stop:
        lb = weights.lower_bound(best, hval, h_start)
        return SearchResult(stop.status, explored=explored, extra={"lower_bound": lb, "bound": bound,
                                                                    "greedy": weights.greedy})
    watch.done(explored)
    if goal is None:
        return SearchResult("no_plan", explored=explored)
    cost = goal[2]
    lb = cost if weights.exact else weights.lower_bound(best, hval, h_start, cost)
    extra = optimality(cost, lb, bound)
    extra["greedy"] = weights.greedy
    return SearchResult("plan", path=_reconstruct(enc, info, goal, start_node, z0, orbit), explored=explored, extra=extra)


def _reconstruct(enc: Encoding, info: dict, goal: tuple, start: Node, z_start: int, orbit=None) -> list[tuple[Node, int]]:
    """Expand the macro edges back into abstraction nodes and replay the automaton on them. With
    interchangeable objects (``orbit``), a grasp taken from a placement of the parent's orbit grasps
    the object of the real placement at the same location (module doc of core.planning.symmetry)."""
    parent, last, _, gen = goal
    chain = [(last, gen)]
    k = parent
    while True:
        p, edge, gen = info[k][7:]
        if p is None:
            break
        chain.append((edge, gen))
        k = p
    chain.reverse()
    _, pl, _, e = info[k][:4]
    inter = enc.inter
    nodes = [start]
    letters = [0]  # the letter of each node (bits of Encoding), the start's already read
    letter, node = enc.letter, enc.node

    def add(action: Motion, ee: int, held: int | None, placement: tuple[int, ...]) -> None:
        nodes.append(node(action, ee, held, placement))
        letters.append(letter(placement))

    for edge, gen in chain:
        if edge[0] == "wait":
            nodes.append(nodes[-1])
            letters.append(letters[-1])
        elif edge[0] == "grasp":
            i = edge[1] if orbit is None else orbit.match(edge[1], gen, pl)
            s = enc.site[pl[i]]
            if e != s:
                if e != inter:
                    add(Motion.MOVE, inter, None, pl)
                add(Motion.MOVE, s, None, pl)
            add(Motion.GRASP, s, None, pl)
            pl = pl[:i] + (inter,) + pl[i + 1 :]
            add(Motion.HOLD, s, i, pl)
            e = s
        else:
            d = edge[1]
            i = pl.index(inter)
            if d != e:
                if e != inter:
                    add(Motion.HOLD, inter, i, pl)
                add(Motion.HOLD, d, i, pl)
            add(Motion.PLACE, d, i, pl)
            pl = pl[:i] + (d,) + pl[i + 1 :]
            add(Motion.MOVE, d, None, pl)
            e = d
    # replay the automaton on the nodes' letters (as label_path, on the integer letters)
    aut = enc.aut
    out = [(start, z_start)]
    z = z_start
    for v, x in zip(nodes[1:], letters[1:]):
        z = None if z is None else aut.step(z, x)
        out.append((v, z))
        if z in aut.goal:
            break
    return out


def label_path(
    abstraction: Abstraction,
    automaton: Automaton,
    nodes: list[Node],
    stop_at_goal: bool = False,
    state: int | None = None,
) -> list[tuple[Node, int | None]]:
    """Pair each node with the automaton state after reading L(v0) .. L(v) (None: no transition).
    With ``state``, the first node is paired with it (a replan's start, its letter already read)."""
    out = []
    z: int | None = automaton.initial
    props = automaton.propositions
    for i, v in enumerate(nodes):
        if i == 0 and state is not None:
            z = state
        else:
            z = None if z is None else automaton.step(z, automaton.letter(abstraction.true_propositions(v, props)))
        out.append((v, z))
        if stop_at_goal and z in automaton.goal:
            break
    return out

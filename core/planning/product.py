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
checks this against :func:`exhaustive_search`. Costs are small integers: Dijkstra with a bucket
queue, guided by an admissible, consistent heuristic (:class:`Heuristic`).
"""

from __future__ import annotations

from core.planning.abstraction import Abstraction, Motion, Node
from core.planning.budget import CHECK_EVERY, ProgressFn, SearchResult, Stop, Watch  # noqa: F401 (SearchResult: re-exported)
from core.planning.encoding import Encoding
from core.planning.heuristic import Heuristic, cached_heuristic, remember
from core.planning.ltl import Automaton
from core.scene import INTER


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
) -> SearchResult:
    """Shortest path to a goal state in the product from ``(v0, z0)`` (see module doc).

    ``v0`` is ``start`` (a MOVE node, or a HOLD node with an object in the gripper, at any
    location), else the empty gripper at ``inter`` over ``placement`` (default: the scene's).
    ``z0`` is ``state`` (the automaton state reached by the word so far, which ends with L(v0)),
    else ``delta(initial, L(v0))``. ``explored`` counts expanded decision points. ``cancel`` is a
    ``threading.Event``; ``progress`` is called with the explored count every CHECK_EVERY
    expansions and at the end.
    """
    watch = Watch(time_budget, cancel, progress)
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
        return SearchResult("plan", path=[(start_node, z0)], explored=0)
    if ph0 == 0:
        aux0 = pl0.index(e0) if e0 in pl0 else n
        hkey0 = (0, z0, x0, aux0)
    else:
        i0 = abstraction.objects.index(start.held)
        aux0 = i0 * (len(automaton.propositions) + 1) + bits[i0][e0].bit_length()
        hkey0 = (4, z0, x0, i0) if e0 == inter else (1, z0, x0, aux0)

    try:
        heur = (cached_heuristic(enc, hkey0) or Heuristic(enc, hkey0, watch=watch)) if heuristic else None
    except Stop as stop:
        return SearchResult(stop.status, explored=0)
    if heur is not None and heur.table is not None:
        remember(enc, heur)
    htab = heur.table if heur is not None else None
    K = len(automaton.propositions)
    HA = heur.A if heur is not None else 1
    INF = 1 << 30
    if htab is not None and heur.start not in htab:
        watch.done(0)
        return SearchResult("no_plan", explored=0, extra={"relaxation": True})
    placeable = [j for j, loc in enumerate(abstraction.locations) if loc in abstraction.placeable]
    cap = [abstraction.capacity[loc] for loc in abstraction.locations]

    powB = [B**i for i in range(n)]
    code0 = sum(j * powB[i] for i, j in enumerate(pl0))
    best: dict[int, int] = {}  # key -> best g (closed keys map to -1)
    info: dict[int, tuple] = {}  # key -> (phase, placement, code, ee, z, letter, parent key, macro edge)
    buckets: list[list] = []

    def push(f: int, item) -> None:
        while len(buckets) <= f:
            buckets.append([])
        buckets[f].append(item)

    def relax(ph, pl, code, e, z, x, aux, g, parent, edge) -> None:
        k = ((code * B + e) * nz + z) * 2 + ph
        old = best.get(k)
        if old is not None and (old < 0 or old <= g):
            return
        if htab is not None:
            if ph == 1 and e == inter:  # holding at inter: only a replan's start and its waits
                hk = ((((z << K) | x) * HA) + pl.index(inter)) << 3 | 4
            else:
                hk = ((((z << K) | x) * HA) + aux) << 3 | ph
            hv = htab.get(hk, INF)
            if hv >= INF:
                return
        else:
            hv = 0
        best[k] = g
        info[k] = (ph, pl, code, e, z, x, aux, parent, edge)
        push(g + hv, (g, k))

    relax(ph0, pl0, code0, e0, z0, x0, aux0, 0, None, None)
    explored = 0
    goal = None
    f = 0
    try:
        while f < len(buckets):
            bucket = buckets[f]
            if not bucket:
                f += 1
                continue
            g, k = bucket.pop()
            if g < 0:  # a goal entry (-1, (parent key, macro edge))
                goal = k
                break
            if best[k] != g:
                continue
            best[k] = -1
            explored += 1
            if explored % CHECK_EVERY == 0:
                watch.check(explored)
            ph, pl, code, e, z, x, aux, _, _ = info[k]
            # wait: read the current letter once more (a location self-loop), if that changes z
            z1 = step(z, x)
            if z1 is not None and z1 != z:
                if z1 in goals:
                    push(g + 1, (-1, (k, ("wait",))))
                else:
                    relax(ph, pl, code, e, z1, x, aux, g + 1, k, ("wait",))
            if ph == 0:
                # empty gripper at e: reach object i at s (dist moves), GRASP at s, HOLD at s
                for i in range(n):
                    s = pl[i]
                    hops = 1 if e == s else (2 if e == inter else 3)
                    zz, c = z, g
                    for _ in range(hops):
                        zz = step(zz, x)
                        c += 1
                        if zz is None or zz in goals:
                            break
                    if zz is None:
                        continue
                    edge = ("grasp", i)
                    if zz in goals:
                        push(c, (-1, (k, edge)))
                        continue
                    x2 = x & ~bits[i][s]
                    zz = step(zz, x2)
                    if zz is None:
                        continue
                    if zz in goals:
                        push(c + 1, (-1, (k, edge)))
                        continue
                    aux2 = i * (K + 1) + bits[i][s].bit_length()
                    relax(1, pl[:i] + (inter,) + pl[i + 1 :], code + (inter - s) * powB[i], s, zz, x2, aux2, c + 1, k, edge)
            else:
                # object i just grasped at e: carry it to a free location d, PLACE, MOVE (empty) at d
                i = pl.index(inter)
                for d in placeable:
                    if pl.count(d) >= cap[d]:
                        continue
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
                        push(c, (-1, (k, edge)))
                        continue
                    x2 = x | bits[i][d]
                    zz = step(zz, x2)
                    if zz is None:
                        continue
                    if zz in goals:
                        push(c + 1, (-1, (k, edge)))
                        continue
                    relax(0, pl[:i] + (d,) + pl[i + 1 :], code + (d - inter) * powB[i], d, zz, x2, i, c + 1, k, edge)
    except Stop as stop:
        return SearchResult(stop.status, explored=explored)
    watch.done(explored)
    if goal is None:
        return SearchResult("no_plan", explored=explored)
    return SearchResult("plan", path=_reconstruct(enc, info, goal, start_node, z0), explored=explored)


def _reconstruct(enc: Encoding, info: dict, goal: tuple, start: Node, z_start: int) -> list[tuple[Node, int]]:
    """Expand the macro edges back into abstraction nodes and replay the automaton on them."""
    parent, last = goal
    chain = [last]
    k = parent
    while True:
        p, edge = info[k][7:]
        if p is None:
            break
        chain.append(edge)
        k = p
    chain.reverse()
    _, pl, _, e = info[k][:4]
    inter = enc.inter
    nodes = [start]
    for edge in chain:
        if edge[0] == "wait":
            nodes.append(nodes[-1])
        elif edge[0] == "grasp":
            i = edge[1]
            s = pl[i]
            if e != s:
                if e != inter:
                    nodes.append(enc.node(Motion.MOVE, inter, None, pl))
                nodes.append(enc.node(Motion.MOVE, s, None, pl))
            nodes.append(enc.node(Motion.GRASP, s, None, pl))
            pl = pl[:i] + (inter,) + pl[i + 1 :]
            nodes.append(enc.node(Motion.HOLD, s, i, pl))
            e = s
        else:
            d = edge[1]
            i = pl.index(inter)
            if d != e:
                if e != inter:
                    nodes.append(enc.node(Motion.HOLD, inter, i, pl))
                nodes.append(enc.node(Motion.HOLD, d, i, pl))
            nodes.append(enc.node(Motion.PLACE, d, i, pl))
            pl = pl[:i] + (d,) + pl[i + 1 :]
            nodes.append(enc.node(Motion.MOVE, d, None, pl))
            e = d
    return label_path(enc.abs, enc.aut, nodes, stop_at_goal=True, state=z_start)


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

"""The product graph P = R x A (thesis §3.3.4) and its shortest path to a good prefix (§3.3.5, §3.4).

A product node is ``(v, z)``; there is an edge ``(v, z) -> (v', z')`` iff ``(v, v')`` is an
abstraction edge and ``z' = delta(z, L(v'))``. The word of a path ``v0 .. vn`` is
``L(v0) L(v1) .. L(vn)`` (the initial node is labelled too, as in LTL semantics). A path is a plan
when its word is a *good prefix*: its automaton state is a goal state (:attr:`Automaton.goal`, the
states whose language is universal; final). A formula whose one-letter word L(v0) is already a good
prefix has the empty plan. A search may start from any observed state: a start node (possibly
holding an object, at any gripper location) and the automaton state reached by the word so far.

:func:`search` is the fast planner; :func:`exhaustive_search` the plain breadth-first search over
the product built node by node with the six edge rules of :mod:`core.abstraction` (the reference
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

import time
from collections import deque
from dataclasses import dataclass, field
from typing import Callable

from core.abstraction import Abstraction, Motion, Node
from core.ltl import Automaton
from core.scene import INTER

ProgressFn = Callable[[int], None]

CHECK_EVERY = 512
"""Explored nodes between two checks of the time budget, the cancel event and progress."""


@dataclass
class SearchResult:
    """What a search returns: ``status`` is "plan", "no_plan", "cancelled" or "timeout"."""

    status: str
    path: list[tuple[Node, int]] | None = None
    """The product path (abstraction node, automaton state) from the initial node."""
    explored: int = 0
    """Search nodes expanded (decision points for :func:`search`, product nodes for the reference)."""
    reason: str | None = None
    extra: dict = field(default_factory=dict)

    @property
    def edges(self) -> int | None:
        return None if self.path is None else len(self.path) - 1


class _Stop(Exception):
    def __init__(self, status: str):
        self.status = status


class _Watch:
    """Time budget, cancellation and progress reporting, checked every CHECK_EVERY nodes."""

    def __init__(self, time_budget: float | None, cancel, progress: ProgressFn | None):
        self.deadline = None if time_budget is None else time.perf_counter() + time_budget
        self.cancel = cancel
        self.progress = progress

    def check(self, explored: int) -> None:
        if self.cancel is not None and self.cancel.is_set():
            raise _Stop("cancelled")
        if self.deadline is not None and time.perf_counter() > self.deadline:
            raise _Stop("timeout")
        if self.progress is not None:
            self.progress(explored)

    def done(self, explored: int) -> None:
        if self.progress is not None:
            self.progress(explored)


# ---- integer encoding shared by the fast search and the heuristic ---------------------------------


class _Encoding:
    """Objects and locations as integers; letter bits per (object, location)."""

    def __init__(self, abstraction: Abstraction, automaton: Automaton):
        self.abs = abstraction
        self.aut = automaton
        self.n = len(abstraction.objects)
        self.m = len(abstraction.locations)
        self.inter = self.m
        self.loc_index = {loc: j for j, loc in enumerate(abstraction.all_locations)}
        bit = {p: 1 << i for i, p in enumerate(automaton.propositions)}
        # bits[i][j]: the letter bit of object i at location j (0 at inter or for unused labels)
        self.bits = [
            [bit.get(f"{o}.{abstraction.label_of[loc]}", 0) if loc != INTER else 0 for loc in abstraction.all_locations]
            for o in abstraction.objects
        ]

    def letter(self, pl: tuple[int, ...]) -> int:
        b = self.bits
        x = 0
        for i, j in enumerate(pl):
            x |= b[i][j]
        return x

    def node(self, action: Motion, ee: int, held: int | None, pl: tuple[int, ...]) -> Node:
        A = self.abs.all_locations
        return Node(action, A[ee], None if held is None else self.abs.objects[held], tuple(A[j] for j in pl))


# ---- heuristic ------------------------------------------------------------------------------------


class Heuristic:
    """An admissible, consistent lower bound on the remaining edges (A* for :func:`search`).

    The relaxation keeps the automaton state ``z`` and the letter ``x`` and forgets the exact
    locations: a relaxed node is ``(phase, z, x, aux)`` where in phase 0 (empty gripper) ``aux`` is
    the object placed last (the end-effector is at its location; ``n`` at the start, end-effector
    at ``inter``) and in phase 1 (just grasped) the held object and the letter bit it had. Its
    macro edges cost exactly what the real ones do: grasping the object placed last costs 2, any
    other 4 (3 from ``inter``); putting the object back costs 2 and restores its bit, carrying it
    elsewhere costs 4 and gives it any of its bits or none. Letters that put more objects on a
    label than its locations hold (the sum of their capacities) are dropped. Every real macro edge maps onto a relaxed one of equal
    cost, so exact relaxed distances (backward Dijkstra over the relaxed nodes reachable from the
    start) form a consistent heuristic, and a start with no relaxed path proves there is no plan.
    A replan holding an object at ``inter`` starts in a kind of its own (placing costs 3 from
    there); a start with the end-effector at a location without object takes ``aux = n`` (grasps
    cost 3 there instead of 4: still a lower bound). With regions that hold several objects, an
    object whose letter bits say it may lie in the same such region as the object placed last is
    grasped at cost 2 too.
    """

    def __init__(self, enc: "_Encoding", start: tuple[int, int, int, int], limit: int = 200_000, watch: "_Watch | None" = None):
        self.enc = enc
        self.table: dict[int, int] | None = None
        self.k = len(enc.aut.propositions)
        self.A = max(enc.n + 1, enc.n * (self.k + 1))
        self.nodes = 0
        self._t0 = time.perf_counter()
        self._watch = watch
        self.start = self.key(*start)
        self._build(self.start, limit)

    def key(self, ph: int, z: int, x: int, aux: int) -> int:
        """The relaxed node of a real decision point (phase ``ph``, see :meth:`_build`)."""
        return ((((z << self.k) | x) * self.A) + aux) << 3 | ph

    def _build(self, start: int, limit: int) -> None:
        enc, aut = self.enc, self.enc.aut
        n, k, A = enc.n, self.k, self.A
        step = aut.step
        acc = aut.goal
        obj_bits = [sorted({b for b in enc.bits[i] if b}) for i in range(n)]
        obj_mask = [sum(bs) for bs in obj_bits]
        obj_targets = [(0, *bs) for bs in obj_bits]
        # labels with fewer locations than objects that may carry them: letter capacity checks
        label_mask: dict[str, int] = {}
        for i in range(n):
            for j, b in enumerate(enc.bits[i]):
                if b:
                    lab = enc.abs.label_of[enc.abs.all_locations[j]]
                    label_mask[lab] = label_mask.get(lab, 0) | b
        caps = []
        for lab, mk in label_mask.items():
            c = sum(enc.abs.capacity[loc] for loc in enc.abs.locations if enc.abs.label_of[loc] == lab)
            if mk.bit_count() > c:
                caps.append((mk, c))

        # regions that hold several objects: the letter bits each object has there (an object
        # grasped from where the last one was placed costs 2 if both may lie in one such region)
        shared = [[enc.bits[i][j] for i in range(n)] for j, loc in enumerate(enc.abs.locations)
                  if enc.abs.capacity[loc] > 1]
        GOAL = -1
        MISS = -2
        delta = aut._delta  # the automaton's transition cache, filled by step() on a miss
        reads_memo: dict[int, tuple[int | None, int]] = {}

        def reads(z: int, x: int, hops: int) -> tuple[int | None, int]:
            """Read x ``hops`` (1-3) times from z: (state, reads) or (GOAL, reads) or (None, reads)."""
            zz, c = z, 0
            for _ in range(hops):
                zz = step(zz, x)
                c += 1
                if zz is None:
                    break
                if zz in acc:
                    zz = GOAL
                    break
            r = reads_memo[(((z << k) | x) << 2) | hops] = (zz, c)
            return r

        fits: dict[int, bool] = {}

        def fit(x2: int) -> bool:
            ok = fits.get(x2)
            if ok is None:
                ok = fits[x2] = all((x2 & mk).bit_count() <= cap for mk, cap in caps)
            return ok

        # Node kinds (low 3 bits): 0 empty gripper (aux: object placed last, n: the end-effector
        # is at no object), 1 just grasped (aux: held object and its former bit), 2 "grasp any
        # object from a location" (aux 0), 3 "carry held object i elsewhere" (aux i), 4 "holding
        # object i at inter" (aux i: a replan that starts with an object in the gripper at inter).
        # Kinds 2 and 3 are shared by all nodes with the same (z, x) and are entered at cost 0:
        # fewer edges, same distances.
        stack = [start]
        pred: dict[int, list] = {GOAL: [], start: []}
        xmask = (1 << k) - 1
        k1 = k + 1
        watch = self._watch
        count = 0
        while stack:
            count += 1
            if count & 4095 == 0:
                if len(pred) > limit:
                    return
                if watch is not None:
                    watch.check(0)
            u = stack.pop()
            ph = u & 7
            aux = (u >> 3) % A
            zx = (u >> 3) // A
            z, x = zx >> k, zx & xmask
            out = []
            if ph < 2 or ph == 4:
                z1 = delta.get(zx, MISS)
                if z1 == MISS:
                    z1 = step(z, x)
                if z1 is not None and z1 != z:
                    out.append(GOAL if z1 in acc else ((((z1 << k) | x) * A + aux) << 3) | ph)
                    out.append(1)
            if ph == 0 or ph == 2:
                if ph == 0:
                    if aux < n:
                        grasps = ((aux, 1),)
                        if shared:  # objects that may lie in the same shared region: grasped as cheaply
                            grasps += tuple((j, 1) for j in range(n) if j != aux and any(
                                x & obj_mask[aux] == ba[aux] and x & obj_mask[j] == ba[j] for ba in shared))
                        out.append((zx * A) << 3 | 2)
                        out.append(0)
                    else:
                        grasps = tuple((i, 2) for i in range(n))
                else:
                    grasps = tuple((i, 3) for i in range(n))
                for i, hops in grasps:
                    r = reads_memo.get((zx << 2) | hops)
                    zz, c = r if r is not None else reads(z, x, hops)
                    if zz is None:
                        continue
                    if zz == GOAL:
                        out.append(GOAL)
                        out.append(c)
                        continue
                    x2 = x & ~obj_mask[i]
                    z2 = delta.get((zz << k) | x2, MISS)
                    if z2 == MISS:
                        z2 = step(zz, x2)
                    if z2 is None:
                        continue
                    out.append(GOAL if z2 in acc else ((((z2 << k) | x2) * A + i * k1 + (x & obj_mask[i]).bit_length()) << 3) | 1)
                    out.append(c + 1)
            else:
                if ph == 1:
                    i, bidx = divmod(aux, k1)
                    hops, targets = 1, ((1 << (bidx - 1)) if bidx else 0,)
                    out.append(((zx * A + i) << 3) | 3)
                    out.append(0)
                elif ph == 3:
                    i = aux
                    hops, targets = 3, obj_targets[i]
                else:
                    i = aux
                    hops, targets = 2, obj_targets[i]
                r = reads_memo.get((zx << 2) | hops)
                zz, c = r if r is not None else reads(z, x, hops)
                if zz == GOAL:
                    out.append(GOAL)
                    out.append(c)
                elif zz is not None:
                    for bb in targets:
                        x2 = x | bb
                        if caps and bb and not fit(x2):
                            continue
                        z2 = delta.get((zz << k) | x2, MISS)
                        if z2 == MISS:
                            z2 = step(zz, x2)
                        if z2 is None:
                            continue
                        out.append(GOAL if z2 in acc else (((z2 << k) | x2) * A + i) << 3)
                        out.append(c + 1)
            for j in range(0, len(out), 2):
                v = out[j]
                p = pred.get(v)
                if p is None:
                    pred[v] = [u, out[j + 1]]
                    stack.append(v)
                else:
                    p.append(u)
                    p.append(out[j + 1])
        self.nodes = len(pred) - 1
        self.forward_seconds = time.perf_counter() - self._t0
        dist: dict[int, int] = {}
        buckets: list[list[int]] = [[GOAL]]
        c = 0
        while c < len(buckets):
            for v in buckets[c]:
                if v in dist:
                    continue
                dist[v] = c
                p = pred.get(v)
                if p is None:
                    continue
                for j in range(0, len(p), 2):
                    u = p[j]
                    if u not in dist:
                        cw = c + p[j + 1]
                        while len(buckets) <= cw:
                            buckets.append([])
                        buckets[cw].append(u)
            c += 1
        self.table = dist


def _signature(enc: "_Encoding") -> tuple:
    """What a relaxed graph depends on besides its start: objects, each object's letter bits at the
    labelled locations and the number of locations per label (loose locations add none)."""
    labels = tuple(sorted((loc, enc.abs.label_of[loc]) for loc in enc.abs.locations if enc.abs.label_of[loc] is not None))
    return (enc.abs.objects, labels)


def _cached_heuristic(enc: "_Encoding", start: tuple[int, int, int, int]) -> "Heuristic | None":
    """A heuristic built earlier for this automaton whose relaxed graph contains ``start``.

    Its relaxed graph is closed under successors, so it contains everything reachable from
    ``start`` and its distances are exactly those a fresh build from ``start`` would compute: a
    replan (:class:`core.taskloop.TaskLoop`) reuses the first plan's work when it can.
    """
    for heur in getattr(enc.aut, "_heuristics", {}).get(_signature(enc), ()):
        key = heur.key(*start)
        if key in heur.table:
            heur.start = key
            return heur
    return None


def _remember(enc: "_Encoding", heur: "Heuristic", keep: int = 4) -> None:
    cache = enc.aut.__dict__.setdefault("_heuristics", {})
    kept = cache.setdefault(_signature(enc), [])
    if heur not in kept:
        kept.insert(0, heur)
        del kept[keep:]


# ---- fast search ----------------------------------------------------------------------------------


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
    watch = _Watch(time_budget, cancel, progress)
    enc = _Encoding(abstraction, automaton)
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
        heur = (_cached_heuristic(enc, hkey0) or Heuristic(enc, hkey0, watch=watch)) if heuristic else None
    except _Stop as stop:
        return SearchResult(stop.status, explored=0)
    if heur is not None and heur.table is not None:
        _remember(enc, heur)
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
    except _Stop as stop:
        return SearchResult(stop.status, explored=explored)
    watch.done(explored)
    if goal is None:
        return SearchResult("no_plan", explored=explored)
    return SearchResult("plan", path=_reconstruct(enc, info, goal, start_node, z0), explored=explored)


def _reconstruct(enc: _Encoding, info: dict, goal: tuple, start: Node, z_start: int) -> list[tuple[Node, int]]:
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


# ---- reference: exhaustive breadth-first search ---------------------------------------------------


def exhaustive_search(
    abstraction: Abstraction,
    automaton: Automaton,
    placement: tuple[str, ...] | None = None,
    time_budget: float | None = None,
    cancel=None,
    progress: ProgressFn | None = None,
    start: Node | None = None,
    state: int | None = None,
) -> SearchResult:
    """Plain breadth-first search of the full product, built node by node with the six edge rules
    (:meth:`Abstraction.successors`) and the labelling of :meth:`Abstraction.true_propositions`,
    from the same starts as :func:`search` (``start``, ``state``).

    Slow (one Python tuple per product node) but obviously right: the reference for optimality.
    """
    watch = _Watch(time_budget, cancel, progress)
    props = automaton.propositions
    letter_cache: dict[tuple[str, ...], int] = {}

    def letter(v: Node) -> int:
        x = letter_cache.get(v.placement)
        if x is None:
            x = letter_cache[v.placement] = automaton.letter(abstraction.true_propositions(v, props))
        return x

    v0 = start or Node(Motion.MOVE, INTER, None, tuple(placement or abstraction.placement()))
    z0 = start_state(automaton, abstraction, v0, state)
    if z0 is None:
        return SearchResult("no_plan", explored=0)
    start = (v0, z0)
    parent: dict[tuple[Node, int], tuple[Node, int] | None] = {start: None}
    queue = deque([start])
    explored = 0
    goal = start if z0 in automaton.goal else None
    try:
        while queue and goal is None:
            u = queue.popleft()
            explored += 1
            if explored % (CHECK_EVERY * 16) == 0:
                watch.check(explored)
            v, z = u
            for w in abstraction.successors(v):
                z2 = automaton.step(z, letter(w))
                if z2 is None:
                    continue
                p = (w, z2)
                if p in parent:
                    continue
                parent[p] = u
                if z2 in automaton.goal:
                    goal = p
                    break
                queue.append(p)
    except _Stop as stop:
        return SearchResult(stop.status, explored=explored)
    watch.done(explored)
    if goal is None:
        return SearchResult("no_plan", explored=explored)
    path = [goal]
    while parent[path[-1]] is not None:
        path.append(parent[path[-1]])
    path.reverse()
    return SearchResult("plan", path=path, explored=explored)

"""A placement-aware admissible heuristic for the fast search (issue #24): what any plan must still
move, counted as in sorting with a buffer.

The relaxed heuristic of :mod:`core.planning.heuristic` keeps the automaton and forgets where the
objects lie; its graph grows with the letters (2^N for a task that names N objects). This bound
keeps the placement and forgets the automaton, except for the letters that may end a plan.

**Final cubes.** A plan ends when the automaton enters a goal state; the last letter read sits on
an edge ``q -> q'`` with ``q`` not a goal state reachable from the current state ``z`` and ``q'`` a
goal state, so the final placement satisfies one cube ``(pos, neg)`` of such an edge: every
proposition of ``pos`` true, every one of ``neg`` false. :meth:`PlacementBound.targets` lists these
cubes per ``z`` (dominated and physically impossible ones dropped: two labels for one object, more
objects on a label than its locations hold). ``h = min`` over the cubes of a lower bound on the
edges that reach a placement satisfying the cube, so ``h`` is admissible if each term is.

**Counting (one cube).** An object with a positive literal ``o.l`` must end at a location labelled
``l`` (its *allowed* locations); one with only negative literals must end outside their labels or
in the gripper. A placed object that violates its literal is *misplaced* and needs a transfer of
its own. A *closed set* is a set S of misplaced positive objects whose allowed locations are all
full, held only by members of S: the first member to move cannot go to an allowed location, so it
moves twice. Disjoint closed sets each add a transfer; the most disjoint ones are the sink strongly
connected components of "i -> j: j occupies an allowed location of i" on the greatest closed set.
(This is the classic bound for sorting with a buffer: each cycle of a permutation costs one extra
move.) A single transfer lowers this count G by at most one: a member of a closed set has every
allowed location full, so it moves to a non-allowed one (it stays misplaced and breaks at most its
own component); any other object frees a location no closed set points to.

**Edges.** A transfer of a misplaced object is a grasp half (reach, GRASP, HOLD: 2 edges at the
gripper's location, 3 from ``inter``, else 4) and a place half to a different location (4 edges, 3
from ``inter``). The plan ends right after a place or right after a grasp (the letter changes only
there), so the last transfer may be a grasp only, if it takes a misplaced negative object into the
gripper (4 edges saved). After the first transfer a grasp costs 4: it costs 2 only at the location
just placed into, which with capacity 1 holds only the object just placed, and grasping that one
again is dominated in the placement relaxation (carry it to the second destination at once: the same
placement at the same gripper location, 6 edges fewer). With locations of capacity > 1 later grasps
are counted at 2. The first grasp is counted at 2 only for a counted object at the gripper's location
that could make progress (not blocked, or in a closed component): moving a blocked object elsewhere
leaves G as it is, so that move is not one of the G. With the empty gripper (phase 0)::

    h = g_first + (G - 1) * g_later + 4 * G - 4 * [a negative object is misplaced]

and with object ``i`` just grasped (phase 1) its place half first (2 back where it was grasped, if
allowed, 3 from ``inter``, else 4; if ``i`` is positive and its allowed locations are all full it is
put down elsewhere and moves once more, a transfer counted with the others)::

    h = place_i + G' * (g_later + 4) - 4 * [a negative object is misplaced]

Every term bounds the relaxed optimum from below, and the relaxed optimum bounds the real one (every
real plan is a relaxed one of the same cost), so ``h`` is admissible; it is not always consistent
(the search reopens nodes, :func:`core.planning.product.search`). The tests check it against the
exhaustive distances on random states.
"""

from __future__ import annotations

from core.planning.encoding import Encoding

INF = 1 << 30


class Target:
    """One final cube, per object: ``pos[i]`` the allowed locations (positive literal), ``neg[i]``
    the forbidden locations (negative literals only)."""

    __slots__ = ("pos", "neg", "single", "target")

    def __init__(self, pos: dict[int, tuple[int, ...]], neg: dict[int, frozenset[int]], cap: list[int]):
        self.pos = pos
        self.neg = neg
        self.single = None
        """``((i, d), ...)`` when every positive object has one allowed location ``d`` and it holds
        one object (permutations): the counting's fast path."""
        self.target: dict[int, int] = {}
        """``{i: d}`` of :attr:`single`."""
        if all(len(ds) == 1 and cap[ds[0]] == 1 for ds in pos.values()):
            self.single = tuple((i, ds[0]) for i, ds in pos.items())
            self.target = dict(self.single)


class PlacementBound:
    """h(phase, placement, gripper location, automaton state) of the module doc, on the integer
    encoding of :class:`Encoding` (locations by index, ``inter`` = m)."""

    def __init__(self, enc: Encoding):
        self.enc = enc
        self.m = enc.m
        self.n = enc.n
        A = enc.abs
        self.cap = [A.capacity[loc] for loc in A.locations]
        self.shared = any(c > 1 for c in self.cap)
        self.g_later = 2 if self.shared else 4
        props = enc.aut.propositions
        obj_index = {o: i for i, o in enumerate(A.objects)}
        self.locs_of_label: dict[str, tuple[int, ...]] = {}
        for j, loc in enumerate(A.locations):
            lab = A.label_of[loc]
            if lab is not None:
                self.locs_of_label.setdefault(lab, ())
                self.locs_of_label[lab] += (j,)
        self.prop = []  # bit -> (object index, label) or None
        for p in props:
            o, _, lab = p.partition(".")
            self.prop.append((obj_index[o], lab) if o in obj_index else None)
        self._targets: dict[int, tuple[Target, ...]] = {}
        self._grasp_ctx = None  # (placement, z, per-cube counts) of the last grasp_value call

    # ---- the final cubes per automaton state ----
    def targets(self, z: int) -> tuple[Target, ...]:
        t = self._targets.get(z)
        if t is None:
            t = self._targets[z] = self._build_targets(z)
        return t

    def _build_targets(self, z: int) -> tuple[Target, ...]:
        aut = self.enc.aut
        goal = aut.goal
        seen = {z}
        stack = [z]
        cubes = set()
        while stack:
            q = stack.pop()
            for e in aut.out_edges(q):
                if e.dst in goal:
                    cubes.update(e.cubes)
                elif e.dst not in seen:
                    seen.add(e.dst)
                    stack.append(e.dst)
        cubes = sorted(cubes, key=lambda c: (c[0] | c[1]).bit_count())
        kept: list[tuple[int, int]] = []
        for p, n in cubes:  # drop a cube that asks all another one asks and more (its bound is no lower)
            if not any(p & p2 == p2 and n & n2 == n2 for p2, n2 in kept):
                kept.append((p, n))
        out = []
        for p, n in kept:
            t = self._compile(p, n)
            if t is not None:
                out.append(t)
        return tuple(out)

    def _compile(self, pos: int, neg: int) -> Target | None:
        """The cube as allowed / forbidden locations per object; None if no placement meets it."""
        want: dict[int, str] = {}
        avoid: dict[int, set[str]] = {}
        for b, what in enumerate(self.prop):
            if what is None:
                if pos >> b & 1:
                    return None
                continue
            i, lab = what
            if pos >> b & 1:
                if want.setdefault(i, lab) != lab:
                    return None  # one object at two labels
            elif neg >> b & 1:
                avoid.setdefault(i, set()).add(lab)
        per_label: dict[str, int] = {}
        for i, lab in want.items():
            if lab in avoid.get(i, ()):
                return None
            per_label[lab] = per_label.get(lab, 0) + 1
        for lab, k in per_label.items():
            if k > sum(self.cap[j] for j in self.locs_of_label.get(lab, ())):
                return None  # more objects on a label than its locations hold
        pos_locs = {i: self.locs_of_label.get(lab, ()) for i, lab in want.items()}
        neg_locs = {i: frozenset(j for lab in labs for j in self.locs_of_label.get(lab, ()))
                    for i, labs in avoid.items() if i not in want}
        return Target(pos_locs, neg_locs, self.cap)

    # ---- the bound ----
    def value(self, ph: int, pl: tuple[int, ...], e: int, z: int) -> int:
        """Lower bound on the remaining edges from a decision point: phase ``ph`` (0 empty gripper
        at ``e``, 1 the object at ``inter`` in ``pl`` just grasped at ``e``), automaton state ``z``."""
        best = INF
        for t in self.targets(z):
            v = self._value(t, ph, pl, e)
            if v < best:
                best = v
                if v == 0:
                    break
        return best

    def grasp_value(self, pl: tuple[int, ...], i: int, z: int) -> int:
        """``value(1, pl with object i at inter, pl[i], z)``: object ``i`` just grasped from the
        placement ``pl`` (empty gripper). The count of ``pl`` is shared by all the grasps of one
        expansion; on a permutation cube each grasp is then O(1): taking ``i`` off its location
        makes it not misplaced and breaks the one cycle it may lie on (the graph "j -> the object on
        j's location" has one successor per object, so no other cycle changes), so
        ``G' = G - [i misplaced] - [i on a cycle]``; its place half is counted as in :meth:`_value`."""
        ctx = self._grasp_ctx
        if ctx is None or ctx[0] is not pl or ctx[1] != z:
            targets = self.targets(z)
            counts = [self._count_single(t, pl) if t.single is not None else None for t in targets]
            ctx = self._grasp_ctx = (pl, z, targets, counts, frozenset(pl))
        _, _, targets, counts, occupied = ctx
        m, s = self.m, pl[i]
        best = INF
        child = None
        for t, cnt in zip(targets, counts):
            if cnt is None:
                if child is None:
                    child = pl[:i] + (m,) + pl[i + 1 :]
                v = self._value(t, 1, child, s)
            else:
                v = self._grasp_single(t, cnt, i, s, occupied)
            if v < best:
                best = v
                if v == 0:
                    break
        return best

    def _grasp_single(self, t: Target, cnt, i: int, s: int, occupied: frozenset) -> int:
        """:meth:`_value` of phase 1 after grasping ``i`` at ``s``, from the count ``cnt`` of the
        placement before (:meth:`_count_single`) and its occupied locations."""
        G, mis_neg, _, _, closed = cnt
        m = self.m
        last = 4 if mis_neg else 0
        d = t.target.get(i)
        if d is not None:  # positive: its one allowed location d
            G -= (s != m and s != d) + (i in closed)
            if s != d and d in occupied:  # d full: put down elsewhere first, moved once more later
                G += 1
                place = 3 if s == m else 2
            elif s == d:
                place = 2
            else:
                place = 3 if s == m else 4
            return place + G * (self.g_later + 4) - last
        bad = t.neg.get(i)
        if bad is not None and s in bad:  # a misplaced negative object, now in the gripper
            G -= 1
            last = 4 if len(mis_neg) > 1 else 0
        if G == 0:
            return 0
        return (3 if s == m else 2) + G * (self.g_later + 4) - last

    def transfers(self, pl: tuple[int, ...], z: int) -> int | None:
        """Lower bound on the transfers left with the empty gripper over ``pl`` (None: no plan)."""
        best = None
        for t in self.targets(z):
            g = self._count(t, pl)[0]
            best = g if best is None else min(best, g)
        return best

    def _count(self, t: Target, pl: tuple[int, ...]):
        """(G, misplaced negative objects, blocked, objects in closed components) of the module doc,
        for the placed objects of ``pl``."""
        m, cap = self.m, self.cap
        if t.single is not None:
            return self._count_single(t, pl)
        count = [0] * (m + 1)
        for j in pl:
            count[j] += 1
        mis_pos = [i for i, allowed in t.pos.items() if pl[i] != m and pl[i] not in allowed]
        mis_neg = [i for i, bad in t.neg.items() if pl[i] in bad]
        blocked = {i for i in mis_pos if all(count[d] >= cap[d] for d in t.pos[i])}
        closed, extras = self._closed_components(t, pl, blocked) if blocked else (set(), 0)
        return len(mis_pos) + len(mis_neg) + extras, mis_neg, mis_pos, blocked, closed

    def _count_single(self, t: Target, pl: tuple[int, ...]):
        """:meth:`_count` when each positive object has one allowed location of capacity 1: "i -> j"
        has one successor, so the greatest closed set is what reaches a cycle of blocked objects and
        its sink components are those cycles (the cycles of a permutation)."""
        m = self.m
        occ = [-1] * (m + 1)
        for i, j in enumerate(pl):
            occ[j] = i
        nxt = {}
        mis_pos = []
        for i, d in t.single:
            j = pl[i]
            if j != m and j != d:
                mis_pos.append(i)
                if occ[d] >= 0:
                    nxt[i] = occ[d]
        mis_neg = [i for i, bad in t.neg.items() if pl[i] in bad]
        state: dict[int, int] = {}  # 0 on the walk now, 1 walked before
        closed: set[int] = set()
        cycles = 0
        for root in nxt:
            walk = []
            v = root
            while v in nxt and v not in state:
                state[v] = 0
                walk.append(v)
                v = nxt[v]
            if state.get(v) == 0:
                closed.update(walk[walk.index(v):])
                cycles += 1
            for u in walk:
                state[u] = 1
        return len(mis_pos) + len(mis_neg) + cycles, mis_neg, mis_pos, nxt, closed

    def _closed_components(self, t: Target, pl, blocked: set[int]):
        """(members of sink components, number of sink components) of the greatest closed set."""
        at: dict[int, list[int]] = {}
        for i, j in enumerate(pl):
            at.setdefault(j, []).append(i)
        succ = {i: [o for d in t.pos[i] for o in at.get(d, ())] for i in blocked}
        # the greatest closed set: drop every member with a successor outside, and its predecessors
        pred: dict[int, list[int]] = {}
        for i, s in succ.items():
            for o in s:
                pred.setdefault(o, []).append(i)
        core = set(blocked)
        drop = [i for i in blocked if any(o not in blocked for o in succ[i])]
        core.difference_update(drop)
        while drop:
            for u in pred.get(drop.pop(), ()):
                if u in core:
                    core.discard(u)
                    drop.append(u)
        if not core:
            return set(), 0
        # strongly connected components (Tarjan, iterative) of succ on the core; count the sinks
        index: dict[int, int] = {}
        low: dict[int, int] = {}
        comp: dict[int, int] = {}
        stack: list[int] = []
        on: set[int] = set()
        counter = 0
        ncomp = 0
        for root in sorted(core):
            if root in index:
                continue
            work = [(root, 0)]
            while work:
                v, k = work.pop()
                if k == 0:
                    index[v] = low[v] = counter
                    counter += 1
                    stack.append(v)
                    on.add(v)
                nxt = succ[v]
                if k < len(nxt):
                    work.append((v, k + 1))
                    w = nxt[k]
                    if w not in index:
                        work.append((w, 0))
                    elif w in on:
                        low[v] = min(low[v], index[w])
                    continue
                if low[v] == index[v]:
                    while True:
                        w = stack.pop()
                        on.discard(w)
                        comp[w] = ncomp
                        if w == v:
                            break
                    ncomp += 1
                if work:
                    u = work[-1][0]
                    low[u] = min(low[u], low[v])
        sink = [True] * ncomp
        for v in core:
            for w in succ[v]:
                if comp[w] != comp[v]:
                    sink[comp[v]] = False
        members = {v for v in core if sink[comp[v]]}
        return members, sum(sink)

    def _value(self, t: Target, ph: int, pl: tuple[int, ...], e: int) -> int:
        m = self.m
        G, mis_neg, mis_pos, blocked, closed = self._count(t, pl)
        last = 4 if mis_neg else 0
        if ph == 0:
            if G == 0:
                return 0
            g_first = 3 if e == m else 4
            if e != m and g_first > 2:
                for i in mis_neg:
                    if pl[i] == e:
                        g_first = 2
                for i in mis_pos:
                    if pl[i] == e and (i not in blocked or i in closed):
                        g_first = 2
            return g_first + (G - 1) * self.g_later + 4 * G - last
        held = pl.index(m)
        allowed = t.pos.get(held)
        if allowed is None:  # negative or no literal: it may stay in the gripper
            if G == 0:
                return 0
            place = 3 if e == m else 2
        else:
            free = [d for d in allowed if pl.count(d) < self.cap[d]]
            if not free:  # put down elsewhere first, moved once more later
                G += 1
                place = 3 if e == m else 2
            elif e in free:
                place = 2
            else:
                place = 3 if e == m else 4
        return place + G * (self.g_later + 4) - last


def placement_bound(enc: Encoding) -> PlacementBound:
    """The bound for this encoding, kept on its automaton (a replan reuses its final cubes)."""
    A = enc.abs
    key = (A.objects, A.locations, tuple(A.label_of[loc] for loc in A.locations), tuple(A.capacity[loc] for loc in A.locations))
    cache = enc.aut.__dict__.setdefault("_placement_bounds", {})
    pb = cache.get(key)
    if pb is None:
        if len(cache) > 8:
            cache.clear()
        pb = cache[key] = PlacementBound(enc)
    return pb


def transfer_lower_bound(scene, automaton) -> int | None:
    """Lower bound on the transfers a plan of ``automaton`` on ``scene`` needs from its initial
    placement (the count G of :mod:`core.planning.placement_bound`; None: no final cube can be met)."""
    from core.planning.abstraction import Abstraction
    from core.planning.product import start_state

    A = Abstraction(scene)
    enc = Encoding(A, automaton)
    start = A.initial_node()
    z = start_state(automaton, A, start)
    if z is None:
        return None
    if z in automaton.goal:
        return 0
    pl = tuple(enc.loc_index[loc] for loc in start.placement)
    return PlacementBound(enc).transfers(pl, z)

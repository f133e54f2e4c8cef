"""The fast search's admissible, consistent heuristic (A*, :func:`core.planning.product.search`): exact
distances in a relaxation that keeps the automaton state and the letter and forgets where objects
lie; kept per automaton so a replan reuses it."""

from __future__ import annotations

import time

from core.planning.budget import Watch
from core.planning.encoding import Encoding

RELAXED_LIMIT = 10_000
"""Largest estimated relaxed graph (:func:`relaxed_size`) that the search builds; beyond it the
placement bound guides the search alone (thesis tasks 1-4: at most about 9,000)."""


def relaxed_size(enc: "Encoding") -> int:
    """An estimate of the relaxed graph's size: automaton states x letters x objects, the letters
    counted as the product over objects of (1 + the object's letter bits) (one label at a time)."""
    size = max(1, enc.aut.num_states) * (enc.n + 1)
    for row in enc.bits:
        size *= 1 + len({b for b in row if b})
    return size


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

    def __init__(self, enc: "Encoding", start: tuple[int, int, int, int], limit: int = 200_000, watch: "Watch | None" = None):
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


def _signature(enc: "Encoding") -> tuple:
    """What a relaxed graph depends on besides its start: objects, each object's letter bits at the
    labelled locations and the number of locations per label (loose locations add none)."""
    labels = tuple(sorted((loc, enc.abs.label_of[loc]) for loc in enc.abs.locations if enc.abs.label_of[loc] is not None))
    return (enc.abs.objects, labels)


def cached_heuristic(enc: "Encoding", start: tuple[int, int, int, int]) -> "Heuristic | None":
    """A heuristic built earlier for this automaton whose relaxed graph contains ``start``.

    Its relaxed graph is closed under successors, so it contains everything reachable from
    ``start`` and its distances are exactly those a fresh build from ``start`` would compute: a
    replan (:class:`core.execution.taskloop.TaskLoop`) reuses the first plan's work when it can.
    """
    for heur in getattr(enc.aut, "_heuristics", {}).get(_signature(enc), ()):
        key = heur.key(*start)
        if key in heur.table:
            heur.start = key
            return heur
    return None


def remember(enc: "Encoding", heur: "Heuristic", keep: int = 4) -> None:
    cache = enc.aut.__dict__.setdefault("_heuristics", {})
    kept = cache.setdefault(_signature(enc), [])
    if heur not in kept:
        kept.insert(0, heur)
        del kept[keep:]

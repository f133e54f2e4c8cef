"""Interchangeable objects (issue #24): objects the task treats alike are searched once per orbit.

Two objects ``i`` and ``j`` are *interchangeable* when swapping them maps the automaton to itself
with every state fixed: for each label ``l``, ``i.l`` is a proposition iff ``j.l`` is, and with the
bits of ``i.l`` and ``j.l`` exchanged (the letter map sigma) every state keeps the same cubes per
successor (checked edge by edge on the cubes of :class:`core.planning.ltl.Edge`; cubes that differ
only in how they cover the same letters make the check fail, so it is conservative). Then
``delta(q, sigma(x)) = delta(q, x)`` for every state ``q`` and letter ``x``. The abstraction knows
no object apart from its location (star location graph, capacities and labels per location, a
loose location behaves as an unlabelled one), so swapping the two objects' locations maps product
nodes to product nodes, edges to edges of the same cost, the letter ``x`` to ``sigma(x)`` and the
automaton state to itself: an automorphism of the product that fixes the goal states. Hence two
states that differ by such swaps have the same distance to a goal, and the search keeps one
state per orbit (its key: each class's locations sorted, :meth:`ObjectClasses.code`). A path to
a representative maps back to a real path step by step (:func:`core.planning.product._reconstruct`
applies each macro edge to the object of the real placement at the same location). Swaps that are
automorphisms compose, so the interchangeable objects form classes (every permutation within a
class is an automorphism).

Typical classes: objects no proposition names (all their letters are empty), and objects of one
colour in a sorting task, ``F(r0.red & r1.red & b0.blue & b1.blue)``.
"""

from __future__ import annotations

from core.planning.encoding import Encoding


class ObjectClasses:
    """The classes of interchangeable objects of an encoding (only classes of two or more)."""

    def __init__(self, enc: Encoding):
        aut = enc.aut
        objects = enc.abs.objects
        props = aut.propositions
        bit_of = {p: b for b, p in enumerate(props)}
        self.n = enc.n
        # per object: {label: bit} of its propositions
        labels_of = [{} for _ in objects]
        index = {o: i for i, o in enumerate(objects)}
        for p, b in bit_of.items():
            o, _, lab = p.partition(".")
            if o in index:
                labels_of[index[o]][lab] = b
        edges = {q: {} for q in range(aut.num_states)}
        for q in edges:
            for e in aut.out_edges(q):
                edges[q].setdefault(e.dst, set()).update(e.cubes)
        classes: list[list[int]] = []
        for i in range(enc.n):
            for c in classes:
                if _swappable(labels_of[c[0]], labels_of[i], edges):
                    c.append(i)
                    break
            else:
                classes.append([i])
        self.classes: tuple[tuple[int, ...], ...] = tuple(tuple(c) for c in classes if len(c) > 1)
        self.cls = [-1] * enc.n
        """The class index of each object (-1: interchangeable with no other)."""
        for k, c in enumerate(self.classes):
            for i in c:
                self.cls[i] = k

    def __bool__(self) -> bool:
        return bool(self.classes)

    def code(self, pl: tuple[int, ...], code: int, pow_b: list[int]) -> int:
        """The key of ``pl``'s orbit: ``code`` (sum of ``pl[i] * pow_b[i]``) with each class's
        locations sorted onto its members."""
        for c in self.classes:
            for i, loc in zip(c, sorted(pl[i] for i in c)):
                code += (loc - pl[i]) * pow_b[i]
        return code

    def match(self, i: int, gen: tuple[int, ...], real: tuple[int, ...]) -> int:
        """The object of ``real`` that plays ``i``'s part: of ``i``'s class, at ``gen[i]`` (``gen``
        and ``real`` lie in one orbit)."""
        k = self.cls[i]
        if k < 0 or real[i] == gen[i]:
            return i
        for j in self.classes[k]:
            if real[j] == gen[i]:
                return j
        raise AssertionError(f"placements {gen} and {real} are not in one orbit")


def _swappable(a: dict[str, int], b: dict[str, int], edges: dict[int, dict[int, set]]) -> bool:
    """Whether exchanging the proposition bits ``a[l]`` <-> ``b[l]`` keeps every state's cubes."""
    if a.keys() != b.keys():
        return False
    swap = [(a[lab], b[lab]) for lab in a]
    if not swap:
        return True

    def perm(mask: int) -> int:
        out = mask
        for x, y in swap:
            bx, by = mask >> x & 1, mask >> y & 1
            if bx != by:
                out ^= (1 << x) | (1 << y)
        return out

    for succ in edges.values():
        for cubes in succ.values():
            if {(perm(p), perm(n)) for p, n in cubes} != cubes:
                return False
    return True


def object_classes(enc: Encoding) -> ObjectClasses:
    """The classes for this encoding, kept on its automaton (a replan reuses them)."""
    key = enc.abs.objects
    cache = enc.aut.__dict__.setdefault("_object_classes", {})
    oc = cache.get(key)
    if oc is None:
        if len(cache) > 8:
            cache.clear()
        oc = cache[key] = ObjectClasses(enc)
    return oc

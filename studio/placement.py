"""Where the world stands, in the planner's terms: which location each object rests in (§3.3.2),
and which automaton state a plan's run has reached after some transfers (§3.3.4)."""

from __future__ import annotations

import numpy as np

from core.scene import INTER, Scene


def placement_of(scene: Scene, positions: dict[str, np.ndarray], centres: dict[str, np.ndarray]) -> dict[str, str | None]:
    """Which location each object rests in (by its xy inside a region's square or disc), else None."""
    out: dict[str, str | None] = {}
    for name, p in positions.items():
        out[name] = None
        for loc, c in centres.items():
            d = np.asarray(p[:2]) - np.asarray(c[:2])
            inside = (
                max(abs(d[0]), abs(d[1])) <= scene.side_of(loc) / 2
                if scene.region_shape == "square"
                else float(np.hypot(*d)) <= scene.radius_of(loc)
            )
            if inside:
                out[name] = loc
                break
    return out



def dfa_state_after(plan, transfers_done: int) -> int:
    """``plan.dfa_run`` at the product node where the ``transfers_done``-th object is put down.

    A placement changes twice per transfer: the object goes to ``inter`` when grasped and to its
    destination when placed; the automaton reads the labels of the placements (§3.3.4).
    """
    run, nodes = list(plan.dfa_run), list(plan.nodes)
    placed = 0
    for i in range(1, len(nodes)):
        before, after = nodes[i - 1].placement, nodes[i].placement
        arrived = [o for o, loc in after.items() if before.get(o) != loc and loc != INTER]
        if arrived:
            placed += 1
            if placed == transfers_done:
                return run[i]
    return run[0] if transfers_done == 0 else run[-1]

"""The executed actions of a plan (thesis §3.5, Fig. 3.5), shared by the planner and the controller.

Each transfer of an object between two locations runs, in order::

    pre_move -> move -> grasp -> post_grasp_hold -> hold -> relaxed_hold -> place -> post_place_move

``location`` is where the action takes the end-effector: the source location for the first four,
``inter`` for ``hold``, the destination for the last three.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum


class ActionKind(str, Enum):
    """The eight executed actions of Fig. 3.5 (rows of Table 4.1)."""

    PRE_MOVE = "pre_move"
    MOVE = "move"
    GRASP = "grasp"
    POST_GRASP_HOLD = "post_grasp_hold"
    HOLD = "hold"
    RELAXED_HOLD = "relaxed_hold"
    PLACE = "place"
    POST_PLACE_MOVE = "post_place_move"

    @property
    def title(self) -> str:
        return self.value.replace("_", " ")

    @property
    def is_gripper(self) -> bool:
        """Grasp and place only close or open the fingers (§3.3.6)."""
        return self in (ActionKind.GRASP, ActionKind.PLACE)


TRANSFER_SEQUENCE: tuple[ActionKind, ...] = tuple(ActionKind)
"""Fig. 3.5, in order."""


@dataclass(frozen=True)
class ExecutedAction:
    """One executed action: its kind, the object it concerns and the location it targets."""

    kind: ActionKind
    object: str
    location: str
    transfer: int = 0
    """Index of the transfer (0-based) this action belongs to."""

    def __str__(self) -> str:
        return f"{self.kind.title} {self.object} @ {self.location}"

    def to_json(self) -> dict:
        return {"kind": self.kind.value, "object": self.object, "location": self.location, "transfer": self.transfer}


def transfer_actions(obj: str, src: str, dst: str, index: int = 0, inter: str = "inter") -> list[ExecutedAction]:
    """The Fig. 3.5 sequence for moving ``obj`` from ``src`` to ``dst``."""
    where = {
        ActionKind.PRE_MOVE: src,
        ActionKind.MOVE: src,
        ActionKind.GRASP: src,
        ActionKind.POST_GRASP_HOLD: src,
        ActionKind.HOLD: inter,
        ActionKind.RELAXED_HOLD: dst,
        ActionKind.PLACE: dst,
        ActionKind.POST_PLACE_MOVE: dst,
    }
    return [ExecutedAction(k, obj, where[k], index) for k in TRANSFER_SEQUENCE]

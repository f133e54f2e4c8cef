"""What one control step of :class:`core.control.controller.MotionController` returns (re-exported by :mod:`core.control.controller`).

:class:`StepResult`: the joint velocities, the status (Table 6.3's stop criteria: :data:`STATUSES`),
the task error norm and the signed distances of the step's constraints (:class:`SignedDistances`,
positive = safe), with a message saying why a step ended.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

__all__ = ["STATUSES", "SignedDistances", "StepResult"]

STATUSES = ("running", "converged", "stalled", "infeasible", "solver_error")


class SignedDistances(Mapping[str, float]):
    """The signed distances of a step's constraints by label (positive = safe), read-only.

    The dict is built on first use: the control loop itself never reads a step's distances (a trace
    and the viewer do), and building it costs more than the copy of the values kept for it.
    """

    __slots__ = ("_labels", "_values", "_dict")

    def __init__(self, labels: Sequence[str], values: Sequence[float]):
        self._labels, self._values, self._dict = labels, values, None

    def _items(self) -> dict[str, float]:
        d = self._dict
        if d is None:
            d = self._dict = dict(zip(self._labels, self._values))
        return d

    def __getitem__(self, label: str) -> float:
        return self._items()[label]

    def __iter__(self) -> Iterator[str]:
        return iter(self._items())

    def __len__(self) -> int:
        return len(self._items())

    def __repr__(self) -> str:
        return repr(self._items())


@dataclass(slots=True)
class StepResult:
    """Outcome of one control step."""

    qdot: np.ndarray
    status: str
    task_error: float
    distances: Mapping[str, float] = field(default_factory=dict)
    message: str = ""

    @property
    def done(self) -> bool:
        return self.status != "running"

    @property
    def ok(self) -> bool:
        return self.status in ("running", "converged")

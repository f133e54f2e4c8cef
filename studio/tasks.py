"""The thesis's four tasks (eqs. 6.1-6.4, §6.2) as presets of the task panel.

The formulas are ``core.planner.THESIS_TASKS`` (SPEC.md, Spot's syntax); the sentences are the thesis's own.
"""

from __future__ import annotations

from dataclasses import dataclass

from core.planner import THESIS_TASKS as FORMULAS


@dataclass(frozen=True)
class TaskPreset:
    """A named task: the English sentence and the co-safe LTL formula that expresses it."""

    number: int
    sentence: str
    formula: str

    @property
    def title(self) -> str:
        return f"Task {self.number}"


SENTENCES: dict[int, str] = {
    1: "First, heat the meat and serve the salad, next serve the meat.",
    2: "First, move book to the book region. Next, serve the salad and heat the meat in any order. "
    "Afterward, serve the meat while the salad is being eaten. Keep the book on the book position "
    "during the whole task execution.",
    3: "First, move pen to the person. While the person is reading the book and making notes, cool "
    "the salad and heat the meat in any order. Next, serve the meat and the salad in any order.",
    4: "First, move the pen to the person and the book to the book area in any order. Also, eventually "
    "do the following in any order: heat meat and eventually cool salad; serve meat and eventually "
    "serve salad; prepare salad and eventually place meat in waiting area.",
}
"""The thesis's sentences (§6.2) for its tasks; the formulas are :data:`core.planner.THESIS_TASKS`."""

THESIS_TASKS: tuple[TaskPreset, ...] = tuple(
    TaskPreset(n, SENTENCES[n], formula) for n, formula in sorted(FORMULAS.items())
)

CUSTOM = "Custom formula"


def preset_by_title(title: str) -> TaskPreset | None:
    """The preset named ``title`` (``"Task 2"``), or None for a custom formula."""
    return next((t for t in THESIS_TASKS if t.title == title), None)

"""The thesis's four tasks (eqs. 6.1-6.4, §6.2) as presets of the task panel.

The formulas are the ones of ``SPEC.md`` in Spot's syntax; the sentences are the thesis's own.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class TaskPreset:
    """A named task: the English sentence and the co-safe LTL formula that expresses it."""

    number: int
    sentence: str
    formula: str

    @property
    def title(self) -> str:
        return f"Task {self.number}"


THESIS_TASKS: tuple[TaskPreset, ...] = (
    TaskPreset(
        1,
        "First, heat the meat and serve the salad, next serve the meat.",
        "F(meat.heat & salad.pers & X F meat.pers)",
    ),
    TaskPreset(
        2,
        "First, move book to the book region. Next, serve the salad and heat the meat in any order. "
        "Afterward, serve the meat while the salad is being eaten. Keep the book on the book position "
        "during the whole task execution.",
        "F(book.book & !salad.pers & !meat.heat & X F(book.book & F salad.pers & F meat.heat & "
        "X F(book.book & salad.pers & X F(salad.pers & meat.pers))))",
    ),
    TaskPreset(
        3,
        "First, move pen to the person. While the person is reading the book and making notes, cool "
        "the salad and heat the meat in any order. Next, serve the meat and the salad in any order.",
        "F(pen.pers & !salad.cool & !meat.heat & !meat.pers & !salad.pers & F(pen.pers & salad.cool & "
        "meat.heat & !meat.pers & !salad.pers & book.pers & F(meat.pers & salad.pers)))",
    ),
    TaskPreset(
        4,
        "First, move the pen to the person and the book to the book area in any order. Also, eventually "
        "do the following in any order: heat meat and eventually cool salad; serve meat and eventually "
        "serve salad; prepare salad and eventually place meat in waiting area.",
        "F(pen.pers & book.book & !meat.heat & !salad.cool & !meat.pers & !salad.pers & !salad.prep & "
        "!meat.wait & F(meat.heat & F salad.cool) & F(meat.pers & F salad.pers) & F(salad.prep & F meat.wait))",
    ),
)

CUSTOM = "Custom formula"


def preset_by_title(title: str) -> TaskPreset | None:
    """The preset named ``title`` (``"Task 2"``), or None for a custom formula."""
    return next((t for t in THESIS_TASKS if t.title == title), None)

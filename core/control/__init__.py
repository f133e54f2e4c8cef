"""The control layer (thesis ch. 4–5): the QP over joint velocities (:mod:`~core.control.qp`), one
class per vector-field inequality (:mod:`core.control.constraints`), the objectives, Table 4.1 as a
table (:mod:`~core.control.actions`), the relaxed steps' geometry
(:mod:`~core.control.regions_of_interest`, :mod:`~core.control.landing`) and the
:class:`~core.control.controller.MotionController` that wires them per executed action. It knows no
formulas: it never imports ``core.planning`` (an import-linter contract in ``pyproject.toml``).
"""

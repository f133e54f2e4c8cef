"""What every constraint is: rows of ``lower <= W qdot <= upper`` (thesis eq. 4.1), written over the
end-effector twist (:class:`TwistRows`), or a box on qdot (:class:`BoxLimit`)."""

from __future__ import annotations

from typing import Protocol

import numpy as np

from core.buffers import writer
from core.robots import EndEffector

INF = 1e30
"""An absent bound; both QP solvers read |bound| >= 1e30 as infinite."""


class Constraint(Protocol):
    """What the QP needs from a constraint."""

    name: str
    n_rows: int
    labels: tuple[str, ...]
    values: np.ndarray
    bounded_below: bool
    """Whether a row's ``lower`` can be above -INF (an equality); False: always -INF."""

    def rows(self, ee: EndEffector, G: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> None:
        """Write this constraint's ``n_rows`` rows over the end-effector twist into the views ``G``
        (n_rows x 6, W = G J), ``lower``, ``upper``. Every entry of ``G`` it ever makes nonzero it writes on
        every call; the others it leaves alone or writes 0.0 (zero when ``G`` came zeroed). ``lower`` it
        writes only when :attr:`bounded_below` (equalities); an inequality's is -INF, written by the
        caller once for all the calls that hand the same view (:meth:`TwistRows.write` every call)."""

    def write(self, ee: EndEffector, A: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> None:
        """Write this constraint's ``n_rows`` rows into the views ``A`` (n_rows x 6), ``lower``, ``upper``."""


class TwistRows:
    """:meth:`write` from :meth:`rows`: the rows over the twist times the end-effector Jacobian."""

    _twist = None
    bounded_below = False  # inequalities W qdot <= w: lower = -INF (not written by rows())
    _rows_buffer = _rows_write = None

    def write(self, ee: EndEffector, A: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> None:
        """This constraint's ``n_rows`` rows of W (= G J) into ``A`` (n_rows x 6), ``lower``, ``upper``."""
        if self._twist is None:
            self._twist = np.zeros((self.n_rows, 6))
        if not self.bounded_below:
            lower.fill(-INF)  # rows() leaves an inequality's lower bound to its caller
        self.rows(ee, self._twist, lower, upper)
        self._twist.dot(ee.jacobian, out=A)

    def _rows_writer(self, G: np.ndarray, columns: int | None = None):
        """:func:`core.buffers.writer` for ``G``, kept while the rows come in the same view (the controller
        hands the same one every period)."""
        if G is not self._rows_buffer:
            self._rows_write, self._rows_buffer = writer(G, columns), G
        return self._rows_write


class BoxLimit(Protocol):
    """A limit that bounds qdot directly."""

    name: str

    def bounds(self, q: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> None:
        """Tighten ``lower <= qdot <= upper`` in place (intersect with this limit)."""

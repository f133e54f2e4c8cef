"""Python floats into small numpy arrays at the cost of one C call (issue 10, the control step).

A control step computes many of its numbers as Python floats (on a handful of values scalar
arithmetic beats numpy) and hands them to numpy arrays: the Pinocchio configuration, the joint box,
constraint rows. numpy's assignment from a sequence costs about 25 ns a value on top of 0.3-0.5 us a
call; ``struct``'s ``pack_into`` on the array's own memory writes the same bits (IEEE doubles,
native layout) for about a third of that. :func:`writer` returns such a function for one array.
"""

from __future__ import annotations

import struct
from collections.abc import Callable
from functools import partial

import numpy as np


def writer(a: np.ndarray, columns: int | None = None) -> Callable[..., None]:
    """A function ``write(*values)`` that writes ``values`` into ``a`` in C order.

    ``a`` is an array or a view of one. With ``columns`` (a 2-D ``a``), ``values`` are the first
    ``columns`` entries of each row and the rest of every row is written 0.0 (rows whose other
    entries are zero, as some constraint rows of :mod:`core.control.constraints` are). Through
    ``a``'s memory when ``a`` is a C-contiguous writable float64 array, else through numpy.
    """
    rows, width = (1, a.size) if columns is None else (a.shape[0], a.shape[1])
    cols = width if columns is None else columns
    if a.dtype == np.float64 and a.flags.c_contiguous and a.flags.writeable and a.size:
        gap = f"{8 * (width - cols)}x" if width > cols else ""  # pad bytes: written as zeros, 0.0
        layout = f"{cols}d{gap}" * rows if gap else f"{cols * rows}d"
        return partial(struct.Struct("=" + layout).pack_into, memoryview(a).cast("B"), 0)
    if columns is None:
        shape = a.shape

        def write(*values: float) -> None:
            a[...] = np.reshape(values, shape)

        return write

    def write_columns(*values: float) -> None:
        a[:, :cols] = np.reshape(values, (rows, cols))
        a[:, cols:] = 0.0

    return write_columns

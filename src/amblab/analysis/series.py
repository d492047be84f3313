"""A time series read by parts: an array in memory, or a lazy series of ``results.h5``.

The analyses of a run (summary statistics, convergence tables) walk their signals in blocks
so that a long run, whose series stay in the file (:mod:`amblab.results_lazy`), needs memory
for one block, not for the run. The same functions take arrays, walked in the same blocks, so
that a run in memory and the same run read from its file give the same numbers, bit for bit.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from .. import results_lazy
from ..results_lazy import is_lazy, searchsorted

__all__ = ["block_rows", "rows", "blocks", "take", "searchsorted", "length", "is_lazy"]


def block_rows() -> int:
    """Rows per block: :data:`amblab.results_lazy.BLOCK_ROWS` (read when called)."""
    return int(results_lazy.BLOCK_ROWS)


def length(x) -> int:
    """Number of samples (rows) of an array or a lazy series."""
    return int(x.shape[0]) if hasattr(x, "shape") else len(x)


def rows(x, a: int, b: int) -> np.ndarray:
    """Rows ``a .. b - 1`` of ``x`` as a float array (read from the file for a lazy series)."""
    return np.asarray(x[a:b], dtype=float)


def blocks(x, a: int, b: int, size: int | None = None
           ) -> Iterator[tuple[int, np.ndarray]]:
    """``(start, rows)`` over rows ``a .. b - 1`` of ``x`` in blocks of ``size`` rows
    (default :func:`block_rows`)."""
    size = size or block_rows()
    for s in range(a, b, size):
        yield s, rows(x, s, min(b, s + size))


def take(x, index: np.ndarray) -> np.ndarray:
    """``x[index]`` for increasing integer indices, read block by block from a lazy series."""
    index = np.asarray(index, dtype=np.int64)
    if not is_lazy(x):
        return np.asarray(x, dtype=float)[index]
    out = np.empty((index.size, *x.shape[1:]))
    if index.size == 0:
        return out
    pos = 0
    for s, blk in blocks(x, int(index[0]), int(index[-1]) + 1):
        stop = int(np.searchsorted(index, s + blk.shape[0], side="left"))
        out[pos:stop] = blk[index[pos:stop] - s]
        pos = stop
    return out

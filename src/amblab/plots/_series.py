"""What the figures read of a long run's series: by parts, never the whole record.

A Results recorded to a file (:attr:`amblab.results.Results.lazy`) keeps its series in
``results.h5`` (:class:`amblab.results.lazy.H5Series`). The figures of such a run read them
through these helpers, part by part (:func:`amblab.analysis.series.block_rows` rows): the
largest magnitude of a channel, the min/max envelope of a trace (one bin per pixel column,
the bins of :func:`amblab.plots._common._minmax_envelope`), a channel over a span, every
``step``-th sample of a span. Each gives the numbers the in-memory figure computes from the
whole array (min, max and picks are exact whatever the parts), so the figures are the same;
memory is one part, plus what is drawn.
"""

from __future__ import annotations

import math

import numpy as np

from ..analysis.series import block_rows, is_lazy, length, rows

__all__ = ["trim_heap", "abs_range", "absmax", "envelope", "envelopes", "envelope_absmax",
           "column", "every", "mean_abs", "is_lazy"]


def _parts(n0: int, n1: int, align: int = 1):
    """``(a, b)`` over rows ``n0 .. n1 - 1``, each part a multiple of ``align`` rows long."""
    size = max(align, (block_rows() // align) * align)
    for a in range(n0, n1, size):
        yield a, min(n1, a + size)


def column(x, j: int | None, a: int = 0, b: int | None = None) -> np.ndarray:
    """Rows ``a .. b - 1`` of channel ``j`` of ``x`` (``j`` None: a 1-D series)."""
    b = length(x) if b is None else b
    blk = rows(x, a, b)
    return blk if j is None else blk.reshape(b - a, -1)[:, j]


def absmax(x, j: int | None, a: int = 0, b: int | None = None) -> float:
    """Largest ``|x|`` of channel ``j`` over rows ``a .. b - 1``, by parts."""
    b = length(x) if b is None else b
    if not is_lazy(x):
        return float(np.max(np.abs(column(x, j, a, b))))
    return max(float(np.max(np.abs(column(x, j, p, q)))) for p, q in _parts(a, b))


def abs_range(x, nonzero: bool = False) -> tuple[float, float] | None:
    """Smallest and largest ``|x|`` of a 1-D series (``nonzero``: of its values that are not
    0), by parts for a lazy series (min and max are exact whatever the parts); None when
    no value is left."""
    lo, hi = math.inf, -math.inf
    parts = _parts(0, length(x)) if is_lazy(x) else [(0, length(x))]
    for a, b in parts:
        v = np.abs(column(x, None, a, b) if is_lazy(x) else np.asarray(x[a:b], float))
        if nonzero:
            v = v[v > 0]
        if v.size:
            lo, hi = min(lo, float(np.min(v))), max(hi, float(np.max(v)))
    return None if hi < 0 else (lo, hi)


def mean_abs(x, a: int, b: int) -> float:
    """Mean of ``|x|`` over rows ``a .. b - 1`` (``numpy.mean`` of an array; a lazy series
    summed by parts, equal to rounding)."""
    if not is_lazy(x):
        return float(np.mean(np.abs(np.asarray(x[a:b]))))
    return float(sum(np.abs(column(x, None, p, q)).sum() for p, q in _parts(a, b)) / (b - a))


def envelope(t, x, j: int | None, points: int
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """:func:`~amblab.plots._common._minmax_envelope` of channel ``j`` of a lazy series (the
    same bins, the same numbers), by parts; ``None`` if it is short enough to draw."""
    env = envelopes(t, x, points)
    if env is None:
        return None
    edges, lo, hi = env
    return (edges, lo, hi) if j is None else (edges, lo[:, j], hi[:, j])


def envelopes(t, x, points: int) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """:func:`envelope` of every channel of ``x`` at once, in one walk of the file:
    ``(edges, lo, hi)`` with ``lo``, ``hi`` of shape ``(bins + 1, width)`` (``(bins + 1,)``
    for a 1-D series); ``None`` if the series is short enough to draw.

    The min and max of each bin and channel are those of the channel alone (exact), so
    every channel's envelope is the one :func:`envelope` reads; a series of a file is
    decompressed once for all its channels instead of once per channel.
    """
    n = length(x)
    if n <= 2 * points:
        return None
    k = int(math.ceil(n / points))
    m = (n // k) * k
    lo, hi, edges = [], [], []
    for a, b in _parts(0, m, k):
        blk = rows(x, a, b)
        blk = blk.reshape(-1, k, *blk.shape[1:])
        lo.append(blk.min(axis=1))
        hi.append(blk.max(axis=1))
        edges.append(column(t, None, a, b)[::k].copy())  # not a view: the part is freed
    lo, hi = np.concatenate(lo), np.concatenate(hi)
    te = np.concatenate(edges)
    if m < n:  # a last, shorter bin (whose edge t[m] is a multiple of k too)
        tail = rows(x, m, n)
        lo = np.concatenate([lo, tail.min(axis=0)[None]])
        hi = np.concatenate([hi, tail.max(axis=0)[None]])
        te = np.append(te, column(t, None, m, m + 1))
    edges = np.append(te, column(t, None, n - 1, n))
    return edges, np.concatenate([lo, lo[-1:]]), np.concatenate([hi, hi[-1:]])


def envelope_absmax(env: tuple[np.ndarray, np.ndarray, np.ndarray]) -> np.ndarray:
    """Largest ``|x|`` of each channel from its :func:`envelopes` (every sample is in a
    bin, so the largest of the bins' ``|min|`` and ``|max|`` is :func:`absmax`)."""
    _, lo, hi = env
    return np.maximum(np.max(np.abs(lo), axis=0), np.max(np.abs(hi), axis=0))


def every(x, step: int, a: int, b: int, j: int | None = None) -> np.ndarray:
    """Rows ``a, a + step, ...`` below ``b`` of ``x`` (channel ``j``, or every channel), by
    parts: ``x[a:b][::step]``."""
    if not is_lazy(x):
        sub = np.asarray(x[a:b])[::step]
        return sub if j is None else sub[:, j]
    out = []
    for p, q in _parts(a, b, step):
        blk = rows(x, p, q)[::step]  # copies, not views: each part is freed once read
        out.append((blk if j is None else blk.reshape(blk.shape[0], -1)[:, j]).copy())
    return np.concatenate(out)


def trim_heap() -> None:
    """Give the C heap's free pages back to the system (glibc's ``malloc_trim``; nothing
    where there is none). A long run's figures allocate and free parts of 2-32 MB one after
    the other; glibc raises its mmap threshold after freeing such a block and then keeps the
    next ones on its heap, where the resident size crept up by about 150 MB over the
    spectra of an hour (506 to 554 MiB peak) without any of it in use."""
    global _LIBC
    if _LIBC is None:
        import ctypes
        import ctypes.util

        try:
            _LIBC = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
            _LIBC.malloc_trim.argtypes = [ctypes.c_size_t]
        except (OSError, AttributeError):
            _LIBC = False
    if _LIBC:
        _LIBC.malloc_trim(0)


_LIBC = None

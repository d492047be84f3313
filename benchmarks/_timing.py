"""Timing helper shared by the benchmark scripts (run as ``python benchmarks/<name>.py``)."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

__all__ = ["best_of"]


def best_of(fn: Callable[[], object], repeats: int) -> float:
    """Best wall time [s] of ``repeats`` calls of ``fn`` (the least disturbed by other load)."""
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best

"""Independent pieces of a state-space model (connected components of its sparsity graph)."""

from __future__ import annotations

import numpy as np

__all__ = ["block_components"]


def block_components(a, b, c, d, tol: float = 0.0):
    """Independent pieces of a state-space model (connected components of its sparsity graph).

    Parameters
    ----------
    a, b, c, d : array_like
        State-space matrices (``d`` of shape (p, m)).
    tol : float
        Entries with ``|value| <= tol`` count as structural zeros.

    Returns
    -------
    list of (states, inputs, outputs)
        Index arrays of each piece; inputs that drive nothing are dropped, outputs that
        depend on nothing form a piece with no state and no input (a constant zero).

    Examples
    --------
    >>> import numpy as np
    >>> parts = block_components(np.diag([1.0, 2.0]), np.eye(2), np.eye(2), np.zeros((2, 2)))
    >>> len(parts)
    2
    """
    a, b, c, d = (np.atleast_2d(np.asarray(x, float)) for x in (a, b, c, d))
    n = a.shape[0] if a.size else 0
    m = d.shape[1]
    p = d.shape[0]
    parent = list(range(n + m + p))

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    def union(i, j):
        ri, rj = find(i), find(j)
        if ri != rj:
            parent[ri] = rj

    if n:
        for i, j in zip(*np.nonzero(np.abs(a) > tol), strict=True):
            union(i, j)
        for i, j in zip(*np.nonzero(np.abs(b) > tol), strict=True):
            union(i, n + j)
        for i, j in zip(*np.nonzero(np.abs(c) > tol), strict=True):
            union(n + m + i, j)
    for i, j in zip(*np.nonzero(np.abs(d) > tol), strict=True):
        union(n + m + i, n + j)
    groups: dict[int, list[int]] = {}
    for node in range(n + m + p):
        groups.setdefault(find(node), []).append(node)
    parts = []
    for nodes in groups.values():
        outs = [v - n - m for v in nodes if v >= n + m]
        if not outs:
            continue
        sts = [v for v in nodes if v < n]
        ins = [v - n for v in nodes if n <= v < n + m]
        parts.append((np.array(sts, int), np.array(ins, int), np.array(outs, int)))
    parts.sort(key=lambda t: t[2][0])
    return parts

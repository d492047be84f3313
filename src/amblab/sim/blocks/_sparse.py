"""Sparse storage of the state-space blocks' matrices (rows of nonzeros, columns ascending).

A sum over a row's nonzeros in ascending column order equals the dense sum: adding ``0 * x``
does not change a floating-point sum of finite numbers, so a sparse piece computes what the
dense one computes. Rows of ``A`` that copy one state (``x_i+ = x_j``, no input: delay lines,
FIR registers, lifted filters) become *copies*, done in place in an order that reads every
state before it is overwritten.
"""

from __future__ import annotations

import numpy as np

__all__ = ["DENSITY_SPARSE", "csr", "dense", "copy_rows", "use_sparse", "stored",
           "unstored"]

#: a piece is stored sparse when at most this fraction of its matrix entries is nonzero
DENSITY_SPARSE = 0.5


def csr(mats: np.ndarray, rows=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(row_ptr, cols, vals)`` of stacked matrices ``(ng, r, c)`` (pattern: their union).

    ``vals`` holds ``ng`` blocks of ``nnz`` values (grid point ``g`` at ``g * nnz``).
    ``rows`` selects and orders the rows (default all).
    """
    mats = np.asarray(mats, np.float64)
    if mats.ndim == 2:
        mats = mats[None]
    rows = range(mats.shape[1]) if rows is None else rows
    pat = np.any(mats != 0, axis=0)
    ptr, cols = [0], []
    for i in rows:
        nz = np.nonzero(pat[i])[0]
        cols.extend(nz.tolist())
        ptr.append(ptr[-1] + len(nz))
    rows = list(rows)
    vals = np.concatenate([m[rows][:, :][pat[rows]] if rows else np.zeros(0) for m in mats]) \
        if mats.size else np.zeros(0)
    return np.array(ptr, np.int64), np.array(cols, np.int64), vals


def dense(ptr: np.ndarray, cols: np.ndarray, vals: np.ndarray, shape: tuple[int, int],
          rows=None, ng: int = 1) -> np.ndarray:
    """The stacked dense matrices ``(ng, r, c)`` of a :func:`csr` triple."""
    out = np.zeros((ng, *shape))
    rows = range(len(ptr) - 1) if rows is None else rows
    nnz = int(ptr[-1])
    for g in range(ng):
        for t, i in enumerate(rows):
            for q in range(int(ptr[t]), int(ptr[t + 1])):
                out[g, i, int(cols[q])] = vals[g * nnz + q]
    return out


def copy_rows(a: np.ndarray, b: np.ndarray) -> tuple[list[int], list[tuple[int, int]]]:
    """``(general rows, copies)``: rows ``x_i+ = x_j`` of ``[A | B]`` as ``(i, j)`` copies.

    ``a``, ``b`` stacked ``(ng, n, n)``, ``(ng, n, m)``: a copy row is one exactly at every
    grid point. Copies are ordered so that each reads its source before the source is
    overwritten (a chain ``h -> c1 -> c2`` copies ``c2 <- c1`` first); rows in a cycle of
    copies stay general.
    """
    a = np.asarray(a, np.float64)
    b = np.asarray(b, np.float64)
    n = a.shape[1]
    src: dict[int, int] = {}
    for i in range(n):
        if np.any(b[:, i] != 0):
            continue
        nz = np.nonzero(np.any(a[:, i] != 0, axis=0))[0]
        if len(nz) == 1 and np.all(a[:, i, nz[0]] == 1.0) and nz[0] != i:
            src[i] = int(nz[0])
    # a copy i <- j must run before any copy that overwrites j (j also a copy destination)
    order: list[int] = []
    state: dict[int, int] = {}

    def visit(i: int, path: list[int]) -> bool:
        st = state.get(i, 0)
        if st == 2:
            return True
        if st == 1:
            return False  # a cycle
        state[i] = 1
        # every copy reading i (i is its source) must come first
        ok = all(visit(k, path + [k]) for k, j in src.items() if j == i)
        state[i] = 2
        if ok:
            order.append(i)
        return ok

    for i in list(src):
        visit(i, [i])
    cyc = set(src) - set(order)
    copies = [(i, src[i]) for i in order if i not in cyc]
    done = {i for i, _ in copies}
    general = [i for i in range(n) if i not in done]
    return general, copies


def use_sparse(n_nonzero: int, n_entries: int) -> bool:
    """Store a piece sparse (see :data:`DENSITY_SPARSE`)."""
    return n_entries > 0 and n_nonzero <= DENSITY_SPARSE * n_entries


def stored(mats: np.ndarray, sparse: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(values, row_ptr, cols)`` of stacked matrices ``(ng, r, c)`` as a piece stores them:
    dense row-major per grid point (empty pointers), or :func:`csr`."""
    mats = np.asarray(mats, np.float64)
    if not sparse:
        return mats.ravel(), np.zeros(0, np.int64), np.zeros(0, np.int64)
    ptr, cols, vals = csr(mats)
    return vals, ptr, cols


def unstored(vals: np.ndarray, ptr: np.ndarray, cols: np.ndarray, ng: int,
             shape: tuple[int, int]) -> np.ndarray:
    """The stacked dense matrices ``(ng, r, c)`` of :func:`stored`."""
    if len(ptr) == 0:
        return np.asarray(vals, np.float64).reshape(ng, *shape)
    return dense(ptr, cols, vals, shape, ng=ng)

"""Kernel helpers shared by block steps, expanded in place where a step calls them.

Each is a plain function ending with its only ``return`` (see :mod:`amblab.sim._splice`): the
speed-grid interpolation and the dense dot products the LTI-like blocks use. Sums run over
``j`` ascending, the order every block's results are defined by.
"""

from __future__ import annotations

from .._splice import macro

__all__ = ["interp_weights", "dot_acc", "idot_acc", "csr_acc", "icsr_acc", "row_acc",
           "irow_acc"]


@macro
def interp_weights(grid, g0, ng, spd):
    """``(g, g1, w)``: linear interpolation in the speeds ``grid[g0:g0 + ng]``, clamped.

    The value at ``spd`` is ``(1 - w) v[g] + w v[g1]`` (``g1 = g`` for a single speed).
    """
    g = 0
    w = 0.0
    if ng > 1:
        if spd >= grid[g0 + ng - 1]:
            g = ng - 2
            w = 1.0
        elif spd > grid[g0]:
            while grid[g0 + g + 1] < spd:
                g += 1
            w = (spd - grid[g0 + g]) / (grid[g0 + g + 1] - grid[g0 + g])
    g1 = g + 1 if ng > 1 else g
    return g, g1, w


@macro
def dot_acc(acc, mat, m0, vec, v0, n):
    """``acc + sum_j mat[m0 + j] vec[v0 + j]`` for ``j = 0 .. n - 1``."""
    a = acc
    for j in range(n):
        a += mat[m0 + j] * vec[v0 + j]
    return a


@macro
def idot_acc(acc, mat, ma, mb, w, vec, v0, n):
    """``acc + sum_j ((1 - w) mat[ma + j] + w mat[mb + j]) vec[v0 + j]`` (interpolated rows)."""
    a = acc
    for j in range(n):
        a += ((1.0 - w) * mat[ma + j] + w * mat[mb + j]) * vec[v0 + j]
    return a


@macro
def csr_acc(acc, par, v0, ipar, c0, lo, hi, vec, b0):
    """``acc + sum_q par[v0 + q] vec[b0 + ipar[c0 + q]]`` over a row's nonzeros ``lo <= q < hi``
    (columns ascending: the dense sum without its zero terms)."""
    a = acc
    for q in range(lo, hi):
        a += par[v0 + q] * vec[b0 + ipar[c0 + q]]
    return a


@macro
def icsr_acc(acc, par, va, vb, w, ipar, c0, lo, hi, vec, b0):
    """:func:`csr_acc` with each value interpolated, ``(1 - w) par[va + q] + w par[vb + q]``."""
    a = acc
    for q in range(lo, hi):
        a += ((1.0 - w) * par[va + q] + w * par[vb + q]) * vec[b0 + ipar[c0 + q]]
    return a


@macro
def row_acc(acc, sparse, par, v0, ipar, rp0, c0, i, ncol, vec, b0):
    """Row ``i`` of a matrix times ``vec[b0:]``, added to ``acc``: dense row-major at ``v0``
    (``sparse == 0``) or by its nonzeros (row pointers at ``ipar[rp0]``, columns at
    ``ipar[c0]``, values at ``par[v0]``)."""
    a = acc
    if sparse == 0:
        a = dot_acc(a, par, v0 + i * ncol, vec, b0, ncol)
    else:
        a = csr_acc(a, par, v0, ipar, c0, ipar[rp0 + i], ipar[rp0 + i + 1], vec, b0)
    return a


@macro
def irow_acc(acc, sparse, par, va, vb, w, ipar, rp0, c0, i, ncol, vec, b0):
    """:func:`row_acc` of a matrix interpolated between the grid points stored at ``va``
    and ``vb``."""
    a = acc
    if sparse == 0:
        a = idot_acc(a, par, va + i * ncol, vb + i * ncol, w, vec, b0, ncol)
    else:
        a = icsr_acc(a, par, va, vb, w, ipar, c0, ipar[rp0 + i], ipar[rp0 + i + 1], vec, b0)
    return a

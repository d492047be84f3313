"""The summary's statistics of a window, computed block by block.

Every :meth:`Results.summary <amblab.results.Results.summary>` reads each window in blocks
of :data:`~amblab.results.lazy.BLOCK_ROWS` rows (:mod:`amblab.analysis.series`): from the
file for a long run whose series stay in ``results.h5`` (:mod:`amblab.results.lazy`), from
the arrays otherwise, in the same blocks, so that the two give the same numbers bit for bit.
It accumulates:

- RMS: the sum of squares over the window (``sqrt(sum x^2 / n)``), the peak ``max |x|``;
- harmonics (the fit of :func:`amblab.analysis.harmonics.harmonics`,
  ``c_0 + sum_n Re(C_n exp(j n theta))``) through the normal equations ``(M^T M) c = M^T x``,
  the Gram matrix and the right-hand side summed block by block. Over the windows the summary
  uses (whole revolutions) the columns are nearly orthogonal (condition number of ``M`` near
  1.4), so squaring it costs nothing measurable: the same refusal (condition number of ``M``
  above 1e3, i.e. of ``M^T M`` above 1e6) and the estimates of ``numpy.linalg.lstsq`` to
  rounding (tests/test_long_run.py);
- the check for NaN/inf of :meth:`Results.check_finite`.

Memory: one block per signal, whatever the window's length.
"""

from __future__ import annotations

import numpy as np

from ..errors import SignalError
from .harmonics import _MAX_CONDITION, _SAMPLES_PER_PARAMETER, _TWO_PI, _check_orders
from .series import block_rows, blocks, length, rows

__all__ = ["window_stats", "window_stats_all", "mean_blocks", "check_finite_blocks",
           "harmonics_blocks"]


def _blocks(series, span: slice):
    """``(start, block)`` of a lazy series or an array over ``span`` (the same blocks)."""
    return blocks(series, span.start, span.stop)


def mean_blocks(series, span: slice) -> float:
    """Mean of a 1-D series over ``span``, block by block."""
    total = 0.0
    for _, x in _blocks(series, span):
        total += float(np.sum(x))
    return total / (span.stop - span.start)


def _design(th: np.ndarray, o: np.ndarray, n_par: int) -> np.ndarray:
    """The rows of the harmonic fit's design matrix ``M`` at the angles ``th``:
    ``[1, cos(n theta), -sin(n theta), ...]`` (the columns of :func:`harmonics`)."""
    phase = np.outer(th, o)
    m = np.empty((th.size, n_par))
    m[:, 0] = 1.0
    m[:, 1::2] = np.cos(phase)
    m[:, 2::2] = -np.sin(phase)
    return m


def _check_fit_length(n: int, n_par: int) -> None:
    if n < _SAMPLES_PER_PARAMETER * n_par:
        raise SignalError(f"window of {n} samples is too short to fit {n_par} parameters "
                          f"(at least {_SAMPLES_PER_PARAMETER * n_par} samples are needed)")


def _solve(gram: np.ndarray, rhs: np.ndarray, o: np.ndarray, n: int, th_lo: float,
           th_hi: float) -> np.ndarray:
    """``C_n`` from the summed normal equations; refuses a fit whose design matrix has a
    condition number above 1e3 (``sqrt`` of the Gram matrix's)."""
    ev = np.linalg.eigvalsh(gram)  # squared singular values of M
    if ev[0] <= 0 or np.sqrt(ev[-1] / ev[0]) > _MAX_CONDITION:
        cond = np.inf if ev[0] <= 0 else float(np.sqrt(ev[-1] / ev[0]))
        raise SignalError(f"orders {o.tolist()} cannot be separated over this window of "
                          f"{n} samples spanning {(th_hi - th_lo) / _TWO_PI:.3g} revolutions "
                          f"(condition number {cond:.3g} > {_MAX_CONDITION:g}); use a longer "
                          "window")
    coef = np.linalg.solve(gram, rhs)
    return coef[1::2] + 1j * coef[2::2]


def harmonics_blocks(pairs, n: int, orders, width: int) -> np.ndarray:
    """Complex amplitudes ``C_n`` (orders, width) from ``(x_block, theta_block)`` pairs.

    The fit of :func:`amblab.analysis.harmonics.harmonics` (with the constant), by the
    normal equations summed over the blocks; the same errors (too few samples, orders that
    cannot be separated: condition number of the design matrix above 1e3).
    """
    o = _check_orders(orders)
    n_par = 2 * o.size + 1
    _check_fit_length(n, n_par)
    gram = np.zeros((n_par, n_par))
    rhs = np.zeros((n_par, width))
    th_lo, th_hi = np.inf, -np.inf
    for x, th in pairs:
        m = _design(th, o, n_par)
        gram += m.T @ m
        rhs += m.T @ x
        th_lo, th_hi = min(th_lo, float(th.min())), max(th_hi, float(th.max()))
    return _solve(gram, rhs, o, n, th_lo, th_hi)


def window_stats(res, name: str, span: slice, reason: str | None):
    """RMS, peak, harmonics (or None) and the harmonics note of one signal over ``span``.

    What :meth:`amblab.results.Results.summary` computes from the window's arrays, read
    block by block from a lazy Results (:func:`window_stats_all` of one signal).
    """
    return window_stats_all(res, [name], span, reason)[name]


def window_stats_all(res, names, span: slice, reason: str | None) -> dict:
    """:func:`window_stats` of every signal in ``names`` over ``span``, in one walk.

    Each block of the window is read once per signal (and the angle once): its sum of
    squares, peak and the right-hand side of the harmonic fit together, the design matrix
    and its Gram matrix once for all signals (they depend on the angle only). The same
    blocks and the same operations in the same order as a walk per signal: the same
    numbers, bit for bit, with a third of the reads and of the trigonometry for three
    signals.

    Returns
    -------
    dict
        name -> ``(rms (width,), peak (width,), C (orders, width) or None, note)``.
    """
    n = span.stop - span.start
    series = {k: res.signals[k] for k in names}
    widths = {k: v.shape[1] for k, v in series.items()}
    sq = {k: np.zeros(w) for k, w in widths.items()}
    pk = {k: np.zeros(w) for k, w in widths.items()}
    fit, note = reason is None, reason
    if fit:
        o = _check_orders(res.orders)
        n_par = 2 * o.size + 1
        try:
            _check_fit_length(n, n_par)
        except SignalError as exc:
            fit, note = False, f"harmonics could not be fitted: {exc}"
    if fit:
        gram = np.zeros((n_par, n_par))
        rhs = {k: np.zeros((n_par, w)) for k, w in widths.items()}
        th_lo, th_hi = np.inf, -np.inf
    size = block_rows()
    for a in range(span.start, span.stop, size):
        b = min(span.stop, a + size)
        if fit:
            th = rows(res.theta_rad, a, b)
            m = _design(th, o, n_par)
            gram += m.T @ m
            th_lo, th_hi = min(th_lo, float(th.min())), max(th_hi, float(th.max()))
        for k, x_series in series.items():
            x = rows(x_series, a, b)
            sq[k] += np.sum(x * x, axis=0)
            pk[k] = np.maximum(pk[k], np.max(np.abs(x), axis=0))
            if fit:
                rhs[k] += m.T @ x
    out = {}
    for k in names:
        c, why = None, note
        if fit:
            try:
                c = _solve(gram, rhs[k], o, n, th_lo, th_hi)
            except SignalError as exc:
                why = f"harmonics could not be fitted: {exc}"
        out[k] = (np.sqrt(sq[k] / n), pk[k], c, why)
    return out


def check_finite_blocks(res) -> None:
    """:meth:`Results.check_finite`, block by block (arrays, or a lazy Results' file)."""
    for name, series in res.signals.items():
        counts = np.zeros(series.shape[1], np.int64)
        first = np.full(series.shape[1], -1, np.int64)
        for a, x in blocks(series, 0, length(series)):
            bad = ~np.isfinite(x)
            if bad.any():
                cols = bad.any(axis=0)
                new = cols & (first < 0)
                first[new] = a + np.argmax(bad[:, new], axis=0)
                counts += bad.sum(axis=0)
        if counts.any():
            col = int(np.argmax(counts > 0))
            raise SignalError(
                f"signal '{name}' channel '{res.channels[name][col]}' has "
                f"{int(counts[col])} non-finite values (NaN/inf), the first at "
                f"t = {float(res.time_s[int(first[col])]):.6g} s: the run diverged or the "
                "recording is corrupt")
    for attr in ("speed_hz", "theta_rad"):
        count, first = 0, None
        for a, x in blocks(getattr(res, attr), 0, length(getattr(res, attr))):
            bad = ~np.isfinite(x)
            if bad.any():
                first = a + int(np.argmax(bad)) if first is None else first
                count += int(bad.sum())
        if first is not None:
            raise SignalError(f"{attr} has {count} non-finite values (NaN/inf), the first at "
                              f"t = {float(res.time_s[first]):.6g} s")

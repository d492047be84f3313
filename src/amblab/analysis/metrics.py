"""Scalar signal metrics: RMS, peak, moving RMS and the convergence time of a plug-in.

Signals are ``(n,)`` or ``(n, channels)`` arrays with samples along axis 0; NaN or inf in a
signal raises :class:`amblab.errors.SignalError` (a diverged simulation must not read as a
small number).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ConfigError, SignalError
from .series import block_rows, blocks, length, rows, searchsorted

__all__ = ["rms", "peak", "moving_rms", "convergence_time"]


def _finite(x: ArrayLike, name: str = "x") -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.size == 0:
        raise SignalError(f"{name} is empty")
    if not np.all(np.isfinite(a)):
        raise SignalError(f"{name} contains NaN or inf")
    return a


def _scalar_or_array(v: np.ndarray) -> float | np.ndarray:
    return float(v) if np.ndim(v) == 0 else v


def rms(x: ArrayLike, axis: int = 0) -> float | np.ndarray:
    """Root mean square, ``sqrt(mean(x**2))`` along ``axis``.

    Parameters
    ----------
    x : array_like
        Samples [unit].
    axis : int
        Axis of the samples (default 0).

    Returns
    -------
    float or numpy.ndarray
        RMS [unit]; one value per channel for 2-D ``x``.

    Examples
    --------
    >>> t = np.arange(100) / 100
    >>> round(rms(np.sqrt(2) * np.sin(2 * np.pi * 5 * t)), 12)
    1.0
    """
    a = _finite(x)
    return _scalar_or_array(np.sqrt(np.mean(a * a, axis=axis)))


def peak(x: ArrayLike, axis: int = 0) -> float | np.ndarray:
    """Largest absolute value along ``axis``.

    Parameters
    ----------
    x : array_like
        Samples [unit].
    axis : int
        Axis of the samples (default 0).

    Returns
    -------
    float or numpy.ndarray
        ``max |x|`` [unit]; one value per channel for 2-D ``x``.

    Examples
    --------
    >>> peak([1.0, -3.0, 2.0])
    3.0
    """
    a = _finite(x)
    return _scalar_or_array(np.max(np.abs(a), axis=axis))


def moving_rms(x: ArrayLike, n: int) -> np.ndarray:
    """RMS over a sliding window of ``n`` samples (trailing, no padding).

    Element ``j`` of the result is ``sqrt(mean(x[j:j + n]**2))``: the window that *ends* at
    sample ``j + n - 1``. The window sums are formed from within-block prefix and suffix sums
    of non-negative terms (blocks of ``n`` samples), so there is no cancellation, unlike a
    running ``cumsum`` difference, however long the signal.

    Parameters
    ----------
    x : array_like, shape (m,) or (m, channels)
        Samples [unit], along axis 0.
    n : int
        Window length [samples], ``1 <= n <= m``.

    Returns
    -------
    numpy.ndarray, shape (m - n + 1,) or (m - n + 1, channels)
        Moving RMS [unit].

    Examples
    --------
    >>> moving_rms([3.0, 4.0, 0.0, 0.0], 2).round(6).tolist()
    [3.535534, 2.828427, 0.0]
    """
    a = _finite(x)
    if a.ndim not in (1, 2):
        raise SignalError(f"x has shape {a.shape}: expected (m,) or (m, channels)")
    m = a.shape[0]
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ConfigError("n", n, "a window length of at least 1 sample (integer)")
    if n > m:
        raise SignalError(f"window of {n} samples is longer than the signal ({m} samples)")
    n = int(n)
    sq = a * a
    n_blocks = -(-m // n) + 1  # ceil(m / n) + 1 so that block b + 1 always exists
    pad = np.zeros((n_blocks * n - m,) + sq.shape[1:])
    blocks = np.concatenate([sq, pad]).reshape((n_blocks, n) + sq.shape[1:])
    # window starting at j = b n + k: sum(block b, k..n-1) + sum(block b+1, 0..k-1)
    suffix = np.cumsum(blocks[:, ::-1], axis=1)[:, ::-1]
    prefix = np.cumsum(blocks, axis=1)
    prefix_before = np.concatenate([np.zeros_like(prefix[:, :1]), prefix[:, :-1]], axis=1)
    sums = suffix[:-1] + prefix_before[1:]
    sums = sums.reshape(((n_blocks - 1) * n,) + sq.shape[1:])[: m - n + 1]
    return np.sqrt(sums / n)


def convergence_time(t_s: ArrayLike, x: ArrayLike, t_on_s: float, *, window_s: float,
                     tol: float = 0.05) -> float | np.ndarray:
    """Time a signal takes to settle after a plug-in is switched on at ``t_on_s``.

    Definition (``w`` = ``round(window_s / dt)`` samples, ``r_i`` = RMS of the ``w`` samples
    that end at sample ``i``, i.e. :func:`moving_rms` attributed to the end of its window):

    - ``i_on`` is the first sample with ``t_i >= t_on_s``;
    - ``rms_initial = r_(i_on - 1)``, the RMS of the last window before the switch;
    - ``rms_final = r_(m - 1)``, the RMS of the last window of the record;
    - the band is ``|r_i - rms_final| <= tol * |rms_initial - rms_final|``;
    - ``i_s`` is the first ``i >= i_on`` from which ``r`` stays in the band up to the end of
      the record, and the result is ``t_(i_s) - t_on_s``.

    If ``r`` only enters the band for good during the last window of the record (so settling
    cannot be told from the end of the record, e.g. a growing signal), the result is ``inf``.
    The record must extend well past the settling: a signal still drifting slowly at the end
    of the record is judged against where it has drifted to. Because ``r`` lags the
    instantaneous envelope, the result of a decaying signal is later than the envelope's own
    settling time by up to one window.

    Parameters
    ----------
    t_s : array_like, shape (m,)
        Uniformly spaced, increasing sample times [s].
    x : array_like, shape (m,) or (m, channels)
        Signal [unit] (e.g. a displacement error); 2-D: one result per channel.
    t_on_s : float
        Switch-on time [s]; at least one window of samples must precede it.
    window_s : float
        Length of the moving-RMS window [s], e.g. one or a few revolutions, >= one sample.
    tol : float
        Band half-width as a fraction of the RMS change, ``0 < tol < 1`` (default 0.05).

    Returns
    -------
    float or numpy.ndarray
        Convergence time [s] (``inf`` if it never settles); one per channel for 2-D ``x``.

    Examples
    --------
    >>> t = np.arange(20000) * 1e-4
    >>> env = np.where(t < 0.5, 1.0, np.exp(-(t - 0.5) / 0.1))
    >>> x = env * np.sin(2 * np.pi * 100 * t)
    >>> round(convergence_time(t, x, 0.5, window_s=0.01), 3)   # tau ln(1/tol) = 0.300
    0.304
    """
    m = length(t_s)
    if len(getattr(t_s, "shape", (m,))) != 1 or m < 3:
        raise SignalError(f"t_s has shape {getattr(t_s, 'shape', None)}: expected (m,) with "
                          "m >= 3")
    x_shape = tuple(getattr(x, "shape", np.shape(x)))
    if len(x_shape) not in (1, 2) or x_shape[0] != m:
        raise SignalError(f"x has shape {x_shape}: expected ({m},) or ({m}, channels)")
    for name, val in (("t_on_s", t_on_s), ("window_s", window_s), ("tol", tol)):
        if not np.isfinite(val):
            raise ConfigError(name, val, "a finite number")
    if not 0 < tol < 1:
        raise ConfigError("tol", tol, "a fraction 0 < tol < 1")
    t_first, t_last = float(t_s[0]), float(t_s[m - 1])
    dt = (t_last - t_first) / (m - 1)
    size = block_rows()
    for a in range(0, m - 1, size):  # blocks overlapping by one sample
        tb = _finite(rows(t_s, a, min(m, a + size + 1)), "t_s")
        steps = np.diff(tb)
        if np.any(steps <= 0) or np.max(np.abs(steps - dt), initial=0.0) > 1e-6 * dt:
            raise SignalError("t_s must be increasing and uniformly spaced")
    w = int(round(window_s / dt))
    if w < 1:
        raise ConfigError("window_s", window_s, f"a window of at least one sample ({dt:g} s)")
    if not t_first < t_on_s <= t_last:
        raise ConfigError("t_on_s", t_on_s, f"a time in ({t_first:g}, {t_last:g}] [s]")
    i_on = int(searchsorted(t_s, t_on_s - 1e-9 * dt))
    if i_on < w:
        raise SignalError(f"only {i_on} samples before t_on_s = {t_on_s:g} s: the initial RMS "
                          f"needs one window ({w} samples)")
    if m - i_on < 2 * w:
        raise SignalError(f"only {m - i_on} samples after t_on_s = {t_on_s:g} s: at "
                          f"least two windows ({2 * w} samples) are needed")
    for _, xb in blocks(x, 0, ((i_on - w) // w) * w):  # the rows no window below reads
        _finite(xb)
    # r[j] = RMS of x[j : j + w] (moving_rms), j = 0 .. m - w, walked in blocks of whole
    # windows: the same sums as moving_rms of the whole record, bit for bit
    r_initial = _moving_rms_part(x, w, i_on - w, i_on - w + 1)[0]  # window ending at i_on - 1
    r_final = _moving_rms_part(x, w, m - w, m - w + 1)[0]  # the record's last window
    band = tol * np.abs(r_initial - r_final)
    last_out = np.full(r_final.shape, -1, dtype=np.int64)  # last window outside the band
    step = max(1, size // w) * w
    j = i_on - w + 1  # windows ending at i_on, ..., m - 1
    while j <= m - w:
        j1 = min(m - w + 1, (j // w) * w + step)
        r = _moving_rms_part(x, w, j, j1)
        out = np.abs(r - r_final) > band
        hit = out.any(axis=0)
        last_out[hit] = j + (r.shape[0] - 1 - np.argmax(out[::-1][:, hit], axis=0))
        j = j1
    # the first window end from which r stays in the band: i_s = (last outside) + w
    i_s = np.where(last_out < 0, i_on, last_out + w)
    res = np.array([np.inf if k >= m - w else float(t_s[int(k)]) - t_on_s for k in i_s])
    return float(res[0]) if len(x_shape) == 1 else res


def _moving_rms_part(x, w: int, j0: int, j1: int) -> np.ndarray:
    """``moving_rms(x, w)[j0:j1]`` as 2-D (rows, channels), from the rows it needs only.

    The rows are read from ``w * floor(j0 / w)``: the blocks of :func:`moving_rms` keep their
    alignment, so the sums are those of the whole record's, bit for bit.
    """
    a = (j0 // w) * w
    seg = _finite(rows(x, a, j1 - 1 + w))
    seg = seg.reshape(seg.shape[0], -1)
    return moving_rms(seg, w)[j0 - a : j1 - a]

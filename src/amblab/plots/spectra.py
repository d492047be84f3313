"""Amplitude spectra in dB per analysis window, with the harmonic orders marked."""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from ..analysis.series import blocks
from ..analysis.spectrum import _window, amplitude_spectrum, to_db
from ..errors import SignalError
from ._common import (
    _DB_RANGE,
    _SPECTRUM_POINTS,
    RunLike,
    _check_signal,
    _figure_legend,
    _mark_orders,
    _new_figure,
    _peak_hold,
    _save,
    _spectra_size,
    _title,
    _window_color,
)
from ._series import column, is_lazy, mean_abs, trim_heap

__all__ = ["plot_spectra"]


# ------------------------------------------------------------------------------ spectra
def _draw_spectra(fig: Figure, results: RunLike, signal: str) -> None:
    _check_signal(results, signal)
    x = results.signals[signal]
    width = x.shape[1]
    dt = results.dt_s
    nyquist = 0.5 / dt
    axes = fig.subplots(width, 1, sharex=True, squeeze=False)[:, 0]
    top_db = np.full(width, -np.inf)
    marks: list[tuple[float, float, str]] = []  # (frequency [Hz], order, colour)
    shown: list[list[np.ndarray]] = [[] for _ in range(width)]  # the dB drawn per channel
    lazy = is_lazy(x)  # a long run's file: channel by channel, read by parts
    for i, w in enumerate(results.windows):
        span, reason = results.window_span(w)
        color = _window_color(i)
        t0 = float(column(results.time_s, None, span.start, span.start + 1)[0])
        t1 = float(column(results.time_s, None, span.stop - 1, span.stop)[0])
        mean_speed = mean_abs(results.speed_hz, span.start, span.stop)
        desc = f"{w.name}: {t0:.3g}-{t1 + dt:.3g} s"
        if reason is None:
            desc += f", {mean_speed:.4g} Hz"
        if lazy:
            f_hz, amp, note = _lazy_spectra(x, span, dt, width)
            desc += note
        else:
            f_hz, amp = amplitude_spectrum(x[span], dt)
            amp = amp.reshape(f_hz.size, width)
        for j, ax in enumerate(axes):
            ff, aa = _peak_hold(f_hz, amp[:, j], _SPECTRUM_POINTS)
            db = to_db(aa)
            ax.plot(ff, db, color=color, lw=0.9, label=desc if j == 0 else None)
            top_db[j] = max(top_db[j], float(np.max(db[1:])) if db.size > 1 else float(db[0]))
            shown[j].append(db[1:] if db.size > 1 else db)
        if reason is None and mean_speed > 0.0:
            for order in results.orders:
                if order * mean_speed < nyquist:
                    marks.append((order * mean_speed, order, color))
    line_hz = max((m[0] for m in marks), default=0.0)
    f_max = nyquist
    if line_hz > 0.0:
        f_max = min(nyquist, line_hz * (max(results.orders) + 2.0) / max(results.orders))
    _mark_orders(axes, marks, f_max)
    for j, ax in enumerate(axes):
        ch, unit = results.channels[signal][j], results.units[signal][j]
        ref = f"1 {unit}" if unit else "1"
        ax.set_ylabel(f"{ch} [dB re {ref}]")
        ax.grid(True, alpha=0.4)
        if np.isfinite(top_db[j]):
            ax.set_ylim(_floor_db(shown[j], top_db[j]), top_db[j] + 10.0)
    axes[-1].set_xlim(0.0, f_max)
    axes[-1].set_xlabel("frequency [Hz]")
    _figure_legend(fig, axes[0], title="analysis windows (analyzed span, mean speed)")
    fig.suptitle(_title(results, f"amplitude spectrum of '{signal}' (Hann window)"))


#: a lazy series' spectrum over at most this many samples is the exact one of the span (read
#: once per :data:`SPECTRUM_CHANNELS` channels: 8 bytes per sample and channel of the group,
#: and 30 per sample for the transform of one channel); a longer span is cut into the fewest
#: equal segments of at most this many samples, and their power spectra averaged
EXACT_SPECTRUM_ROWS = 1 << 21


#: channels of a lazy series read together for a spectrum segment (one walk of the file each
#: group: 8 bytes per sample and channel of the group in memory, 32 MB for two channels of a
#: segment of 2^21 samples)
SPECTRUM_CHANNELS = 2


def _segment_spectra(x, a: int, b: int, w: np.ndarray, width: int,
                     power: np.ndarray | None = None) -> np.ndarray | None:
    """:func:`~amblab.analysis.spectrum.amplitude_spectrum` (Hann) of every channel over rows
    ``a .. b - 1`` of a lazy series (the same numbers), with the window ``w`` of that length,
    ``(bins, width)``: the span read by parts once per :data:`SPECTRUM_CHANNELS` channels,
    then each channel weighted and transformed alone. With ``power`` (bins, width) the
    squares are added to it in place instead (returns None: no array of the spectra)."""
    out = None
    for j0 in range(0, width, SPECTRUM_CHANNELS):
        j1 = min(width, j0 + SPECTRUM_CHANNELS)
        cols = np.empty((j1 - j0, b - a))  # channel by channel, contiguous
        for p, blk in blocks(x, a, b):
            cols[:, p - a:p - a + blk.shape[0]] = blk.reshape(blk.shape[0], -1)[:, j0:j1].T
        if not np.all(np.isfinite(cols)):
            raise SignalError("x contains NaN or inf")
        for j in range(j0, j1):
            col = cols[j - j0]
            col *= w
            amp = np.abs(np.fft.rfft(col))
            amp /= w.sum()
            stop = amp.shape[0] - 1 if (b - a) % 2 == 0 else amp.shape[0]
            amp[1:stop] *= 2.0  # the negative frequencies folded (amplitude_spectrum)
            if power is not None:
                power[:, j] += amp ** 2
                continue
            if out is None:
                out = np.empty((amp.shape[0], width))
            out[:, j] = amp
        del cols
    return out


def _lazy_spectra(x, span: slice, dt: float, width: int
                  ) -> tuple[np.ndarray, np.ndarray, str]:
    """Amplitude spectra ``(f_hz, amp (bins, width), note)`` of a lazy series over ``span``:
    exact up to :data:`EXACT_SPECTRUM_ROWS` samples, else the root mean square over the
    fewest equal consecutive segments of at most that many (a sinusoid on a bin still reads
    its amplitude; ``note`` says so for the legend)."""
    n = span.stop - span.start
    k = max(1, math.ceil(n / EXACT_SPECTRUM_ROWS))
    seg = n // k
    w = _window("hann", seg)
    f_hz = np.fft.rfftfreq(seg, dt)
    if k == 1:
        return f_hz, _segment_spectra(x, span.start, span.stop, w, width), ""
    power = np.zeros((f_hz.size, width))
    for s in range(k):
        a = span.start + s * seg
        _segment_spectra(x, a, a + seg, w, width, power)  # power += |A|^2, channel by channel
        trim_heap()  # the segment's parts given back (see trim_heap)
    power /= k
    return f_hz, np.sqrt(power, out=power), f", rms of {k} spectra of {seg * dt:.4g} s"


_FLOOR_PERCENTILE = 5.0  # the spectrum's floor: this percentile of its drawn bins [dB]
_BELOW_FLOOR_DB = 10.0  # shown below the floor [dB]


def _floor_db(parts: list[np.ndarray], top_db: float) -> float:
    """Bottom of a spectrum's axes [dB]: 10 dB under its floor (the 5th percentile of the
    bins drawn: the noise, not the dips between its bins), at most 140 dB under the top."""
    db = np.concatenate(parts) if parts else np.array([top_db])
    db = db[np.isfinite(db) & (db > -299.0)]  # -300 dB: an exact zero
    if db.size == 0:
        return top_db - _DB_RANGE
    floor = float(np.percentile(db, _FLOOR_PERCENTILE))
    return max(top_db - _DB_RANGE, floor - _BELOW_FLOOR_DB)


def plot_spectra(results: RunLike, signal: str, path: str | os.PathLike) -> Path:
    """Amplitude spectra in dB of one signal, one panel per channel, windows overlaid.

    Each analysis window (trimmed to whole revolutions when the rotor turns) gives one curve
    per channel; its harmonic orders at the window's mean speed are marked by dotted lines
    labelled ``1x``, ``2x``, .... The amplitude reads ``A`` [dB re 1 unit] for a sinusoid
    ``A cos(2 pi f t + phi)`` on a bin (``amblab.analysis.spectrum.amplitude_spectrum``).

    Parameters
    ----------
    results : Results
        The run.
    signal : str
        Name of a recorded signal.
    path : str or PathLike
        PNG file to write.

    Returns
    -------
    Path
        ``path``.
    """
    _check_signal(results, signal)
    fig = _new_figure(_spectra_size(results.signals[signal].shape[1]), None)
    _draw_spectra(fig, results, signal)
    return _save(fig, path)



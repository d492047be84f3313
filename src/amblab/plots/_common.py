"""Shared pieces of the figures: SI prefixes, figure creation, decimation, legends, order marks.

Figures are drawn on ``matplotlib.figure.Figure`` objects rendered by the Agg backend: no pyplot
state is touched and no window opens. Long records are reduced for drawing only (min/max
envelope for time traces, peak hold for spectra), so peaks stay visible and files stay small;
the data are never altered.

The figure functions take any object with the attributes of :class:`amblab.Results` that
they use (``time_s``, ``signals``, ``channels``, ``units``, ``speed_hz``, ``theta_rad``,
``windows``, ``orders``, ``meta``, ``dt_s``, ``name``, ``window_span``): a simulated run or a
measured capture alike.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.transforms import blended_transform_factory

from ..errors import ConfigError
from ._series import column, envelope, is_lazy

__all__ = ["si_scale", "RunLike"]

#: what the figure functions read off a run (a Results, or a capture shaped like one)
RunLike = Any

_TRACE_POINTS = 2000  # min/max bins drawn per time trace (about the figure's pixel width)
_SPECTRUM_POINTS = 8000  # peak-hold bins drawn per spectrum
_DB_RANGE = 140.0  # dB shown below the highest spectral line
_DPI = 120
_TRACE_COLOR = "#1f3b73"
_WINDOW_COLORS = ["C0", "C1", "C2", "C3", "C4", "C5", "C6", "C8", "C9"]
_SI_PREFIXES = {-12: "p", -9: "n", -6: "\u00b5", -3: "m", 0: "", 3: "k", 6: "M", 9: "G"}
_NO_PREFIX_UNITS = {"", "-", "1", "%", "dB", "deg", "\u00b0", "rpm", "kg"}


def si_scale(max_abs: float, unit: str) -> tuple[float, str]:
    """Factor and prefixed unit that bring ``max_abs`` into ``[1, 1000)`` for display.

    Parameters
    ----------
    max_abs : float
        Largest magnitude to display [unit].
    unit : str
        SI unit (``"m"``, ``"rad"``, ``"A"``...). Dimensionless and non-SI units are kept.

    Returns
    -------
    factor : float
        Multiply the data by it.
    unit : str
        Prefixed unit, e.g. ``"\u00b5m"``.

    Examples
    --------
    >>> si_scale(2.5e-5, "m")
    (1000000.0, 'µm')
    >>> si_scale(0.3, "")
    (1.0, '')
    """
    if unit in _NO_PREFIX_UNITS or not (max_abs > 0.0) or not math.isfinite(max_abs):
        return 1.0, unit
    exponent = int(math.floor(math.log10(max_abs) / 3.0)) * 3
    exponent = min(max(exponent, -12), 9)
    return 10.0 ** (-exponent), _SI_PREFIXES[exponent] + unit


_SPEED_SIZE = (9.0, 3.5)  # figure size [in]


def _time_size(width: int) -> tuple[float, float]:
    return 9.0, 1.6 * (width + 1) + 1.0


def _spectra_size(width: int) -> tuple[float, float]:
    return 9.0, 2.0 * width + 1.2


def _new_figure(figsize: tuple[float, float], factory: Callable[..., Figure] | None) -> Figure:
    if factory is None:
        return Figure(figsize=figsize, layout="constrained")
    return factory(figsize=figsize, layout="constrained")


def _save(fig: Figure, path: str | os.PathLike) -> Path:
    path = Path(path)
    fig.savefig(path, dpi=_DPI)
    return path


def _title(results: RunLike, what: str) -> str:
    name = results.name
    return f"{name}: {what}" if name else what


def _window_color(i: int) -> str:
    return _WINDOW_COLORS[i % len(_WINDOW_COLORS)]


def _check_signal(results: RunLike, signal: str) -> None:
    if signal not in results.signals:
        allowed = f"one of the recorded signals {sorted(results.signals)}"
        raise ConfigError("signal", signal, allowed)


def _minmax_envelope(
    t: np.ndarray, y: np.ndarray, points: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """Per-bin time, min and max of a long trace (``None`` if it is short enough to draw)."""
    n = y.size
    if n <= 2 * points:
        return None
    k = int(math.ceil(n / points))
    m = (n // k) * k
    yb = y[:m].reshape(-1, k)
    lo, hi = yb.min(axis=1), yb.max(axis=1)
    if m < n:  # a last, shorter bin
        lo, hi = np.append(lo, y[m:].min()), np.append(hi, y[m:].max())
    # bin edges t[0], t[k], ..., t[-1]; the last value is repeated for step="post"
    edges = np.append(t[::k], t[-1])
    return edges, np.append(lo, lo[-1]), np.append(hi, hi[-1])


def _pixels(ax) -> int:
    """About the axes' width in pixels of the saved PNG (before the layout trims it): a
    min/max envelope of more bins than pixels draws a moire band."""
    fig = ax.get_figure()
    try:
        width_in = ax.get_position().width * fig.get_figwidth()
    except AttributeError:  # not in a figure
        return _TRACE_POINTS
    return max(100, min(_TRACE_POINTS, int(0.9 * width_in * _DPI)))


def _draw_trace(ax, t: np.ndarray, y: np.ndarray, color: str, lw: float, label=None, *,
                channel: int | None = None, factor: float = 1.0, env=None) -> None:
    """A trace, as a min/max band (one bin per pixel column) when it has more samples than
    the axes have pixels.

    ``y`` an array; or, with ``t`` a lazy series of a long run's file, the series whose
    channel ``channel`` (None: a 1-D series) is drawn times ``factor`` (> 0), read by parts
    (:mod:`amblab.plots._series`: the same envelope); ``env``: that channel's envelope
    already read (:func:`amblab.plots._series.envelopes`, for this axes' pixels)."""
    if is_lazy(t) and env is not None:
        env = (env[0], env[1] * factor, env[2] * factor)
    elif is_lazy(t):
        env = envelope(t, y, channel, _pixels(ax))
        if env is None:
            t, y = column(t, None), column(y, channel) * factor
        else:
            env = (env[0], env[1] * factor, env[2] * factor)
    else:
        env = _minmax_envelope(t, y, _pixels(ax))
    if env is None:
        ax.plot(t, y, color=color, lw=lw, label=label)
    else:
        tb, lo, hi = env
        ax.fill_between(tb, lo, hi, color=color, lw=lw * 0.5, step="post")
        if label is not None:  # a line, not a patch, in the legend
            ax.plot([], [], color=color, lw=lw, label=label)


def _peak_hold(f: np.ndarray, a: np.ndarray, points: int) -> tuple[np.ndarray, np.ndarray]:
    """Keep the largest bin of each group, so spectral lines survive the reduction."""
    n = a.size
    if n <= points:
        return f, a
    k = int(math.ceil(n / points))
    m = (n // k) * k
    ab = a[:m].reshape(-1, k)
    idx = np.argmax(ab, axis=1) + np.arange(ab.shape[0]) * k
    return np.concatenate([f[idx], f[m:]]), np.concatenate([a[idx], a[m:]])


def _shade_windows(ax, results: RunLike, label: bool) -> None:
    for i, w in enumerate(results.windows):
        ax.axvspan(
            w.start_s,
            w.end_s,
            color=_window_color(i),
            alpha=0.12,
            lw=0,
            zorder=0,  # the legend gives the ends drawn: the window as declared
            label=f"window '{w.name}' {w.start_s:.4g}-{w.end_s:.4g} s" if label else None,
        )


def _figure_legend(fig: Figure, ax, title: str | None, ncols: int = 4) -> None:
    """One legend for the figure, below the axes, where it hides no data."""
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        fig.legend(handles, labels, loc="outside lower center", ncols=min(len(handles), ncols),
                   fontsize="small", title=title, title_fontsize="small", frameon=False)


def _mark_orders(axes, marks: list[tuple[float, float, str]], f_max: float = 0.0) -> float:
    """Dotted vertical lines at the harmonic frequencies, labelled ``1x``, ``2x``... on top.

    Lines of different windows closer than 0.5 % are drawn once, in grey.
    Returns the highest marked frequency [Hz] (0 if none).
    """
    merged: list[list] = []  # [frequency, order, colour]
    for f_hz, order, color in sorted(marks):
        if merged and abs(f_hz - merged[-1][0]) <= 0.005 * f_hz and order == merged[-1][1]:
            if merged[-1][2] != color:
                merged[-1][2] = "0.35"
            continue
        merged.append([f_hz, order, color])
    top = max((m[0] for m in merged), default=0.0)
    span = f_max if f_max and f_max > 0 else max(top, 1e-9)
    last: list[float] = []  # axes fraction of the last label on each row
    for f_hz, order, color in merged:
        # a label closer than 4 % of the axis to the one before goes a row higher
        row = next((r for r, x in enumerate(last) if f_hz / span - x > 0.04), len(last))
        if row == len(last):
            last.append(f_hz / span)
        else:
            last[row] = f_hz / span
        for j, ax in enumerate(axes):
            ax.axvline(f_hz, color=color, ls=":", lw=1.2)
            if j == 0:
                trans = blended_transform_factory(ax.transData, ax.transAxes)
                ax.text(f_hz, 1.01 + 0.09 * row, f"{order:g}x", transform=trans, color=color,
                        ha="center", va="bottom", fontsize="small", clip_on=False)
    return top



def _file_stem(signal: str) -> str:
    return "".join(c if c.isalnum() or c in "-_" else "_" for c in signal)


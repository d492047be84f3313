"""Figures of a run: time traces, amplitude spectra per analysis window, rotor speed.

Figures are drawn on ``matplotlib.figure.Figure`` objects rendered by the Agg backend: no
pyplot state is touched and no window opens (except with ``show=True`` in :func:`plot_all`).
Long records are reduced for drawing only (min/max envelope for time traces, peak hold for
spectra), so peaks stay visible and files stay small; the data are never altered.

Conventions on every figure: a title naming the scenario and the signal, a grid, units on the
axes (time traces scaled to an SI prefix, e.g. um), spectra in dB re 1 unit of the channel,
analysis windows shaded (time) or overlaid in the same colours (spectra), harmonic orders
marked at each window's mean speed by dotted lines labelled ``1x``, ``2x``, ...
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure
from matplotlib.transforms import blended_transform_factory

from .analysis.spectrum import amplitude_spectrum, to_db
from .errors import ConfigError

if TYPE_CHECKING:
    from .results import Results

__all__ = ["plot_time_traces", "plot_zoom", "plot_spectra", "plot_speed", "plot_all",
           "si_scale"]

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


def _title(results: Results, what: str) -> str:
    name = results.name
    return f"{name}: {what}" if name else what


def _window_color(i: int) -> str:
    return _WINDOW_COLORS[i % len(_WINDOW_COLORS)]


def _check_signal(results: Results, signal: str) -> None:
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


def _draw_trace(ax, t: np.ndarray, y: np.ndarray, color: str, lw: float, label=None) -> None:
    """A trace, as a min/max band when it has more samples than the figure has pixels."""
    env = _minmax_envelope(t, y, _TRACE_POINTS)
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


def _shade_windows(ax, results: Results, label: bool) -> None:
    for i, w in enumerate(results.windows):
        ax.axvspan(
            w.start_s,
            w.end_s,
            color=_window_color(i),
            alpha=0.12,
            lw=0,
            zorder=0,
            label=f"window '{w.name}'" if label else None,
        )


def _figure_legend(fig: Figure, ax, title: str | None, ncols: int = 4) -> None:
    """One legend for the figure, below the axes, where it hides no data."""
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        fig.legend(handles, labels, loc="outside lower center", ncols=min(len(handles), ncols),
                   fontsize="small", title=title, title_fontsize="small", frameon=False)


def _mark_orders(axes, marks: list[tuple[float, float, str]]) -> float:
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
    for f_hz, order, color in merged:
        for j, ax in enumerate(axes):
            ax.axvline(f_hz, color=color, ls=":", lw=1.2)
            if j == 0:
                trans = blended_transform_factory(ax.transData, ax.transAxes)
                ax.text(f_hz, 1.01, f"{order:g}x", transform=trans, color=color,
                        ha="center", va="bottom", fontsize="small")
    return max((m[0] for m in merged), default=0.0)


# --------------------------------------------------------------------------- time traces
def _draw_time_traces(fig: Figure, results: Results, signal: str) -> None:
    _check_signal(results, signal)
    x = results.signals[signal]
    t = results.time_s
    width = x.shape[1]
    axes = fig.subplots(width + 1, 1, sharex=True, squeeze=False)[:, 0]
    for j, ax in enumerate(axes[:-1]):
        ch, unit = results.channels[signal][j], results.units[signal][j]
        factor, shown_unit = si_scale(float(np.max(np.abs(x[:, j]))), unit)
        _draw_trace(ax, t, x[:, j] * factor, _TRACE_COLOR, 0.8)
        _shade_windows(ax, results, label=(j == 0))
        ax.set_ylabel(f"{ch} [{shown_unit}]" if shown_unit else ch)
        ax.grid(True, alpha=0.4)
    _figure_legend(fig, axes[0], title="analysis windows")
    ax = axes[-1]
    _draw_trace(ax, t, results.speed_hz, "k", 1.0)
    _shade_windows(ax, results, label=False)
    ax.set_ylabel("speed [Hz]")
    ax.set_xlabel("time [s]")
    ax.grid(True, alpha=0.4)
    ax.set_xlim(float(t[0]), float(t[-1]))
    fig.suptitle(_title(results, f"signal '{signal}' over time"))


_ZOOM_REVS = 5  # revolutions shown at the end of each window in the zoomed traces
_ZOOM_STILL_S = 0.02  # time shown when the rotor does not turn [s]


def _zoom_span(results: Results, window) -> slice:
    """The last few revolutions (or 20 ms at standstill) of a window's analyzed span."""
    span, _ = results.window_span(window)
    speed = float(np.mean(np.abs(results.speed_hz[span])))
    dur = _ZOOM_REVS / speed if speed > 0 else _ZOOM_STILL_S
    n = max(2, int(round(dur / results.dt_s)))
    return slice(max(span.start, span.stop - n), span.stop)


def _draw_zoom(fig: Figure, results: Results, signal: str) -> None:
    _check_signal(results, signal)
    x = results.signals[signal]
    spans = [(_window_color(i), w, _zoom_span(results, w)) for i, w in enumerate(results.windows)]
    axes = fig.subplots(x.shape[1], 1, sharex=True, squeeze=False)[:, 0]
    for j, ax in enumerate(axes):
        ch, unit = results.channels[signal][j], results.units[signal][j]
        big = max(float(np.max(np.abs(x[sl, j]))) for _, _, sl in spans)
        factor, shown_unit = si_scale(big, unit)
        for color, w, sl in spans:
            t = results.time_s[sl] - results.time_s[sl.start]
            ax.plot(1e3 * t, x[sl, j] * factor, color=color, lw=1.0,
                    label=f"{w.name}: from {results.time_s[sl.start]:.4g} s")
        ax.set_ylabel(f"{ch} [{shown_unit}]" if shown_unit else ch)
        ax.grid(True, alpha=0.4)
    axes[-1].set_xlabel("time from the start of the segment [ms]")
    _figure_legend(fig, axes[0], title=f"last {_ZOOM_REVS} revolutions of each window")
    fig.suptitle(_title(results, f"signal '{signal}', end of each window"))


def plot_zoom(results: Results, signal: str, path: str | os.PathLike) -> Path:
    """Overlay of the last revolutions of each analysis window (before/after in time).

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
    fig = _new_figure(_time_size(results.signals[signal].shape[1] - 1), None)
    _draw_zoom(fig, results, signal)
    return _save(fig, path)


def plot_time_traces(results: Results, signal: str, path: str | os.PathLike) -> Path:
    """Time traces of one signal, one panel per channel, with the rotor speed below.

    Parameters
    ----------
    results : Results
        The run.
    signal : str
        Name of a recorded signal (e.g. ``"y"``).
    path : str or PathLike
        PNG file to write.

    Returns
    -------
    Path
        ``path``.
    """
    _check_signal(results, signal)
    fig = _new_figure(_time_size(results.signals[signal].shape[1]), None)
    _draw_time_traces(fig, results, signal)
    return _save(fig, path)


# ------------------------------------------------------------------------------ spectra
def _draw_spectra(fig: Figure, results: Results, signal: str) -> None:
    _check_signal(results, signal)
    x = results.signals[signal]
    width = x.shape[1]
    dt = results.dt_s
    nyquist = 0.5 / dt
    axes = fig.subplots(width, 1, sharex=True, squeeze=False)[:, 0]
    top_db = np.full(width, -np.inf)
    marks: list[tuple[float, float, str]] = []  # (frequency [Hz], order, colour)
    for i, w in enumerate(results.windows):
        span, reason = results.window_span(w)
        color = _window_color(i)
        seg = x[span]
        t = results.time_s[span]
        mean_speed = float(np.mean(np.abs(results.speed_hz[span])))
        desc = f"{w.name}: {t[0]:.3g}-{t[-1] + dt:.3g} s"
        if reason is None:
            desc += f", {mean_speed:.4g} Hz"
        f_hz, amp = amplitude_spectrum(seg, dt)
        amp = amp.reshape(f_hz.size, width)
        for j, ax in enumerate(axes):
            ff, aa = _peak_hold(f_hz, amp[:, j], _SPECTRUM_POINTS)
            db = to_db(aa)
            ax.plot(ff, db, color=color, lw=0.9, label=desc if j == 0 else None)
            top_db[j] = max(top_db[j], float(np.max(db[1:])) if db.size > 1 else float(db[0]))
        if reason is None and mean_speed > 0.0:
            for order in results.orders:
                if order * mean_speed < nyquist:
                    marks.append((order * mean_speed, order, color))
    line_hz = _mark_orders(axes, marks)
    f_max = nyquist
    if line_hz > 0.0:
        f_max = min(nyquist, line_hz * (max(results.orders) + 2.0) / max(results.orders))
    for j, ax in enumerate(axes):
        ch, unit = results.channels[signal][j], results.units[signal][j]
        ref = f"1 {unit}" if unit else "1"
        ax.set_ylabel(f"{ch} [dB re {ref}]")
        ax.grid(True, alpha=0.4)
        if np.isfinite(top_db[j]):
            ax.set_ylim(top_db[j] - _DB_RANGE, top_db[j] + 10.0)
    axes[-1].set_xlim(0.0, f_max)
    axes[-1].set_xlabel("frequency [Hz]")
    _figure_legend(fig, axes[0], title="analysis windows (analyzed span, mean speed)")
    fig.suptitle(_title(results, f"amplitude spectrum of '{signal}' (Hann window)"))


def plot_spectra(results: Results, signal: str, path: str | os.PathLike) -> Path:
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


# -------------------------------------------------------------------------------- speed
def _draw_speed(fig: Figure, results: Results) -> None:
    ax = fig.subplots()
    _draw_trace(ax, results.time_s, results.speed_hz, "k", 1.2, label="measured speed")
    _shade_windows(ax, results, label=True)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("speed [Hz]")
    ax.set_xlim(float(results.time_s[0]), float(results.time_s[-1]))
    ax.grid(True, alpha=0.4)
    rpm = ax.secondary_yaxis("right", functions=(lambda hz: 60.0 * hz, lambda r: r / 60.0))
    rpm.set_ylabel("speed [rpm]")
    _figure_legend(fig, ax, title=None)
    ax.set_title(_title(results, "rotor speed"))


def plot_speed(results: Results, path: str | os.PathLike) -> Path:
    """Rotor speed over time [Hz, with rpm on the right axis], analysis windows shaded.

    Parameters
    ----------
    results : Results
        The run.
    path : str or PathLike
        PNG file to write.

    Returns
    -------
    Path
        ``path``.
    """
    fig = _new_figure(_SPEED_SIZE, None)
    _draw_speed(fig, results)
    return _save(fig, path)


# ---------------------------------------------------------------------------------- all
def _file_stem(signal: str) -> str:
    return "".join(c if c.isalnum() or c in "-_" else "_" for c in signal)


def plot_all(results: Results, outdir: str | os.PathLike, *, show: bool = False) -> list[Path]:
    """Write ``speed.png`` and per summarized signal ``time_``, ``zoom_``, ``spectrum_<s>.png``.

    Parameters
    ----------
    results : Results
        The run.
    outdir : str or PathLike
        Existing directory.
    show : bool, optional
        Also display the figures with ``matplotlib.pyplot.show`` (blocks until closed).

    Returns
    -------
    list of Path
        Files written, in drawing order.
    """
    outdir = Path(outdir)
    factory = None
    if show:
        import matplotlib.pyplot as plt

        factory = plt.figure
    jobs: list[tuple[str, tuple[float, float], Callable[[Figure], None]]] = [
        ("speed.png", _SPEED_SIZE, lambda fig: _draw_speed(fig, results))
    ]
    used: set[str] = set()
    for signal in results.summarized:
        stem = _file_stem(signal)
        while stem in used:  # two names that sanitize alike
            stem += "_"
        used.add(stem)
        width = results.signals[signal].shape[1]
        jobs.append(
            (f"time_{stem}.png", _time_size(width),
             lambda fig, s=signal: _draw_time_traces(fig, results, s))
        )
        jobs.append(
            (f"zoom_{stem}.png", _time_size(width - 1),
             lambda fig, s=signal: _draw_zoom(fig, results, s))
        )
        jobs.append(
            (f"spectrum_{stem}.png", _spectra_size(width),
             lambda fig, s=signal: _draw_spectra(fig, results, s))
        )
    paths = []
    figures = []
    try:
        for name, size, draw in jobs:
            fig = _new_figure(size, factory)
            figures.append(fig)
            draw(fig)
            paths.append(_save(fig, outdir / name))
        if show:
            plt.show()
    finally:
        if show:
            for fig in figures:
                plt.close(fig)
    return paths

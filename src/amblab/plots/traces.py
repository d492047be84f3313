"""Time traces of a signal, the end of each analysis window, and the rotor speed."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from ._common import (
    _SPEED_SIZE,
    _TRACE_COLOR,
    RunLike,
    _check_signal,
    _draw_trace,
    _figure_legend,
    _new_figure,
    _pixels,
    _save,
    _shade_windows,
    _time_size,
    _title,
    _window_color,
    si_scale,
)
from ._series import absmax, column, envelope_absmax, envelopes, is_lazy, mean_abs

__all__ = ["plot_time_traces", "plot_zoom", "plot_speed"]


# --------------------------------------------------------------------------- time traces
def _draw_time_traces(fig: Figure, results: RunLike, signal: str) -> None:
    _check_signal(results, signal)
    x = results.signals[signal]
    t = results.time_s
    width = x.shape[1]
    axes = fig.subplots(width + 1, 1, sharex=True, squeeze=False)[:, 0]
    limited = False
    lazy = is_lazy(x)  # a long run's file: read by parts (the same envelope)
    # a long run: every channel's envelope in one walk of the file, its largest |x| from it
    # (the axes share their width: the same bins for each)
    env = envelopes(t, x, _pixels(axes[0])) if lazy else None
    for j, ax in enumerate(axes[:-1]):
        ch, unit = results.channels[signal][j], results.units[signal][j]
        top = absmax(x, j) if env is None else float(envelope_absmax(env)[j])
        factor, shown_unit = si_scale(top, unit)
        if lazy:
            _draw_trace(ax, t, x, _TRACE_COLOR, 0.8, channel=j, factor=factor,
                        env=None if env is None else (env[0], env[1][:, j], env[2][:, j]))
        else:
            _draw_trace(ax, t, x[:, j] * factor, _TRACE_COLOR, 0.8)
        _shade_windows(ax, results, label=(j == 0))
        limit = _amplifier_limit(results, signal, j, unit)
        if limit is not None:
            for sign in (1.0, -1.0):
                ax.axhline(sign * limit * factor, color="tab:red", lw=0.9, ls="--",
                           label=f"amplifier limit ±{limit:g} {unit}" if sign > 0 and j == 0
                           else None)
            limited = True
        ax.set_ylabel(f"{ch} [{shown_unit}]" if shown_unit else ch)
        ax.grid(True, alpha=0.4)
    _figure_legend(fig, axes[0], title="analysis windows" + (", limits" if limited else ""))
    ax = axes[-1]
    _draw_trace(ax, t, results.speed_hz, "k", 1.0)
    _shade_windows(ax, results, label=False)
    ax.set_ylabel("speed [Hz]")
    ax.set_xlabel("time [s]")
    ax.grid(True, alpha=0.4)
    ax.set_xlim(float(t[0]), float(t[len(t) - 1]))
    fig.suptitle(_title(results, f"signal '{signal}' over time"))


def _amplifier_limit(results: RunLike, signal: str, j: int, unit: str) -> float | None:
    """The ``[limits]`` amplifier limit of control channel ``j`` in its unit, for the command
    ``u`` and the amplifier output ``u_amp`` (``None``: no limit declared)."""
    if signal not in ("u", "u_amp"):
        return None
    lim = (getattr(results, "meta", None) or {}).get("limits") or {}
    key = {"V": "amp_voltage_v", "A": "amp_current_a"}.get(unit)
    vals = lim.get(key) if key else None
    if not vals:
        return None
    vals = list(np.atleast_1d(vals))
    return float(vals[j] if len(vals) > 1 else vals[0])


_ZOOM_REVS = 5  # revolutions shown at the end of each window in the zoomed traces
_ZOOM_STILL_S = 0.02  # time shown when the rotor does not turn [s]


def _zoom_span(results: RunLike, window) -> slice:
    """The last few revolutions (or 20 ms at standstill) of a window's analyzed span."""
    span, _ = results.window_span(window)
    speed = mean_abs(results.speed_hz, span.start, span.stop)
    dur = _ZOOM_REVS / speed if speed > 0 else _ZOOM_STILL_S
    n = max(2, int(round(dur / results.dt_s)))
    return slice(max(span.start, span.stop - n), span.stop)


def _draw_zoom(fig: Figure, results: RunLike, signal: str) -> None:
    _check_signal(results, signal)
    x = results.signals[signal]
    spans = [(_window_color(i), w, _zoom_span(results, w)) for i, w in enumerate(results.windows)]
    axes = fig.subplots(x.shape[1], 1, sharex=True, squeeze=False)[:, 0]
    segs = {sl.start: column(x, None, sl.start, sl.stop) for _, _, sl in spans}  # short
    for j, ax in enumerate(axes):
        ch, unit = results.channels[signal][j], results.units[signal][j]
        big = max(float(np.max(np.abs(segs[sl.start][:, j]))) for _, _, sl in spans)
        factor, shown_unit = si_scale(big, unit)
        for color, w, sl in spans:
            tt = column(results.time_s, None, sl.start, sl.stop)
            t = tt - tt[0]
            # what is shown (a short window holds fewer): samples x dt x mean speed
            revs = (sl.stop - sl.start) * results.dt_s * float(
                np.mean(np.abs(column(results.speed_hz, None, sl.start, sl.stop))))
            what = f"{revs:.3g} revolutions" if revs > 0.05 else f"{1e3 * t[-1]:.3g} ms"
            ax.plot(1e3 * t, segs[sl.start][:, j] * factor, color=color, lw=1.0,
                    label=f"{w.name}: {what} from {tt[0]:.4g} s")
        ax.set_ylabel(f"{ch} [{shown_unit}]" if shown_unit else ch)
        ax.grid(True, alpha=0.4)
    axes[-1].set_xlabel("time from the start of the segment [ms]")
    _figure_legend(fig, axes[0], title=f"the end of each window (up to {_ZOOM_REVS} "
                   "revolutions)")
    fig.suptitle(_title(results, f"signal '{signal}', end of each window"))


def plot_zoom(results: RunLike, signal: str, path: str | os.PathLike) -> Path:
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


def plot_time_traces(results: RunLike, signal: str, path: str | os.PathLike) -> Path:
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



# -------------------------------------------------------------------------------- speed
def _draw_speed(fig: Figure, results: RunLike) -> None:
    ax = fig.subplots()
    _draw_trace(ax, results.time_s, results.speed_hz, "k", 1.2, label="measured speed")
    _shade_windows(ax, results, label=True)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("speed [Hz]")
    ax.set_xlim(float(results.time_s[0]), float(results.time_s[len(results.time_s) - 1]))
    ax.grid(True, alpha=0.4)
    rpm = ax.secondary_yaxis("right", functions=(lambda hz: 60.0 * hz, lambda r: r / 60.0))
    rpm.set_ylabel("speed [rpm]")
    _figure_legend(fig, ax, title=None)
    ax.set_title(_title(results, "rotor speed"))


def plot_speed(results: RunLike, path: str | os.PathLike) -> Path:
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


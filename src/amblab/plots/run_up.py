"""Figures over speed for runs whose speed changes: order tracking and a spectrogram.

* ``runup_<signal>.png``: order-tracked amplitude and phase of each analysed order against the
  rotor speed (the run-up "Bode" of rotordynamics): the record is cut into blocks of whole
  revolutions of the rotor angle and each block's harmonics ``A cos(n theta + phi)`` are fitted
  by least squares on the angle (:func:`amblab.analysis.harmonics.harmonics`), plotted at the
  block's mean speed [Hz] (rpm on the top axis); each ramp of the profile is its own trace
  (a run-down and the run-up after it are not drawn on top of each other), each hold one
  point with its spread, the phase only where the amplitude stands out of the noise;
* ``spectrogram_<signal>.png``: short-time amplitude spectra [dB re 1 unit] over time (Hann
  window, half overlap), with the order lines ``n * speed(t)`` drawn over them and the speed
  beside them.
"""

from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter
from matplotlib.transforms import blended_transform_factory

from ..analysis.harmonics import harmonics
from ..analysis.spectrum import to_db
from ..errors import SignalError
from ._common import RunLike, _figure_legend, _title, si_scale
from ._series import abs_range

__all__ = ["speed_changes", "order_tracks", "order_segments", "draw_run_up",
           "draw_spectrogram", "run_up_size", "spectrogram_size"]

_BLOCKS = 150            # order-tracking blocks over a run (about)
_MAX_CHANNELS = 4        # channels drawn in a spectrogram
_CHANNEL_STYLES = ["-", "--", "-.", ":"]


def speed_changes(results: RunLike) -> bool:
    """True for a run whose rotating speed changes by more than 5 % over at least 20
    revolutions (a start from standstill to one speed is not a run-up)."""
    rng = abs_range(results.speed_hz, nonzero=True)  # by parts for a long run's file
    if rng is None:
        return False
    lo, hi = rng
    revs = abs(float(results.theta_rad[-1] - results.theta_rad[0])) / (2 * math.pi)
    return hi > 0 and (hi - lo) > 0.05 * hi and revs >= 20


def order_tracks(results: RunLike, signal: str, orders=None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Order tracking over blocks of whole revolutions.

    Returns
    -------
    speed_hz : ndarray, shape (blocks,)
        Mean speed of each block [Hz].
    time_s : ndarray, shape (blocks,)
        Mid time of each block [s].
    c : ndarray of complex, shape (blocks, orders, channels)
        ``A exp(j phi)`` of ``A cos(n theta + phi)`` per block [channel unit].
    """
    orders = list(results.orders if orders is None else orders)
    theta = np.asarray(results.theta_rad, float)
    sign = 1.0 if theta[-1] >= theta[0] else -1.0
    th = sign * theta
    revs = (th[-1] - th[0]) / (2 * math.pi)
    k = max(2, int(math.ceil(revs / _BLOCKS)))   # revolutions per block
    edges = np.searchsorted(th, th[0] + 2 * math.pi * k * np.arange(int(revs // k) + 1))
    x = results.signals[signal]
    need = 2 * (2 * len(orders) + 1)
    sp, tm, cs = [], [], []
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        if b - a < need:
            continue
        try:
            c = np.asarray(harmonics(x[a:b], theta[a:b], orders)).reshape(len(orders), -1)
        except SignalError:
            continue
        sp.append(float(np.mean(np.abs(results.speed_hz[a:b]))))
        tm.append(float(np.mean(results.time_s[a:b])))
        cs.append(c)
    if not cs:
        return np.zeros(0), np.zeros(0), np.zeros((0, len(orders), x.shape[1]), complex)
    return np.array(sp), np.array(tm), np.array(cs)


_HOLD_REL = 0.002  # a block whose speed changes by less than this of the top speed: a hold
_PHASE_SNR = 5.0  # phase drawn where the amplitude exceeds 5 sigma of its noise estimate
_RAMP_MIN_REL = 0.01  # a ramp changes the speed by at least this of the top speed


def order_segments(results: RunLike, signal: str, orders=None,
                   span_s: tuple[float, float] | None = None) -> list[dict]:
    """The order tracks of :func:`order_tracks` cut into the profile's segments.

    Each block of whole revolutions is a hold (its speed changes by less than 0.2 % of the
    top speed) or a ramp up / down; consecutive blocks of one kind are one segment.
    ``span_s``: only the blocks whose middle lies in this time span [s].

    Returns
    -------
    list of dict
        Per segment: ``kind`` (``"hold"``, ``"up"``, ``"down"``), ``speed_hz`` (blocks,),
        ``c`` (blocks, orders, channels) complex amplitudes, ``noise`` (blocks, channels):
        the standard deviation of an amplitude estimate from the block's residual
        (``sigma sqrt(2 / n)``, ``sigma`` the RMS of what the harmonics leave).
    """
    orders = list(results.orders if orders is None else orders)
    theta = np.asarray(results.theta_rad, float)
    sign = 1.0 if theta[-1] >= theta[0] else -1.0
    th = sign * theta
    revs = (th[-1] - th[0]) / (2 * math.pi)
    k = max(2, int(math.ceil(revs / _BLOCKS)))
    edges = np.searchsorted(th, th[0] + 2 * math.pi * k * np.arange(int(revs // k) + 1))
    x = results.signals[signal]
    speed = np.abs(np.asarray(results.speed_hz, float))
    top = float(np.max(speed)) if speed.size else 0.0
    need = 2 * (2 * len(orders) + 1)
    rows = []
    t = np.asarray(results.time_s, float)
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        if b - a < need:
            continue
        if span_s is not None and not span_s[0] <= 0.5 * (t[a] + t[b - 1]) <= span_s[1]:
            continue
        seg = np.asarray(x[a:b], float)
        try:
            c = np.asarray(harmonics(seg, theta[a:b], orders)).reshape(len(orders), -1)
        except SignalError:
            continue
        # residual: the fit's harmonics and mean removed (Re C exp(j n theta))
        fit = sum(np.real(np.outer(np.exp(1j * o * theta[a:b]), c[m]))
                  for m, o in enumerate(orders))
        res = seg - fit
        res = res - res.mean(axis=0)
        noise = np.sqrt(np.mean(res ** 2, axis=0)) * math.sqrt(2.0 / (b - a))
        d = float(speed[b - 1] - speed[a])
        kind = "hold" if abs(d) <= _HOLD_REL * top else ("up" if d > 0 else "down")
        rows.append((kind, float(np.mean(speed[a:b])), c, noise))
    # a measured speed wanders: a run of "ramp" blocks that changes the speed by less than
    # 1 % of the top speed is a hold (a capture's hold is not drawn as "ramp 200 -> 200 Hz")
    kinds = [r[0] for r in rows]
    i = 0
    while i < len(rows):
        j = i
        while j + 1 < len(rows) and kinds[j + 1] == kinds[i]:
            j += 1
        if kinds[i] != "hold" and abs(rows[j][1] - rows[i][1]) < _RAMP_MIN_REL * top:
            kinds[i : j + 1] = ["hold"] * (j + 1 - i)
        i = j + 1
    rows = [(k, *r[1:]) for k, r in zip(kinds, rows, strict=True)]
    out: list[dict] = []
    for kind, sp, c, noise in rows:
        if not out or out[-1]["kind"] != kind:
            out.append({"kind": kind, "speed_hz": [], "c": [], "noise": []})
        out[-1]["speed_hz"].append(sp)
        out[-1]["c"].append(c)
        out[-1]["noise"].append(noise)
    for g in out:
        g["speed_hz"], g["c"], g["noise"] = (np.array(g["speed_hz"]), np.array(g["c"]),
                                             np.array(g["noise"]))
    return out


def run_up_size(results: RunLike) -> tuple[float, float]:
    n = len(results.orders)
    return max(6.0, 3.6 * min(n, 4) + 1.0), 6.4


_SEGMENT_STYLES = ["-", "--", "-.", ":"]


def draw_run_up(fig: Figure, results: RunLike, signal: str, *, overlay: RunLike | None = None,
                overlay_signal: str | None = None,
                span_s: tuple[float, float] | None = None) -> None:
    """``runup_<signal>.png`` (see the module docstring): each ramp its own trace (solid,
    dashed, ... in profile order), each hold a point with its spread (min-max of its
    blocks), the phase only where the amplitude is 5 sigma above its noise estimate.

    The one layout of the order tracks of simulations and captures: a capture's
    ``order_<signal>.png`` and the simulation-beside-capture ``compare_order_<signal>.png``
    (:mod:`amblab.capture.figures`) are drawn here too. ``overlay`` (its signal
    ``overlay_signal``, default ``signal``) is a second run tracked at the same orders and
    drawn faded in the same axes, channels matched by name; ``span_s`` keeps the blocks
    inside a time span [s] (the span both runs cover).
    """
    orders = list(results.orders)[:4]
    chans = list(results.channels[signal])
    units = list(results.units[signal])
    runs = [(results, signal, 1.0)]
    if overlay is not None and (overlay_signal or signal) in overlay.signals:
        runs.append((overlay, overlay_signal or signal, 0.45))
    tracked = []
    for res, sig, alpha in runs:
        try:
            segs = order_segments(res, sig, orders, span_s)
        except SignalError:
            segs = []
        tracked.append((res, segs, list(res.channels[sig]), alpha))
    axs = fig.subplots(2, len(orders), squeeze=False, sharex=True, height_ratios=[3, 2])
    big = max((float(np.max(np.abs(g["c"]))) for _, segs, _, _ in tracked for g in segs),
              default=0.0)
    unit = units[0] if len(set(units)) == 1 else ""
    factor, shown = si_scale(big, unit)
    scale = factor if unit else 1.0
    for j, order in enumerate(orders):
        amp, ph = axs[0, j], axs[1, j]
        for _res, segs, names, alpha in tracked:
            ramps = [g for g in segs if g["kind"] != "hold"]
            lw = 1.1 if alpha == 1.0 else 0.9
            for i, ch in enumerate(chans):
                if ch not in names:
                    continue
                ii, color = names.index(ch), f"C{i % 10}"
                for r, g in enumerate(ramps):
                    a = np.abs(g["c"][:, j, ii]) * scale
                    sp = g["speed_hz"]
                    amp.semilogy(sp, np.where(a > 0, a, np.nan), color=color, lw=lw,
                                 alpha=alpha, ls=_SEGMENT_STYLES[r % 4])
                    ok = np.abs(g["c"][:, j, ii]) > _PHASE_SNR * g["noise"][:, ii]
                    ph.plot(sp[ok], np.degrees(np.angle(g["c"][ok, j, ii])), ".",
                            color=color, ms=2.5, alpha=alpha)
                for g in segs:
                    if g["kind"] != "hold":
                        continue
                    a = np.abs(g["c"][:, j, ii]) * scale
                    sp = float(np.mean(g["speed_hz"]))
                    mid = float(np.median(a))
                    amp.errorbar([sp], [mid], yerr=[[mid - a.min()], [a.max() - mid]],
                                 fmt="o" if alpha == 1.0 else "s", color=color, ms=4,
                                 capsize=3, lw=1.0, alpha=alpha)
                    ok = np.abs(g["c"][:, j, ii]) > _PHASE_SNR * g["noise"][:, ii]
                    if np.any(ok):
                        ph.plot([sp], [np.degrees(np.angle(np.mean(g["c"][ok, j, ii])))],
                                "o" if alpha == 1.0 else "s", color=color, ms=4, alpha=alpha)
        amp.set_title(f"order {order:g}x", fontsize="small")
        amp.grid(True, which="both", alpha=0.3)
        ph.grid(True, alpha=0.3)
        ph.set_ylim(-180, 180)
        ph.set_yticks([-180, -90, 0, 90, 180])
        ph.set_xlabel("rotor speed [Hz]")
        # ticks at 1, 2, 5 of each decade: an order spanning less than a decade still has
        # labelled ticks; labels like 0.02, not "0.00"
        amp.yaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
        amp.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:.3g}"))
        amp.yaxis.set_minor_formatter(NullFormatter())
        top = amp.secondary_xaxis("top", functions=(lambda hz: 60.0 * hz, lambda r: r / 60.0))
        top.set_xlabel("[rpm]", fontsize="small")
    axs[0, 0].set_ylabel(f"amplitude [{shown}]" if unit else "amplitude [channel unit]")
    axs[1, 0].set_ylabel("phase [deg]")
    for i, ch in enumerate(chans):  # the channels' colours in the legend (holds only too)
        axs[0, 0].plot([], [], color=f"C{i % 10}", lw=1.1, label=ch)
    segs0 = tracked[0][1]
    for r, g in enumerate([g for g in segs0 if g["kind"] != "hold"]):  # the segments' styles
        axs[0, 0].plot([], [], color="0.3", ls=_SEGMENT_STYLES[r % 4],
                       label=f"ramp {g['speed_hz'][0]:.4g} -> {g['speed_hz'][-1]:.4g} Hz")
    if any(g["kind"] == "hold" for g in segs0):
        axs[0, 0].errorbar([], [], yerr=[], fmt="o", color="0.3", capsize=3,
                           label="hold: median, min-max")
    if len(tracked) > 1:
        for res, _segs, _names, alpha in tracked:
            axs[0, 0].plot([], [], color="0.3", lw=1.1, alpha=alpha,
                           marker="o" if alpha == 1.0 else "s",
                           label=f"{_run_label(res)}{' (faded)' if alpha < 1.0 else ''}")
    _figure_legend(fig, axs[0, 0], title="channels and segments (A cos(n theta + phi), blocks "
                   "of whole revolutions; phase where A > 5 sigma of its noise)", ncols=6)
    what = f"order tracking of '{signal}' against speed"
    if len(tracked) > 1:
        what += f", {_run_label(tracked[1][0])} faded"
    fig.suptitle(_title(results, what))


def _run_label(res: RunLike) -> str:
    meta = getattr(res, "meta", None)
    return str(meta.get("run") or "run") if isinstance(meta, dict) else "run"


def spectrogram_size(results: RunLike, signal: str) -> tuple[float, float]:
    n = min(results.signals[signal].shape[1], _MAX_CHANNELS)
    return 3.2 * n + 2.2, 6.0


def draw_spectrogram(fig: Figure, results: RunLike, signal: str) -> None:
    """``spectrogram_<signal>.png`` (see the module docstring)."""
    x = results.signals[signal]
    dt = results.dt_s
    t = results.time_s
    n = x.shape[0]
    # bins of at most a quarter of the slowest speed, so that the orders are apart
    sp = np.abs(np.asarray(results.speed_hz, float))
    slow = float(np.min(sp[sp > 0])) if np.any(sp > 0) else 1.0 / (n * dt)
    nseg = int(2 ** math.ceil(math.log2(max(16.0, 4.0 / (slow * dt)))))
    nseg = max(16, min(nseg, int(2 ** math.floor(math.log2(max(16, n // 8))))))
    hop = max(1, nseg // 4)
    starts = np.arange(0, n - nseg + 1, hop)
    win = np.hanning(nseg)
    f = np.fft.rfftfreq(nseg, dt)
    orders = list(results.orders)
    f_top = min(0.5 / dt, (max(orders) + 1.5) * float(np.max(np.abs(results.speed_hz))))
    if not f_top > 0:
        f_top = 0.5 / dt
    keep = f <= f_top
    nch = min(x.shape[1], _MAX_CHANNELS)
    axs = fig.subplots(1, nch + 1, sharey=True, squeeze=False,
                       width_ratios=[3] * nch + [1])[0]
    tc = t[starts] + 0.5 * nseg * dt
    dbs = []
    for j in range(nch):
        seg = np.stack([x[s:s + nseg, j] for s in starts])
        seg = seg - seg.mean(axis=1, keepdims=True)
        amp = 2.0 * np.abs(np.fft.rfft(seg * win, axis=1)) / win.sum()  # A of A cos(...)
        dbs.append(to_db(amp[:, keep]))
    # the colour range from the steady content: the 99.5th percentile of the bins after the
    # first tenth of the run (a start transient's single peak no longer sets it)
    skip = len(tc) // 10
    top = max(float(np.percentile(d[skip:], 99.5)) for d in dbs) if dbs else 0.0
    units = set(results.units[signal][:nch])
    for j in range(nch):
        ax = axs[j]
        mesh = ax.pcolormesh(f[keep], tc, dbs[j], shading="nearest", cmap="viridis",
                             vmin=top - 80.0, vmax=top, rasterized=True)
        trans = blended_transform_factory(ax.transData, ax.transAxes)
        for order in orders:
            fo = order * np.abs(results.speed_hz)
            ax.plot(fo, t, color="w", lw=0.8, ls="--", alpha=0.9)
            if fo[-1] < f_top:
                ax.text(fo[-1], 1.005, f"{order:g}x", color="k", fontsize="x-small",
                        ha="center", va="bottom", transform=trans)
        ax.set_xlim(0.0, f_top)
        ax.set_xlabel("frequency [Hz]")
        ch, unit = results.channels[signal][j], results.units[signal][j]
        ax.set_title(ch if len(units) == 1 else f"{ch} [dB re 1 {unit}]", fontsize="small",
                     loc="left")
    unit = next(iter(units)) if len(units) == 1 else ""
    cb = fig.colorbar(mesh, ax=list(axs[:nch]), location="bottom", fraction=0.06, pad=0.02,
                      aspect=60)
    cb.set_label(f"amplitude [dB re 1 {unit}]" if unit else "amplitude [dB re 1 unit]",
                 fontsize="small")
    axs[0].set_ylabel("time [s]")
    sp_ax = axs[-1]
    sp_ax.plot(results.speed_hz, t, color="k", lw=1.0)
    sp_ax.set_xlabel("speed [Hz]")
    sp_ax.grid(True, alpha=0.3)
    sp_ax.set_title("rotor speed", fontsize="small")
    axs[0].set_ylim(float(t[0]), float(t[-1]))
    fig.suptitle(_title(results, f"spectrogram of '{signal}' (Hann, {nseg * dt * 1e3:.3g} ms "
                        f"segments) with the order lines n x speed (dashed)"))

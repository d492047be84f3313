"""Orbits: the x-y displacement of each bearing plane per analysis window (ISO 14839-2).

The planes are those of ``results.meta["machine"]`` (a plant's ``bearing_planes`` or a
capture's, :class:`amblab.plants.planes.BearingPlane`: channel combinations weighted to
metres, the minimum radial clearance ``C_min``); a run that declares none gets one plane per
pair of its displacement channels named alike (``XT``/``YT``, ``x_A``/``y_A``: a channel whose
``x``/``X`` replaced by ``y``/``Y`` names another of the same unit; currents [A] are left out),
drawn in the channels' own unit and without a clearance.

``orbit_<plane>.png``: one panel per analysis window, the orbit over the window's analyzed
span, its largest radius ``D_max`` marked, and with a clearance the circle ``C_min`` and the
ISO 14839-2 zone limits (0.3 / 0.4 / 0.5 ``C_min``), ``D_max / C_min`` and the zone in the
panel's title; an orbit much smaller than ``C_min`` is drawn at its own scale. An ``overlay``
run (a simulation beside a capture) is drawn dashed.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from ..analysis.iso import ISO_14839_2_LIMITS, displacement_zone
from ..analysis.series import block_rows
from ..plants.planes import BearingPlane, Machine
from ._common import RunLike, _figure_legend, _save, si_scale
from ._series import is_lazy

__all__ = ["orbit_planes", "draw_orbit", "orbit_size", "plot_orbits"]

_COLORS = ["C0", "C1", "C2", "C3", "C4", "C5", "C6", "C8", "C9"]
_ZONE_COLORS = {"A": "#2a9d8f", "B": "#d4a017", "C": "#d62828"}  # line above the zone
_MAX_ORBIT_POINTS = 4000
#: orbits smaller than this fraction of C_min are drawn at their own scale
_ZOOM_BELOW = 0.15


def _label(res, default: str) -> str:
    return str(res.meta.get("run") or default) if isinstance(res.meta, dict) else default


def _pair_name(x: str) -> str:
    for k, ch in enumerate(x):
        if ch in "xX":
            rest = (x[:k] + x[k + 1:]).strip("_- ")
            return rest or x
    return x


def orbit_planes(results: RunLike) -> list[tuple[BearingPlane, str]]:
    """The planes to draw and the unit of their coordinates (``"m"`` for declared planes)."""
    machine = Machine.from_meta(results.meta.get("machine")) \
        if isinstance(results.meta, dict) else None
    if machine is not None and machine.planes:
        return [(p, "m") for p in machine.planes if p.signal in results.signals]
    signal = "y" if "y" in results.signals else None
    if signal is None:
        return []
    chans = list(results.channels[signal])
    units = dict(zip(chans, results.units[signal], strict=True))
    planes, used = [], set()
    for c in chans:
        if c in used or units[c] == "A":
            continue
        for k, ch in enumerate(c):
            if ch not in "xX":
                continue
            other = c[:k] + ("y" if ch == "x" else "Y") + c[k + 1:]
            if other in chans and other not in used and units[other] == units[c]:
                planes.append((BearingPlane(_pair_name(c), c, other, signal=signal),
                               units[c]))
                used.update((c, other))
                break
    return planes


def _parts(res: RunLike, a: int, b: int, align: int = 1):
    """``(a, b)`` parts of rows ``a .. b - 1``: the whole span for arrays, else parts of
    about :func:`~amblab.analysis.series.block_rows` rows (a multiple of ``align``)."""
    if not is_lazy(res.time_s):
        yield a, b
        return
    size = max(align, (block_rows() // align) * align)
    for p in range(a, b, size):
        yield p, min(b, p + size)


def _largest(res: RunLike, plane: BearingPlane, a: int, b: int) -> tuple[float, float, float]:
    """Largest ``hypot(x, y)`` of a plane over rows ``a .. b - 1`` and its ``x``, ``y``
    (the first sample reaching it), by parts for a long run's file."""
    best = (-1.0, 0.0, 0.0)
    for p, q in _parts(res, a, b):
        x, y = plane.evaluate(res.signals, res.channels, slice(p, q))
        r = np.hypot(x, y)
        k = int(np.argmax(r))
        if r[k] > best[0]:
            best = (float(r[k]), float(x[k]), float(y[k]))
    return best


def _every(res: RunLike, plane: BearingPlane, a: int, b: int, step: int
           ) -> tuple[np.ndarray, np.ndarray, tuple[float, float, float]]:
    """The plane's ``x``, ``y`` at rows ``a, a + step, ...`` below ``b`` and its
    :func:`_largest` over rows ``a .. b - 1``, in one walk (by parts)."""
    xs, ys = [], []
    best = (-1.0, 0.0, 0.0)
    for p, q in _parts(res, a, b, step):
        x, y = plane.evaluate(res.signals, res.channels, slice(p, q))
        xs.append(x[::step].copy())  # not views: each part is freed once read (an hour's
        ys.append(y[::step].copy())  # views held every part of the plane: 550 MB)
        r = np.hypot(x, y)
        k = int(np.argmax(r))
        if r[k] > best[0]:  # the first sample reaching the largest, whatever the parts
            best = (float(r[k]), float(x[k]), float(y[k]))
    return np.concatenate(xs), np.concatenate(ys), best


def orbit_size(results: RunLike) -> tuple[float, float]:
    """Figure size [in]: one square panel per analysis window (up to 3 in a row)."""
    nw = len(results.windows)
    return 4.2 * min(nw, 3) + 0.8, 4.6 * math.ceil(nw / 3) + 0.6


def draw_orbit(fig: Figure, results: RunLike, plane: BearingPlane, unit: str = "m", *,
               overlay: RunLike | None = None, overlay_plane: BearingPlane | None = None
               ) -> None:
    """``orbit_<plane>.png`` of one plane (see the module docstring)."""
    runs = [(results, plane, "-")]
    if overlay is not None and overlay_plane is not None:
        runs.append((overlay, overlay_plane, "--"))
    nw = len(results.windows)
    axes = fig.subplots(math.ceil(nw / 3), min(nw, 3), squeeze=False).ravel()
    top = 0.0
    walks = {}  # (run, window) -> (span, (xs, ys, largest)): one walk of each window
    for i, (res, p, _) in enumerate(runs):
        n, whole = len(res.time_s), None
        for w in results.windows:
            win = next((v for v in res.windows if v.name == w.name), None)
            if win is None:
                continue
            span, _ = res.window_span(win)
            step = max(1, (span.stop - span.start) // _MAX_ORBIT_POINTS)
            walks[i, w.name] = span, _every(res, p, span.start, span.stop, step)
            if span.start == 0 and span.stop == n:  # the record: its largest is read
                whole = walks[i, w.name][1][2]
        top = max(top, (whole or _largest(res, p, 0, n))[0])
    clearance = plane.clearance_m if unit == "m" else None
    zoom = clearance is not None and top < _ZOOM_BELOW * clearance
    factor, shown = si_scale(top if zoom or clearance is None else clearance, unit)
    for ax, w in zip(axes, results.windows, strict=False):
        dmax = []
        for i, (res, p, ls) in enumerate(runs):
            if (i, w.name) not in walks:
                continue
            span, (xs, ys, (rk, xk, yk)) = walks[i, w.name]
            ax.plot(xs * factor, ys * factor, ls=ls, lw=0.7,
                    color=_COLORS[i], label=_label(res, "run"))
            ax.plot(xk * factor, yk * factor, "o", ms=5, color=_COLORS[i], mfc="none",
                    label="D_max" if i == 0 else None)
            stop = (res.meta or {}).get("stopped") or {}
            if stop.get("plane") == p.name and win.start_s <= res.time_s[-1] <= win.end_s:
                # the run stopped on this plane: its last sample before the touchdown
                xe, ye = p.evaluate(res.signals, res.channels, slice(len(res.time_s) - 1, None))
                ax.plot(xe[0] * factor, ye[0] * factor, "X", ms=8, color="tab:red",
                        label="touchdown")
                touch = (f"touchdown at t = {stop['t_s']:.4g} s, "
                         f"{stop['speed_hz']:.4g} Hz (X)")
            else:
                touch = None
            text = f"{rk * factor:.3g} {shown}"
            if clearance:
                zone = displacement_zone(float(rk), clearance)
                text += f" = {rk / clearance:.2f} C_min (zone {zone})"
            dmax.append(text if len(runs) == 1 else f"{_label(res, 'run')} {text}")
            if touch:
                dmax.append(touch)
        if clearance and not zoom:
            c = clearance * factor
            phi = np.linspace(0, 2 * np.pi, 361)
            ax.plot(c * np.cos(phi), c * np.sin(phi), color="k", lw=1.2,
                    label=f"C_min = {c:.3g} {shown}")
            for lim, zone in zip(ISO_14839_2_LIMITS, "ABC", strict=True):
                ax.plot(lim * c * np.cos(phi), lim * c * np.sin(phi), ls=":", lw=1.0,
                        color=_ZONE_COLORS[zone],
                        label=f"zone {zone}/{chr(ord(zone) + 1)} ({lim:g} C_min)")
        if zoom:  # the orbit is small against C_min: show it, the circles are outside
            lim = 1.25 * top * factor
            dmax.append(f"(C_min = {clearance * factor:.3g} {shown}: outside the view)")
        else:
            lim = 1.1 * max(top, clearance or 0.0) * factor
        ax.set_xlim(-lim, lim)
        ax.set_ylim(-lim, lim)
        ax.set_aspect("equal", adjustable="box")
        xl = "x" if unit == "m" else next(iter(plane.x))
        yl = "y" if unit == "m" else next(iter(plane.y))
        # the D_max lines under the axes (a title of several lines ran into the figure's)
        ax.set_xlabel(f"{xl} [{shown}]\n" + "\n".join(f"D_max {d}" if i == 0 else d
                                                     for i, d in enumerate(dmax)),
                      fontsize="small")
        ax.set_ylabel(f"{yl} [{shown}]")
        ax.set_title(f"window '{w.name}'", fontsize="small")
        ax.grid(True, alpha=0.4)
    for ax in axes[nw:]:
        ax.set_visible(False)
    _figure_legend(fig, axes[0], title=None, ncols=3)
    hint = "" if unit == "m" else (f" (sensor signals in {unit}: the plant declares no "
                                   "bearing planes in metres)")
    fig.suptitle(f"{results.name}: orbit of plane '{plane.name}'"
                 + (" (ISO 14839-2)" if clearance else "") + hint, fontsize="medium")


def plot_orbits(results: RunLike, path_for: Callable[[str], os.PathLike], *,
                overlay: RunLike | None = None) -> list[Path]:
    """One orbit figure per bearing plane of ``results`` written as PNG files.

    Parameters
    ----------
    results : Results
        A run or a capture (planes of ``meta["machine"]``, else found by channel name).
    path_for : callable
        ``plane name -> file path``.
    overlay : Results, optional
        A second run drawn dashed (same planes by name; its planes serve both when
        ``results`` declares none).

    Returns
    -------
    list of Path
    """
    planes = orbit_planes(results)
    others = orbit_planes(overlay) if overlay is not None else []
    if not planes or (planes[0][1] != "m" and others and others[0][1] == "m"):
        planes = others  # e.g. planes declared for the capture only: same channel names
    paths = []
    for plane, unit in planes:
        match = next((p for p, _ in others if p.name == plane.name), None)
        fig = Figure(figsize=orbit_size(results), layout="constrained")
        draw_orbit(fig, results, plane, unit, overlay=overlay, overlay_plane=match)
        paths.append(_save(fig, path_for(plane.name)))
    return paths

"""Figures of the loop: sensitivity with the ISO 14839-3 zones, controller Bode, Nyquist.

They read ``results.loop_data()`` (the frequency responses :func:`amblab.run` stores, see
:func:`amblab.runner.loop_checks.loop_responses`: the loop as implemented at the frozen speed
``speed_hz``, plug-ins off and on) and ``results.meta["stability"]`` (the margins, of the
loop with its plug-ins on), so a run read back from ``results.h5`` draws them too; a capture
without a loop draws none.

* ``sensitivity.png``: ``|S|`` (solid) and ``|T|`` (thin) per axis in dB over frequency [Hz,
  log], the ISO 14839-3 zones of peak ``|S|`` shaded (B from 9.5 dB, C from 12 dB, D from 14 dB)
  and named, the harmonics of the run's speed range shaded (``1x``, ``2x``, ...), and with
  plug-ins ``|S|`` of the loop with them on (dashed);
* ``bode_controller.png``: magnitude [dB re 1 control unit per error unit] and phase [deg] of
  each axis's controller ``C_ii`` over frequency [Hz];
* ``nyquist.png``: each axis's loop gain ``L_i`` in the complex plane near ``-1`` (unit
  circle, ``-1``, the circle ``|1 + L| = 1/max|S|`` of the worst axis), the phase crossovers
  (gain margins lower and upper) and the gain crossover (phase margin) marked.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from matplotlib.transforms import blended_transform_factory

from ..analysis.iso import ISO_ZONE_BOUNDARIES
from ..analysis.spectrum import to_db
from ._common import RunLike, _figure_legend, _title
from ._series import abs_range

__all__ = ["draw_sensitivity", "draw_bode_controller", "draw_nyquist", "has_loop",
           "loop_size"]

_S_TOP_DB = 25.0  # top of the sensitivity axes [dB]
_AXIS_COLORS = ["C0", "C1", "C2", "C3", "C4", "C5", "C6", "C8", "C9", "C7"]


def has_loop(results: RunLike) -> bool:
    """True if the run carries its loop's frequency responses."""
    getter = getattr(results, "loop_data", None)
    data = getter() if callable(getter) else getattr(results, "loop", {})
    return bool(data) and "S" in data


def _loop(results: RunLike) -> dict:
    getter = getattr(results, "loop_data", None)
    return getter() if callable(getter) else results.loop


def loop_size(results: RunLike) -> tuple[float, float]:
    """Figure size [in] of the sensitivity figure: one panel per axis, two columns."""
    n = len(_loop(results)["axes"])
    rows = (n + 1) // 2 if n > 1 else 1
    return (11.0 if n > 1 else 8.0), 1.6 + 2.6 * rows


def _speed_range(results: RunLike) -> tuple[float, float]:
    lo_hi = abs_range(results.speed_hz)  # by parts for a long run's file
    if lo_hi is None:
        raise ValueError("zero-size array to reduction operation minimum which has no identity")
    return lo_hi


def _mark_harmonics(ax, results: RunLike, f_max: float, top: bool) -> None:
    """Shade ``n * [slowest, fastest speed]`` of each order (a line at constant speed)."""
    lo, hi = _speed_range(results)
    if hi <= 0:
        return
    trans = blended_transform_factory(ax.transData, ax.transAxes)
    for order in results.orders:
        a, b = order * lo, order * hi
        if a >= f_max:
            continue
        if b - a > 1e-3 * b:
            ax.axvspan(max(a, 1e-9), min(b, f_max), color="0.55", alpha=0.18, lw=0, zorder=0)
        else:
            ax.axvline(a, color="0.35", ls=":", lw=1.0, zorder=0)
        if top:  # inside the axes, at the bottom: clear of the titles and the zone names
            ax.text(np.sqrt(max(a, 1e-9) * min(b, f_max)) if b > a else a, 0.015,
                    f"{order:g}x", transform=trans, ha="center", va="bottom",
                    fontsize="x-small", color="0.25")


_ZONE_FILL = {"B": "#fff6c8", "C": "#ffe2bd", "D": "#fbd0d0"}


def _zone_lines(ax, label: bool, y_top: float) -> None:
    """ISO 14839-3 zone limits on |S| [dB], zones B/C/D shaded and named in the right margin."""
    b = [float(to_db(v)) for v in ISO_ZONE_BOUNDARIES]
    edges = [b[0], b[1], b[2], y_top]
    for zone, lo, hi in zip("BCD", edges[:-1], edges[1:], strict=True):
        ax.axhspan(lo, hi, color=_ZONE_FILL[zone], lw=0, zorder=0,
                   label=f"ISO 14839-3 zone {zone}" if label else None)
    trans = blended_transform_factory(ax.transAxes, ax.transData)
    # the letters in the right margin at their bands' centres; B (9.5-12 dB) and C (12-14 dB)
    # are 2 dB apart, less than a letter's height: C goes one letter to the right of B
    centres = [b[0] - 4.0, *(0.5 * (lo + hi) for lo, hi in zip(edges[:-1], edges[1:],
                                                                strict=True))]
    for y, zone, x in zip(centres, "ABCD", (1.008, 1.008, 1.045, 1.008), strict=True):
        ax.text(x, y, zone, transform=trans, ha="left", va="center", fontsize="small",
                color="firebrick", fontweight="bold", clip_on=False)


def _plugins_label(data: dict, results: RunLike) -> str:
    """Legend of ``|S|`` with the plug-ins: the frozen speed it holds at, when the run's
    speed changes (a time-varying plug-in has a different loop at every speed)."""
    sp = data.get("S_plugins_speed_hz", data.get("speed_hz"))
    lo, hi = _speed_range(results)
    if isinstance(sp, int | float) and np.isfinite(sp):
        return f"|S| with the plug-ins on, frozen at {float(sp):.4g} Hz"
    if hi > lo:
        return "|S| with the plug-ins on (one frozen speed)"
    return "|S| with the plug-ins on"


def draw_sensitivity(fig: Figure, results: RunLike) -> None:
    """``sensitivity.png`` (see the module docstring)."""
    data = _loop(results)
    f = np.asarray(data["f_hz"], float)
    axes_names = list(data["axes"])
    n = len(axes_names)
    cols = 2 if n > 1 else 1
    rows = (n + cols - 1) // cols
    axs = fig.subplots(rows, cols, squeeze=False, sharex=True, sharey=True).ravel()
    stab = results.meta.get("stability", {}) if isinstance(results.meta, dict) else {}
    per_axis = stab.get("axes", {})
    s_pl = data.get("S_plugins")
    for i, name in enumerate(axes_names):
        ax = axs[i]
        s_db = to_db(np.abs(data["S"][i]))
        t_db = to_db(np.abs(data["T"][i]))
        ax.semilogx(f, s_db, color="C0", lw=1.4, label="|S| stabilizer only"
                    if s_pl is not None else "|S|")
        ax.semilogx(f, t_db, color="C2", lw=0.9, label="|T|")
        if s_pl is not None and i < len(s_pl):
            ax.semilogx(f, to_db(np.abs(s_pl[i])), color="C3", lw=1.1, ls="--",
                        label=_plugins_label(data, results))
        _zone_lines(ax, label=(i == 0), y_top=_S_TOP_DB)
        _mark_harmonics(ax, results, f[-1], top=True)
        a = per_axis.get(name)
        title = name
        if a:
            title += (f": peak |S| {a['peak_s']:.2f} ({to_db(a['peak_s']):.1f} dB) at "
                      f"{a['peak_s_freq_hz']:.4g} Hz, zone {a['iso_zone']}")
            ax.plot([a["peak_s_freq_hz"]], [to_db(a["peak_s"])], "o", color="C0", ms=4)
        ax.set_title(title, fontsize="small", loc="left")
        ax.grid(True, which="both", alpha=0.3)
        ax.set_ylim(-40.0, _S_TOP_DB)
        if i % cols == 0:
            ax.set_ylabel("magnitude [dB]")
    for ax in axs[n:]:
        ax.set_visible(False)
    for ax in axs[max(n - cols, 0):n]:
        ax.set_xlabel("frequency [Hz]")
        ax.xaxis.set_tick_params(labelbottom=True)
    axs[0].set_xlim(max(f[0], 1.0), f[-1])
    lo, hi = _speed_range(results)
    spd = f"{lo:.4g} Hz" if hi == lo else f"{lo:.4g}-{hi:.4g} Hz"
    _figure_legend(fig, axs[0], title=f"grey: harmonic orders over the run's speed ({spd})")
    zone = stab.get("zone")
    fig.suptitle(_title(results, "sensitivity |S| and complementary sensitivity |T| per axis"
                        + (f" (loop: zone {zone})" if zone else "")))


def draw_bode_controller(fig: Figure, results: RunLike) -> None:
    """``bode_controller.png`` (see the module docstring)."""
    data = _loop(results)
    f = np.asarray(data["f_hz"], float)
    c = np.asarray(data["C"])
    names = list(data.get("controller_axes", data["axes"]))[:c.shape[0]]
    mag, ph = fig.subplots(2, 1, sharex=True, height_ratios=[3, 2])
    y_units = _units(results, "y")
    u_units = _units(results, "u")
    for i, name in enumerate(names):
        color = _AXIS_COLORS[i % len(_AXIS_COLORS)]
        mag.semilogx(f, to_db(np.abs(c[i])), color=color, lw=1.1, label=f"C {name}")
        ph.semilogx(f, np.degrees(np.unwrap(np.angle(c[i]))), color=color, lw=1.1)
    _mark_harmonics(mag, results, f[-1], top=True)
    _mark_harmonics(ph, results, f[-1], top=False)
    unit = ""
    if y_units and u_units and len(set(y_units)) == 1 and len(set(u_units)) == 1:
        unit = f" re 1 {u_units[0]}/{y_units[0]}"
    mag.set_ylabel(f"|C| [dB{unit}]")
    ph.set_ylabel("phase [deg]")
    ph.set_xlabel("frequency [Hz]")
    for ax in (mag, ph):
        ax.grid(True, which="both", alpha=0.3)
    ph.set_xlim(max(f[0], 1.0), f[-1])
    _figure_legend(fig, mag, title="stabilizer, error -> control, per axis (diagonal entries)")
    fig.suptitle(_title(results, f"stabilizer frequency response (discrete, up to the Nyquist "
                        f"frequency {f[-1]:.4g} Hz)"))


def _units(results: RunLike, signal: str) -> list[str]:
    units = getattr(results, "units", {}) or {}
    return list(units.get(signal, []))


def _same_loops(ls: np.ndarray, names: list[str]) -> list[list[int]]:
    """Axes grouped by identical loop gains (a symmetric rotor's x and y): drawn once."""
    groups: list[list[int]] = []
    for i in range(len(names)):
        for g in groups:
            a, b = ls[g[0]], ls[i]
            ok = np.isfinite(a) & np.isfinite(b)
            if ok.any() and np.allclose(a[ok], b[ok], rtol=1e-9, atol=1e-12):
                g.append(i)
                break
        else:
            groups.append([i])
    return groups


def _margins_text(a: dict) -> str:
    """``": GM 0.43 / 23.9, PM 56 deg"`` of an axis's stability record (empty if none)."""
    parts = []
    gms = [a.get(k) for k in ("gm_lower", "gm_upper")]
    shown = [f"{g:.3g}" for g in gms if g and np.isfinite(g) and g > 0]
    if shown:
        parts.append("GM " + " / ".join(shown))
    pm = a.get("phase_margin_deg")
    if pm is not None and np.isfinite(pm):
        parts.append(f"PM {pm:.1f} deg at {a.get('pm_freq_hz', float('nan')):.4g} Hz")
    return (": " + ", ".join(parts)) if parts else ""


def draw_nyquist(fig: Figure, results: RunLike) -> None:
    """``nyquist.png`` (see the module docstring)."""
    data = _loop(results)
    # the loop the margins are reported for: with the plug-ins on when it has them
    ls = np.asarray(data["L_plugins"] if "L_plugins" in data else data["L"])
    names = list(data["axes"])
    stab = results.meta.get("stability", {}) if isinstance(results.meta, dict) else {}
    per_axis = stab.get("axes", {})
    ax = fig.subplots()
    th = np.linspace(0, 2 * np.pi, 400)
    ax.plot(np.cos(th), np.sin(th), color="0.5", lw=0.8, ls=":", label="unit circle |L| = 1")
    worst = max(per_axis.values(), key=lambda a: a["peak_s"], default=None)
    if worst is not None and worst.get("peak_s"):
        r = 1.0 / worst["peak_s"]
        ax.plot(-1 + r * np.cos(th), r * np.sin(th), color="k", lw=0.9,
                label=f"|1 + L| = 1/max|S| = {r:.2f} (worst axis)")
        for b in ISO_ZONE_BOUNDARIES[:1]:
            ax.plot(-1 + np.cos(th) / b, np.sin(th) / b, color="k", lw=0.7, ls="--",
                    alpha=0.6, label=f"|S| = {b:g} (ISO A/B limit)")
    ax.plot([-1], [0], "x", color="k", ms=9, mew=2, label="-1")
    for k, group in enumerate(_same_loops(ls, names)):
        i, name = group[0], " = ".join(names[j] for j in group)  # identical loops: once
        color = _AXIS_COLORS[k % len(_AXIS_COLORS)]
        z = ls[i]
        ok = np.isfinite(z)
        a = per_axis.get(names[i]) or {}
        ax.plot(z[ok].real, z[ok].imag, color=color, lw=1.2, label=f"L {name}"
                + _margins_text(a))
        ax.plot(z[ok].real, -z[ok].imag, color=color, lw=0.6, ls="--", alpha=0.6)
        for key, mk in (("gm_lower", "v"), ("gm_upper", "^")):
            g = a.get(key)
            if g and np.isfinite(g) and g > 0:
                ax.plot([-1.0 / g], [0.0], mk, color=color, ms=7, mfc="white")
        pm = a.get("phase_margin_deg")
        if pm is not None and np.isfinite(pm):
            ang = np.radians(pm - 180.0)
            ax.plot([np.cos(ang)], [np.sin(ang)], "o", color=color, ms=6)
    ax.axhline(0, color="0.6", lw=0.6)
    ax.axvline(0, color="0.6", lw=0.6)
    ax.set_xlim(-3.5, 1.5)
    ax.set_ylim(-2.5, 2.5)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("Re L")
    ax.set_ylabel("Im L")
    ax.grid(True, alpha=0.3)
    _figure_legend(fig, ax, title="solid: 0 to Nyquist frequency, dashed: negative "
                   "frequencies; markers: v lower GM, ^ upper GM, o PM", ncols=2)
    fig.suptitle(_title(results, "Nyquist plot of the loop gain per axis (other loops closed)"))

"""Runs side by side: the comparison table and figures of a scenario's ``[[variant]]`` runs.

The table is what a paper's comparison reads like (e.g. Kang & Tsao (2016) Table 2: RMS per
axis for "stabilizer only", each plug-in and "levitate only"): for each analysis window and
summarized signal, one row per run and one column per channel.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.figure import Figure

from .analysis.spectrum import amplitude_spectrum, to_db
from .plots import _draw_trace, _figure_legend, _peak_hold, _save, si_scale

if TYPE_CHECKING:
    from .results import Results

__all__ = ["comparison_table", "plot_comparison"]

_POINTS = 6000  # peak-hold bins drawn per spectrum


def comparison_table(runs: dict[str, Results], reference: str | None = None) -> dict[str, Any]:
    """RMS and harmonic levels of several runs, side by side.

    Parameters
    ----------
    runs : dict of str to Results
        Run label -> results (the base run first); the windows and signals are those of
        the first run, matched by name in the others.
    reference : str, optional
        Label of the run the others are compared with (e.g. ``"stabilizer only"``).

    Returns
    -------
    dict
        ``{"runs": [labels], "rms": {window: {signal: {run: {channel: rms}}}},
        "db": {window: {signal: {run: {channel: {order: dB re 1 unit}}}}},
        "units": {signal: {channel: unit}}}``. A run without the window or signal, or whose
        harmonics are undefined there (not rotating), has ``null`` entries. With a
        ``reference`` also ``"reference"``, ``"rms_ratio"`` (RMS / the reference's RMS) and
        ``"db_change"`` (dB minus the reference's dB: negative = suppressed), same nesting.
    """
    labels = list(runs)
    summaries = {k: r.summary() for k, r in runs.items()}
    first = runs[labels[0]]
    rms: dict = {}
    db: dict = {}
    for w in first.windows:
        rms[w.name], db[w.name] = {}, {}
        for sig in first.summarized:
            rms[w.name][sig], db[w.name][sig] = {}, {}
            for lab in labels:
                entry = _window_signal(summaries[lab], w.name, sig)
                if entry is None:
                    rms[w.name][sig][lab] = None
                    db[w.name][sig][lab] = None
                    continue
                rms[w.name][sig][lab] = {ch: v["rms"] for ch, v in entry.items()}
                db[w.name][sig][lab] = {
                    ch: (None if v.get("harmonics") is None
                         else {o: h["db"] for o, h in v["harmonics"].items()})
                    for ch, v in entry.items()}
    units = {sig: dict(zip(first.channels[sig], first.units[sig], strict=True))
             for sig in first.summarized}
    out = {"runs": labels, "rms": rms, "db": db, "units": units}
    if reference is not None:
        out["reference"] = reference
        out["rms_ratio"] = _relative(rms, reference, lambda a, b: a / b if b > 0 else None)
        out["db_change"] = _relative(db, reference, lambda a, b: a - b)
    return out


def _relative(table: dict, ref: str, op) -> dict:
    """``op(value, reference value)`` over a {window: {signal: {run: ...}}} table."""
    def rel(x, r):
        if x is None or r is None:
            return None
        if isinstance(x, dict):
            return {k: rel(v, r.get(k)) for k, v in x.items()}
        return op(x, r)

    return {w: {sig: {run: rel(v, runs.get(ref)) for run, v in runs.items()}
                for sig, runs in sigs.items()} for w, sigs in table.items()}


def _window_signal(summary: dict, window: str, signal: str) -> dict | None:
    for w in summary["windows"]:
        if w["name"] == window:
            return w["signals"].get(signal)
    return None


def plot_comparison(runs: dict[str, Results], outdir: str | os.PathLike) -> list[Path]:
    """Figures comparing the runs, for each signal summarized by the first run.

    ``compare_spectrum_<signal>.png``: amplitude spectra [dB re 1 unit] of every run over the
    last analysis window (trimmed to whole revolutions), one panel per channel.
    ``compare_rms_<signal>.png``: RMS per channel and run in every window, as grouped bars.
    ``compare_time_<signal>.png``: the time traces of every run overlaid, one panel per channel
    (e.g. Kang & Tsao (2016) Fig. 14: the plug-ins' switch-on side by side).

    Parameters
    ----------
    runs : dict of str to Results
        Run label -> results, the base run first.
    outdir : str or PathLike
        Existing directory.

    Returns
    -------
    list of Path
    """
    outdir = Path(outdir)
    labels = list(runs)
    first = runs[labels[0]]
    paths = []
    table = comparison_table(runs)
    for sig in first.summarized:
        stem = "".join(c if c.isalnum() or c in "-_" else "_" for c in sig)
        width = first.signals[sig].shape[1]
        fig = Figure(figsize=(9.0, 1.0 + 2.0 * width), layout="constrained")
        axes = fig.subplots(width, 1, sharex=True, squeeze=False)[:, 0]
        wname = first.windows[-1].name
        f_top = 0.0
        for i, lab in enumerate(labels):
            res = runs[lab]
            win = next((w for w in res.windows if w.name == wname), None)
            if win is None or sig not in res.signals:
                continue
            span, _ = res.window_span(win)
            f_hz, amp = amplitude_spectrum(res.signals[sig][span], res.dt_s)
            amp = amp.reshape(f_hz.size, -1)
            sp = float(np.mean(np.abs(res.speed_hz[span])))
            f_top = max(f_top, 6.0 * sp)
            for j, ax in enumerate(axes):
                ff, aa = _peak_hold(f_hz, amp[:, j], _POINTS)
                ax.plot(ff, to_db(aa), lw=0.8, color=f"C{i % 10}",
                        label=f"{lab} ({sp:.4g} Hz)" if j == 0 else None)
        for j, ax in enumerate(axes):
            unit = first.units[sig][j]
            ax.set_ylabel(f"{first.channels[sig][j]} [dB re 1 {unit}]")
            ax.grid(True, alpha=0.4)
        nyq = 0.5 / first.dt_s
        axes[-1].set_xlim(0.0, min(nyq, f_top) if f_top > 0 else nyq)
        axes[-1].set_xlabel("frequency [Hz]")
        _figure_legend(fig, axes[0], title=None, ncols=3)
        fig.suptitle(f"{first.name}: spectra of '{sig}' side by side, window '{wname}'")
        paths.append(_save(fig, outdir / f"compare_spectrum_{stem}.png"))

        fig = Figure(figsize=(9.0, 1.5 + 2.2 * len(first.windows)), layout="constrained")
        axes = fig.subplots(len(first.windows), 1, squeeze=False)[:, 0]
        chans = first.channels[sig]
        x = np.arange(len(chans))
        bw = 0.8 / max(len(labels), 1)
        for ax, w in zip(axes, first.windows, strict=True):
            for i, lab in enumerate(labels):
                vals = table["rms"][w.name][sig].get(lab)
                if vals is None:
                    continue
                ax.bar(x + (i - (len(labels) - 1) / 2) * bw, [vals[c] for c in chans], bw,
                       color=f"C{i % 10}", label=lab if w is first.windows[0] else None)
            ax.set_xticks(x, chans)
            ax.set_ylabel(f"RMS [{first.units[sig][0]}]")
            ax.set_yscale("log")
            ax.set_title(f"window '{w.name}'", fontsize="small")
            ax.grid(True, axis="y", alpha=0.4)
        _figure_legend(fig, axes[0], title=None, ncols=3)
        fig.suptitle(f"{first.name}: RMS of '{sig}' per run")
        paths.append(_save(fig, outdir / f"compare_rms_{stem}.png"))
        paths.append(_save(_time_figure(runs, sig), outdir / f"compare_time_{stem}.png"))
    return paths


def _time_figure(runs: dict[str, Results], sig: str) -> Figure:
    """Time traces of one signal, every run overlaid (largest first, so none is hidden)."""
    labels = list(runs)
    first = runs[labels[0]]
    width = first.signals[sig].shape[1]
    fig = Figure(figsize=(9.0, 1.2 + 1.9 * width), layout="constrained")
    axes = fig.subplots(width, 1, sharex=True, squeeze=False)[:, 0]
    have = [lab for lab in labels if sig in runs[lab].signals]
    for j, ax in enumerate(axes):
        unit = first.units[sig][j]
        top = max(float(np.max(np.abs(runs[lab].signals[sig][:, j]))) for lab in have)
        factor, shown = si_scale(top, unit)
        size = {lab: float(np.std(runs[lab].signals[sig][:, j])) for lab in have}
        for lab in sorted(have, key=lambda k: -size[k]):
            res = runs[lab]
            _draw_trace(ax, res.time_s, res.signals[sig][:, j] * factor,
                        f"C{labels.index(lab) % 10}", 0.7, label=lab if j == 0 else None)
        ax.set_ylabel(f"{first.channels[sig][j]} [{shown}]" if shown else first.channels[sig][j])
        ax.grid(True, alpha=0.4)
    axes[-1].set_xlabel("time [s]")
    _figure_legend(fig, axes[0], title=None, ncols=3)
    fig.suptitle(f"{first.name}: '{sig}' over time, runs overlaid")
    return fig

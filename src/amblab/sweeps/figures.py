"""Figures of a sweep: each metric against each parameter, a heat map for a 2-D grid,
histograms, and the worst run's spectra.

* ``sweep_<metric>.png``: one panel per parameter, the metric of every simulated run against
  the parameter's value (a list of non-numbers: one column per value); runs that failed their
  design checks or their certification are red crosses on a strip under the panel.
* ``heatmap_<metric>.png`` (a grid of two parameters): the metric over the grid, failed cells
  crossed out, values written in the cells when the grid is small.
* ``sweep_histograms.png``: the distribution of each metric over the simulated runs, the
  worst run marked.
* ``worst_spectrum_<signal>.png``: the worst run's spectra (:func:`amblab.plots.plot_spectra`).
* ``onset_<flag>.png`` (with ``[sweep.onset]``, :mod:`amblab.sweeps.onset`): the share of
  the runs flagged per value of the parameter, the required share and the onset value
  marked; under it the ``time`` column of every flagged run (a run not flagged: a grey tick
  on the strip "none").

The metrics drawn: the objective, ``spectral_radius``, ``peak_s`` and ``[sweep] metrics``.
Drawn on ``matplotlib.figure.Figure`` (Agg backend, no pyplot state).
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from .output import rank

SweepResults = Any  # amblab.sweeps.api.SweepResults (not imported: api imports this module)

__all__ = ["sweep_figures", "metric_label"]

_DPI = 120
_OK = "#1f3b73"
_BAD = "#c0392b"


def metric_label(name: str) -> str:
    """An axis label for a column of ``sweep.csv`` (with its unit)."""
    parts = name.split(".")
    head = parts[0]
    if head == "rms" and len(parts) == 4:
        _, w, sig, ch = parts
        what = f"largest RMS of {sig} over the channels" if ch == "max" else f"RMS of {sig} {ch}"
        return f"{what}, window {w} [signal unit]"
    if head == "db" and len(parts) == 5:
        return f"{parts[2]} {parts[3]} at {parts[4]}, window {parts[1]} [dB re 1 unit]"
    if head == "suppression_db" and len(parts) == 4:
        return f"suppression of {parts[1]} {parts[2]} at {parts[3]} [dB]"
    if head == "convergence_s":
        return f"convergence time of {'.'.join(parts[2:])} after {parts[1]} [s]"
    if head == "spectral_radius":
        return "spectral radius of the loop [-]"
    if head == "drop" and len(parts) >= 2:
        what = _DROP_LABELS.get(parts[-1], parts[-1].replace("_", " "))
        return what.replace("@", f" (plane {parts[1]})" if len(parts) == 3 else "")
    if head == "peak_s":
        return f"peak |S| {'.'.join(parts[1:]) or '(worst channel)'} [-]"
    return name


#: axis labels of the drop report's sweep columns (amblab.studies.drop_table); "@": the plane
_DROP_LABELS = {"backward_whirl": "backward whirl@ (1: yes, 0: no)",
                "whirl_onset_s": "backward whirl onset@ [s]",
                "whirl_onset_after_trip_s": "backward whirl onset after the trip [s]",
                "whirl_max_hz": "largest backward whirl frequency [Hz]",
                "rolling_ratio": "whirl frequency / (Omega R / c_b) [-]",
                "full_rolling_hz": "full rolling rate Omega R / c_b [Hz]",
                "first_contact_s": "first contact [s]",
                "peak_contact_force_n": "peak contact force@ [N]"}


def _file_part(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("_")


def _values(rows: list[dict], path: str) -> tuple[np.ndarray, list[str] | None]:
    vals = [r.get(path) for r in rows]
    if all(isinstance(v, int | float) and not isinstance(v, bool) for v in vals):
        return np.asarray(vals, float), None
    cats: list[str] = []
    keys = [json.dumps(v) if not isinstance(v, str) else v for v in vals]
    for k in keys:
        if k not in cats:
            cats.append(k)
    return np.array([cats.index(k) for k in keys], float), cats


def _metric(rows: list[dict], name: str) -> np.ndarray:
    out = []
    for r in rows:
        v = r.get(name)
        ok = r.get("certified") and not r.get("failure") and isinstance(v, int | float)
        out.append(float(v) if ok else math.nan)
    return np.asarray(out)


def _scatter(res: SweepResults, name: str, path: Path) -> Path:
    rows, paths = res.rows, res.spec.paths
    y = _metric(rows, name)
    failed = np.array([not r.get("certified") or bool(r.get("failure")) for r in rows])
    ncol = min(3, len(paths))
    nrow = math.ceil(len(paths) / ncol)
    fig = Figure(figsize=(4.2 * ncol + 0.6, 3.4 * nrow + 0.8), layout="constrained")
    axes = np.atleast_1d(fig.subplots(nrow, ncol, squeeze=False)).ravel()
    alpha = 0.8 if len(rows) <= 200 else 0.35
    for ax, p in zip(axes, paths, strict=False):
        x, cats = _values(rows, p)
        ok = np.isfinite(y)
        n_sim = int(np.count_nonzero(~failed))
        ax.plot(x[ok], y[ok], "o", ms=3.5, color=_OK, alpha=alpha, mec="none",
                label=f"simulated ({int(ok.sum())})" if ok.sum() == n_sim else
                f"runs with a value ({int(ok.sum())} of {n_sim} simulated)")
        if failed.any():
            lo = np.nanmin(y) if ok.any() else 0.0
            hi = np.nanmax(y) if ok.any() else 1.0
            strip = lo - 0.08 * (hi - lo if hi > lo else 1.0)
            ax.plot(x[failed], np.full(int(failed.sum()), strip), "x", color=_BAD, ms=5,
                    label=f"failed ({int(failed.sum())})")
        if cats is not None:
            ax.set_xticks(range(len(cats)), cats, rotation=20)
        ax.set_xlabel(p)
        ax.set_ylabel(metric_label(name))
        ax.grid(True, alpha=0.4)
        ax.legend(loc="best", fontsize=8)
    for ax in axes[len(paths):]:
        ax.set_visible(False)
    fig.suptitle(f"{res.summary.get('scenario', '')}: {name} over {len(rows)} runs")
    fig.savefig(path, dpi=_DPI)
    return path


def _heatmap(res: SweepResults, name: str, path: Path) -> Path:
    rows = res.rows
    pa, pb = res.spec.parameters
    xa, xb = list(pa.values), list(pb.values)
    grid = np.full((len(xb), len(xa)), math.nan)
    bad = np.zeros_like(grid, bool)
    y = _metric(rows, name)
    key = {json.dumps(v): i for i, v in enumerate(xa)}, {json.dumps(v): j for j, v in
                                                          enumerate(xb)}
    for r, v in zip(rows, y, strict=True):
        i, j = key[0][json.dumps(r[pa.path])], key[1][json.dumps(r[pb.path])]
        grid[j, i] = v
        bad[j, i] = not r.get("certified") or bool(r.get("failure"))
    fig = Figure(figsize=(1.0 + 0.9 * max(len(xa), 5), 1.4 + 0.6 * max(len(xb), 4)),
                 layout="constrained")
    ax = fig.subplots()
    im = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis")
    fig.colorbar(im, ax=ax, label=metric_label(name))
    fmt = [f"{v:g}" if isinstance(v, int | float) else str(v) for v in xa]
    ax.set_xticks(range(len(xa)), fmt, rotation=30 if len(xa) > 6 else 0)
    ax.set_yticks(range(len(xb)), [f"{v:g}" if isinstance(v, int | float) else str(v)
                                   for v in xb])
    ax.set_xlabel(pa.path)
    ax.set_ylabel(pb.path)
    small = grid.size <= 80
    lo, hi = (np.nanmin(grid), np.nanmax(grid)) if np.isfinite(grid).any() else (0.0, 1.0)
    for j in range(len(xb)):
        for i in range(len(xa)):
            if bad[j, i]:
                ax.plot(i, j, "x", color=_BAD, ms=14, mew=2.5)
            elif small and np.isfinite(grid[j, i]):
                light = (grid[j, i] - lo) < 0.5 * (hi - lo)
                ax.text(i, j, f"{grid[j, i]:.3g}", ha="center", va="center", fontsize=8,
                        color="white" if light else "black")
    ax.set_title(f"{res.summary.get('scenario', '')}: {name}"
                 + ("  (x: failed)" if bad.any() else ""))
    fig.savefig(path, dpi=_DPI)
    return path


def _histograms(res: SweepResults, names: list[str], objective: str, path: Path) -> Path:
    ncol = min(3, len(names))
    nrow = math.ceil(len(names) / ncol)
    fig = Figure(figsize=(4.2 * ncol + 0.6, 3.2 * nrow + 0.8), layout="constrained")
    axes = np.atleast_1d(fig.subplots(nrow, ncol, squeeze=False)).ravel()
    worst = rank(res.rows, objective)
    for ax, name in zip(axes, names, strict=False):
        y = _metric(res.rows, name)
        y = y[np.isfinite(y)]
        if y.size:
            ax.hist(y, bins=min(40, max(5, int(np.sqrt(y.size)) * 2)), color=_OK, alpha=0.85)
            if worst and isinstance(worst[0].get(name), int | float):
                ax.axvline(float(worst[0][name]), color=_BAD, ls="--",
                           label=f"worst run ({worst[0]['run']})")
                ax.legend(loc="best", fontsize=8)
        ax.set_xlabel(metric_label(name))
        ax.set_ylabel("runs")
        ax.grid(True, alpha=0.4)
    for ax in axes[len(names):]:
        ax.set_visible(False)
    s = res.summary
    fig.suptitle(f"{s.get('scenario', '')}: {s['n_runs']} runs, "
                 f"{100 * (s['fraction_certified'] or 0):.1f} % certified")
    fig.savefig(path, dpi=_DPI)
    return path


def _onset(res: SweepResults, path: Path) -> Path:
    on = res.summary["onset"]
    spec = res.spec.onset
    per = [e for e in on["per_value"] if e["n_runs"]]
    x = np.array([float(e["value"]) for e in per])
    share = np.array([e["share"] for e in per], float)
    two = spec.time is not None
    fig = Figure(figsize=(7.0, 6.4 if two else 3.8), layout="constrained")
    axes = np.atleast_1d(fig.subplots(2 if two else 1, 1, sharex=True))
    ax = axes[0]
    ax.plot(x, 100 * share, "o-", color=_OK, lw=0.8, label="share of the runs")
    for xi, e in zip(x, per, strict=True):
        ax.annotate(f"{e['n_flagged']}/{e['n_runs']}", (xi, 100 * e["share"]),
                    textcoords="offset points", xytext=(0, 7), ha="center", fontsize=8)
    ax.axhline(100 * spec.share, color="0.4", ls="--", lw=1,
               label=f"onset: {100 * spec.share:.0f} % of the runs")
    if on["onset_value"] is not None:
        ax.axvline(float(on["onset_value"]), color=_BAD, lw=1.2,
                   label=f"onset {spec.parameter} = {on['onset_value']:g}")
    ax.set_ylim(-5, 115)
    ax.set_ylabel(f"runs with {metric_label(spec.flag).split(' (')[0]} [%]")
    ax.grid(True, alpha=0.4)
    ax.legend(loc="center right", fontsize=8)
    if two:
        ax = axes[1]
        rows = [r for r in res.rows if r.get("certified") and not r.get("failure")]
        xs = np.array([float(r[spec.parameter]) for r in rows])
        flag = np.array([r.get(spec.flag) == 1 for r in rows])
        ts = _metric(rows, spec.time)
        hit = flag & np.isfinite(ts)
        ax.plot(xs[hit], ts[hit], "o", color=_OK, ms=5, alpha=0.8, mec="none",
                label=f"flagged runs ({int(hit.sum())})")
        if (~flag).any():
            lo = np.nanmin(ts[hit]) if hit.any() else 0.0
            hi = np.nanmax(ts[hit]) if hit.any() else 1.0
            strip = hi + 0.1 * (hi - lo if hi > lo else 1.0)
            ax.plot(xs[~flag], np.full(int((~flag).sum()), strip), "|", color="0.5", ms=12,
                    label=f"not flagged in its run ({int((~flag).sum())})")
        ax.set_ylabel(metric_label(spec.time))
        ax.grid(True, alpha=0.4)
        ax.legend(loc="best", fontsize=8)
    axes[-1].set_xlabel(spec.parameter)
    head = (f"onset at {spec.parameter} = {on['onset_value']:g} ({on['onset_runs'][0]} of "
            f"{on['onset_runs'][1]} runs)" if on["onset_value"] is not None else
            f"no onset up to {spec.parameter} = {max(x):g}")
    fig.suptitle(f"{res.summary.get('scenario', '')}: {metric_label(spec.flag).split(' (')[0]}"
                 f", {head}", fontsize=10)
    fig.savefig(path, dpi=_DPI)
    return path


def sweep_figures(res: SweepResults, outdir: Path, objective: str) -> list[Path]:
    """Write every figure of the module docstring into ``outdir``; returns their paths."""
    from ..plots import plot_spectra

    names = []
    for m in [objective, "peak_s", "spectral_radius", *res.spec.metrics]:
        if m not in names and np.isfinite(_metric(res.rows, m)).any():
            names.append(m)
    out = []
    two_d = res.spec.mode == "grid" and len(res.spec.parameters) == 2
    for m in names:
        out.append(_scatter(res, m, outdir / f"sweep_{_file_part(m)}.png"))
        if two_d:
            out.append(_heatmap(res, m, outdir / f"heatmap_{_file_part(m)}.png"))
    if names:
        out.append(_histograms(res, names, objective, outdir / "sweep_histograms.png"))
    on = res.summary.get("onset")
    if on and res.spec.onset is not None and any(e["n_runs"] for e in on["per_value"]) and all(
            isinstance(e["value"], int | float) for e in on["per_value"]):
        out.append(_onset(res, outdir / f"onset_{_file_part(res.spec.onset.flag)}.png"))
    if res.spec.keep == "worst" and res.kept:
        r = next(iter(res.kept.values()))
        for sig in r.summarized:
            out.append(plot_spectra(r, sig, outdir / f"worst_spectrum_{_file_part(sig)}.png"))
    return out

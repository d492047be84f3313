"""Figures of a run (one module per kind), as matplotlib ``Figure`` objects or PNG files.

=====================================  ================================================
file                                   what it shows (module)
=====================================  ================================================
``speed.png``                          rotor speed over time, windows shaded (traces)
``time_<s>.png``, ``zoom_<s>.png``     a signal over time; the end of each window (traces)
``spectrum_<s>.png``                   amplitude spectra per window, orders marked (spectra)
``sensitivity.png``                    |S|, |T| per axis with the ISO 14839-3 zones (loop)
``bode_controller.png``                the stabilizer's frequency response (loop)
``nyquist.png``                        the loop gain per axis with its margins (loop)
``campbell.png``, ``damping.png``      closed-loop modes over speed, log decrement (campbell)
``orbit_<plane>.png``                  x-y orbits per bearing plane and window (orbit)
``runup_<s>.png``                      order-tracked amplitude/phase vs speed (run_up)
``spectrogram_<s>.png``                spectra over time with the order lines (run_up)
``compare_*_<s>.png``                  runs side by side (compare)
``unbalance_response.png``             1x unbalance response over speed, API 617 (unbalance)
(a post-run table's figures)           registered in ``analysis.tables.TABLE_FIGURES``
=====================================  ================================================

:func:`figure_jobs` lists what a run draws (the loop figures when it carries its loop, the
orbits when it has channel pairs, the run-up figures when its speed changes, the comparisons
when it has variants); :func:`figures` draws them as ``Figure`` objects (for notebooks) and
:func:`plot_all` writes them as PNG files. Every function takes a Results or any object shaped
like one (a measured capture).
"""

from __future__ import annotations

import copy
import gc
import os
from collections.abc import Callable
from pathlib import Path

from matplotlib.figure import Figure

from ._common import (
    _SPEED_SIZE,
    RunLike,
    _file_stem,
    _new_figure,
    _save,
    _spectra_size,
    _time_size,
    si_scale,
)
from ._series import trim_heap
from .campbell import CAMPBELL_SIZE, draw_campbell, draw_damping, has_modes
from .compare import comparison_jobs
from .loop import draw_bode_controller, draw_nyquist, draw_sensitivity, has_loop, loop_size
from .orbit import draw_orbit, orbit_planes, orbit_size, plot_orbits
from .run_up import draw_run_up, draw_spectrogram, run_up_size, spectrogram_size, speed_changes
from .spectra import _draw_spectra, plot_spectra
from .traces import (
    _draw_speed,
    _draw_time_traces,
    _draw_zoom,
    plot_speed,
    plot_time_traces,
    plot_zoom,
)
from .unbalance import unbalance_jobs  # noqa: F401  (registers unbalance_response.png)

__all__ = ["FIGURE_WINDOWS", "first_windows", "plot_time_traces", "plot_zoom", "plot_spectra",
           "plot_speed", "plot_all", "si_scale", "figure_jobs", "figures", "orbit_planes",
           "plot_orbits"]

Job = tuple[str, tuple[float, float], Callable[[Figure], None]]


#: the figures draw at most this many analysis windows (the first ones; a panel or a shaded
#: span each): a run of 1000 windows keeps its figures readable and their size bounded,
#: its tables have every window
FIGURE_WINDOWS = 12


def first_windows(results: RunLike) -> RunLike:
    """``results`` (and its variants) seen with its first :data:`FIGURE_WINDOWS` windows."""
    if len(getattr(results, "windows", ())) <= FIGURE_WINDOWS:
        return results
    view = copy.copy(results)
    view.windows = list(results.windows[:FIGURE_WINDOWS])
    if getattr(results, "variants", None):
        view.variants = {k: first_windows(v) for k, v in results.variants.items()}
    return view


def figure_jobs(results: RunLike) -> list[Job]:
    """The figures of a run as ``(file name, size [in], draw(fig))``, in drawing order
    (over the first :data:`FIGURE_WINDOWS` analysis windows)."""
    results = first_windows(results)
    jobs: list[Job] = [("speed.png", _SPEED_SIZE, lambda fig: _draw_speed(fig, results))]
    used: set[str] = set()
    stems = {}
    for signal in results.summarized:
        stem = _file_stem(signal)
        while stem in used:  # two names that sanitize alike
            stem += "_"
        used.add(stem)
        stems[signal] = stem
        width = results.signals[signal].shape[1]
        jobs.append((f"time_{stem}.png", _time_size(width),
                     lambda fig, s=signal: _draw_time_traces(fig, results, s)))
        jobs.append((f"zoom_{stem}.png", _time_size(width - 1),
                     lambda fig, s=signal: _draw_zoom(fig, results, s)))
        jobs.append((f"spectrum_{stem}.png", _spectra_size(width),
                     lambda fig, s=signal: _draw_spectra(fig, results, s)))
    if has_loop(results):
        jobs.append(("sensitivity.png", loop_size(results),
                     lambda fig: draw_sensitivity(fig, results)))
        jobs.append(("bode_controller.png", (9.0, 6.5),
                     lambda fig: draw_bode_controller(fig, results)))
        jobs.append(("nyquist.png", (8.0, 8.0), lambda fig: draw_nyquist(fig, results)))
    if has_modes(results):  # closed-loop modes over the run's speed range (meta["modes"])
        jobs.append(("campbell.png", CAMPBELL_SIZE, lambda fig: draw_campbell(fig, results)))
        jobs.append(("damping.png", (10.0, 5.5), lambda fig: draw_damping(fig, results)))
    first = results.summarized[0] if results.summarized else None
    names = set()
    for plane, unit in orbit_planes(results):
        stem = _file_stem(plane.name)
        while stem in names:
            stem += "_"
        names.add(stem)
        jobs.append((f"orbit_{stem}.png", orbit_size(results),
                     lambda fig, p=plane, u=unit: draw_orbit(fig, results, p, u)))
    # simulations and captures alike (the same layout; a capture's order_<signal>.png,
    # amblab.capture, is its per-channel view and the overlay of a simulation beside it)
    if first is not None and speed_changes(results):
        jobs.append((f"runup_{stems[first]}.png", run_up_size(results),
                     lambda fig: draw_run_up(fig, results, first)))
        jobs.append((f"spectrogram_{stems[first]}.png", spectrogram_size(results, first),
                     lambda fig: draw_spectrogram(fig, results, first)))
    variants = getattr(results, "variants", None)
    if variants:
        label = results.meta.get("run", "base") if isinstance(results.meta, dict) else "base"
        jobs += comparison_jobs({label: results, **variants})
    from ..analysis.tables import TABLE_FIGURES, load_tables

    load_tables(getattr(results, "tables", {}))
    for name, table_jobs in TABLE_FIGURES.items():  # the figures of the run's tables
        if name in getattr(results, "tables", {}):
            jobs += table_jobs(results)
    return jobs


def figures(results: RunLike) -> dict[str, Figure]:
    """Every figure of a run as a ``matplotlib.figure.Figure``, by file name.

    The figures are not attached to pyplot (no window opens, nothing to close); in a notebook
    a ``Figure`` displays itself.
    """
    out = {}
    for name, size, draw in figure_jobs(results):
        fig = _new_figure(size, None)
        draw(fig)
        out[name] = fig
    return out


def plot_all(results: RunLike, outdir: str | os.PathLike, *, show: bool = False,
             progress: Callable[[int, int], None] | None = None) -> list[Path]:
    """Write every figure of :func:`figure_jobs` as a PNG file into ``outdir``.

    Parameters
    ----------
    results : Results
        The run.
    outdir : str or PathLike
        Existing directory.
    show : bool, optional
        Also display the figures with ``matplotlib.pyplot.show`` (blocks until closed).
    progress : callable, optional
        ``progress(done, total)`` after each figure written (``amblab run``'s bar).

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
    paths = []
    drawn = []
    try:
        jobs = figure_jobs(results)
        if progress is not None:
            progress(0, len(jobs))
        for name, size, draw in jobs:
            fig = _new_figure(size, factory)
            if show:
                drawn.append(fig)
            draw(fig)
            paths.append(_save(fig, outdir / name))
            if not show:  # its canvas and artists freed now, not after the last figure
                fig.clear()
                del fig
                gc.collect()
                trim_heap()
            if progress is not None:
                progress(len(paths), len(jobs))
        if show:
            plt.show()
    finally:
        if show:
            for fig in drawn:
                plt.close(fig)
    return paths

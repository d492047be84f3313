"""Results of a run: recorded signals, the analysis summary, HDF5 files and plots.

:class:`Results` holds what a run recorded (time, signals with channel names and units, rotor
speed and angle), the scenario text and run metadata, and the analysis settings (windows,
harmonic orders). It knows how to summarize itself (:meth:`Results.summary`), write and read
itself as HDF5 (:meth:`Results.to_hdf5`, :meth:`Results.from_hdf5`) and plot itself
(:meth:`Results.plot`). :func:`write_results` writes all of it into a directory atomically.

Analysis windows are half-open in time, ``start_s <= t < end_s``. When the rotor turns, each
window is trimmed to whole revolutions of the rotor angle before RMS, peak and harmonics are
computed (the rotor period is in general not an integer number of samples), and the summary
reports the span actually analyzed.

The HDF5 layout and the atomic writers are in :mod:`amblab.results.io`.
"""

from __future__ import annotations

import math
import os
import shutil
import tempfile
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from .._version import __version__
from ..diskspace import ensure_space, full_disk_as_resource_error
from ..errors import ConfigError, SignalError
from ..outdir import usual_permissions
from .io import (
    FORMAT_NAME,
    FORMAT_VERSION,
    _attr_str,
    _jsonable,
    h5_size_bound,
    read_h5,
    write_h5,
    write_rest,
    write_results,
)
from .lazy import (
    VIEW_BYTES,
    H5Store,
    KeepOpen,
    is_lazy,
    searchsorted,
    window_view,
    window_view_bytes,
)
from .window import Window

__all__ = ["Window", "Results", "write_results", "FORMAT_NAME", "FORMAT_VERSION"]


_STILL = ("rotor speed is 0 Hz in this window (levitation only): harmonics of the rotor angle "
          "are undefined")


def _few_turns(turns: float) -> str:
    return (f"the window holds {turns:.3g} revolutions, fewer than one whole revolution: "
            "harmonics are undefined")


@dataclass(repr=False)
class Results:
    """What a run recorded, plus the settings to analyze it.

    Parameters
    ----------
    time_s : ndarray, shape (n,)
        Sample times [s], strictly increasing.
    signals : dict of str to ndarray, shape (n, width)
        Recorded signals by name (e.g. ``"y"`` rotor displacement, ``"u"`` control). A 1-D
        array is taken as one channel.
    channels : dict of str to list of str
        Channel names of each signal (e.g. ``["XT", "XR", "YT", "YR"]``); a signal left out
        gets ``name0, name1, ...``.
    units : dict of str to list of str
        SI unit of each channel (e.g. ``["m", "rad", "m", "rad"]``); a signal left out gets
        ``""`` (dimensionless).
    speed_hz : ndarray, shape (n,)
        Measured rotor speed [Hz].
    theta_rad : ndarray, shape (n,)
        Rotor angle [rad], ``2 pi * integral(speed_hz)``.
    scenario_toml : str, optional
        The scenario as TOML text.
    meta : dict, optional
        Run metadata (scenario name, amblab version, ``dt_s``, wall time, ...); JSON-like values.
    windows : list of Window, optional
        Analysis windows. Default: one window ``"whole"`` covering the run.
    orders : list of float, optional
        Harmonic orders of the rotor speed to report (default ``[1.0]``), each > 0.
    summary_signals : list of str or None, optional
        Signals to summarize and plot (default all).
    tables : dict, optional
        Extra JSON-like tables (e.g. per-case RMS) copied into the summary.
    variants : dict of str to Results, optional
        Runs side by side with this one (a scenario's ``[[variant]]`` tables), by name;
        summarized under ``"variants"``, stored under ``/variants/<name>/`` in HDF5 and
        compared in ``compare_*.png`` figures.
    loop : dict, optional
        Frequency responses of the run's loop for its figures (``amblab.run`` fills it; see
        :func:`amblab.runner.loop_checks.loop_responses`): ``f_hz``, ``axes``, complex ``L``, ``S``,
        ``T``, ``C`` of shape (axes, nf), ``sigma_s``, and ``S_plugins`` with plug-ins.
        Stored under ``/loop`` in HDF5. Empty for a measured capture.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(1000) * 1e-4                       # 0.1 s at 10 kHz
    >>> theta = 2 * np.pi * 100.0 * t                    # 100 Hz
    >>> r = Results(t, {"y": np.c_[1e-6 * np.cos(theta)]}, {"y": ["XT"]}, {"y": ["m"]},
    ...             np.full_like(t, 100.0), theta)
    >>> r.windows
    [Window(name='whole', start_s=0.0, end_s=0.1)]
    """

    time_s: np.ndarray
    signals: dict[str, np.ndarray]
    channels: dict[str, list[str]]
    units: dict[str, list[str]]
    speed_hz: np.ndarray
    theta_rad: np.ndarray
    scenario_toml: str = ""
    meta: dict = field(default_factory=dict)
    windows: list[Window] = field(default_factory=list)
    orders: list[float] = field(default_factory=lambda: [1.0])
    summary_signals: list[str] | None = None
    tables: dict = field(default_factory=dict)
    variants: dict[str, Results] = field(default_factory=dict)
    loop: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        self._validate()
        if not self.windows:
            self.windows = [Window("whole", float(self.time_s[0]), self._end_time_s())]

    # ------------------------------------------------------------------------------ checks
    def _validate(self) -> None:
        if self.lazy:  # series in a file amblab wrote (checked as it was written)
            return
        t = _float_array(self.time_s, "time_s")
        if t.ndim != 1 or t.size < 2:
            raise SignalError(f"time_s has shape {t.shape}: expected (n,) with n >= 2 samples")
        if not np.all(np.isfinite(t)):
            raise SignalError("time_s contains non-finite values (NaN/inf)")
        if not np.all(np.diff(t) > 0):
            k = int(np.argmin(np.diff(t) > 0))
            raise SignalError(
                f"time_s must be strictly increasing: time_s[{k}] = {t[k]!r} s, "
                f"time_s[{k + 1}] = {t[k + 1]!r} s"
            )
        self.time_s = t
        n = t.size
        for attr in ("speed_hz", "theta_rad"):
            arr = _float_array(getattr(self, attr), attr)
            if arr.shape != (n,):
                raise SignalError(f"{attr} has shape {arr.shape}: expected ({n},) like time_s")
            setattr(self, attr, arr)
        if not isinstance(self.signals, Mapping):
            raise ConfigError("signals", type(self.signals).__name__, "a dict name -> (n, width)")
        signals: dict[str, np.ndarray] = {}
        channels: dict[str, list[str]] = {}
        units: dict[str, list[str]] = {}
        for name, value in self.signals.items():
            _check_name(name, "signals")
            arr = _float_array(value, f"signals['{name}']")
            if arr.ndim == 1:
                arr = arr[:, None]
            if arr.ndim != 2 or arr.shape[0] != n:
                raise SignalError(
                    f"signal '{name}' has shape {arr.shape}: expected ({n}, width) like time_s"
                )
            width = arr.shape[1]
            ch = list(self.channels.get(name, [f"{name}{i}" for i in range(width)]))
            un = list(self.units.get(name, [""] * width))
            for label, lst in (("channels", ch), ("units", un)):
                if len(lst) != width or not all(isinstance(s, str) for s in lst):
                    raise ConfigError(
                        f"{label}['{name}']", lst, f"a list of {width} strings, one per column"
                    )
            if len(set(ch)) != width:
                raise ConfigError(f"channels['{name}']", ch, "distinct channel names")
            signals[name], channels[name], units[name] = arr, ch, un
        for label, mapping in (("channels", self.channels), ("units", self.units)):
            extra = sorted(set(mapping) - set(signals))
            if extra:
                raise ConfigError(label, extra, f"names of recorded signals: {sorted(signals)}")
        self.signals, self.channels, self.units = signals, channels, units
        orders = []
        for i, order in enumerate(self.orders):
            try:
                value = float(order)
            except (TypeError, ValueError):
                raise ConfigError(f"orders[{i}]", order, "a harmonic order > 0") from None
            if not (math.isfinite(value) and value > 0):
                raise ConfigError(f"orders[{i}]", order, "a finite harmonic order > 0")
            orders.append(value)
        if len(set(orders)) != len(orders):
            raise ConfigError("orders", orders, "distinct harmonic orders")
        self.orders = orders
        if self.summary_signals is not None:
            self.summary_signals = list(self.summary_signals)
            for name in self.summary_signals:
                if name not in signals:
                    raise ConfigError(
                        "summary_signals", name, f"one of the recorded signals {sorted(signals)}"
                    )
        windows = []
        for i, w in enumerate(self.windows):
            if isinstance(w, Mapping):
                w = Window(**w)
            if not isinstance(w, Window):
                raise ConfigError(f"windows[{i}]", w, "a Window(name, start_s, end_s)")
            windows.append(w)
        names = [w.name for w in windows]
        if len(set(names)) != len(names):
            raise ConfigError("windows", names, "distinct window names")
        self.windows = windows
        if not isinstance(self.scenario_toml, str):
            raise ConfigError("scenario_toml", type(self.scenario_toml).__name__, "TOML text")
        if not isinstance(self.meta, Mapping):
            raise ConfigError("meta", type(self.meta).__name__, "a dict")
        if not isinstance(self.tables, Mapping):
            raise ConfigError("tables", type(self.tables).__name__, "a dict")

    def check_finite(self) -> None:
        """Raise :class:`~amblab.errors.SignalError` if any recorded value is NaN or inf.

        The message names the signal, the channel, how many values and the first time [s].
        A lazy Results reads a file opened read-only: once checked it is not read again for
        this (the summary and the figures of a long run each asked for a walk of the file).
        """
        from ..analysis.streaming import check_finite_blocks

        if not self.lazy:  # a file amblab wrote was checked as it was written
            self._validate()
        elif self.__dict__.get("_finite_checked"):
            return
        check_finite_blocks(self)  # by blocks, arrays or the file
        if self.lazy:
            self.__dict__["_finite_checked"] = True

    @property
    def lazy(self) -> bool:
        """True when the time series stay in an HDF5 file, read by window
        (:meth:`from_hdf5` with ``lazy=True``; a long :func:`amblab.run`)."""
        return is_lazy(self.time_s)

    @property
    def h5_path(self) -> Path | None:
        """The file a lazy Results reads (None for one in memory)."""
        store = getattr(self, "_store", None)
        return None if store is None else store.path

    def read(self, name: str, start_s: float | None = None, end_s: float | None = None
             ) -> tuple[np.ndarray, np.ndarray]:
        """Time [s] and samples of signal ``name`` with ``start_s <= t < end_s`` (memory for
        that span only, also for a lazy Results).

        Returns
        -------
        time_s : ndarray (m,)
        values : ndarray (m, width)
        """
        if name not in self.signals:
            raise ConfigError("name", name, f"a recorded signal: one of {list(self.signals)}")
        t = self.time_s
        i0 = 0 if start_s is None else searchsorted(t, start_s)
        i1 = len(t) if end_s is None else searchsorted(t, end_s)
        return np.asarray(t[i0:i1]), np.asarray(self.signals[name][i0:i1])

    def window_view(self, max_rows: int = 1 << 21) -> Results:
        """A Results in memory holding the samples of the analysis windows: what the figures
        of a lazy Results are drawn from (:func:`amblab.results.lazy.window_view`)."""
        return window_view(self, max_rows)

    def __repr__(self) -> str:
        from .export import results_repr

        return results_repr(self)

    def _repr_html_(self) -> str:
        """A short HTML summary for notebooks (:func:`amblab.report.summary_html`): the run,
        its certificate and ISO 14839-3 zone, the RMS and first order per window. The whole
        report of a written run is ``amblab report RUN_DIR``."""
        from ..report import summary_html

        return summary_html(self.summary())

    # ---------------------------------------------------------------------------- tables
    def to_pandas(self, signal: str | None = None):
        """The signals as a pandas ``DataFrame``: one tidy frame, or one signal's wide frame.

        See :func:`amblab.results.export.to_pandas` (columns ``time_s, speed_hz, signal,
        channel, unit, value``; with ``signal``: index ``time_s``, a column per channel).
        """
        from .export import to_pandas

        return to_pandas(self, signal)

    # ----------------------------------------------------------------------------- helpers
    def loop_data(self) -> dict:
        """:attr:`loop`, computed on first use for a run made by :func:`amblab.run`.

        Returns
        -------
        dict
            The loop's frequency responses (empty for results without a loop, e.g. a
            measured capture or a file written without them).
        """
        source = getattr(self, "_loop_source", None)
        if not self.loop and source is not None:
            self.loop = source()
            self._loop_source = None
        return self.loop

    @property
    def modes(self):
        """The closed-loop modes over the run's speed range (``meta["modes"]``, written by
        :func:`amblab.run` for a run whose speed changes) as a pandas DataFrame, one row per
        mode and speed: ``mode``, ``speed_hz``, ``frequency_hz`` (damped),
        ``natural_frequency_hz``, ``damping_ratio``, ``log_dec``, ``whirl``, ``plant_share``,
        ``plant_mode_hz``, ``machine``; None without it (:meth:`modes_table` for the arrays,
        critical speeds and the least damped mode; :mod:`amblab.analysis.modes`). Needs
        pandas (``pip install "amblab[data]"``)."""
        table = self.modes_table()
        return None if table is None else table.to_frame()

    def modes_table(self):
        """``meta["modes"]`` as an :class:`amblab.analysis.modes.ModesTable` (arrays modes x
        speeds, ``critical``, ``least_damped()``), or None."""
        from ..analysis.modes import ModesTable

        d = self.meta.get("modes") if isinstance(self.meta, Mapping) else None
        return ModesTable.from_dict(d) if isinstance(d, Mapping) and "modes" in d else None

    @property
    def dt_s(self) -> float:
        """Sample period [s] of the series: ``meta["record_dt_s"]`` (a decimated record) or
        ``meta["dt_s"]`` if given, else the median time step."""
        meta = self.meta if isinstance(self.meta, Mapping) else {}
        dt = meta.get("record_dt_s", meta.get("dt_s"))
        if isinstance(dt, int | float) and not isinstance(dt, bool) and dt > 0:
            return float(dt)
        return float(np.median(np.diff(self.time_s)))

    @property
    def name(self) -> str:
        """Scenario name: ``meta["name"]``, else ``[meta] name`` of the TOML text, else ``""``."""
        name = self.meta.get("name") if isinstance(self.meta, Mapping) else None
        if isinstance(name, str) and name:
            return name
        if self.scenario_toml:
            try:
                toml_meta = tomllib.loads(self.scenario_toml).get("meta", {})
            except tomllib.TOMLDecodeError:
                return ""
            if isinstance(toml_meta, Mapping) and isinstance(toml_meta.get("name"), str):
                return toml_meta["name"]
        return ""

    @property
    def summarized(self) -> list[str]:
        """Names of the signals summarized and plotted (``summary_signals`` or all)."""
        return list(self.signals) if self.summary_signals is None else list(self.summary_signals)

    def _end_time_s(self) -> float:
        """End of the run [s]: one sample period after the last sample."""
        return float(self.time_s[-1] + self.dt_s)

    def window_span(self, window: Window) -> tuple[slice, str | None]:
        """Samples analyzed for a window, and why harmonics are unavailable (if they are).

        Parameters
        ----------
        window : Window
            One of :attr:`windows`.

        Returns
        -------
        span : slice
            Sample indices analyzed: the window trimmed to whole rotor revolutions when the
            rotor turns at least once inside it, else the whole window.
        reason : str or None
            ``None`` when ``span`` holds whole revolutions (harmonics are defined), else a
            sentence saying why harmonics are omitted.
        """
        t = self.time_s
        i0 = searchsorted(t, window.start_s)
        i1 = searchsorted(t, window.end_s)
        if i1 - i0 < 2:
            raise ConfigError(
                f"window '{window.name}'",
                f"{window.start_s:g} .. {window.end_s:g} s",
                f"a span holding >= 2 samples of the run ({t[0]:g} .. {self._end_time_s():g} s)",
            )
        if is_lazy(self.theta_rad):  # a long run's file: the angle read by parts, once per
            # span (the file is read-only; the summary and each figure ask for it)
            memo = self.__dict__.setdefault("_spans", {})
            if (i0, i1) not in memo:
                memo[i0, i1] = self._window_span_by_parts(i0, i1)
            return memo[i0, i1]
        # the window's angle and the sample after it (whole_revolutions reads it)
        theta_w = np.asarray(self.theta_rad[i0 : min(len(t), i1 + 1)])
        theta = theta_w[: i1 - i0]
        turns = abs(float(theta[-1] - theta[0])) / (2.0 * math.pi)
        if not np.any(self.speed_hz[i0:i1] != 0.0):
            return slice(i0, i1), _STILL
        if turns < 1.0:
            return slice(i0, i1), _few_turns(turns)
        from ..analysis.harmonics import whole_revolutions

        # whole_revolutions wants a non-decreasing angle: mirror it for reverse rotation
        sign = 1.0 if theta[-1] >= theta[0] else -1.0
        try:
            span = whole_revolutions(sign * theta_w, 0, i1 - i0)
            span = slice(span.start + i0, span.stop + i0)
        except SignalError as exc:  # e.g. the rotor stops and reverses inside the window
            return slice(i0, i1), f"harmonics are undefined over this window: {exc}"
        return span, None

    def _window_span_by_parts(self, i0: int, i1: int) -> tuple[slice, str | None]:
        """:meth:`window_span` of samples ``i0 .. i1 - 1`` of lazy series, the angle and the
        speed read by parts (memory for one part, not for the window; the same answer)."""
        from ..analysis.harmonics import whole_revolutions_by_parts
        from ..analysis.series import first_beyond

        th = self.theta_rad
        first, last = float(th[i0]), float(th[i1 - 1])
        turns = abs(last - first) / (2.0 * math.pi)
        moving = first_beyond(self.speed_hz, i0, 0.0, 0.0)
        if moving is None or moving >= i1:
            return slice(i0, i1), _STILL
        if turns < 1.0:
            return slice(i0, i1), _few_turns(turns)
        sign = 1.0 if last >= first else -1.0
        try:
            return whole_revolutions_by_parts(th, i0, i1, sign), None
        except SignalError as exc:
            return slice(i0, i1), f"harmonics are undefined over this window: {exc}"

    # ----------------------------------------------------------------------------- summary
    def _window_summary(self, w: Window) -> dict[str, Any]:
        """One window's entry of :meth:`summary`: its whole revolutions and the statistics of
        every summarized signal."""
        from ..analysis.streaming import mean_blocks

        span, reason = self.window_span(w)
        t0, t_last = float(self.time_s[span.start]), float(self.time_s[span.stop - 1])
        entry: dict[str, Any] = {"name": w.name, "start_s": w.start_s, "end_s": w.end_s}
        if reason is None:
            end_s = float(t_last + self.dt_s)
            ends = [span.start] + ([span.stop - 2, span.stop - 1]
                                   if span.stop - span.start >= 2 else [])
            theta_ends = np.array([self.theta_rad[i] for i in ends], dtype=float)
            entry["whole_revolutions"] = {
                "start_s": t0,
                "end_s": end_s,
                "duration_s": end_s - t0,
                "n_samples": int(span.stop - span.start),
                "revolutions": int(round(abs(_revolutions(theta_ends)))),
                "mean_speed_hz": mean_blocks(self.speed_hz, span),
            }
        else:
            entry["whole_revolutions"] = None
            entry["harmonics_note"] = reason
        from ..analysis.streaming import window_stats_all

        # RMS, peak, harmonics of every summarized signal in one walk by blocks (of the file
        # for a lazy Results)
        stats = window_stats_all(self, list(self.summarized), span, reason)
        entry["signals"] = {name: self._signal_summary(name, stats[name])
                            for name in self.summarized}
        return entry

    def _signal_summary(self, name: str, stats: tuple) -> dict[str, Any]:
        """RMS, peak and harmonics of each channel of one signal over a window's span
        (``stats``: :func:`amblab.analysis.streaming.window_stats_all`'s entry)."""
        r, p, c, note = stats
        chans: dict[str, Any] = {}
        for j, (ch, unit) in enumerate(zip(self.channels[name], self.units[name],
                                           strict=True)):
            item: dict[str, Any] = {"rms": float(r[j]), "peak": float(p[j]), "unit": unit}
            if c is None:
                item["harmonics"] = None
                item["harmonics_note"] = note
            else:
                item["harmonics"] = {
                    _order_key(o): _harmonic_entry(o, c[i, j], unit)
                    for i, o in enumerate(self.orders)
                }
            chans[ch] = item
        return chans

    def summary(self) -> dict:
        """Per window, per signal, per channel: RMS, peak and harmonic amplitudes.

        Returns
        -------
        dict
            JSON-serializable (strict JSON: no NaN/inf)::

                {"scenario": name, "meta": {...}, "orders": [...],
                 "windows": [{"name", "start_s", "end_s",
                              "whole_revolutions": {"start_s", "end_s", "duration_s",
                                                    "n_samples", "revolutions",
                                                    "mean_speed_hz"} | None,
                              "harmonics_note": str (only when harmonics are omitted),
                              "signals": {sig: {ch: {"rms", "peak", "unit",
                                  "harmonics": {"1": {"order", "amplitude", "phase_deg",
                                                      "db", "db_ref"}, ...} | None}}}}],
                 "tables": {...},
                 "iso": {...}}   (only with meta["machine"]: ISO 14839-2 / 21940-11)

            ``rms`` and ``peak`` [channel unit] are over the analyzed span; ``amplitude`` A
            and ``phase_deg`` phi describe ``A cos(n theta + phi)``; ``db`` is
            ``20 log10(A / 1 unit)`` (-300 dB floor for A = 0, never ``-inf``), ``db_ref``
            names the reference. The statistics are accumulated block by block
            (:mod:`amblab.analysis.streaming`), from the arrays or, for a :attr:`lazy`
            Results, from the file: the same numbers either way.

        Raises
        ------
        SignalError
            If a recorded signal, the speed or the angle holds NaN/inf.

        Examples
        --------
        >>> import numpy as np
        >>> t = np.arange(2000) * 1e-4
        >>> theta = 2 * np.pi * 50.0 * t
        >>> r = Results(t, {"y": np.c_[2e-6 * np.cos(theta + 0.5)]}, {"y": ["XT"]},
        ...             {"y": ["m"]}, np.full_like(t, 50.0), theta)
        >>> h = r.summary()["windows"][0]["signals"]["y"]["XT"]["harmonics"]["1"]
        >>> round(h["amplitude"] * 1e6, 9), round(h["phase_deg"], 6), h["db_ref"]
        (2.0, 28.64789, '1 m')
        """
        self.check_finite()
        windows = [self._window_summary(w) for w in self.windows]
        meta = {"amblab_version": __version__, **dict(self.meta)}
        out = {
            "scenario": self.name,
            "meta": meta,
            "orders": list(self.orders),
            "windows": windows,
            "tables": dict(self.tables),
        }
        from ..analysis.iso_verdicts import iso_verdicts

        if isinstance(self.meta.get("stopped"), Mapping):  # a run a block stopped (stopped.py)
            out["stopped"] = dict(self.meta["stopped"])
        iso = iso_verdicts(self)  # ISO 14839-2 / 21940-11 when meta["machine"] is declared
        if iso:
            out["iso"] = iso
        if self.variants:
            out["variants"] = {k: v.summary() for k, v in self.variants.items()}
        return _jsonable(out)

    # -------------------------------------------------------------------------------- HDF5
    def to_hdf5(self, path: str | os.PathLike, *, compress: bool | None = None) -> Path:
        """Write the results to an HDF5 file, atomically (see the module docstring for layout).

        The file is written to a temporary file in the same directory and then moved over
        ``path`` with ``os.replace``: a reader never sees a half-written file, and on any
        error (or Ctrl-C) the old file, if any, is left untouched.

        Parameters
        ----------
        path : str or PathLike
            Destination file (``.h5``); its directory must exist.
        compress : bool, optional
            gzip the time series; default ``meta["hdf5_compress"]`` (``[simulation]
            compress``), else off.

        Returns
        -------
        Path
            ``path``.
        """
        self._validate()
        path = Path(path)
        if not path.parent.is_dir():
            raise ConfigError("path", str(path), "a file in an existing directory")
        store = getattr(self, "_store", None)
        copy = self.lazy and store.group == "/" and compress is None
        # HDF5 does not survive a refused write (amblab.diskspace): the room checked first
        ensure_space(path, h5_size_bound(self) + (os.path.getsize(store.path) if copy else 0),
                     str(path))
        fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        os.close(fd)
        tmp = Path(tmp_name)
        try:
            usual_permissions(tmp)  # mkstemp makes 0600
            with full_disk_as_resource_error(path):
                if copy:  # the run's own file: its bytes copied, the rest of the layout rewritten
                    store.close()
                    shutil.copyfile(store.path, tmp)
                    with h5py.File(tmp, "r+") as f:
                        write_rest(self, f, compress)
                else:
                    with h5py.File(tmp, "w", track_order=True) as f:
                        self._write_h5(f, compress)
            os.replace(tmp, path)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
        return path

    def _write_h5(self, f: h5py.File, compress: bool | None = None) -> None:
        write_h5(self, f, compress)

    @classmethod
    def from_hdf5(cls, path: str | os.PathLike, *, lazy: bool = False,
                  temporary: bool = False) -> Results:
        """Read results written by :meth:`to_hdf5`.

        Parameters
        ----------
        path : str or PathLike
            An amblab results file.
        lazy : bool
            Leave the time series in the file (read by window: :attr:`lazy`; the summary is
            computed block by block). Default False: read everything into memory.
        temporary : bool
            (With ``lazy``.) Remove the file when the Results is garbage-collected.

        Returns
        -------
        Results
            Equal arrays (float64), channels, units, scenario text, metadata and analysis
            settings as written.

        Raises
        ------
        ConfigError
            If the file is not an amblab results file, is of a newer format version, or is
            truncated or damaged (naming the file and what failed).
        """
        path = Path(path)
        if not path.is_file():
            raise ConfigError("path", str(path), "an existing amblab results file (.h5)")
        try:
            return cls._read_hdf5(path, lazy, temporary)
        except ConfigError:
            raise
        except (OSError, KeyError, ValueError, TypeError, IndexError, AttributeError,
                RuntimeError) as exc:  # truncated, damaged, or another program's file
            what = " ".join(str(exc).split()) or type(exc).__name__
            raise ConfigError("results file", str(path), f"an intact amblab results file "
                              f"(reading it failed: {what[:200]})") from None

    @classmethod
    def _read_hdf5(cls, path: Path, lazy: bool, temporary: bool) -> Results:
        store = H5Store(path, temporary=temporary) if lazy else None
        with h5py.File(path, "r") if store is None else KeepOpen(store) as f:
            fmt = _attr_str(f.attrs.get("format"))
            if fmt != FORMAT_NAME:
                raise ConfigError(
                    f"{path.name}: attribute /format", fmt, f"'{FORMAT_NAME}' (an amblab file)"
                )
            version = float(f.attrs.get("format_version", 0.0))
            if int(version) > int(FORMAT_VERSION):
                raise ConfigError(
                    f"{path.name}: attribute /format_version",
                    version,
                    f"<= {FORMAT_VERSION} (upgrade amblab to read this file)",
                )
            return read_h5(cls, f, store)

    # ------------------------------------------------------------------------------- plots
    def plot(self, outdir: str | os.PathLike | None = None, *, show: bool = False,
             progress=None):
        """Write the standard figures as PNG files into ``outdir`` (or return them).

        Figures (:mod:`amblab.plots` lists them): ``speed.png``; per summarized signal
        ``time_``, ``zoom_`` and ``spectrum_<signal>.png``; for a simulated run
        ``sensitivity.png``, ``bode_controller.png`` and ``nyquist.png``; ``orbit_<plane>.png``
        per bearing plane; for a run whose speed changes ``runup_`` and
        ``spectrogram_<signal>.png``; with variants the ``compare_*_<signal>.png``.

        Parameters
        ----------
        outdir : str or PathLike, optional
            Directory (created if missing). Without it nothing is written and the figures
            are returned, as :meth:`figures` does (for notebooks).
        show : bool, optional
            Also open the figures in an interactive window (``matplotlib.pyplot.show``).
        progress : callable, optional
            ``progress(done, total)`` after each figure written.

        Returns
        -------
        list of Path or dict of str to Figure
            The PNG files written; without ``outdir``, the figures by file name.
        """
        from .. import plots

        if self.lazy:  # a long run: the figures of its analysis windows
            self.check_finite()
            # windows of a few MB: drawn from them in memory (window_view); longer ones from
            # the file, read by parts (amblab.plots._series), the same figures
            view = self.window_view() if window_view_bytes(self) <= VIEW_BYTES else self
            more = {} if progress is None else {"progress": progress}
            out = plots.figures(view) if outdir is None else plots.plot_all(
                view, Path(outdir), show=show, **more)
            self.loop = view.loop or self.loop
            return out
        self.check_finite()
        for v in self.variants.values():
            v.check_finite()
        if outdir is None:
            return plots.figures(self)
        outdir = Path(outdir)
        outdir.mkdir(parents=True, exist_ok=True)
        more = {} if progress is None else {"progress": progress}
        return plots.plot_all(self, outdir, show=show, **more)

    def figures(self) -> dict:
        """Every figure of the run as a ``matplotlib.figure.Figure``, by file name.

        Nothing is written; the figures are not attached to pyplot. In a notebook,
        ``res.figures()["sensitivity.png"]`` displays the sensitivity figure.
        """
        return self.plot()


# ------------------------------------------------------------------------------------ helpers
def _float_array(value: object, field_name: str) -> np.ndarray:
    arr = np.asarray(value)
    if np.iscomplexobj(arr) or not (
        np.issubdtype(arr.dtype, np.floating)
        or np.issubdtype(arr.dtype, np.integer)
        or np.issubdtype(arr.dtype, np.bool_)
    ):
        raise ConfigError(field_name, f"array of dtype {arr.dtype}", "real numbers (float64)")
    return np.ascontiguousarray(arr, dtype=np.float64)


def _check_name(name: object, field_name: str) -> None:
    if not isinstance(name, str) or not name or "/" in name or name in (".", ".."):
        raise ConfigError(f"{field_name} name", name, "a non-empty string without '/'")


def _order_key(order: float) -> str:
    """Summary key of a harmonic order: ``1.0 -> "1"``, ``0.5 -> "0.5"``."""
    return f"{order:g}"


def _harmonic_entry(order: float, c: complex, unit: str) -> dict[str, Any]:
    from ..analysis.spectrum import to_db

    # c = A exp(j phi) <=> A cos(n theta + phi)  (amblab.analysis.harmonics convention)
    amplitude = float(abs(c))
    return {
        "order": int(order) if float(order).is_integer() else float(order),
        "amplitude": amplitude,
        "phase_deg": float(np.degrees(np.angle(c))),
        "db": float(to_db(amplitude)),  # 20 log10(A / 1 unit), floored at -300 dB
        "db_ref": f"1 {unit}" if unit else "1",
    }


def _revolutions(theta: np.ndarray) -> float:
    """Revolutions in a span of samples: angle swept plus the last sample's step."""
    if theta.size < 2:
        return 0.0
    step = float(theta[-1] - theta[-2])
    return float(theta[-1] - theta[0] + step) / (2.0 * math.pi)

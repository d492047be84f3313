"""Results as tables: pandas data frames, CSV files, and a short text for ``repr``.

* :func:`to_pandas`: one tidy (long) data frame of every recorded signal, a row per sample
  and channel (``time_s, speed_hz, signal, channel, unit, value``), or a wide frame of one
  signal (index ``time_s``, one column per channel, the units in ``df.attrs["units"]``);
* :func:`write_csv`: one CSV file per signal (``time_s, speed_hz`` then one column per
  channel, ``name [unit]`` in the header), or the tidy table; values written with 17
  significant digits so that reading them back gives the same float64 numbers;
* :func:`results_repr`: what ``repr(results)`` prints (sizes and names, never the arrays).

pandas is needed for :func:`to_pandas` only (``pip install "amblab[data]"``).
"""

from __future__ import annotations

import csv
import os
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError
from ..outdir import usual_permissions, write_staged
from .io import check_outdir

#: a Results, or any object shaped like one (annotations only: this module is below results)
Results = Any

__all__ = ["to_pandas", "write_csv", "results_repr", "tidy_columns"]

#: columns of the tidy table
tidy_columns = ("time_s", "speed_hz", "signal", "channel", "unit", "value")


def _check_signals(results: Results, signals: Sequence[str] | None) -> list[str]:
    names = list(results.signals) if signals is None else list(signals)
    for s in names:
        if s not in results.signals:
            raise ConfigError("signal", s, f"one of the recorded signals {sorted(results.signals)}")
    return names


def to_pandas(results: Results, signal: str | None = None):
    """The recorded signals as a pandas ``DataFrame``.

    Parameters
    ----------
    results : Results
    signal : str, optional
        One signal as a wide frame (index ``time_s``, a column per channel, units in
        ``df.attrs["units"]``); default: every signal in one tidy frame with the columns
        :data:`tidy_columns` (categorical ``signal``, ``channel`` and ``unit``).

    Returns
    -------
    pandas.DataFrame
    """
    try:
        import pandas as pd
    except ImportError as exc:  # an optional dependency
        raise ImportError('to_pandas needs pandas: pip install "amblab[data]"') from exc
    if signal is not None:
        (name,) = _check_signals(results, [signal])
        df = pd.DataFrame(results.signals[name], columns=list(results.channels[name]),
                          index=pd.Index(results.time_s, name="time_s"))
        df.attrs["units"] = dict(zip(results.channels[name], results.units[name], strict=True))
        df.attrs["signal"] = name
        return df
    parts = []
    n = results.time_s.size
    for name, arr in results.signals.items():
        for j, (ch, unit) in enumerate(zip(results.channels[name], results.units[name],
                                           strict=True)):
            parts.append(pd.DataFrame({
                "time_s": results.time_s, "speed_hz": results.speed_hz,
                "signal": np.repeat(name, n), "channel": np.repeat(ch, n),
                "unit": np.repeat(unit, n), "value": arr[:, j]}))
    df = pd.concat(parts, ignore_index=True)
    for col in ("signal", "channel", "unit"):
        df[col] = df[col].astype("category")
    return df


def _atomic_csv(path: Path, header: list[str], columns: list[np.ndarray]) -> None:
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(header)
            for row in zip(*columns, strict=True):
                w.writerow([v if isinstance(v, str) else repr(float(v)) for v in row])
        usual_permissions(tmp)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_csv(results: Results, outdir: str | os.PathLike, *,
              signals: Sequence[str] | None = None, tidy: bool = False) -> list[Path]:
    """Write the recorded signals as CSV files into ``outdir``.

    Parameters
    ----------
    results : Results
    outdir : str or PathLike
        Directory (created if missing).
    signals : sequence of str, optional
        Signals to write (default all).
    tidy : bool
        Write one ``signals_tidy.csv`` (columns :data:`tidy_columns`) instead of one
        ``<signal>.csv`` per signal.

    Returns
    -------
    list of Path
        The files written (all together: an interrupt or a failure leaves ``outdir`` as it
        was).
    """
    names = _check_signals(results, signals)
    outdir = check_outdir(outdir)
    # every file into a temporary sibling first, then all moved in together (an interrupt
    # or a full disk leaves outdir as it was: no y.csv of a half-done export)
    names_out = write_staged(outdir, lambda tmp: _write_csv_files(results, tmp, names, tidy),
                             tag="csv")
    return [outdir / n for n in names_out]


def _write_csv_files(results: Results, outdir: Path, names: list[str], tidy: bool) -> list[str]:
    t, sp = results.time_s, results.speed_hz
    if tidy:
        cols: list[list] = [[] for _ in tidy_columns]
        for name in names:
            for j, (ch, unit) in enumerate(zip(results.channels[name], results.units[name],
                                               strict=True)):
                for c, v in zip(cols, (t, sp, [name] * t.size, [ch] * t.size,
                                       [unit] * t.size, results.signals[name][:, j]),
                                strict=True):
                    c.extend(v)
        _atomic_csv(outdir / "signals_tidy.csv", list(tidy_columns), cols)
        return ["signals_tidy.csv"]
    out = []
    for name in names:
        header = ["time_s", "speed_hz"] + [
            f"{ch} [{u}]" if u else ch
            for ch, u in zip(results.channels[name], results.units[name], strict=True)]
        stem = "".join(c if c.isalnum() or c in "-_" else "_" for c in name)
        _atomic_csv(outdir / f"{stem}.csv", header, [t, sp, *results.signals[name].T])
        out.append(f"{stem}.csv")
    return out


def results_repr(results: Results) -> str:
    """A few lines naming what a Results holds (no arrays).

    Examples
    --------
    >>> import numpy as np
    >>> from amblab.results import Results
    >>> t = np.arange(1000) * 1e-4
    >>> r = Results(t, {"y": np.zeros((1000, 2))}, {"y": ["XT", "YT"]}, {"y": ["m", "m"]},
    ...             np.full(1000, 50.0), 2 * np.pi * 50.0 * t, meta={"name": "demo"})
    >>> print(repr(r))
    Results('demo': 1000 samples, 0 .. 0.1 s at dt = 0.0001 s, speed 50 Hz
      signals: y (2: XT, YT [m])
      windows: whole 0..0.1 s; orders 1x)
    """
    t = results.time_s
    lo, hi = float(np.min(results.speed_hz)), float(np.max(results.speed_hz))
    speed = f"{lo:.4g} Hz" if hi == lo else f"{lo:.4g}..{hi:.4g} Hz"
    head = (f"Results({results.name!r}: {t.size} samples, {t[0]:.4g} .. "
            f"{t[-1] + results.dt_s:.4g} s at dt = {results.dt_s:.4g} s, speed {speed}")

    def chans(name: str) -> str:
        ch = results.channels[name]
        shown = ", ".join(ch[:4]) + (", ..." if len(ch) > 4 else "")
        units = sorted(set(results.units[name]))
        unit = f" [{units[0]}]" if len(units) == 1 and units[0] else ""
        return f"{name} ({len(ch)}: {shown}{unit})"

    lines = [head, "  signals: " + "; ".join(chans(s) for s in results.signals)]
    wins = ", ".join(f"{w.name} {w.start_s:.4g}..{w.end_s:.4g} s" for w in results.windows)
    orders = ", ".join(f"{o:g}x" for o in results.orders)
    lines.append(f"  windows: {wins}; orders {orders}")
    zone = results.meta.get("stability", {}).get("zone") if isinstance(results.meta, dict) \
        else None
    if zone:
        lines.append(f"  loop: ISO 14839-3 zone {zone}")
    if results.variants:
        lines.append(f"  variants: {', '.join(results.variants)}")
    return "\n".join(lines) + ")"

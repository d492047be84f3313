"""Results on disk: the HDF5 layout, and atomic writes of a run's files.

HDF5 layout (readable with MATLAB's ``h5read``/``h5readatt``; only float64 datasets and
string/float attributes, no compound types, no pickles)::

    /                 attrs: format = "amblab-results", format_version (float), amblab_version,
                             note (how MATLAB sees the arrays)
    /time_s           (n,)        float64, attr units = "s"
    /speed_hz         (n,)        float64, attr units = "Hz"   measured rotor speed
    /theta_rad        (n,)        float64, attr units = "rad"  rotor angle
    /signals/<name>   (n, width)  float64, attrs channels, channel_units (string arrays),
                                  units (one string, CF-style, when every channel shares it)
    /signals/time_s, speed_hz, theta_rad   hard links to the root datasets (no copy)
    /signals/<name>_channel (width,) strings: the channel names (a dimension scale)
    /scenario         scalar string dataset: the scenario as TOML text
    /meta             group; one attribute per metadata entry (numbers as float64, text as
                      string, anything else as JSON text) and attr json = all of it as JSON
    /analysis         group; attrs orders, window_names, window_start_s, window_end_s,
                      summary_signals (absent = all signals)
    /tables_json      scalar string dataset: extra tables as JSON text
    /variants/<name>/ the same layout (without the root format attributes) for each run
                      of a scenario's [[variant]] tables, side by side with this one
    /loop             group: the loop's frequency responses for the figures (written when they
                      were computed: by the figures or Results.loop_data()),
                      f_hz (nf,), axis (strings), <X>_re / <X>_im (axes, nf) for the complex
                      L, S, T, C, S_plugins, L_plugins, T_plugins, sigma_s and
                      sigma_s_plugins (nf,); attrs speed_hz (the frozen speed), speed_note,
                      speed_range_hz, channels

Dimension scales (HDF5's, netCDF-4's dimensions): ``/time_s`` is the scale of the first axis of
every time series and ``<name>_channel`` of the second axis of ``/signals/<name>``, so
``xarray.open_dataset(path, group="signals", engine="h5netcdf")`` gives each signal as a
labelled variable ``(time_s, <name>_channel)`` with the time coordinate and the channel names.
With ``[simulation] compress = true`` (``meta["hdf5_compress"]``) the time series are stored
gzip-compressed (level 4, shuffle, chunked): MATLAB, h5py and xarray read them as usual.

HDF5 stores arrays row-major: MATLAB's ``h5read`` returns ``/signals/y`` as ``(width, n)``;
transpose it (``y = h5read(f, '/signals/y').'``).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from .._version import __version__
from ..diskspace import ensure_space
from ..errors import ConfigError
from ..outdir import MAX_OUTDIR_NAME_BYTES, staging_parent, swap_files, write_staged
from ..outdir import check_outdir as _check_outdir
from .window import Window

#: a Results (annotations only: this module is below results.py)
Results = Any

__all__ = ["check_outdir", "staging_parent", "MAX_OUTDIR_NAME_BYTES", "swap_files",
           "write_results", "write_h5", "read_h5", "create_series", "write_root_attrs",
           "write_rest", "h5_size_bound", "FORMAT_NAME", "FORMAT_VERSION"]

FORMAT_NAME = "amblab-results"
FORMAT_VERSION = 1.1  # 1.1: channel_units, units one string (1.0 files still read)

_RESULTS_FILE = "results.h5"
_SUMMARY_FILE = "summary.json"
_MATLAB_NOTE = (
    "Arrays are stored row-major as (n, width). MATLAB h5read returns them transposed, "
    "(width, n): use h5read(file, '/signals/y').' to get one column per channel."
)


def _compression(self: Results, compress: bool | None) -> dict:
    on = bool(self.meta.get("hdf5_compress", False)) if compress is None else bool(compress)
    return {"compression": "gzip", "compression_opts": 4, "shuffle": True} if on else {}


def write_h5(self: Results, f, compress: bool | None = None) -> None:
    """Write ``self`` (a Results) into an open HDF5 file or group (the layout above).

    ``compress``: gzip the time series (default: ``meta["hdf5_compress"]``, else off).
    """
    write_root_attrs(f)
    data = {"time_s": self.time_s, "speed_hz": self.speed_hz, "theta_rad": self.theta_rad,
            **self.signals}
    if getattr(self, "lazy", False):  # series in a file: copied block by block
        gz = _compression(self, True if compress is None else compress)
        widths = {k: (0 if v.ndim == 1 else v.shape[1]) for k, v in data.items()}
        out = create_series(f, widths, self.channels, self.units, gz, _COPY_ROWS)
        for k, v in data.items():
            out[k].resize(len(v), axis=0)
            for a, block in v.blocks(rows=_COPY_ROWS):
                out[k][a : a + block.shape[0]] = block
    else:
        gz = _compression(self, compress)
        create_series(f, {k: np.asarray(v, dtype=np.float64) for k, v in data.items()},
                      self.channels, self.units, gz)
    write_rest(self, f, compress)


def write_root_attrs(f) -> None:
    """The format attributes of a results file or group."""
    f.attrs["format"] = FORMAT_NAME
    f.attrs["format_version"] = FORMAT_VERSION
    f.attrs["amblab_version"] = __version__
    f.attrs["note"] = _MATLAB_NOTE


def create_series(f, data: Mapping[str, Any], channels: Mapping[str, Sequence[str]],
                  units: Mapping[str, Sequence[str]], gz: Mapping[str, Any],
                  chunk_rows: int | None = None) -> dict:
    """Create ``/time_s``, ``/speed_hz``, ``/theta_rad`` and ``/signals/<name>`` (the layout
    above: hard links, dimension scales, ``channels`` / ``units`` attributes).

    ``data[name]`` is the array to store, or an int (the width of a signal; 0 for the root
    series): an empty dataset extendable along its first axis, chunked by ``chunk_rows``
    rows, to be appended to as a run goes (:mod:`amblab.results.recorder`). Returns name -> dataset.
    """
    grp = f.create_group("signals", track_order=True)

    def make(where, name, value, width):
        if isinstance(value, int | np.integer) and not isinstance(value, bool):
            shape = (0,) if width is None else (0, width)
            rows = chunk_rows or 4096
            return where.create_dataset(name, shape=shape, maxshape=(None, *shape[1:]),
                                        dtype=np.float64, chunks=(rows, *shape[1:]), **gz)
        return where.create_dataset(name, data=value, **gz)

    series = {}
    for name, unit in (("time_s", "s"), ("speed_hz", "Hz"), ("theta_rad", "rad")):
        ds = make(f, name, data[name], None)
        ds.attrs["units"] = unit
        grp[name] = ds  # a hard link: the same dataset, seen by netCDF readers of the group
        series[name] = ds
    time = series["time_s"]
    time.make_scale("time_s")
    for name in ("speed_hz", "theta_rad"):
        series[name].dims[0].attach_scale(time)
    names = [k for k in data if k not in ("time_s", "speed_hz", "theta_rad")]
    for name in names:
        value = data[name]
        ds = make(grp, name, value, int(value) if np.ndim(value) == 0 else None)
        ds.attrs["channels"] = _str_array(channels[name])
        ds.attrs["channel_units"] = _str_array(units[name])
        if len(set(units[name])) == 1:  # CF: one units string per variable
            ds.attrs["units"] = str(units[name][0])
        dim = f"{name}_channel"
        while dim in names or dim in grp:
            dim += "_"
        scale = grp.create_dataset(dim, data=_str_array(channels[name]))
        scale.make_scale(dim)
        ds.dims[0].attach_scale(time)
        ds.dims[1].attach_scale(scale)
        series[name] = ds
    return series


_COPY_ROWS = 1 << 15  # rows per HDF5 chunk of a copied lazy series
_REST = ("scenario", "meta", "analysis", "tables_json", "loop", "variants")


def write_rest(self: Results, f, compress: bool | None = None) -> None:
    """Everything of the layout but the time series: scenario, meta, analysis, tables, loop,
    variants (replacing what a file already holds of them)."""
    for key in _REST:
        if key in f:
            del f[key]
    f.create_dataset("scenario", data=self.scenario_toml, dtype=h5py.string_dtype())
    meta = f.create_group("meta", track_order=True)
    meta_json = _jsonable(dict(self.meta))
    meta.attrs["json"] = json.dumps(meta_json, allow_nan=False)
    for key, value in meta_json.items():
        if key == "json":
            continue
        if isinstance(value, bool) or value is None:
            meta.attrs[key] = json.dumps(value)
        elif isinstance(value, int | float):
            meta.attrs[key] = np.float64(value)
        elif isinstance(value, str):
            meta.attrs[key] = value
        else:
            meta.attrs[key] = json.dumps(value, allow_nan=False)
    ana = f.create_group("analysis")
    ana.attrs["orders"] = np.asarray(self.orders, dtype=np.float64)
    ana.attrs["window_names"] = _str_array([w.name for w in self.windows])
    ana.attrs["window_start_s"] = np.asarray([w.start_s for w in self.windows], np.float64)
    ana.attrs["window_end_s"] = np.asarray([w.end_s for w in self.windows], np.float64)
    if self.summary_signals is not None:
        ana.attrs["summary_signals"] = _str_array(self.summary_signals)
    f.create_dataset(
        "tables_json",
        data=json.dumps(_jsonable(dict(self.tables)), allow_nan=False),
        dtype=h5py.string_dtype(),
    )
    if self.loop:
        _write_loop(self.loop, f.create_group("loop", track_order=True))
    if self.variants:
        grp = f.create_group("variants", track_order=True)
        for name, v in self.variants.items():
            write_h5(v, grp.create_group(name, track_order=True), compress)


_LOOP_COMPLEX = ("L", "S", "T", "C", "S_plugins", "L_plugins", "T_plugins")


def h5_size_bound(self: Results) -> int:
    """At most how many bytes :func:`write_h5` writes for ``self`` (a Results) [bytes]: the
    series uncompressed (gzip only shrinks them; HDF5 stores a chunk that does not shrink
    as it is), the loop data, the texts, variants included, plus
    :data:`amblab.diskspace.H5_MARGIN_BYTES` of HDF5's own structures."""
    from ..diskspace import H5_MARGIN_BYTES

    def data_bytes(r) -> int:
        n = 8 * len(r.time_s) * 3
        n += sum(8 * int(np.prod(np.shape(v))) for v in r.signals.values())
        n += sum(16 * int(np.size(v)) for k, v in (r.loop or {}).items()
                 if k in _LOOP_COMPLEX or k in ("f_hz", "sigma_s", "sigma_s_plugins"))
        n += len(r.scenario_toml.encode("utf-8", "replace"))
        n += 2 * len(json.dumps(_jsonable(dict(r.meta)))) + len(
            json.dumps(_jsonable(dict(r.tables))))
        return n + sum(data_bytes(v) for v in r.variants.values())

    return int(data_bytes(self) * 1.02) + H5_MARGIN_BYTES


def _write_loop(loop: Mapping, g) -> None:
    """``Results.loop`` as float64 datasets with dimension scales ``f_hz`` and ``axis``."""
    f_hz = g.create_dataset("f_hz", data=np.asarray(loop["f_hz"], np.float64))
    f_hz.attrs["units"] = "Hz"
    f_hz.make_scale("f_hz")
    axis = g.create_dataset("axis", data=_str_array(loop["axes"]))
    axis.make_scale("axis")
    for key in ("speed_hz", "channels", "speed_note"):
        if key in loop:
            g.attrs[key] = loop[key]
    for key in ("controller_axes",):
        if key in loop:
            g.attrs[key] = _str_array(loop[key])
    if "speed_range_hz" in loop:
        g.attrs["speed_range_hz"] = np.asarray(loop["speed_range_hz"], np.float64)
    if "S_plugins_note" in loop:
        g.attrs["S_plugins_note"] = str(loop["S_plugins_note"])
    for key in _LOOP_COMPLEX:
        if key not in loop:
            continue
        arr = np.asarray(loop[key], complex)
        for part, val in (("re", arr.real), ("im", arr.imag)):
            ds = g.create_dataset(f"{key}_{part}", data=np.ascontiguousarray(val, np.float64))
            ds.dims[1].attach_scale(f_hz)
            if arr.shape[0] == len(loop["axes"]):
                ds.dims[0].attach_scale(axis)
    for key in ("sigma_s", "sigma_s_plugins"):
        if key in loop:
            ds = g.create_dataset(key, data=np.asarray(loop[key], np.float64))
            ds.dims[0].attach_scale(f_hz)


def _read_loop(g) -> dict:
    out: dict[str, Any] = {"f_hz": g["f_hz"][()], "axes": [str(s) for s in g["axis"].asstr()]}
    for key in ("speed_hz", "channels", "S_plugins_note", "speed_note"):
        if key in g.attrs:
            v = g.attrs[key]
            out[key] = _attr_str(v) if isinstance(v, str | bytes) else float(v)
    if "controller_axes" in g.attrs:
        out["controller_axes"] = [str(s) for s in g.attrs["controller_axes"]]
    if "speed_range_hz" in g.attrs:
        out["speed_range_hz"] = [float(v) for v in g.attrs["speed_range_hz"]]
    for key in _LOOP_COMPLEX:
        if f"{key}_re" in g:
            out[key] = g[f"{key}_re"][()] + 1j * g[f"{key}_im"][()]
    for key in ("sigma_s", "sigma_s_plugins"):
        if key in g:
            out[key] = g[key][()]
    return out


def _channel_units(attrs, width: int) -> list[str]:
    """Per-channel units of a series: ``channel_units`` (format 1.1), else the ``units``
    list of format 1.0 files, else one ``units`` string for every channel."""
    if "channel_units" in attrs:
        return [str(s) for s in attrs["channel_units"]]
    u = attrs.get("units", "")
    if isinstance(u, str | bytes):
        return [_attr_str(u)] * width
    return [str(s) for s in u]


def read_h5(cls: type, f, store=None) -> Results:
    """A ``cls`` (Results) from an open HDF5 file or group written by :func:`write_h5`.

    ``store`` (an :class:`amblab.results.lazy.H5Store` of the same file): the time series
    are left in the file and read on demand (:mod:`amblab.results.lazy`).
    """
    from .lazy import H5Series, H5Store, LazySignals

    signals, channels, units = {}, {}, {}
    n = _series_length(f)
    for name, ds in f["signals"].items():
        if "channels" not in ds.attrs:  # the time links and the channel dimension scales
            continue
        channels[name] = [str(s) for s in ds.attrs["channels"]]
        units[name] = _channel_units(ds.attrs, len(channels[name]))
        if ds.shape != (n, len(channels[name])) or len(units[name]) != len(channels[name]):
            raise ConfigError(f"{f.file.filename}: /signals/{name}", f"shape {ds.shape}",
                              f"({n}, {len(channels[name])}): a sample per time step and a "
                              "column per channel (the file is damaged)")
        signals[name] = ds[()] if store is None else None
    if store is None:
        series = {k: f[k][()] for k in ("time_s", "speed_hz", "theta_rad")}
    else:
        signals = LazySignals(store, list(signals))
        series = {k: H5Series(store, k) for k in ("time_s", "speed_hz", "theta_rad")}
    meta = json.loads(_attr_str(f["meta"].attrs["json"]))
    ana = f["analysis"].attrs
    windows = [
        Window(str(n), float(a), float(b))
        for n, a, b in zip(
            ana["window_names"], ana["window_start_s"], ana["window_end_s"], strict=True
        )
    ]
    summary_signals = (
        [str(s) for s in ana["summary_signals"]] if "summary_signals" in ana else None
    )
    variants = {}
    for name, g in (f["variants"].items() if "variants" in f else ()):
        sub = None if store is None else H5Store(store.path, group=g.name)
        if sub is not None:
            sub._f, sub._owner = store.file(), store  # one open file; the base owns it
        variants[name] = read_h5(cls, g, sub)
    res = cls(
        time_s=series["time_s"],
        signals=signals,
        channels=channels,
        units=units,
        speed_hz=series["speed_hz"],
        theta_rad=series["theta_rad"],
        scenario_toml=f["scenario"].asstr()[()],
        meta=meta,
        windows=windows,
        orders=[float(o) for o in ana["orders"]],
        summary_signals=summary_signals,
        tables=json.loads(f["tables_json"].asstr()[()]),
        variants=variants,
        loop=_read_loop(f["loop"]) if "loop" in f else {},
    )
    if store is not None:
        res._store = store
    return res


def _series_length(f) -> int:
    """The number of samples of a results group, its three time series checked alike."""
    shapes = {k: f[k].shape for k in ("time_s", "speed_hz", "theta_rad")}
    n = shapes["time_s"][0] if len(shapes["time_s"]) == 1 else -1
    if n < 1 or any(shape != (n,) for shape in shapes.values()):
        raise ConfigError(f"{f.file.filename}: /time_s, /speed_hz, /theta_rad",
                          str(shapes), "three series of one equal length (the file is "
                          "damaged)")
    return n


# ------------------------------------------------------------------------------ write_results
def write_results(
    results: Results, outdir: str | os.PathLike, *, plots: bool = True,
    figures: Callable[[Path], list[Path]] | None = None, report: bool = False,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, Path]:
    """Write ``results.h5``, ``summary.json`` and the PNG figures into ``outdir`` atomically.

    Everything is built in a temporary sibling directory of ``outdir``; only when all files
    were written are they moved into place (a new ``outdir`` is renamed into place in one
    step; in an existing one each file is replaced with ``os.replace``, and figures listed in
    the previous ``summary.json`` that this run does not produce are removed, so that old and
    new results never mix). If anything fails, or the user presses Ctrl-C, nothing new is left
    in ``outdir`` and the temporary directory is removed.

    Parameters
    ----------
    results : Results
        What to write.
    outdir : str or PathLike
        Output directory; created (with its parents) if missing. Other files in it are kept.
    plots : bool, optional
        Write the figures (default True).
    figures : callable, optional
        ``figures(directory) -> list of PNG paths``: more figures written beside the
        standard ones (e.g. a capture's tach and orbit figures), inside the same atomic write.
    report : bool, optional
        Also write ``report.html`` (:func:`amblab.report.write_report`: the summary, the
        verdicts and the figures in one self-contained page), inside the same atomic write.
    progress : callable, optional
        ``progress(done, total)`` after each standard figure written.

    Returns
    -------
    dict of str to Path
        File name -> final path, e.g. ``{"results.h5": ..., "summary.json": ..., ...}``.

    Raises
    ------
    SignalError
        If a recorded signal holds NaN/inf (nothing is written).
    ConfigError
        If ``outdir`` exists and is not a directory.
    """
    outdir = check_outdir(outdir)
    names = write_staged(
        outdir, lambda tmp: _write_into(results, tmp, outdir, plots, figures, report, progress),
        stale=lambda names: [n for n in _previous_files(outdir / _SUMMARY_FILE)
                             if n not in names], summary=_SUMMARY_FILE)
    return {name: outdir / name for name in names}


def _write_into(results: Results, tmp: Path, outdir: Path, plots: bool, figures,
                report: bool, progress) -> list[str]:
    """The files of :func:`write_results` written into the staging directory ``tmp``;
    returns their names."""
    ensure_space(tmp / _RESULTS_FILE, h5_size_bound(results), str(outdir / _RESULTS_FILE))
    summary = results.summary()
    # first: the figures compute Results.loop
    pngs = (results.plot(tmp) if progress is None else results.plot(
        tmp, progress=progress)) if plots else []
    if figures is not None:
        pngs += list(figures(tmp))
    # the room again, now that the figures took theirs (named as the user will look for it)
    ensure_space(tmp / _RESULTS_FILE, h5_size_bound(results), str(outdir / _RESULTS_FILE))
    results.to_hdf5(tmp / _RESULTS_FILE)
    names = [_RESULTS_FILE, _SUMMARY_FILE] + [p.name for p in pngs]
    if report:
        from ..report import REPORT_FILE

        names.insert(2, REPORT_FILE)
    summary["files"] = names
    text = json.dumps(summary, indent=2, allow_nan=False)
    (tmp / _SUMMARY_FILE).write_text(text + "\n", encoding="utf-8")
    if report:
        from ..report import write_report

        write_report(tmp, summary=json.loads(text),
                     scenario_toml=getattr(results, "scenario_toml", ""))
    return names


def check_outdir(outdir: str | os.PathLike) -> Path:
    """:func:`amblab.outdir.check_outdir` for a run's files (``results.h5``, ``summary.json``
    must be files or absent)."""
    return _check_outdir(outdir, files=(_RESULTS_FILE, _SUMMARY_FILE))


def _previous_files(summary_path: Path) -> list[str]:
    """Figures listed by an earlier ``summary.json`` (plain ``.png`` names only, for safety)."""
    try:
        files = json.loads(summary_path.read_text(encoding="utf-8")).get("files", [])
    except (OSError, ValueError, AttributeError):
        return []
    if not isinstance(files, list):
        return []
    return [
        n
        for n in files
        if isinstance(n, str) and n.endswith(".png") and Path(n).name == n and n[:1] != "."
    ]


def _str_array(items: Iterable[str]) -> np.ndarray:
    return np.array([str(s) for s in items], dtype=h5py.string_dtype())


def _attr_str(value: object) -> str:
    if isinstance(value, bytes):
        return value.decode("utf-8")
    return "" if value is None else str(value)


def _jsonable(obj: Any) -> Any:
    """Convert to strict-JSON types: numpy to Python, non-finite floats to None."""
    if isinstance(obj, Mapping):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, Sequence) and not isinstance(obj, str | bytes):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, bool | np.bool_):
        return bool(obj)
    if isinstance(obj, int | np.integer):
        return int(obj)
    if isinstance(obj, float | np.floating):
        value = float(obj)
        return value if math.isfinite(value) else None
    if obj is None or isinstance(obj, str):
        return obj
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    return str(obj)

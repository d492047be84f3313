"""``amblab.identify``: from a capture to a plant FRF, a fitted model and a plant file.

::

    ident = amblab.identify("rig.csv", excitation=["r"], inputs=["u"], outputs=["y"],
                            injection="input")
    ident.fit.system          # continuous python-control StateSpace
    ident.plant()             # amblab Plant ([plant] type = "identified" reads the same)
    ident.write("out/ident")  # frf.csv, plant.toml, identify.json, frf_<out>_<in>.png

Injection points (what the recorded columns are, Kang & Tsao's loop ``u = C e``):
``"none"`` (default): the input and output columns are the plant's own input and output, the
excitation only the reference of the indirect method; ``"input"``: the excitation is added to
the controller output after the recorded input columns (plant input = column + excitation);
``"sensor"``: the excitation is added to the sensor signal the recorded output columns hold
(plant output = column - excitation). ``open_loop=True``: the direct H1 from the inputs, no
excitation column.
"""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import ConfigError, SignalError
from ..outdir import write_staged
from ..plants import Plant
from ..plants.identified import identified_text, read_identified
from .fit import STRUCTURES, PlantFit, fit_frf
from .frf import FRF, MIN_COHERENT_BINS, default_nperseg, estimate_frf
from .source import check_columns, read_columns

__all__ = ["Identification", "identify", "INJECTIONS", "FRF_COLUMNS"]

#: where the excitation enters the loop (see the module docstring)
INJECTIONS = ("none", "input", "sensor")
#: columns of frf.csv (two more follow: the 95 % bounds mag_lo_db, mag_hi_db)
FRF_COLUMNS = ("freq_hz", "input", "output", "mag_db", "phase_deg", "coherence", "fit_mag_db",
               "fit_phase_deg")
_METHOD = ("{kind} H1 (Welch, Hann, 50 % overlap, {nseg} averages of {nps} samples); "
           "z-domain relaxed vector fitting (Gustavsen & Semlyen 1999, Gustavsen 2006), "
           "exact ZOH inverse")


@dataclass
class Identification:
    """An identified plant: the FRF, the fit and where they came from.

    Attributes
    ----------
    frf : FRF
    fit : PlantFit or None
        None when identified with ``fit=False``.
    source : str
    output_units, input_units : list of str
    min_coherence : float
    injection : str
    """

    frf: FRF
    fit: PlantFit | None
    source: str
    output_units: list[str]
    input_units: list[str]
    min_coherence: float
    injection: str
    options: dict = field(default_factory=dict)

    def plant(self, name: str = "identified") -> Plant:
        """The fitted model as an amblab :class:`~amblab.plants.Plant` (input-equivalent
        disturbances), exactly as ``[plant] type = "identified"`` reads its file."""
        if self.fit is None:
            raise ConfigError("fit", None, "an identification made with fit=True")
        with tempfile.TemporaryDirectory() as d:
            path = Path(d) / "plant.toml"
            path.write_text(self.plant_text(name), encoding="utf-8")
            return read_identified(path)

    def plant_text(self, name: str = "identified") -> str:
        """The plant file (TOML) of the fit."""
        if self.fit is None:
            raise ConfigError("fit", None, "an identification made with fit=True")
        frf = self.frf
        return identified_text(
            self.fit.system, outputs=frf.outputs, output_units=self.output_units,
            inputs=frf.inputs, input_units=self.input_units, dt_s=1.0 / frf.fs_hz, name=name,
            source=self.source, method=_METHOD.format(
                kind=frf.method, nseg=frf.n_segments, nps=frf.nperseg),
            comment=f"orders {self.fit.orders}; largest fit error [dB] {self.fit.error_db}")

    def summary(self) -> dict:
        """JSON-able summary: options, resolution, per element the band, coherent bins,
        fit errors; the fit's orders and continuous poles [rad/s]."""
        frf = self.frf
        el = {}
        for i, o in enumerate(frf.outputs):
            for j, u in enumerate(frf.inputs):
                coh = frf.coherence[i, j]
                key = f"{o}/{u}"
                entry = {"coherent_bins": int(np.sum(coh >= self.min_coherence)),
                         "bins": int(coh.size), "median_coherence": float(np.median(coh))}
                if self.fit is not None and self.fit.used[i, j].any():
                    k = o if self.fit.structure == "diagonal" else key
                    entry["fit_error_db"] = self.fit.error_db[k]
                    entry["fit_error_deg"] = self.fit.error_deg[k]
                el[key] = entry
        out = {"source": self.source, "method": frf.method, "injection": self.injection,
               "fs_hz": frf.fs_hz, "nperseg": frf.nperseg, "n_segments": frf.n_segments,
               "resolution_hz": frf.fs_hz / frf.nperseg,
               "band_hz": [float(frf.f_hz.min()), float(frf.f_hz.max())],
               "min_coherence": self.min_coherence, "outputs": frf.outputs,
               "inputs": frf.inputs, "elements": el, "options": self.options}
        if self.fit is not None:
            p = self.fit.poles_rad_s()
            out["fit"] = {"structure": self.fit.structure, "orders": self.fit.orders,
                          "met_target": self.fit.met, "notes": self.fit.notes,
                          "poles_rad_s": [[float(z.real), float(z.imag)] for z in p]}
        return out

    def frf_rows(self) -> list[list]:
        """Rows of frf.csv (:data:`FRF_COLUMNS` + mag_lo_db, mag_hi_db)."""
        frf = self.frf
        lo, hi = frf.bounds_db()
        rows = []
        for i, o in enumerate(frf.outputs):
            for j, u in enumerate(frf.inputs):
                for q, fq in enumerate(frf.f_hz):
                    h = frf.h[i, j, q]
                    fit = "", ""
                    if self.fit is not None and self.fit.used[i, j].any():
                        hf = self.fit.h_fit[i, j, q]
                        fit = (f"{20 * np.log10(abs(hf)):.6f}",
                               f"{np.degrees(np.angle(hf)):.4f}")
                    rows.append([f"{fq:.6g}", u, o, f"{20 * np.log10(abs(h)):.6f}",
                                 f"{np.degrees(np.angle(h)):.4f}",
                                 f"{frf.coherence[i, j, q]:.6f}", *fit,
                                 f"{lo[i, j, q]:.6f}", f"{hi[i, j, q]:.6f}"])
        return rows

    def write(self, outdir: str | os.PathLike, *, plots: bool = True) -> dict[str, Path]:
        """Write ``frf.csv``, ``plant.toml`` (with a fit), ``identify.json`` and the figures
        into ``outdir``, atomically (a temporary sibling directory, then moved in place).

        Returns
        -------
        dict of str to Path
        """
        from .figures import frf_figures

        out = Path(outdir).absolute()
        if out.exists() and not out.is_dir():
            raise ConfigError("out", str(out), "a directory (or a path that does not exist)")

        def write(tmp: Path) -> list[str]:
            names = ["frf.csv", "identify.json"]
            lines = [",".join((*FRF_COLUMNS, "mag_lo_db", "mag_hi_db"))]
            lines += [",".join(r) for r in self.frf_rows()]
            (tmp / "frf.csv").write_text("\n".join(lines) + "\n", encoding="utf-8")
            if self.fit is not None:
                (tmp / "plant.toml").write_text(self.plant_text(), encoding="utf-8")
                names.append("plant.toml")
            if plots:
                names += [p.name for p in frf_figures(self, tmp)]
            summ = self.summary()
            summ["files"] = names
            (tmp / "identify.json").write_text(json.dumps(summ, indent=2, allow_nan=False)
                                               + "\n", encoding="utf-8")
            return names

        names = write_staged(out, write, summary="identify.json")
        return {n: out / n for n in names}


def _names(cols: list[str]) -> list[str]:
    """Channel names: a results file's ``signal.channel`` loses its signal."""
    return [c.split(".", 1)[1] if "." in c else c for c in cols]


def _strings(v, option: str) -> list[str]:
    if isinstance(v, str):
        v = [s for s in v.split(",") if s]
    if not isinstance(v, list | tuple) or not v or not all(isinstance(s, str) for s in v):
        raise ConfigError(option, v, "one or more column names")
    return list(v)


def identify(source: str | os.PathLike, *, inputs, outputs, excitation=None,
             injection: str = "none", open_loop: bool = False,
             time_column: str | None = None, fs_hz: float | None = None,
             band_hz: tuple[float, float] | None = None, nperseg: int | None = None,
             min_coherence: float = 0.9, fit: bool = True, order: int | None = None,
             max_error_db: float = 0.5, max_order: int = 12, structure: str = "diagonal",
             unstable: str = "flip-complex", output_units=None, input_units=None) -> Identification:
    """Identify a plant from a capture (closed loop: indirect method; open loop: H1).

    Parameters
    ----------
    source : path
        Capture file (CSV, HDF5, MAT), ``results.h5`` or a results directory (columns
        ``signal.channel``).
    inputs, outputs : list of str (or comma-separated str)
        Plant input and output columns.
    excitation : list of str, optional
        Excitation column(s), one per input (closed loop; required unless ``open_loop``).
    injection : {"none", "input", "sensor"}
        What the columns hold (module docstring).
    open_loop : bool
        Direct H1 from the inputs (no excitation).
    time_column, fs_hz
        Time column [s] or the sample rate [Hz].
    band_hz : (float, float), optional
        Band [Hz] (default ``(fs/1000, 0.4 fs)``); it must end below ``fs/2``.
    nperseg : int, optional
        Welch segment (default: 4 bins below the band's lower edge).
    min_coherence : float
        Bins below it are not fitted; fewer than :data:`MIN_COHERENT_BINS` in the band: an
        error.
    fit, order, max_error_db, max_order, structure, unstable
        The fit (:func:`amblab.identification.fit.fit_frf`).
    output_units, input_units : list of str, optional
        Units (default: a results file's, else ``"-"``).

    Returns
    -------
    Identification

    Raises
    ------
    ConfigError
        Options (naming them), a missing column.
    SignalError
        NaN in a used column, a constant excitation, a capture sampled too slowly for the
        band, too short, too little coherence.
    """
    ins, outs, exc_cols = _check_options(inputs, outputs, excitation, injection, open_loop,
                                         structure, min_coherence)
    cols = read_columns(source, time_column=time_column, fs_hz=fs_hz)
    fs = cols.fs_hz
    r, u, y = _plant_signals(cols, exc_cols, ins, outs, injection)
    lo, hi = _band(band_hz, fs, cols.source)
    if nperseg is None:
        nperseg = default_nperseg(u.shape[0], fs, lo)
    frf = estimate_frf(r, u, y, fs, (float(lo), float(hi)), nperseg=nperseg,
                       input_names=_names(ins), output_names=_names(outs))
    _check_coherence(frf, structure, min_coherence, lo, hi, cols.source)
    ou = _units(output_units, outs, "output_units", cols.units)
    iu = _units(input_units, ins, "input_units", cols.units)
    plant_fit = (fit_frf(frf, order=order, max_error_db=max_error_db, max_order=max_order,
                         structure=structure, min_coherence=min_coherence, unstable=unstable)
                 if fit else None)
    opts = {"excitation": exc_cols, "inputs": ins, "outputs": outs, "injection": injection,
            "open_loop": bool(open_loop), "order": order, "max_error_db": max_error_db,
            "structure": structure, "unstable": unstable}
    return Identification(frf, plant_fit, str(source), ou, iu, float(min_coherence),
                          injection, opts)


def _check_options(inputs, outputs, excitation, injection: str, open_loop: bool,
                   structure: str, min_coherence) -> tuple[list[str], list[str], list[str]]:
    """Check the options of :func:`identify` that need no capture (in this order).

    Parameters
    ----------
    inputs, outputs, excitation
        Column names as given (list or comma-separated str; ``excitation`` may be None).
    injection : str
    open_loop : bool
    structure : str
    min_coherence : float

    Returns
    -------
    ins, outs, exc_cols : list of str
        Input, output and excitation columns (``exc_cols`` empty with ``open_loop``).

    Raises
    ------
    ConfigError
        The first bad option.
    """
    if injection not in INJECTIONS:
        raise ConfigError("injection", injection, f"one of {list(INJECTIONS)}")
    if structure not in STRUCTURES:
        raise ConfigError("structure", structure, f"one of {list(STRUCTURES)}")
    if not (isinstance(min_coherence, int | float) and 0.0 <= min_coherence < 1.0):
        raise ConfigError("min_coherence", min_coherence, "a coherence in [0, 1)")
    ins, outs = _strings(inputs, "input"), _strings(outputs, "output")
    if open_loop:
        if excitation:
            raise ConfigError("excitation", excitation, "no excitation with open_loop (the "
                              "inputs are the reference)")
        exc_cols: list[str] = []
    else:
        if excitation is None or excitation == [] or excitation == "":
            raise ConfigError("excitation", None, "the excitation column(s) of a closed-loop "
                              "capture (one per plant input), or open_loop=True (--open-loop) "
                              "for an open-loop capture")
        exc_cols = _strings(excitation, "excitation")
        if len(exc_cols) != len(ins):
            raise ConfigError("excitation", exc_cols, f"one excitation column per plant input "
                              f"({len(ins)}: {ins})")
    if injection != "none" and open_loop:
        raise ConfigError("injection", injection, "'none' for an open-loop capture")
    if injection == "sensor" and len(exc_cols) != len(outs):
        raise ConfigError("injection", injection, f"one excitation per output column "
                          f"({len(outs)}) for an excitation at the sensor")
    return ins, outs, exc_cols


def _plant_signals(cols, exc_cols: list[str], ins: list[str], outs: list[str],
                   injection: str) -> tuple[np.ndarray | None, np.ndarray, np.ndarray]:
    """The plant's input and output samples from the capture (the injection undone).

    Parameters
    ----------
    cols
        The capture (:func:`amblab.identification.source.read_columns`).
    exc_cols, ins, outs : list of str
        Excitation, input and output columns.
    injection : str
        Where the excitation enters (module docstring).

    Returns
    -------
    r : ndarray, shape (n, nu), or None
        Excitation (None in open loop).
    u : ndarray, shape (n, nu)
        Plant input.
    y : ndarray, shape (n, ny)
        Plant output.

    Raises
    ------
    ConfigError
        A missing column.
    SignalError
        A non-finite sample, a constant excitation.
    """
    r = check_columns(cols, exc_cols, "excitation") if exc_cols else None
    u = check_columns(cols, ins, "input")
    y = check_columns(cols, outs, "output")
    if r is not None:
        for k, nm in enumerate(exc_cols):
            x = r[:, k]
            if not np.std(x) > 1e-12 * max(1.0, float(np.max(np.abs(x)))):
                raise SignalError(f"{cols.source}: excitation column '{nm}' is constant "
                                  f"({x[0]:.6g}): an excitation must vary (swept sine, "
                                  "multisine or noise injected into the loop)")
        if injection == "input":
            u = u + r
        elif injection == "sensor":
            y = y - r
    return r, u, y


def _band(band_hz, fs: float, source) -> tuple[float, float]:
    """The band [Hz] of the FRF (default ``(fs/1000, 0.4 fs)``), checked against ``fs``.

    Parameters
    ----------
    band_hz : (float, float) or None
    fs : float
        Sample rate [Hz].
    source
        The capture's name (for the message).

    Returns
    -------
    lo, hi : float
        As given (not converted).

    Raises
    ------
    ConfigError
        Not two frequencies ``0 < lo < hi``.
    SignalError
        ``hi`` at or above the Nyquist frequency.
    """
    lo, hi = band_hz if band_hz is not None else (fs / 1000.0, 0.4 * fs)
    if not (isinstance(lo, int | float) and isinstance(hi, int | float) and 0 < lo < hi):
        raise ConfigError("band_hz", band_hz, "two frequencies 0 < lo < hi [Hz]")
    if hi >= fs / 2:
        raise SignalError(f"{source} is sampled too slowly for the band: {fs:g} Hz puts "
                          f"the Nyquist frequency at {fs / 2:g} Hz, at or below the band's "
                          f"upper edge {hi:g} Hz (band_hz): sample above {2.5 * hi:g} Hz or "
                          "end the band lower")
    return lo, hi


def _check_coherence(frf: FRF, structure: str, min_coherence: float, lo: float, hi: float,
                     source) -> None:
    """Every element to be fitted needs :data:`MIN_COHERENT_BINS` coherent bins.

    Parameters
    ----------
    frf : FRF
    structure : str
        ``"diagonal"``: the diagonal elements are checked; else all.
    min_coherence : float
    lo, hi : float
        The band [Hz] (for the message).
    source
        The capture's name (for the message).

    Raises
    ------
    SignalError
        The first element with too few coherent bins.
    """
    ny, nu = frf.h.shape[:2]
    checked = ([(i, i) for i in range(min(ny, nu))] if structure == "diagonal"
               else [(i, j) for i in range(ny) for j in range(nu)])
    for i, j in checked:
        good = int(np.sum(frf.coherence[i, j] >= min_coherence))
        if good < MIN_COHERENT_BINS:
            raise SignalError(
                f"{source}: too little coherence for {frf.outputs[i]}/{frf.inputs[j]}: "
                f"{good} of {frf.f_hz.size} bins from {lo:g} to {hi:g} Hz reach "
                f"{min_coherence:g} (largest {float(np.max(frf.coherence[i, j])):.3f}; "
                f"at least {MIN_COHERENT_BINS} needed): raise the excitation level, record "
                "longer, or lower min_coherence")


def _units(given, cols_: list[str], option: str, known: dict | None) -> list[str]:
    """Units of the columns: as given (one for all, or one each), else the capture's.

    Parameters
    ----------
    given : list of str, str or None
    cols_ : list of str
        The columns.
    option : str
        ``"output_units"`` or ``"input_units"`` (for the message).
    known : dict of str to str or None
        The capture's units (``"-"`` where missing).

    Returns
    -------
    list of str

    Raises
    ------
    ConfigError
        Neither one unit nor one per column.
    """
    if given is not None:
        g = _strings(given, option)
        if len(g) == 1:
            g = g * len(cols_)
        if len(g) != len(cols_):
            raise ConfigError(option, given, f"one unit, or one per column ({len(cols_)})")
        return g
    return [(known or {}).get(c, "-") for c in cols_]

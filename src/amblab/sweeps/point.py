"""One run of a sweep: the scenario with its parameters set -> one row of ``sweep.csv``.

A row holds the run's parameters (one column per path), ``certified`` and, for a run that did
not get through, ``failure`` (the failing check or error, one line) and ``error`` (its class);
then ``spectral_radius`` (worst over the frozen speeds, plug-ins off and on), per channel
``peak_s.<ch>`` and ``zone.<ch>`` (the run's stability report of the loop as implemented,
plug-ins on, worst speed of its grid: :mod:`amblab.analysis.implemented`; ``peak_s`` /
``zone`` the worst axis, D if the loop is unstable),
per analysis window ``w``, summarized signal ``s`` and channel ``c``:

* ``rms.w.s.c`` (and ``rms.w.s.max``, the largest over the channels);
* ``db.w.s.c.<n>x``: harmonic amplitude [dB re 1 unit] (``db.w.s.max.<n>x``: the largest);
* with two windows or more, ``suppression_db.s.c.<n>x``: dB in the first window minus dB in
  the last, the rejection of plug-ins switched on between them (``suppression_db.s.min.<n>x``:
  the smallest over the channels);
* ``convergence_s.plugin<j>.s.c`` (NaN: never settles);

and the wall times ``t_build_s``, ``t_certify_s``, ``t_simulate_s``, ``t_analyse_s``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..design.cache import design_key
from ..errors import AmblabError, ScenarioError
from ..results import Results
from ..scenario import Scenario, scenario_from_dict
from .paths import apply_values

__all__ = ["SweepBase", "scenario_for", "run_point", "TIME_COLUMNS", "FIXED_COLUMNS"]

TIME_COLUMNS = ("t_build_s", "t_certify_s", "t_simulate_s", "t_analyse_s")
FIXED_COLUMNS = ("run", "key", "certified", "failure", "error", "spectral_radius", "peak_s",
                 "zone")


@dataclass(frozen=True)
class SweepBase:
    """What every run of a sweep starts from (sent once to each worker).

    Attributes
    ----------
    raw : dict
        The scenario dictionary without ``[sweep]`` (and without variants).
    text : str
        The scenario's TOML text.
    base_dir : str or None
        Directory of relative paths.
    paths : tuple of str
        The swept paths, in column order.
    key : str
        Hash of ``raw``: rows of another scenario are never reused.
    designs : dict
        Designs made before the runs (:meth:`amblab.design.cache.DesignCache.export`),
        loaded into a worker's cache before its first run.
    """

    raw: dict
    text: str
    base_dir: str | None
    paths: tuple[str, ...]
    key: str
    designs: dict = field(default_factory=dict, compare=False, repr=False)

    @classmethod
    def from_scenario(cls, scn: Scenario, paths: list[str]) -> SweepBase:
        raw = {k: v for k, v in scn.raw.items() if k not in ("sweep", "variant")}
        return cls(raw, scn.text, None if scn.base_dir is None else str(scn.base_dir),
                   tuple(paths), design_key("sweep base", raw))

    def with_designs(self) -> SweepBase:
        """A copy carrying this process's designs (to send to workers)."""
        from ..design.cache import DESIGN_CACHE

        return replace(self, designs=DESIGN_CACHE.export())

    def run_key(self, values: Mapping[str, Any]) -> str:
        """Key of a run: the base and its parameter values."""
        return design_key(self.key, [[p, values[p]] for p in self.paths])


def scenario_for(base: SweepBase, values: Mapping[str, Any], index: int | None = None
                 ) -> Scenario:
    """The scenario of one run (its parameters set, validated).

    Raises
    ------
    ScenarioError
        The field's own error (``plugin[0].rho = 1.2 ...``).
    """
    d = apply_values(base.raw, values,
                     {p: f"sweep.parameter[{i}].path" for i, p in enumerate(base.paths)})
    desc = ", ".join(f"{p} = {values[p]!r}" for p in base.paths)
    text = f"# sweep run {index}: {desc}\n{base.text}" if index is not None else base.text
    try:
        scn = scenario_from_dict(d, text=text, base_dir=None if base.base_dir is None
                                 else Path(base.base_dir))
    except ScenarioError as exc:
        exc.add_note(f"in the sweep run with {desc}")
        raise
    scn.label = f"run {index}" if index is not None else scn.label
    return scn


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


def _summary_columns(res: Results, row: dict) -> None:
    s = res.summary()
    windows = s["windows"]
    for w in windows:
        for sig, chans in w["signals"].items():
            vals, dbs = [], {}
            for ch, item in chans.items():
                row[f"rms.{w['name']}.{sig}.{ch}"] = item["rms"]
                vals.append(item["rms"])
                for k, h in (item.get("harmonics") or {}).items():
                    row[f"db.{w['name']}.{sig}.{ch}.{k}x"] = h["db"]
                    dbs.setdefault(k, []).append(h["db"])
            row[f"rms.{w['name']}.{sig}.max"] = max(vals) if vals else math.nan
            for k, v in dbs.items():
                row[f"db.{w['name']}.{sig}.max.{k}x"] = max(v)
    if len(windows) >= 2:
        first, last = windows[0]["name"], windows[-1]["name"]
        worst: dict[str, float] = {}
        for key in [k for k in row if k.startswith(f"db.{first}.") and ".max." not in k]:
            rest = key[len(f"db.{first}."):]
            other = row.get(f"db.{last}.{rest}")
            if other is not None:
                row[f"suppression_db.{rest}"] = row[key] - other
                sig, _ch, order = rest.split(".", 2) if rest.count(".") >= 2 else (rest, "", "")
                tag = f"suppression_db.{sig}.min.{order}"
                worst[tag] = min(worst.get(tag, math.inf), row[key] - other)
        row.update(worst)
    for plug, entry in (res.tables.get("convergence_s") or {}).items():
        for sig, chans in entry.items():
            if isinstance(chans, dict):
                for ch, v in chans.items():
                    row[f"convergence_s.{plug}.{sig}.{ch}"] = math.nan if v is None else v


def run_point(base: SweepBase, index: int, values: Mapping[str, Any], *,
              keep: bool = False) -> tuple[dict, Results | None]:
    """Run one point of a sweep (see the module docstring).

    A run that fails its design checks or its certification is a row with
    ``certified = False`` and the reason in ``failure``; one that certifies and then fails
    in the simulation (a non-finite state) keeps ``certified = True`` with the reason. None
    raises, except a scenario error of the run's parameters (the sweep validates every run
    before any runs).

    Returns
    -------
    (row, results)
        ``results`` only when ``keep`` (and the run was simulated).
    """
    from ..runner.pipeline import _certify_loop, _run_one, build_loop

    row: dict[str, Any] = {"run": int(index), "key": base.run_key(values)}
    row.update({p: values[p] for p in base.paths})
    row.update(certified=False, failure="", error="", spectral_radius=math.nan,
               peak_s=math.nan, zone="")
    times = dict.fromkeys(TIME_COLUMNS, 0.0)
    t0 = time.perf_counter()
    scn = scenario_for(base, values, index)
    results = None
    try:
        try:
            # the stability report of the loop as run: its verdicts only (the columns), the
            # whole report for a run whose Results are kept (meta["stability"])
            loop = build_loop(scn, modes=False, stability_report=True if keep else "verdicts")
        finally:
            times["t_build_s"] = time.perf_counter() - t0
        t1 = time.perf_counter()
        try:
            cert = _certify_loop(loop, raise_on_failure=False)
            row["spectral_radius"] = float(max(np.max(cert.spectral_radius),
                                               np.max(cert.spectral_radius_off)))
            if not cert.stable:
                _certify_loop(loop)  # raises with the certification's own message
        finally:
            times["t_certify_s"] = time.perf_counter() - t1
        row["certified"] = True
        t2 = time.perf_counter()
        res = _run_one(scn, loop, cert, None)
        times["t_simulate_s"] = res.meta["wall_s"]
        t3 = time.perf_counter()
        rep = loop.stability  # the one report (analysis.implemented): plug-ins on
        for ch, a in rep.worst_per_axis().items():
            row[f"peak_s.{ch}"] = a.margins.peak_sensitivity
            row[f"zone.{ch}"] = a.margins.iso_zone
        row["peak_s"], row["zone"] = rep.worst.margins.peak_sensitivity, rep.zone
        _summary_columns(res, row)
        times["t_analyse_s"] = time.perf_counter() - t3 + (t3 - t2 - times["t_simulate_s"])
        results = res if keep else None
    except AmblabError as exc:  # design check, certification, simulation: a row, not a crash
        row["failure"] = _one_line(exc)
        row["error"] = type(exc).__name__
    row.update(times)
    return row, results

"""``[sweep.onset]``: the smallest value of a parameter at which a yes/no column sets in.

A sweep whose runs each say whether something happened (``drop.backward_whirl``: 1 when the
dropped rotor whirled backward, 0 when not) and whose other parameters repeat each value of
the first (the drops of each friction coefficient at several unbalance phases) states its
answer in ``summary.json`` ``onset``::

    [sweep.onset]
    flag = "drop.backward_whirl"          # a column of sweep.csv, 1 (yes) or 0 (no)
    parameter = "backup_bearing.friction" # a swept path (default: the first)
    share = 0.5                           # onset: at least this share of its runs flagged
    time = "drop.whirl_onset_s"           # optional: a column summarized per value

Per value of ``parameter`` (ascending): the runs simulated, those flagged and their share,
and, with ``time``, the smallest / median / largest of that column over the flagged runs.
``onset_value`` is the smallest value whose share reaches ``share`` (None: none does),
``onset_share`` its share, ``first_flagged_value`` the smallest value with any flagged run;
``statement`` says it in one sentence. Runs that failed (design checks, certification,
simulation) are not counted (``n_failed`` per value).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from .. import validate
from ..errors import ScenarioError

__all__ = ["OnsetSpec", "onset_from_dict", "onset_summary"]

_KEYS = ("flag", "parameter", "share", "time")


@dataclass(frozen=True)
class OnsetSpec:
    """A validated ``[sweep.onset]`` table (see the module docstring).

    Attributes
    ----------
    flag : str
        The yes/no column.
    parameter : str
        The swept path whose onset value is sought.
    share : float
        The share of a value's runs that must be flagged, in (0, 1].
    time : str or None
        A column summarized over the flagged runs of each value.
    """

    flag: str
    parameter: str
    share: float = 0.5
    time: str | None = None


def onset_from_dict(table: object, paths: Sequence[str]) -> OnsetSpec:
    """Validate ``[sweep.onset]`` against the sweep's ``paths``.

    Raises
    ------
    ScenarioError
        Naming ``sweep.onset.<key>``.
    """
    validate.mapping(table, "sweep.onset", ScenarioError)
    validate.check_keys(table, "sweep.onset", _KEYS, ScenarioError)
    flag = table.get("flag")
    if not isinstance(flag, str) or not flag:
        raise ScenarioError("sweep.onset.flag", flag, "the name of a 0 / 1 column of "
                            "sweep.csv, e.g. 'drop.backward_whirl'")
    par = table.get("parameter", paths[0])
    if par not in paths:
        raise ScenarioError("sweep.onset.parameter", par, f"one of the swept paths {list(paths)}")
    share = float(validate.table_number(table, "share", "sweep.onset", 0.5, lo=0.0,
                                        lo_open=True, hi=1.0, error=ScenarioError))
    time = table.get("time")
    if time is not None and (not isinstance(time, str) or not time):
        raise ScenarioError("sweep.onset.time", time, "the name of a column of sweep.csv")
    return OnsetSpec(flag, par, share, time)


def _simulated(r: Mapping) -> bool:
    return bool(r.get("certified")) and not r.get("failure")


def _number(v: object) -> float:
    return float(v) if isinstance(v, int | float) and not isinstance(v, bool) else math.nan


def onset_summary(rows: Sequence[Mapping], spec: OnsetSpec) -> dict:
    """The onset of ``spec.flag`` over ``spec.parameter`` (see the module docstring).

    Raises
    ------
    ScenarioError
        ``sweep.onset.flag`` when a simulated run's flag is not 0 or 1 (or missing).
    """
    values: list = []
    for r in rows:
        v = r.get(spec.parameter)
        if v not in values:
            values.append(v)
    numeric = all(isinstance(v, int | float) and not isinstance(v, bool) for v in values)
    if numeric:
        values.sort()
    per = []
    for v in values:
        mine = [r for r in rows if r.get(spec.parameter) == v]
        sim = [r for r in mine if _simulated(r)]
        flags = []
        for r in sim:
            f = _number(r.get(spec.flag))
            if f not in (0.0, 1.0):
                raise ScenarioError("sweep.onset.flag", spec.flag, "a column that is 0 or 1 "
                                    f"in every simulated run (run {r.get('run')}: "
                                    f"{r.get(spec.flag)!r})")
            flags.append(f == 1.0)
        entry = {"value": v, "n_runs": len(sim), "n_flagged": int(sum(flags)),
                 "share": (sum(flags) / len(sim)) if sim else None,
                 "n_failed": len(mine) - len(sim)}
        if spec.time is not None:
            ts = [_number(r.get(spec.time)) for r, f in zip(sim, flags, strict=True) if f]
            ts = [x for x in ts if math.isfinite(x)]
            entry["time"] = ({"min": min(ts), "median": float(np.median(ts)), "max": max(ts)}
                             if ts else None)
        per.append(entry)
    onset = next((e for e in per if e["share"] is not None and e["share"] >= spec.share
                  - 1e-12), None)
    first = next((e for e in per if e["n_flagged"] > 0), None)
    out = {"flag": spec.flag, "parameter": spec.parameter, "share_required": spec.share,
           "time_column": spec.time, "per_value": per,
           "onset_value": None if onset is None else onset["value"],
           "onset_share": None if onset is None else onset["share"],
           "onset_runs": None if onset is None else [onset["n_flagged"], onset["n_runs"]],
           "first_flagged_value": None if first is None else first["value"]}
    out["statement"] = _statement(out, spec)
    return out


def _statement(out: dict, spec: OnsetSpec) -> str:
    name, par = spec.flag, spec.parameter
    tried = [e["value"] for e in out["per_value"]]
    if out["onset_value"] is None:
        first = out["first_flagged_value"]
        tail = (f"; it occurs first at {par} = {first!r}, in fewer runs" if first is not None
                else "")
        return (f"{name} does not set in at any {par} of {tried} (in at least "
                f"{100 * spec.share:.0f} % of the runs){tail}")
    k, n = out["onset_runs"]
    e = next(e for e in out["per_value"] if e["value"] == out["onset_value"])
    when = ""
    if e.get("time"):
        when = f", {spec.time} {e['time']['min']:.3g} .. {e['time']['max']:.3g}"
    return (f"{name} sets in at {par} = {out['onset_value']!r}: in {k} of {n} runs "
            f"({100 * k / n:.0f} %{when}); the smallest value of {tried} with at least "
            f"{100 * spec.share:.0f} % of its runs")

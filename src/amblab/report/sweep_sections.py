"""The sections of a sweep's report, read off the sweep's ``summary.json``
(:func:`amblab.sweeps.output.summarize`): the runs, the worst and best case, the onset of a
``[sweep.onset]`` (:mod:`amblab.sweeps.onset`), the distribution of every metric, the ISO
zones counted, the failed runs."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from .blocks import kv_table, para, section, table, warn
from .fmt import cell, fmt_value

__all__ = ["sweep_sections", "is_sweep"]

_STATS = ("n", "min", "p5", "p50", "mean", "p95", "max")


def is_sweep(summary: Mapping) -> bool:
    """Whether a ``summary.json`` is a sweep's (it counts runs and names swept paths)."""
    return "n_runs" in summary and "paths" in summary


def sweep_sections(summary: Mapping[str, Any], worst_report: str | None = None) -> list[dict]:
    """Every section of a sweep's report but the figures.

    ``worst_report``: relative link to the worst run's own report, when it was written.
    """
    s = summary
    head = [["scenario", s.get("scenario")], ["mode", s.get("mode")],
            ["swept parameters", s.get("paths")], ["runs planned", s.get("n_planned")],
            ["runs", s.get("n_runs")], ["runs from an earlier sweep", s.get("n_reused")],
            ["certified", s.get("n_certified")],
            ["fraction certified", s.get("fraction_certified")],
            ["failed", s.get("n_failed")], ["complete", s.get("complete")],
            ["executor", s.get("executor")], ["jobs", s.get("jobs")],
            ["wall time [s]", s.get("wall_s")], ["objective", s.get("objective")]]
    out = [section("Sweep", "sweep", [table("Sweep", ["", ""],
                                            [[cell(k), cell(v, key=k)] for k, v in head],
                                            id="sweep-header")])]
    cases = []
    for label in ("worst", "best"):
        rec = s.get(label)
        if isinstance(rec, Mapping):
            cases.append([cell(label)] + [cell(rec.get(k), key=k) for k in
                                          ("run", *s.get("paths", []), "value")])
    blocks = []
    if cases:
        blocks.append(table(f"Worst and best run by {s.get('objective')}",
                            ["", "run", *s.get("paths", []), "value"], cases, id="sweep-worst"))
    else:
        blocks.append(para("No run was simulated: no worst case."))
    if worst_report:
        blocks.append({"kind": "link", "href": worst_report,
                       "text": "The worst run's own report (its time series, verdicts and "
                               "figures)"})
    out.append(section("Worst case", "worst", blocks))
    on = s.get("onset")
    if isinstance(on, Mapping):   # [sweep.onset] (amblab.sweeps.onset): the sweep's answer
        orows = [[cell(e.get("value"), key=on.get("parameter")), cell(e.get("n_runs")),
                  cell(e.get("n_flagged")), cell(e.get("share"), key="share")]
                 + [cell((e.get("time") or {}).get(k)) for k in ("min", "median", "max")]
                 for e in on.get("per_value") or []]
        out.append(section("Onset", "onset", [
            para(str(on.get("statement", ""))),
            table(f"Runs with {on.get('flag')} per {on.get('parameter')}",
                  [str(on.get("parameter")), "runs", "flagged", "share",
                   f"{on.get('time_column')} min", "median", "max"], orows,
                  id="sweep-onset")]))
    metrics = s.get("metrics") or {}
    rows = [[cell(m)] + [cell(st.get(k), key=f"{m}.{k}") for k in _STATS]
            for m, st in metrics.items()]
    zones = s.get("zones") or {}
    out.append(section("Distributions", "distributions", [
        table("Every metric over the simulated runs", ["metric", *_STATS], rows,
              id="sweep-metrics") if rows else para("No simulated run."),
        table("Runs per worst ISO 14839-3 zone", ["zone", "runs"],
              [[cell(z), cell(n, key=f"zones.{z}")] for z, n in zones.items()],
              id="sweep-zones") if zones else {},
        kv_table("Mean wall time per run [s]", s.get("mean_time_s") or {}),
    ]))
    fails = s.get("failures") or []
    if fails:
        keys = list(dict.fromkeys(k for f in fails for k in f))
        frows = [[cell(f.get(k), key=k) for k in keys] for f in fails]
        out.append(section("Failed runs", "failed", [
            table(f"{len(fails)} failed run(s)", keys, frows, id="sweep-failures"),
            kv_table("Failures by error", s.get("failure_counts") or {}),
        ]))
    else:
        out.append(section("Failed runs", "failed", [para("No run failed.")]))
    if not s.get("complete", True):
        out.insert(1, section("Incomplete", "incomplete", [
            warn(["The sweep was interrupted: the table holds the finished runs "
                  f"({fmt_value(s.get('n_runs'))} of {fmt_value(s.get('n_planned'))})."])]))
    return out

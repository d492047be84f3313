"""``amblab.sweep(scenario, ...)``: every run of a ``[sweep]``, checked first, then executed.

1. The ``[sweep]`` table is validated (:mod:`.spec`) and every run's scenario is built from
   the base with its parameters set and validated (:func:`amblab.scenario.scenario_from_dict`);
   then, for each parameter, the runs with its smallest and largest value (each value of a
   list of non-numbers) are built (designs included, not simulated): a path that does not
   exist, a value its field refuses, bad bounds raise the field's amblab error here, before
   anything runs. A design that fails its checks is not an error: it is that run's row.
2. Runs already in ``DIR/runs/`` (same scenario, same parameters) are taken from there; the
   others are executed (:mod:`.execute`), each finished row written at once. An interrupt
   (Ctrl-C) keeps the finished rows and writes the partial table (``summary.json``
   ``complete = false``) before it propagates.
3. ``sweep.csv``, ``sweep.h5``, ``summary.json`` and the figures are written; the runs whose
   time series are kept (``keep``) are run again here (the engine is deterministic) and
   written with :func:`amblab.results.io.write_results` to ``DIR/worst/`` (the worst run) or
   ``DIR/kept/run<i>/``.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import ConfigError, ScenarioError, UnstableDesignError
from ..results import Results
from ..results.io import check_outdir
from ..scenario import Scenario, load_scenario
from .execute import check_scheduler, default_jobs, execute
from .output import columns_of, rank, summarize, write_csv, write_h5, write_text
from .point import SweepBase, run_point, scenario_for
from .spec import SweepSpec, sweep_from_dict
from .store import RunStore

__all__ = ["sweep", "SweepResults", "TEST_RUNS_ENV"]

#: environment variable: at most this many of a sweep's runs are made (the first ones of the
#: planned list; for the suite's run of the README's commands, tests/test_readme.py)
TEST_RUNS_ENV = "AMBLAB_TEST_SWEEP_RUNS"


@dataclass
class SweepResults:
    """What :func:`sweep` returns.

    Attributes
    ----------
    rows : list of dict
        One per run, in run order (the rows of ``sweep.csv``).
    columns : list of str
        Column order.
    summary : dict
        The aggregate (:func:`amblab.sweeps.output.summarize`).
    kept : dict
        Run index -> :class:`~amblab.results.Results` of the runs kept (``keep``).
    files : dict
        File name -> path of what was written (empty without ``out``).
    n_computed, n_reused : int
        Runs executed now, and taken from an earlier (interrupted) sweep.
    """

    rows: list[dict]
    columns: list[str]
    summary: dict
    spec: SweepSpec
    kept: dict[int, Results] = field(default_factory=dict)
    files: dict[str, Path] = field(default_factory=dict)
    n_computed: int = 0
    n_reused: int = 0

    def column(self, name: str) -> list:
        """One column of the table, in run order."""
        return [r.get(name, math.nan) for r in self.rows]


def _probe_values(spec: SweepSpec, runs: list[dict]) -> list[tuple[str, Any]]:
    """The values of each parameter whose runs are built before anything runs."""
    out = []
    for p in spec.paths:
        vals = [r[p] for r in runs]
        nums = [v for v in vals if isinstance(v, int | float) and not isinstance(v, bool)]
        if len(nums) == len(vals):
            picks = [min(nums), max(nums)]
        else:
            picks = []
            for v in vals:
                if v not in picks:
                    picks.append(v)
        for v in picks:
            if (p, v) not in out:
                out.append((p, v))
    return out


def _check_runs(base: SweepBase, spec: SweepSpec, runs: list[dict]) -> None:
    """Step 1 of the module docstring."""
    from ..runner import build_loop

    for index, values in enumerate(runs):
        scenario_for(base, values, index)
    first = runs[0]
    for path, v in _probe_values(spec, runs):
        values = {**first, path: v}
        try:  # built as a point is (its report's verdicts, no modes: what a run reads)
            build_loop(scenario_for(base, values), stability_report="verdicts", modes=False)
        except UnstableDesignError:
            continue
        except ConfigError as exc:
            exc.add_note(f"with the sweep parameter {path} = {v!r}")
            raise


def _default_objective(scn: Scenario) -> str:
    return f"rms.{scn.windows[-1].name}.{scn.signals[0] if scn.signals else 'y'}.max"


def _check_columns(spec: SweepSpec, objective: str, row: dict) -> None:
    if not row.get("certified") or row.get("failure"):
        return
    for fld, name in [("sweep.objective", objective)] + [
            (f"sweep.metrics[{i}]", m) for i, m in enumerate(spec.metrics)]:
        if name not in row:
            near = [k for k in row if k.split(".")[0] == name.split(".")[0]][:6]
            raise ScenarioError(fld, name, f"a column of sweep.csv, e.g. {near or list(row)[:6]}")


def sweep(scenario: Scenario | str | Path, *, out: str | Path | None = None,
          jobs: int | None = None, dask: bool | None = None, scheduler: str | None = None,
          n: int | None = None, keep: str | int | None = None, plots: bool = True,
          progress: Callable[[int, int], None] | None = None,
          report: bool = False) -> SweepResults:
    """Run a scenario's ``[sweep]`` (see the module docstring and :mod:`amblab.sweeps.spec`).

    Parameters
    ----------
    scenario : Scenario, str or Path
        A scenario with a ``[sweep]`` table (a path or TOML text is loaded).
    out : path, optional
        Output directory (``sweep.csv``, ``sweep.h5``, ``summary.json``, figures, ``runs/``
        for resuming, kept runs). None: nothing is written, nothing is resumed.
    jobs : int, optional
        Worker processes (default ``[sweep] jobs``, else the cores; 1: in this process).
    dask : bool, optional
        Run on a local ``distributed.LocalCluster`` of ``jobs`` workers (``[sweep] dask``).
    scheduler : str, optional
        Address ``tcp://HOST:PORT`` of a running Dask scheduler (``[sweep] scheduler``).
    n : int, optional
        Replaces ``[sweep] n`` (random / lhs draws).
    keep : "worst", "all" or int, optional
        Replaces ``[sweep] keep``.
    plots : bool
        Write the figures.
    progress : callable, optional
        ``progress(done_runs, total_runs)`` after each finished run.
    report : bool
        Also write ``report.html`` (:mod:`amblab.report`: the sweep, its worst case,
        distributions and failed runs, its figures) and the kept runs' own reports.

    Returns
    -------
    SweepResults

    Raises
    ------
    ScenarioError
        A bad ``[sweep]`` table or a run whose parameters its fields refuse, before any run.
    """
    scn = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    outdir = None if out is None else check_outdir(out)  # before the runs are checked
    table = dict(scn.raw.get("sweep") or {}) if scn.raw.get("sweep") is not None else None
    if table is not None:
        if n is not None:
            table["n"] = n
        if keep is not None:
            table["keep"] = keep
    spec = sweep_from_dict(table)
    if scn.variants:
        raise ScenarioError("variant", [v.label for v in scn.variants],
                            "no [[variant]] in a scenario with [sweep] (sweep the base run)")
    jobs = jobs if jobs is not None else (spec.jobs or default_jobs())
    dask = spec.dask if dask is None else bool(dask)
    scheduler = scheduler if scheduler is not None else spec.scheduler
    runs = spec.runs()
    cap = os.environ.get(TEST_RUNS_ENV, "").strip()
    if cap.isdigit() and int(cap) > 0:  # the README test runs the documented sweeps short
        runs = runs[:int(cap)]
    base = SweepBase.from_scenario(scn, spec.paths)
    _check_runs(base, spec, runs)
    objective = spec.objective or _default_objective(scn)

    if scheduler is not None:  # an unreachable scheduler: ResourceError before any directory
        check_scheduler(scheduler)
    created = None
    if outdir is not None:
        created = _first_missing(outdir)
        outdir.mkdir(parents=True, exist_ok=True)
    try:
        return _sweep_into(scn, spec, runs, base, objective, outdir, jobs, dask, scheduler,
                           plots, progress, report)
    except BaseException:
        _remove_if_empty(outdir, created)  # a refused or interrupted sweep that wrote no row
        raise


def _first_missing(path: Path) -> Path | None:
    """The outermost directory of ``path`` that does not exist yet (None: it exists)."""
    missing = None
    while not path.exists():
        missing, path = path, path.parent
    return missing


def _remove_if_empty(outdir: Path | None, created: Path | None) -> None:
    """Remove the directories this sweep created, if nothing but empty folders is in them."""
    if outdir is None or created is None or not outdir.is_dir():
        return
    if any(p.is_file() for p in outdir.rglob("*")):
        return
    shutil.rmtree(created, ignore_errors=True)


def _sweep_into(scn, spec, runs, base, objective, outdir, jobs, dask, scheduler, plots,
                progress, report: bool = False) -> SweepResults:
    store = RunStore(outdir) if outdir is not None else None
    stored = store.load() if store is not None else {}
    keep_all = spec.keep == "all"
    rows: dict[int, dict] = {}
    tasks = []
    for index, values in enumerate(runs):
        key = base.run_key(values)
        old = stored.get(key)
        if old is not None and (not keep_all or not old.get("certified") or old.get("failure")
                                or store.results_path(key).exists()):
            rows[index] = {**old, "run": index}
        else:
            tasks.append((index, values))
    n_reused = len(rows)
    kept: dict[int, Results] = {}
    t0 = time.perf_counter()
    complete = False
    try:
        if progress is not None:
            progress(len(rows), len(runs))
        if tasks and (jobs > 1 or dask or scheduler):
            _warm_kernel(base, tasks[0][1])
        for row, res in execute(base, tasks, jobs=jobs, dask=dask, scheduler=scheduler,
                                keep=keep_all):
            _check_columns(spec, objective, row)
            rows[row["run"]] = row
            if res is not None:
                kept[row["run"]] = res
            if store is not None:
                if res is not None:
                    _write_h5_atomic(res, store.results_path(row["key"]))
                store.save(row)
            if progress is not None:
                progress(len(rows), len(runs))
        complete = True
    finally:
        table_rows = [rows[i] for i in sorted(rows)]
        columns = columns_of(table_rows, spec.paths)
        extra = {"scenario": scn.name, "mode": spec.mode, "paths": spec.paths,
                 "n_planned": len(runs), "n_computed": len(rows) - n_reused,
                 "n_reused": n_reused, "wall_s": time.perf_counter() - t0,
                 "executor": ("dask " + (scheduler or "LocalCluster")) if (dask or scheduler)
                 else ("pool" if jobs > 1 and len(tasks) > 1 else "serial"),
                 "jobs": jobs}
        summary = summarize(table_rows, spec.paths, objective, complete=complete, extra=extra)
        files: dict[str, Path] = {}
        if outdir is not None and table_rows:
            files["sweep.csv"] = write_csv(outdir / "sweep.csv", table_rows, columns)
            files["sweep.h5"] = write_h5(outdir / "sweep.h5", table_rows, columns, summary)
            if not complete:  # interrupted: the partial summary the module docstring promises
                summary["files"] = sorted(files) + ["summary.json"]
                write_text(outdir / "summary.json",
                           json.dumps(summary, indent=2) + "\n")
    result = SweepResults(table_rows, columns, summary, spec, kept=kept,
                          n_computed=len(rows) - n_reused, n_reused=n_reused, files=files)
    _keep(result, base, runs, objective, outdir, plots, report)
    if outdir is not None:
        if plots and table_rows:
            from .figures import sweep_figures

            for p in sweep_figures(result, outdir, objective):
                files[p.name] = p
        result.summary["files"] = sorted(files) + ["summary.json"] + (
            ["report.html"] if report else [])
        files["summary.json"] = write_text(outdir / "summary.json",
                                           json.dumps(result.summary, indent=2) + "\n")
        if report:
            from ..report import write_report

            files["report.html"] = write_report(outdir, summary=result.summary)
    return result


def _warm_kernel(base: SweepBase, values: dict) -> None:
    """Compile (or load from numba's disk cache) the kernel here once, so that the workers
    all load it instead of compiling it side by side."""
    from ..runner import build_loop
    from ..sim import simulate

    try:  # the program only (no stability report unless max_zone asks, no modes)
        loop = build_loop(scenario_for(base, values), stability_report=False, modes=False)
    except UnstableDesignError:
        return
    simulate(loop.program, 2, exo={k: v[:2] for k, v in loop.exo.items()},
             speed_hz=loop.speed_hz[:2], theta_rad=loop.theta_rad[:2])


def _write_h5_atomic(res: Results, path: Path) -> None:
    import os

    tmp = path.with_name(f".{path.name}.tmp")
    res.to_hdf5(tmp)
    os.replace(tmp, path)


def _keep(result: SweepResults, base: SweepBase, runs: list[dict], objective: str,
          outdir: Path | None, plots: bool, report: bool = False) -> None:
    """Run again the runs whose time series are kept and write them (see the module doc)."""
    from ..results.io import write_results

    keep = result.spec.keep
    if keep == "all":  # runs of an earlier, interrupted sweep: from their files
        for r in result.rows:
            if r["run"] in result.kept or not r.get("certified") or r.get("failure"):
                continue
            h5 = None if outdir is None else RunStore(outdir).results_path(r["key"])
            result.kept[r["run"]] = (Results.from_hdf5(h5) if h5 is not None and h5.exists()
                                     else run_point(base, r["run"], runs[r["run"]], keep=True)[1])
        return
    ranked = rank(result.rows, objective)
    chosen = ranked[:1] if keep == "worst" else ranked[:int(keep)]
    for r in chosen:
        i = r["run"]
        _row, res = run_point(base, i, runs[i], keep=True)
        if res is None:
            continue
        result.kept[i] = res
        if outdir is not None:
            sub = outdir / ("worst" if keep == "worst" else f"kept/run{i}")
            for name, p in write_results(res, sub, plots=plots, report=report).items():
                result.files[f"{sub.relative_to(outdir)}/{name}"] = p

"""``amblab sweep``: run a scenario's ``[sweep]`` and write ``sweep.csv``, ``sweep.h5``,
``summary.json`` and figures (:func:`amblab.sweep`)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..errors import ConfigError
from ._common import (
    EXIT_OK,
    error,
    examples_dir,
    exit_code,
    interrupt_name,
    sigterm_as_interrupt,
)

__all__ = ["add_parsers"]


def add_parsers(sub: argparse._SubParsersAction) -> None:
    """Register ``sweep``."""
    p = sub.add_parser(
        "sweep",
        help="run a scenario's [sweep] (grid or Monte Carlo) on a process pool or Dask",
        description="Run every run of a scenario's [sweep] table and write sweep.csv (one row "
                    "per run, one column per parameter path), sweep.h5, summary.json and "
                    "figures. Re-running the same sweep into the same directory skips the "
                    "runs already finished (also after Ctrl-C).",
    )
    p.add_argument("scenario", nargs="?", metavar="SCENARIO.toml", help="scenario file")
    p.add_argument("--example", metavar="NAME", help="sweep a built-in example instead")
    p.add_argument("--out", metavar="DIR",
                   help="output directory (default: out/<scenario or example name>-sweep)")
    p.add_argument("--jobs", type=int, metavar="N",
                   help="worker processes (default [sweep] jobs, else the cores; 1: here)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="run on this Dask scheduler (pip install 'amblab[dask]')")
    p.add_argument("--dask", action="store_true",
                   help="run on a local Dask cluster of --jobs workers")
    p.add_argument("--n", type=int, metavar="N", help="draws of a random / lhs sweep")
    p.add_argument("--keep", metavar="worst|all|N",
                   help="runs whose time series are written (default [sweep] keep)")
    p.add_argument("--quiet", action="store_true", help="no progress bar and no table")
    p.add_argument("--no-plots", action="store_true", help="do not write the PNG figures")
    p.add_argument("--no-report", action="store_true",
                   help="do not write report.html (the sweep's HTML report)")
    p.set_defaults(func=_cmd_sweep)


def _keep(value: str | None):
    if value is None or value in ("worst", "all"):
        return value
    try:
        return int(value)
    except ValueError:
        raise ConfigError("--keep", value, '"worst", "all" or a number of runs') from None


def _cmd_sweep(args: argparse.Namespace) -> int:
    from ..scenario import example_text, load_scenario
    from ..sweeps import sweep

    if (args.scenario is None) == (args.example is None):
        given = "both" if args.scenario else "neither"
        raise ConfigError("amblab sweep", given, "either a SCENARIO.toml path or --example NAME")
    if args.example is not None:
        scenario = load_scenario(example_text(args.example), base_dir=examples_dir())
        default_out = Path("out") / f"{args.example}-sweep"
    else:
        path = Path(args.scenario)
        scenario = load_scenario(path)
        default_out = Path("out") / f"{path.stem}-sweep"
    out = Path(args.out) if args.out else default_out
    progress = None
    if not args.quiet:
        from .progress import Progress

        progress = Progress(0, f"{scenario.name} sweep", sys.stderr, unit="runs")
    try:
        with sigterm_as_interrupt():
            res = sweep(scenario, out=out, jobs=args.jobs, dask=args.dask or None,
                        scheduler=args.scheduler, n=args.n, keep=_keep(args.keep),
                        plots=not args.no_plots, progress=progress,
                        report=not args.no_report)
    except KeyboardInterrupt as exc:  # Ctrl-C or SIGTERM: the finished runs are kept
        if progress is not None:
            progress.close()
        if not (out / "runs").is_dir():  # interrupted before any run finished
            error(f"{interrupt_name(exc)}: no results were written", prefix="amblab: ")
        else:
            error(f"{interrupt_name(exc)}: the finished runs are kept in {out / 'runs'}, the "
                  f"partial table in {out / 'sweep.csv'} and {out / 'summary.json'} "
                  "(complete = false); run the same command again to resume",
                  prefix="amblab: ")
        return exit_code(exc)
    finally:
        if progress is not None:
            progress.close()
    if not args.quiet:
        s = res.summary
        print(f"sweep results in {out}: {', '.join(sorted(res.files))}")
        print(f"runs: {s['n_runs']} ({s['n_reused']} from an earlier sweep), certified "
              f"{s['n_certified']} ({100 * (s['fraction_certified'] or 0):.1f} %), "
              f"failed {s['n_failed']}")
        w = s.get("worst")
        if w:
            params = ", ".join(f"{p} = {w[p]!r}" for p in s["paths"])
            print(f"worst ({s['objective']}): {w['value']:.6g} in run {w['run']}: {params}")
        m = s.get("metrics", {}).get(s["objective"])
        if m:
            print(f"{s['objective']}: p5 {m['p5']:.6g}, median {m['p50']:.6g}, "
                  f"p95 {m['p95']:.6g}")
        if s.get("onset"):  # [sweep.onset]: the answer of the sweep
            print(f"onset: {s['onset']['statement']}")
    return EXIT_OK

"""Command line: ``amblab run``, ``amblab examples``, ``amblab example``.

::

    amblab examples                              # list the built-in scenarios
    amblab example mbc500-lqgi > my.toml         # print one, to copy and edit
    amblab run my.toml --out out/my              # run a scenario file
    amblab run --example mbc500-lqgi --out out/demo

``run`` shows a progress bar on stderr for runs longer than a second, writes ``results.h5``,
``summary.json`` and PNG figures into the output directory atomically (nothing is left there
if the run fails or is interrupted) and prints where they went and a short table: per
analysis window, signal and channel, the RMS and the amplitude of the first harmonic order.

Exit codes: 0 success, 1 operating-system error (e.g. a directory that cannot be written),
2 invalid input (usage, scenario, design; reported as one line ``amblab: error: ...``),
130 interrupted (Ctrl-C).
"""

from __future__ import annotations

import argparse
import os
import sys
import tomllib
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from . import __version__
from .errors import AmblabError, ConfigError

__all__ = ["main", "build_parser", "format_summary_table"]

EXIT_OK = 0
EXIT_OS_ERROR = 1
EXIT_INPUT_ERROR = 2
EXIT_INTERRUPTED = 130


def build_parser() -> argparse.ArgumentParser:
    """The ``amblab`` argument parser (sub-commands ``run``, ``examples``, ``example``)."""
    parser = argparse.ArgumentParser(
        prog="amblab",
        description="Active magnetic bearing rotor systems: run scenarios, list examples.",
        epilog="Start with 'amblab examples', then 'amblab example NAME > my.toml'.",
    )
    parser.add_argument("--version", action="version", version=f"amblab {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True

    run = sub.add_parser(
        "run",
        help="run a scenario and write results.h5, summary.json and figures",
        description="Run a scenario (a TOML file or a built-in example) and write the results.",
    )
    run.add_argument("scenario", nargs="?", metavar="SCENARIO.toml", help="scenario file")
    run.add_argument("--example", metavar="NAME", help="run a built-in example instead")
    run.add_argument(
        "--out",
        metavar="DIR",
        help="output directory (default: out/<scenario file name or example name>)",
    )
    run.add_argument("--quiet", action="store_true", help="no progress bar and no table")
    run.add_argument("--no-plots", action="store_true", help="do not write the PNG figures")
    run.set_defaults(func=_cmd_run)

    examples = sub.add_parser(
        "examples", help="list the built-in example scenarios", description="List examples."
    )
    examples.set_defaults(func=_cmd_examples)

    example = sub.add_parser(
        "example",
        help="print a built-in example scenario (TOML) to copy and edit",
        description="Print the TOML text of a built-in example to stdout.",
    )
    example.add_argument("name", metavar="NAME", help="example name (see 'amblab examples')")
    example.set_defaults(func=_cmd_example)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line and return the exit code (does not call ``sys.exit``).

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name (default ``sys.argv[1:]``).

    Returns
    -------
    int
        0 success, 1 operating-system error, 2 invalid input, 130 interrupted.
    """
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version and usage errors (argparse exits)
        return exc.code if isinstance(exc.code, int) else EXIT_INPUT_ERROR
    try:
        return args.func(args)
    except AmblabError as exc:
        _error(str(exc))
        return EXIT_INPUT_ERROR
    except KeyboardInterrupt:
        _error("interrupted: no results were written", prefix="amblab: ")
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # e.g. 'amblab example NAME | head'
        _silence_stdout()
        return EXIT_OK
    except OSError as exc:
        _error(str(exc))
        return EXIT_OS_ERROR


# ---------------------------------------------------------------------------------- commands
def _cmd_examples(args: argparse.Namespace) -> int:
    from .scenario import example_names, example_text

    names = example_names()
    if not names:
        print("no built-in examples are installed", file=sys.stderr)
        return EXIT_OK
    width = max(len(n) for n in names)
    for name in names:
        print(f"{name:<{width}}  {_description(example_text(name))}")
    return EXIT_OK


def _cmd_example(args: argparse.Namespace) -> int:
    from .scenario import example_text

    text = example_text(args.name)
    sys.stdout.write(text if text.endswith("\n") else text + "\n")
    sys.stdout.flush()
    return EXIT_OK


def _cmd_run(args: argparse.Namespace) -> int:
    from .results import write_results
    from .runner import run
    from .scenario import example_text, load_scenario

    if (args.scenario is None) == (args.example is None):
        given = "both" if args.scenario else "neither"
        raise ConfigError("amblab run", given, "either a SCENARIO.toml path or --example NAME")
    if args.example is not None:
        scenario = load_scenario(example_text(args.example), base_dir=_examples_dir())
        default_out = Path("out") / args.example
    else:
        path = Path(args.scenario)
        scenario = load_scenario(path)
        default_out = Path("out") / path.stem
    out = Path(args.out) if args.out else default_out
    name = getattr(scenario, "name", "") or "scenario"
    n_steps = getattr(scenario, "n_steps", None)
    if n_steps is not None:  # the base run and its variants
        n_steps += sum(v.n_steps for v in getattr(scenario, "variants", []))
    dt_s = getattr(scenario, "dt_s", None)
    if not args.quiet:
        duration = getattr(scenario, "duration_s", None)
        if duration is not None and dt_s is not None:
            nvar = len(getattr(scenario, "variants", []))
            more = f" (+ {nvar} variant run{'s' if nvar > 1 else ''})" if nvar else ""
            print(f"amblab: running '{name}': {duration:g} s at dt = {dt_s:g} s{more}",
                  file=sys.stderr)
    progress = None
    if not args.quiet:
        from .progress import Progress

        scale = float(dt_s) if isinstance(dt_s, int | float) and dt_s > 0 else 1.0
        unit = "s" if scale != 1.0 else "steps"  # simulated time [s]
        progress = Progress(n_steps or 0, name, sys.stderr, scale=scale, unit=unit)
    try:
        results = run(scenario, progress=progress)
    finally:
        if progress is not None:
            progress.close()
    if not args.quiet:
        print(f"amblab: writing results to {out}", file=sys.stderr)
    files = write_results(results, out, plots=not args.no_plots)
    if not args.quiet:
        folder = next(iter(files.values())).parent if files else out
        print(f"results in {folder}{os.sep}: {', '.join(files)}")
        print()
        summary = results.summary()
        print(format_summary_table(summary))
        comparison = summary.get("tables", {}).get("comparison")
        if comparison:
            print()
            print(format_comparison_table(comparison))
    return EXIT_OK


# ----------------------------------------------------------------------------------- helpers
def format_summary_table(summary: dict[str, Any]) -> str:
    """A short text table of a summary: per window, signal and channel, RMS and first harmonic.

    Parameters
    ----------
    summary : dict
        :meth:`amblab.results.Results.summary` output.

    Returns
    -------
    str
        Aligned columns ``window, signal, channel, RMS, <n>x amplitude``; the amplitude is
        shown with an SI prefix and in dB re 1 unit; ``-`` where harmonics are undefined.

    Examples
    --------
    >>> s = {"orders": [1.0], "windows": [{"name": "all", "signals": {"y": {"XT": {
    ...     "rms": 1.414e-6, "unit": "m", "harmonics": {"1": {"amplitude": 2e-6,
    ...     "db": -113.98, "db_ref": "1 m"}}}}}}]}
    >>> print(format_summary_table(s))
    window  signal  channel  RMS       1x amplitude
    all     y       XT       1.414 µm  2 µm (-114.0 dB re 1 m)
    """
    orders = summary.get("orders") or [1.0]
    key = "1" if 1.0 in [float(o) for o in orders] else f"{float(orders[0]):g}"
    rows = [["window", "signal", "channel", "RMS", f"{key}x amplitude"]]
    for w in summary.get("windows", []):
        for sig, chans in w.get("signals", {}).items():
            for ch, item in chans.items():
                unit = item.get("unit", "")
                h = (item.get("harmonics") or {}).get(key)
                if h is None:
                    amp = "-"
                else:
                    amp = f"{_eng(h['amplitude'], unit)} ({h['db']:.1f} dB re {h['db_ref']})"
                rows.append([w.get("name", ""), sig, ch, _eng(item["rms"], unit), amp])
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = ["  ".join(c.ljust(wd) for c, wd in zip(r, widths, strict=True)).rstrip() for r in rows]
    return "\n".join(lines)


def format_comparison_table(table: dict[str, Any]) -> str:
    """The runs of a scenario side by side: RMS per channel, one row per run.

    Parameters
    ----------
    table : dict
        ``summary["tables"]["comparison"]`` (:func:`amblab.compare.comparison_table`).

    Returns
    -------
    str
        One block per window and signal: ``run`` then one RMS column per channel.

    Examples
    --------
    >>> t = {"runs": ["base", "off"], "units": {"y": {"XT": "m"}},
    ...      "rms": {"steady": {"y": {"base": {"XT": 1e-7}, "off": {"XT": 2e-6}}}}}
    >>> print(format_comparison_table(t))
    RMS of y, window 'steady'
    run   XT
    base  100 nm
    off   2 µm
    """
    blocks = []
    for wname, sigs in table.get("rms", {}).items():
        for sig, runs in sigs.items():
            units = table.get("units", {}).get(sig, {})
            chans = list(units)
            rows = [["run", *chans]]
            for run_name in table.get("runs", []):
                vals = runs.get(run_name)
                rows.append([run_name, *(("-" if vals is None else _eng(vals[c], units[c]))
                                         for c in chans)])
            widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
            lines = [f"RMS of {sig}, window '{wname}'"]
            lines += ["  ".join(c.ljust(wd) for c, wd in zip(r, widths, strict=True)).rstrip()
                      for r in rows]
            blocks.append("\n".join(lines))
    return "\n\n".join(blocks)


def _eng(value: float, unit: str) -> str:
    """``value`` with an SI prefix and 4 significant digits, e.g. ``12.35 µm``."""
    from .plots import si_scale

    factor, shown = si_scale(abs(value), unit)
    text = f"{value * factor:.4g}"
    return f"{text} {shown}" if shown else text


def _description(text: str) -> str:
    try:
        meta = tomllib.loads(text).get("meta", {})
    except tomllib.TOMLDecodeError as exc:
        return f"(invalid TOML: {exc})"
    desc = meta.get("description", "") if isinstance(meta, dict) else ""
    return " ".join(str(desc).split())  # one line


def _examples_dir() -> Path | None:
    """Directory of the built-in examples on disk (for relative paths), if it is one."""
    from importlib import resources

    folder = resources.files("amblab") / "examples"
    return folder if isinstance(folder, Path) else None


def _error(message: str, prefix: str = "amblab: error: ") -> None:
    line = " ".join(message.split())  # one line, whatever the message holds
    print(f"{prefix}{line}", file=sys.stderr)


def _silence_stdout() -> None:
    # Python flushes stdout at exit; point it at devnull so a closed pipe raises no more
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass


if __name__ == "__main__":  # python -m amblab.cli
    sys.exit(main())

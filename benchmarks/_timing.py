"""Timing helpers shared by the benchmark scripts (run as ``python benchmarks/<name>.py``).

Every script takes ``--json`` (one JSON object instead of the table) and ``--baseline-src DIR``
(another amblab source tree, e.g. an export of main: its engine is timed in this same run, in a
subprocess with ``PYTHONPATH=DIR/src``, interleaved with this tree's, as the baseline "today").
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

__all__ = ["best_of", "add_common_args", "baseline_ms", "interleaved", "report", "CLOCK",
           "use_clock"]

#: the clock of :func:`best_of`: wall time, or with ``--cpu-time`` the process's CPU time (on a
#: machine shared with other jobs a run is often preempted; its CPU time is not inflated)
CLOCK = {"fn": time.perf_counter, "name": "wall"}


def best_of(fn: Callable[[], object], repeats: int) -> float:
    """Best time [s] of ``repeats`` calls of ``fn`` (the least disturbed by other load)."""
    clock = CLOCK["fn"]
    best = np.inf
    for _ in range(repeats):
        t0 = clock()
        fn()
        best = min(best, clock() - t0)
    return best


def add_common_args(ap: argparse.ArgumentParser) -> None:
    """``--json``, ``--baseline-src DIR`` and the internal ``--engine-only``."""
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--baseline-src", metavar="DIR",
                    help="another amblab source tree (e.g. main exported with git archive): "
                         "its engine is timed in this run as the baseline")
    ap.add_argument("--cpu-time", action="store_true",
                    help="time by CPU time of the process instead of wall time (the C "
                         "baselines too)")
    ap.add_argument("--engine-only", action="store_true", help=argparse.SUPPRESS)


def baseline_ms(script: str, src: str, argv: list[str]) -> dict:
    """Run ``script --engine-only --json`` with another source tree; its JSON object."""
    env = dict(os.environ, PYTHONPATH=str(Path(src) / "src"))
    if CLOCK["name"] == "cpu":
        argv = [*argv, "--cpu-time"]
    res = subprocess.run([sys.executable, script, *argv, "--engine-only", "--json"], env=env,
                         capture_output=True, text=True, check=False)
    if res.returncode != 0:
        raise RuntimeError(f"baseline run failed:\n{res.stderr[-3000:]}")
    return json.loads(res.stdout.strip().splitlines()[-1])


def interleaved(own: Callable[[], float], other: Callable[[], float],
                rounds: int = 2) -> tuple[float, float]:
    """Best of ``own()`` and ``other()`` measured alternately (``rounds`` times each)."""
    a, b = np.inf, np.inf
    for _ in range(rounds):
        a = min(a, own())
        b = min(b, other())
    return a, b


def use_clock(args: argparse.Namespace) -> None:
    """Select the clock of :func:`best_of` from ``--cpu-time``."""
    if getattr(args, "cpu_time", False):
        CLOCK.update(fn=time.process_time, name="cpu")


def report(args: argparse.Namespace, obj: dict, lines: list[str]) -> None:
    """The table (``lines``) or, with ``--json``, the JSON object (with the clock used)."""
    obj.setdefault("clock", CLOCK["name"])
    if getattr(args, "json", False):
        print(json.dumps(obj))
    else:
        print("\n".join(lines))

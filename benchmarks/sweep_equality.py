"""Before/after check: a sweep's table in this tree equals, number for number, another tree's.

The rows of ``sweep.csv`` (every column but the four wall times ``t_*_s``) of a few runs of
each shipped sweep example and of the Monte Carlo benchmark's scenario
(``benchmarks/sweep.py``), computed by :func:`amblab.sweeps.point.run_point` in this tree and,
in a subprocess, in ``--baseline-src DIR`` (main exported with ``git archive``), compared
exactly (``==``, NaN equal to NaN, strings equal). Cases:

* ``benchmark``: the benchmark's scenario (actuator gains, 1x unbalance, noise seed), its first
  ``--runs`` draws;
* ``benchmark-wide``: the same scenario with the actuator gains drawn over [0.05, 3]: runs
  refused by the certification or by the design checks (their ``failure`` text compared too);
* ``benchmark-zone``: ``benchmark-wide`` with ``[checks] max_zone = "B"`` (runs refused by
  the stability report's zone, C or D, besides those the certificate refuses);
* ``kang-tsao-robustness``: its first ``--runs`` draws;
* ``xu-2017-amplifier-grid``: the corners of its 5 x 5 grid (4 runs of 2 s).

Run: ``python benchmarks/sweep_equality.py --baseline-src DIR [--runs 8] [--cases ...]``
(exit status 1 when a number differs); ``--dump FILE`` writes this tree's rows as JSON,
``--against FILE`` compares with such a file instead of running the baseline.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import amblab
from amblab.scenario import example_text, load_scenario
from amblab.sweeps.point import TIME_COLUMNS, SweepBase, run_point

sys.path.insert(0, str(Path(__file__).resolve().parent))
import sweep as bench  # noqa: E402  (the benchmark's scenario)

CASES = ("benchmark", "benchmark-wide", "benchmark-zone", "kang-tsao-robustness",
         "xu-2017-amplifier-grid")


def case_text(name: str, runs: int) -> str:
    """The scenario text of a case (see the module docstring)."""
    if name == "benchmark":
        return bench.scenario_text(runs)
    if name == "benchmark-wide":
        return bench.scenario_text(runs).replace("uniform = [0.9, 1.1]", "uniform = [0.05, 3.0]")
    if name == "benchmark-zone":
        return case_text("benchmark-wide", runs).replace(
            "[sweep]", '[checks]\nmax_zone = "B"\n\n[sweep]', 1)
    return example_text(name)


def _picked(name: str, runs: list[dict], count: int) -> list[int]:
    if name == "xu-2017-amplifier-grid":
        return sorted({0, 4, len(runs) - 5, len(runs) - 1})
    return list(range(min(count, len(runs))))


def rows_of(name: str, count: int) -> list[dict]:
    """The rows (time columns dropped) of the case's picked runs, in this tree."""
    scn = load_scenario(case_text(name, max(count, 2)))
    runs = amblab.sweeps.sweep_from_dict(scn.raw["sweep"]).runs()
    base = SweepBase.from_scenario(scn, list(runs[0]))
    out = []
    for i in _picked(name, runs, count):
        row, _ = run_point(base, i, runs[i])
        out.append({k: v for k, v in row.items() if k not in TIME_COLUMNS})
    return out


def _encode(v):
    if isinstance(v, float) and not math.isfinite(v):
        return {"float": repr(v)}
    if hasattr(v, "item"):
        return _encode(v.item())
    return v


def _decode(v):
    return float(v["float"]) if isinstance(v, dict) and "float" in v else v


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    return a == b


def compare(mine: dict, theirs: dict) -> tuple[int, int, list[str]]:
    """(numbers compared, numbers that differ, the first differences described)."""
    n = bad = 0
    notes: list[str] = []
    for case, rows in mine.items():
        other = theirs.get(case, [])
        if len(rows) != len(other):
            notes.append(f"{case}: {len(rows)} rows against {len(other)}")
            bad += 1
            continue
        for r, o in zip(rows, other, strict=True):
            for k in sorted(set(r) | set(o)):
                n += 1
                a, b = _decode(r.get(k, "<missing>")), _decode(o.get(k, "<missing>"))
                if not _same(a, b):
                    bad += 1
                    if len(notes) < 20:
                        notes.append(f"{case} run {r.get('run')}: {k} = {a!r} against {b!r}")
    return n, bad, notes


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=8)
    ap.add_argument("--cases", nargs="*", default=list(CASES), choices=CASES)
    ap.add_argument("--baseline-src", metavar="DIR")
    ap.add_argument("--dump", metavar="FILE")
    ap.add_argument("--against", metavar="FILE",
                    help="compare with the rows an earlier --dump wrote (no baseline run)")
    args = ap.parse_args()
    t0 = time.process_time()
    mine = {c: [{k: _encode(v) for k, v in r.items()} for r in rows_of(c, args.runs)]
            for c in args.cases}
    cpu = time.process_time() - t0
    if args.dump:
        Path(args.dump).write_text(json.dumps({"rows": mine, "cpu_s": cpu}))
    if args.against:
        theirs = json.loads(Path(args.against).read_text())
    elif args.baseline_src:
        dump = Path(args.dump or "sweep_equality_mine.json").with_suffix(".baseline.json")
        env = dict(os.environ, PYTHONPATH=str(Path(args.baseline_src) / "src"),
                   OPENBLAS_NUM_THREADS="1")
        r = subprocess.run([sys.executable, __file__, "--runs", str(args.runs), "--cases",
                            *args.cases, "--dump", str(dump)], env=env, check=False)
        if r.returncode:
            sys.exit(f"the baseline tree failed (status {r.returncode})")
        theirs = json.loads(dump.read_text())
    else:
        print(json.dumps({"cases": {c: len(r) for c, r in mine.items()}, "cpu_s": cpu}))
        return
    n, bad, notes = compare(mine, theirs["rows"])
    print(json.dumps({"numbers": n, "differ": bad, "cpu_s": cpu,
                      "baseline_cpu_s": theirs["cpu_s"],
                      "failures": {c: sum(1 for x in rows if x.get("failure"))
                                   for c, rows in mine.items()},
                      "first_differences": notes}))
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()

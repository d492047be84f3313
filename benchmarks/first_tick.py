"""Benchmark: from ``amblab.run`` to the first tick of the simulation, phase by phase.

For every shipped example (or ``--examples``), a fresh process with an empty compile cache
(``AMBLAB_CACHE_DIR`` and ``NUMBA_CACHE_DIR`` a new empty folder: every loop structure is new)
imports amblab (not counted), then calls ``amblab.run(example)``; the simulation stops after
its first tick. What each step of the path costs, measured around the runner's own functions
(``amblab.runner.pipeline``):

* ``design``: the stabilizer designs (``_design_stabilizer``) and the plug-ins' designs
  (``_add_plugins``), every run (base and variants);
* ``report``: the stability report of the loop as implemented (``_stability_report``);
* ``modes``: the closed-loop modes over speed (``loop_modes``);
* ``build``: the rest of ``build_loop`` (inputs, the program);
* ``cost``: the cost estimate (``_checked_cost``: it times the engine on the built loops);
* ``certify``: the certification (``_certify_loop``, every run) before any simulation;
* ``first_tick``: ``record_run`` up to the end of the first tick (the engine of the run's
  program compiled or loaded);
* ``other``: the rest (scenario load, tables check);
* ``compile``: of all the above, the C compiler's time (``c_engine._compile``) and numba's
  (``Dispatcher._compile_for_args``), wherever it happened;
* ``total``: ``amblab.run`` to the end of the first tick (target, issue 24: at most 3 s).

Wall time, or with ``--cpu-time`` CPU time (the process and its C compiler). ``--baseline-src
DIR`` measures the same in another tree (e.g. ``git archive`` of main) in this run, after this
tree. Run::

    python benchmarks/first_tick.py [--examples xu-2017 okada-ramp] [--baseline-src DIR]
                                    [--cpu-time] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from _timing import CLOCK, report, use_clock

HERE = Path(__file__).resolve().parent
SRC = HERE.parent / "src"

#: one process: amblab.run(example) to its first tick, one JSON line of seconds per phase
_PROBE = r"""
import json, resource, sys, time
def cpu():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time() + r.ru_utime + r.ru_stime
clock = cpu if sys.argv[2] == "cpu" else time.perf_counter
import amblab
import amblab.runner.pipeline as P
import importlib
S = importlib.import_module("amblab.sim.simulate")
CE = importlib.import_module("amblab.sim.c_engine")
from amblab.scenario import example_text
import numba.core.dispatcher as ND

acc = {}
stack = []
def timed(name, fn):
    def wrapper(*a, **k):
        t0 = clock()
        stack.append(name)
        try:
            return fn(*a, **k)
        finally:
            stack.pop()
            acc[name] = acc.get(name, 0.0) + clock() - t0
    return wrapper

class FirstTick(Exception):
    pass

for name, attr in [("design", "_design_stabilizer"), ("design", "_add_plugins"),
                   ("report", "_stability_report"), ("modes", "loop_modes"),
                   ("build_all", "build_loop"), ("cost", "_checked_cost"),
                   ("certify", "_certify_loop"), ("first_tick", "record_run")]:
    setattr(P, attr, timed(name, getattr(P, attr)))
CE._compile = timed("compile_c", CE._compile)
ND._DispatcherBase._compile_for_args = timed("compile_numba",
                                             ND._DispatcherBase._compile_for_args)
drive = S._drive
def first(prog, n_steps, *a, **k):
    if "first_tick" in stack:
        end = drive(prog, 1, *a, **k)
        raise FirstTick(end)
    return drive(prog, n_steps, *a, **k)
S._drive = first
text = example_text(sys.argv[1])
t0 = clock()
try:
    amblab.run(text)
    stopped = False
except FirstTick:
    stopped = True
total = clock() - t0
acc.setdefault("first_tick", 0.0)
ph = {"total": total, "stopped_at_first_tick": stopped}
ph["design"] = acc.get("design", 0.0)
ph["report"] = acc.get("report", 0.0)
ph["modes"] = acc.get("modes", 0.0)
ph["build"] = acc.get("build_all", 0.0) - ph["design"] - ph["report"] - ph["modes"]
for k in ("cost", "certify", "first_tick"):
    ph[k] = acc.get(k, 0.0)
ph["other"] = total - acc.get("build_all", 0.0) - ph["cost"] - ph["certify"] - ph["first_tick"]
ph["compile_c"] = acc.get("compile_c", 0.0)
ph["compile_numba"] = acc.get("compile_numba", 0.0)
print(json.dumps(ph))
"""

PHASES = ("design", "report", "modes", "build", "cost", "certify", "first_tick", "other",
          "compile_c", "compile_numba", "total")


def _examples(src: Path) -> list[str]:
    out = subprocess.run([sys.executable, "-c", "from amblab.scenario import example_names; "
                          "print('\\n'.join(example_names()))"],
                         env=dict(os.environ, PYTHONPATH=str(src)), check=True,
                         capture_output=True, text=True)
    return out.stdout.split()


def _probe(src: Path, name: str) -> dict:
    with tempfile.TemporaryDirectory(prefix="amblab-ft-") as cache:
        env = dict(os.environ, PYTHONPATH=str(src), AMBLAB_CACHE_DIR=cache,
                   NUMBA_CACHE_DIR=str(Path(cache) / "numba"), OPENBLAS_NUM_THREADS="1")
        res = subprocess.run([sys.executable, "-c", _PROBE, name, CLOCK["name"]], env=env,
                             capture_output=True, text=True, check=False, cwd=cache)
    if res.returncode != 0:
        return {"error": res.stderr.strip().splitlines()[-1] if res.stderr else "failed"}
    return json.loads(res.stdout.strip().splitlines()[-1])


def _lines(tag: str, table: dict) -> list[str]:
    out = [f"{tag} ({CLOCK['name']} time, s, empty cache): amblab.run to the first tick",
           f"  {'example':<24}" + "".join(f"{k:>11}" for k in PHASES)]
    for name, ph in table.items():
        if "error" in ph:
            out.append(f"  {name:<24} error: {ph['error']}")
            continue
        out.append(f"  {name:<24}" + "".join(f"{ph[k]:>11.3f}" for k in PHASES))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--examples", nargs="*", help="examples (default: every shipped one)")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--baseline-src", metavar="DIR",
                    help="another amblab source tree (e.g. main exported with git archive), "
                         "measured in this run after this tree")
    ap.add_argument("--cpu-time", action="store_true",
                    help="CPU time (the process and its C compiler) instead of wall time")
    args = ap.parse_args()
    use_clock(args)
    names = args.examples or _examples(SRC)
    obj: dict = {"clock": CLOCK["name"], "load_avg_1min": os.getloadavg()[0]}
    trees = [("this", SRC)]
    if args.baseline_src:
        trees.append(("baseline", Path(args.baseline_src) / "src"))
    lines = []
    for tag, src in trees:
        obj[tag] = {name: _probe(src, name) for name in names}
        lines += _lines(tag, obj[tag])
        ok = [ph["total"] for ph in obj[tag].values() if "total" in ph]
        obj[f"{tag}_max_total_s"] = max(ok) if ok else None
        lines.append(f"  slowest: {obj[f'{tag}_max_total_s']} s (target 3 s)")
    obj["load_avg_1min_end"] = os.getloadavg()[0]
    report(args, obj, lines)


if __name__ == "__main__":
    main()

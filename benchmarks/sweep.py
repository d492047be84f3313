"""Benchmark: a 1000-run Monte Carlo of a 1 s four-axis three-peak ZPEC loop, varying the truth.

The scenario is ``kang-tsao-2016-constant``'s "3-peak ZPEC" run (MBC500, LQGi, plug-in
resonators at 1x/2x/3x of 200 Hz switched on at 0.2 s, 1 s at 10 kHz) with, per draw, the
actuator gain of each axis uniform in [0.9, 1.1], the 1x unbalance amplitude uniform in
[0.01, 0.03] V and the sensor-noise seed: only the truth varies, so every draw reuses one
design. Measured in this one run:

* ``amblab.run`` one run after another with an empty design cache (every run designs its
  LQGi and resonators, as before design-once), on ``--baseline`` runs, extrapolated to
  ``--runs``; its cost split build / certify / simulate / analyse, and the certification as
  on main before this issue (the dense eigenvalue solve of the 110-state one-step matrix);
* ``amblab.sweep`` on a process pool of ``--jobs`` workers, and on a local Dask cluster of
  ``--jobs`` single-threaded workers: the wall time of all ``--runs`` draws, and the mean
  per-run cost split from the rows.

Target (issue 24): 1000 runs under 40 s on 2 cores, each run's build, certify and analyse
below its simulation, Dask within 1.3x of the pool. On a machine shared with other jobs the
wall times are the load's: ``--cpu-time`` times the one-by-one phases by the process's CPU
time, and the pool and Dask runs are also reported by the CPU time of every process they
started (psutil, sampled every 0.2 s), with ``cpu_2core_s`` = that CPU / 2 (what the sweep
takes on two free cores), with this process's own CPU (``*_parent_cpu_s``: the pool's
parent; Dask's scheduler and client run here) and when the rows came back
(``*_checks_s`` until the runs start, ``*_first_row_s`` to the first row: workers started,
imports, kernel load, the first run or batch; ``*_rest_s`` the rest). ``--baseline-src
DIR`` (main exported with ``git archive``) runs the one-by-one part in that tree too, in
this run (``baseline``: its JSON). Run:
``python benchmarks/sweep.py [--runs 1000] [--baseline 20] [--jobs 2] [--cpu-time]
[--baseline-src DIR] [--no-dask] [--json]``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import threading
import time

import numpy as np

import amblab
import amblab.runner.pipeline as pipeline
from amblab.design.cache import DESIGN_CACHE
from amblab.runner.pipeline import _certify_loop, _run_one, build_loop
from amblab.scenario import example_text, load_scenario, scenario_from_dict
from amblab.sim.certify import one_step_matrix
from amblab.sweeps import set_path

SWEEP = """
[sweep]
mode = "random"
n = {n}
seed = 2026
keep = 0
[[sweep.parameter]]
path = "plant.gain_scale[0]"
uniform = [0.9, 1.1]
[[sweep.parameter]]
path = "plant.gain_scale[1]"
uniform = [0.9, 1.1]
[[sweep.parameter]]
path = "plant.gain_scale[2]"
uniform = [0.9, 1.1]
[[sweep.parameter]]
path = "plant.gain_scale[3]"
uniform = [0.9, 1.1]
[[sweep.parameter]]
path = "disturbance[0].amplitude"
uniform = [0.01, 0.03]
[[sweep.parameter]]
path = "disturbance[6].seed"
start = 1
stop = 1000
num = 1000
"""


def scenario_text(n: int) -> str:
    """The benchmark scenario: the 3-peak ZPEC run as its own base, with the sweep."""
    text = example_text("kang-tsao-2016-constant")
    base = text.split("[[variant]]")[0]
    base = base.replace('orders = [1.0]           # peaks', 'orders = [1.0, 2.0, 3.0]  # peaks')
    base = base.replace('reference_run = "LQGi only"\n', "")
    base = base.replace('[plant]\n', '[plant]\ngain_scale = [1.0, 1.0, 1.0, 1.0]\n', 1)
    return base + SWEEP.format(n=n)


CLOCK = {"fn": time.perf_counter}


class ChildrenCPU:
    """CPU time [s] (user + system) of every process started under this one while it is
    open (the pool's fork server and workers, Dask's scheduler, nannies and workers):
    psutil sampled every 0.2 s, each process's last sample summed (None without psutil)."""

    def __enter__(self):
        try:
            import psutil
        except ImportError:
            self.total = None
            return self
        self._ps, self._seen, self._stop = psutil, {}, threading.Event()
        self._me = psutil.Process()
        self._thread = threading.Thread(target=self._poll, daemon=True)
        self._thread.start()
        return self

    def _poll(self) -> None:
        while not self._stop.is_set():
            for c in self._me.children(recursive=True):
                try:
                    t = c.cpu_times()
                    self._seen[c.pid] = t.user + t.system
                except self._ps.Error:
                    pass
            self._stop.wait(0.2)

    def __exit__(self, *exc):
        if getattr(self, "_ps", None) is not None:
            self._stop.set()
            self._thread.join()
            self.total = float(sum(self._seen.values()))
        return False


sim_box: list[float] = []
_record_run = pipeline.record_run


def _timed_record_run(*args, **kwargs):
    t0 = CLOCK["fn"]()
    out = _record_run(*args, **kwargs)
    sim_box.append(CLOCK["fn"]() - t0)
    return out


pipeline.record_run = _timed_record_run
report_box: list[float] = []
_loop_report = pipeline.loop_report


def _timed_loop_report(*args, **kwargs):
    t0 = CLOCK["fn"]()
    out = _loop_report(*args, **kwargs)
    report_box.append(CLOCK["fn"]() - t0)
    return out


pipeline.loop_report = _timed_loop_report  # the stability report inside build_loop


class Timeline:
    """``progress`` of :func:`amblab.sweep`: when each run's row came back (wall, and this
    process's CPU: the pool's parent, or Dask's scheduler and client, which run here)."""

    def __init__(self) -> None:
        self.t0, self.c0 = time.perf_counter(), time.process_time()
        self.marks: list[tuple[int, float, float]] = []

    def __call__(self, done: int, total: int) -> None:
        self.marks.append((done, time.perf_counter() - self.t0, time.process_time() - self.c0))

    def split(self, prefix: str) -> dict:
        """``*_checks_s`` (until the runs start: every run validated, probes designed),
        ``*_first_row_s`` (from then to the first row: workers started, imports, kernel
        load, the first run or batch), ``*_rest_s`` (first row to the last), ``*_rest_per_run_s``
        and ``*_parent_cpu_s`` (this process's CPU over the whole sweep)."""
        if not self.marks:
            return {}
        start = next((t for d, t, _ in self.marks if d == 0), 0.0)
        first_d, first_t = next(((d, t) for d, t, _ in self.marks if d > 0),
                                (0, start))
        last_d, last_t, last_c = self.marks[-1]
        rest = max(1, last_d - first_d)
        return {f"{prefix}_checks_s": start, f"{prefix}_first_row_s": first_t - start,
                f"{prefix}_rest_s": last_t - first_t,
                f"{prefix}_rest_per_run_s": (last_t - first_t) / rest,
                f"{prefix}_parent_cpu_s": last_c}


def one_by_one(text: str, runs: list[dict], count: int) -> dict:
    """``amblab.run``-equivalent runs one after another, cold design cache, phases timed."""
    raw = {k: v for k, v in load_scenario(text).raw.items() if k != "sweep"}
    phases = {"build": [], "build_report": [], "certify": [], "simulate": [], "analyse": [],
              "certify_dense": []}
    walls = []
    for values in runs[:count]:
        d = json.loads(json.dumps(raw))
        for p, v in values.items():
            set_path(d, p, v)
        scn = scenario_from_dict(d)
        DESIGN_CACHE.clear()
        clock = CLOCK["fn"]
        report_box.clear()
        t0 = clock()
        loop = build_loop(scn)
        t1 = clock()
        cert = _certify_loop(loop)
        t2 = clock()
        sim_box.clear()
        res = _run_one(scn, loop, cert, None, stream=False)
        sim = sim_box[0]  # the simulation inside _run_one (record_run), by this clock
        res.summary()
        t4 = clock()
        walls.append(t4 - t0)
        phases["build_report"].append(sum(report_box))
        for k, v in (("build", t1 - t0), ("certify", t2 - t1), ("simulate", sim),
                     ("analyse", t4 - t2 - sim)):
            phases[k].append(v)
        t5 = clock()  # certification as on main: dense eig of on and off matrices
        for t in (max(loop.plugin_on_s), 0.0):
            np.linalg.eigvals(one_step_matrix(loop.program, 200.0, t))
        phases["certify_dense"].append(clock() - t5)
    return {"per_run_s": float(np.mean(walls)),
            "split_s": {k: float(np.mean(v)) for k, v in phases.items()},
            "split_min_s": {k: float(np.min(v)) for k, v in phases.items()}}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=1000)
    ap.add_argument("--baseline", type=int, default=20)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--no-dask", action="store_true")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--cpu-time", action="store_true",
                    help="time the one-by-one phases by CPU time (a loaded machine)")
    ap.add_argument("--baseline-src", metavar="DIR",
                    help="another tree (main): its one-by-one runs in this run too")
    ap.add_argument("--one-by-one-only", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.cpu_time:
        CLOCK["fn"] = time.process_time
    text = scenario_text(args.runs)
    scn = load_scenario(text)
    runs = amblab.sweeps.sweep_from_dict(scn.raw["sweep"]).runs()
    # warm: compile or load the kernel, import everything
    one_by_one(text, runs, 1)
    base = one_by_one(text, runs, args.baseline)
    out = {"runs": args.runs, "jobs": args.jobs, "baseline_runs": args.baseline,
           "clock": "cpu" if args.cpu_time else "wall",
           "one_by_one_per_run_s": base["per_run_s"],
           "one_by_one_split_s": base["split_s"],
           "one_by_one_split_min_s": base["split_min_s"],
           "one_by_one_extrapolated_s": base["per_run_s"] * args.runs,
           "one_by_one_2core_s": base["per_run_s"] * args.runs / args.jobs}
    if args.one_by_one_only:
        print(json.dumps(out))
        return
    if args.baseline_src:
        env = dict(os.environ, PYTHONPATH=str(os.path.join(args.baseline_src, "src")),
                   OPENBLAS_NUM_THREADS="1")
        cmd = [sys.executable, __file__, "--one-by-one-only", "--json", "--runs",
               str(args.runs), "--baseline", str(args.baseline)] + (
            ["--cpu-time"] if args.cpu_time else [])
        r = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False)
        out["baseline"] = (json.loads(r.stdout.strip().splitlines()[-1]) if r.returncode == 0
                           else {"error": r.stderr[-2000:]})
        if r.returncode == 0:
            out["per_run_ratio_to_baseline"] = (base["per_run_s"]
                                                / out["baseline"]["one_by_one_per_run_s"])
    DESIGN_CACHE.clear()
    t0 = time.perf_counter()
    line = Timeline()
    with ChildrenCPU() as cpu:
        pool = amblab.sweep(scn, jobs=args.jobs, plots=False, progress=line)
    out["pool_wall_s"] = time.perf_counter() - t0
    out["pool_cpu_s"] = cpu.total
    out.update(line.split("pool"))
    out["pool_split_s"] = pool.summary["mean_time_s"]
    out["pool_fraction_certified"] = pool.summary["fraction_certified"]
    if not args.no_dask:
        DESIGN_CACHE.clear()
        t0 = time.perf_counter()
        line = Timeline()
        with ChildrenCPU() as cpu:
            dsk = amblab.sweep(scn, jobs=args.jobs, dask=True, plots=False, progress=line)
        out["dask_wall_s"] = time.perf_counter() - t0
        out["dask_cpu_s"] = cpu.total
        out.update(line.split("dask"))
        out["dask_split_s"] = dsk.summary["mean_time_s"]
        out["dask_to_pool_wall"] = out["dask_wall_s"] / out["pool_wall_s"]
        if cpu.total and out["pool_cpu_s"]:
            out["dask_to_pool_cpu"] = cpu.total / out["pool_cpu_s"]
            out["dask_to_pool_cpu_with_parent"] = (
                (cpu.total + out["dask_parent_cpu_s"])
                / (out["pool_cpu_s"] + out["pool_parent_cpu_s"]))
    for name in ("pool", "dask"):
        if out.get(f"{name}_cpu_s"):
            out[f"{name}_cpu_2core_s"] = out[f"{name}_cpu_s"] / args.jobs
    out["load_average"] = [round(x, 2) for x in os.getloadavg()]
    out["speedup_pool_vs_one_by_one"] = out["one_by_one_extrapolated_s"] / out["pool_wall_s"]
    if "dask_wall_s" in out:
        out["speedup_dask_vs_one_by_one"] = out["one_by_one_extrapolated_s"] / out["dask_wall_s"]
    if args.json:
        print(json.dumps(out))
        return
    s = out["one_by_one_split_s"]
    print(f"{args.runs} runs of a 1 s 4-axis 3-peak ZPEC loop, truth varied, "
          f"{args.jobs} workers (load {out['load_average']}, phases by {out['clock']} time)")
    print(f"  one by one (amblab.run, cold designs), extrapolated from {args.baseline}: "
          f"{out['one_by_one_extrapolated_s']:8.1f} s  ({1e3 * base['per_run_s']:.0f} ms/run:"
          f" build {1e3 * s['build']:.0f} [of which the stability report "
          f"{1e3 * s['build_report']:.0f}], certify {1e3 * s['certify']:.0f} "
          f"[dense eig as on main {1e3 * s['certify_dense']:.0f}], simulate "
          f"{1e3 * s['simulate']:.0f}, analyse {1e3 * s['analyse']:.0f} ms)")
    for name in ("pool", "dask"):
        if f"{name}_wall_s" not in out:
            continue
        sp = out[f"{name}_split_s"]
        print(f"  amblab.sweep on {name:4s}: {out[f'{name}_wall_s']:8.1f} s  (x"
              f"{out['one_by_one_extrapolated_s'] / out[f'{name}_wall_s']:.1f}; per run: build "
              f"{1e3 * sp['t_build_s']:.0f}, certify {1e3 * sp['t_certify_s']:.0f}, simulate "
              f"{1e3 * sp['t_simulate_s']:.0f}, analyse {1e3 * sp['t_analyse_s']:.0f} ms)")
        if out.get(f"{name}_cpu_s"):
            print(f"      CPU of its processes {out[f'{name}_cpu_s']:.1f} s: on {args.jobs} free "
                  f"cores {out[f'{name}_cpu_2core_s']:.1f} s; this process "
                  f"{out[f'{name}_parent_cpu_s']:.1f} s")
        print(f"      checks {out[f'{name}_checks_s']:.1f} s, start to first row "
              f"{out[f'{name}_first_row_s']:.1f} s, the rest {out[f'{name}_rest_s']:.1f} s "
              f"({1e3 * out[f'{name}_rest_per_run_s']:.0f} ms per run)")
    if "baseline" in out and "one_by_one_per_run_s" in out["baseline"]:
        b = out["baseline"]
        bs = b["one_by_one_split_s"]
        print(f"  baseline tree one by one: {1e3 * b['one_by_one_per_run_s']:.0f} ms/run (build "
              f"{1e3 * bs['build']:.0f}, certify {1e3 * bs['certify']:.0f}, simulate "
              f"{1e3 * bs['simulate']:.0f}, analyse {1e3 * bs['analyse']:.0f} ms); this tree / "
              f"baseline {out['per_run_ratio_to_baseline']:.2f}")
    if "dask_to_pool_wall" in out:
        print(f"  Dask / pool: wall {out['dask_to_pool_wall']:.2f}"
              + (f", CPU {out['dask_to_pool_cpu']:.2f}" if "dask_to_pool_cpu" in out else ""))


if __name__ == "__main__":
    main()

"""Long runs: peak memory and wall time of mbc500-lqgi over 60 s, 600 s and 3600 s.

Each run is a fresh process (``python -c``) that does what ``amblab run mbc500-lqgi --out DIR
--no-plots`` does with ``[simulation] duration_s`` changed: ``amblab.run`` (default recording:
``y, ym, u, e``, every tick at 10 kHz; a run of more than 1e6 ticks is recorded to a file as
it goes), ``write_results(..., plots=False)`` (``results.h5`` and ``summary.json``). It prints
its wall time (run + files, imports excluded) and its peak RSS (``ru_maxrss``).

``--baseline-src DIR`` (main exported with ``git archive``) runs the same in that tree, in
the same session, interleaved; the baseline skips durations above ``--baseline-max-s``
(default 600 s: main keeps every tick in memory, an hour needs about 11 GB).
Both trees first run the 2 s example twice (default, then ``AMBLAB_KERNEL=specialized``) so
that no compilation is timed and every measured run uses the cached specialized kernel
(``kernel="auto"`` takes it when it was generated for the structure).

    python benchmarks/long_run.py [--durations 60 600 3600] [--baseline-src DIR] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
SRC = HERE.parent / "src"

CHILD = r"""
import json, resource, sys, time
from pathlib import Path
import amblab
from amblab.scenario import example_text
from amblab.results_io import write_results
dur, out = float(sys.argv[1]), Path(sys.argv[2])
text = example_text("mbc500-lqgi").replace("duration_s = 2.0 ", f"duration_s = {dur} ", 1)
t0 = time.perf_counter()
res = amblab.run(text)
t1 = time.perf_counter()
write_results(res, out, plots=False)
t2 = time.perf_counter()
size = (out / "results.h5").stat().st_size
lazy = bool(getattr(res, "lazy", False))
print(json.dumps({"wall_s": t2 - t0, "run_s": t1 - t0, "files_s": t2 - t1,
                  "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                  "h5_mb": size / 2**20, "lazy": lazy}))
"""


def _child(src: Path, duration_s: float, workdir: Path, env_extra: dict | None = None) -> dict:
    env = dict(os.environ, PYTHONPATH=str(src), OMP_NUM_THREADS="1",
               OPENBLAS_NUM_THREADS="1", **(env_extra or {}))
    out = Path(tempfile.mkdtemp(dir=workdir)) / "o"
    res = subprocess.run([sys.executable, "-c", CHILD, str(duration_s), str(out)], env=env,
                         capture_output=True, text=True, check=False)
    subprocess.run(["rm", "-rf", str(out.parent)], check=False)
    if res.returncode != 0:
        return {"error": res.stderr.strip().splitlines()[-1] if res.stderr else "failed"}
    return json.loads(res.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--durations", type=float, nargs="+", default=[60.0, 600.0, 3600.0])
    ap.add_argument("--baseline-src", metavar="DIR", help="another amblab tree (main)")
    ap.add_argument("--baseline-max-s", type=float, default=600.0)
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--workdir", default=None, help="where the output directories go")
    args = ap.parse_args(argv)
    workdir = Path(args.workdir or tempfile.gettempdir())
    trees = {"this": SRC}
    if args.baseline_src:
        trees["baseline"] = Path(args.baseline_src) / "src"
    for src in trees.values():  # warm-up: both kernels compiled and cached (not timed)
        for env in ({}, {"AMBLAB_KERNEL": "specialized"}):
            r = _child(src, 2.0, workdir, env)
            if "error" in r:
                raise SystemExit(f"warm-up failed in {src}: {r['error']}")
    rows = []
    for dur in args.durations:
        for name, src in trees.items():
            if name == "baseline" and dur > args.baseline_max_s:
                continue
            r = _child(src, dur, workdir)
            rows.append({"tree": name, "duration_s": dur, **r})
            if not args.json:
                print(f"  {name:8s} {dur:7.0f} s: {r}", file=sys.stderr)
    result = {"benchmark": "long_run", "example": "mbc500-lqgi", "rows": rows,
              "targets": {"wall_s_3600": 300.0, "peak_rss_mb_3600": 2048.0}}
    if args.json:
        print(json.dumps(result))
        return 0
    print(f"{'tree':8s} {'simulated':>10s} {'wall':>9s} {'run':>9s} {'files':>8s} "
          f"{'peak RSS':>10s} {'results.h5':>11s}  recorded")
    for r in rows:
        if "error" in r:
            print(f"{r['tree']:8s} {r['duration_s']:9.0f}s  error: {r['error']}")
            continue
        print(f"{r['tree']:8s} {r['duration_s']:9.0f}s {r['wall_s']:8.1f}s {r['run_s']:8.1f}s "
              f"{r['files_s']:7.1f}s {r['peak_rss_mb']:8.0f}MB {r['h5_mb']:9.0f}MB  "
              f"{'to file' if r['lazy'] else 'in memory'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

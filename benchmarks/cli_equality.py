"""Before/after check of ``amblab run FILE --out DIR``: two trees, the same files.

Runs the long-run benchmark's scenario (mbc500-lqgi with ``duration_s`` changed and its
analysis windows removed, :func:`long_run.cli_scenario`) through the command line, figures
and report included, in this tree and in ``--baseline-src`` (a ``git archive main`` copy),
each in a fresh process, and compares what they wrote:

- ``results.h5``: the same groups, datasets and attributes; every dataset's values equal bit
  for bit (NaN equal to NaN), its shape, dtype and chunk layout reported when they differ
  (a layout is not a value: reported, not failed), its attributes equal;
- ``summary.json``: every number (timings aside: ``wall_s`` and the like), bit for bit;
- the PNG figures: byte for byte (reported, not failed: a figure may differ by design);
- the set of files written.

A short run (20 s: 200 000 ticks) is recorded in memory, a longer one (120 s) to a file as it
goes (``amblab.runner.record.STREAM_ABOVE_TICKS``): ``--durations 20 120`` covers both paths.

    python benchmarks/cli_equality.py --baseline-src /tmp/main [--durations 20 120] [--json]
    python benchmarks/cli_equality.py --dirs OUT_THIS OUT_BASELINE

Exit 1 if a dataset or a summary number differs.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import h5py
import numpy as np

HERE = Path(__file__).resolve().parent
SRC = HERE.parent / "src"
sys.path.insert(0, str(HERE))

#: summary entries that are the run's timings, not its results
TIMINGS = {"wall_s", "wall_ms_per_simulated_s", "cpu_us_per_sample", "s_per_tick"}


def run_cli(src: Path, scenario: Path, out: Path) -> None:
    """``amblab run scenario --out out`` in a fresh process importing ``src``."""
    env = dict(os.environ, PYTHONPATH=str(src), OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    r = subprocess.run([sys.executable, "-m", "amblab.cli", "run", str(scenario), "--out",
                        str(out), "--quiet", "--yes"], env=env, capture_output=True, text=True,
                       check=False)
    if r.returncode != 0:
        raise SystemExit(f"amblab run failed in {src}:\n{r.stderr[-2000:]}")


def _ref_names(f: h5py.File, v):
    """An attribute holding object references (dimension scales): the objects' names."""
    if isinstance(v, h5py.Reference):
        return f[v].name if v else None
    if isinstance(v, np.ndarray) and v.dtype == object:
        return [_ref_names(f, x) for x in v]
    if isinstance(v, np.ndarray) and v.dtype.names:  # REFERENCE_LIST: (dataset, dimension)
        return [[_ref_names(f, x[n]) for n in v.dtype.names] for x in v]
    if isinstance(v, np.void):
        return [_ref_names(f, v[n]) for n in v.dtype.names]
    return v.tolist() if isinstance(v, np.ndarray) else v


def _attrs(obj) -> dict:
    out = {}
    for k, v in obj.attrs.items():
        if isinstance(v, np.ndarray):
            v = _ref_names(obj.file, v)
        elif isinstance(v, bytes):
            v = v.decode()
        elif isinstance(v, np.generic):
            v = v.item()
        elif isinstance(v, h5py.Reference):
            v = _ref_names(obj.file, v)
        out[k] = v
    return out


def _walk_h5(f: h5py.File) -> dict:
    items: dict = {}

    def visit(name, obj):
        items[name] = obj

    f.visititems(visit)
    return items


def _equal_arrays(a: np.ndarray, b: np.ndarray) -> bool:
    if a.shape != b.shape or a.dtype != b.dtype:
        return False
    if a.dtype.kind == "f" or a.dtype.kind == "c":
        return bool(np.array_equal(a, b, equal_nan=True))
    return bool(np.array_equal(a, b))


def _same_attrs(x: dict, y: dict) -> bool:
    if set(x) != set(y):
        return False
    for k in x:
        u, v = x[k], y[k]
        if k in TIMINGS:
            continue
        if isinstance(u, str) and isinstance(v, str) and u.startswith("{"):
            try:  # a JSON attribute (meta, scenario): its numbers, timings aside
                if _diff_json(json.loads(u), json.loads(v), k):
                    return False
                continue
            except ValueError:
                pass
        if u != v and not (isinstance(u, float) and math.isnan(u) and math.isnan(v)):
            return False
    return True


def compare_h5(a: Path, b: Path) -> dict:
    """Datasets and attributes of two ``results.h5`` files (see the module docstring)."""
    report = {"datasets": 0, "values_differ": [], "layout_differs": [], "attrs_differ": [],
              "only_in_this": [], "only_in_baseline": [], "elements": 0}
    with h5py.File(a, "r") as fa, h5py.File(b, "r") as fb:
        ia, ib = _walk_h5(fa), _walk_h5(fb)
        report["only_in_this"] = sorted(set(ia) - set(ib))
        report["only_in_baseline"] = sorted(set(ib) - set(ia))
        if not _same_attrs(_attrs(fa), _attrs(fb)):
            report["attrs_differ"].append("/")
        for name in sorted(set(ia) & set(ib)):
            x, y = ia[name], ib[name]
            if not _same_attrs(_attrs(x), _attrs(y)):
                report["attrs_differ"].append(name)
            if not isinstance(x, h5py.Dataset):
                continue
            report["datasets"] += 1
            if (x.chunks, x.compression, x.compression_opts, x.shuffle) != (
                    y.chunks, y.compression, y.compression_opts, y.shuffle):
                report["layout_differs"].append(
                    {"name": name, "this": [x.chunks, x.compression, x.compression_opts],
                     "baseline": [y.chunks, y.compression, y.compression_opts]})
            if x.shape != y.shape or x.dtype != y.dtype:
                report["values_differ"].append({"name": name, "shape": [x.shape, y.shape]})
                continue
            if x.shape and x.shape[0] > 1 << 16:  # by parts: a long series
                same = True
                for k0 in range(0, x.shape[0], 1 << 18):
                    same &= _equal_arrays(x[k0:k0 + (1 << 18)], y[k0:k0 + (1 << 18)])
            else:
                same = _equal_arrays(np.asarray(x[()]), np.asarray(y[()]))
            report["elements"] += int(np.prod(x.shape)) if x.shape else 1
            if not same:
                report["values_differ"].append({"name": name})
    return report


def _diff_json(x, y, path: str = "") -> list[str]:
    """Paths where two JSON values differ (timings aside; floats bit for bit)."""
    if isinstance(x, dict) and isinstance(y, dict):
        out = [f"{path}/{k}" for k in set(x) ^ set(y) if k not in TIMINGS]
        for k in set(x) & set(y):
            if k not in TIMINGS:
                out += _diff_json(x[k], y[k], f"{path}/{k}")
        return out
    if isinstance(x, list) and isinstance(y, list):
        if len(x) != len(y):
            return [path]
        return [p for i, (u, v) in enumerate(zip(x, y, strict=True))
                for p in _diff_json(u, v, f"{path}[{i}]")]
    if isinstance(x, float) and isinstance(y, float) and math.isnan(x) and math.isnan(y):
        return []
    return [] if x == y and type(x) is type(y) else [path]


def compare_dirs(a: Path, b: Path) -> dict:
    """Everything two output directories hold (see the module docstring)."""
    fa, fb = {p.name for p in a.iterdir()}, {p.name for p in b.iterdir()}
    summary_diff = _diff_json(json.loads((a / "summary.json").read_text()),
                              json.loads((b / "summary.json").read_text()))
    pngs = sorted(n for n in fa & fb if n.endswith(".png"))
    png_differ = [n for n in pngs if (a / n).read_bytes() != (b / n).read_bytes()]
    return {"files_only_in_this": sorted(fa - fb), "files_only_in_baseline": sorted(fb - fa),
            "h5": compare_h5(a / "results.h5", b / "results.h5"),
            "summary_differs": sorted(summary_diff), "pngs": len(pngs),
            "pngs_differ": png_differ}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline-src", metavar="DIR",
                    help="another amblab tree (main, exported with git archive)")
    ap.add_argument("--dirs", nargs=2, metavar=("THIS", "BASELINE"),
                    help="compare two output directories already written (no run)")
    ap.add_argument("--durations", type=float, nargs="+", default=[20.0, 120.0])
    ap.add_argument("--workdir", default=None)
    ap.add_argument("--keep", action="store_true", help="keep the output directories")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    if args.dirs:
        r = compare_dirs(Path(args.dirs[0]), Path(args.dirs[1]))
        print(json.dumps(r, indent=None if args.json else 1))
        h = r["h5"]
        return 1 if (h["values_differ"] or h["attrs_differ"] or r["summary_differs"]) else 0
    if not args.baseline_src:
        ap.error("--baseline-src DIR (or --dirs THIS BASELINE)")
    from long_run import cli_scenario

    work = Path(tempfile.mkdtemp(prefix="cli-eq-", dir=args.workdir))
    rows, bad = [], False
    for dur in args.durations:
        scn = work / f"long{dur:g}.toml"
        scn.write_text(cli_scenario(dur))
        outs = {}
        for name, src in (("this", SRC), ("baseline", Path(args.baseline_src) / "src")):
            outs[name] = work / f"{name}-{dur:g}"
            run_cli(src, scn, outs[name])
        r = {"duration_s": dur, **compare_dirs(outs["this"], outs["baseline"])}
        h = r["h5"]
        r["equal"] = not (h["values_differ"] or h["attrs_differ"] or h["only_in_this"]
                          or h["only_in_baseline"] or r["summary_differs"])
        bad |= not r["equal"]
        rows.append(r)
        if not args.json:
            print(f"{dur:g} s: {'EQUAL' if r['equal'] else 'DIFFERENT'}: {h['datasets']} "
                  f"datasets ({h['elements']} numbers), values differ: {h['values_differ']}, "
                  f"attrs differ: {h['attrs_differ']}, layout differs: {h['layout_differs']}, "
                  f"summary differs: {r['summary_differs']}, PNGs differ: "
                  f"{len(r['pngs_differ'])}/{r['pngs']} {r['pngs_differ']}, files only here: "
                  f"{r['files_only_in_this']}, only in baseline: {r['files_only_in_baseline']}")
    if args.json:
        print(json.dumps({"benchmark": "cli_equality", "rows": rows}))
    if not args.keep:
        subprocess.run(["rm", "-rf", str(work)], check=False)
    else:
        print(f"outputs kept in {work}", file=sys.stderr)
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())

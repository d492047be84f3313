"""Certification time of every shipped example (base and variants): ``amblab.run``'s
``_certify_loop`` on the built loops, best of ``--repeats`` (the loops are built once).

Prints one row per run: example, run, certified speeds, worst radius, seconds; ``--json`` one
JSON object; ``--baseline-src DIR`` times another source tree in a subprocess the same way.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _timing import best_of  # noqa: E402


def measure(repeats: int, only: list[str] | None = None) -> list[dict]:
    """One row per run of every shipped example."""
    from importlib import resources

    import amblab.runner as runner
    from amblab.scenario import example_names, load_scenario

    rows = []
    for name in example_names():
        if only and name not in only:
            continue
        scn = load_scenario(str(resources.files("amblab") / "examples" / f"{name}.toml"))
        for r in [scn, *scn.variants]:
            loop = runner.build_loop(r)
            cert = runner._certify_loop(loop)  # the first call compiles
            t = best_of(lambda lp=loop: runner._certify_loop(lp), repeats)
            sp, rad = cert.worst
            rows.append({"example": name, "run": r.label, "n_speeds": len(cert.speeds_hz),
                         "worst_speed_hz": sp, "worst_radius": rad, "certify_s": t})
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--only", nargs="*", default=None)
    a = ap.parse_args()
    t0 = time.perf_counter()
    rows = measure(a.repeats, a.only)
    if a.json:
        print(json.dumps({"benchmark": "certify_times", "rows": rows,
                          "total_s": time.perf_counter() - t0}))
        return
    print(f"{'example':28s} {'run':28s} {'speeds':>6s} {'worst Hz':>9s} {'radius':>12s} "
          f"{'certify s':>9s}")
    for r in rows:
        print(f"{r['example']:28s} {r['run'][:28]:28s} {r['n_speeds']:6d} "
              f"{r['worst_speed_hz']:9.2f} {r['worst_radius']:12.9f} {r['certify_s']:9.3f}")
    print(f"sum of certify times: {sum(r['certify_s'] for r in rows):.2f} s")


if __name__ == "__main__":
    main()

"""Benchmark: the Xu, Chen & Liu (2017) loop (``xu-2017``: rigid rotor, cross feedback, GNF, RC).

Wall time per simulated second, measured in this one run (best of repeats), of the engine on the
base loop of the example: the kernel specialized to the loop's structure (amblab's figure) and the
generic kernel; the plug-in repetitive controller is a 236-state LTI whose delay registers the
engine stores as in-place copies (:mod:`amblab.sim.blocks._sparse`). Also the same loop emitted
as C (plant included) and compiled ``-O2``. Target: at most 10 ms per simulated second. With
``--baseline-src DIR`` the engine of that source tree is timed in the same run. Run:
``python benchmarks/xu2017.py [--seconds 2] [--repeats 7] [--json] [--baseline-src DIR]``.
"""

from __future__ import annotations

import argparse
import re
import tempfile

import numpy as np

from _timing import add_common_args, baseline_ms, best_of, interleaved, report, use_clock
from amblab.runner import build_loop
from amblab.scenario import example_text, load_scenario
from amblab.sim import simulate


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=2.0, help="simulated time [s]")
    ap.add_argument("--repeats", type=int, default=7, help="repeats (best is reported)")
    add_common_args(ap)
    args = ap.parse_args()
    use_clock(args)

    text = example_text("xu-2017")
    text = re.sub(r'reference_run = "[^"]*"', "", text[: text.index("[[variant]]")])
    text = text.replace("duration_s = 2.0", f"duration_s = {args.seconds}")
    scn = load_scenario(text)
    loop = build_loop(scn)
    prog, n = loop.program, scn.n_steps
    seconds = n * scn.dt_s
    rec = ["y", "u"]

    def run_engine(**kw):
        return simulate(prog, n, exo=loop.exo, speed_hz=loop.speed_hz,
                        theta_rad=loop.theta_rad, record=rec, **kw)

    if args.engine_only:  # (also run with another source tree: its default engine)
        run_engine()
        report(args, {"amblab_ms_per_sim_s": 1e3 * best_of(run_engine, args.repeats) / seconds},
               [])
        return
    from amblab.codegen import emit_program
    from amblab.codegen.loop_driver import compile_loop, run_loop

    out = run_engine(kernel="specialized")
    gen = run_engine(kernel="generic")
    identical = all(np.array_equal(out[r], gen[r]) for r in rec)
    t_gen = best_of(lambda: run_engine(kernel="generic"), args.repeats)
    cprog = emit_program(prog, None, prog.exogenous, rec, whole_loop=True, name="xuloop")
    u = np.hstack([np.asarray(loop.exo[k]).reshape(n, -1) for k in prog.exogenous])
    with tempfile.TemporaryDirectory() as tmp:
        exe = compile_loop(cprog, tmp)

        def run_c():
            o, ns = run_loop(exe, u, prog.dt, loop.speed_hz, loop.theta_rad,
                             n_outputs=out["y"].shape[1] + out["u"].shape[1],
                             repeats=args.repeats, cpu=args.cpu_time)
            return o, ns * 1e-6 / prog.dt

        c_out, _ = run_c()
        amb_ms, c_ms = interleaved(
            lambda: 1e3 * best_of(lambda: run_engine(kernel="specialized"), args.repeats)
            / seconds, lambda: run_c()[1])
    ref = np.hstack([out[r] for r in rec])
    agree_c = float(np.max(np.abs(c_out - ref)) / np.max(np.abs(ref)))
    main_ms = None
    if args.baseline_src:
        own = ["--seconds", str(args.seconds), "--repeats", str(args.repeats)]
        amb2, main_ms = interleaved(
            lambda: 1e3 * best_of(lambda: run_engine(kernel="specialized"), args.repeats)
            / seconds,
            lambda: baseline_ms(__file__, args.baseline_src, own)["amblab_ms_per_sim_s"])
        amb_ms = min(amb_ms, amb2)
    gen_ms = 1e3 * t_gen / seconds
    rows = [("amblab engine (specialized kernel)", amb_ms),
            ("amblab engine (generic kernel)", gen_ms),
            ("same loop as generated C (-O2)", c_ms)]
    if main_ms is not None:
        rows.append(("amblab engine of --baseline-src", main_ms))
    lines = [f"xu-2017 base loop: dt = {prog.dt:g} s, {prog.arrays['state0'].size} states, "
             f"{seconds:g} s simulated; best of repeats",
             f"{'method':44s} {'ms/sim s':>10s} {'x amblab':>10s}"]
    lines += [f"{name:44s} {ms:10.3f} {ms / amb_ms:10.2f}" for name, ms in rows]
    lines.append(f"specialized vs generic kernel bit-identical: {identical}; vs generated C: "
                 f"max relative difference {agree_c:.2e}; target <= 10 ms per simulated "
                 f"second: {'met' if amb_ms <= 10 else 'NOT met'}")
    obj = {"benchmark": "xu2017", "loop": "xu-2017", "seconds": seconds,
           "amblab_ms_per_sim_s": amb_ms, "c_ms_per_sim_s": c_ms, "ratio_to_c": amb_ms / c_ms,
           "specialized_equals_generic": identical, "c_max_relative_difference": agree_c,
           "baselines": {name: {"ms_per_sim_s": ms, "ratio": ms / amb_ms}
                         for name, ms in rows[1:]}}
    report(args, obj, lines)


if __name__ == "__main__":
    main()

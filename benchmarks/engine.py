"""Engine benchmark: the ``mbc500-lqgi`` loop (4 axes, 10 kHz), amblab against baselines.

Prints wall time per simulated second, measured in this one run (best of several repeats,
since these machines have slow phases), for

* amblab's compiled engine (10 s simulated);
* python-control ``forced_response`` on the same loop assembled as one LTI system (10 s);
* python-control's per-sample path, stepped by ``input_output_response`` (a shorter span,
  scaled per simulated second): a discrete ``NonlinearIOSystem`` of the merged closed-loop
  matrices, and the loop as python-control users build one with time-varying blocks, one
  ``NonlinearIOSystem`` per block interconnected by signal name;
* a plain numpy per-sample loop over the assembled matrices (shorter span, scaled);

and the ratios to amblab. amblab's figure is the generic kernel (the one that runs any loop at
once; ``kernel="auto"`` uses it for a first run of this length); the kernel specialized to the
loop's structure (what ``auto`` uses once it was generated) is a row of its own. With
``--baseline-src DIR`` (e.g. main exported with ``git archive``) the engine of that tree is
timed in the same run (a subprocess, interleaved). Run:
``python benchmarks/engine.py [--seconds 10] [--repeats 5] [--json] [--baseline-src DIR]``.
"""

from __future__ import annotations

import argparse
import math

import control
import numpy as np

from _timing import add_common_args, baseline_ms, best_of, interleaved, report, use_clock
from amblab.runner import build_loop
from amblab.scenario import example_text, load_scenario
from amblab.sim import simulate
from amblab.sim.lti import _block_sys, _names, assemble_lti


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="simulated time [s]")
    ap.add_argument("--repeats", type=int, default=5, help="repeats (best is reported)")
    ap.add_argument("--slow-seconds", type=float, default=0.2,
                    help="simulated time [s] for the per-sample Python baselines")
    add_common_args(ap)
    args = ap.parse_args()
    use_clock(args)

    text = example_text("mbc500-lqgi").replace("duration_s = 2.0",
                                               f"duration_s = {args.seconds}")
    scn = load_scenario(text)
    loop = build_loop(scn)
    prog, n, dt = loop.program, scn.n_steps, scn.dt_s
    speed = float(loop.speed_hz[0])
    rec = ["y", "u"]

    def run_amblab(**kw):
        return simulate(prog, n, exo=loop.exo, speed_hz=loop.speed_hz,
                        theta_rad=loop.theta_rad, record=rec, **kw)

    if args.engine_only:  # (also run with another source tree: its default engine)
        run_amblab()
        report(args, {"amblab_ms_per_sim_s": 1e3 * best_of(run_amblab, args.repeats)
                      / args.seconds}, [])
        return

    def run_generic():
        return run_amblab(kernel="generic")

    out = run_generic()  # compile / load from cache
    t_amb = best_of(run_generic, args.repeats)
    main_ms = None
    if args.baseline_src:
        own = ["--seconds", str(args.seconds), "--repeats", str(args.repeats)]
        amb_ms, main_ms = interleaved(
            lambda: 1e3 * best_of(run_generic, args.repeats) / args.seconds,
            lambda: baseline_ms(__file__, args.baseline_src, own)["amblab_ms_per_sim_s"])
        t_amb = min(t_amb, amb_ms * args.seconds / 1e3)

    def run_spec():
        return run_amblab(kernel="specialized")

    spec_out = run_spec()
    identical = all(np.array_equal(out[r], spec_out[r]) for r in rec)
    t_spec = best_of(run_spec, args.repeats)

    sys = assemble_lti(prog, speed, outputs=rec)
    u = np.hstack([loop.exo[k] for k in prog.exogenous]).T
    t = np.arange(n) * dt

    def run_forced():
        return control.forced_response(sys, T=t, U=u)

    resp = run_forced()
    t_fr = best_of(run_forced, max(1, args.repeats // 2))
    ref = np.vstack([out["y"].T, out["u"].T])
    agree = float(np.max(np.abs(resp.outputs - ref)) / np.max(np.abs(ref)))

    a, b, c, d = (np.asarray(m) for m in (sys.A, sys.B, sys.C, sys.D))
    ns = int(round(args.slow_seconds / dt))
    us = u[:, :ns]

    nl = control.NonlinearIOSystem(lambda _t, x, v, _p: a @ x + b @ v,
                                   lambda _t, x, v, _p: c @ x + d @ v,
                                   inputs=b.shape[1], outputs=c.shape[0], states=a.shape[0],
                                   dt=dt)

    def run_nl():
        return control.input_output_response(nl, T=t[:ns], U=us)

    t_nl = best_of(run_nl, 2)

    # the way a python-control user builds a loop with time-varying blocks: one
    # NonlinearIOSystem per block (plant, sums, controllers), interconnected by signal name
    blocks = []
    for spec in prog.specs:
        bs = _block_sys(prog, spec, speed, math.inf)
        ins = [nm for r in spec.inputs for nm in _names(prog, r)]
        outs = _names(prog, spec.output)
        A, B, C, D = (np.asarray(m_) for m_ in (bs.A, bs.B, bs.C, bs.D))
        if A.size:
            blk = control.NonlinearIOSystem(
                lambda _t, x, v, _p, A=A, B=B: A @ x + B @ v,
                lambda _t, x, v, _p, C=C, D=D: C @ x + D @ v,
                inputs=ins, outputs=outs, states=A.shape[0], dt=dt)
        else:
            blk = control.NonlinearIOSystem(None, lambda _t, x, v, _p, D=D: D @ v,
                                            inputs=ins, outputs=outs, dt=dt)
        blk.name = spec.name.replace(":", "_")
        blocks.append(blk)
    exo_names = [nm for e in prog.exogenous for nm in _names(prog, e)]
    out_names = [nm for o in rec for nm in _names(prog, o)]
    icsys = control.interconnect(blocks, inputs=exo_names, outputs=out_names,
                                 check_unused=False)

    def run_ic():
        return control.input_output_response(icsys, T=t[:ns], U=us)

    ic = run_ic()
    t_ic = best_of(run_ic, 2)
    agree_ic = float(np.max(np.abs(ic.outputs - ref[:, :ns])) / np.max(np.abs(ref[:, :ns])))

    def run_numpy():
        x = np.zeros(a.shape[0])
        y = np.empty((ns, c.shape[0]))
        for k in range(ns):
            v = us[:, k]
            y[k] = c @ x + d @ v
            x = a @ x + b @ v
        return y

    t_np = best_of(run_numpy, 2)

    rows = [("amblab engine, generic kernel", args.seconds, t_amb),
            ("amblab engine, specialized kernel", args.seconds, t_spec),
            ("python-control forced_response (LTI)", args.seconds, t_fr),
            ("python-control NonlinearIOSystem, merged loop", args.slow_seconds, t_nl),
            ("python-control NonlinearIOSystem per block", args.slow_seconds, t_ic),
            ("numpy per-sample loop", args.slow_seconds, t_np)]
    if main_ms is not None:
        rows.insert(1, ("amblab engine of --baseline-src", args.seconds,
                        main_ms * args.seconds / 1e3))
    lines = [f"mbc500-lqgi: 4 axes, dt = {dt} s, {prog.arrays['state0'].size} states, "
             f"speed {speed:g} Hz; best of repeats",
             f"{'method':46s} {'sim s':>7s} {'wall s':>9s} {'ms/sim s':>10s} {'x amblab':>10s}"]
    per = t_amb / args.seconds
    for name, sec, wall in rows:
        ms = 1e3 * wall / sec
        lines.append(f"{name:46s} {sec:7.2f} {wall:9.4f} {ms:10.3f} {wall / sec / per:10.2f}")
    lines.append(f"amblab vs forced_response: max relative difference {agree:.2e}; "
                 f"vs interconnected per-block path: {agree_ic:.2e}; specialized kernel "
                 f"bit-identical: {identical}")
    names = {"amblab engine, specialized kernel": "amblab specialized kernel"}
    obj = {"benchmark": "engine", "loop": "mbc500-lqgi", "seconds": args.seconds,
           "amblab_ms_per_sim_s": 1e3 * per, "specialized_equals_generic": identical,
           "forced_response_max_relative_difference": agree,
           "per_block_max_relative_difference": agree_ic,
           "baselines": {names.get(nm, nm): {"ms_per_sim_s": 1e3 * wall / sec,
                                             "ratio": wall / sec / per}
                         for nm, sec, wall in rows[1:]}}
    if main_ms is not None:
        obj["no_slower_than_baseline_src"] = bool(1e3 * per <= main_ms * 1.02)
    report(args, obj, lines)


if __name__ == "__main__":
    main()

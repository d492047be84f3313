"""Cost of the Okada blocks: wall time per simulated second of the single-axis loop.

Loops (10 kHz, 20 Hz constant speed, each simulated for ``--seconds``): the PD of Eq. 4 alone
(baseline), plus the angular repetitive controller with N = 15 (default: implemented events, 3 sets;
the uniform model, 1 set; periodic gains) and N = 60 (angle events inside
the fixed-rate loop), plus the time-domain repetitive controller (two 500-tick delay lines).
Also the certification cost (monodromy of the angle loops over one revolution, one-step matrix
of the time-RC loop with its ~1000 states). Best of ``--repeats``; ratios to the PD baseline
measured in the same run. ``amblab_ms_per_sim_s`` is the default angular RC loop (N = 15).
Run: ``python benchmarks/okada.py [--seconds 10] [--repeats 3] [--json] [--baseline-src DIR]``.
"""

from __future__ import annotations

import argparse

from _timing import add_common_args, baseline_ms, best_of, interleaved, report, use_clock
from amblab.runner import build_loop
from amblab.scenario import example_text, load_scenario
from amblab.sim import simulate
from amblab.sim.certify import certify

BASE = example_text("okada-turn-on").split("[[variant]]")[0]
PLUGIN = BASE[BASE.index("[[plugin]]"):BASE.index("[analysis]")]
TIME_RC = """[[plugin]]
type = "time_rc"
inject = "error"
on_s = 0.5
speed_hz = 20.0
"""


def _scenario(plugin: str, seconds: float):
    text = BASE.replace(PLUGIN, plugin).replace("duration_s = 2.0", f"duration_s = {seconds}")
    return load_scenario(text)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--repeats", type=int, default=3)
    add_common_args(ap)
    args = ap.parse_args()
    use_clock(args)
    cases = {"PD only (baseline)": "", "angular RC N=15": PLUGIN,
             "ang. RC N=15 uniform": PLUGIN.replace("n = 15", 'n = 15\nevent_model = "uniform"'),
             "ang. RC N=15 periodic": PLUGIN.replace("n = 15", 'n = 15\ngains = "periodic"'),
             "angular RC N=60": PLUGIN.replace("n = 15", "n = 60"), "time RC L=500": TIME_RC}
    if args.engine_only:  # (also run with another source tree: its default engine)
        loop = build_loop(_scenario(PLUGIN, args.seconds))

        def sim0(loop=loop):
            simulate(loop.program, loop.speed_hz.size, exo=loop.exo, speed_hz=loop.speed_hz,
                     theta_rad=loop.theta_rad, record=["y"])

        sim0()
        report(args, {"amblab_ms_per_sim_s": 1e3 * best_of(sim0, args.repeats) / args.seconds},
               [])
        return
    rows = []
    for label, plug in cases.items():
        scn = _scenario(plug, args.seconds)
        loop = build_loop(scn)
        def sim(loop=loop, scn=scn):
            simulate(loop.program, scn.n_steps, exo=loop.exo, speed_hz=loop.speed_hz,
                     theta_rad=loop.theta_rad, record=["y"])
        sim()  # compile / warm up
        wall = best_of(sim, args.repeats) / args.seconds
        cert = best_of(lambda loop=loop: certify(loop.program, [20.0], t_on_s=0.5), 1)
        rows.append((label, wall, cert, len(loop.program.arrays["state0"])))
    base = rows[0][1]
    main_ms = None
    if args.baseline_src:
        own = ["--seconds", str(args.seconds), "--repeats", str(args.repeats)]
        loop = build_loop(_scenario(PLUGIN, args.seconds))

        def own_ms(loop=loop):
            return 1e3 * best_of(lambda: simulate(
                loop.program, loop.speed_hz.size, exo=loop.exo, speed_hz=loop.speed_hz,
                theta_rad=loop.theta_rad, record=["y"]), args.repeats) / args.seconds

        amb_ms, main_ms = interleaved(own_ms, lambda: baseline_ms(
            __file__, args.baseline_src, own)["amblab_ms_per_sim_s"])
        rows[1] = (rows[1][0], min(rows[1][1], amb_ms / 1e3), rows[1][2], rows[1][3])
    lines = [f"{'loop':22s} {'ms / sim s':>11s} {'x PD':>6s} {'certify s':>10s} {'states':>7s}"]
    for label, wall, cert, n in rows:
        lines.append(f"{label:22s} {1e3 * wall:11.2f} {wall / base:6.2f} {cert:10.3f} {n:7d}")
    if main_ms is not None:
        lines.append(f"{'--baseline-src N=15':22s} {main_ms:11.2f} {main_ms / 1e3 / base:6.2f}")
    amb = rows[1][1]
    obj = {"benchmark": "okada", "loop": "okada-turn-on base (angular RC N=15)",
           "seconds": args.seconds, "amblab_ms_per_sim_s": 1e3 * amb,
           "baselines": {label: {"ms_per_sim_s": 1e3 * wall, "ratio": wall / amb,
                                 "certify_s": cert, "states": n}
                         for label, wall, cert, n in rows if label != "angular RC N=15"}}
    if main_ms is not None:
        obj["baselines"]["amblab engine of --baseline-src"] = {"ms_per_sim_s": main_ms,
                                                               "ratio": main_ms / 1e3 / amb}
    report(args, obj, lines)


if __name__ == "__main__":
    main()

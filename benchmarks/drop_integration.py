"""Fixed-step RK4 against the adaptive Dormand-Prince 5(4) step inside the engine's nl_rotor,
both with contact events located, measured against an adaptive DOP853 reference (issue 25,
item 4: "fixed-step RK4 with N substeps, or an adaptive step with event location at contact
onset; measure both").

Cases: the analytic ones of tests/test_nl_rotor.py (a symmetric 2 kg rotor, ``c_b`` 0.25 mm:
free fall to contact, one elastic bounce, the restitution of a damped linear contact
(zeta 0.2), the rolling backward whirl in a fixed race) and the unpowered drop of the Xu
(2017) rotor of the rotor-drop example (57 kg, 100 Hz spin held, unbalance, 1e8 N/m,
zeta 0.2, mu 0.1). Per case and method: ``error [m]``, the largest plane displacement
difference from the reference over the ticks (DOP853 at rtol 1e-12 with every contact
onset and end located, ``amblab.studies.drop_reference``); ``analytic``, the case's
quantity against its analytic value (relative; the whirl's includes the contact's own
deformation, 0.25 % of the frequency, not an integration error); ``estimate``, the
block's ``err_m`` (the run's largest); ``f/tick``, right-hand-side evaluations per tick
counted by the block; ``cpu s/s``, the kernel's process time per simulated second of the
case continued to ``--cost-s`` (best of ``--repeats``; the machine's load moves it). RK4
runs without its Richardson check (``error_check`` costs half again).
Run: ``python benchmarks/drop_integration.py [--json] [--cases drop,whirl]``.
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import replace

import numpy as np

from amblab.plants.drop import Actuator, BackupBearing, DropRotor, xu2017_drop_rotor
from amblab.sim.blocks.nl_rotor import NX, OUTPUTS
from amblab.studies.drop_reference import adaptive_drop, kernel_drop

G, CB = 9.81, 2.5e-4
RK4_N = (1, 2, 5, 10, 20)
RTOLS = (1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9)
Y_A = OUTPUTS.index("y_a")


def _small(**kw) -> DropRotor:
    """The symmetric 2 kg rotor of tests/test_nl_rotor.py (planes at +/- 0.1 m)."""
    back = dict(clearance_m=CB, k_c=1e7, d_c=0.0, mu=0.0, r_rotor_m=0.02)
    back.update(kw.pop("backup", {}))
    d = dict(m_kg=2.0, it_kg_m2=0.01, ip_kg_m2=0.005, z_a_m=0.1, z_b_m=-0.1,
             actuator=Actuator(gap_m=5e-4, bias_a=0.0, k_mag_n_m2_a2=1e-6),
             backup=BackupBearing(**back))
    d.update(kw)
    return DropRotor(**d)


def _free_fall(y, dt):
    ya = y[:, 1]   # y_a
    k = int(np.argmax(ya < -CB))
    t = np.arange(len(ya)) * dt
    c = np.polyfit(t[k - 3:k], ya[k - 3:k], 2)   # free flight: a parabola
    c[-1] += CB
    r = np.roots(c).real
    return r[np.argmin(np.abs(r - t[k - 1]))] / math.sqrt(2 * CB / G) - 1


def _bounce(y, dt):
    ya = y[:, 1]
    t = np.arange(len(ya)) * dt
    k_in = int(np.argmax(ya < -CB))
    k_out = k_in + int(np.argmax(ya[k_in:] > -CB))
    top = k_out + int(np.argmax(ya[k_out:k_out + 120]))
    c = np.polyfit(t[top - 1:top + 2], ya[top - 1:top + 2], 2)
    return abs(c[2] - c[1] ** 2 / (4 * c[0])) / CB   # the energy not returned, relative


def _restitution(zeta):
    def q(y, dt):
        ya = y[:, 1]
        k = int(np.argmax(ya[5:] > -CB)) + 5 + 2
        v_out = (ya[k + 1] - ya[k]) / dt
        return v_out / 0.1 / math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2)) - 1
    return q


def _whirl(f_spin, r_rot):
    def q(y, dt):
        n = len(y)
        phi = np.unwrap(np.arctan2(y[:, 1], y[:, 0]))
        late = slice(n // 2, n)
        w = np.polyfit(np.arange(n)[late] * dt, phi[late], 1)[0]
        return -w / (2 * math.pi * f_spin * r_rot / CB) - 1
    return q


def cases() -> dict:
    """name -> (params, spin [Hz], duration [s], tick [s], initial, analytic quantity)."""
    out = {}
    out["free fall"] = (_small(g_m_s2=G).params(), 0.0, 0.01, 1e-4, {}, _free_fall)
    out["one bounce"] = (_small(g_m_s2=G).params(), 0.0, 0.02, 1e-4, {}, _bounce)
    rot = _small(g_m_s2=0.0)
    rot.backup = rot.backup.with_zeta(0.2, rot.plane_mass_kg())
    out["restitution 0.2"] = (rot.params(), 0.0, 0.012, 1e-4,
                              {"yc_m": -CB + 1e-6, "vy_m_s": -0.1}, _restitution(0.2))
    rot = _small(g_m_s2=0.0, backup={"k_c": 1e8, "mu": 0.3, "r_rotor_m": 0.02})
    rot.backup = rot.backup.with_zeta(0.2, rot.plane_mass_kg())
    out["rolling whirl"] = (rot.params(), 1.0, 0.1, 1e-4,
                            {"xc_m": CB, "vy_m_s": -2 * math.pi * 0.02}, _whirl(1.0, 0.02))
    xu = xu2017_drop_rotor()
    u = 0.5 * xu.m_kg * 5e-6
    p = replace(xu, unbalance_kg_m=(u, u), unbalance_b_phase_rad=math.pi / 3).params()
    out["Xu drop 40 ms"] = (p, 100.0, 0.04, 1e-4, {}, None)
    return out


_X0_KEYS = {"xc_m": 0, "yc_m": 1, "vx_m_s": 4, "vy_m_s": 5}


def run_case(name, case, repeats: int, atol_of, cost_s: float) -> list[dict]:
    p, spin, T, dt, init, quantity = case
    x0 = np.zeros(NX)
    x0[17] = 2 * math.pi * spin
    for k, v in init.items():
        x0[_X0_KEYS[k]] = v
    ref = adaptive_drop(p, spin, T, dt, method="DOP853", rtol=1e-12, atol=1e-16, x0=x0)
    ticks = int(round(T / dt))
    rows = []
    runs = [(f"RK4 {n} substeps", dict(substeps=n)) for n in RK4_N]
    runs += [(f"adaptive rtol {r:g}", dict(method="adaptive", rtol=r, atol=atol_of(r)))
             for r in RTOLS]
    for label, kw in runs:
        k = kernel_drop(p, spin, T, dt, repeats=1, initial=init, **kw)
        y = k["outputs"]
        # the cost on a run long enough that the per-call overhead is small
        c = kernel_drop(p, spin, cost_s, dt, repeats=repeats, initial=init, **kw)
        rows.append({"case": name, "method": label,
                     "error_m": float(np.max(np.abs(k["planes_m"] - ref["planes_m"]))),
                     "analytic": None if quantity is None else float(quantity(y, dt)),
                     "estimate_m": k["err_m"], "nfev_per_tick": k["nfev"] / ticks,
                     "cpu_s_per_s": c["cpu_s"] / cost_s, "forced": k["forced"],
                     "ref_events": ref["events"]})
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--cases", default="", help="comma-separated case names (default all)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--cost-s", type=float, default=0.5,
                    help="simulated time of the cost runs [s] (each case continued)")
    ap.add_argument("--atol-scale-m", type=float, default=1e-6,
                    help="adaptive atol = rtol x this [SI units of the states]")
    a = ap.parse_args()
    allc = cases()
    names = [c.strip() for c in a.cases.split(",") if c.strip()] or list(allc)
    rows = []
    for nm in names:
        rows += run_case(nm, allc[nm], a.repeats, lambda r: r * a.atol_scale_m, a.cost_s)
    if a.json:
        print(json.dumps({"atol_scale_m": a.atol_scale_m, "rows": rows}, indent=1))
        return 0
    print(f"RK4 (N substeps, located events) vs adaptive Dormand-Prince 5(4) (atol = rtol x "
          f"{a.atol_scale_m:g}), against DOP853 rtol 1e-12 + events; tick 0.1 ms")
    print(f"{'case':16s} {'method':22s} {'error [m]':>10s} {'analytic':>10s} "
          f"{'estimate':>10s} {'f/tick':>7s} {'cpu s/s':>8s} {'forced':>6s}")
    for r in rows:
        an = "-" if r["analytic"] is None else format(r["analytic"], "10.2e")
        print(f"{r['case']:16s} {r['method']:22s} {r['error_m']:10.2e} {an:>10s} "
              f"{r['estimate_m']:10.2e} {r['nfev_per_tick']:7.1f} {r['cpu_s_per_s']:8.3f} "
              f"{r['forced']:6d}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

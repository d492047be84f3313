"""The flexible rotor block's fixed-step RK4 (located contact onsets) against its own refined
solution: an unpowered drop of the ross-rotor-drop rotor (ROSS, 8 modes, 19.6 kg).

The rotor starts levitated in its static deflection (the weight's currents in the coils),
the power is off from t = 0 (the currents decay through L / R), spin held at 90 Hz, static
unbalance 5e-5 kg m per plane, backup clearance 0.25 mm, 1e8 N/m at zeta 0.2, mu 0.1;
40 ms at a 100 us tick (first contact near 8 ms, then bounces). Error: the largest plane
displacement difference from the same block at 320 substeps (RK4's h^4: the reference's own
error is about (320/160)^4 = 16 times under the 160-substep row). Run::

    python benchmarks/flex_drop_integration.py
"""

from __future__ import annotations

import time

import numpy as np

from amblab.plants import Plant
from amblab.plants.drop import BackupBearing
from amblab.plants.flex_drop import flex_drop_rotor
from amblab.sim import LoopBuilder, simulate
from amblab.sim.blocks.flex_rotor import output_spans

__all__ = ["main"]

DT = 1e-4
N = 400


def _rotor():
    import ross as rs

    steel = rs.Material(name="Steel", rho=7810, E=211e9, G_s=81.2e9)
    shaft = [rs.ShaftElement(0.1, idl=0.0, odl=0.04, material=steel, shear_effects=True,
                             rotary_inertia=True, gyroscopic=True) for _ in range(8)]
    disks = [rs.DiskElement.from_geometry(n=4, material=steel, width=0.05, i_d=0.04, o_d=0.2)]
    plant = Plant.from_ross(rs.Rotor(shaft, disks, []), [1, 7], modes=8, k_i=100.0,
                            k_x=2e5, zeta=0.005)
    back = BackupBearing(clearance_m=2.5e-4, k_c=1e8, mu=0.1, r_rotor_m=0.02,
                         v_eps_m_s=1e-2, j_race_kg_m2=5e-5, race_visc_n_m_s=5e-4,
                         race_coulomb_n_m=0.01).with_zeta(0.2, 19.6287 / 2)
    return flex_drop_rotor(plant, 1e-3, back, coil_l_h=0.01, coil_r_ohm=1.0,
                           amp_ka_v_a=124.7, amp_v_max=150.0,
                           unbalance_kg_m=[5e-5, 5e-5], unbalance_phase_rad=[0.0, 1.57])


def _run(rot, substeps: int, check: bool = True):
    eta0, i_ff = rot.static_equilibrium()
    b = LoopBuilder(DT)
    b.signal("u", 5)
    b.flex_rotor("R", rot.params(), u="u", y="y", substeps=substeps, error_check=check,
                 initial={"eta": eta0})
    prog = b.build()
    u = np.zeros((N, 5))
    u[:, :4] = i_ff
    simulate(prog, 2, exo={"u": u[:2]}, speed_hz=90.0)   # compiled / loaded
    best = np.inf
    for _ in range(3):
        t0 = time.perf_counter()
        y = simulate(prog, N, exo={"u": u}, speed_hz=90.0)["y"]
        best = min(best, time.perf_counter() - t0)
    return y, best / N * 1e6


def main() -> None:
    rot = _rotor()
    a, c = output_spans(2)["plane_displacement"]
    e0, e1 = output_spans(2)["integration_error"]
    ref, _ = _run(rot, 320, check=False)
    onsets = int(np.sum(np.diff((ref[:, output_spans(2)["penetration"][0]] > 0).astype(int))
                        != 0))
    print(f"unpowered drop of the ross-rotor-drop rotor, {N * DT * 1e3:.0f} ms, tick "
          f"{DT * 1e6:.0f} us, {onsets} contact onsets/ends at plane A")
    print(f"{'substeps':>8}  {'error [m]':>10}  {'estimate':>10}  {'us/tick':>8}")
    for ns in (2, 4, 10, 20, 40, 160):
        y, us = _run(rot, ns)
        err = float(np.max(np.abs(y[:, a:c] - ref[:, a:c])))
        print(f"{ns:>8}  {err:10.2e}  {float(y[-1, e0:e1][0]):10.2e}  {us:8.1f}")


if __name__ == "__main__":
    main()

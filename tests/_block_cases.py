"""One small loop per registered block kind (input ``u``, output ``y``), shared by the tests.

Each case returns ``(builder, exo, speed_hz, theta_rad)``: the block fed by exogenous signals at
a frozen speed (for the angle-driven kinds, a speed with exactly one event per tick).
"""

from __future__ import annotations

import math

import control
import numpy as np

from amblab.sim import LoopBuilder

DT = 1e-4
N = 3000


def _rng(seed: int):
    return np.random.default_rng(seed)


def _noise(seed: int, w: int = 1) -> np.ndarray:
    return _rng(seed).standard_normal((N, w))


def plant():
    b = LoopBuilder(DT)
    b.signal("u", 2)
    sys = control.ss([[0.0, 1.0], [-4.0e4, -60.0]], [[0.0, 0.0], [1.0, 0.5]],
                     [[1.0, 0.0], [0.0, 1e-3]], [[0.0, 0.2], [0.0, 0.0]])
    b.plant("P", sys, u="u", y="y")
    return b, {"u": _noise(1, 2)}, 0.0, 0.0


def plant_speed_grid():
    def sys_at(speed_hz):
        w = 2 * math.pi * speed_hz
        a = [[0.0, 1.0, 0.0, 0.0], [-1e4, -2.0, 0.0, -2e-2 * w],
             [0.0, 0.0, 0.0, 1.0], [0.0, 2e-2 * w, -1e4, -2.0]]
        return control.ss(a, [[0], [1], [0], [0]], [[1, 0, 0, 0], [0, 0, 1, 0]], 0)

    b = LoopBuilder(DT)
    b.signal("u", 1)
    b.plant("P", sys_at, u="u", y="y", speed_grid_hz=[0.0, 100.0, 200.0])
    return b, {"u": _noise(2)}, 100.0, 0.0


def lti():
    b = LoopBuilder(DT)
    b.signal("u", 2)
    sys = control.drss(4, 3, 2)
    sys = control.ss(0.9 * sys.A / max(1.0, max(abs(np.linalg.eigvals(sys.A)))), sys.B,
                     sys.C, sys.D + 0.3, DT)
    b.lti("C", sys, u="u", y="y")
    return b, {"u": _noise(3, 2)}, 0.0, 0.0


def lti_sparse():
    """Two channels of a delay line in a feedback loop, mixed at input and output: stored
    sparse (copy rows for the delay registers, rows grouped by four)."""
    one = control.ss(control.feedback(control.tf([0.5], [1.0] + [0.0] * 10, DT),
                                      control.tf([0.9, 0.1], [1.0, -0.3], DT), sign=1))
    two = control.append(one, one)
    mix = np.array([[1.0, 0.3], [-0.2, 1.0]])
    sys = control.ss(two.A, two.B @ mix, mix @ two.C, mix @ two.D @ mix, DT)
    b = LoopBuilder(DT)
    b.signal("u", 2)
    b.lti("C", sys, u="u", y="y")
    return b, {"u": _noise(20, 2)}, 0.0, 0.0


def plant_sparse():
    """Three lightly damped modes seen through one mixed output: one piece, sparse ZOH."""
    a = np.zeros((6, 6))
    for k, w in enumerate((300.0, 700.0, 1300.0)):
        a[2 * k, 2 * k + 1] = 1.0
        a[2 * k + 1, 2 * k] = -w * w
        a[2 * k + 1, 2 * k + 1] = -0.02 * w
    bm = np.zeros((6, 2))
    bm[1, 0], bm[3, 1], bm[5, 0] = 1.0, 2.0, 0.5
    c = np.array([[1.0, 0.0, 1.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1e-3, 0.0, 0.0]])
    b = LoopBuilder(DT)
    b.signal("u", 2)
    b.plant("P", control.ss(a, bm, c, np.zeros((2, 2))), u="u", y="y")
    return b, {"u": _noise(21, 2)}, 0.0, 0.0


def sched_sparse():
    b = LoopBuilder(DT)
    b.signal("u", 3)
    mk = []
    for k in (1.0, 2.0, 3.0):
        a = np.diag([0.5, 0.2 * k, 0.3, -0.4])
        bm = np.zeros((4, 3))
        bm[0, 0], bm[1, 1], bm[2, 2], bm[3, 0] = 1.0, k, 0.5, 0.25
        c = np.zeros((3, 4))
        c[0, 0], c[1, 1], c[1, 0], c[2, 2], c[2, 3] = 1.0, 1.0, 0.5, k, 1.0
        mk.append(control.ss(a, bm, c, np.diag([0.1 * k, 0.0, 0.2]), DT))
    b.scheduled_lti("C", mk, [100.0, 150.0, 200.0], u="u", y="y")
    return b, {"u": _noise(22, 3)}, 123.0, 0.0


def sched_gain():
    """A gain scheduled in speed (no state: D only), as a fade-in over speed is built."""
    b = LoopBuilder(DT)
    b.signal("u", 2)
    mk = [control.ss(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((2, 0)),
                     [[k, 0.0], [0.5, k * k]], DT) for k in (0.0, 1.0)]
    b.scheduled_lti("G", mk, [20.0, 60.0], u="u", y="y")
    t = np.arange(N) * DT
    return b, {"u": _noise(23, 2)}, 10.0 + 200.0 * t, 0.0


def sum_():
    b = LoopBuilder(DT)
    b.signal("u", 2)
    b.signal("v", 2)
    b.sum("y", [("u", 0.5), ("v", -2.0), ("u", 1.25)])
    return b, {"u": _noise(4, 2), "v": _noise(5, 2)}, 0.0, 0.0


def gain():
    b = LoopBuilder(DT)
    b.signal("u", 3)
    b.gain("K", [[1.0, -2.0, 0.5], [0.0, 3.0, 0.25]], u="u", y="y")
    return b, {"u": _noise(6, 3)}, 0.0, 0.0


def gate():
    b = LoopBuilder(DT)
    b.signal("u", 2)
    b.gate("y", "u", t_on_s=0.1, t_off_s=0.2)
    return b, {"u": _noise(7, 2)}, 0.0, 0.0


def tvsos():
    b = LoopBuilder(DT)
    b.signal("u", 2)
    b.tv_sos("N", "u", "y", [{"kind": "notch", "order": 1.3, "rho": 0.95, "beta": 0.999},
                              {"kind": "fixed", "sos": [0.2, 0.1, 0.05, 1.0, -0.6, 0.1]}])
    return b, {"u": _noise(8, 2)}, 173.0, 0.0


def sched_lti():
    b = LoopBuilder(DT)
    b.signal("u", 2)
    mk = [control.ss([[0.5, 0.1 * k], [0.0, 0.3]], [[1.0, 0.0], [0.2, 1.0]],
                     [[1.0, k], [0.0, 1.0]], [[0.1 * k, 0.0], [0.0, 0.2]], DT) for k in (1, 2)]
    b.scheduled_lti("C", mk, [200.0, 100.0], u="u", y="y")
    return b, {"u": _noise(9, 2)}, 137.5, 0.0


def resonator():
    b = LoopBuilder(DT)
    b.signal("u", 1)
    b.resonator("R", "u", "y", orders=[1, 2, 3], rho=[0.99] * 3, beta=[1.0] * 3,
                stages=[1, 2], t_on_s=0.01)
    return b, {"u": 1e-3 * _noise(10)}, 150.0, 0.0


def zpec_gain():
    b = LoopBuilder(DT)
    b.signal("u", 2)
    b.zpec_gain("G", "u", "y", orders=[1, 2, 3], unstable_zeros=[1.1885, -1.5 + 0.5j])
    return b, {"u": _noise(11, 2)}, 149.4, 0.0


def gnf():
    b = LoopBuilder(DT)
    b.signal("u", 2)
    b.gnf("G", "u", "y", xi_rad_s=300.0, order=1.0)
    return b, {"u": _noise(12, 2)}, 60.0, 0.0


def delay():
    b = LoopBuilder(DT)
    b.signal("u", 2)
    b.delay("y", "u", 7)
    return b, {"u": _noise(13, 2)}, 0.0, 0.0


def modulate():
    b = LoopBuilder(DT)
    b.signal("u", 2)
    b.modulate("y", "u", order=2.0, phase_rad=-math.pi / 3)
    t = np.arange(N) * DT
    return b, {"u": _noise(14, 2)}, 50.0, 2 * np.pi * (50.0 * t + 20.0 * t**2)


# angle-driven kinds: 1000 Hz, 10 events per revolution, dt = 1e-4 s: one event per tick
_F1 = 1.0 / (10 * DT)


def angle_lti():
    b = LoopBuilder(DT)
    b.signal("u", 1)
    sys = control.ss([[0.9, 0.2], [0.0, 0.7]], [[1.0], [0.5]], [[1.0, -1.0]], [[0.3]], True)
    b.angle_lti("A", sys, u="u", y="y", events_per_rev=10)
    return b, {"u": _noise(15)}, _F1, 2 * np.pi * _F1 * np.arange(N) * DT


def angle_rc():
    b = LoopBuilder(DT)
    b.signal("u", 1)
    n = 10
    f_e = 0.05 * np.cos(np.arange(n))
    b.angle_rc("R", "u", "y", f_e=f_e, f_x=[0.1, -0.2], a_z=[[0.8, 0.1], [0.0, 0.5]],
               b_z=[1.0, 0.3], c_z=[1.0, 0.0], l_z=[0.2, 0.1], min_speed_hz=5.0, t_on_s=0.02,
               gated="zero")
    return b, {"u": _noise(16)}, _F1, 2 * np.pi * _F1 * np.arange(N) * DT


def resonator_gated():
    """Below its minimum speed (100 Hz) the resonator is held at zero: a ramp through it."""
    b = LoopBuilder(DT)
    b.signal("u", 1)
    b.resonator("R", "u", "y", orders=[1, 2], rho=[0.99] * 2, beta=[1.0] * 2, stages=[2],
                min_speed_hz=100.0)
    t = np.arange(N) * DT
    speed = 150.0 - 300.0 * t
    return b, {"u": 1e-3 * _noise(18)}, speed, 2 * np.pi * np.cumsum(speed) * DT


def resonator_faded():
    """Faded over 100-130 Hz above its minimum speed (bumpless gate): a ramp through both."""
    b = LoopBuilder(DT)
    b.signal("u", 1)
    b.resonator("R", "u", "y", orders=[1, 2], rho=[0.99] * 2, beta=[1.0] * 2, stages=[1, 1],
                min_speed_hz=100.0, fade_hz=30.0)
    t = np.arange(N) * DT
    speed = 150.0 - 300.0 * t
    return b, {"u": 1e-3 * _noise(18)}, speed, 2 * np.pi * np.cumsum(speed) * DT


def angle_rc_mean():
    """Gated to the mean of its control memory: a speed through zero into reverse and back."""
    b, exo, _, _ = angle_rc()
    b2 = LoopBuilder(DT)
    b2.signal("u", 1)
    spec = b.specs[0]
    d = dict(spec.data, hold=2.0, t_on=0.0)
    b2._add(type(spec)(spec.kind, spec.name, spec.inputs, spec.output, d))
    t = np.arange(N) * DT
    speed = _F1 * np.cos(2 * np.pi * t / (N * DT))   # 1000 Hz -> -1000 Hz -> 1000 Hz
    return b2, exo, speed, 2 * np.pi * np.cumsum(speed) * DT


def saturation():
    b = LoopBuilder(DT)
    b.signal("u", 2)
    b.saturation("y", "u", lo=[-1.0, -0.5], hi=[0.75, 2.0])
    return b, {"u": _noise(17, 2)}, 0.0, 0.0


def touchdown():
    b = LoopBuilder(DT)
    b.signal("u", 3)
    w = [[1e-3, 0.0, 0.0], [0.0, 1e-3, 0.0], [0.5e-3, 0.0, 0.5e-3], [0.0, -2e-3, 1e-3]]
    b.touchdown("y", "u", w, clearance_m=[1.0, 1.0], planes=["A", "B"])
    return b, {"u": _noise(18, 3)}, 0.0, 0.0


def divergence():
    b = LoopBuilder(DT)
    b.signal("u", 2)
    b.divergence("y", "u", bound=[1e3, 50.0], channels=["u.a", "u.b"], units=["V", "V"])
    return b, {"u": _noise(19, 2)}, 0.0, 0.0


def quantize():
    b = LoopBuilder(DT)
    b.signal("u", 2)
    b.quantize("y", "u", bits=4, range_=[1.5, 4.0])   # channel 0 clipped, channel 1 not
    return b, {"u": _noise(20, 2)}, 0.0, 0.0


def slew():
    b = LoopBuilder(DT)
    b.signal("u", 2)
    b.slew("y", "u", rate_per_s=[3000.0, np.inf])      # 0.3 per tick on channel 0
    return b, {"u": _noise(21, 2)}, 0.0, 0.0


def _nl_rotor(inductance_gap: bool):
    from amblab.plants.drop import Actuator, BackupBearing, DropRotor

    rot = DropRotor(m_kg=2.0, it_kg_m2=0.01, ip_kg_m2=0.005, z_a_m=0.1, z_b_m=-0.12,
                    actuator=Actuator(gap_m=5e-4, bias_a=0.5, k_mag_n_m2_a2=2e-6, f_sat_n=40.0,
                                      inductance_gap=inductance_gap),
                    backup=BackupBearing(clearance_m=2.5e-4, k_c=1e7, d_c=500.0, mu=0.2,
                                         j_race_kg_m2=1e-5, race_visc_n_m_s=1e-4,
                                         race_coulomb_n_m=1e-3),
                    unbalance_kg_m=(1e-5, 1e-5), unbalance_b_phase_rad=1.0)
    b = LoopBuilder(DT)
    b.signal("u", 5)
    b.nl_rotor("R", rot.params(), u="u", y="y", substeps=4)
    u = np.hstack([0.2 * _noise(22, 4), (np.arange(N) < N // 2)[:, None].astype(float)])
    return b, {"u": u}, 20.0, 0.0


def nl_rotor():
    """A 2 kg rotor powered for 0.15 s with noisy current commands (open loop: it flies
    into its backup bearings), then unpowered: contact, friction, a free race."""
    return _nl_rotor(False)


def nl_rotor_gap():
    """The same rotor with gap-dependent inductances (their motional EMF, linearized too)."""
    return _nl_rotor(True)


def flex_case_rotor(nonlinear: bool = True):
    """A 2 kg modal rotor (4 rigid-body modes, one bending mode of 300 Hz per direction,
    gyroscopic tilt coupling ``I_p / I_t = 0.5``) on two planes with pairs and backup
    bearings (a ``FlexDropRotor``)."""
    from amblab.plants.drop import Actuator, BackupBearing
    from amblab.plants.flex_drop import FlexDropRotor

    w = 2 * math.pi * 300.0
    r2, rt = 1 / math.sqrt(2.0), 1 / math.sqrt(0.01)
    tp = np.array([[r2, 0.1 * rt, 0, 0, 0.5, 0], [0, 0, r2, 0.1 * rt, 0, 0.5],
                   [r2, -0.12 * rt, 0, 0, 0.4, 0], [0, 0, r2, -0.12 * rt, 0, 0.4]])
    ts = tp.copy()
    ts[:, 4:] *= 1.2
    g = np.zeros((6, 6))
    g[1, 3], g[3, 1] = 0.5, -0.5   # I_p / I_t
    modal = {"k_modal": np.diag([0, 0, 0, 0, w * w, w * w]),
             "c_modal": np.diag([0, 0, 0, 0, 0.02 * w, 0.02 * w]), "g_modal": g,
             "t_plane": tp, "t_sensor": ts, "f_gravity": np.array([0, 0, math.sqrt(2.0), 0,
                                                                      0, 0]),
             "mass_kg": 2.0, "ip_kg_m2": 0.005}
    act = Actuator(gap_m=5e-4, bias_a=0.5, k_mag_n_m2_a2=2e-6, f_sat_n=40.0)
    return FlexDropRotor(modal, [act, act],
                         BackupBearing(clearance_m=2.5e-4, k_c=1e7, d_c=500.0, mu=0.2,
                                       j_race_kg_m2=1e-5, race_visc_n_m_s=1e-4,
                                       race_coulomb_n_m=1e-3),
                         nonlinear=nonlinear, unbalance_kg_m=[1e-5, 1e-5],
                         unbalance_phase_rad=[0.0, 1.0])


def flex_rotor():
    """The modal rotor of :func:`flex_case_rotor`, nonlinear pairs: powered for 0.15 s with
    noisy commands (it flies into its backup bearings), then unpowered: contact, friction, a
    free race."""
    rot = flex_case_rotor()
    b = LoopBuilder(DT)
    b.signal("u", 5)
    b.flex_rotor("R", rot.params(), u="u", y="y", substeps=4)
    u = np.hstack([0.2 * _noise(23, 4), (np.arange(N) < N // 2)[:, None].astype(float)])
    return b, {"u": u}, 20.0, 0.0


CASES = {"plant": plant, "plant_speed_grid": plant_speed_grid, "plant_sparse": plant_sparse,
         "lti": lti, "lti_sparse": lti_sparse, "sched_sparse": sched_sparse,
         "sched_gain": sched_gain, "sum": sum_,
         "gain": gain, "gate": gate, "tvsos": tvsos, "sched_lti": sched_lti,
         "resonator": resonator, "zpec_gain": zpec_gain, "gnf": gnf, "delay": delay,
         "modulate": modulate, "angle_lti": angle_lti, "angle_rc": angle_rc,
         "resonator_gated": resonator_gated, "resonator_faded": resonator_faded,
         "angle_rc_mean": angle_rc_mean,
         "saturation": saturation, "touchdown": touchdown, "divergence": divergence,
         "quantize": quantize, "slew": slew, "nl_rotor": nl_rotor,
         "nl_rotor_gap": nl_rotor_gap, "flex_rotor": flex_rotor}


def kind_of(case: str) -> str:
    """The block kind a case exercises."""
    for kind in ("plant", "lti", "sched", "resonator", "angle_rc", "nl_rotor", "flex_rotor"):
        if case.startswith(kind):
            return "sched_lti" if kind == "sched" else kind
    return case

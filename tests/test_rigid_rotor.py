"""4-DOF gyroscopic rigid rotor (Xu, Chen & Liu 2017): transforms, real vs complex forms,
analytic eigenvalues, imbalance and runout conventions."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from amblab.analysis.harmonics import harmonics
from amblab.disturbances import unbalance_force
from amblab.errors import ConfigError
from amblab.plants.presets import PLANT_PRESETS
from amblab.plants.rigid_rotor import (
    current_to_stator,
    eq22_matrix,
    eq23_matrix,
    imbalance_forces,
    rigid_rotor_complex,
    rigid_rotor_ss,
    runout_signals,
    stator_to_current,
    xu2017_params,
)

P = xu2017_params()
DT = 148.6e-6


def _match(a, b):
    cost = np.abs(np.asarray(a)[:, None] - np.asarray(b)[None, :])
    i, j = linear_sum_assignment(cost)
    return float(np.max(cost[i, j] / np.maximum(1.0, np.abs(np.asarray(a)[i]))))


def test_eq22_and_eq23_are_the_printed_matrices():
    ls, lm, ks = P.l_s_m, P.l_m_m, P.k_s_v_per_m
    printed22 = np.array([[ls + lm, ls - lm, 0, 0], [ls - lm, ls + lm, 0, 0],
                          [0, 0, ls + lm, ls - lm], [0, 0, ls - lm, ls + lm]]) / (2 * ks * ls)
    printed23 = np.array([[1, 1, 0, 0], [lm, -lm, 0, 0], [0, 0, 1, 1], [0, 0, lm, -lm]])
    np.testing.assert_allclose(eq22_matrix(P), printed22, rtol=1e-14)
    np.testing.assert_allclose(eq23_matrix(P), printed23, rtol=1e-14)
    np.testing.assert_allclose(current_to_stator() @ stator_to_current(), np.eye(4), atol=1e-15)


def test_translational_stiffness_without_the_factor_2_of_eq3():
    # Eq. 4 / 21-23: m s^2 = 2 k_x (no inner factor 2): open-loop poles +-sqrt(2 k_x / m)
    tr, _ = rigid_rotor_complex(P, 0.0)
    ev = np.sort(np.linalg.eigvals(tr.a).real)
    want = np.sort([-math.sqrt(2 * P.k_x_n_per_m / P.m_kg), math.sqrt(2 * P.k_x_n_per_m / P.m_kg),
                    -P.omega_w_rad_s])
    np.testing.assert_allclose(ev, want, rtol=1e-12)
    # DC current -> force gain per generalized channel is 2 k_i (two bearings)
    sys = rigid_rotor_ss(P, 0.0, amplifier=False)
    d = np.asarray(sys.D)
    assert d[4, 0] == pytest.approx(P.k_i_n_per_a)            # one stator channel: k_i
    assert d[4, 0] + d[4, 1] == pytest.approx(2 * P.k_i_n_per_a)


@pytest.mark.parametrize("speed_hz", [0.0, 200.0])
def test_tilt_eigenvalues_analytic(speed_hz):
    # J_r s^2 - j J_z Omega s - 2 k_x l_m^2 = 0 (Eq. 7 without control), amplifier pole apart
    om = 2 * math.pi * speed_hz
    jr, jz, kk = P.j_r_kg_m2, P.j_z_kg_m2, 2 * P.k_x_n_per_m * P.l_m_m ** 2
    disc = np.sqrt(complex(-(jz * om) ** 2 + 4 * jr * kk))
    want = [(1j * jz * om + disc) / (2 * jr), (1j * jz * om - disc) / (2 * jr), -P.omega_w_rad_s]
    _, ti = rigid_rotor_complex(P, speed_hz)
    assert _match(np.linalg.eigvals(ti.a), want) < 1e-12


@pytest.mark.parametrize("speed_hz", [0.0, 200.0])
def test_real_and_complex_eigenvalues_agree(speed_hz):
    real = np.linalg.eigvals(rigid_rotor_ss(P, speed_hz).A)
    tr, ti = rigid_rotor_complex(P, speed_hz)
    zc = np.concatenate([np.linalg.eigvals(m.a) for m in (tr, ti)])
    assert _match(real, np.concatenate([zc, zc.conj()])) < 1e-9


@pytest.mark.parametrize("speed_hz", [0.0, 200.0])
def test_real_and_complex_frequency_responses_agree(speed_hz):
    sys = rigid_rotor_ss(P, speed_hz)
    tr, ti = rigid_rotor_complex(P, speed_hz)
    t_in = stator_to_current()
    # generalized command v_g -> sensors, in q-order [x, beta, y, -alpha]
    for w in (2 * math.pi * 30.0, 2 * math.pi * 200.0, 2 * math.pi * 1000.0):
        h = np.asarray(control.evalfr(control.ss(sys.A, sys.B[:, :4] @ current_to_stator(),
                                                 t_in @ sys.C[:4], 0 * sys.D[:4, :4]), 1j * w))
        for sgn in (1, -1):
            ws = sgn * w
            hr = h if sgn > 0 else h.conj()
            # translation: r = x + j y driven by v_r = v_x + j v_y; sensor k_s r
            gc = np.array([1.0, 1j]) @ hr[np.ix_([0, 2], [0, 2])] @ np.array([0.5, -0.5j])
            assert abs(gc - tr.freqresp(ws)[0, 0]) < 1e-9 * abs(gc)
            # tilt: o = alpha + j beta with alpha = -q3, beta = q1 (sensor k_s l_s o)
            t = np.array([[0.0, -1.0], [1.0, 0.0]])
            hab = t @ hr[np.ix_([1, 3], [1, 3])] @ t.T
            go = np.array([1.0, 1j]) @ hab @ np.array([0.5, -0.5j])
            assert abs(go - ti.freqresp(ws)[0, 0]) < 1e-9 * abs(go)


def test_real_and_complex_sampled_responses_agree():
    from amblab.analysis.gyro_modes import complex_zoh

    sys = rigid_rotor_ss(P, 200.0)
    pd = control.sample_system(control.ss(sys.A, sys.B, sys.C, sys.D), DT, "zoh")
    tr, ti = rigid_rotor_complex(P, 200.0)
    rng = np.random.default_rng(4)
    n = 300
    v = rng.standard_normal((n, 4))            # stator commands [V]
    x = np.zeros(sys.nstates)
    ys = []
    for k in range(n):
        ys.append(np.asarray(pd.C) @ x)
        x = np.asarray(pd.A) @ x + np.asarray(pd.B)[:, :4] @ v[k]
    ys = np.array(ys)
    vg = v @ stator_to_current().T            # generalized [x, beta, y, -alpha]
    sg = ys[:, :4] @ stator_to_current().T
    for model, u, y in ((tr, vg[:, 0] + 1j * vg[:, 2], sg[:, 0] + 1j * sg[:, 2]),
                        (ti, -vg[:, 3] + 1j * vg[:, 1], -sg[:, 3] + 1j * sg[:, 1])):
        phi, gam = complex_zoh(model.a, model.b, DT)
        xc = np.zeros(3, complex)
        out = []
        for k in range(n):
            out.append(model.c[0] @ xc)
            xc = phi @ xc + gam[:, 0] * u[k]
        np.testing.assert_allclose(np.array(out), y, rtol=0, atol=1e-9 * np.max(np.abs(y)))


def test_imbalance_forces_match_the_disturbance_module_and_eq1():
    th = np.linspace(0, 4 * math.pi, 50)
    f = imbalance_forces(th, 200.0, P, 5e-6, math.pi / 3, 2.8e-5, -math.pi / 3)
    fx, fy = unbalance_force(th, 2 * math.pi * 200.0, P.m_kg * 5e-6, math.pi / 3)
    np.testing.assert_allclose(f[:, 0], fx, rtol=1e-12)
    np.testing.assert_allclose(f[:, 2], fy, rtol=1e-12)
    # tilt: (J_r - J_z) Omega^2 Delta o, Delta alpha = sigma cos, Delta beta = sigma sin
    om2 = (2 * math.pi * 200.0) ** 2
    pa = (P.j_r_kg_m2 - P.j_z_kg_m2) * om2 * 2.8e-5 * np.cos(th - math.pi / 3)
    pb = (P.j_r_kg_m2 - P.j_z_kg_m2) * om2 * 2.8e-5 * np.sin(th - math.pi / 3)
    np.testing.assert_allclose(f[:, 3], -pa, rtol=1e-12)
    np.testing.assert_allclose(f[:, 1], pb, rtol=1e-12)


def test_runout_whirl_directions_3x_backward_5x_forward():
    th = 2 * math.pi * np.arange(4000) / 97.3
    s = runout_signals(th, {3: (4.0, 4 * math.pi / 3, 5.0, 11 * math.pi / 6),
                            5: (1.0, 9 * math.pi / 5, 2.0, math.pi / 5)})
    r = s[:, 0] + 1j * s[:, 2]                 # sensor a as a complex pair
    # fit r ~ sum c_n exp(j n theta) over n = -5..5
    orders = np.arange(-5, 6)
    a = np.exp(1j * np.outer(th, orders))
    c = np.linalg.lstsq(a, r, rcond=None)[0]
    amp = dict(zip(orders.tolist(), np.abs(c), strict=True))
    assert amp[-3] == pytest.approx(4.0, rel=1e-9) and amp[3] < 1e-9
    assert amp[5] == pytest.approx(1.0, rel=1e-9) and amp[-5] < 1e-9
    # and as cosines with the amblab phase convention: s_ax = 4 cos(3 theta + 4pi/3 - pi/2)
    h = harmonics(s[:, 0], th, [3, 5])
    assert np.angle(h[0]) == pytest.approx(4 * math.pi / 3 - math.pi / 2, abs=1e-9)


def test_preset_scales_the_simulated_amplifier_and_rejects_bad_factors():
    base = PLANT_PRESETS["xu2017"]({"preset": "xu2017"}).statespace(200.0)
    slow = PLANT_PRESETS["xu2017"]({"preset": "xu2017",
                                    "amplifier_bandwidth_scale": 0.8}).statespace(200.0)
    assert np.min(np.linalg.eigvals(slow.A).real) == pytest.approx(
        0.8 * np.min(np.linalg.eigvals(base.A).real), rel=1e-9)
    from amblab.errors import ScenarioError
    with pytest.raises(ScenarioError, match="amplifier_gain_scale"):
        PLANT_PRESETS["xu2017"]({"preset": "xu2017", "amplifier_gain_scale": -1.0})
    with pytest.raises(ConfigError, match="m_kg"):
        P.replace(m_kg=0.0)

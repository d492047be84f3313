"""The eddy-current lag of the nonlinear actuator (issue 25, item 1) against analytic results.

``eddy_tau_s = tau``: each magnet's flux lags the flux of its coil current by ``tau psi' =
i / g - psi`` (:mod:`amblab.sim.blocks.nl_rotor`). At the centred rotor a differential pair
with a symmetric control current is linear in it, so the force on the rotor is ``k_i`` times
the first-order lag of the coil current: a step of the current gives ``1 - exp(-t / tau)``,
a sinusoid a phase lag ``atan(omega tau)``. The force is read from the rotor's motion: a very
heavy rotor (1e8 kg: its displacement, and the negative stiffness ``k_x s``, stay 1e-7 of
the force) integrates the force twice, ``m y'' = F_a + F_b``.

The loops are the ones tests/test_nl_rotor.py builds (the same kernels).
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from amblab.errors import ConfigError, ScenarioError
from amblab.sim import LoopBuilder, simulate
from amblab.sim.blocks.nl_rotor import OUTPUTS, linear_model
from amblab.sim.certify import linearized
from amblab.sim.lti import lti_response
from test_nl_rotor import _pd_loop, rotor, run

TAU = 1e-3          # eddy-current time constant [s]
A_COIL = 1e4        # the coil's current-loop rate (K_a + R) / L [rad/s]
M_KG = 1e8          # the heavy rotor
Y_A, I_AY = OUTPUTS.index("y_a"), OUTPUTS.index("i_ay")


def heavy(tau: float = TAU, a_coil: float = A_COIL):
    """The heavy rotor at bias 1 A (k_i 16 N/A), its coils a current loop of ``a_coil``."""
    return rotor(g_m_s2=0.0, m_kg=M_KG, it_kg_m2=M_KG * 0.1**2,
                 actuator={"gap_m": 5e-4, "bias_a": 1.0, "k_mag_n_m2_a2": 1e-6,
                           "coil_l_h": 0.01, "coil_r_ohm": 1.0,
                           "amp_ka_v_a": a_coil * 0.01 - 1.0, "amp_v_max": 1e4,
                           "eddy_tau_s": tau})


def _g2(t, a):
    """The double integral of exp(-t / a) from 0 [s^2]."""
    return a * t - a * a * (1.0 - np.exp(-t / a))


def test_current_step_force_rises_as_the_first_order_lag():
    """A step I of both planes' y command: the coil current is I (1 - exp(-t/t_c)), the force
    k_i times its lag by tau: F = k_i I [1 - (tau e^(-t/tau) - t_c e^(-t/t_c)) / (tau - t_c)]
    (t_c -> 0: 1 - exp(-t/tau)); its double integral against the block to 1e-6."""
    dt, n, amp = 1e-4, 200, 0.1
    rot = heavy()
    u = np.zeros((n, 5))
    u[:, 1] = u[:, 3] = amp
    y = run(rot, n, dt, substeps=10, power=1.0, u=u)
    t = np.arange(n) * dt
    tc, ki = 1.0 / A_COIL, rot.actuator.k_i_n_per_a
    ref = 2 * ki * amp / M_KG * (0.5 * t**2 - (TAU * _g2(t, TAU) - tc * _g2(t, tc)) /
                                 (TAU - tc))
    assert np.max(np.abs(y[:, Y_A] - ref)) <= 1e-6 * np.max(np.abs(ref))
    # the lag is there: without it the rotor would be 10 % farther at 20 ms (the force
    # delayed by about tau: y0 - ref ~ F tau t / m)
    y0 = 2 * ki * amp / M_KG * (0.5 * t**2 - _g2(t, tc))
    assert y0[-1] / ref[-1] > 1.1
    # the coil current itself is not lagged (the output is the coil's)
    i_ref = amp * (1 - np.exp(-A_COIL * t))
    assert np.max(np.abs(y[:, I_AY] - i_ref)) <= 1e-6 * amp


def test_small_signal_phase_lag_is_atan_omega_tau():
    """A 50 Hz command, dt 10 us: the force's steady phase behind the coil current (both
    fitted over 3 periods after 12 tau) is atan(omega tau), its gain 1/sqrt(1 + (omega
    tau)^2)."""
    dt, n, f, amp, tau = 1e-5, 10000, 50.0, 0.05, 2e-3
    rot = heavy(tau, a_coil=2e3)
    t = np.arange(n) * dt
    w = 2 * math.pi * f
    u = np.zeros((n, 5))
    u[:, 1] = u[:, 3] = amp * np.sin(w * t)
    y = run(rot, n, dt, substeps=2, power=1.0, u=u)
    late = t >= t[-1] - 3 / f
    basis = np.column_stack([np.sin(w * t), np.cos(w * t)])[late]
    ci = np.linalg.lstsq(basis, y[late, I_AY], rcond=None)[0]
    cy = np.linalg.lstsq(np.column_stack([basis, np.ones(late.sum()), t[late]]),
                         y[late, Y_A], rcond=None)[0]
    ph_i = math.atan2(ci[1], ci[0])
    # m y'' = 2 F: the steady y is -2 F / (m w^2), so F leads y by pi
    ph_f = math.atan2(cy[1], cy[0]) + math.pi
    lag = (ph_i - ph_f + math.pi) % (2 * math.pi) - math.pi
    gain = math.hypot(*cy[:2]) * M_KG * w**2 / 2 / (rot.actuator.k_i_n_per_a *
                                                     math.hypot(*ci))
    assert lag == pytest.approx(math.atan(w * tau), abs=1e-5)
    assert gain == pytest.approx(1 / math.hypot(1.0, w * tau), rel=1e-5)


def test_small_signal_loop_equals_python_control_with_the_lag():
    """The closed loop (PD) around the block with tau = 0.3 ms equals the closed loop around
    python-control's plant whose pair force (k_i i + k_x s) goes through 1 / (1 + s tau)
    (the flux lags whatever moves it), to 1e-6."""
    dt, n, tau = 1e-4, 2000, 3e-4
    rot = rotor(g_m_s2=0.0, actuator={"gap_m": 5e-4, "bias_a": 1.0, "k_mag_n_m2_a2": 2e-6,
                                      "coil_l_h": 0.005, "coil_r_ohm": 1.0,
                                      "amp_ka_v_a": 30.0, "eddy_tau_s": tau},
                it_kg_m2=2.0 * 0.1**2)
    r = 1e-6 * np.random.default_rng(5).standard_normal((n, 4))
    ys = []
    for nonlinear in (True, False):
        b = LoopBuilder(dt)
        b.signal("r", 4)
        b.signal("pw", 1)
        _pd_loop(b, dt)
        if nonlinear:
            b.nl_rotor("R", rot.params(), u=["icmd", "pw"], y="y", substeps=40,
                       error_check=False)
        else:
            a = rot.actuator
            ki, kx, m2 = a.k_i_n_per_a, a.k_x_n_per_m, rot.m_kg / 2
            acl = (a.amp_ka_v_a + a.coil_r_ohm) / a.coil_l_h
            # x, x', i, F per axis: tau F' = k_i i + k_x x - F
            axis = control.ss([[0, 1, 0, 0], [0, 0, 0, 1 / m2], [0, 0, -acl, 0],
                               [kx / tau, 0, ki / tau, -1 / tau]],
                              [[0], [0], [acl], [0]], [[1, 0, 0, 0]], 0)
            b.plant("P", control.append(*[axis] * 4), u="icmd", y="y")
        out = simulate(b.build(), n, exo={"r": r, "pw": np.ones((n, 1))}, speed_hz=0.0,
                       theta_rad=0.0)
        ys.append(out["y"][:, :4])
    scale = np.max(np.abs(ys[1]))
    assert scale > 1e-12
    assert np.max(np.abs(ys[0] - ys[1])) <= 1e-6 * scale


def test_linearized_block_with_the_lag_is_its_python_control_twin():
    """Certification's stand-in with tau = 0.5 ms (the lagged fluxes are linear states of it)
    integrated by RK4 against python-control's exact ZOH of its twin, 20 ms open loop (the
    twin has the 8 lagged fluxes as states beside the 16 of the rotor and coils)."""
    dt, n, tau = 1e-4, 200, 5e-4
    rot = rotor(actuator={"bias_a": 1.0, "k_mag_n_m2_a2": 2e-6, "coil_l_h": 0.005,
                          "amp_ka_v_a": 30.0, "eddy_tau_s": tau}, ip_kg_m2=0.004)
    b = LoopBuilder(dt)
    b.signal("u", 5)
    b.nl_rotor("R", rot.params(), u="u", y="y", substeps=10)
    prog = linearized(b.build())
    u = np.zeros((n, 5))
    u[:, :4] = 1e-3 * np.random.default_rng(3).standard_normal((n, 4))
    y = simulate(prog, n, exo={"u": u}, speed_hz=50.0, theta_rad=0.0)["y"][:, :8]
    ref = lti_response(prog, {"u": u}, 50.0, outputs=["y"])["y"][:, :8]
    assert np.max(np.abs(y - ref)) <= 1e-6 * np.max(np.abs(ref))
    assert linear_model(prog.specs[0].data["prm"], 50.0).nstates == 24


def test_a_start_off_centre_begins_with_the_settled_fluxes():
    """Started at s = g0 / 2 with the lag on, the fluxes start at their settled i0 / g: the
    pull over the first short tick is Eq. 2.40's at that gap (not the centred flux's zero
    net force), as without the lag (tests/test_nl_rotor.py's stiffening test)."""
    g0, i0, k = 5e-4, 1.0, 2e-6
    rot = rotor(g_m_s2=0.0, backup={"clearance_m": 4.9e-4},
                actuator={"gap_m": g0, "bias_a": i0, "k_mag_n_m2_a2": k, "eddy_tau_s": 1e-3})
    dt, s = 1e-7, g0 / 2
    y = run(rot, 2, dt, substeps=2, initial={"xc_m": s}, power=1.0)
    force_per_plane = (y[1, 0] - s) * 2 / dt**2 * rot.m_kg / 2
    f_law = k * i0**2 * (1 / (g0 - s) ** 2 - 1 / (g0 + s) ** 2)
    assert force_per_plane == pytest.approx(f_law, rel=1e-3)


def test_eddy_time_constant_is_validated():
    p = rotor().params()
    b = LoopBuilder(1e-4)
    b.signal("u", 5)
    with pytest.raises(ConfigError, match="eddy_tau_s"):
        b.nl_rotor("R", dict(p, eddy_tau_s=-1e-3), u="u", y="y")


def test_scenario_eddy_time_constant_is_validated():
    """``[actuator] eddy_time_constant_s``: negative refused by the table, shorter than one
    RK4 substep refused naming the field, before any simulation."""
    from amblab.runner import build_loop
    from amblab.scenario import example_text, load_scenario

    text = example_text("rotor-drop")
    with pytest.raises(ScenarioError, match="eddy_time_constant_s"):
        load_scenario(text.replace("coil_r_ohm = 1.0", "coil_r_ohm = 1.0\n"
                                   "eddy_time_constant_s = -1e-3"))
    scn = load_scenario(text.replace("coil_r_ohm = 1.0", "coil_r_ohm = 1.0\n"
                                     "eddy_time_constant_s = 1e-6"))
    with pytest.raises(ScenarioError, match=r"actuator\.eddy_time_constant_s.*substep"):
        build_loop(scn)

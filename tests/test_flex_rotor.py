"""The flexible rotor block ``flex_rotor`` (issue 25) without ROSS: its linearization against
its python-control twin (what certification reads), the rigid-body mode's free fall, and
bad parameters refused naming the field. The ROSS rotor's tests: tests/test_ross_drop.py."""

from __future__ import annotations

import math

import numpy as np
import pytest

from _block_cases import flex_case_rotor
from amblab.errors import ConfigError
from amblab.sim import LoopBuilder, simulate
from amblab.sim.certify import linearized
from amblab.sim.lti import lti_response


def _prog(rot, substeps=10, dt=1e-4):
    b = LoopBuilder(dt)
    b.signal("u", 5)
    b.flex_rotor("R", rot.params(), u="u", y="y", substeps=substeps)
    return b.build()


@pytest.mark.parametrize("nonlinear", [True, False])
def test_linearized_block_is_its_python_control_twin(nonlinear):
    """Certification's stand-in (active = 0: k_i i + k_x s at the nodes, the pairs' current
    loop for the nonlinear law, the gyroscopic term at 50 Hz) integrated by RK4 against
    python-control's exact ZOH of the same linear equations, open loop for 20 ms: plane,
    sensor and current outputs."""
    n = 200
    prog = linearized(_prog(flex_case_rotor(nonlinear), substeps=20))  # the coils: 1e4 rad/s
    u = np.zeros((n, 5))
    u[:, :4] = 1e-3 * np.random.default_rng(3).standard_normal((n, 4))
    y = simulate(prog, n, exo={"u": u}, speed_hz=50.0, theta_rad=0.0)["y"][:, :12]
    ref = lti_response(prog, {"u": u}, 50.0, outputs=["y"])["y"][:, :12]
    for a, b in ((0, 8), (8, 12)):   # displacements [m], currents [A]
        assert np.max(np.abs(ref[:, a:b])) > 0
        assert np.max(np.abs(y[:, a:b] - ref[:, a:b])) <= 1e-6 * np.max(np.abs(ref[:, a:b]))


def test_unpowered_rigid_body_falls_freely_to_the_clearance():
    """From rest at the centre, unpowered (the linear law: no force without power), no spin:
    only the y-translation mode moves (f_g has no other component), so both planes reach
    c_b at sqrt(2 c_b / g) (1e-4)."""
    rot = flex_case_rotor(nonlinear=False)
    n, dt, cb, g = 100, 1e-4, rot.backup.clearance_m, rot.g_m_s2
    y = simulate(_prog(rot), n, exo={"u": np.zeros((n, 5))})["y"]
    t = np.arange(n) * dt
    for col in (1, 3):
        k = int(np.argmax(y[:, col] < -cb))
        c = np.polyfit(t[k - 3:k], y[k - 3:k, col], 2)
        c[-1] += cb
        r = np.roots(c).real
        t_c = r[np.argmin(np.abs(r - t[k - 1]))]
        assert abs(t_c / math.sqrt(2 * cb / g) - 1) <= 1e-4


def test_bad_parameters_are_refused_naming_the_field():
    p = flex_case_rotor().params()
    b = LoopBuilder(1e-4)
    b.signal("u", 5)
    with pytest.raises(ConfigError, match="clearance_m"):
        b.flex_rotor("R", dict(p, clearance_m=6e-4), u="u", y="y")
    with pytest.raises(ConfigError, match="k_modal"):
        b.flex_rotor("R", dict(p, k_modal=np.eye(5)), u="u", y="y")
    with pytest.raises(ConfigError, match="t_plane"):
        b.flex_rotor("R", dict(p, t_plane=np.ones((3, 6))), u="u", y="y")
    with pytest.raises(ConfigError, match="gap_m"):
        b.flex_rotor("R", dict(p, gap_m=[5e-4]), u="u", y="y")
    with pytest.raises(ConfigError, match="substeps"):
        b.flex_rotor("R", p, u="u", y="y", substeps=3)
    with pytest.raises(ConfigError, match="initial.eta"):
        b.flex_rotor("R", p, u="u", y="y", initial={"eta": [0.0, 1.0]})
    with pytest.raises(ConfigError, match="inputs"):
        b.flex_rotor("R", p, u="u[0:4]", y="y")
        b.build()


def test_rolling_backward_whirl_in_a_fixed_race_at_omega_r_over_cb():
    """No gravity, race fixed (J_r = 0), mu 0.3, 1 Hz spin held, started against the race at
    the rolling speed: the planes whirl backward at -Omega R / c_b (-80 Hz, R = 20 mm, c_b
    = 0.25 mm) within 2 %, the bending mode (300 Hz) along."""
    from dataclasses import replace

    rot = flex_case_rotor(nonlinear=False)
    cb, r_rot, f_spin = rot.backup.clearance_m, 0.02, 1.0
    rot.g_m_s2 = 0.0
    rot.backup = replace(rot.backup, k_c=1e8, mu=0.3, r_rotor_m=r_rot, j_race_kg_m2=0.0)
    rot.backup = rot.backup.with_zeta(0.2, 1.0)     # half the 2 kg rotor per plane
    rot.unbalance_kg_m = [0.0, 0.0]
    v0 = -2 * math.pi * f_spin * r_rot
    sq = math.sqrt(2.0)          # the translation modes: x = eta / sqrt(m)
    b = LoopBuilder(1e-4)
    b.signal("u", 5)
    b.flex_rotor("R", rot.params(), u="u", y="y", substeps=10,
                 initial={"eta": [sq * cb, 0, 0, 0, 0, 0], "eta_dot": [0, 0, sq * v0, 0, 0, 0]})
    n = 3000
    y = simulate(b.build(), n, exo={"u": np.zeros((n, 5))}, speed_hz=f_spin)["y"]
    w_expect = 2 * math.pi * f_spin * r_rot / cb          # [rad/s], backward
    for col in (0, 2):
        phi = np.unwrap(np.arctan2(y[:, col + 1], y[:, col]))
        late = slice(1500, n)
        w = np.polyfit(np.arange(n)[late] * 1e-4, phi[late], 1)[0]
        assert w < 0
        assert abs(-w / w_expect - 1) <= 0.02


def test_one_hertz_bounce_without_damping_or_friction_returns_the_energy():
    """Hertz contact (k_c 1e10 N/m^1.5, no Hunt-Crossley damping), modal damping 0, mu 0, no
    spin: dropped from rest, after one bounce the energy (kinetic + strain + gravity, from the
    modal state) is back to 0 to 1e-6 of m g c_b."""
    from dataclasses import replace

    from amblab.sim.blocks.flex_rotor import output_spans
    from amblab.sim.simulate import initial_state

    rot = flex_case_rotor(nonlinear=False)
    rot.modal = {**rot.modal, "c_modal": np.zeros((6, 6))}
    rot.backup = replace(rot.backup, law="hertz", k_c=1e10, d_c=0.0, mu=0.0)
    rot.unbalance_kg_m = [0.0, 0.0]
    b = LoopBuilder(1e-4)
    b.signal("u", 5)
    b.flex_rotor("R", rot.params(), u="u", y="y", substeps=20)
    prog = b.build()
    st = initial_state(prog)
    n = 160
    y = simulate(prog, n, exo={"u": np.zeros((n, 5))}, state=st)["y"]
    a, c = output_spans(2)["penetration"]
    assert np.any(y[:, a:c] > 0) and np.all(y[-10:, a:c] <= 0)   # one bounce, then aloft
    x = st.state[prog.state_slices["R"][0][0]:]
    eta, v = x[:6], x[6:12]
    e = 0.5 * v @ v + 0.5 * eta @ rot.modal["k_modal"] @ eta + \
        rot.g_m_s2 * rot.modal["f_gravity"] @ eta
    assert abs(e) <= 1e-6 * rot.modal["mass_kg"] * rot.g_m_s2 * rot.backup.clearance_m

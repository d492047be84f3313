"""The nonlinear rotor's adaptive step (issue 25, item 4): the Dormand-Prince 5(4) pair with
step-size control inside the block, against scipy's tableau, the analytic results of the
issue (free fall, one bounce, restitution, rolling whirl), the DOP853 reference with located
contact events, the fixed RK4 of the same scenario, and the refusals of bad settings.

The C engine's equality with the numba step is the block case ``nl_rotor_adaptive``
(tests/_block_cases.py: test_codegen, test_c_engine, test_kernel_files, test_specialize).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import RK45

import amblab
from amblab.errors import ConfigError, ScenarioError
from amblab.plants.drop import xu2017_drop_rotor
from amblab.scenario import example_text, scenario_from_dict
from amblab.sim import LoopBuilder, simulate
from amblab.sim.blocks import nl_rotor as nl
from amblab.studies.drop_reference import adaptive_drop, kernel_drop
from amblab.studies.drop_table import drop_table
from test_nl_rotor import CB, Y_A, G, _quad_root, rotor


def run(rot, n, dt=1e-4, initial=None, speed_hz=0.0, rtol=1e-6, atol=1e-12):
    b = LoopBuilder(dt)
    b.signal("u", 5)
    b.nl_rotor("R", rot.params(), u="u", y="y", initial=initial, method="adaptive",
               rtol=rtol, atol=atol)
    return simulate(b.build(), n, exo={"u": np.zeros((n, 5))}, speed_hz=speed_hz,
                    theta_rad=0.0)["y"]


def test_the_pair_is_scipys_dormand_prince_5_4():
    """The block's tableau (Hairer, Norsett & Wanner Table 5.2) is scipy's RK45: its a and
    b, and e = b - b_hat the negative of scipy's E (b_hat - b)."""
    assert np.allclose(nl._DP_A[1:, :6][:5, :5], RK45.A[1:, :5], rtol=0, atol=1e-16)
    assert np.allclose(nl._DP_B[:6], RK45.B, rtol=0, atol=1e-16) and nl._DP_B[6] == 0
    assert np.allclose(nl._DP_E, -RK45.E, rtol=0, atol=1e-16)
    assert np.allclose(nl._DP_A[6, :6], RK45.B, rtol=0, atol=1e-16)   # FSAL row
    assert np.allclose(nl._DP_A.sum(axis=1), RK45.C.tolist() + [1.0], atol=1e-15)


def test_free_fall_reaches_the_backup_bearing_in_sqrt_2cb_over_g():
    dt = 1e-4
    y = run(rotor(g_m_s2=G), 100, dt)[:, Y_A]
    k = int(np.argmax(y < -CB))
    t = np.arange(len(y)) * dt
    t_c = _quad_root(t[k - 3:k], y[k - 3:k], -CB)
    assert abs(t_c / math.sqrt(2 * CB / G) - 1) <= 1e-4


def test_one_elastic_bounce_conserves_energy_at_rtol_1e_8():
    dt = 1e-4
    y = run(rotor(g_m_s2=G), 200, dt, rtol=1e-8, atol=1e-14)[:, Y_A]
    t = np.arange(len(y)) * dt
    k_out = int(np.argmax(y < -CB)) + int(np.argmax(y[np.argmax(y < -CB):] > -CB))
    top = k_out + int(np.argmax(y[k_out:k_out + 120]))
    c = np.polyfit(t[top - 1:top + 2], y[top - 1:top + 2], 2)
    assert abs(c[2] - c[1] ** 2 / (4 * c[0])) / CB <= 1e-6


@pytest.mark.parametrize("zeta", [0.05, 0.2])
def test_damped_linear_contact_has_the_restitution_of_its_damping_ratio(zeta):
    dt, v_in = 1e-4, 0.1
    rot = rotor(g_m_s2=0.0)
    rot.backup = rot.backup.with_zeta(zeta, rot.plane_mass_kg())
    y = run(rot, 120, dt, initial={"yc_m": -CB + 1e-6, "vy_m_s": -v_in})[:, Y_A]
    k = int(np.argmax(y[5:] > -CB)) + 5 + 2
    v_out = (y[k + 1] - y[k]) / dt
    e = math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))
    assert abs(v_out / v_in / e - 1) <= 0.01


def test_rolling_backward_whirl_in_a_fixed_race_at_omega_r_over_cb():
    f_spin, r_rot, n = 1.0, 0.02, 2000
    rot = rotor(g_m_s2=0.0, backup={"k_c": 1e8, "mu": 0.3, "r_rotor_m": r_rot})
    rot.backup = rot.backup.with_zeta(0.2, rot.plane_mass_kg())
    y = run(rot, n, 1e-4, speed_hz=f_spin,
            initial={"xc_m": CB, "vy_m_s": -2 * math.pi * f_spin * r_rot})
    phi = np.unwrap(np.arctan2(y[:, Y_A], y[:, 0]))
    late = slice(n // 2, n)
    w = np.polyfit(np.arange(n)[late] * 1e-4, phi[late], 1)[0]
    assert w < 0
    assert abs(-w / (2 * math.pi * f_spin * r_rot / CB) - 1) <= 0.02


@pytest.fixture(scope="module")
def xu_drop():
    """The unpowered drop of the Xu rotor (100 Hz, unbalance), 20 ms, its DOP853 reference."""
    xu = xu2017_drop_rotor()
    u = 0.5 * xu.m_kg * 5e-6
    p = replace(xu, unbalance_kg_m=(u, u), unbalance_b_phase_rad=math.pi / 3).params()
    ref = adaptive_drop(p, 100.0, 0.02, 1e-4, method="DOP853", rtol=1e-12, atol=1e-16)
    return p, ref


def test_the_adaptive_step_converges_to_the_located_dop853_reference(xu_drop):
    """First contact near 6 ms, then bounces: the error falls with rtol (measured 4.5e-11,
    6.2e-13, 5.4e-14 m at rtol 1e-6, 1e-8, 1e-9 over 40 ms), the block's evaluations grow."""
    p, ref = xu_drop
    assert ref["events"] >= 2
    err, nfev = {}, {}
    for rt in (1e-6, 1e-9):
        k = kernel_drop(p, 100.0, 0.02, 1e-4, method="adaptive", rtol=rt, atol=rt * 1e-6)
        err[rt] = float(np.max(np.abs(k["planes_m"] - ref["planes_m"])))
        nfev[rt] = k["nfev"]
        assert k["forced"] == 0
        assert 0 < k["err_m"] < 1e-9
    assert err[1e-6] < 1e-9             # 0.0005 % of the 0.2 mm clearance
    assert err[1e-9] < 1e-11 and err[1e-9] < err[1e-6] / 10
    assert nfev[1e-9] > nfev[1e-6]


def test_bad_settings_of_the_block_are_refused_naming_the_field():
    p = rotor().params()
    b = LoopBuilder(1e-4)
    b.signal("u", 5)
    for kw, field in [({"method": "rk5"}, "method"), ({"rtol": 0.0}, "rtol"),
                      ({"rtol": 1.0}, "rtol"), ({"atol": 0.0}, "atol"),
                      ({"atol": math.nan}, "atol"), ({"max_substeps": 0}, "max_substeps"),
                      ({"max_substeps": 2.5}, "max_substeps"),
                      ({"max_substeps": True}, "max_substeps")]:
        kw = {"method": "adaptive", **kw}
        with pytest.raises(ConfigError) as exc:
            b.nl_rotor("R", p, u="u", y="y", **kw)
        assert exc.value.field == f"nl_rotor R.{field}", kw


def _drop(integration=None, duration_s=0.2, **sim) -> dict:
    d = tomllib.loads(example_text("rotor-drop"))
    d["simulation"]["duration_s"] = duration_s
    d["simulation"].pop("substeps")
    d["simulation"].update(sim)
    d["analysis"] = {"orders": [1], "signals": ["y"]}
    if integration is not None:
        d["integration"] = integration
    return d


@pytest.mark.parametrize("integration, sim, field, words", [
    ({"method": "dopri"}, {}, "integration.method", "'adaptive'"),
    ({"method": "adaptive", "substeps": 10}, {}, "integration.substeps", "no substeps"),
    ({"method": "adaptive"}, {"substeps": 10}, "simulation.substeps", "no substeps"),
    ({"method": "rk4", "rtol": 1e-6}, {}, "integration.rtol", "adaptive' only"),
    ({"substeps": 10}, {"substeps": 10}, "integration.substeps", "not both"),
    ({"substeps": 5}, {}, "integration.substeps", "even"),
    ({"method": "adaptive", "rtol": 2.0}, {}, "integration.rtol", "1e-14"),
    ({"method": "adaptive", "atol": -1.0}, {}, "integration.atol", "(0, 1]"),
    ({"method": "adaptive", "max_substeps": 0}, {}, "integration.max_substeps", "[1, 1e+06]"),
    ({"method": "adaptive", "tol": 1e-6}, {}, "integration", "tol"),
])
def test_bad_integration_tables_are_refused_naming_the_field(integration, sim, field, words):
    with pytest.raises(ScenarioError) as exc:
        scenario_from_dict(_drop(integration, **sim))
    assert exc.value.field.startswith(field)
    assert words in str(exc.value)


def test_an_integration_table_without_contact_is_refused():
    d = _drop({"method": "adaptive"})
    for k in ("limits", "event", "actuator", "backup_bearing"):
        d.pop(k)
    with pytest.raises(ScenarioError) as exc:
        scenario_from_dict(d)
    assert exc.value.field == "integration" and "touchdown" in str(exc.value)


def test_the_scenario_runs_adaptive_and_agrees_with_rk4_through_the_first_impact():
    """rotor-drop to 0.12 s (power lost at 0.1 s, first contact near 0.1064 s) with
    [integration] method = "adaptive": the plane displacements equal the default RK4 run's
    (10 substeps, a second method) to 1e-9 m (5e-6 of the clearance) before the bounces
    diverge (a drop is chaotic), and the run says how it was integrated."""
    base = amblab.run(_drop(None, duration_s=0.12))
    assert base.meta["contact"]["integration"]["method"] == "rk4"
    res = amblab.run(_drop({"method": "adaptive", "rtol": 1e-8, "atol": 1e-14},
                           duration_s=0.12))
    ig = res.meta["contact"]["integration"]
    assert ig["method"] == "adaptive" and ig["rtol"] == 1e-8
    ya = np.asarray(res.signals["plane_displacement"])
    yb = np.asarray(base.signals["plane_displacement"])
    n = np.asarray(res.signals["contact_force"])
    assert np.any(n > 0)                                   # the first impact is in it
    assert np.max(np.abs(ya - yb)) < 1e-9       # measured 7.1e-12 m
    table = drop_table(res)
    assert "Dormand-Prince 5(4)" in table["integration"]
    assert 0 < table["max_error_estimate_m"] < 1e-8

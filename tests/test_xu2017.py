"""The xu-2017 example end to end (runner, plug-ins, variants, post-run table): the issue's
acceptance numbers, the 'before' level against an independent python-control model, whole
revolutions at 148.6 us, and the printed design refused before simulation."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from amblab.analysis.harmonics import harmonics
from amblab.errors import ScenarioError, UnstableDesignError
from amblab.runner import build_loop, run
from amblab.scenario import example_text, load_scenario
from amblab.sim.lti import assemble_lti

TEXT = example_text("xu-2017")


def _single(text: str) -> str:
    """The base run alone (no [[variant]], no reference run)."""
    text = re.sub(r"\[\[variant\]\][\s\S]*", "", text)
    return re.sub(r"\nreference_run = .*", "", text)


@pytest.fixture(scope="module")
def res(example_run):
    """The shipped example's run (the one the CLI example test checks, made once)."""
    return example_run("xu-2017")[1]


def _supp(r):
    return r.tables["xu2017_force_db"]["suppression_db"]


def test_suppression_with_the_papers_gains(res):
    s = _supp(res)
    assert s["fx"][0] >= 30.0 and s["fx"][1] >= 8.0           # paper (sim.): 33.1, 11.1 dB
    assert s["palpha"][0] >= 17.0 and s["palpha"][1] >= 5.0   # paper (sim.): 19.6, 7.3 dB
    assert s["fx"][2] > 0.0                                    # 5x: some, limited by F_L


def test_insensitive_to_amplifier_gain_and_bandwidth(res):
    amp = {k: v for k, v in res.variants.items() if k.startswith("amplifier")}
    assert len(amp) == 4
    for name, r in amp.items():
        assert _supp(r)["fx"][0] >= 27.0, name
        assert max(r.meta["certificate"]["spectral_radius"]) < 1.0, name
        assert max(r.meta["certificate"]["spectral_radius_before_switch_on"]) < 1.0, name


def test_comparison_against_the_stabilizer_only_run(res):
    # the lead's comparison table: same window, method vs no plug-ins at all (Figs. 8-9 a/b)
    cmp = res.tables["comparison"]
    assert cmp["reference"] == "stabilizer only"
    change = cmp["db_change"]["after"]["z"]["nominal amplifiers"]
    assert change["fx"]["1"] <= -30.0 and change["fx"]["3"] <= -8.0
    assert change["palpha"]["1"] <= -17.0 and change["palpha"]["3"] <= -5.0
    ref = res.variants["stabilizer only"].tables["xu2017_force_db"]["windows"]
    # without plug-ins the two windows agree (steady state before 0.2 s)
    np.testing.assert_allclose(ref["before"]["fx"][:1], ref["after"]["fx"][:1], atol=0.2)


def test_windows_hold_whole_revolutions_at_148_6_us(res):
    dt = 148.6e-6
    assert not float(1 / (200.0 * dt)).is_integer()            # 33.65 samples a revolution
    for name, w in res.tables["xu2017_force_db"]["windows"].items():
        revs = w["revolutions"]
        # short of a whole number by less than one sample step
        assert 0 <= math.ceil(revs) - revs < 200.0 * dt + 1e-9, name
        assert round(revs) >= 59


def test_before_level_matches_the_python_control_loop(res):
    # stabilizer-only loop at 200 Hz assembled with python-control (gates off), driven by the
    # static imbalance force: steady-state f_x amplitude at 1x
    loop = build_loop(load_scenario(TEXT))
    sys = assemble_lti(loop.program, 200.0, outputs=["z"], t_s=0.0)
    om = 2 * math.pi * 200.0
    z = np.exp(1j * om * loop.program.dt)
    h = sys.C @ np.linalg.solve(z * np.eye(sys.nstates) - sys.A, sys.B) + sys.D
    # exogenous order: d_out (8), d_sens (8), d_in (8: Fx, Pbeta, Fy, mPalpha, noise)
    fx_in, fy_in = 16 + 0, 16 + 2
    me = 57.0 * 5e-6
    # forward force pair me om^2 (cos, sin)(theta + chi) -> phasors (1, -j) / 2 each
    fx = (h[0, fx_in] * 1.0 + h[0, fy_in] * (-1j)) * me * om ** 2 * np.exp(1j * math.pi / 3)
    want_db = 20 * np.log10(abs(fx))
    got_db = res.tables["xu2017_force_db"]["windows"]["before"]["fx"][0]
    assert got_db == pytest.approx(want_db, abs=0.1)
    # the paper prints 41.7 dB: we do not reproduce it (see notes/issue4.md)
    assert 3.0 < 41.7 - got_db < 4.5


def test_printed_design_fails_certification_before_simulation():
    text = _single(TEXT).replace('fix = "harmonic_highpass"', 'fix = "none"')
    with pytest.raises(UnstableDesignError, match="spectral radius"):
        run(text)


def test_plugins_refuse_the_wrong_injection_point():
    text = TEXT.replace('type = "xu_gnf"', 'type = "xu_gnf"\ninject = "control"')
    with pytest.raises(ScenarioError, match="inject"):
        build_loop(load_scenario(text))


def test_transmitted_force_harmonics_from_recorded_signals(res):
    # the table's 1x level equals a direct fit of the recorded z over the same window
    w = next(w for w in res.windows if w.name == "after")
    span, _ = res.window_span(w)
    c = harmonics(res.signals["z"][span, 0], res.theta_rad[span], [1, 3, 5])
    assert 20 * np.log10(abs(c[0])) == pytest.approx(
        res.tables["xu2017_force_db"]["windows"]["after"]["fx"][0], abs=1e-9)


def test_runner_loop_equals_the_python_level_loop_and_rc_table(res):
    from amblab.plugins.repetitive.xu2017 import build_xu_loop, xu2017_config
    from amblab.plugins.repetitive.xu2017_analysis import rc_sensitivity_exact
    from amblab.sim.certify import certify

    cert = certify(build_xu_loop(xu2017_config(fix=True)).program, [200.0], t_on_s=1.0)
    assert res.meta["certificate"]["spectral_radius"][0] == pytest.approx(
        cert.spectral_radius[0], abs=1e-9)
    tab = res.tables["xu2017_rc_analysis"]
    exact = rc_sensitivity_exact(xu2017_config(fix=True))
    np.testing.assert_allclose(tab["sensitivity_db"]["exact"]["translation"],
                               exact["translation"], atol=1e-9)
    assert all(r < 1.0 for r in tab["regeneration_at_orders"])
    # the variants' tables see their own (mismatched) amplifier
    lo = res.variants["amplifier gain -20%"].tables["xu2017_rc_analysis"]
    assert lo["sensitivity_db"]["exact"]["translation"][0] > exact["translation"][0] + 0.5


def test_eq13_feedforward_alone_is_sensitive_to_the_amplifier_gain():
    # Figs. 3-4 (GNF + Eq. 13 voltage feed-forward, no RC): the paper's motivation for the RC
    base = _single(TEXT).replace(
        'tables = ["xu2017_force_db", "xu2017_rc_analysis"]', 'tables = ["xu2017_force_db"]')
    ff = base.replace('fix = "harmonic_highpass"', 'method = "ff"')
    low = ff.replace('preset = "xu2017" ', 'preset = "xu2017"\namplifier_gain_scale = 0.8\n#', 1)
    nominal = _supp(run(ff))["fx"][0]
    mismatched = _supp(run(low))["fx"][0]
    assert nominal > 25.0
    assert mismatched < 27.0 and mismatched < nominal - 6.0     # the RC keeps >= 27 dB


@pytest.mark.parametrize("old, new, field", [
    ("gnf = 0 ", "gnf = 3 ", "plugin[1].gnf"),
    ("k_cr = 960.0", "k_cr = -960.0", "plugin[1].k_cr"),
    ('\nfix = "harmonic_highpass"', '\nfix = "maybe"', "plugin[1].fix"),
    ("xi_rad_s = 297.2", "xi_rad_s = 2.0e6", "plugin[0].xi_rad_s"),
    ("speed_hz = 200.0", "speed_hz = 0.0", "plugin[1].speed_hz"),
])
def test_bad_plugin_input_names_the_field(old, new, field):
    text = _single(TEXT)
    assert old in text
    with pytest.raises(ScenarioError) as err:
        build_loop(load_scenario(text.replace(old, new, 1)))
    assert err.value.field == field


def test_example_disturbances_are_eq1_and_eq2_of_table1():
    from amblab.plants.rigid_rotor import imbalance_forces, runout_signals, xu2017_params

    loop = build_loop(load_scenario(TEXT))
    th, sp = loop.theta_rad, loop.speed_hz
    ref = imbalance_forces(th, sp, xu2017_params(), 5e-6, math.pi / 3, 2.8e-5, -math.pi / 3)
    np.testing.assert_allclose(loop.exo["d_in"][:, :4], ref, rtol=0, atol=1e-9)
    ro = runout_signals(th, {3: (4.0, 4 * math.pi / 3, 5.0, 11 * math.pi / 6),
                             5: (1.0, 9 * math.pi / 5, 2.0, math.pi / 5)})
    np.testing.assert_allclose(loop.exo["d_sens"][:, :4], ro, rtol=0, atol=1e-9)
    assert np.std(loop.exo["d_in"][:, 4:]) == pytest.approx(0.01, rel=0.02)   # variance 1e-4


def test_table_has_the_eq_21_23_estimate_beside_the_true_force(res):
    # the paper's FFTs are of the force estimated from the sensors and currents (Eq. 21-23),
    # which carries k_x times the sensor runout: equal at 1x (no 1x runout), not at 3x
    after = res.tables["xu2017_force_db"]["windows"]["after"]
    assert abs(after["fx_est"][0] - after["fx"][0]) < 0.01
    assert abs(after["palpha_est"][0] - after["palpha"][0]) < 0.01
    assert abs(after["fx_est"][1] - after["fx"][1]) > 3.0        # measured: 6.5 dB
    assert "fx_est" in res.tables["xu2017_force_db"]["suppression_db"]

"""Okada, Nagai & Karino: plant, Eq. 4 PID, and the paper's claims on the built-in examples."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

import amblab
from amblab.errors import ConfigError, ScenarioError
from amblab.plants import pd_closed_loop, single_axis_plant, single_axis_ss
from amblab.plants.presets import PLANT_PRESETS
from amblab.scenario import example_text
from amblab.stabilizers import design_pid, design_pid_eq4

M, KF, Q, KX, KP, KD = 0.403, 2.104, 1000.0, 4000.0, 4000.0, 25.0


def test_plant_has_the_negative_stiffness_of_eq_1():
    s = single_axis_ss(M, KF, KX, Q)
    # open loop: m s^2 - k_x = 0 -> s = +/- sqrt(k_x / m) (Eq. 2 as printed would give 0, 0)
    np.testing.assert_allclose(sorted(np.linalg.eigvals(s.A).real),
                               [-math.sqrt(KX / M), math.sqrt(KX / M)], rtol=1e-12)
    # static gains: y/f_d = q/(-k_x) (unstable static balance), y/u = K_f q/(-k_x)
    g = control.dcgain(s)
    np.testing.assert_allclose(np.ravel(g), [KF * Q / -KX, Q / -KX], rtol=1e-12)
    p = PLANT_PRESETS["okada"]({"preset": "okada", "output": "m"})
    assert p.output_units == ["m"] and float(p.statespace().C[0, 0]) == 1.0
    with pytest.raises(ScenarioError, match="plant.output"):
        PLANT_PRESETS["okada"]({"preset": "okada", "output": "mm"})
    with pytest.raises(ConfigError, match="m_kg"):
        single_axis_ss(-1.0, KF, KX)


def test_pd_closed_loop_eq_5_corrected_is_the_analytic_second_order():
    s = pd_closed_loop(M, KF, KX, KP, KD, Q)
    ref = np.roots([M, KF * KD, KF * KP - KX])      # m s^2 + K_f K_d s + (K_f K_p - k_x)
    np.testing.assert_allclose(sorted(np.linalg.eigvals(s.A), key=np.imag),
                               sorted(ref, key=np.imag), rtol=1e-12)
    wn = math.sqrt((KF * KP - KX) / M)
    assert wn / (2 * math.pi) == pytest.approx(16.7, abs=0.05)
    # the printed Eq. 5 signs give an unstable matrix for these positive gains
    printed = np.array([[0.0, 1.0], [KF * KP / M, KF * KD / M]])
    assert np.max(np.linalg.eigvals(printed).real) > 0


def test_eq4_pid_derivative_is_design_pid_with_the_mapped_time_constant():
    dt, td = 1e-4, 2e-4
    c4 = design_pid_eq4(KP, 0.0, KD, td, dt, sensor_gain=Q)
    a = math.exp(-dt / td)
    c_be = design_pid(KP / Q, 0.0, KD / Q, dt * a / (1 - a), dt)
    f = np.array([0.5, 20.0, 500.0, 4000.0])
    z = np.exp(2j * np.pi * f * dt)
    np.testing.assert_allclose(c4(z).ravel(), c_be(z).ravel(), rtol=1e-12)
    # low frequency: K_p + K_d s (Eq. 3) per volt of sensor signal
    s = 2j * np.pi * 0.5
    assert c4(np.exp(s * dt)).item() == pytest.approx((KP + KD * s) / Q, rel=1e-4)
    # Eq. 4 with the printed gain K_d/T would be 1/(1 - a) = 2.54x too much derivative
    assert 1 / (1 - a) == pytest.approx(2.541, abs=1e-3)
    # the integrator of Eq. 4 has no feed-through: K_i T / (z - 1)
    ci = design_pid_eq4(1.0, 0.35, 0.0, td, dt)
    assert float(ci.D[0, 0]) == 1.0 and float(ci.B[0, 0]) == dt


def _db(res, run, window, signal, ch, order):
    return res.tables["comparison"]["db"][window][signal][run][ch][str(order)]


@pytest.fixture(scope="module")
def turn_on(example_run):
    """The shipped example's run (the one the CLI example test checks, made once)."""
    return example_run("okada-turn-on")[1]


@pytest.fixture(scope="module")
def speeds(example_run):
    return example_run("okada-speeds")[1]


def test_turn_on_at_20hz_falls_40db_within_10_revolutions_without_more_control(turn_on):
    # Fig. 6: the 1x unbalance response before switch-on and 10 revolutions after
    drop = _db(turn_on, "N = 15", "after 10 rev", "y", "x", 1) - \
        _db(turn_on, "N = 15", "before", "y", "x", 1)
    assert drop < -40
    conv = turn_on.tables["convergence_s"]["plugin0"]["y"]["x"]
    assert conv is not None and conv * 20.0 < 10        # revolutions to the 5 % band
    # "without increasing the actuating signal": RMS and 1x of u do not grow
    summ = {w["name"]: w for w in turn_on.summary()["windows"]}
    assert summ["after 10 rev"]["signals"]["u"]["u"]["rms"] <= \
        summ["before"]["signals"]["u"]["u"]["rms"]
    cert = turn_on.meta["certificate"]
    assert max(cert["spectral_radius"]) < 1


def test_pid_case_of_fig_8_also_falls_40db(turn_on):
    pid = turn_on.variants["PID, N = 15"]
    assert pid.meta["plugin_reports"][0]["angular_rc"]["internal_model"] == "no_dc"
    drop = _db(turn_on, "PID, N = 15", "after 10 rev", "y", "x", 1) - \
        _db(turn_on, "PID, N = 15", "before", "y", "x", 1)
    assert drop < -40
    assert max(pid.meta["certificate"]["spectral_radius"]) < 1


def test_residual_higher_harmonics_fall_as_n_grows(turn_on):
    runs = {"N = 15": 15, "N = 30": 30, "N = 60": 60}
    stair, resid = [], []
    for run, n in runs.items():
        r = turn_on if run == "N = 15" else turn_on.variants[run]
        row = r.tables["residual_harmonics"]["steady"]["u"]["u"]
        stair.append(row["staircase_orders"][str(n - 1)])
        resid.append(row["residual_rms"])
    # a held (staircase) 1x correction has images at orders k N +/- 1 of about 1/(N - 1) of
    # its amplitude: halved by each doubling of N
    assert stair[0] > 1.8 * stair[1] and stair[1] > 1.8 * stair[2]
    assert resid[0] > resid[1] > resid[2]


def test_20hz_design_still_rejects_40db_at_15_and_25hz(speeds):
    for f in ("15 Hz", "20 Hz", "25 Hz"):
        drop = _db(speeds, f, "after", "y", "x", 1) - _db(speeds, f"{f} PD only", "after",
                                                           "y", "x", 1)
        assert drop < -40, f


def test_ramp_angle_domain_rms_is_10x_below_the_fixed_delay_controller(example_run):
    res = example_run("okada-ramp")[1]
    rms = res.tables["comparison"]["rms"]["ramp"]["y"]
    assert rms["time-domain RC"]["x"] > 10 * rms["angular RC"]["x"]
    assert rms["PD only"]["x"] > 10 * rms["angular RC"]["x"]


STOP = example_text("okada-turn-on").split("[[variant]]")[0]
STOP = STOP.replace("""[speed]
type = "constant"
speed_hz = 20.0""", """[speed]
type = "piecewise"
start_hz = 20.0
[[speed.segment]]
hold_s = 1.0
[[speed.segment]]
ramp_s = 1.0
to_hz = 0.0
[[speed.segment]]
hold_s = 0.3
[[speed.segment]]
ramp_s = 0.3
to_hz = -5.0
[[speed.segment]]
hold_s = 0.3
[[speed.segment]]
ramp_s = 0.3
to_hz = 0.0
[[speed.segment]]
ramp_s = 1.0
to_hz = 20.0
[[speed.segment]]
hold_s = 1.5""").replace("duration_s = 2.0          # 40 revolutions at 20 Hz",
                         "duration_s = 5.7").replace("on_s = 0.5", "on_s = 0.2")
STOP = STOP.split("[[analysis.window]]")[0].replace('tables = ["residual_harmonics"]', "") + """
[[analysis.window]]
name = "before stop"
start_s = 0.6
end_s = 1.0
[[analysis.window]]
name = "back at 20 Hz"
start_s = 5.2
end_s = 5.7
"""


def test_stop_reverse_and_back_no_divergence_zero_output_bounded_error():
    res = amblab.run(STOP + """
[[variant]]
name = "PD only"
plugin = []
simulation = { dt_s = 1.0e-4, duration_s = 5.7, record = ["y", "u"] }
[[variant]]
name = "hold"
[[variant.plugin]]
type = "angular_rc"
inject = "control"
on_s = 0.2
speed_hz = 20.0
gated = "hold"
""")
    t = res.time_s
    sp = res.speed_hz
    y = res.signals["y"][:, 0]
    w = res.signals["w0"][:, 0]
    assert np.all(np.isfinite(y))
    pd_peak = np.max(np.abs(res.variants["PD only"].signals["y"][:, 0]))
    # bounded: after convergence never above the PD-only peak; no static error at the stop
    assert np.max(np.abs(y[t > 0.6])) < pd_peak
    stop = (t > 2.0) & (t < 2.3)
    assert np.max(np.abs(y[stop])) < 1e-3 * pd_peak
    # below min_speed_hz = 10 Hz and in reverse the output is 0 (gated = "zero")
    gated = (np.abs(sp) < 10.0 - 1e-6) & (t > 1.0) & (t < 4.5)
    assert np.all(w[gated] == 0.0)
    assert np.min(sp) == pytest.approx(-5.0)
    # back at 20 Hz the memory is still aligned with the angle: at least 40 dB below PD
    drop = _db(res, "N = 15", "back at 20 Hz", "y", "x", 1) - \
        _db(res, "PD only", "back at 20 Hz", "y", "x", 1)
    assert drop < -40
    # gated = "hold": a constant output, and the static error at the stop is exactly the
    # stabilized loop's static gain times it (bounded by the correction learned at 10 Hz)
    hold = res.variants["hold"]
    wh = hold.signals["w0"][:, 0]
    assert np.ptp(wh[gated]) == 0.0
    p = single_axis_plant()
    c1 = design_pid_eq4(KP, 0.0, KD, 2e-4, 1e-4, sensor_gain=Q)
    from amblab.plugins.repetitive.angular import stabilized_loop

    g1 = control.dcgain(stabilized_loop(p.statespace(), c1))
    assert hold.signals["y"][stop, 0][-1] == pytest.approx(float(g1) * wh[gated][0], rel=1e-4)
    assert drop < -40


def test_plugin_errors_name_the_field_and_unstable_speeds_are_not_simulated(tmp_path):
    base = example_text("okada-turn-on").split("[[variant]]")[0]
    with pytest.raises(ScenarioError, match=r"plugin\[0\]\.n"):
        amblab.run(base.replace("n = 15", "n = 1"))
    with pytest.raises(ScenarioError, match=r"plugin\[0\]\.speed_hz"):
        amblab.run(base.replace("speed_hz = 20.0\nq_e", "speed_hz = -20.0\nq_e"))
    with pytest.raises(ScenarioError, match=r"plugin\[0\]\.gated"):
        amblab.run(base.replace("h = 1.0", 'h = 1.0\ngated = "off"'))
    with pytest.raises(ScenarioError, match=r"plugin\[0\]\.shift"):
        amblab.run(base.replace("h = 1.0", "h = 1.0\nshift = 2"))
    # learning allowed down to 5 Hz (min_speed_hz = 0) on a run at 5 Hz: the 20 Hz design is
    # unstable there; the certificate refuses the run and the CLI writes nothing
    from amblab.cli import main
    from amblab.errors import UnstableDesignError

    speed = '[speed]\ntype = "constant"\nspeed_hz = '
    slow = base.replace("h = 1.0", "h = 1.0\nmin_speed_hz = 0.0").replace(
        speed + "20.0", speed + "5.0")
    with pytest.raises(UnstableDesignError, match="5 Hz"):
        amblab.run(slow)
    path = tmp_path / "slow.toml"
    path.write_text(slow)
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--quiet"]) != 0
    assert not (tmp_path / "out").exists()


def test_gain_scheduling_extends_the_controller_to_5hz():
    base = example_text("okada-turn-on").split("[[variant]]")[0]
    speed = '[speed]\ntype = "constant"\nspeed_hz = 20.0'
    slow = base.replace(speed, """[speed]
type = "piecewise"
start_hz = 20.0
[[speed.segment]]
hold_s = 0.5
[[speed.segment]]
ramp_s = 1.0
to_hz = 5.0
[[speed.segment]]
hold_s = 2.5""").replace("duration_s = 2.0          # 40 revolutions at 20 Hz",
                         "duration_s = 4.0").replace("on_s = 0.5", "on_s = 0.2")
    slow = slow.split("[[analysis.window]]")[0].replace('tables = ["residual_harmonics"]', "")
    slow += '[[analysis.window]]\nname = "5 Hz"\nstart_s = 3.2\nend_s = 4.0\n'
    # the fixed 20 Hz design allowed to learn at 5 Hz is unstable there: refused
    from amblab.errors import UnstableDesignError

    with pytest.raises(UnstableDesignError):
        amblab.run(slow.replace("h = 1.0", "h = 1.0\nmin_speed_hz = 2.5"))
    sched = slow.replace("h = 1.0", "h = 1.0\nmin_speed_hz = 2.5\nschedule_hz = [5.0, 10.0, 20.0]")
    res = amblab.run(sched + '\n[[variant]]\nname = "PD only"\nplugin = []\n'
                     'simulation = { dt_s = 1.0e-4, duration_s = 4.0, record = ["y", "u"] }\n')
    assert res.meta["plugin_reports"][0]["angular_rc"]["schedule_hz"] == [5.0, 10.0, 20.0]
    drop = _db(res, "N = 15", "5 Hz", "y", "x", 1) - _db(res, "PD only", "5 Hz", "y", "x", 1)
    assert drop < -40

"""Tests of amblab.analysis.loop: loop gain, S, T, margins, peak |S|."""

import warnings

import control
import numpy as np
import pytest

from amblab.analysis.loop import (
    LoopMargins,
    complementary_sensitivity,
    loop_gain,
    loop_margins,
    sensitivity,
)
from amblab.errors import ConfigError

DT = 1e-4
F_NYQ = 0.5 / DT


def _delay_gain(k, dt=DT):
    """L = k z^-1."""
    return control.ss([[0.0]], [[1.0]], [[k]], [[0.0]], dt)


def _control_margins(lg, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # python-control's own coefficient warnings
        return control.stability_margins(lg, **kw)


def _max_cl_pole(lg, k):
    """Largest closed-loop pole magnitude of feedback(k L, 1)."""
    cl = control.feedback(control.ss(lg.A, lg.B, k * lg.C, k * lg.D, lg.dt), 1)
    return np.max(np.abs(np.linalg.eigvals(cl.A)))


# --- loop gain, S, T --------------------------------------------------------------------------

def test_loop_gain_integrator_analytic():
    """ZOH of 1/s is dt/(z - 1)."""
    k = 3.0
    lg = loop_gain(([1.0], [1.0, 0.0]), control.ss([], [], [], [[k]], DT))
    assert lg.dt == DT
    f = np.array([1.0, 100.0, 1234.5, 4999.0])
    z = np.exp(2j * np.pi * f * DT)
    resp = np.array([complex(control.evalfr(lg, zi)) for zi in z])
    np.testing.assert_allclose(resp, k * DT / (z - 1), rtol=1e-12)


def test_loop_gain_matches_control_c2d():
    w, zeta = 2 * np.pi * 300.0, 0.02
    plant = control.tf([w**2], [1, 2 * zeta * w, w**2])
    ctrl = control.tf([1.2, -1.0], [1.0, -0.3], DT)
    lg = loop_gain(plant, ctrl)
    ref = control.c2d(plant, DT, "zoh") * ctrl
    z = np.exp(2j * np.pi * np.array([10.0, 290.0, 300.0, 2000.0]) * DT)
    np.testing.assert_allclose([complex(control.evalfr(lg, zi)) for zi in z],
                               [complex(control.evalfr(ref, zi)) for zi in z], rtol=1e-9)


def test_loop_gain_errors():
    ctrl = control.ss([], [], [], [[1.0]], DT)
    with pytest.raises(ConfigError, match="plant_c"):
        loop_gain(control.ss([[0.5]], [[1.0]], [[1.0]], [[0.0]], DT), ctrl)
    with pytest.raises(ConfigError, match="controller_d"):
        loop_gain(([1.0], [1.0, 1.0]), control.ss([], [], [], [[1.0]]))
    with pytest.raises(ConfigError, match="SISO"):
        loop_gain(control.ss(-np.eye(2), np.eye(2), np.eye(2), np.zeros((2, 2))), ctrl)
    with pytest.raises(ConfigError):
        loop_gain(([1.0], [1.0, 1.0]), control.ss([], [], [], [[1.0]], True))


def test_sensitivity_analytic_and_s_plus_t():
    k = 0.6
    lg = _delay_gain(k)
    f = np.linspace(0.0, F_NYQ, 7)
    z = np.exp(2j * np.pi * f * DT)
    s = sensitivity(lg, f)
    t = complementary_sensitivity(lg, f)
    np.testing.assert_allclose(s, 1 / (1 + k / z), rtol=1e-12)
    np.testing.assert_allclose(t, (k / z) / (1 + k / z), rtol=1e-12)
    np.testing.assert_allclose(s + t, 1.0, atol=1e-14)
    with pytest.raises(ConfigError):
        sensitivity(lg, [-1.0])


def test_sensitivity_infinite_where_l_is_minus_one():
    s = sensitivity(_delay_gain(1.0), [F_NYQ])  # L(-1) = -1
    assert np.abs(s[0]) > 1e14 or np.isinf(np.abs(s[0]))


# --- margins: analytic cases ------------------------------------------------------------------

@pytest.mark.parametrize(("k", "zone"), [(0.5, "A"), (0.7, "B"), (0.77, "C"), (0.85, "D")])
def test_margins_pure_delay(k, zone):
    """L = k z^-1: |L| = k < 1 never crosses 1 (no phase margin); L(-1) = -k, so the gain
    margin is 1/k at Nyquist and |S| peaks there at 1/(1 - k)."""
    m = loop_margins(_delay_gain(k))
    assert isinstance(m, LoopMargins)
    assert m.stable
    assert m.phase_margin_deg == np.inf and np.isnan(m.pm_freq_hz)
    assert m.gm_upper == pytest.approx(1 / k, rel=1e-12)
    assert m.gm_upper_freq_hz == pytest.approx(F_NYQ)
    assert m.gain_margin == m.gm_upper
    assert m.gain_margin_db == pytest.approx(-20 * np.log10(k))
    assert m.gm_lower == 0.0 and np.isnan(m.gm_lower_freq_hz)
    assert m.peak_sensitivity == pytest.approx(1 / (1 - k), rel=1e-12)
    assert m.peak_sensitivity_freq_hz == pytest.approx(F_NYQ)
    assert m.iso_zone == zone


@pytest.mark.parametrize("k", [0.2, 1.0, 1.5])
def test_margins_delayed_integrator(k):
    """L = k/(z - 1): |L| = 1 at 2 sin(w dt/2) = k, phase -(90 deg + w dt/2), so
    PM = 90 - asin(k/2) [deg]; L(-1) = -k/2 gives GM = 2/k; |S| peaks at Nyquist at 2/(2-k)."""
    lg = control.ss([[1.0]], [[1.0]], [[k]], [[0.0]], DT)
    m = loop_margins(lg)
    assert m.stable
    assert m.phase_margin_deg == pytest.approx(90 - np.degrees(np.arcsin(k / 2)), abs=1e-9)
    assert m.pm_freq_hz == pytest.approx(np.arcsin(k / 2) / (np.pi * DT), rel=1e-9)
    assert m.gain_margin == pytest.approx(2 / k, rel=1e-12)
    assert m.gm_freq_hz == pytest.approx(F_NYQ)
    assert m.peak_sensitivity == pytest.approx(2 / (2 - k), rel=1e-10)
    assert m.peak_sensitivity_freq_hz == pytest.approx(F_NYQ)


def test_margins_unstable_loop():
    m = loop_margins(_delay_gain(1.5))  # closed-loop pole at z = -1.5
    assert not m.stable
    assert m.iso_zone == "D"
    assert m.gm_lower == pytest.approx(1 / 1.5)


def test_margins_continuous_analytic():
    """L = 4/(s+1)^3: phase -180 deg at w = sqrt(3) where |L| = 1/2 (GM = 2);
    |L| = 1 at w = sqrt(4^(2/3) - 1), PM = 180 - 3 atan(w) [deg]."""
    m = loop_margins(control.tf([4.0], [1.0, 3.0, 3.0, 1.0]))
    w_c = np.sqrt(4 ** (2 / 3) - 1)
    assert m.stable
    assert m.gain_margin == pytest.approx(2.0, rel=1e-9)
    assert m.gm_freq_hz == pytest.approx(np.sqrt(3) / (2 * np.pi), rel=1e-9)
    assert m.phase_margin_deg == pytest.approx(180 - 3 * np.degrees(np.arctan(w_c)), abs=1e-8)
    assert m.pm_freq_hz == pytest.approx(w_c / (2 * np.pi), rel=1e-9)
    _, _, sm, _, _, wms = _control_margins(control.tf([4.0], [1.0, 3.0, 3.0, 1.0]))
    assert m.peak_sensitivity == pytest.approx(1 / sm, rel=1e-8)
    assert m.peak_sensitivity_freq_hz == pytest.approx(wms / (2 * np.pi), rel=1e-4)


# --- margins against python-control and closed-loop poles ------------------------------------

def _stable_example():
    """Lightly damped second-order plant, PI controller with one sample of delay."""
    w, zeta = 2 * np.pi * 200.0, 0.05
    plant = control.tf([w**2], [1, 2 * zeta * w, w**2])
    kp, wi = 0.3, 2 * np.pi * 20.0
    ctrl = control.tf([kp, kp * (wi * DT - 1)], [1, -1, 0], DT)  # kp (z - 1 + wi dt)/(z (z - 1))
    return loop_gain(plant, ctrl)


def test_margins_stable_example_vs_python_control():
    lg = _stable_example()
    m = loop_margins(lg)
    gm, pm, sm, wpc, wgc, wms = _control_margins(lg)
    # python-control's polynomial method is itself accurate to ~1e-7 here
    assert m.stable
    assert m.gain_margin == pytest.approx(gm, rel=1e-6)
    assert m.gm_freq_hz == pytest.approx(wpc / (2 * np.pi), rel=1e-6)
    assert m.phase_margin_deg == pytest.approx(pm, abs=1e-4)
    assert m.pm_freq_hz == pytest.approx(wgc / (2 * np.pi), rel=1e-6)
    assert m.peak_sensitivity == pytest.approx(1 / sm, rel=1e-4)
    assert m.peak_sensitivity_freq_hz == pytest.approx(wms / (2 * np.pi), rel=1e-4)
    assert m.iso_zone == "D"  # |S| = 12.6: a badly damped loop
    # independent: at the critical gain the closed-loop poles reach the unit circle,
    # at the frequency of the phase crossover
    assert _max_cl_pole(lg, m.gain_margin) == pytest.approx(1.0, abs=1e-10)
    cl = control.feedback(control.ss(lg.A, lg.B, m.gain_margin * lg.C, 0.0, DT), 1)
    p = np.linalg.eigvals(cl.A)
    p_crit = p[np.argmin(np.abs(np.abs(p) - 1))]
    assert abs(np.angle(p_crit)) / (2 * np.pi * DT) == pytest.approx(m.gm_freq_hz, rel=1e-6)
    # and the crossover |L| = 1 is exact
    assert abs(complex(control.evalfr(lg, np.exp(2j * np.pi * m.pm_freq_hz * DT)))) == \
        pytest.approx(1.0, abs=1e-10)


def _unstable_example(kp_over_a=2.0, kd_over_a=10.0):
    """ZOH of the unstable first-order plant 1/(s - a), PD controller with one sample of
    computation delay: C(z) = (kp + kd (1 - z^-1)) z^-1."""
    a = 2 * np.pi * 20.0
    kp, kd = kp_over_a * a, kd_over_a * a
    ctrl = control.tf([kp + kd, -kd], [1.0, 0.0, 0.0], DT)
    return loop_gain(control.tf([1.0], [1.0, -a]), ctrl), a, kp


@pytest.mark.parametrize(("kp_over_a", "kd_over_a"), [(2.0, 10.0), (1.5, 5.0)])
def test_margins_open_loop_unstable(kp_over_a, kd_over_a):
    lg, a, kp = _unstable_example(kp_over_a, kd_over_a)
    m = loop_margins(lg)
    assert m.stable
    # analytic lower margin: L(1) = ZOH(P)(1) C(1) = -kp / a, a crossing at DC
    assert m.gm_lower == pytest.approx(a / kp, rel=1e-12)
    assert m.gm_lower_freq_hz == 0.0
    gms, pms, _, wpcs, wgcs, _ = _control_margins(lg, returnall=True)
    upper = gms > 1
    assert m.gm_upper == pytest.approx(gms[upper][0], rel=1e-6)
    assert m.gm_upper_freq_hz == pytest.approx(wpcs[upper][0] / (2 * np.pi), rel=1e-6)
    assert m.phase_margin_deg == pytest.approx(pms[0], abs=1e-5)
    assert m.pm_freq_hz == pytest.approx(wgcs[0] / (2 * np.pi), rel=1e-6)
    gm, *_ = _control_margins(lg)
    assert m.gain_margin == pytest.approx(gm, rel=1e-6)  # the margin nearest to 1 (dB)
    # independent: the stable gain range is exactly (gm_lower, gm_upper)
    for k in (m.gm_lower, m.gm_upper):
        assert _max_cl_pole(lg, k) == pytest.approx(1.0, abs=1e-9)
    for k in (1.01 * m.gm_lower, 1.0, 0.99 * m.gm_upper):
        assert _max_cl_pole(lg, k) < 1.0
    for k in (0.99 * m.gm_lower, 1.01 * m.gm_upper):
        assert _max_cl_pole(lg, k) > 1.0


def test_peak_sensitivity_is_the_maximum_on_a_fine_grid():
    lg = _stable_example()
    m = loop_margins(lg)
    f = np.concatenate([np.linspace(1.0, F_NYQ, 10_001),
                        m.peak_sensitivity_freq_hz + np.linspace(-2.0, 2.0, 10_001)])
    z = np.exp(2j * np.pi * f * DT)
    s_max = np.max(np.abs(1 / (1 + lg(z))))  # python-control's own evaluation of L
    assert s_max <= m.peak_sensitivity * (1 + 1e-12)
    assert s_max == pytest.approx(m.peak_sensitivity, rel=1e-6)


def test_user_grid():
    lg = _stable_example()
    m_default = loop_margins(lg)
    m = loop_margins(lg, f_hz=np.geomspace(1.0, F_NYQ, 2000))
    assert m.gain_margin == pytest.approx(m_default.gain_margin, rel=1e-9)
    assert m.phase_margin_deg == pytest.approx(m_default.phase_margin_deg, abs=1e-8)
    assert m.peak_sensitivity == pytest.approx(m_default.peak_sensitivity, rel=1e-6)
    with pytest.raises(ConfigError, match="Nyquist"):
        loop_margins(lg, f_hz=[1.0, 2 * F_NYQ])
    with pytest.raises(ConfigError):
        loop_margins(lg, f_hz=[np.nan])


def test_custom_iso_boundaries():
    m = loop_margins(_delay_gain(0.5), boundaries=(1.5, 1.8, 1.9))  # peak |S| = 2
    assert m.iso_zone == "D"

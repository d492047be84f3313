"""Tests of amblab.disturbances signals: harmonics with whirl, unbalance, noise, scenario dicts."""

from __future__ import annotations

import math

import numpy as np
import pytest

from amblab.disturbances import (
    ConstantSpeed,
    Disturbance,
    Harmonic,
    PiecewiseSpeed,
    Ramp,
    disturbance_from_dict,
    disturbances_from_list,
    unbalance_force,
    unbalance_runout,
    white_noise,
)
from amblab.errors import ConfigError, ScenarioError, SignalError

THETA = np.linspace(0.0, 4.0 * math.pi, 2001)


def _assert_message(excinfo, *fragments):
    message = str(excinfo.value)
    for fragment in fragments:
        assert fragment in message, (fragment, message)


# ---------------------------------------------------------------- harmonics


def test_harmonic_values_against_formula():
    h = Harmonic(order=3, amplitude=2.5e-6, phase_rad=0.7, whirl="forward")
    x, y = h.pair(THETA)
    np.testing.assert_allclose(x, 2.5e-6 * np.cos(3 * THETA + 0.7), rtol=0, atol=1e-20)
    np.testing.assert_allclose(y, 2.5e-6 * np.sin(3 * THETA + 0.7), rtol=0, atol=1e-20)
    np.testing.assert_array_equal(h.single(THETA), x)


@pytest.mark.parametrize(("whirl", "sign"), [("forward", 1), ("backward", -1)])
@pytest.mark.parametrize("order", [1, 2, 0.5])
def test_whirl_direction_and_constant_amplitude(whirl, sign, order):
    h = Harmonic(order, 1e-5, 0.3, whirl)
    x, y = h.pair(THETA)
    r = x + 1j * y
    angle = np.unwrap(np.angle(r))
    # forward: counter-clockwise (angle grows with theta), backward: clockwise
    assert np.all(sign * np.diff(angle) > 0)
    np.testing.assert_allclose(np.diff(angle) / np.diff(THETA), sign * order, rtol=1e-9)
    np.testing.assert_allclose(np.abs(r), 1e-5, rtol=1e-12)
    # complex notation of the module docstring: r = A exp(j s (n theta + phi))
    np.testing.assert_allclose(r, 1e-5 * np.exp(1j * sign * (order * THETA + 0.3)), atol=1e-18)
    assert h.sign == sign


def test_backward_is_conjugate_of_forward():
    fwd = Harmonic(2, 1.0, 0.4).pair(THETA)
    bwd = Harmonic(2, 1.0, 0.4, "backward").pair(THETA)
    np.testing.assert_array_equal(bwd[0], fwd[0])
    np.testing.assert_array_equal(bwd[1], -fwd[1])


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"order": 0}, "order"),
        ({"order": -1}, "order"),
        ({"order": math.nan}, "order"),
        ({"amplitude": -1e-6}, "amplitude"),
        ({"amplitude": math.nan}, "amplitude"),
        ({"phase_rad": math.inf}, "phase_rad"),
        ({"whirl": "sideways"}, "whirl"),
    ],
)
def test_harmonic_validation(kwargs, field):
    args = {"order": 1, "amplitude": 1e-6, "phase_rad": 0.0, "whirl": "forward"} | kwargs
    with pytest.raises(ConfigError) as excinfo:
        Harmonic(**args)
    _assert_message(excinfo, field)
    assert excinfo.value.field == field


# ---------------------------------------------------------------- unbalance


def test_unbalance_runout_is_order_one_harmonic():
    x, y = unbalance_runout(THETA, 3e-6, 1.1, "backward")
    hx, hy = Harmonic(1, 3e-6, 1.1, "backward").pair(THETA)
    np.testing.assert_array_equal(x, hx)
    np.testing.assert_array_equal(y, hy)


def test_unbalance_force_constant_speed_magnitude_and_direction():
    omega = 2 * math.pi * 150.0
    me = 2e-6
    fx, fy = unbalance_force(THETA, omega, me, 0.5)
    np.testing.assert_allclose(np.hypot(fx, fy), me * omega**2, rtol=1e-12)
    direction = np.angle(fx + 1j * fy)
    np.testing.assert_allclose(np.exp(1j * direction), np.exp(1j * (THETA + 0.5)), atol=1e-12)


def test_unbalance_force_matches_second_derivative_of_mass_position():
    # independent check: F = -m d^2/dt^2 [e cos psi, e sin psi] on a speed ramp
    p = PiecewiseSpeed(2.0, [Ramp(1.0, 80.0)])
    dt = 1e-6
    t = np.arange(100_000, 900_000) * dt
    theta = p.angle_rad(t)
    omega = 2 * math.pi * p.speed_hz(t)
    alpha = 2 * math.pi * 78.0 * np.ones_like(t)
    me, phase = 1e-5, 0.2
    fx, fy = unbalance_force(theta, omega, me, phase, alpha)
    ax = np.gradient(np.gradient(np.cos(theta + phase), dt), dt)
    ay = np.gradient(np.gradient(np.sin(theta + phase), dt), dt)
    sl = slice(10, -10)
    scale = me * omega.max() ** 2
    np.testing.assert_allclose(fx[sl], -me * ax[sl], rtol=0, atol=1e-4 * scale)
    np.testing.assert_allclose(fy[sl], -me * ay[sl], rtol=0, atol=1e-4 * scale)


def test_unbalance_force_validation():
    with pytest.raises(ConfigError, match="mass_eccentricity_kg_m"):
        unbalance_force(THETA, 1.0, -1.0, 0.0)
    with pytest.raises(ConfigError, match="phase_rad"):
        unbalance_force(THETA, 1.0, 1.0, math.nan)


# ---------------------------------------------------------------- noise


def test_white_noise_reproducible_and_std():
    a = white_noise(200_000, 0.3, seed=42)
    b = white_noise(200_000, 0.3, seed=42)
    c = white_noise(200_000, 0.3, seed=43)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert a.shape == (200_000,)
    assert a.std() == pytest.approx(0.3, rel=0.01)
    assert abs(a.mean()) < 0.01 * 0.3 * 5
    lag1 = np.corrcoef(a[:-1], a[1:])[0, 1]
    assert abs(lag1) < 0.012
    # same generator as numpy's PCG64 with that seed
    expected = 0.3 * np.random.Generator(np.random.PCG64(42)).standard_normal(10)
    np.testing.assert_array_equal(a[:10], expected)


def test_white_noise_channels_prefix_and_zero():
    w = white_noise(50_000, 2.0, seed=1, channels=3)
    assert w.shape == (50_000, 3)
    np.testing.assert_allclose(w.std(axis=0), 2.0, rtol=0.03)
    corr = np.corrcoef(w.T)
    assert np.all(np.abs(corr[np.triu_indices(3, 1)]) < 0.03)
    np.testing.assert_array_equal(white_noise(1000, 2.0, 1, channels=3), w[:1000])
    assert white_noise(1, 1.0, 0, channels=1).shape == (1, 1)
    assert np.all(white_noise(10, 0.0, 5) == 0.0)


@pytest.mark.parametrize(
    ("args", "field"),
    [
        ((10, -1.0, 0), "std"),
        ((10, math.nan, 0), "std"),
        ((10, 1.0, -3), "seed"),
        ((10, 1.0, True), "seed"),
        ((-1, 1.0, 0), "n"),
    ],
)
def test_white_noise_validation(args, field):
    with pytest.raises(ConfigError) as excinfo:
        white_noise(*args)
    assert excinfo.value.field == field
    with pytest.raises(ConfigError, match="channels"):
        white_noise(10, 1.0, 0, channels=0)


# ---------------------------------------------------------------- scenario dictionaries


def test_runout_from_dict_converts_degrees_and_evaluates_pair():
    d = disturbance_from_dict(
        {
            "type": "runout",
            "order": 2,
            "amplitude": 1e-6,
            "phase_deg": 30.0,
            "whirl": "backward",
            "channels": ["XT", "YT"],
        }
    )
    assert d.where == "sensor" and d.kind == "runout"
    assert d.harmonic.phase_rad == pytest.approx(math.pi / 6)
    out = d.evaluate(THETA, 100.0, 1e-4)
    assert set(out) == {"XT", "YT"}
    np.testing.assert_allclose(out["XT"], 1e-6 * np.cos(2 * THETA + math.pi / 6), atol=1e-20)
    np.testing.assert_allclose(out["YT"], -1e-6 * np.sin(2 * THETA + math.pi / 6), atol=1e-20)


def test_single_channel_harmonic_is_cosine_only():
    d = disturbance_from_dict(
        {
            "type": "unbalance",
            "kind": "runout",
            "amplitude": 4e-6,
            "phase_deg": -90,
            "channels": ["XR"],
        }
    )
    out = d.evaluate(THETA, 0.0, 1e-4)
    assert list(out) == ["XR"]
    np.testing.assert_allclose(out["XR"], 4e-6 * np.sin(THETA), atol=1e-20)


def test_runout_is_locked_to_the_rotor_angle_on_a_ramp():
    # ramp 0 -> 50 Hz in 2 s: 50 revolutions; the order-1 runout has 50 periods
    p = PiecewiseSpeed(0.0, [Ramp(2.0, 50.0)])
    speed, theta = p.samples(1e-4, 20_001)
    d = disturbance_from_dict(
        {"type": "runout", "order": 1, "amplitude": 1.0, "phase_deg": 0, "channels": ["XT"]}
    )
    x = d.evaluate(theta, speed, 1e-4)["XT"]  # cos(theta)
    downward = np.count_nonzero((x[:-1] > 0) & (x[1:] <= 0))
    assert theta[-1] == pytest.approx(100 * math.pi)
    assert downward == 50  # at theta = pi/2 + 2 pi k, k = 0 .. 49


def test_unbalance_force_from_dict_constant_speed():
    d = disturbance_from_dict(
        {
            "type": "unbalance",
            "kind": "force",
            "amplitude": 1e-6,
            "phase_deg": 45,
            "channels": ["fXT", "fYT"],
        }
    )
    assert d.where == "input" and d.kind == "force"
    speed, theta = ConstantSpeed(100.0).samples(1e-4, 1000)
    out = d.evaluate(theta, speed, 1e-4)
    magnitude = np.hypot(out["fXT"], out["fYT"])
    np.testing.assert_allclose(magnitude, 1e-6 * (2 * math.pi * 100.0) ** 2, rtol=1e-12)
    np.testing.assert_allclose(out["fXT"][0], magnitude[0] * math.cos(math.pi / 4), rtol=1e-12)


def test_unbalance_force_from_dict_on_ramp_includes_tangential_term():
    p = PiecewiseSpeed(10.0, [Ramp(1.0, 110.0)])
    dt = 1e-4
    speed, theta = p.samples(dt, 5000)
    d = disturbance_from_dict(
        {"type": "unbalance", "kind": "force", "amplitude": 1e-6, "channels": ["fx", "fy"]}
    )
    out = d.evaluate(theta, speed, dt)
    alpha = 2 * math.pi * 100.0
    fx, fy = unbalance_force(theta, 2 * math.pi * speed, 1e-6, 0.0, alpha)
    np.testing.assert_allclose(out["fx"][1:-1], fx[1:-1], rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(out["fy"][1:-1], fy[1:-1], rtol=1e-9, atol=1e-15)


def test_noise_from_dict_reproducible_per_channel():
    d = disturbance_from_dict(
        {"type": "noise", "std": 1e-7, "seed": 9, "channels": ["XT", "YT", "XR"]}
    )
    assert d.where == "sensor"
    out = d.evaluate(np.zeros(5000), 0.0, 1e-4)
    ref = white_noise(5000, 1e-7, 9, channels=3)
    for i, name in enumerate(["XT", "YT", "XR"]):
        np.testing.assert_array_equal(out[name], ref[:, i])
    assert (
        disturbance_from_dict(
            {"type": "noise", "std": 1.0, "seed": 1, "channels": ["u"], "where": "input"}
        ).where
        == "input"
    )


@pytest.mark.parametrize(
    ("d", "field"),
    [
        ({"type": "runout", "order": 1, "amplitude": -1.0, "channels": ["XT"]}, "amplitude"),
        ({"type": "runout", "order": 1, "amplitude": math.nan, "channels": ["XT"]}, "amplitude"),
        ({"type": "runout", "amplitude": 1.0, "channels": ["XT"]}, "order"),
        ({"type": "runout", "order": 0, "amplitude": 1.0, "channels": ["XT"]}, "order"),
        ({"type": "runout", "order": 1, "amplitude": 1.0}, "channels"),
        ({"type": "runout", "order": 1, "amplitude": 1.0, "channels": ["a", "b", "c"]}, "channels"),
        ({"type": "runout", "order": 1, "amplitude": 1.0, "channels": ["a", "a"]}, "channels"),
        ({"type": "runout", "order": 1, "amplitude": 1.0, "channels": "XT"}, "channels"),
        (
            {
                "type": "runout",
                "order": 1,
                "amplitude": 1.0,
                "channels": ["XT"],
                "phase_deg": math.nan,
            },
            "phase_deg",
        ),
        (
            {"type": "runout", "order": 1, "amplitude": 1.0, "channels": ["XT"], "whirl": "left"},
            "whirl",
        ),
        ({"type": "runout", "order": 1, "amplitude": 1.0, "channels": ["XT"], "phase": 3}, "phase"),
        ({"type": "unbalance", "amplitude": 1.0, "channels": ["XT"]}, "kind"),
        ({"type": "unbalance", "kind": "torque", "amplitude": 1.0, "channels": ["XT"]}, "kind"),
        (
            {
                "type": "unbalance",
                "kind": "force",
                "amplitude": 1.0,
                "channels": ["XT"],
                "whirl": "backward",
            },
            "whirl",
        ),
        (
            {
                "type": "unbalance",
                "kind": "force",
                "order": 2,
                "amplitude": 1.0,
                "channels": ["XT"],
            },
            "order",
        ),
        ({"type": "noise", "seed": 1, "channels": ["XT"]}, "std"),
        ({"type": "noise", "std": 1.0, "channels": ["XT"]}, "seed"),
        ({"type": "noise", "std": 1.0, "seed": -1, "channels": ["XT"]}, "seed"),
        ({"type": "noise", "std": 1.0, "seed": 1, "channels": ["XT"], "where": "rotor"}, "where"),
        ({"type": "chirp"}, "type"),
        ({"amplitude": 1.0}, "type"),
    ],
)
def test_disturbance_from_dict_errors_name_the_field(d, field):
    items = [{"type": "noise", "std": 0.0, "seed": 0, "channels": ["XT"]}] * 2 + [d]
    with pytest.raises(ScenarioError) as excinfo:
        disturbances_from_list(items)
    assert excinfo.value.field == f"disturbance[2].{field}"
    _assert_message(excinfo, f"disturbance[2].{field}")


def test_disturbance_from_dict_rejects_non_table():
    with pytest.raises(ScenarioError, match=r"disturbance\[0\]"):
        disturbances_from_list([3])
    with pytest.raises(ScenarioError, match="disturbance"):
        disturbances_from_list({"type": "noise"})


def test_evaluate_rejects_bad_signals():
    d = disturbance_from_dict(
        {"type": "unbalance", "kind": "force", "amplitude": 1.0, "channels": ["fx"]}
    )
    with pytest.raises(SignalError):
        d.evaluate(np.array([0.0, math.nan]), 1.0, 1e-4)
    with pytest.raises(SignalError):
        d.evaluate(np.zeros((3, 2)), 1.0, 1e-4)
    with pytest.raises(SignalError):
        d.evaluate(np.zeros(3), np.zeros(4), 1e-4)
    with pytest.raises(ConfigError, match="dt"):
        d.evaluate(np.zeros(3), 1.0, 0.0)


def test_disturbance_direct_construction_is_checked():
    h = Harmonic(1, 1.0, 0.0)
    with pytest.raises(ConfigError, match="harmonic"):
        Disturbance("runout", "runout", ("XT",), "sensor")
    with pytest.raises(ConfigError, match="where"):
        Disturbance("unbalance", "force", ("fx", "fy"), "sensor", harmonic=h)
    with pytest.raises(ConfigError, match="std"):
        Disturbance("noise", "noise", ("XT",), "sensor", std=-1.0, seed=0)

"""``[limits] touchdown = "contact"``, ``[actuator]``, ``[backup_bearing]`` and ``[[event]]``
through scenario files and ``amblab run`` (issue 25): the refusals before any simulation,
the built-in ``rotor-drop`` (run once for the suite: ``example_run``) against analytic
results and against the linear plant's loop, and the events on a short drop."""

from __future__ import annotations

import math
import tomllib

import h5py
import numpy as np
import pytest

import amblab
from amblab.errors import ScenarioError
from amblab.runner import build_loop
from amblab.scenario import example_text, scenario_from_dict
from amblab.sim.certify import certify


def _drop(**over) -> dict:
    """The rotor-drop example as a dict, shortened to 0.2 s, with tables replaced."""
    d = tomllib.loads(example_text("rotor-drop"))
    d["simulation"]["duration_s"] = 0.2
    d["analysis"] = {"orders": [1], "signals": ["y"]}
    for k, v in over.items():
        if v is None:
            d.pop(k, None)
        else:
            d[k] = v
    return d


@pytest.mark.parametrize("change, field, words", [
    ({"plant": {"preset": "mbc500"}, "stabilizer": {"type": "lqgi"}, "disturbance": None},
     "limits.touchdown", "input-equivalent voltages"),
    ({"event": [{"type": "sensor_lost", "t_s": 0.1, "channel": "s_zz"}]},
     "event[0].channel", "s_ax"),
    ({"event": [{"type": "power_loss", "t_s": 0.3}]}, "event[0].t_s", "duration_s"),
    ({"backup_bearing": {"clearance_m": 4e-4}}, "backup_bearing.clearance_m",
     "smaller than the magnetic gap"),
    ({"limits": {"touchdown": "stop"}}, "event[0].type", "touchdown = 'contact'"),
    ({"backup_bearing": {"friction": -0.1}}, "backup_bearing.friction", ">="),
    ({"actuator": {"gap": 1e-3}}, "actuator.gap", "gap_m"),
    ({"actuator": {"force": "linear"}}, "actuator.force", "ROSS rotors"),
])
def test_a_contact_scenario_is_refused_naming_the_field_before_any_simulation(
        change, field, words, monkeypatch):
    import amblab.runner.record as rec

    def no_simulation(*a, **k):
        raise AssertionError("simulated")

    monkeypatch.setattr(rec, "simulate_chunks", no_simulation)
    with pytest.raises(ScenarioError) as exc:
        scn = scenario_from_dict(_drop(**change))
        build_loop(scn, stability_report=False)
    assert exc.value.field == field
    assert words in str(exc.value)


def test_a_ross_rotor_on_three_bearings_is_refused_naming_why():
    from amblab.plants.drop import contact_refusal
    from amblab.plants.rigid_rotor import rigid_rotor_plant

    assert contact_refusal(rigid_rotor_plant()) is None
    ross = scenario_from_dict(tomllib.loads(example_text("ross-amb-rotor")))
    from amblab.runner import resolve_plant

    plant = resolve_plant(ross.plant)
    assert contact_refusal(plant) is None   # two bearings: flex_rotor (test_ross_drop.py)
    from amblab.plants import Plant

    three = Plant.from_ross(plant.ross_model.rotor, [1, 4, 7], modes=8, k_i=100.0, k_x=2e5)
    why = contact_refusal(three)
    assert "two bearings" in why and "has 3" in why


@pytest.fixture(scope="module")
def drop_run(example_run):
    return example_run("rotor-drop")


def test_the_drop_signals_are_in_results_h5_under_their_names_with_si_units(drop_run):
    out, res = drop_run
    units = {"contact_force": "N", "penetration": "m", "friction_power": "W",
             "race_speed": "Hz", "spin_speed": "Hz", "coil_current": "A",
             "dissipated_energy": "J", "plane_displacement": "m", "integration_error": "m"}
    with h5py.File(out / "results.h5", "r") as f:
        for name, unit in units.items():
            ds = f[f"signals/{name}"]
            assert all(u == unit for u in ds.attrs["channel_units"]), name
            assert ds.shape[0] == res.time_s.shape[0]
        assert list(f["signals/contact_force"].attrs["channels"]) == ["A", "B"]


def test_the_coil_currents_decay_through_l_over_r_after_the_power_loss(drop_run):
    """v = 0 after the trip: every coil obeys L i' = -R i (constant L, no back-EMF in the
    model), so the control current decays as exp(-R t / L) (10 mH, 1 Ohm)."""
    _, res = drop_run
    dt = res.meta["dt_s"]
    k = int(math.ceil(0.1 / dt - 1e-9))          # the first tick without power
    i = np.asarray(res.signals["coil_current"])
    n = 67                                        # 10 ms
    ratio = i[k + n, 1] / i[k, 1]
    assert abs(i[k, 1]) > 0.1                     # the weight's current, in plane A y
    assert ratio == pytest.approx(math.exp(-1.0 * n * dt / 0.01), rel=1e-6)


def test_the_first_contact_comes_no_sooner_than_free_fall_of_the_clearance(drop_run):
    _, res = drop_run
    n = np.asarray(res.signals["contact_force"])
    t = np.asarray(res.time_s)
    first = t[np.argmax(np.any(n > 0, axis=1))]
    assert first >= 0.1 + math.sqrt(2 * 2e-4 / 9.81)


def test_the_certificate_is_the_linear_plants_loop_to_the_rk4_error(drop_run):
    """The contact loop's certificate (nl_rotor linearized, RK4) against the spectral radius
    of the same stabilizer on the linear Xu plant (exact ZOH): the swap keeps the loop."""
    _, res = drop_run
    cert = res.meta["certificate"]
    assert "the certificate covers the linearized loop only" in " ".join(cert["notes"])
    d = _drop(limits=None, event=None, actuator=None, backup_bearing=None)
    d["simulation"].pop("substeps")
    lin = build_loop(scenario_from_dict(d))
    rho = float(np.max(certify(lin.program, [200.0]).spectral_radius))
    assert max(cert["spectral_radius"]) == pytest.approx(rho, abs=1e-6)
    # the stability report of the loop before the faults (the trip's gates held on)
    ref = lin.stability.as_dict()["axes"]
    for axis, a in res.meta["stability"]["axes"].items():
        assert a["peak_s"] == pytest.approx(ref[axis]["peak_s"], rel=1e-6)
        assert a["phase_margin_deg"] == pytest.approx(ref[axis]["phase_margin_deg"], rel=1e-6)


def test_the_drop_report_is_in_the_summary(drop_run):
    out, res = drop_run
    import json

    t = json.loads((out / "summary.json").read_text())["tables"]["drop"]
    assert set(t["planes"]) == {"A", "B"}
    for p in t["planes"].values():
        assert p["peak_contact_force_n"] > 0 and 0 < p["contact_fraction"] <= 1
        assert p["dissipated_j"] > 0
    assert 0 < t["max_error_estimate_m"] < 1e-6
    assert "linearized" in t["certificate_covers"]
    assert res.meta["contact"]["backup_bearing"]["clearance_m"] == 2e-4


def test_a_lost_sensor_reads_zero_from_its_time_and_the_report_is_of_the_healthy_loop(
        drop_run):
    d = _drop(event=[{"type": "power_loss", "t_s": 0.1},
                     {"type": "controller_off", "t_s": 0.1},
                     {"type": "sensor_lost", "t_s": 0.15, "channel": "s_ay"}])
    res = amblab.run(d)
    ym = np.asarray(res.signals["ym"])
    t = np.asarray(res.time_s)
    col = res.channels["ym"].index("s_ay")
    assert np.all(ym[t >= 0.15 + 1e-9, col] == 0.0)
    assert np.all(ym[(t > 0.1) & (t < 0.15), col] != 0.0)
    assert max(res.meta["certificate"]["spectral_radius"]) < 1
    # the stability report (read at t = -1 s and after every switch-on) sees the sensor
    ref = drop_run[1].meta["stability"]["axes"]
    for axis, a in res.meta["stability"]["axes"].items():
        assert a["peak_s"] == pytest.approx(ref[axis]["peak_s"], rel=1e-12)
    assert res.meta["limits"]["events"][2] == {"type": "sensor_lost", "t_s": 0.15,
                                               "channel": "s_ay"}


def test_events_in_a_linear_loop_gate_the_plant_input_and_a_sensor():
    """The MBC500 (linear, touchdown = "stop"): controller_off zeroes the plant's input from
    its time, sensor_lost the channel; the report is the loop's without faults."""
    d = tomllib.loads(example_text("mbc500-lqgi"))
    d["simulation"].update(duration_s=0.05, record=["y", "ym", "u"])
    d["analysis"] = {"orders": [1], "signals": ["y"]}
    base = amblab.run(d)
    d["simulation"]["record"] = ["y", "ym", "u", "u_on"]
    d["event"] = [{"type": "controller_off", "t_s": 0.03},
                  {"type": "sensor_lost", "t_s": 0.02, "channel": "XR"}]
    res = amblab.run(d)
    t = np.asarray(res.time_s)
    u, u_on = np.asarray(res.signals["u"]), np.asarray(res.signals["u_on"])
    assert np.all(u_on[t >= 0.03 + 1e-9] == 0.0) and np.any(u[t >= 0.03 + 1e-9] != 0.0)
    np.testing.assert_array_equal(u_on[t < 0.03 - 1e-9], u[t < 0.03 - 1e-9])
    col = res.channels["ym"].index("XR")
    ym = np.asarray(res.signals["ym"])
    assert np.all(ym[t >= 0.02 + 1e-9, col] == 0.0)
    # before the first fault the run is the run without events, bit for bit
    k = int(np.searchsorted(t, 0.02 - 1e-9))
    np.testing.assert_array_equal(np.asarray(res.signals["y"])[:k],
                                  np.asarray(base.signals["y"])[:k])
    ref = base.meta["stability"]["axes"]
    for axis, a in res.meta["stability"]["axes"].items():
        assert a["peak_s"] == pytest.approx(ref[axis]["peak_s"], rel=1e-12)
    assert res.meta["certificate"]["spectral_radius"] == pytest.approx(
        base.meta["certificate"]["spectral_radius"], rel=1e-12)

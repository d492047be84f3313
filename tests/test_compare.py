"""Scenario variants run side by side, plug-in injection points, performance outputs,
speed-scheduled stabilizers and registered post-run tables."""

from __future__ import annotations

import json

import control
import numpy as np
import pytest

import amblab
from amblab.analysis.tables import TABLES
from amblab.errors import ScenarioError
from amblab.plants.base import Plant
from amblab.results import Results, write_results
from amblab.scenario import load_scenario, scenario_from_dict
from amblab.stabilizers.pid import design_pid

DT = 1e-4

BASE = """
[meta]
name = "toy"
[simulation]
dt_s = 1.0e-4
duration_s = 0.3
[plant]
preset = "custom"
[[plant.axis]]
name = "x"
num = [1.0]
den = [1.0, 0.0, -100.0]
[stabilizer]
type = "pid"
kp = 400.0
kd = 2.0
ki = 500.0
tau_d_s = 2.0e-4
[speed]
type = "constant"
speed_hz = 50.0
[[disturbance]]
type = "runout"
order = 1
amplitude = 1.0e-3
phase_deg = 0.0
whirl = "forward"
channels = ["x"]
[analysis]
orders = [1]
signals = ["y", "u"]
[[analysis.window]]
name = "steady"
start_s = 0.2
end_s = 0.3
"""

VARIANTS = BASE + """
[[plugin]]
type = "lti"
num = [0.0, 0.5]
den = [1.0, -0.9]
on_s = 0.0

[[variant]]
name = "stabilizer only"
plugin = []

[[variant]]
name = "slower"
speed = { type = "constant", speed_hz = 20.0 }
"""


def test_variants_equal_separate_runs_of_the_same_scenarios():
    res = amblab.run(VARIANTS)
    assert list(res.variants) == ["stabilizer only", "slower"]
    alone = amblab.run(BASE)  # the base scenario without the plug-in, run on its own
    np.testing.assert_array_equal(res.variants["stabilizer only"].signals["y"],
                                  alone.signals["y"])
    slow = amblab.run(VARIANTS.split("[[variant]]")[0].replace("speed_hz = 50.0",
                                                                  "speed_hz = 20.0"))
    np.testing.assert_array_equal(res.variants["slower"].signals["y"], slow.signals["y"])
    table = res.tables["comparison"]
    assert table["runs"] == ["base", "stabilizer only", "slower"]
    own = alone.summary()["windows"][0]["signals"]["y"]["x"]
    assert table["rms"]["steady"]["y"]["stabilizer only"]["x"] == own["rms"]
    assert table["db"]["steady"]["y"]["stabilizer only"]["x"]["1"] == own["harmonics"]["1"]["db"]


def test_variants_go_to_hdf5_summary_and_plots(tmp_path):
    res = amblab.run(VARIANTS)
    files = write_results(res, tmp_path / "out")
    assert {"compare_spectrum_y.png", "compare_rms_u.png", "compare_time_y.png"} <= set(files)
    back = Results.from_hdf5(files["results.h5"])
    assert list(back.variants) == ["stabilizer only", "slower"]
    np.testing.assert_array_equal(back.variants["slower"].signals["u"],
                                  res.variants["slower"].signals["u"])
    summary = json.loads(files["summary.json"].read_text())
    assert set(summary["variants"]) == {"stabilizer only", "slower"}
    assert summary["variants"]["slower"]["meta"]["run"] == "slower"


def test_variant_errors_name_the_variant_and_the_field():
    with pytest.raises(ScenarioError, match=r"variant\[1\]\(slower\)\.speed\.speed_hz"):
        load_scenario(VARIANTS.replace("speed_hz = 20.0 }", "speed_hz = 'fast' }"))
    with pytest.raises(ScenarioError, match=r"variant\[0\]\.name"):
        load_scenario(VARIANTS.replace('name = "stabilizer only"', 'name = "base"'))
    with pytest.raises(ScenarioError, match=r"variant\[0\]\.analysis"):
        load_scenario(VARIANTS.replace('plugin = []', 'plugin = []\nanalysis = {}'))


def test_control_injection_equals_the_parallel_controller():
    """u = C1 e + F e (inject = "control") is the loop with controller C1 + F (python-control
    parallel), and u = C1 (e + F e) (inject = "error") the loop with C1 (1 + F)."""
    f = control.tf([0.0, 0.5], [1.0, -0.9], DT)
    c1 = design_pid(400.0, 500.0, 2.0, 2e-4, DT)
    plug = BASE + '\n[[plugin]]\ntype = "lti"\nnum = [0.0, 0.5]\nden = [1.0, -0.9]\n'
    for inject, ref in (("control", control.parallel(c1, f)),
                        ("error", control.series(control.parallel(1, f), c1))):
        res = amblab.run(plug + f'inject = "{inject}"\n')
        scn = load_scenario(BASE)
        scn.stabilizer = {"type": "given", "controller": control.ss(ref)}
        want = amblab.run(scn)
        np.testing.assert_allclose(res.signals["y"], want.signals["y"], rtol=1e-9, atol=1e-15)


def test_scheduled_given_controller_equals_the_fixed_one_at_each_constant_speed():
    def c_at(speed_hz):
        return design_pid(400.0 + 2.0 * speed_hz, 500.0, 2.0, 2e-4, DT)

    for speed in (20.0, 50.0):
        scn = load_scenario(BASE.replace("speed_hz = 50.0", f"speed_hz = {speed}"))
        scn.stabilizer = {"type": "given", "controller": c_at}
        got = amblab.run(scn)
        scn.stabilizer = {"type": "given", "controller": c_at(speed)}
        want = amblab.run(scn)
        np.testing.assert_allclose(got.signals["u"], want.signals["u"], rtol=1e-9, atol=1e-15)


def test_performance_outputs_are_recorded_as_z():
    """z = 3 x + 2 u(t_k^-) from a plant with one performance output."""
    a = [[0.0, 1.0], [100.0, 0.0]]
    sys = control.ss(a, [[0.0, 0.0], [1.0, 1.0]], [[1.0, 0.0], [3.0, 0.0]],
                     [[0.0, 0.0], [2.0, 0.0]], 0)
    plant = Plant("toy", ["x"], ["m"], ["ux"], ["N"], 1, ["dx"], False, sys,
                  performance=["f"], performance_units=["N"])
    assert plant.statespace().noutputs == 1 and plant.full_statespace().noutputs == 2
    scn = load_scenario(BASE)
    scn.plant = plant
    res = amblab.run(scn)
    assert res.channels["z"] == ["f"] and res.units["z"] == ["N"]
    y, u, z = res.signals["y"][:, 0], res.signals["u"][:, 0], res.signals["z"][:, 0]
    u_prev = np.concatenate([[0.0], u[:-1]])  # sensor runout only: y is the plant output
    np.testing.assert_allclose(z, 3.0 * y + 2.0 * u_prev, rtol=1e-9, atol=1e-15)


def test_registered_tables_are_computed_for_every_run():
    TABLES["_test_peak_u"] = lambda r: {"peak_u": float(np.max(np.abs(r.signals["u"])))}
    try:
        res = amblab.run(VARIANTS.replace('signals = ["y", "u"]',
                                          'signals = ["y", "u"]\ntables = ["_test_peak_u"]'))
        for r in (res, *res.variants.values()):
            assert r.tables["_test_peak_u"]["peak_u"] == float(np.max(np.abs(r.signals["u"])))
    finally:
        del TABLES["_test_peak_u"]
    with pytest.raises(ScenarioError, match=r"analysis\.tables\[0\]"):
        amblab.run(BASE.replace('signals = ["y", "u"]', 'signals = ["y"]\ntables = ["nope"]'))


def test_plugin_common_keys_are_validated():
    plug = BASE + '\n[[plugin]]\ntype = "lti"\nnum = [0.5]\nden = [1.0]\n'
    with pytest.raises(ScenarioError, match=r"plugin\[0\]\.inject"):
        amblab.run(plug + 'inject = "output"\n')
    res = amblab.run(plug + 'name = "half"\n')
    assert res.meta["plugin_reports"][0]["name"] == "half"
    assert scenario_from_dict  # imported API stays public


def test_reference_run_gives_db_change_and_rms_ratio():
    text = VARIANTS.replace('signals = ["y", "u"]',
                            'signals = ["y", "u"]\nreference_run = "stabilizer only"')
    res = amblab.run(text)
    t = res.tables["comparison"]
    assert t["reference"] == "stabilizer only"
    db = t["db"]["steady"]["y"]
    change = t["db_change"]["steady"]["y"]["base"]["x"]["1"]
    assert change == pytest.approx(db["base"]["x"]["1"] - db["stabilizer only"]["x"]["1"])
    rms = t["rms"]["steady"]["u"]
    assert t["rms_ratio"]["steady"]["u"]["slower"]["ux"] == pytest.approx(
        rms["slower"]["ux"] / rms["stabilizer only"]["ux"])
    with pytest.raises(ScenarioError, match="reference_run"):
        load_scenario(text.replace('reference_run = "stabilizer only"', 'reference_run = "x"'))

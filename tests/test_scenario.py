"""Scenario validation: bad input gets an amblab error naming the field."""

from __future__ import annotations

import tomllib

import pytest

from amblab.errors import AmblabError, ScenarioError
from amblab.runner import build_loop
from amblab.scenario import example_names, example_text, load_scenario, scenario_from_dict

BASE = tomllib.loads(example_text("mbc500-lqgi"))


def _with(path: str, value):
    d = tomllib.loads(example_text("mbc500-lqgi"))
    node = d
    keys = path.split(".")
    for k in keys[:-1]:
        node = node[k]
    if value is _DELETE:
        del node[keys[-1]]
    else:
        node[keys[-1]] = value
    return d


_DELETE = object()


@pytest.mark.parametrize(
    ("path", "value", "field"),
    [
        ("simulation.dt_s", 0.0, "simulation.dt_s"),
        ("simulation.dt_s", -1e-4, "simulation.dt_s"),
        ("simulation.dt_s", float("nan"), "simulation.dt_s"),
        ("simulation.duration_s", _DELETE, "simulation.duration_s"),
        ("simulation.duration_s", "2 s", "simulation.duration_s"),
        ("speed.speed_hz", float("nan"), "speed.speed_hz"),
        ("simulation.tyop", 1, "simulation.tyop"),
    ],
)
def test_bad_simulation_fields_are_named(path, value, field):
    with pytest.raises(ScenarioError) as exc:
        scenario_from_dict(_with(path, value))
    assert exc.value.field == field
    assert field in str(exc.value)


def test_unknown_plant_names_the_field_and_the_presets():
    scn = scenario_from_dict(_with("plant.preset", "mbc5000"))
    with pytest.raises(ScenarioError, match=r"plant\.preset = 'mbc5000'.*mbc500"):
        build_loop(scn)


def test_missing_required_table():
    d = dict(BASE)
    del d["plant"]
    with pytest.raises(ScenarioError, match=r"plant"):
        scenario_from_dict(d)


@pytest.mark.parametrize("ramp_s", [0.0, -1.0])
def test_ramp_of_zero_or_negative_duration(ramp_s):
    d = _with("speed", {"type": "piecewise", "start_hz": 0.0,
                        "segment": [{"hold_s": 0.1}, {"ramp_s": ramp_s, "to_hz": 100.0}]})
    with pytest.raises(ScenarioError, match=r"speed\.segment\[1\]\.ramp_s"):
        scenario_from_dict(d)


def test_nan_in_a_disturbance_value():
    d = tomllib.loads(example_text("mbc500-lqgi"))
    d["disturbance"][0]["amplitude"] = float("nan")
    with pytest.raises(ScenarioError, match=r"disturbance\[0\]\.amplitude"):
        scenario_from_dict(d)


def test_csv_profile_with_non_increasing_time(tmp_path):
    (tmp_path / "speed.csv").write_text("time_s,speed_hz\n0,0\n1,100\n1,120\n2,150\n")
    text = example_text("mbc500-lqgi").replace(
        'type = "constant"        # or', 'type = "csv"\npath = "speed.csv"\n# or').replace(
        "speed_hz = 200.0         # rotor speed [Hz]", "")
    path = tmp_path / "s.toml"
    path.write_text(text)
    with pytest.raises(ScenarioError, match=r"row 3 \(line 4\).*increasing"):
        load_scenario(path)


def test_window_outside_the_run():
    d = tomllib.loads(example_text("mbc500-lqgi"))
    d["analysis"]["window"][1]["end_s"] = 5.0
    with pytest.raises(ScenarioError, match=r"analysis\.window\[1\]\.end_s"):
        scenario_from_dict(d)


def test_unknown_disturbance_channel_is_named():
    d = tomllib.loads(example_text("mbc500-lqgi"))
    d["disturbance"][0]["channels"] = ["XT", "ZT"]
    with pytest.raises(ScenarioError, match=r"disturbance\[0\]\.channels = 'ZT'"):
        build_loop(scenario_from_dict(d))


def test_invalid_toml_and_missing_file(tmp_path):
    with pytest.raises(ScenarioError, match="valid TOML"):
        load_scenario("[simulation\ndt_s = 1\n")
    with pytest.raises(ScenarioError, match="existing TOML file"):
        load_scenario(tmp_path / "nope.toml")


def test_every_builtin_example_loads():
    assert "mbc500-lqgi" in example_names()
    for name in example_names():
        scn = load_scenario(example_text(name))
        assert scn.n_steps == round(scn.duration_s / scn.dt_s)


def test_errors_are_amblab_and_value_errors():
    with pytest.raises(AmblabError):
        scenario_from_dict(_with("simulation.dt_s", 0.0))
    with pytest.raises(ValueError):
        scenario_from_dict(_with("simulation.dt_s", 0.0))

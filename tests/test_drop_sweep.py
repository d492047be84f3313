"""The friction sweep of the rotor drop (issue 25, item 6) and faults as events in variants
and sweeps (item 3).

* ``[sweep.onset]`` (amblab.sweeps.onset) on rows whose shares are known by counting;
* the built-in ``rotor-drop-friction`` sweep run as a 2-point version (0.35 s simulated):
  its drop columns against the recorded signals of the same runs (the peak contact force,
  and the whirl direction from the orbit's unwrapped angle, a second method beside the
  report's windowed fit), the rolling ratio within its physical bound (a backward whirl is
  no faster than full rolling in a fixed race, ``Omega R / c_b``);
* a ``[[variant]]`` and a sweep that move the power-loss time: the drop follows the new
  time (no contact before it; the first contact no sooner than free fall of ``c_b``).

The runs are short (tenths of a second) on the rotor-drop loop (its kernel).
"""

from __future__ import annotations

import copy
import math
import tomllib

import numpy as np
import pytest

import amblab
from amblab.errors import ScenarioError
from amblab.scenario import example_text, scenario_from_dict
from amblab.sweeps import onset_from_dict, onset_summary, sweep

G = 9.81
MU = "backup_bearing.friction"
PHASE = "disturbance[0].phase_deg"


def _rows(flags: dict) -> list[dict]:
    rows = []
    for mu, fl in flags.items():
        for k, f in enumerate(fl):
            ok = f is not None
            rows.append({"run": len(rows), MU: mu, PHASE: 120.0 * k, "certified": ok,
                         "failure": "" if ok else "certification failed",
                         "drop.backward_whirl": f, "drop.whirl_onset_s": 0.5 if f else math.nan})
    return rows


def test_onset_is_the_smallest_value_with_the_required_share():
    """Shares 0/3, 1/3, 2/3 (one run failed, not counted: 2 of 2), 3/3: the onset at half
    the runs is the third value, the first flagged the second; at 100 % the fourth."""
    rows = _rows({0.3: [1, 1, 1], 0.02: [0, 0, 0], 0.05: [0, 1, 0], 0.1: [1, None, 1]})
    spec = onset_from_dict({"flag": "drop.backward_whirl", "parameter": MU,
                            "time": "drop.whirl_onset_s"}, [MU, PHASE])
    on = onset_summary(rows, spec)
    assert [e["value"] for e in on["per_value"]] == [0.02, 0.05, 0.1, 0.3]
    assert [e["share"] for e in on["per_value"]] == [0.0, 1 / 3, 1.0, 1.0]
    assert on["per_value"][2]["n_failed"] == 1
    assert (on["onset_value"], on["onset_runs"], on["first_flagged_value"]) == (0.1, [2, 2], 0.05)
    assert "at backup_bearing.friction = 0.1: in 2 of 2 runs" in on["statement"]
    spec = onset_from_dict({"flag": "drop.backward_whirl", "share": 1.0}, [MU, PHASE])
    rows = _rows({0.02: [0, 0, 0], 0.05: [0, 1, 0], 0.1: [1, 0, 1], 0.3: [1, 1, 1]})
    assert onset_summary(rows, spec)["onset_value"] == 0.3
    none = onset_summary(_rows({0.02: [0, 0], 0.05: [0, 1]}), spec)
    assert none["onset_value"] is None and "does not set in" in none["statement"]


@pytest.mark.parametrize("table, field", [
    ({"flag": "drop.backward_whirl", "parameter": "plant.mass"}, "sweep.onset.parameter"),
    ({"flag": "drop.backward_whirl", "share": 0.0}, "sweep.onset.share"),
    ({"flag": "drop.backward_whirl", "share": 1.5}, "sweep.onset.share"),
    ({"flag": 3}, "sweep.onset.flag"),
    ({"flag": "drop.backward_whirl", "shares": 0.5}, "sweep.onset"),
])
def test_a_bad_onset_table_is_refused_naming_the_field(table, field):
    with pytest.raises(ScenarioError, match=field.replace(".", r"\.")):
        onset_from_dict(table, [MU, PHASE])


def test_a_flag_that_is_not_yes_or_no_is_refused():
    rows = _rows({0.1: [1, 0]})
    rows[1]["drop.backward_whirl"] = 0.4
    spec = onset_from_dict({"flag": "drop.backward_whirl"}, [MU, PHASE])
    with pytest.raises(ScenarioError, match="sweep.onset.flag"):
        onset_summary(rows, spec)


def _short(d: dict, duration_s: float) -> dict:
    d = copy.deepcopy(d)
    d["simulation"]["duration_s"] = duration_s
    d["analysis"]["window"] = [{"name": "levitated", "start_s": 0.0, "end_s": 0.1},
                               {"name": "in contact", "start_s": 0.1, "end_s": duration_s}]
    return d


def test_friction_sweep_example_two_points(tmp_path):
    """rotor-drop-friction with mu 0.02 and 0.3 at the unbalance phase 240 deg, 0.35 s: its
    drop columns are those of the recorded runs, the onset is stated in summary.json."""
    d = _short(tomllib.loads(example_text("rotor-drop-friction")), 0.35)
    d["sweep"]["keep"] = "all"
    d["sweep"]["parameter"] = [{"path": MU, "values": [0.02, 0.3]},
                               {"path": PHASE, "values": [240.0]}]
    res = sweep(scenario_from_dict(d), out=tmp_path / "s", jobs=1, plots=False, report=True)
    assert res.summary["n_runs"] == 2 and res.summary["n_certified"] == 2
    cb = d["backup_bearing"]["clearance_m"]
    r_rot = d["backup_bearing"]["rotor_radius_m"]
    whirled = {}
    for row in res.rows:
        run = res.kept[row["run"]]
        t = np.asarray(run.time_s)
        f = np.asarray(run.signals["contact_force"])
        assert row["drop.peak_contact_force_n"] == pytest.approx(float(f.max()), rel=1e-12)
        # the orbit's angle at plane A, unwrapped over the time in contact after the trip
        xy = np.asarray(run.signals["plane_displacement"])[:, :2]
        after = t >= 0.12
        phi = np.unwrap(np.arctan2(xy[after, 1], xy[after, 0]))
        turns = (phi[-1] - phi[0]) / (2 * np.pi)
        whirled[row[MU]] = row["drop.backward_whirl"]
        if row["drop.backward_whirl"] == 1.0:
            late = t[after] >= row["drop.whirl_onset_s"]
            rate = np.polyfit(t[after][late], phi[late], 1)[0] / (2 * np.pi)
            assert rate < -50.0               # backward, tens of turns per second
            spin = d["speed"]["speed_hz"]
            assert 0 < row["drop.rolling_ratio"] <= 1.0
            assert row["drop.full_rolling_hz"] == pytest.approx(spin * r_rot / cb, rel=1e-3)
        else:
            assert abs(turns) < 1.0           # no whirl: less than one orbit in contact
            assert math.isnan(row["drop.whirl_onset_s"])
    assert whirled == {0.02: 0.0, 0.3: 1.0}
    on = res.summary["onset"]
    assert (on["onset_value"], on["onset_runs"]) == (0.3, [1, 1])
    assert on["statement"].startswith("drop.backward_whirl sets in at backup_bearing.friction "
                                      "= 0.3")
    # the sweep's report shows the onset table: flagged runs per mu counted from sweep.csv
    from _browser import parse_dom

    dom = parse_dom((tmp_path / "s" / "report.html").read_text(encoding="utf-8"))
    shown = [[t for _, t in r] for r in dom.tables["sweep-onset"][1:]]
    assert [(float(r[0]), int(r[2])) for r in shown] == [(0.02, 0), (0.3, 1)]


def _trip(t_s: float) -> list[dict]:
    """rotor-drop's faults at ``t_s``: power lost, controller off."""
    return [{"type": "power_loss", "t_s": t_s}, {"type": "controller_off", "t_s": t_s}]


def _drop_base(duration_s: float = 0.2) -> dict:
    """rotor-drop, 0.2 s, its faults at 0.1 s (the loop of rotor-drop: its kernel)."""
    d = _short(tomllib.loads(example_text("rotor-drop")), duration_s)
    assert d["event"] == _trip(0.1)
    return d


def _first_contact_s(res) -> float:
    t = np.asarray(res.time_s)
    hit = np.any(np.asarray(res.signals["contact_force"]) > 0, axis=1)
    return float(t[np.argmax(hit)]) if hit.any() else math.inf


def test_a_variant_moving_the_power_loss_drops_the_rotor_at_the_new_time():
    d = _drop_base()
    d["variant"] = [{"name": "late trip", "event": _trip(0.15)}]
    res = amblab.run(scenario_from_dict(d))
    cb = d["backup_bearing"]["clearance_m"]
    fall = math.sqrt(2 * cb / G)                       # free fall through c_b [s]
    for run, t_trip in ((res, 0.1), (res.variants["late trip"], 0.15)):
        tc = _first_contact_s(run)
        assert t_trip + fall <= tc <= t_trip + 0.03   # fell at its own trip, within 30 ms
        assert run.tables["drop"]["t_first_fault_s"] == t_trip
    assert _first_contact_s(res) < 0.15               # the base is down before the late trip


def test_a_sweep_of_the_power_loss_time_moves_the_drop(tmp_path):
    d = _drop_base()
    d["sweep"] = {"mode": "grid", "keep": 0,   # the whole [[event]] list is the parameter
                  "parameter": [{"path": "event", "values": [_trip(0.1), _trip(0.15)]}]}
    res = sweep(scenario_from_dict(d), jobs=1, plots=False)
    fall = math.sqrt(2 * d["backup_bearing"]["clearance_m"] / G)
    assert [row["event"][0]["t_s"] for row in res.rows] == [0.1, 0.15]
    for row in res.rows:
        t_trip = row["event"][0]["t_s"]
        assert t_trip + fall <= row["drop.first_contact_s"] <= t_trip + 0.03


def test_a_misspelled_onset_flag_is_refused_after_the_first_run():
    """The flag and time columns are checked on the first simulated row (as the objective):
    the error names ``sweep.onset.flag`` and the columns it could be."""
    d = _drop_base(0.12)
    d["sweep"] = {"mode": "grid", "keep": 0, "onset": {"flag": "drop.backwards_whirl"},
                  "parameter": [{"path": MU, "values": [0.1, 0.2]}]}
    with pytest.raises(ScenarioError, match=r"sweep\.onset\.flag.*drop\.backward_whirl"):
        sweep(scenario_from_dict(d), jobs=1, plots=False)

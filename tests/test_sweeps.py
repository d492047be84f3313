"""Sweeps (amblab.sweep): the table against the same runs one by one, design once, pool and
Dask, interrupt and resume, failed runs as rows, every bad input refused before any run.

The reference of a row is the run made one by one with ``amblab.run`` (bit-identical signals)
and the analytic properties of the draws (bounds, strata); one real ``distributed.LocalCluster``
(one single-threaded worker process on localhost) is shared by the Dask test.
"""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

import amblab
from _sweep_scenarios import SMALL, counting
from amblab.cli import main
from amblab.design.cache import DESIGN_CACHE
from amblab.errors import ScenarioError
from amblab.plugins import PLUGINS
from amblab.scenario import load_scenario, scenario_from_dict
from amblab.stabilizers.from_table import STABILIZERS
from amblab.sweeps import set_path, sweep_from_dict
from amblab.sweeps.point import TIME_COLUMNS

#: one xdist worker for the module (``--dist loadgroup``): the ``grid`` fixture made once,
#: and the local Dask cluster's workers forked from the fork server the pool started
pytestmark = pytest.mark.xdist_group("run-sweeps")

GRID = """
[sweep]
mode = "grid"
keep = "all"
[[sweep.parameter]]
path = "plant.gain_scale"
values = [1.0, 5.0]          # 5x the actuator gain: the loop is unstable
[[sweep.parameter]]
path = "disturbance[0].amplitude"
values = [0.01, 0.03]
"""


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def _table(rows):
    return [{k: v for k, v in r.items() if k not in TIME_COLUMNS} for r in rows]


def _assert_same_table(a, b):
    ta, tb = _table(a), _table(b)
    assert len(ta) == len(tb)
    for ra, rb in zip(ta, tb, strict=True):
        assert set(ra) == set(rb)
        bad = [k for k in ra if not _same(ra[k], rb[k])]
        assert not bad, (ra["run"], bad[:5])


@pytest.fixture(scope="module")
def grid(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep") / "grid"
    return amblab.sweep(load_scenario(SMALL + GRID), out=out, jobs=1), out


def test_grid_rows_equal_the_runs_made_one_by_one(grid):
    res, out = grid
    assert [r["run"] for r in res.rows] == [0, 1, 2, 3]
    assert [(r["plant.gain_scale"], r["disturbance[0].amplitude"]) for r in res.rows] == [
        (1.0, 0.01), (1.0, 0.03), (5.0, 0.01), (5.0, 0.03)]
    raw = {k: v for k, v in load_scenario(SMALL).raw.items()}
    for r in res.rows[:2]:
        d = json.loads(json.dumps(raw))
        set_path(d, "plant.gain_scale", r["plant.gain_scale"])
        set_path(d, "disturbance[0].amplitude", r["disturbance[0].amplitude"])
        one = amblab.run(scenario_from_dict(d))
        kept = res.kept[r["run"]]
        for name, x in one.signals.items():
            assert np.array_equal(x, kept.signals[name]), name
        s = one.summary()["windows"][1]["signals"]["ym"]["XT"]
        assert r["rms.steady.ym.XT"] == s["rms"]
        assert r["db.steady.ym.XT.1x"] == s["harmonics"]["1"]["db"]
        assert r["spectral_radius"] == max(one.meta["certificate"]["spectral_radius"] +
                                           one.meta["certificate"][
                                               "spectral_radius_before_switch_on"])
    # the table on disk: one column per parameter path, one row per run
    with open(out / "sweep.csv", newline="") as f:
        table = list(csv.DictReader(f))
    assert len(table) == 4 and list(table[0])[:3] == ["run", "plant.gain_scale",
                                                       "disturbance[0].amplitude"]
    assert float(table[1]["rms.steady.ym.XT"]) == res.rows[1]["rms.steady.ym.XT"]
    assert (out / "sweep.h5").is_file() and (out / "heatmap_spectral_radius.png").is_file()


def test_a_run_that_fails_certification_is_a_row_with_its_reason(grid):
    res, out = grid
    for r in res.rows[2:]:
        assert r["certified"] is False and r["error"] == "UnstableDesignError"
        assert "spectral radius" in r["failure"] and r["spectral_radius"] > 1.0
        assert math.isnan(r["rms.steady.ym.XT"]) if "rms.steady.ym.XT" in r else True
    s = json.loads((out / "summary.json").read_text())
    assert s["n_runs"] == 4 and s["n_certified"] == 2 and s["fraction_certified"] == 0.5
    assert [f["run"] for f in s["failures"]] == [2, 3]
    assert s["worst"]["run"] == 1 and s["complete"] is True
    with pytest.raises(amblab.UnstableDesignError):  # the same run one by one
        amblab.run(load_scenario(SMALL.replace('preset = "mbc500"',
                                               'preset = "mbc500"\ngain_scale = 5.0')))


def test_the_sweep_report_shows_the_worst_run_distributions_and_failed_runs(grid, tmp_path):
    """``amblab report`` of a sweep directory: its tables against sweep.csv read here."""
    from _browser import parse_dom

    _res, out = grid
    page = tmp_path / "sweep.html"
    assert main(["report", str(out), "--out", str(page), "--quiet"]) == 0
    d = parse_dom(page.read_text(encoding="utf-8"))
    with open(out / "sweep.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    failed = [r for r in rows if r["failure"] not in ("", "nan")]
    shown = d.tables["sweep-failures"]
    head = [t for _, t in shown[0]]
    assert [r[head.index("run")][1] for r in shown[1:]] == [r["run"] for r in failed]
    assert [r[head.index("failure")][1] for r in shown[1:]] == [r["failure"] for r in failed]
    ok = [r for r in rows if r["certified"] == "true" and r["failure"] in ("", "nan")]
    col = "rms.steady.ym.XT"
    vals = np.array([float(r[col]) for r in ok])
    metric = next(r for r in d.tables["sweep-metrics"][1:] if r[0][1] == col)
    cells = {a.get("data-key"): t for a, t in metric}
    assert math.isclose(float(cells[f"{col}.p50"]), np.percentile(vals, 50), rel_tol=5e-4)
    assert math.isclose(float(cells[f"{col}.max"]), vals.max(), rel_tol=5e-4)
    worst = d.tables["sweep-worst"][1]
    objective = json.loads((out / "summary.json").read_text())["objective"]
    top = max(ok, key=lambda r: float(r[objective]))
    assert worst[1][1] == top["run"]
    assert len(d.images) == len([f for f in (out).glob("*.png")])


def test_the_design_is_computed_once_when_only_the_truth_varies(monkeypatch):
    calls = {"lqgi": 0, "resonator": 0}
    counting(monkeypatch, STABILIZERS, "lqgi", calls)
    counting(monkeypatch, PLUGINS, "resonator", calls)
    base = SMALL.replace('type = "lqgi"', 'type = "lqgi"\nq_i = 1.0001e4').replace(
        "duration_s = 0.3", "duration_s = 0.12").replace("end_s = 0.3", "end_s = 0.12")
    base = base.replace("start_s = 0.2", "start_s = 0.1")
    truth = """
[sweep]
mode = "random"
n = 3
seed = 5
keep = 0
[[sweep.parameter]]
path = "plant.gain_scale"
uniform = [0.95, 1.05]
[[sweep.parameter]]
path = "measurement.speed_noise_hz"
uniform = [0.0, 0.5]
[[sweep.parameter]]
path = "disturbance[1].seed"
values = [1, 2, 3]
"""
    res = amblab.sweep(load_scenario(base + truth), jobs=1)
    assert res.summary["n_certified"] == 3
    assert calls == {"lqgi": 1, "resonator": 1}
    design = """
[sweep]
keep = 0
[[sweep.parameter]]
path = "plugin[0].rho"
values = [0.985, 0.99, 0.995]
[[sweep.parameter]]
path = "plant.gain_scale"
values = [0.97, 1.03]
"""
    res = amblab.sweep(load_scenario(base + design), jobs=1)
    assert len(res.rows) == 6
    # rho is a design key: one resonator design per value (0.99 was designed above)
    assert calls == {"lqgi": 1, "resonator": 3}
    assert DESIGN_CACHE.reused["plugin"] > 0


def test_draws_respect_their_distributions():
    spec = sweep_from_dict({"mode": "lhs", "n": 400, "seed": 3, "parameter": [
        {"path": "plant.gain_scale", "uniform": [0.9, 1.1]},
        {"path": "plugin[0].rho", "normal": [0.99, 0.01], "bounds": [0.98, 0.995]},
        {"path": "measurement.speed_noise_hz", "lognormal": [-2.0, 0.5]},
        {"path": "plugin[0].method", "values": ["zpec", "zmec"]}]})
    runs = spec.runs()
    g = np.array([r["plant.gain_scale"] for r in runs])
    rho = np.array([r["plugin[0].rho"] for r in runs])
    # Latin hypercube: one draw in each of the 400 equal strata
    assert np.array_equal(np.sort(np.floor((g - 0.9) / 0.2 * 400)), np.arange(400))
    assert rho.min() >= 0.98 and rho.max() <= 0.995
    noise = np.array([r["measurement.speed_noise_hz"] for r in runs])
    assert np.median(np.log(noise)) == pytest.approx(-2.0, abs=0.01)
    assert sum(r["plugin[0].method"] == "zpec" for r in runs) == 200
    assert spec.runs() == runs                               # seeded
    random = sweep_from_dict({"mode": "random", "n": 3, "seed": 3,
                              "parameter": [{"path": "a.b", "uniform": [0, 1]}]})
    assert random.runs() != sweep_from_dict({"mode": "random", "n": 3, "seed": 4,
                                             "parameter": [{"path": "a.b",
                                                            "uniform": [0, 1]}]}).runs()


@pytest.mark.parametrize("table, field", [
    ('path = "plugin[3].rho"\nvalues = [0.99]', "sweep.parameter[0].path"),
    ('path = "plugin[0]..rho"\nvalues = [0.99]', "sweep.parameter[0].path"),
    ('path = "plugin[0].rho"\nvalues = [0.99, 1.2]', "plugin[0].rho"),
    ('path = "plugin[0].rhoo"\nvalues = [0.99]', "plugin[0].rhoo"),
    ('path = "simulation.duration_s"\nvalues = [0.3, -1.0]', "simulation.duration_s"),
    ('path = "plant.gain_scale"\nvalues = [1.0, 0.0]', "plant.gain_scale"),
    ('path = "plugin[0].rho"\nuniform = [0.98, 0.99]', "sweep.parameter[0].uniform"),
    ('path = "plugin[0].rho"\nnormal = [0.99, 0.0]', "sweep.parameter[0].normal"),
])
def test_bad_parameters_are_the_fields_errors_before_any_run(tmp_path, table, field):
    text = SMALL + f"\n[sweep]\n[[sweep.parameter]]\n{table}\n"
    out = tmp_path / "o"
    with pytest.raises(ScenarioError) as exc:
        amblab.sweep(load_scenario(text), out=out, jobs=1)
    assert exc.value.field == field
    assert not out.exists()


def test_bad_bounds_and_modes_name_the_field():
    def err(params, **extra):
        with pytest.raises(ScenarioError) as exc:
            sweep_from_dict({"parameter": params, **extra})
        return exc.value.field
    p = "plugin[0].rho"
    assert err([{"path": p, "normal": [0.99, 0.01], "bounds": [1.0, 0.9]}],
               mode="random", n=2) == "sweep.parameter[0].bounds"
    assert err([{"path": p, "normal": [0.0, 1.0], "bounds": [50.0, 60.0]}],
               mode="random", n=2) == "sweep.parameter[0].bounds"
    assert err([{"path": p, "lognormal": [0.0, 1.0], "bounds": [-2.0, -1.0]}],
               mode="random", n=2) == "sweep.parameter[0].bounds"
    assert err([{"path": p, "values": [1]}], mode="random") == "sweep.n"
    assert err([{"path": p, "values": [1]}], mode="grid", n=3) == "sweep.n"
    assert err([{"path": p, "values": [1]}], keep="best") == "sweep.keep"
    assert err([{"path": p, "values": [1]}, {"path": p, "values": [2]}]) == "sweep.parameter"


def test_an_interrupted_sweep_resumes_without_redoing_finished_runs(grid, tmp_path):
    out = tmp_path / "resume"
    scn = load_scenario(SMALL + GRID.replace('keep = "all"', "keep = 0"))

    def interrupt(done, total):
        if done >= 2:
            raise KeyboardInterrupt
    with pytest.raises(KeyboardInterrupt):
        amblab.sweep(scn, out=out, jobs=1, progress=interrupt, plots=False)
    assert len(list((out / "runs").glob("*.json"))) == 2
    with open(out / "sweep.csv", newline="") as f:
        assert len(list(csv.DictReader(f))) == 2            # the finished rows are kept
    res = amblab.sweep(scn, out=out, jobs=1, plots=False)
    assert (res.n_reused, res.n_computed) == (2, 2)
    _assert_same_table(res.rows, grid[0].rows)
    again = amblab.sweep(scn, out=out, jobs=1, plots=False)
    assert (again.n_reused, again.n_computed) == (4, 0)


@pytest.fixture(scope="module")
def cluster():
    from distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as c:
        yield c


def test_dask_cluster_and_process_pool_give_the_table_of_the_serial_sweep(grid, cluster):
    scn = load_scenario(SMALL + GRID.replace('keep = "all"', "keep = 0"))
    pool = amblab.sweep(scn, jobs=2)
    dask = amblab.sweep(scn, scheduler=cluster.scheduler_address)
    assert pool.summary["executor"] == "pool"
    assert dask.summary["executor"].startswith("dask")
    _assert_same_table(pool.rows, grid[0].rows)
    _assert_same_table(dask.rows, pool.rows)


def test_a_local_dask_cluster_has_no_profiler_and_workers_forked_with_amblab(tmp_path):
    """``dask = true``'s cluster: its workers' configuration has the statistical profiler
    off and the event-loop watchdog at 1 s (the settings the nanny sends, not the worker's
    environment), and they come from a
    fork server that imported amblab (present before any task ran)."""
    import sys

    import dask
    from distributed import Client

    from amblab.sweeps.execute import _local_cluster

    cluster = _local_cluster(1, str(tmp_path))
    try:
        with Client(cluster) as client:
            got = client.run(lambda: (dask.config.get("distributed.worker.profile.enabled"),
                                      dask.config.get("distributed.admin.tick.interval"),
                                      "amblab.runner" in sys.modules))
    finally:
        cluster.close()
    assert list(got.values()) == [(False, "1s", True)]


def test_cli_sweep_writes_the_table_and_refuses_a_bad_sweep(tmp_path, capsys):
    f = tmp_path / "s.toml"
    f.write_text(SMALL + '\n[sweep]\nkeep = 0\n[[sweep.parameter]]\npath = "plant.gain_scale"'
                 "\nvalues = [1.0]\n")
    out = tmp_path / "o"
    assert main(["sweep", str(f), "--out", str(out), "--jobs", "1", "--quiet",
                 "--no-plots"]) == 0
    assert (out / "sweep.csv").is_file() and (out / "summary.json").is_file()
    assert "report.html" in json.loads((out / "summary.json").read_text())["files"]
    assert '<section id="distributions">' in (out / "report.html").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(f.read_text().replace("gain_scale", "gain_scal"))
    assert main(["sweep", str(bad), "--out", str(tmp_path / "b"), "--jobs", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "plant.gain_scal" in err[0]
    assert not (tmp_path / "b").exists()


def test_peak_sensitivity_of_the_loop_equals_the_lqgi_margins():
    """The sweep's |S| (the loop as implemented, read off the kernel: d_sens -> ym) against
    loop_margins of python-control's 1/(1 + ZOH(P) C) (the LQGi design report), per axis."""
    from _sweep_scenarios import NO_PLUGIN
    from amblab.runner import build_loop

    loop = build_loop(load_scenario(NO_PLUGIN))
    rep = loop.stabilizer.report()
    for ch, a in loop.stability.worst_per_axis().items():
        m = a.margins
        assert m.peak_sensitivity == pytest.approx(rep[ch]["peak_sensitivity"], rel=1e-7)
        assert m.peak_sensitivity_freq_hz == pytest.approx(
            rep[ch]["peak_sensitivity_freq_hz"], rel=2e-3)
        assert m.iso_zone == rep[ch]["iso_zone"]


def test_dask_tasks_are_batches_of_runs_in_order():
    """1000 runs on 2 workers: 63 tasks of at most 16 runs (about 16 per worker), every run
    once in the given order; a few runs: one per task."""
    from amblab.sweeps.execute import DASK_BATCH, _batches

    tasks = [(i, {"p": i}) for i in range(1000)]
    b = _batches(tasks, 2)
    assert len(b) == 63 and max(len(x) for x in b) == DASK_BATCH == 16
    assert [t for x in b for t in x] == tasks
    assert [len(x) for x in _batches(tasks[:5], 2)] == [1] * 5

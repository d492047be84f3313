"""Long runs in bounded memory (issue 14 item 6): chunked recording to results.h5, decimation,
record windows, the summary from the file by blocks, a stopped run's file.

Memory and wall time are measured in benchmarks/long_run.py; here only equalities.
"""

from __future__ import annotations

import json
import math

import h5py
import numpy as np
import pytest
import xarray as xr
from scipy import signal

import amblab
import amblab.analysis.series as lazy_mod
import amblab.runner.record as run_record_mod
from amblab.errors import ScenarioError, SimulationError
from amblab.results.io import write_results
from amblab.runner import resolve_plant
from amblab.runner.inputs import InputSpec, RunInputs
from amblab.scenario import example_text, load_scenario, scenario_from_dict
from test_fuzz import SHORT

BASE = example_text("mbc500-lqgi")
# + bearing planes and a rotor mass (the ISO 14839-2 / 21940-11 verdicts of the summary) and a
# plug-in switched on at 0.6 s (the convergence tables)
EXTRA = """
[[plant.plane]]
name = "T"
x = "XT"
y = "YT"
clearance_m = 0.25

[[plant.plane]]
name = "R"
x = "XR"
y = "YR"
clearance_m = 0.25

[[plugin]]
type = "lti"
on_s = 0.6
num = [0.02, -0.018]
den = [1.0, -0.9]

[[variant]]
name = "no plug-in"
plugin = []
"""
# + the post-run tables that read the signals (each window read alone from a lazy Results)
TABLES = 'tables = ["residual_harmonics", "bending_band_rms", "methods_shootout"]\n'
FULL = BASE.replace('preset = "mbc500"', 'preset = "mbc500"\nrotor_mass_kg = 2.0').replace(
    "[analysis]\n", "[analysis]\n" + TABLES) + EXTRA


def _short(text: str, duration_s: float, sim_extra: str = "") -> str:
    """The scenario over ``duration_s`` (window "steady": its second half)."""
    return text.replace("duration_s = 2.0         # simulated time [s]",
                        f"duration_s = {duration_s}\n{sim_extra}").replace(
        "start_s = 1.0\nend_s = 2.0", f"start_s = {duration_s / 2}\nend_s = {duration_s}")


def _in_memory_and_chunked(text: str, chunk_steps: int):
    """The scenario in memory and chunked to a file (``chunk_steps``-tick chunks, 64-row HDF5
    chunks), both summaries read in 1000-row blocks: ``(mem, chunked, summaries)``."""
    mp = pytest.MonkeyPatch()
    mp.setattr(run_record_mod, "BUFFER_ROWS", 64)
    mp.setattr(lazy_mod, "BLOCK_ROWS", 1000)
    try:
        mem = amblab.run(text, stream=False)
        chunked = amblab.run(text, stream=True, chunk_steps=chunk_steps)
        return mem, chunked, mem.summary(), chunked.summary()
    finally:
        mp.undo()


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    """FULL in memory and in 16-tick chunks (about as many chunks as a 600 s run has by
    default: 1250 kernel calls, 313 HDF5 writes)."""
    return _in_memory_and_chunked(FULL, 16)


#: what a run measures of its own speed, not a result
_TIMINGS = ("wall_s", "wall_ms_per_simulated_s", "recorded_to_file", "cpu_us_per_sample",
            "cost_estimate")  # the estimate before a run times a probe of the loop


def _compare(a, b, path, bad):
    """Every number of two summaries equal to 1e-12 (relative), timings aside."""
    if isinstance(a, dict):
        assert set(a) == set(b), (path, set(a) ^ set(b))
        for k in a:
            if k not in _TIMINGS:
                _compare(a[k], b[k], f"{path}/{k}", bad)
    elif isinstance(a, list):
        assert len(a) == len(b), path
        for i, (u, v) in enumerate(zip(a, b, strict=True)):
            _compare(u, v, f"{path}[{i}]", bad)
    elif isinstance(a, float) and not isinstance(a, bool):
        if not math.isclose(a, b, rel_tol=1e-12, abs_tol=1e-300):
            bad.append((path, a, b))
    else:
        assert a == b, (path, a, b)


def test_chunked_run_gives_the_in_memory_summary(pair):
    """The whole summary (windows, ISO verdicts, the convergence tables and the post-run
    tables) of the chunked run equals the run in memory's to 1e-12, its variant's too."""
    mem, chunked, s_mem, s_chunked = pair
    assert not mem.lazy and chunked.lazy and chunked.h5_path.is_file()
    for name in mem.signals:  # the chunk loop is bit-identical to the run in memory
        assert np.array_equal(mem.signals[name], np.asarray(chunked.signals[name]))
    assert {"iso", "tables", "windows"} <= set(s_mem)
    assert {"convergence_s", "harmonic_convergence_s", "residual_harmonics",
            "bending_band_rms", "methods_shootout"} <= set(s_mem["tables"])
    assert s_mem["tables"]["harmonic_convergence_s"]["plugin0"]["y"]["XT"]["1"] > 0
    meta = {k: v for k, v in s_mem["meta"].items() if k not in _TIMINGS}
    bad: list = []
    _compare(meta, {k: s_chunked["meta"][k] for k in meta}, "meta", bad)
    for key in ("windows", "tables", "iso", "orders"):
        _compare(s_mem[key], s_chunked[key], key, bad)
    assert list(s_mem["variants"]) == ["no plug-in"] and chunked.variants["no plug-in"].lazy
    for key in ("windows", "iso", "tables"):  # a variant's run, chunked to its own file
        _compare(s_mem["variants"]["no plug-in"][key], s_chunked["variants"]["no plug-in"][key],
                 f"variant/{key}", bad)
    assert not bad, bad[:5]


def test_summary_harmonics_are_the_least_squares_fit(pair):
    """The summary's harmonics (normal equations summed over 1000-row blocks) against
    numpy's lstsq on the whole window (amblab.analysis.harmonics.harmonics): to 1e-12 of
    the channel's RMS, the rounding floor of a least-squares fit."""
    from amblab.analysis.harmonics import harmonics

    mem, _, s_mem, _ = pair
    n_checked = 0
    for w, entry in zip(mem.windows, s_mem["windows"], strict=True):
        span, reason = mem.window_span(w)
        if reason is not None:
            continue
        for name, chans in entry["signals"].items():
            c = np.asarray(harmonics(mem.signals[name][span], mem.theta_rad[span], mem.orders))
            c = c.reshape(len(mem.orders), -1)
            for j, (ch, item) in enumerate(chans.items()):
                for i, o in enumerate(mem.orders):
                    h = item["harmonics"][f"{o:g}"]
                    got = h["amplitude"] * np.exp(1j * math.radians(h["phase_deg"]))
                    assert abs(got - c[i, j]) <= 1e-12 * item["rms"], (w.name, name, ch, o)
                    n_checked += 1
    assert n_checked >= 2 * 3 * 4


def test_xu_tables_from_the_file_equal_the_run_in_memory():
    """xu-2017 (its base run, 1 s): the force table (harmonics of z and of the Eq. 21-23
    estimate per window) and the convergence tables of a chunked run, read in 1000-row
    blocks, equal the run in memory's."""
    text = example_text("xu-2017")
    text = "\n".join(line for line in text[: text.index("[[variant]]")].splitlines()
                     if not line.startswith("reference_run"))  # a variant's name
    text = text.replace("duration_s = 2.0", "duration_s = 1.0").replace(
        "start_s = 1.5\nend_s = 2.0", "start_s = 0.8\nend_s = 1.0").replace(  # 1 s is enough
        '"xu2017_rc_analysis"', "")  # reads no signal (the loop's design only)
    _, chunked, a, b = _in_memory_and_chunked(text, 97)
    assert chunked.lazy and {"xu2017_force_db", "convergence_s",
                             "harmonic_convergence_s"} <= set(a["tables"])
    assert set(a["tables"]["xu2017_force_db"]["windows"]["after"]) >= {"fx", "fx_est"}
    bad: list = []
    _compare(a["tables"], b["tables"], "tables", bad)
    _compare(a["windows"], b["windows"], "windows", bad)
    assert not bad, bad[:5]


def test_chunked_file_is_the_usual_results_file(pair, tmp_path):
    """Same dataset names and attributes as a file written from memory; chunked, stored
    plain as from memory (no ``compress``); xarray reads it; Results.read gives a window;
    from_hdf5 reads it back."""
    mem, chunked, _, _ = pair
    write_results(mem, tmp_path / "mem", plots=False)
    files = write_results(chunked, tmp_path / "chunked", plots=False)
    with h5py.File(tmp_path / "mem" / "results.h5") as fa, h5py.File(files["results.h5"]) as fb:
        names_a, names_b = [], []
        fa.visit(names_a.append)
        fb.visit(names_b.append)
        assert names_a == names_b
        for name in ("time_s", "signals/y", "signals/u", "theta_rad"):
            assert dict(fa[name].attrs).keys() == dict(fb[name].attrs).keys()
            assert fb[name].chunks is not None
            assert fb[name].compression is fa[name].compression is None  # plain
            assert np.array_equal(fa[name][()], fb[name][()])
        assert list(fa["signals"]) == list(fb["signals"])
        v = "variants/no plug-in/signals/ym"  # a lazy variant copied block by block
        assert fb[v].compression == "gzip" and np.array_equal(fa[v][()], fb[v][()])
    ds = xr.open_dataset(files["results.h5"], group="signals", engine="h5netcdf")
    assert list(ds["y"].coords["y_channel"].values) == ["XT", "XR", "YT", "YR"]
    assert np.array_equal(ds["y"].values, mem.signals["y"])
    ds.close()
    back = amblab.Results.from_hdf5(files["results.h5"], lazy=True)
    t, y = back.read("y", 1.0, 1.25)
    k0, k1 = np.searchsorted(mem.time_s, [1.0, 1.25])
    assert np.array_equal(t, mem.time_s[k0:k1]) and np.array_equal(y, mem.signals["y"][k0:k1])
    view = chunked.window_view()  # what the figures of a lazy Results are drawn from
    assert not view.lazy and view.time_s[0] == 0.0
    assert np.array_equal(view.signals["u"], mem.signals["u"][: len(view.time_s)])
    summary = json.loads((tmp_path / "chunked" / "summary.json").read_text())
    # summary.json: the summary of the file (in the default blocks)
    assert summary["windows"] == json.loads(json.dumps(chunked.summary()["windows"]))


def test_inputs_by_chunk_are_the_whole_run_arrays():
    """RunInputs in uneven chunks concatenates to chunk(0, n) bit for bit: noise generators
    carried over, the unbalance force's gradient across chunk edges, measured speed noise."""
    text = _short(BASE, 0.6).replace(
        'kind = "runout"\namplitude = 0.02\nphase_deg = 0.0\nwhirl = "forward"\n'
        'channels = ["XT", "YT"]', 'kind = "force"\namplitude = 1.0e-6\nphase_deg = 0.0\n'
        'whirl = "forward"\nchannels = ["dXT", "dYT"]', 1)
    assert 'kind = "force"' in text
    text += "\n[measurement]\nspeed_noise_hz = 0.5\nspeed_noise_seed = 3\nencoder_counts = 512\n"
    scn = load_scenario(text)
    src = RunInputs(InputSpec.of(scn), resolve_plant(scn.plant))
    whole = src.chunk(0, scn.n_steps)
    edges = [0, 1, 2, 7, 100, 101, 333, scn.n_steps]
    parts = [src.chunk(a, b) for a, b in zip(edges[:-1], edges[1:], strict=True)]
    for key in whole.exo:
        assert np.array_equal(np.vstack([p.exo[key] for p in parts]), whole.exo[key]), key
    for attr in ("speed_hz", "theta_rad", "speed_meas_hz", "theta_meas_rad"):
        assert np.array_equal(np.concatenate([getattr(p, attr) for p in parts]),
                              getattr(whole, attr)), attr
    assert np.any(whole.exo["d_in"] != 0.0) and np.any(whole.exo["d_sens"] != 0.0)


@pytest.fixture(scope="module")
def full_record():
    """A 1 s run recording every tick (the reference of the decimation tests)."""
    return amblab.run(_short(BASE, 1.0), stream=False)


@pytest.mark.parametrize("antialias", ["none", "mean", "butterworth"])
def test_record_every_against_the_full_record(full_record, antialias):
    n_dec = 7
    sim = f"record_every = {n_dec}\nrecord_antialias = \"{antialias}\""
    res = amblab.run(_short(BASE, 1.0, sim), stream=antialias == "mean", chunk_steps=500)
    x = full_record.signals["ym"]
    if antialias == "none":
        ref = x[::n_dec]
    elif antialias == "mean":  # the mean of the last N ticks (zero before the start)
        ref = np.stack([np.convolve(x[:, j], np.ones(n_dec) / n_dec)[: len(x)]
                        for j in range(x.shape[1])], axis=1)[::n_dec]
    else:  # 8th-order Butterworth at 0.8 x the new Nyquist, over the whole record at once
        sos = signal.butter(8, 0.8 / n_dec, output="sos")
        ref = signal.sosfilt(sos, x, axis=0)[::n_dec]
    got = np.asarray(res.signals["ym"])
    assert got.shape == ref.shape
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12 * np.max(np.abs(x)))
    assert np.array_equal(np.asarray(res.time_s), full_record.time_s[::n_dec])
    assert np.array_equal(np.asarray(res.theta_rad), full_record.theta_rad[::n_dec])
    assert res.meta["record_dt_s"] == pytest.approx(7e-4, rel=1e-15)


def test_record_window_against_the_full_record(full_record, tmp_path):
    sim = "record_every = 3\nrecord_window = [[0.1, 0.35], [0.6, 0.9]]"
    text = _short(BASE, 1.0, sim).replace("start_s = 0.0\nend_s = 0.5",
                                          "start_s = 0.1\nend_s = 0.3").replace(
        "start_s = 0.5\nend_s = 1.0", "start_s = 0.65\nend_s = 0.9")
    res = amblab.run(text, stream=True, chunk_steps=333)
    t = full_record.time_s
    k = np.arange(len(t))
    keep = (k % 3 == 0) & (((t >= 0.1) & (t < 0.35)) | ((t >= 0.6) & (t < 0.9)))
    assert np.array_equal(np.asarray(res.time_s), t[keep])
    assert np.array_equal(np.asarray(res.signals["u"]), full_record.signals["u"][keep])
    win = res.summary()["windows"][1]
    assert win["name"] == "steady" and win["whole_revolutions"]["start_s"] >= 0.65


@pytest.mark.parametrize(("sim", "field"), [
    ("record_every = 0", "simulation.record_every"),
    ("record_every = 2.5", "simulation.record_every"),
    ('record_every = "3"', "simulation.record_every"),
    ('record_antialias = "cheby"', "simulation.record_antialias"),
    ("record_window = [[0.5, 0.2]]", "simulation.record_window[0]"),
    ("record_window = [[0.0, 0.5], [0.4, 0.8]]", "simulation.record_window[1]"),
    ("record_window = [[0.0, 5.0]]", "simulation.record_window[0]"),
    ("record_window = [0.1, 0.2]", "simulation.record_window[0]"),
    ("record_window = [[0.0, 0.5]]", "analysis.window[1]"),
])
def test_record_options_are_validated(sim, field):
    with pytest.raises(ScenarioError) as err:
        load_scenario(_short(BASE, 2.0, sim))
    assert err.value.field == field


def test_stopped_run_leaves_a_readable_file():
    """A diverging plug-in stops the run (non-finite state): the file holds the ticks before
    the stop, is marked stopped, and equals the same run kept in memory."""
    text = BASE + "\n[[plugin]]\ntype = \"lti\"\non_s = 0.5\nnum = [1.0e-3]\nden = [1.0, -1.5]\n"
    errs = []
    for stream in (False, True):
        with pytest.raises(SimulationError) as err:
            amblab.run(text, certify_first=False, stream=stream, chunk_steps=777)
        errs.append(err.value)
    mem, filed = errs[0].results, errs[1].results
    assert filed.lazy and filed.meta["n_steps_run"] == mem.meta["n_steps_run"]
    back = amblab.Results.from_hdf5(filed.h5_path)
    tick = back.meta["n_steps_run"]
    assert back.meta["stopped"]["reason"] == "non-finite"
    assert back.meta["stopped"]["block"] == "plugin0"
    assert back.meta["stopped"]["t_s"] == pytest.approx(tick * 1e-4, rel=1e-12)
    assert len(back.time_s) == tick == len(mem.time_s) and 0 < tick < 20_000
    for name in mem.signals:
        assert np.array_equal(back.signals[name], mem.signals[name], equal_nan=True)


@pytest.mark.parametrize("name", sorted(SHORT))
def test_every_example_recorded_to_a_file_gives_its_summary(name, monkeypatch):
    """Every shipped example (its base run, 0.1 s, one window, as the fuzz test shortens
    them) recorded to a file in 101-tick chunks and read back in 333-row blocks: the whole
    summary, tables included, equals the run in memory's (a table that cannot read a lazy
    Results would raise here)."""
    monkeypatch.setattr(lazy_mod, "BLOCK_ROWS", 333)
    mem = amblab.run(scenario_from_dict(SHORT[name]), stream=False)
    chunked = amblab.run(scenario_from_dict(SHORT[name]), stream=True, chunk_steps=101)
    assert chunked.lazy and not mem.lazy
    a, b = mem.summary(), chunked.summary()
    bad: list = []
    for key in ("windows", "tables", "iso", "orders"):
        if key in a:
            _compare(a[key], b[key], key, bad)
    assert not bad, bad[:5]


def test_a_run_recorded_to_a_file_says_it_is_analysing():
    """After the bar reaches 100 %, a streamed run's tables read the file by blocks (with a
    plug-in: 16.7 s after 600 s simulated): the progress says so instead of standing still."""
    import io

    from amblab.cli.progress import Progress

    buf = io.StringIO()
    p = Progress(1, "run", buf, min_seconds=0)
    amblab.run(_short(BASE, 1.0), progress=p, stream=True)
    p.close()
    lines = buf.getvalue().splitlines()
    done = next(i for i, line in enumerate(lines) if "100%" in line)
    assert lines[0].startswith("run [compiling and certifying...]")
    assert any(line.startswith("run [analysing...]") for line in lines[done + 1:]), lines

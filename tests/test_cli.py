"""Tests of the command line (amblab.cli) and the progress bar (amblab.cli.progress).

``main(argv)`` runs in-process and returns the exit code; ``run`` goes through the real
runner on short scenarios (output directory, table, exit codes, nothing left behind on
Ctrl-C or on an unstable design).
"""

from __future__ import annotations

import io
import json
import os
import signal
import tomllib
from importlib import resources
from pathlib import Path

import h5py
import numpy as np
import pytest

from _example_runs import SHARED_EXAMPLES
from _progress_fakes import Clock, Tty
from _shootout import NAME as SHOOTOUT
from _shootout import short_text as shootout_short_text
from amblab import __version__
from amblab.cli import format_summary_table, main
from amblab.cli.progress import Progress, format_duration
from amblab.results import Results
from amblab.scenario import example_names, example_text
from golden.fingerprint import GOLDEN, compare, fingerprint_run

EXAMPLE = "mbc500-lqgi"


def _example_file_text(name: str) -> str:
    return (resources.files("amblab") / "examples" / f"{name}.toml").read_text(encoding="utf-8")


def _one_line_error(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("amblab: error: "), err
    assert "Traceback" not in err
    return lines[0]


# ------------------------------------------------------------------------- examples, example
def test_examples_lists_names_and_descriptions(capsys):
    assert main(["examples"]) == 0
    out = capsys.readouterr().out
    lines = out.strip().splitlines()
    desc = tomllib.loads(_example_file_text(EXAMPLE))["meta"]["description"]
    assert any(line.startswith(EXAMPLE) and line.endswith(desc) for line in lines), out


def test_example_prints_the_toml(capsys):
    assert main(["example", EXAMPLE]) == 0
    out = capsys.readouterr().out
    assert tomllib.loads(out)["meta"]["name"] == tomllib.loads(_example_file_text(EXAMPLE))[
        "meta"
    ]["name"]
    assert out.rstrip("\n") == _example_file_text(EXAMPLE).rstrip("\n")


def test_unknown_example_lists_the_available_names(capsys):
    assert main(["example", "no-such-example"]) == 2
    captured = capsys.readouterr()
    line = _one_line_error(captured.err)
    assert "no-such-example" in line and EXAMPLE in line
    assert captured.out == ""


def test_run_unknown_example(capsys, tmp_path):
    assert main(["run", "--example", "nope", "--out", str(tmp_path / "o")]) == 2
    assert EXAMPLE in _one_line_error(capsys.readouterr().err)
    assert not (tmp_path / "o").exists()


def test_run_missing_scenario_file(capsys, tmp_path):
    missing = tmp_path / "missing.toml"
    out = tmp_path / "out"
    assert main(["run", str(missing), "--out", str(out)]) == 2
    line = _one_line_error(capsys.readouterr().err)
    assert "missing.toml" in line
    assert not out.exists()


def test_run_invalid_toml(capsys, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[simulation\ndt_s = 1e-4\n")
    assert main(["run", str(bad), "--out", str(tmp_path / "out")]) == 2
    assert "TOML" in _one_line_error(capsys.readouterr().err)


def test_run_needs_exactly_one_source(capsys, tmp_path):
    assert main(["run"]) == 2  # no arguments: the usage of 'run', on stderr
    err = capsys.readouterr().err
    assert err.startswith("usage: amblab run") and "--example NAME" in err
    assert "--no-plots" in err and "Traceback" not in err
    f = tmp_path / "a.toml"
    f.write_text("")
    assert main(["run", str(f), "--example", EXAMPLE]) == 2
    _one_line_error(capsys.readouterr().err)


def test_version_and_usage(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"amblab {__version__}"
    assert main([]) == 2  # a command is required (argparse usage error)
    assert main(["frobnicate"]) == 2


# ------------------------------------------------------------------- run, the real runner
def _short_scenario(tmp_path, duration_s: float = 0.2, extra: str = "") -> str:
    text = _example_file_text(EXAMPLE).replace("duration_s = 2.0", f"duration_s = {duration_s}")
    text = text.replace("end_s = 0.5", "end_s = 0.1").replace("start_s = 1.0", "start_s = 0.1")
    text = text.replace("end_s = 2.0", f"end_s = {duration_s}") + extra
    path = tmp_path / "short.toml"
    path.write_text(text)
    return str(path)


def test_run_writes_results_and_prints_table(capsys, tmp_path):
    # y alone summarized: ym and u would add their time, zoom and spectrum figures, drawn by
    # the same per-signal code as y's (2 s of drawing for nothing more checked)
    path = Path(_short_scenario(tmp_path))
    text = path.read_text()
    assert 'signals = ["y", "ym", "u"]' in text
    path.write_text(text.replace('signals = ["y", "ym", "u"]', 'signals = ["y"]'))
    out = tmp_path / "demo"
    assert main(["run", str(path), "--out", str(out)]) == 0
    captured = capsys.readouterr()
    assert {"results.h5", "summary.json", "speed.png", "time_y.png", "spectrum_y.png",
            "sensitivity.png", "bode_controller.png", "nyquist.png", "orbit_T.png",
            "orbit_R.png"} <= {p.name for p in out.iterdir()}
    for name in ("sensitivity.png", "bode_controller.png", "nyquist.png", "orbit_T.png"):
        assert (out / name).stat().st_size > 20_000, name   # drawn, not blank
    assert str(out) in captured.out
    table = captured.out.splitlines()
    header = next(line for line in table if line.startswith("window"))
    assert "RMS" in header and "1x amplitude" in header
    row = next(line for line in table if line.startswith("steady") and " XT " in line)
    assert "dB re 1 V" in row
    assert "running" in captured.err


def test_run_quiet_no_plots(capsys, tmp_path):
    out = tmp_path / "o"
    assert main(["run", _short_scenario(tmp_path), "--out", str(out), "--quiet",
                 "--no-plots"]) == 0
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err == ""
    # no figures; the report (without them) unless --no-report
    assert sorted(p.name for p in out.iterdir()) == ["report.html", "results.h5",
                                                     "summary.json"]


def test_run_interrupted_exits_130_and_leaves_nothing(capsys, tmp_path):
    """A real SIGINT during a long run: exit 130 and no results written."""
    path = _short_scenario(tmp_path, duration_s=300.0)
    out = tmp_path / "o"
    old = signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.setitimer(signal.ITIMER_REAL, 0.0)
    previous = signal.signal(signal.SIGALRM, lambda *_: os.kill(os.getpid(), signal.SIGINT))
    try:
        signal.setitimer(signal.ITIMER_REAL, 2.5)
        assert main(["run", path, "--out", str(out), "--quiet"]) == 130
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)
        signal.signal(signal.SIGINT, old)
    assert "interrupted" in capsys.readouterr().err
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["short.toml"]


def test_an_interrupt_swallowed_in_a_weakref_callback_is_raised_again():
    """Python ignores an exception raised in a weakref callback or ``__del__`` (h5py's, a lazy
    result's file removal): a Ctrl-C landing there is kept and raised between chunks."""
    import time
    import weakref

    from amblab.cli._common import raise_pending, sigterm_as_interrupt

    class Obj:
        pass

    def callback():
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.05)  # the handler runs here, inside the callback: its exception is lost

    with sigterm_as_interrupt():
        obj = Obj()
        weakref.finalize(obj, callback)
        del obj
        with pytest.raises(KeyboardInterrupt):
            raise_pending()


def test_run_unstable_design_is_one_line_and_writes_nothing(capsys, tmp_path):
    """A PD too weak to hold the open-loop unstable MBC500 is refused before simulation."""
    path = tmp_path / "weak.toml"
    text = _example_file_text(EXAMPLE).replace(
        'type = "lqgi"            #', 'type = "pid"\nkp = 0.05\ntau_d_s = 1e-4\n#').replace(
        'estimator = "current"\n', "")
    path.write_text(text)
    out = tmp_path / "o"
    assert main(["run", str(path), "--out", str(out), "--quiet"]) == 2
    line = _one_line_error(capsys.readouterr().err)
    assert "spectral radius" in line and "Hz" in line
    assert not out.exists()


def test_format_summary_table_zero_speed_shows_dash():
    n = 1000
    t = np.arange(n) * 1e-4
    r = Results(t, {"y": np.ones((n, 1)) * 1e-6}, {"y": ["XT"]}, {"y": ["m"]}, np.zeros(n),
                np.zeros(n))
    lines = format_summary_table(r.summary()).splitlines()
    assert lines[1].split() == ["whole", "y", "XT", "1", "\u00b5m", "-"]


# ------------------------------------------------------------------------------- progress
def test_progress_silent_for_short_runs():
    clock, out = Clock(), Tty()
    p = Progress(100, "run", stream=out, min_seconds=1.0, clock=clock)
    for k in range(101):
        clock.t = k * 0.009
        p.update(k)
    p.close()
    assert out.getvalue() == ""


def test_progress_tty_rewrites_one_line_with_eta():
    clock, out = Clock(), Tty()
    p = Progress(1000, "mbc500", stream=out, min_seconds=1.0, scale=1e-3, unit="s", clock=clock)
    clock.t = 10.0
    p(500, 1000)  # callback form
    text = out.getvalue()
    assert text.startswith("\r") and "\n" not in text
    assert "mbc500" in text and " 50%" in text and "0.50/1.00 s" in text
    assert "elapsed 0:10" in text and "ETA 0:10" in text
    clock.t = 20.0
    p.update(1000)
    p.close()
    final = out.getvalue().split("\r")[-1]
    assert final.endswith("\n") and "100%" in final and "ETA 0:00" in final


def test_progress_log_prints_occasional_lines():
    clock, out = Clock(), io.StringIO()
    with Progress(10_000, "run", stream=out, min_seconds=0.5, clock=clock) as p:
        for k in range(10_001):
            clock.t = k * 1e-3
            p.update(k)
    lines = out.getvalue().splitlines()
    assert "\r" not in out.getvalue()
    assert 5 <= len(lines) <= 12
    assert "100%" in lines[-1] and "10000/10000 steps" in lines[-1]


def test_format_duration():
    assert format_duration(0) == "0:00"
    assert format_duration(61) == "1:01"
    assert format_duration(float("inf")) == "--:--"


def _check_report(out, summary):
    """The example's report.html (written by ``amblab run``): a section per window, and the
    stability table's peak |S| per axis equal to summary.json's (4 significant digits)."""
    from _browser import parse_dom

    assert "report.html" in summary["files"]
    dom = parse_dom((out / "report.html").read_text(encoding="utf-8"))
    for w in summary["windows"]:
        assert f"window-{w['name']}" in dom.tables
    axes = (summary["meta"].get("stability") or {}).get("axes") or {}
    if axes:
        table = dom.tables["stability-axes"]
        names = [t for _, t in table[0][1:]]
        peak = next(r for r in table if r[0][0].get("class") == "key" and r[1][0].get(
            "data-key") == "peak_s")
        for (_, text), axis in zip(peak[1:], names, strict=True):
            assert abs(float(text) - axes[axis]["peak_s"]) <= 5e-4 * axes[axis]["peak_s"]


@pytest.mark.parametrize("name", example_names())
def test_every_builtin_example_runs(name, tmp_path, request):
    """`amblab run --example NAME` end to end; the summary holds every window and signal.

    The methods-shootout runs shortened (tests/_shootout.py, once for the suite); the
    examples other modules check too run once for the suite (``example_run``, conftest.py)."""
    if name == SHOOTOUT:
        out, text = request.getfixturevalue("shootout_out"), shootout_short_text()
    elif name in SHARED_EXAMPLES:
        out, text = request.getfixturevalue("example_run")(name)[0], example_text(name)
    else:
        out, text = tmp_path / name, example_text(name)
        assert main(["run", "--example", name, "--out", str(out), "--quiet",
                     "--no-plots"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    scn = tomllib.loads(text)
    assert [w["name"] for w in summary["windows"]] == [w["name"] for w in
                                                       scn["analysis"]["window"]]
    for w in summary["windows"]:
        assert set(w["signals"]) == set(scn["analysis"]["signals"])
    _check_report(out, summary)
    with h5py.File(out / "results.h5", "r") as f:
        assert f["signals/y"].dtype == np.float64
        n_ch = len(f["signals/y"].attrs["channels"])     # 4 for the MBC500, 1 for Okada
        assert f["signals/y"].shape == (round(scn["simulation"]["duration_s"] /
                                              scn["simulation"]["dt_s"]), n_ch)
    # Before/after check of every refactor: the recorded signals of the example (base and
    # variants) equal those of main at 6b2f9b9 to 1e-12 (tests/golden/fingerprint.py);
    # examples added later are held by their own tests.
    with np.load(GOLDEN) as g:
        ref = {k: g[k] for k in g.files if k.startswith(f"{name}|")}
    if ref:
        res = Results.from_hdf5(out / "results.h5")
        runs = {"base": res, **res.variants}
        new = {f"{name}|{label}|{k}": v for label, r in runs.items()
               for k, v in fingerprint_run(r).items()}
        bad = compare(ref, new, rtol=1e-12)
        assert not bad, "\n".join(bad[:20])


def test_golden_fingerprints_cover_the_examples_of_6b2f9b9():
    """The eight examples fingerprinted before the refactors are all still shipped (and the
    design review of issue 20 and rotor-drop of issue 25, added beside them)."""
    with np.load(GOLDEN) as g:
        names = {k.split("|", 1)[0] for k in g.files}
    assert names == {"kang-tsao-2016-constant", "kang-tsao-2016-varying", "mbc500-lqgi",
                     "mbc500-lqgi-ramp", "okada-ramp", "okada-speeds", "okada-turn-on",
                     "xu-2017", "ross-design-review", "rotor-drop", "ross-rotor-drop"}
    assert names <= set(example_names())


@pytest.mark.parametrize("argv, usage, hint", [
    (["run", "--example", "mbc500-lqgi", "--outt", "d"], "usage: amblab run", "--out"),
    (["sweep", "x.toml", "--jbos", "2"], "usage: amblab sweep", "--jobs"),
    (["report", "d", "--quite"], "usage: amblab report", "--quiet"),
])
def test_a_typo_in_an_option_suggests_the_nearest_under_the_sub_commands_usage(
        argv, usage, hint, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert usage in err and f"(did you mean {hint}?)" in err
    assert err.strip().splitlines()[-1].startswith(f"amblab {argv[0]}: error: unrecognized")

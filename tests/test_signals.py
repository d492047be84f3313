"""Every command handles SIGINT, SIGTERM, SIGHUP and SIGQUIT (issue 21): real subprocesses,
real signals.

A command is started as ``python -m amblab.cli ...`` and sent the signal when it is in the
phase under test: during the simulation (a long run), or while it writes its files (the
moment its temporary staging directory appears beside ``--out``). It must exit with
128 + the signal's number, print one line, and leave the directory as it was before: no
output directory, no staging directory, no half-written file. An interrupted sweep keeps its
finished rows and writes the partial ``summary.json`` (``complete = false``) its docstring
documents.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from _sweep_scenarios import SMALL
from amblab.results import Results

ROOT = Path(__file__).resolve().parents[1]
SIGNALS = [signal.SIGINT, signal.SIGTERM, signal.SIGHUP, signal.SIGQUIT]


def _start(args: list[str], cwd: Path) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"), MPLBACKEND="Agg")
    return subprocess.Popen([sys.executable, "-m", "amblab.cli", *args], cwd=cwd, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


class _Lines:
    """stderr of a command read line by line as it comes (a thread), so a test can send its
    signal when a given line has been printed."""

    def __init__(self, proc: subprocess.Popen) -> None:
        self.lines: list[str] = []
        self._thread = threading.Thread(target=lambda: self.lines.extend(proc.stderr),
                                        daemon=True)
        self._thread.start()

    def seen(self, *parts: str) -> bool:
        return any(all(p in line for p in parts) for line in list(self.lines))

    def text(self) -> str:
        self._thread.join(timeout=30)
        return "".join(self.lines)


def _interrupt_when(proc: subprocess.Popen, ready, signum: int, timeout_s: float = 240.0,
                    stderr: _Lines | None = None) -> tuple[int, str]:
    """Send ``signum`` once ``ready()`` holds (polled every 10 ms); the exit code and stderr
    (read by ``stderr`` when given)."""
    t0 = time.monotonic()
    while not ready():
        if proc.poll() is not None:
            err = stderr.text() if stderr else proc.communicate()[1]
            pytest.fail(f"the command ended (exit {proc.returncode}) before the phase under "
                        f"test: {err[-2000:]}")
        if time.monotonic() - t0 > timeout_s:
            proc.kill()
            pytest.fail("the phase under test never came")
        time.sleep(0.01)
    proc.send_signal(signum)
    try:
        if stderr is None:
            _out, err = proc.communicate(timeout=120)
        else:
            proc.wait(timeout=120)
            err = stderr.text()
    except subprocess.TimeoutExpired:
        proc.kill()
        pytest.fail("the command did not end after the signal")
    return proc.returncode, err


def _staging(parent: Path, name: str):
    """``ready()``: the staging directory of an atomic write of ``name`` exists in parent."""
    return lambda: any(p.name.startswith(f".{name}.") for p in parent.iterdir())


def _listing(root: Path) -> list[str]:
    return sorted(str(p.relative_to(root)) for p in root.rglob("*"))


def _short(tmp_path: Path, duration_s: float) -> Path:
    path = tmp_path / "short.toml"
    text = SMALL.replace("duration_s = 0.3", f"duration_s = {duration_s}")
    if duration_s > 0.3:  # the windows as they are; the recording kept small
        text = text.replace('record = ["ym", "u"]', 'record = ["ym"]')
    path.write_text(text, encoding="utf-8")
    return path


def _assert_interrupted(code: int, err: str, signum: int) -> None:
    assert code == 128 + signum, err
    lines = err.strip().splitlines()
    assert lines and "Traceback" not in err, err
    name = signal.Signals(signum).name
    assert (name in lines[-1]) if signum != signal.SIGINT else ("interrupted" in lines[-1])


@pytest.mark.parametrize("signum", SIGNALS, ids=lambda s: signal.Signals(s).name)
def test_run_interrupted_in_the_simulation_leaves_nothing(tmp_path, signum):
    scn = _short(tmp_path, 200.0)
    before = _listing(tmp_path)
    proc = _start(["run", str(scn), "--out", str(tmp_path / "o"), "--no-plots"], tmp_path)
    err_lines = _Lines(proc)

    def simulating() -> bool:  # the progress line shows the run has started ticking (a
        # simulated 200 s takes about 2 s of the C engine: a time after the start would miss it)
        return err_lines.seen("%", "/200.00 s")
    code, err = _interrupt_when(proc, simulating, signum, stderr=err_lines)
    _assert_interrupted(code, err, signum)
    assert "no results were written" in err
    assert _listing(tmp_path) == before


@pytest.mark.parametrize("signum", [signal.SIGHUP, signal.SIGQUIT],
                         ids=lambda s: signal.Signals(s).name)
def test_run_interrupted_while_writing_figures_leaves_nothing(tmp_path, signum):
    scn = _short(tmp_path, 0.3)
    before = _listing(tmp_path)
    proc = _start(["run", str(scn), "--out", str(tmp_path / "o"), "--quiet"], tmp_path)
    code, err = _interrupt_when(proc, _staging(tmp_path, "o"), signum)
    _assert_interrupted(code, err, signum)
    assert _listing(tmp_path) == before


def _results_file(path: Path, n: int = 400_000, width: int = 8) -> Path:
    rng = np.random.default_rng(1)
    t = np.arange(n) * 1e-4
    r = Results(t, {"y": rng.standard_normal((n, width))},
                {"y": [f"c{j}" for j in range(width)]}, {"y": ["V"] * width},
                np.full(n, 50.0), 2 * np.pi * 50.0 * t, meta={"name": "big"})
    r.to_hdf5(path)
    return path


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM],
                         ids=lambda s: signal.Signals(s).name)
def test_export_csv_interrupted_while_writing_leaves_no_csv(tmp_path, signum):
    h5 = _results_file(tmp_path / "big.h5")
    out = tmp_path / "csv"
    out.mkdir()
    (out / "keep.txt").write_text("mine")  # what was there before stays, alone
    before = _listing(tmp_path)
    proc = _start(["export-csv", str(h5), "--out", str(out)], tmp_path)
    code, err = _interrupt_when(proc, _staging(tmp_path, "csv"), signum)
    _assert_interrupted(code, err, signum)
    assert "no results were written" in err
    assert _listing(tmp_path) == before


def test_analyze_interrupted_by_sighup_while_writing_leaves_nothing(tmp_path):
    before = _listing(tmp_path)
    proc = _start(["analyze", "--example", "rig-capture", "--out", str(tmp_path / "rig")],
                  tmp_path)
    code, err = _interrupt_when(proc, _staging(tmp_path, "rig"), signal.SIGHUP)
    _assert_interrupted(code, err, signal.SIGHUP)
    assert _listing(tmp_path) == before


def test_codegen_interrupted_by_sigterm_leaves_nothing(tmp_path):
    before = _listing(tmp_path)
    t0 = time.monotonic()
    proc = _start(["codegen", "--example", "kang-tsao-2016-varying", "--out",
                   str(tmp_path / "c")], tmp_path)
    code, err = _interrupt_when(proc, lambda: time.monotonic() - t0 > 4.0, signal.SIGTERM)
    _assert_interrupted(code, err, signal.SIGTERM)
    assert _listing(tmp_path) == before


def test_compare_interrupted_by_sigquit_while_drawing_leaves_nothing(tmp_path):
    t = np.arange(20_000) * 1e-4
    y = np.sin(2 * np.pi * 50.0 * t)[:, None] * [1.0, 0.5]
    for name, k in (("sim", 1.0), ("cap", 0.9)):
        r = Results(t, {"y": k * y}, {"y": ["XT", "YT"]}, {"y": ["V", "V"]},
                    np.full(t.size, 50.0), 2 * np.pi * 50.0 * t, meta={"name": name})
        (tmp_path / name).mkdir()
        r.to_hdf5(tmp_path / name / "results.h5")
    before = _listing(tmp_path)
    proc = _start(["compare", "sim", "cap", "--out", str(tmp_path / "cmp")], tmp_path)
    code, err = _interrupt_when(proc, _staging(tmp_path, "cmp"), signal.SIGQUIT)
    _assert_interrupted(code, err, signal.SIGQUIT)
    assert _listing(tmp_path) == before


def test_sweep_interrupted_keeps_its_rows_and_writes_the_partial_summary(tmp_path):
    scn = tmp_path / "sweep.toml"
    scn.write_text(SMALL + '\n[sweep]\nmode = "grid"\nkeep = 0\n[[sweep.parameter]]\n'
                   'path = "plugin[0].rho"\nstart = 0.95\nstop = 0.99\nnum = 40\n',
                   encoding="utf-8")
    out = tmp_path / "sw"
    proc = _start(["sweep", str(scn), "--out", str(out), "--jobs", "1", "--no-plots"],
                  tmp_path)

    def two_rows() -> bool:
        runs = out / "runs"
        return runs.is_dir() and len([p for p in runs.iterdir() if p.suffix == ".json"]) >= 2
    code, err = _interrupt_when(proc, two_rows, signal.SIGTERM)
    _assert_interrupted(code, err, signal.SIGTERM)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["complete"] is False and 2 <= summary["n_runs"] < 40
    rows = (out / "sweep.csv").read_text().strip().splitlines()
    assert len(rows) == 1 + summary["n_runs"]
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]

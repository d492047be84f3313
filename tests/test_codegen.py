"""Generated C against the engine: every block kind sample by sample, every shipped example's
controller through ``make check`` (gcc, the trace of a real engine run)."""

from __future__ import annotations

import json
import re
import subprocess

import numpy as np
import pytest

from _block_cases import CASES, DT, N
from amblab.cli import main
from amblab.codegen import emit_program
from amblab.codegen.controller import controller_pieces, write_controller
from amblab.codegen.loop_driver import compile_loop, run_loop
from amblab.errors import ConfigError
from amblab.runner import build_loop
from amblab.scenario import example_names, example_text, load_scenario
from amblab.sim import LoopBuilder, simulate


@pytest.mark.parametrize("case", sorted(CASES))
def test_block_c_equals_numba_step(case, tmp_path):
    """The block's C (double build) against its numba step, every sample (whole-loop mode:
    the block fed by the same exogenous samples, speed and angle)."""
    b, exo, speed, theta = CASES[case]()
    prog = b.build()
    ref = simulate(prog, N, exo=exo, speed_hz=speed, theta_rad=theta)["y"]
    cprog = emit_program(prog, None, prog.exogenous, ["y"], whole_loop=True, name="blk")
    exe = compile_loop(cprog, tmp_path)
    u = np.hstack([np.asarray(exo[k]).reshape(N, -1) for k in prog.exogenous])
    y, _ = run_loop(exe, u, DT, speed, theta, n_outputs=ref.shape[1])
    assert np.max(np.abs(y - ref)) <= 1e-12 * np.max(np.abs(ref))
    assert np.any(ref != 0)


def _trace_ticks(scn) -> int:
    on = max((float(p.get("on_s", 0.0)) for p in scn.plugins), default=0.0)
    return int(round(min(scn.duration_s, on + 0.1) / scn.dt_s))


#: variants whose controllers hold blocks no base run has (the base of every example is run)
VARIANTS = [("methods-shootout", "notch 1x-3x"), ("okada-ramp", "time-domain RC"),
            ("kang-tsao-2016-constant", "3-peak ZPEC per-peak"),
            ("kang-tsao-2016-varying", "three-peak with notch")]
RUNS = [(name, None) for name in example_names()] + VARIANTS


@pytest.fixture(scope="session")
def example_controllers(tmp_path_factory):
    """Every shipped example's controller (and VARIANTS') written once; each trace covers
    every switch-on. The loops are built without their stability report (frequency
    responses of the loop that the controller's C does not depend on)."""
    out = {}
    root = tmp_path_factory.mktemp("controllers")
    for name, variant in RUNS:
        scn = load_scenario(example_text(name))
        if variant is not None:
            scn = next(v for v in scn.variants if v.label == variant)
        loop = build_loop(scn, stability_report=False)
        folder = root / f"{name}-{len(out)}"
        out[(name, variant)] = (write_controller(loop, folder, _trace_ticks(scn)), loop, scn)
    return out


@pytest.mark.parametrize("run", RUNS, ids=[f"{n}|{v}" if v else n for n, v in RUNS])
def test_make_check_replays_every_example_to_1e12(run, example_controllers):
    files, loop, scn = example_controllers[run]
    folder = files["Makefile"].parent
    res = subprocess.run(["make", "-s", "-C", str(folder), "check"], capture_output=True,
                         text=True, check=False)
    assert res.returncode == 0, res.stdout + res.stderr
    err = float(re.search(r"max relative error: (\S+)", res.stdout).group(1))
    assert err <= 1e-12
    assert float(re.search(r"ns per step: (\S+)", res.stdout).group(1)) > 0
    # the trace is a real run: the control is not zero after the plug-ins are on
    raw = np.fromfile(files["trace.bin"], np.uint8)
    n, nym, nu = np.frombuffer(raw[8:32].tobytes(), "<i8")
    rec = np.frombuffer(raw[40:].tobytes(), "<f8").reshape(n, 3 + nym + nu)
    assert n == _trace_ticks(scn) and np.max(np.abs(rec[:, 3 + nym:])) > 0
    assert np.array_equal(rec[:, 0], np.arange(n) * scn.dt_s)
    info = json.loads(files["controller.json"].read_text())
    assert info["u"]["channels"] == list(loop.plant.inputs)
    src = files["amblab_controller.c"].read_text()
    assert "#include <math.h>" in src and "malloc" not in src
    assert re.findall(r"#include\s*<(\w+)\.h>", src) == ["math"]


def test_controller_reading_an_unmeasured_signal_is_refused():
    b = LoopBuilder(DT)
    b.signal("ym", 1)
    b.signal("d_out", 1)
    b.sum("e", [("ym", -1.0)])
    b.sum("cheat", [("e", 1.0), ("d_out", 1.0)])   # reads a disturbance, not a measurement
    b.gain("C1", [[2.0]], u="cheat", y="u")
    with pytest.raises(ConfigError, match="sum:cheat.*d_out"):
        controller_pieces(b.build())
    b = LoopBuilder(DT)
    b.signal("ym", 1)
    b.gain("G", [[1.0]], u="speed_hz", y="w")       # the true speed is not measured
    b.sum("u", [("ym", -1.0), ("w", 1.0)])
    with pytest.raises(ConfigError, match="'G'.*true rotor speed"):
        controller_pieces(b.build())


def test_cli_codegen_writes_the_files_and_refuses_bad_input(tmp_path, capsys):
    out = tmp_path / "ok"
    assert main(["codegen", "--example", "okada-speeds", "--seconds", "0.6",
                 "--out", str(out)]) == 0
    assert {p.name for p in out.iterdir()} == {"amblab_controller.h", "amblab_controller.c",
                                               "replay.c", "trace.bin", "Makefile",
                                               "controller.json"}
    assert "flops per step" in capsys.readouterr().out
    bad = tmp_path / "bad"
    assert main(["codegen", "--example", "okada-speeds", "--variant", "nope",
                 "--out", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("amblab: error: --variant") and "15 Hz" in err[0]
    assert not bad.exists()

"""``amblab.run`` to the first tick (issue 24, item 1): the stability report after the
simulation, the certification before it, and one C library per loop structure.

* the report ``amblab.run`` now computes after the simulation equals the report
  :func:`~amblab.runner.pipeline.build_loop` computes before it (the same dict), and the zone
  warning still names the caller of ``amblab.run``;
* ``[checks] max_zone`` still refuses a loop before anything is simulated;
* programs that differ only in their coefficients (a variant's plant, a linearized copy) share
  one compiled library, each run on its own coefficients, bit for bit numba's.
"""

from __future__ import annotations

import importlib
import warnings

import control
import numpy as np
import pytest

import amblab
from _block_cases import CASES, DT, N
from amblab.errors import UnstableDesignError
from amblab.runner.loop_checks import StabilityWarning
from amblab.runner.pipeline import build_loop
from amblab.sim import LoopBuilder, c_engine
from amblab.sim.certify import linearized
from test_c_engine import _all_signals

PIPE = importlib.import_module("amblab.runner.pipeline")
M_KG, KX_N_PER_M, KI_N_PER_A, DT_S = 1.0, 4.0e5, 40.0, 1e-4
KP, KI, KD, TAU = 15000.0, 1.9e6, 18.0, 5e-5   # a zone D PID (tests/test_user_systems.py)


def _scenario(**extra) -> dict:
    plant = control.tf([KI_N_PER_A], [M_KG, 0.0, -KX_N_PER_M], inputs=["i [A]"],
                       outputs=["x [m]"], name="rig")
    pid = control.tf([KD + KP * TAU, KP + KI * TAU, KI], [TAU, 1.0, 0.0])
    return {"simulation": {"dt_s": DT_S, "duration_s": 0.02},
            "speed": {"type": "constant", "speed_hz": 100.0},
            "disturbance": [{"type": "noise", "std": 1e-7, "seed": 3, "channels": ["x"]}],
            "plant": plant, "controller": pid, **extra}


def _run(d: dict):
    return amblab.run({k: v for k, v in d.items() if k not in ("plant", "controller")},
                      plant=d["plant"], controller=d["controller"])


def test_report_after_the_simulation_equals_the_report_before_it(monkeypatch):
    order = []
    for name in ("_stability_report", "record_run", "_certify_loop"):
        real = getattr(PIPE, name)

        def spy(*a, _real=real, _name=name, **k):  # the real function, its call noted
            order.append(_name)
            return _real(*a, **k)

        monkeypatch.setattr(PIPE, name, spy)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = _run(_scenario())
    assert order == ["_certify_loop", "record_run", "_stability_report"]
    zone = [w for w in caught if issubclass(w.category, StabilityWarning)]
    assert len(zone) == 1 and "zone D" in str(zone[0].message)
    assert zone[0].filename == __file__   # it names the caller of amblab.run
    assert res.meta["warnings"] == [str(zone[0].message)]
    # the report build_loop computes before any simulation (the path of a sweep's points)
    d = _scenario()
    scn = PIPE._as_scenario({k: v for k, v in d.items() if k not in ("plant", "controller")},
                            d["plant"], d["controller"], "tustin")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", StabilityWarning)
        before = build_loop(scn).stability.as_dict()
    assert res.meta["stability"] == before
    assert list(res.meta).index("stability") < list(res.meta).index("warnings")


def test_max_zone_still_refuses_before_the_simulation(monkeypatch):
    ran = []
    real = PIPE.record_run
    monkeypatch.setattr(PIPE, "record_run", lambda *a, **k: ran.append(1) or real(*a, **k))
    with pytest.raises(UnstableDesignError, match="zone D"):
        _run(_scenario(checks={"max_zone": "B"}))
    assert not ran


def _lti_loop(gain: float):
    a = np.array([[0.9, 0.05], [-0.05, 0.95]])
    sys = control.ss(a, [[1.0], [0.5]], [[gain, 0.2]], [[0.0]], DT)
    b = LoopBuilder(DT)
    b.signal("u", 1)
    b.lti("L", sys, u="u", y="y")
    return b.build()


def test_one_library_per_structure(tmp_path, monkeypatch):
    exo = {"u": np.sin(0.01 * np.arange(N))[:, None]}
    p1, p2 = _lti_loop(1.1), _lti_loop(1.3)  # (a 1 is written without a product)
    with monkeypatch.context() as m:  # an empty kernel folder (numba's kernels elsewhere)
        m.setenv("AMBLAB_CACHE_DIR", str(tmp_path))
        n0 = c_engine.compiles_done()
        e1, e2 = c_engine.c_engine(p1), c_engine.c_engine(p2)
        assert e1.path == e2.path and c_engine.compiles_done() == n0 + 1
    assert e2.compiled is False and not np.array_equal(e1.params, e2.params)
    y = p1.index("y")
    runs = []
    for p in (p1, p2):
        rec_c, x_c, _ = _all_signals(p, exo, 0.0, 0.0, N, "c")
        rec_n, x_n, _ = _all_signals(p, exo, 0.0, 0.0, N, "numba")
        assert np.array_equal(rec_c, rec_n) and np.array_equal(x_c, x_n)
        runs.append(rec_c[:, y])
    assert np.any(runs[0] != 0) and not np.array_equal(runs[0], runs[1])  # its own C


@pytest.mark.parametrize("case", ["saturation", "divergence"])
def test_a_linearized_copy_shares_the_library(case, tmp_path, monkeypatch):
    """Certification's copy with the nonlinear block switched off reads the switch at run
    time: the same library as the loop it certifies, the identity (no stop) when off."""
    b, exo, speed, theta = CASES[case]()
    prog = b.build()
    lin = linearized(prog)
    with monkeypatch.context() as m:  # an empty kernel folder
        m.setenv("AMBLAB_CACHE_DIR", str(tmp_path))
        n0 = c_engine.compiles_done()
        assert c_engine.c_engine(prog).path == c_engine.c_engine(lin).path
        assert c_engine.compiles_done() == n0 + 1
    for p in (prog, lin):
        rec_c, _, _ = _all_signals(p, exo, speed, theta, N, "c")
        rec_n, _, _ = _all_signals(p, exo, speed, theta, N, "numba")
        assert np.array_equal(rec_c, rec_n)


def test_structures_compiled_side_by_side(tmp_path, monkeypatch):
    """``prepare_libraries`` compiles each structure once (a linearized copy and a program of
    new coefficients are no new structure); the engine still gives numba's results."""
    b, exo, speed, theta = CASES["saturation"]()
    sat = b.build()
    progs = [sat, linearized(sat), _lti_loop(1.1), _lti_loop(1.3)]
    with monkeypatch.context() as m:  # an empty kernel folder
        m.setenv("AMBLAB_CACHE_DIR", str(tmp_path))
        assert c_engine.prepare_libraries(progs) == 2
        assert c_engine.prepare_libraries(progs) == 0   # built: nothing to do
        assert len(list((tmp_path / "kernels").glob("c_*.so"))) == 2
    rec_c, _, _ = _all_signals(sat, exo, speed, theta, N, "c")
    rec_n, _, _ = _all_signals(sat, exo, speed, theta, N, "numba")
    assert np.array_equal(rec_c, rec_n)

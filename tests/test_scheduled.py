"""Speed-scheduled discrete LTI block (``LoopBuilder.scheduled_lti``)."""

from __future__ import annotations

import control
import numpy as np
import pytest

from amblab.errors import ConfigError
from amblab.sim import LoopBuilder, simulate
from amblab.sim.certify import one_step_matrix
from amblab.sim.lti import lti_response

DT = 1e-3


def _gain_sched(k: float) -> control.StateSpace:
    """Discrete PI-like controller whose gain is ``k`` (2 states with a decoupled copy)."""
    c = control.ss([[0.5, 0.0], [0.0, 0.2]], [[1.0], [1.0]], [[k, 0.3]], [[0.1 * k]], DT)
    return c


def _loop(systems, grid):
    b = LoopBuilder(DT)
    b.signal("r", 1)
    b.plant("P", control.tf([1.0], [1.0, 2.0, 10.0]), u=["u"], y="y")
    b.sum("e", [("r", 1.0), ("y", -1.0)])
    b.scheduled_lti("C", systems, grid, u="e", y="u")
    return b.build()


def test_scheduled_block_equals_the_grid_system_at_a_grid_speed():
    grid = [10.0, 50.0, 100.0]
    prog = _loop([_gain_sched(k) for k in (1.0, 2.0, 4.0)], grid)
    r = np.sin(np.arange(400) * 0.05)[:, None]
    n = len(r)
    eng = simulate(prog, n, exo={"r": r}, speed_hz=np.full(n, 50.0), record=["y", "u"])
    # the independent reference: the loop with the fixed 50 Hz controller in python-control
    ref = _loop([_gain_sched(2.0)], [0.0])
    pc = lti_response(ref, {"r": r}, 0.0, outputs=["y", "u"])
    np.testing.assert_allclose(eng["y"], pc["y"], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(eng["u"], pc["u"], rtol=1e-9, atol=1e-12)


def test_scheduled_block_interpolates_linearly_between_and_clamps_outside():
    grid = [10.0, 50.0]
    prog = _loop([_gain_sched(1.0), _gain_sched(3.0)], grid)
    r = np.cos(np.arange(300) * 0.07)[:, None]
    n = len(r)
    for speed, k in ((20.0, 1.5), (40.0, 2.5), (0.0, 1.0), (80.0, 3.0)):
        eng = simulate(prog, n, exo={"r": r}, speed_hz=np.full(n, speed), record=["y"])
        ref = _loop([_gain_sched(k)], [0.0])
        pc = lti_response(ref, {"r": r}, 0.0, outputs=["y"])
        np.testing.assert_allclose(eng["y"], pc["y"], rtol=1e-9, atol=1e-12)


def test_one_step_matrix_of_a_scheduled_loop_has_the_frozen_loop_poles():
    grid = [0.0, 100.0]
    prog = _loop([_gain_sched(1.0), _gain_sched(5.0)], grid)
    m = one_step_matrix(prog, 25.0, 0.0)
    ref = _loop([_gain_sched(2.0)], [0.0])
    from amblab.sim.lti import assemble_lti

    sys = assemble_lti(ref, 0.0, outputs=["y"])
    want = np.sort_complex(np.linalg.eigvals(sys.A))
    got = np.linalg.eigvals(m)
    got = np.sort_complex(got[np.abs(got) > 1e-12])
    want = want[np.abs(want) > 1e-12]
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12)


def test_scheduled_block_rejects_mismatched_tables():
    b = LoopBuilder(DT)
    with pytest.raises(ConfigError, match="grid_hz"):
        b.scheduled_lti("C", [_gain_sched(1.0)], [1.0, 2.0], u="e", y="u")
    with pytest.raises(ConfigError, match="distinct"):
        b.scheduled_lti("C", [_gain_sched(1.0)] * 2, [1.0, 1.0], u="e", y="u")
    other = control.ss([[0.5]], [[1.0]], [[1.0]], [[0.0]], DT)
    with pytest.raises(ConfigError, match="shape"):
        b.scheduled_lti("C", [_gain_sched(1.0), other], [1.0, 2.0], u="e", y="u")

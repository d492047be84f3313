"""A sweep point's stability report of its verdicts only, and tick maps with the engine
chosen once: the same numbers as the whole report and as one engine call per state.

References: the whole stability report of the same loop (its margins, |T| and the loop with
the plug-ins off computed too) for every verdict a sweep column or ``[checks] max_zone``
reads; python-control's LQGi margins for the peak |S| of the loop without plug-ins; the
one-step matrix assembled by :func:`amblab.sim.simulate.run_ticks` column by column (the
engine chosen on every call, as before).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from _sweep_scenarios import NO_PLUGIN, SMALL
from amblab.runner import build_loop
from amblab.scenario import load_scenario
from amblab.sim.certify import linearized, one_step_matrix
from amblab.sim.frozen import tick_maps
from amblab.sim.simulate import SimState, run_ticks
from amblab.sweeps.point import TIME_COLUMNS, SweepBase, run_point


def _gain(text: str, g: float) -> str:
    return text.replace("[plant]\n", f"[plant]\ngain_scale = {g!r}\n", 1)


@pytest.mark.parametrize("gain", [1.0, 1.6, 2.5])  # zone A, B; D with the MIMO loop unstable
def test_the_verdicts_are_the_whole_reports(gain):
    """Per axis peak |S|, its frequency, zone and stability, the loop's zone and stability:
    equal (==) to the whole report's; the margins not computed are NaN."""
    scn = load_scenario(_gain(SMALL, gain))
    whole = build_loop(scn, modes=False).stability
    fast = build_loop(scn, modes=False, stability_report="verdicts").stability
    assert fast.zone == whole.zone and fast.stable == whole.stable
    assert not fast.verdict.complete and whole.verdict.complete
    assert fast.without_plugins is None and whole.without_plugins is not None
    wa, fa = whole.worst_per_axis(), fast.worst_per_axis()
    assert list(fa) == list(wa) == ["XT", "XR", "YT", "YR"]
    for ch in wa:
        w, f = wa[ch].margins, fa[ch].margins
        assert (f.peak_sensitivity, f.peak_sensitivity_freq_hz, f.iso_zone, f.stable) == (
            w.peak_sensitivity, w.peak_sensitivity_freq_hz, w.iso_zone, w.stable)
        assert math.isnan(f.phase_margin_deg) and math.isnan(fa[ch].peak_t)
        assert math.isfinite(w.phase_margin_deg) or not w.stable
    assert fast.as_dict()["complete"] is False and "complete" not in whole.as_dict()


def test_verdicts_of_the_loop_without_plugins_match_python_control():
    """No plug-in: the one report there is; its peak |S| against the LQGi design's margins
    of python-control's 1/(1 + ZOH(P) C)."""
    loop = build_loop(load_scenario(NO_PLUGIN), stability_report="verdicts", modes=False)
    rep = loop.stabilizer.report()
    assert loop.stability.with_plugins is None
    for ch, a in loop.stability.worst_per_axis().items():
        assert a.margins.peak_sensitivity == pytest.approx(rep[ch]["peak_sensitivity"],
                                                           rel=1e-7)
        assert a.margins.iso_zone == rep[ch]["iso_zone"]


def test_a_sweep_row_is_the_same_with_the_whole_report_and_refusals_stay():
    """``max_zone = "B"``: gain 1.6 (zone B) runs, 2.0 (zone D) and 2.5 (unstable MIMO loop)
    are refused by the report before any simulation; every row (times aside) equals the row
    of the same point made with the whole report (``keep``)."""
    text = SMALL.replace("[analysis]", '[checks]\nmax_zone = "B"\n\n[analysis]', 1)
    text = text.replace("[plant]\n", "[plant]\ngain_scale = 1.0\n", 1)
    scn = load_scenario(text)
    base = SweepBase.from_scenario(scn, ["plant.gain_scale"])
    rows = {}
    for i, g in enumerate((1.6, 2.0, 2.5)):
        fast, _ = run_point(base, i, {"plant.gain_scale": g})
        whole, res = run_point(base, i, {"plant.gain_scale": g}, keep=True)
        drop = set(TIME_COLUMNS)
        assert {k: v for k, v in fast.items() if k not in drop} == {
            k: v for k, v in whole.items() if k not in drop}
        rows[g] = fast
        if res is not None:  # a kept run carries the whole report in its metadata
            assert "complete" not in res.meta["stability"]
            assert "without_plugins" in res.meta["stability"]
    assert rows[1.6]["certified"] and rows[1.6]["zone"] == "B" and not rows[1.6]["failure"]
    for g in (2.0, 2.5):
        assert not rows[g]["certified"] and rows[g]["error"] == "UnstableDesignError"
        assert 'zone D, worse than [checks] max_zone = "B"' in rows[g]["failure"]


def test_one_step_matrix_and_tick_maps_equal_one_engine_call_per_state():
    """The one-step matrix with the engine chosen once equals the columns made by
    ``run_ticks`` one state at a time (its engine chosen per call); the tick map's M is the
    same matrix (gates on, one speed)."""
    loop = build_loop(load_scenario(SMALL), stability_report=False, modes=False)
    prog = linearized(loop.program)
    n = len(prog.arrays["state0"])
    exo_idx = np.concatenate([prog.index(e) for e in prog.exogenous]).astype(np.int64)
    one, zero = np.array([200.0]), np.zeros(1)
    ref = np.zeros((n, n))
    for j in range(n):
        sim = SimState(np.zeros(n), np.zeros(prog.n_signals))
        sim.state[j] = 1.0
        run_ticks(prog, 0, 1, 1e9, sim, np.zeros((1, len(exo_idx))), exo_idx, one, zero, one,
                  zero, np.zeros(0, np.int64), np.zeros((1, 0)),
                  np.zeros(prog.scratch_size + 8), 0)
        ref[:, j] = sim.state
    assert np.array_equal(one_step_matrix(loop.program, 200.0, 1e9), ref)
    m, nn, h, jj = tick_maps(loop.program, 200.0, 1e9)
    assert np.array_equal(m, ref)
    assert nn.shape == (n, 4) and h.shape == (4, n) and np.any(nn) and np.any(h)


def test_the_zeros_of_the_margins_grid_are_python_controls():
    """The grid's transmission zeros without python-control's per-call slycot import: the
    same numbers (==) as ``control.zeros`` on random discrete SISO models."""
    import control

    from amblab.analysis.loop import _zeros

    rng = np.random.default_rng(24)
    for n in (1, 5, 21):
        sys = control.ss(rng.normal(size=(n, n)), rng.normal(size=(n, 1)),
                         rng.normal(size=(1, n)), rng.normal(size=(1, 1)), 1e-4)
        assert np.array_equal(_zeros(sys), control.zeros(sys))

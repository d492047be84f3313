"""The loop as implemented at a frozen speed, read off the engine: its sensitivity.

At a frozen speed one tick of the kernel is linear: ``x+ = M x + N d``, ``ym = H x + J d`` for
a disturbance ``d`` added at the sensor (the runner's ``d_sens``). The sensitivity of the loop
broken at the measurements is the discrete MIMO transfer function from ``d_sens`` to ``ym``::

    S(z) = J + H (z I - M)^-1 N,     ym = d + y,  y = -P C1 (1 + plug-ins) ym

(``S = (I + L)^-1``: the ISO 14839-3 sensitivity at the bearings, with every plug-in, notch,
delay and converter of the loop as simulated; nonlinear blocks by their linear stand-ins,
:func:`amblab.sim.certify.linearized`). ``M``, ``N``, ``H``, ``J`` come from one kernel tick
per state and per input, like the certification's one-step matrix: what is analysed is what
runs. A loop broken at the plant's control inputs (a non-square plant) has no exogenous
input there: its sensitivity comes from the python-control twin
(:func:`amblab.sim.lti.assemble_broken`, each block's ``statespace``, tested against the
kernel). Loops with rotor-angle event blocks are periodic, not LTI: the caller decides what
to report for them (:mod:`amblab.analysis.implemented`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import control
import numpy as np

from .certify import linearized
from .lti import assemble_broken
from .program import Program
from .simulate import SimState, engine_run

__all__ = ["tick_maps", "frozen_sensitivity", "plant_input_signal", "PLANT_ENTRY"]


def tick_maps(prog: Program, speed_hz: float, t_s: float,
              u: str | Sequence[str] = "d_sens", y: str | Sequence[str] = "ym",
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(M, N, H, J)`` of one kernel tick at a frozen speed (see the module docstring).

    Parameters
    ----------
    prog : Program
    speed_hz : float
        Frozen true and measured speed [Hz] (angle 0).
    t_s : float
        Time [s] of the tick (which gates are on).
    u : str or sequence of str
        Exogenous input signal(s): the columns of ``N``, ``J`` side by side in this order.
    y : str or sequence of str
        Output signal(s): the rows of ``H``, ``J`` stacked in this order.
    """
    prog = linearized(prog)  # nonlinear blocks (limits, checks) by their linear stand-ins
    n = len(prog.arrays["state0"])
    exo_names = list(prog.exogenous)
    widths = [prog.width(e) for e in exo_names]
    exo_idx = (np.concatenate([prog.index(e) for e in exo_names]).astype(np.int64)
               if exo_names else np.zeros(0, np.int64))
    cols = [sum(widths[:exo_names.index(name)]) + i for name in ([u] if isinstance(u, str)
                                                                else u)
            for i in range(prog.width(name))]
    m_in = len(cols)
    rec_idx = np.concatenate([np.asarray(prog.index(name), np.int64)
                              for name in ([y] if isinstance(y, str) else y)])
    p = len(rec_idx)
    one, zero = np.array([float(speed_hz)]), np.zeros(1)
    scratch = np.zeros(prog.scratch_size + 8)
    run = engine_run(prog, 1)  # the engine chosen once: one call per state follows

    def tick(state: np.ndarray, exo: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        sim = SimState(state, np.zeros(prog.n_signals))
        rec = np.zeros((1, p))
        run(0, 1, float(t_s), sim, exo, exo_idx, one, zero, one, zero, rec_idx, rec, scratch,
            0)
        return sim.state, rec[0]

    m, h = np.zeros((n, n)), np.zeros((p, n))
    no_input = np.zeros((1, len(exo_idx)))
    for j in range(n):
        x = np.zeros(n)
        x[j] = 1.0
        m[:, j], h[:, j] = tick(x, no_input)
    nn, jj = np.zeros((n, m_in)), np.zeros((p, m_in))
    for i in range(m_in):
        d = np.zeros((1, len(exo_idx)))
        d[0, cols[i]] = 1.0
        nn[:, i], jj[:, i] = tick(np.zeros(n), d)
    return m, nn, h, jj


#: name of the block that reads the control input of a plant built of other blocks (the
#: nonlinear rotor of ``touchdown = "contact"``, amblab.runner.contact): where the loop breaks
PLANT_ENTRY = "plant_entry"


def plant_input_signal(prog: Program) -> str:
    """The signal the plant reads as its control input (``u``, or ``u_amp`` after limits;
    the input of the block named :data:`PLANT_ENTRY` when there is no ``plant`` block)."""
    for spec in prog.specs:
        if spec.kind == "plant":
            return spec.inputs[0].split("[")[0]
    for spec in prog.specs:
        if spec.name == PLANT_ENTRY:
            return spec.inputs[0].split("[")[0]
    raise ValueError("the program has no plant block")


def frozen_sensitivity(prog: Program, speed_hz: float, t_s: float = math.inf, *,
                       channels: str = "outputs") -> control.StateSpace:
    """The MIMO sensitivity of the loop as implemented at a frozen speed and time.

    Parameters
    ----------
    prog : Program
        A loop without angle-event blocks (or with them gated off at ``t_s``).
    speed_hz : float
        Frozen true and measured speed [Hz].
    t_s : float
        Time [s] of the tick: which gates are on (``inf``: every plug-in on; ``-1``: none).
    channels : str
        ``"outputs"``: broken at the measurements (``d_sens -> ym``, off the kernel);
        ``"inputs"``: at the plant's control input (the twin, :func:`assemble_broken`).

    Returns
    -------
    control.StateSpace
        Discrete (``dt`` of the loop), square.
    """
    if channels == "inputs":
        return assemble_broken(prog, plant_input_signal(prog), speed_hz, t_s=t_s)
    t = float(t_s) if math.isfinite(t_s) else 1e9  # after every switch-on (as certify)
    m, n, h, j = tick_maps(prog, speed_hz, t)
    return control.ss(m, n, h, j, prog.dt)

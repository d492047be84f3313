"""Peak sensitivity ``|S|`` of a loop as implemented, read off the engine (ISO 14839-3 zone).

At a frozen speed one tick of the kernel is linear: ``x+ = M x + N d``, ``ym = H x + J d`` for
a disturbance ``d`` added at the sensor (the runner's ``d_sens``). The sensitivity of channel
``i`` is the discrete transfer function from ``d_sens[i]`` to ``ym[i]``::

    S_ii(z) = J_ii + H_i (z I - M)^-1 N_i,     ym = d + y,  y = -P C1 (1 + plug-ins) ym

(``S = 1/(1 + L)`` of one axis: the ISO 14839-3 sensitivity at the bearing, with every
plug-in, notch and delay of the loop as simulated). ``M``, ``N``, ``H``, ``J`` come from one
kernel tick per state and per input, like the certification's one-step matrix. Only the states
reachable from ``N_i`` and observable from ``H_i`` enter ``S_ii`` (the other paths carry no
signal), so each channel solves its own axis (~30 states for a Kang & Tsao axis, not 110).
``|S|`` is evaluated on 300 log-spaced frequencies up to Nyquist and refined twice around the
peak; channels that share their states (a coupled rotor) share one Schur form.
Loops with rotor-angle event blocks are periodic, not LTI: no ``S`` for them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.linalg import matrix_balance, schur

from ..analysis.iso import iso_zone
from ..sim.certify import linearized
from ..sim.program import Program
from ..sim.simulate import SimState, run_ticks

__all__ = ["SensitivityPeak", "tick_maps", "loop_sensitivity_peaks"]

N_GRID = 300
N_REFINE = 40


@dataclass(frozen=True)
class SensitivityPeak:
    """Peak ``|S|`` of one channel over the frozen speeds checked."""

    channel: str
    peak_s: float
    f_hz: float
    speed_hz: float

    @property
    def zone(self) -> str:
        """ISO 14839-3 zone of the peak."""
        return iso_zone(self.peak_s)


def tick_maps(prog: Program, speed_hz: float, t_s: float, u: str = "d_sens",
              y: str = "ym") -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(M, N, H, J)`` of one kernel tick at a frozen speed (see the module docstring).

    Parameters
    ----------
    prog : Program
    speed_hz : float
        Frozen true and measured speed [Hz] (angle 0).
    t_s : float
        Time [s] of the tick (which gates are on).
    u : str
        Exogenous input signal.
    y : str
        Output signal.
    """
    prog = linearized(prog)  # nonlinear blocks (limits, checks) by their linear stand-ins
    n = len(prog.arrays["state0"])
    exo_names = list(prog.exogenous)
    widths = [prog.width(e) for e in exo_names]
    exo_idx = (np.concatenate([prog.index(e) for e in exo_names]).astype(np.int64)
               if exo_names else np.zeros(0, np.int64))
    col0 = sum(widths[:exo_names.index(u)])
    m_in = prog.width(u)
    rec_idx = prog.index(y)
    p = len(rec_idx)
    one, zero = np.array([float(speed_hz)]), np.zeros(1)
    scratch = np.zeros(prog.scratch_size + 8)

    def tick(state: np.ndarray, exo: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        sim = SimState(state, np.zeros(prog.n_signals))
        rec = np.zeros((1, p))
        run_ticks(prog, 0, 1, float(t_s), sim, exo, exo_idx, one, zero, one, zero, rec_idx,
                  rec, scratch, 0)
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
        d[0, col0 + i] = 1.0
        nn[:, i], jj[:, i] = tick(np.zeros(n), d)
    return m, nn, h, jj


def _closure(adj: np.ndarray, start: np.ndarray) -> np.ndarray:
    """States reached from ``start`` along ``adj[i, j]`` (an edge j -> i)."""
    seen = start.copy()
    frontier = start.copy()
    while frontier.any():
        new = adj[:, frontier].any(axis=1) & ~seen
        seen |= new
        frontier = new
    return seen


def _factors(m: np.ndarray, b: np.ndarray, c: np.ndarray):
    """Schur factors of ``c (z I - m)^-1 b`` for several channels (columns of ``b``, rows of
    ``c``): ``D^-1 m D = U T U^H`` of the balanced matrix (unitary: stable also for the
    defective matrices of delay lines; the diagonal ``D`` evens out states of very different
    scales, metres and volts)."""
    mb, (scale, _) = matrix_balance(m, permute=False, separate=True)
    t, u = schur(mb, output="complex")
    return t, u.conj().T @ (b / scale[:, None]), (c * scale[None, :]) @ u


def _response(factors, d: np.ndarray, z: np.ndarray) -> np.ndarray:
    """``d + c (z I - m)^-1 b`` at the points ``z``, shape ``(len(z), channels)``:
    ``(z I - T) y = U^H D^-1 b`` by back substitution for every point at once (``O(k^2)``
    per point instead of a ``k x k`` solve)."""
    t, bt, ct = factors
    k, nch = bt.shape
    y = np.zeros((len(z), k, nch), complex)
    for i in range(k - 1, -1, -1):
        # elementwise, not BLAS: thousands of tiny products are slowest of all on a
        # threaded BLAS of a loaded machine
        acc = bt[i][None, :] + (y[:, i + 1:, :] * t[i, i + 1:, None]).sum(axis=1)
        y[:, i, :] = acc / (z - t[i, i])[:, None]
    return d[None, :] + np.einsum("fkc,ck->fc", y, ct)


def _peaks(factors, d: np.ndarray, f_hz: np.ndarray, dt: float) -> list[tuple[float, float]]:
    """Peak ``|S|`` and its frequency [Hz] per channel: the grid, then two refinements."""
    mag = np.abs(_response(factors, d, np.exp(2j * np.pi * f_hz * dt)))
    out = []
    for ch in range(mag.shape[1]):
        t, bt, ct = factors
        one = (t, bt[:, ch:ch + 1], ct[ch:ch + 1])
        i = int(np.argmax(mag[:, ch]))
        best = (float(mag[i, ch]), float(f_hz[i]))
        grid = f_hz
        for _ in range(2):
            grid = np.linspace(grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)], N_REFINE)
            fine = np.abs(_response(one, d[ch:ch + 1], np.exp(2j * np.pi * grid * dt)))[:, 0]
            i = int(np.argmax(fine))
            if fine[i] > best[0]:
                best = (float(fine[i]), float(grid[i]))
        out.append(best)
    return out


def loop_sensitivity_peaks(prog: Program, channels: Sequence[str], speeds_hz: Sequence[float],
                           t_s: float, u: str = "d_sens", y: str = "ym"
                           ) -> list[SensitivityPeak]:
    """Peak ``|S_ii|`` of every channel over frozen speeds (see the module docstring).

    Parameters
    ----------
    prog : Program
        A loop without angle-event blocks.
    channels : sequence of str
        Names of the channels of ``y`` (and ``u``: the same width).
    speeds_hz : sequence of float
        Frozen speeds [Hz].
    t_s : float
        Time [s] at which the loop is taken (after every plug-in switch-on).

    Returns
    -------
    list of SensitivityPeak
        One per channel: the largest peak over the speeds.
    """
    dt = prog.dt
    f = np.geomspace(1.0, 0.999 / (2 * dt), N_GRID)
    best = [SensitivityPeak(ch, 0.0, float("nan"), float("nan")) for ch in channels]
    for sp in speeds_hz:
        m, nn, h, jj = tick_maps(prog, sp, t_s, u, y)
        adj = m != 0.0
        groups: dict[bytes, list[int]] = {}  # channels whose S involves the same states
        sets = {}
        for i in range(len(channels)):
            keep = _closure(adj, nn[:, i] != 0.0) & _closure(adj.T, h[i] != 0.0)
            groups.setdefault(keep.tobytes(), []).append(i)
            sets[keep.tobytes()] = np.flatnonzero(keep)
        for key, chans in groups.items():
            idx = sets[key]
            d = np.array([jj[i, i] for i in chans], complex)
            if len(idx) == 0:
                res = [(float(abs(v)), float("nan")) for v in d]
            else:
                factors = _factors(m[np.ix_(idx, idx)], nn[np.ix_(idx, chans)],
                                   h[np.ix_(chans, idx)])
                res = _peaks(factors, d, f, dt)
            for i, (pk, fk) in zip(chans, res, strict=True):
                if pk > best[i].peak_s:
                    best[i] = SensitivityPeak(channels[i], pk, fk, float(sp))
    return best

"""The event pattern of a fixed-rate loop and the periodic design of the angular RC.

At a constant speed ``f`` [Hz] the fixed-rate loop (tick ``dt`` [s]) fires the angle events
of ``N`` per revolution at the first tick past each boundary, ``r = 1 / (N f dt)`` ticks apart
on average. When ``r = a / q`` (lowest terms) is not whole the intervals are
``ceil(r - delta)`` for the lag ``delta`` [ticks] of the event behind its boundary, and repeat
every ``q`` events (20 Hz, N = 15, 10 kHz: ``r = 100/3``, intervals 34, 33, 33). The lag takes
the values ``delta_k = ceil(k r) - k r`` (multiples of ``1/q``) for any starting angle, only
shifted, and ``delta`` in ``[delta_k, delta_k + 1/q)`` gives exactly the future intervals of
phase ``k``: so the *phase* of an event is fixed by its lag bin ``floor(delta q)``, which the
engine block measures from the angle at the firing tick (robust to the starting angle).

The per-event models of the stabilized loop over the intervals (integer tick counts: exact
matrix powers) give a ``q``-periodic expanded system (Eq. 16 per phase; it closes when ``q``
divides ``N``, i.e. a revolution is a whole number of ticks, so ``alpha x`` and ``alpha d`` see
the same interval one revolution apart). The estimator of ``alpha x`` gets periodic gains
(:func:`periodic_observer_gains`); the controller keeps the uniform LQ gains in every phase
(default) or takes the periodic Riccati solution ``P_k`` and gains ``F_k`` of the periodic LQ
problem (Eq. 17, :func:`periodic_riccati_gains`).
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import scipy.linalg as sla

from ..errors import UnstableDesignError

__all__ = ["event_pattern", "periodic_riccati_gains", "periodic_observer_gains",
           "lag_bins", "kernel_events"]

LAG_EPS = 1e-9  # the engine's tolerance in encoder-index units (floor(x + 1e-9))


def event_pattern(speed_hz: float, n: int, dt: float,
                  max_phases: int = 10_000) -> tuple[list[int], float]:
    """Minimal repeating pattern of event intervals at a frozen speed (first event at tick 0).

    Returns
    -------
    (intervals, r) : (list of int, float)
        Ticks after the events of phases ``0 .. q-1`` and the mean ``r = 1/(N f dt)``
        [ticks]. ``[]`` when ``r`` is not a ratio with a denominator <= ``max_phases``.
    """
    r = 1.0 / (int(n) * float(speed_hz) * float(dt))
    fr = Fraction(r).limit_denominator(max_phases)
    if abs(fr.numerator / fr.denominator - r) > 1e-9 * r:
        return [], r
    q = fr.denominator
    # phase k fires at the first tick t with t / r + eps >= k (the engine's floor(x + 1e-9))
    ticks = [_fire_tick(k, r) for k in range(q + 1)]
    return [int(b - a) for a, b in zip(ticks, ticks[1:], strict=False)], r


def _fire_tick(k: int, r: float) -> int:
    t = max(0, math.ceil((k - LAG_EPS) * r) - 2)
    while math.floor(t / r + LAG_EPS) < k:
        t += 1
    return t


def lag_bins(r: float, q: int) -> list[int]:
    """Lag bin ``floor(delta q)`` of each phase ``k`` (``delta`` in ticks, as the block sees it)."""
    out = []
    for k in range(q):
        t = _fire_tick(k, r)
        out.append(min(q - 1, max(0, int(math.floor((t / r + LAG_EPS - k) * r * q)))))
    return out


def kernel_events(speed_hz: float, n: int, dt: float, n_ticks: int, r: float, q: int):
    """Events of the engine block over ``n_ticks`` at a frozen speed, angle ``2 pi f dt k``.

    Returns
    -------
    (intervals, bins) : lists
        Ticks after each event (the last one up to ``n_ticks``) and the lag bin the block
        computes for it with the design's ``r`` and ``q`` (the same float operations).
    """
    k = np.arange(n_ticks)
    x = (2 * np.pi * float(speed_hz) * dt * k) * n / (2 * math.pi) + LAG_EPS
    idx = np.floor(x)
    last = idx[0] - 1.0
    fire, bins = [], []
    for t in range(n_ticks):
        while last < idx[t]:
            last += 1.0
            fire.append(t)
            b = int(math.floor((x[t] - last) * r * q)) if q > 1 else 0
            bins.append(min(q - 1, max(0, b)))
    iv = np.diff(np.concatenate([fire, [n_ticks]])).astype(int).tolist()
    return iv, bins


def _ric_step(phi, g, q, h, p_next):
    s = h + g.T @ p_next @ g
    f = np.linalg.solve(s, g.T @ p_next @ phi)
    p = q + phi.T @ p_next @ phi - phi.T @ p_next @ g @ f
    return f, 0.5 * (p + p.T)


def periodic_riccati_gains(phis, gs, q: np.ndarray, h: float):
    """Gains ``F_k`` of the periodic LQ problem (Eq. 17 on the ``q``-periodic Eq. 16).

    ``P_0`` is the stabilizing solution of the problem *lifted* over one period from phase 0:
    ``X_{k+p} = A_L X_k + B_L U`` with the cost of the intermediate states kept (``Q_L``,
    cross term ``S_L``, ``R_L = h I + ...``), whose value function at phase 0 is the periodic
    one. The lifted optimal gain (all ``p`` inputs from the state at the period start) is
    *not* what is implemented: only ``P_0`` is taken from it, and the causal periodic gains
    come from the periodic Riccati difference equation run backward one period from
    ``P_p = P_0``:
    ``F_k = (h + G_k^T P_{k+1} G_k)^{-1} G_k^T P_{k+1} Phi_k``,
    ``P_k = Q + Phi_k^T P_{k+1} (Phi_k - G_k F_k)``.

    Returns
    -------
    (F, P) : lists
        ``F_k`` of shape (1, n_X) and ``P_k`` for ``k = 0 .. p-1``.
    """
    p = len(phis)
    nx = phis[0].shape[0]
    m = np.eye(nx)
    nm = np.zeros((nx, p))
    ql = np.zeros((nx, nx))
    sl = np.zeros((nx, p))
    rl = h * np.eye(p)
    for j in range(p):
        ql += m.T @ q @ m
        sl += m.T @ q @ nm
        rl += nm.T @ q @ nm
        nm = phis[j] @ nm
        nm[:, j] += gs[j].ravel()
        m = phis[j] @ m
    try:
        p0 = sla.solve_discrete_are(m, nm, ql, 0.5 * (rl + rl.T), s=sl)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise UnstableDesignError(f"the periodic Riccati equation (Eq. 20 per event phase) "
                                  f"has no stabilizing solution: {exc}") from None
    fs, ps = [None] * p, [None] * p
    p_next = 0.5 * (p0 + p0.T)
    for k in reversed(range(p)):
        fs[k], ps[k] = _ric_step(phis[k], gs[k], q, h, p_next)
        p_next = ps[k]
    return fs, ps


def periodic_observer_gains(a_s, c: np.ndarray, ratio: float, sigma0: np.ndarray,
                            tol: float = 1e-14, max_periods: int = 100_000):
    """Periodic current-estimator gains ``L_k`` (Kalman, ``W = I``, ``V = 1/ratio``).

    The prior covariance obeys ``S_{k+1} = A_k (S_k - L_k C S_k) A_k^T + I`` with
    ``L_k = S_k C^T / (C S_k C^T + V)``; iterated forward from ``sigma0`` (the uniform
    model's solution) until one period changes ``S_0`` by less than ``tol`` (relative).

    Returns
    -------
    (L, S) : lists
        ``L_k`` of shape (n_x,) and ``S_k`` for ``k = 0 .. p-1``.
    """
    p = len(a_s)
    nx = a_s[0].shape[0]
    v = 1.0 / ratio
    s0 = np.array(sigma0, float)
    for _ in range(max_periods):
        s = s0
        ls, ss = [], []
        for k in range(p):
            lk = (s @ c.T) / ((c @ s @ c.T).item() + v)
            ls.append(lk.ravel())
            ss.append(s)
            s = a_s[k] @ (s - lk @ (c @ s)) @ a_s[k].T + np.eye(nx)
            s = 0.5 * (s + s.T)
        if np.max(np.abs(s - s0)) <= tol * np.max(np.abs(s0)):
            return ls, ss
        s0 = s
    raise UnstableDesignError("the periodic estimator Riccati equation did not converge")

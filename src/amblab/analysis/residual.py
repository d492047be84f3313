"""Residual higher harmonics of a run: the table behind Okada et al.'s "N > 30" advice.

An angle-sampled controller with ``N`` samples per revolution drives a staircase: besides the
1x correction it injects orders ``k N +/- 1``. :func:`residual_harmonics_table` reports, per
analysis window and summarized signal, the 1x amplitude, the RMS left after removing the mean
and the 1x fit (:func:`amblab.analysis.harmonics.harmonics`), and the largest harmonic among orders
2 .. ``max_order`` (projections over whole revolutions: exact DFT sums at constant speed, with
leakage in a speed ramp). Registered in
:data:`amblab.analysis.tables.TABLES` as ``"residual_harmonics"``.
"""

from __future__ import annotations

import numpy as np

from ..errors import SignalError
from .harmonics import harmonics, whole_revolutions
from .series import length, rows, searchsorted
from .tables import TABLES

__all__ = ["residual_harmonics_table", "MAX_ORDER"]

MAX_ORDER = 130  # orders 2..130: the N +/- 1 and 2N +/- 1 of N = 60


def _projector(theta: np.ndarray, max_order: int) -> np.ndarray:
    """``exp(-j n theta)`` for orders ``n = 1 .. max_order``: (orders, samples), one per
    window (shared by its channels)."""
    return np.exp(-1j * np.outer(np.arange(1, max_order + 1, dtype=float), theta))


def _one(x: np.ndarray, theta: np.ndarray, proj: np.ndarray, stair: list[int]) -> dict:
    max_order = proj.shape[0]
    orders = np.arange(1, max_order + 1, dtype=float)
    c1 = harmonics(x, theta, [1.0])[0]
    # orders 2..max_order by projection on exp(-j n theta) over the whole revolutions (exact
    # DFT sums at constant speed; a least-squares fit of 260 columns would cost ~1000x more)
    xc = x - np.mean(x)
    c = 2.0 * (proj @ xc) / len(x)
    c[0] = c1
    a = np.abs(c)
    fit1 = np.real(c1 * np.exp(1j * theta))
    res = x - np.mean(x) - fit1
    k = int(np.argmax(a[1:])) + 1
    out = {"amplitude_1x": float(a[0]), "residual_rms": float(np.sqrt(np.mean(res ** 2))),
           "max_higher_order": int(orders[k]), "max_higher_amplitude": float(a[k])}
    if stair:
        out["staircase_orders"] = {str(o): float(a[o - 1]) for o in stair if o <= max_order}
    return out


def _staircase_orders(results) -> list[int]:
    """Orders ``N - 1, N + 1, 2N - 1, 2N + 1`` of the run's angular controllers (if any)."""
    orders: set[int] = set()
    for rep in (results.meta or {}).get("plugin_reports", []):
        n = rep.get("angular_rc", {}).get("n") if isinstance(rep, dict) else None
        if isinstance(n, int) and n >= 2:
            orders |= {n - 1, n + 1, 2 * n - 1, 2 * n + 1}
    return sorted(orders)


def residual_harmonics_table(results, max_order: int = MAX_ORDER) -> dict:
    """Per window and summarized signal: 1x, residual RMS, largest of orders 2..max_order.

    Returns
    -------
    dict
        ``{window: {signal: {channel: {"amplitude_1x", "residual_rms", "max_higher_order",
        "max_higher_amplitude", "staircase_orders"}}}}`` in the signal's units
        (``staircase_orders``: amplitudes at ``N +/- 1``, ``2N +/- 1`` of the run's
        ``angular_rc`` plug-ins, from ``meta.plugin_reports``); a window that cannot be analyzed
        (zero speed, too short) holds ``{"note": reason}``.
    """
    out: dict = {}
    stair = _staircase_orders(results)
    t = results.time_s
    n = length(t)
    for w in results.windows:  # each window read alone (a lazy Results: from its file)
        i0, i1 = searchsorted(t, w.start_s - 1e-12), searchsorted(t, w.end_s - 1e-12)
        entry: dict = {}
        try:
            theta_w = rows(results.theta_rad, i0, min(n, i1 + 1))  # and the sample after
            if i1 - i0 < 2 or np.any(np.diff(theta_w[: i1 - i0]) <= 0):
                raise SignalError("the window needs forward rotation")
            sl = whole_revolutions(theta_w, 0, i1 - i0)
            th = theta_w[sl]
            proj = _projector(th, max_order)
            for name in results.summary_signals:
                x = rows(results.signals[name], i0 + sl.start, i0 + sl.stop)
                x = x.reshape(x.shape[0], -1)
                entry[name] = {ch: _one(x[:, j], th, proj, stair)
                               for j, ch in enumerate(results.channels[name])}
        except (SignalError, ValueError) as exc:
            entry = {"note": str(exc)}
        out[w.name] = entry
    return out


TABLES["residual_harmonics"] = residual_harmonics_table

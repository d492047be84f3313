"""Stability certification of a loop *as implemented*, before any long run.

At a frozen rotor speed every block of the engine is linear, so one tick of the compiled
kernel is a linear map ``x_{k+1} = M x_k`` of the full state (plant, stabilizer, plug-ins).
``M`` is read off the kernel itself (one tick from each unit state, exogenous inputs zero),
so what is certified is exactly what is simulated, not an idealized transfer function.
The loop is stable at that speed iff the spectral radius of ``M`` is < 1.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError, UnstableDesignError
from . import kernel as K
from .program import Program

__all__ = ["one_step_matrix", "Certificate", "certify"]


def _linear_states(prog: Program) -> np.ndarray:
    """Indices of the state entries that are linear loop states (all but event counters)."""
    a = prog.arrays
    keep = np.ones(len(a["state0"]), bool)
    for b, op in enumerate(a["ops"]):
        if op == K.OP_ANGLE_LTI:
            raise ConfigError("certify", "angle-triggered block",
                              "a loop without angle-event blocks (certify those in the angle "
                              "domain)")
    return np.nonzero(keep)[0]


def one_step_matrix(prog: Program, speed_hz: float, t_s: float) -> np.ndarray:
    """The one-tick state-transition matrix of the loop at a frozen speed and time.

    Parameters
    ----------
    prog : Program
    speed_hz : float
        Frozen rotor speed [Hz] (true and measured); the angle is held at 0.
    t_s : float
        Time [s] of the tick (decides which gates are on).

    Returns
    -------
    numpy.ndarray
        ``M`` with ``x_{k+1} = M x_k`` over all linear states.
    """
    a = prog.arrays
    idx = _linear_states(prog)
    n = len(idx)
    m = np.zeros((n, n))
    one = np.array([float(speed_hz)])
    zero = np.zeros(1)
    exo_idx = np.concatenate([prog.index(e) for e in prog.exogenous]).astype(np.int64) \
        if prog.exogenous else np.zeros(0, np.int64)
    exo = np.zeros((1, len(exo_idx)))
    speed = one
    theta = zero
    rec = np.zeros((1, 0))
    scratch = np.zeros(prog.scratch_size + 8)
    for j in range(n):
        st = a["state0"].copy()
        st[idx] = 0.0
        st[idx[j]] = 1.0
        sig = np.zeros(prog.n_signals)
        K.run_kernel(0, 1, prog.dt, float(t_s), sig, st, a["ops"], a["feed"], a["order"], a["in_ptr"],
                     a["in_idx"], a["out_ptr"], a["out_idx"], a["p_ptr"], a["par"], a["q_ptr"],
                     a["ipar"], a["s_ptr"], exo, exo_idx, speed, theta, speed, theta,
                     np.zeros(0, np.int64), rec, scratch, 0)
        m[:, j] = st[idx]
    return m


@dataclass
class Certificate:
    """Result of :func:`certify`.

    Attributes
    ----------
    speeds_hz : ndarray
        Frozen speeds checked [Hz].
    spectral_radius : ndarray
        Spectral radius of the one-step matrix at each speed (gates on).
    spectral_radius_off : ndarray
        The same with every gate off (the loop before plug-ins are switched on).
    stable : bool
        All radii < 1.
    """

    speeds_hz: np.ndarray
    spectral_radius: np.ndarray
    spectral_radius_off: np.ndarray
    stable: bool

    @property
    def worst(self) -> tuple[float, float]:
        """(speed [Hz], spectral radius) of the worst case."""
        r = np.maximum(self.spectral_radius, self.spectral_radius_off)
        i = int(np.argmax(r))
        return float(self.speeds_hz[i]), float(r[i])


def certify(prog: Program, speeds_hz: Sequence[float], *, t_on_s: float = 1e9,
            raise_on_failure: bool = True) -> Certificate:
    """Certify the loop as implemented at frozen speeds (spectral radius of ``M`` < 1).

    Parameters
    ----------
    prog : Program
    speeds_hz : sequence of float
        Frozen speeds [Hz] to check (e.g. a grid over the speed profile's range).
    t_on_s : float
        A time [s] after every plug-in switch-on (gates on); the gates-off loop is checked
        at ``t = 0``.
    raise_on_failure : bool
        Raise :class:`UnstableDesignError` when a radius is >= 1.

    Returns
    -------
    Certificate
    """
    speeds = np.atleast_1d(np.asarray(speeds_hz, float))
    r_on = np.array([max(abs(np.linalg.eigvals(one_step_matrix(prog, s, t_on_s)))) for s in speeds])
    r_off = np.array([max(abs(np.linalg.eigvals(one_step_matrix(prog, s, 0.0)))) for s in speeds])
    cert = Certificate(speeds, r_on, r_off, bool(np.all(r_on < 1) and np.all(r_off < 1)))
    if raise_on_failure and not cert.stable:
        sp, r = cert.worst
        which = "with the plug-ins on" if np.max(r_on) >= np.max(r_off) else "before switch-on"
        raise UnstableDesignError(
            f"stability certification failed {which}: spectral radius of the one-step matrix "
            f"of the loop as implemented is {r:.9f} >= 1 at speed {sp:g} Hz "
            f"(by {r - 1:.3g}); the design is not simulated")
    return cert

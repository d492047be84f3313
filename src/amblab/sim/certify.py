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
from .simulate import SimState, run_ticks

__all__ = ["one_step_matrix", "Certificate", "certify"]


def _check_linear(prog: Program) -> None:
    """Refuse loops with angle-event blocks: their event counter is not a linear state."""
    if np.any(prog.arrays["ops"] == K.OP_ANGLE_LTI):
        raise ConfigError("certify", "angle-triggered block",
                          "a loop without angle-event blocks (certify those in the angle domain)")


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
    _check_linear(prog)
    x0 = prog.arrays["state0"]
    n = len(x0)
    m = np.zeros((n, n))
    one = np.array([float(speed_hz)])
    zero = np.zeros(1)
    exo_idx = np.concatenate([prog.index(e) for e in prog.exogenous]).astype(np.int64) \
        if prog.exogenous else np.zeros(0, np.int64)
    exo = np.zeros((1, len(exo_idx)))
    scratch = np.zeros(prog.scratch_size + 8)
    for j in range(n):
        sim = SimState(np.zeros(n), np.zeros(prog.n_signals))
        sim.state[j] = 1.0
        run_ticks(prog, 0, 1, float(t_s), sim, exo, exo_idx, one, zero, one, zero,
                  np.zeros(0, np.int64), np.zeros((1, 0)), scratch, 0)
        m[:, j] = sim.state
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
    def radius(s: float, t: float) -> float:
        return float(max(abs(np.linalg.eigvals(one_step_matrix(prog, s, t))), default=0.0))

    r_on = np.array([radius(s, t_on_s) for s in speeds])
    r_off = np.array([radius(s, 0.0) for s in speeds])
    cert = Certificate(speeds, r_on, r_off, bool(np.all(r_on < 1) and np.all(r_off < 1)))
    if raise_on_failure and not cert.stable:
        sp, r = cert.worst
        which = "with the plug-ins on" if np.max(r_on) >= np.max(r_off) else "before switch-on"
        raise UnstableDesignError(
            f"stability certification failed {which}: spectral radius of the one-step matrix "
            f"of the loop as implemented is {r:.9f} >= 1 at speed {sp:g} Hz "
            f"(by {r - 1:.3g}); the design is not simulated")
    return cert

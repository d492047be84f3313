"""Stability certification of a loop *as implemented*, before any long run.

At a frozen rotor speed every linear block of the engine is LTI, so one tick of the compiled
kernel is a linear map ``x_{k+1} = M x_k`` of the full state (plant, stabilizer, plug-ins).
A nonlinear block (``Block.linear = False``, e.g. a saturation) is replaced by its linear
stand-in first (:func:`linearized`; a saturation runs as the identity, limits off) and
:attr:`Certificate.notes` says so.
``M`` is read off the kernel itself (one tick from each unit state, exogenous inputs zero),
so what is certified is exactly what is simulated, not an idealized transfer function.
The loop is stable at that speed iff the spectral radius of ``M`` is < 1.

Loops with rotor-angle event blocks (``angle_lti``, ``angle_rc``) are periodic at a frozen
speed, not time-invariant: the events fall on a tick pattern that repeats after ``R`` whole
revolutions and ``P = R / (f dt)`` whole ticks. Their exact test is the *monodromy* matrix over
``P`` ticks (:func:`monodromy_matrix`), read off the kernel the same way (``P`` ticks from each
unit state; the event counters are bookkeeping, not linear states, and are excluded). A block
frozen at that speed (below its minimum speed) holds constant states: they are inputs to the
rest of the loop, not modes of it, and are excluded too. :attr:`Certificate.spectral_radius`
then holds the per-tick equivalent ``rho(monodromy)^(1/P)``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from fractions import Fraction

import numpy as np

from ..block_eig import spectral_radius
from ..errors import ConfigError, UnstableDesignError
from .blocks import BLOCKS
from .built import Program
from .simulate import SimState, run_ticks

__all__ = ["one_step_matrix", "monodromy_matrix", "event_period_ticks", "Certificate",
           "certify", "counter_states", "linearized", "linear_notes"]

MAX_PERIOD_TICKS = 200_000  # beyond this an event pattern's period is approximated


def _has_angle(prog: Program) -> bool:
    return any(BLOCKS[pc.kind].angle_driven for pc in prog.pieces)


def counter_states(prog: Program) -> np.ndarray:
    """Indices of the bookkeeping states (event counters), not linear states, of the loop."""
    s_ptr = prog.arrays["s_ptr"]
    out = [int(s_ptr[i]) + j for i, pc in enumerate(prog.pieces)
           for j in BLOCKS[pc.kind].counter_states(pc)]
    return np.array(out, np.int64)


def linearized(prog: Program) -> Program:
    """The program as certification runs it: every nonlinear block by its linear stand-in.

    A nonlinear block kind (``Block.linear = False``, e.g. a saturation) states in its
    ``linear_note`` how it is treated (for a saturation: as the identity, limits off); its
    :meth:`~amblab.sim.blocks.Block.linearized` piece has the same sizes as the original.
    """
    if all(BLOCKS[pc.kind].linear for pc in prog.pieces):
        return prog
    arrays = dict(prog.arrays)
    arrays["par"] = arrays["par"].copy()
    arrays["ipar"] = arrays["ipar"].copy()
    pieces = list(prog.pieces)
    for i, pc in enumerate(prog.pieces):
        blk = BLOCKS[pc.kind]
        if blk.linear:
            continue
        lp = blk.linearized(pc)
        if lp.par.shape != pc.par.shape or lp.ipar.shape != pc.ipar.shape:
            raise RuntimeError(f"block kind {pc.kind}: linearized piece changes its size")
        p0, q0 = int(arrays["p_ptr"][i]), int(arrays["q_ptr"][i])
        arrays["par"][p0:p0 + len(lp.par)] = lp.par
        arrays["ipar"][q0:q0 + len(lp.ipar)] = lp.ipar
        pieces[i] = lp
    return replace(prog, arrays=arrays, pieces=pieces)


def linear_notes(prog: Program) -> list[str]:
    """How certification treats each nonlinear block of the loop (one line per block)."""
    seen, out = set(), []
    for i, pc in enumerate(prog.pieces):
        blk = BLOCKS[pc.kind]
        name = prog.specs[prog.piece_spec[i]].name
        if not blk.linear and name not in seen:
            seen.add(name)
            out.append(f"block {name!r} ({blk.kind}): {blk.linear_note}")
    return out


def _check_linear(prog: Program) -> None:
    """One-tick matrices are for loops without angle-event blocks (see the module docstring)."""
    if _has_angle(prog):
        raise ConfigError("certify", "angle-triggered block",
                          "a loop without angle-event blocks (use monodromy_matrix)")


def event_period_ticks(speed_hz: float, dt: float,
                       max_ticks: int = MAX_PERIOD_TICKS) -> tuple[int, bool]:
    """Ticks after which the event pattern of a frozen speed repeats in whole revolutions.

    Returns
    -------
    (P, exact) : (int, bool)
        ``P = R / (f dt)`` for the smallest whole ``R`` (``exact``); if that exceeds
        ``max_ticks``, the nearest whole number of ticks of about one revolution
        (``exact = False``). ``(1, True)`` at zero speed.
    """
    f = abs(float(speed_hz))
    if f == 0:
        return 1, True
    tpr = 1.0 / (f * dt)
    fr = Fraction(tpr).limit_denominator(max(1, int(max_ticks / max(tpr, 1.0))))
    if fr.numerator <= max_ticks and abs(fr.numerator / fr.denominator - tpr) <= 1e-9 * tpr:
        return int(fr.numerator), True
    return max(1, int(round(tpr))), False


def _angle_states(prog: Program) -> list[tuple[int, int]]:
    s_ptr = prog.arrays["s_ptr"]
    return [(int(s_ptr[i]), int(s_ptr[i + 1])) for i, pc in enumerate(prog.pieces)
            if BLOCKS[pc.kind].angle_driven]


def monodromy_matrix(prog: Program, speed_hz: float, t_s: float,
                     n_ticks: int | None = None,
                     theta0_rad: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """The state-transition matrix over ``n_ticks`` ticks at a frozen speed, from the kernel.

    Parameters
    ----------
    prog : Program
    speed_hz : float
        Frozen rotor speed [Hz] (true and measured); the angle is ``2 pi f t`` from 0.
    t_s : float
        Time [s] of the first tick (decides which gates and switch-ons are on).
    n_ticks : int, optional
        Default: :func:`event_period_ticks`.
    theta0_rad : float
        Angle [rad] at the first tick (default 0; the angle is ``theta0 + 2 pi f t``).

    Returns
    -------
    (M, states) : (ndarray, ndarray)
        ``M`` over the linear states ``states`` (indices into the program's state vector;
        event counters and states frozen at this speed excluded).
    """
    prog = linearized(prog)
    dt = prog.dt
    if n_ticks is None:
        n_ticks = event_period_ticks(speed_hz, dt)[0]
    x0 = prog.arrays["state0"]
    n = len(x0)
    skip = set(counter_states(prog).tolist())
    lin = np.array([i for i in range(n) if i not in skip], np.int64)
    k = np.arange(n_ticks)
    speed = np.full(n_ticks, float(speed_hz))
    theta = float(theta0_rad) + 2 * np.pi * float(speed_hz) * dt * k
    exo_idx = np.concatenate([prog.index(e) for e in prog.exogenous]).astype(np.int64) \
        if prog.exogenous else np.zeros(0, np.int64)
    exo = np.zeros((n_ticks, len(exo_idx)))
    scratch = np.zeros(prog.scratch_size + 8)
    m = np.zeros((n, len(lin)))
    for col, j in enumerate(lin):
        st = x0.copy()
        st[lin] = 0.0
        st[j] = 1.0
        sim = SimState(st, np.zeros(prog.n_signals))
        run_ticks(prog, 0, n_ticks, float(t_s), sim, exo, exo_idx, speed, theta, speed, theta,
                  np.zeros(0, np.int64), np.zeros((n_ticks, 0)), scratch, 0)
        m[:, col] = sim.state
    m = m[lin, :]
    # states of angle blocks that did not move at all (frozen below their minimum speed):
    # a row e_j^T makes M block-triangular, eig(M) = {1} + eig(rest), and x_j a constant
    # input of the rest, so it is left out
    pos = {int(i): c for c, i in enumerate(lin)}
    eye = np.eye(len(lin))
    frozen = [pos[i] for a_, b_ in _angle_states(prog) for i in range(a_, b_)
              if i in pos and np.array_equal(m[pos[i]], eye[pos[i]])]
    keep = np.array([c for c in range(len(lin)) if c not in set(frozen)], np.int64)
    return m[np.ix_(keep, keep)], lin[keep]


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
    prog = linearized(prog)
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
    period_ticks : ndarray
        Loops with angle blocks: ticks of the monodromy at each speed (else empty).
    spectral_radius_period : ndarray
        Loops with angle blocks: spectral radius of the monodromy (gates on).
    notes : list of str
        How nonlinear blocks were treated (e.g. a saturation as the identity).
    """

    speeds_hz: np.ndarray
    spectral_radius: np.ndarray
    spectral_radius_off: np.ndarray
    stable: bool
    period_ticks: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    spectral_radius_period: np.ndarray = field(default_factory=lambda: np.zeros(0))
    notes: list[str] = field(default_factory=list)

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
    periodic = _has_angle(prog)
    periods = [event_period_ticks(s, prog.dt)[0] if periodic else 1 for s in speeds]

    seen: list[tuple[np.ndarray, float]] = []

    def radius(s: float, t: float, p: int) -> float:
        m = monodromy_matrix(prog, s, t, p)[0] if periodic else one_step_matrix(prog, s, t)
        for m_old, r_old in seen:  # a loop that does not depend on speed: one eig is enough
            if m_old.shape == m.shape and np.array_equal(m_old, m):
                return r_old
        r = spectral_radius(m)  # block by block (amblab.block_eig)
        seen.append((m, r))
        return r

    r_on_p = np.array([radius(s, t_on_s, p) for s, p in zip(speeds, periods, strict=True)])
    # gates-off check: the whole period must lie before every switch-on, so a periodic loop is
    # run over [-(P + 1) dt, -dt] (a one-tick check at t = 0)
    r_off_p = np.array([radius(s, -(p + 1) * prog.dt if periodic else 0.0, p)
                        for s, p in zip(speeds, periods, strict=True)])
    per = np.array(periods, float)
    r_on, r_off = r_on_p ** (1.0 / per), r_off_p ** (1.0 / per)
    cert = Certificate(speeds, r_on, r_off, bool(np.all(r_on < 1) and np.all(r_off < 1)),
                       notes=linear_notes(prog))
    if periodic:
        cert.period_ticks = np.array(periods, np.int64)
        cert.spectral_radius_period = r_on_p
    if raise_on_failure and not cert.stable:
        sp, r = cert.worst
        which = "with the plug-ins on" if np.max(r_on) >= np.max(r_off) else "before switch-on"
        per = (" (per-tick equivalent of the monodromy over the angle-event period)"
               if periodic else "")
        raise UnstableDesignError(
            f"stability certification failed {which}: spectral radius of the one-step matrix "
            f"of the loop as implemented is {r:.9f} >= 1 at speed {sp:g} Hz "
            f"(by {r - 1:.3g}){per}; the design is not simulated")
    return cert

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

from ..errors import ConfigError, UnstableDesignError
from ..linear.block_eig import block_eigvals, spectral_radius
from .blocks import BLOCKS
from .built import Program
from .modes import CIRCLE_TOL, CLUSTER_TOL, Mode, hidden_modes, limiting_mode
from .simulate import SimState, engine_run, run_ticks

__all__ = ["one_step_matrix", "monodromy_matrix", "event_period_ticks", "Certificate",
           "certify", "counter_states", "linearized", "linear_notes", "SpeedRadii", "conclude"]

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
    done = prog.__dict__.get("_linearized")  # one copy per program: its engine found once
    if done is not None:
        return done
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
    out = replace(prog, arrays=arrays, pieces=pieces)
    out.__dict__["_linearized"] = out
    prog.__dict__["_linearized"] = out
    return out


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
    if float(speed_hz) == 0.0 and len(skip):
        # at a stop the event counters settle after one tick (the first tick of a run fires
        # the event the angle is in; none after): start from the settled counters, so the
        # period of one tick fires no event, as in the run after its first tick
        st = x0.copy()
        st[lin] = 0.0
        sim = SimState(st, np.zeros(prog.n_signals))
        run_ticks(prog, 0, 1, float(t_s) - dt, sim, exo[:1], exo_idx, speed[:1], theta[:1],
                  speed[:1], theta[:1], np.zeros(0, np.int64), np.zeros((1, 0)),
                  np.zeros(prog.scratch_size + 8), 0)
        x0 = x0.copy()
        idx = sorted(skip)
        x0[idx] = sim.state[idx]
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
    run = engine_run(prog, 1)  # the engine chosen once for the n ticks
    no_rec, rec = np.zeros(0, np.int64), np.zeros((1, 0))
    for j in range(n):
        sim = SimState(np.zeros(n), np.zeros(prog.n_signals))
        sim.state[j] = 1.0
        run(0, 1, float(t_s), sim, exo, exo_idx, one, zero, one, zero, no_rec, rec, scratch, 0)
        m[:, j] = sim.state
    return m


@dataclass
class Certificate:
    """Result of :func:`certify` (and :func:`amblab.sim.certify_grid.certify_range`).

    Attributes
    ----------
    speeds_hz : ndarray
        Frozen speeds checked [Hz] (increasing).
    spectral_radius : ndarray
        Spectral radius of the one-step matrix at each speed (gates on; hidden modes, see
        :mod:`amblab.sim.modes`, left out).
    spectral_radius_off : ndarray
        The same with every gate off (the loop before plug-ins are switched on).
    stable : bool
        All radii < 1.
    period_ticks : ndarray
        Loops with angle blocks: ticks of the monodromy at each speed (else empty).
    spectral_radius_period : ndarray
        Loops with angle blocks: spectral radius of the monodromy (gates on).
    notes : list of str
        How nonlinear blocks were treated (e.g. a saturation as the identity), hidden modes
        and states held constant that were left out, the grid's tolerance.
    limiting : Mode or None
        The mode of largest modulus at the worst speed, attributed to blocks and a channel
        (:func:`amblab.sim.modes.limiting_mode`).
    hidden : list of dict
        Hidden modes (on the unit circle, unexcited, unseen) left out, with their speed.
    tolerance_hz : float or None
        An adaptive grid's speed resolution (:func:`~amblab.sim.certify_grid.certify_range`).
    assumes : list of str
        What the certificate assumes: how each nonlinear block was treated (the first
        notes; ``meta["certificate"]["assumes"]``).
    """

    speeds_hz: np.ndarray
    spectral_radius: np.ndarray
    spectral_radius_off: np.ndarray
    stable: bool
    period_ticks: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    spectral_radius_period: np.ndarray = field(default_factory=lambda: np.zeros(0))
    notes: list[str] = field(default_factory=list)
    limiting: Mode | None = None
    hidden: list[dict] = field(default_factory=list)
    tolerance_hz: float | None = None
    assumes: list[str] = field(default_factory=list)

    @property
    def worst(self) -> tuple[float, float]:
        """(speed [Hz], spectral radius) of the worst case."""
        r = np.maximum(self.spectral_radius, self.spectral_radius_off)
        i = int(np.argmax(r))
        return float(self.speeds_hz[i]), float(r[i])

    def summary(self) -> str:
        """One line: the worst radius, its speed and what limits it."""
        sp, r = self.worst
        lim = f", limited by {self.limiting.describe()}" if self.limiting is not None else ""
        return f"spectral radius {r:.9f} at {sp:g} Hz{lim}"

    def as_dict(self) -> dict:
        """JSON-ready form (``meta["certificate"]``)."""
        out = {"speeds_hz": self.speeds_hz.tolist(),
               "spectral_radius": self.spectral_radius.tolist(),
               "spectral_radius_before_switch_on": self.spectral_radius_off.tolist()}
        if self.limiting is not None:
            out["limited_by"] = self.limiting.as_dict()
            out["summary"] = self.summary()
        if self.hidden:
            out["hidden_modes"] = list(self.hidden)
        if self.tolerance_hz is not None:
            out["tolerance_hz"] = self.tolerance_hz
        if self.assumes:  # what the certificate assumes (nonlinear blocks by their stand-ins)
            out["assumes"] = list(self.assumes)
        if self.notes:
            out["notes"] = list(self.notes)
        return out


class SpeedRadii:
    """Spectral radii of a loop at frozen speeds, gates on and off (memoized by speed).

    ``r(speed) -> (r_on, r_off, P, r_on_period)``: per-tick radii (an angle loop: of the
    monodromy over ``P`` ticks, to the power ``1/P``). Eigenvalues on or outside the unit
    circle (``|lambda| >= 1 - CIRCLE_TOL``) that are hidden
    (:func:`amblab.sim.modes.hidden_modes`) are left out and recorded in :attr:`hidden`; one
    within ``CIRCLE_TOL`` of it that is excited or seen counts as a radius of 1 (refused:
    not asymptotically stable, whatever the rounding); frozen states left out are recorded
    in :attr:`frozen`.
    """

    def __init__(self, prog: Program, t_on_s: float) -> None:
        self.prog = prog
        self.lin = linearized(prog)  # what the matrices are read off
        self.t_on_s = float(t_on_s)
        self.periodic = _has_angle(prog)
        self.seen: list[tuple[np.ndarray, float]] = []
        self.memo: dict[float, tuple[float, float, int, float]] = {}
        self.hidden: list[dict] = []
        self.frozen: dict[str, list[float]] = {}
        #: (radius, speed, gates on, M, states) of the largest radius so far
        self.best: tuple | None = None

    def period(self, s: float) -> int:
        """Ticks of the certified matrix at speed ``s``."""
        return event_period_ticks(s, self.prog.dt)[0] if self.periodic else 1

    def time(self, s: float, on: bool) -> float:
        """The time [s] the matrix is read at (gates on, or a whole period before any)."""
        if on:
            return self.t_on_s
        # gates-off check: the whole period must lie before every switch-on, so a periodic
        # loop is run over [-(P + 1) dt, -dt] (a one-tick check at t = 0)
        return -(self.period(s) + 1) * self.prog.dt if self.periodic else 0.0

    def matrix(self, s: float, on: bool) -> tuple[np.ndarray, np.ndarray]:
        """(M, states) at speed ``s``: the one-step matrix or the monodromy."""
        if self.best is not None and self.best[1] == s and self.best[2] == on:
            return self.best[3], self.best[4]
        t = self.time(s, on)
        if self.periodic:
            return monodromy_matrix(self.prog, s, t, self.period(s))
        m = one_step_matrix(self.prog, s, t)
        return m, np.arange(m.shape[0])

    def _radius(self, s: float, on: bool) -> float:
        m, states = self.matrix(s, on)
        if self.periodic:
            n_frozen = len(self.prog.arrays["state0"]) - len(states) \
                - len(counter_states(self.prog))
            if n_frozen > 0:
                self.frozen.setdefault(f"{n_frozen}", []).append(float(s))
        for m_old, r_old in self.seen:  # a loop that does not depend on speed: one eig
            if m_old.shape == m.shape and np.array_equal(m_old, m):
                if self.best is None or r_old ** (1.0 / self.period(s)) > self.best[0]:
                    self.best = (r_old ** (1.0 / self.period(s)), float(s), on, m, states)
                return r_old
        r = spectral_radius(m)  # block by block (amblab.linear.block_eig)
        if r >= 1.0 - CIRCLE_TOL:  # on or outside the unit circle: hidden modes left out
            hid, refused = hidden_modes(self.lin, m, states, s, self.time(s, on),
                                        self.period(s))
            ev = block_eigvals(m)
            keep = np.ones(len(ev), bool)
            for h in hid:
                lam = complex(*h["eigenvalue"])
                keep &= np.abs(ev - lam) > CLUSTER_TOL * max(1.0, abs(lam))
                keep &= np.abs(ev - np.conj(lam)) > CLUSTER_TOL * max(1.0, abs(lam))
                self.hidden.append({**h, "speed_hz": float(s),
                                    "gates": "on" if on else "off"})
            r = float(np.max(np.abs(ev[keep]))) if np.any(keep) else 0.0
            if refused:  # a marginal mode that is excited or seen: not asymptotically stable
                r = max(r, 1.0)
        self.seen.append((m, r))
        if self.best is None or r ** (1.0 / self.period(s)) > self.best[0]:
            self.best = (r ** (1.0 / self.period(s)), float(s), on, m, states)
        return r

    def __call__(self, s: float) -> tuple[float, float, int, float]:
        s = float(s)
        if s not in self.memo:
            p = self.period(s)
            r_on, r_off = self._radius(s, True), self._radius(s, False)
            self.memo[s] = (r_on ** (1.0 / p), r_off ** (1.0 / p), p, r_on)
        return self.memo[s]


def conclude(radii: SpeedRadii, speeds: Sequence[float], *, raise_on_failure: bool,
             channels: dict[str, list[str]] | None = None,
             extra_notes: Sequence[str] = (), what: str = "") -> Certificate:
    """The certificate of the radii at ``speeds``: limiting mode, notes, the error if unstable.

    Parameters
    ----------
    radii : SpeedRadii
    speeds : sequence of float
        Speeds [Hz] (each evaluated by ``radii``).
    raise_on_failure : bool
        Raise :class:`UnstableDesignError` when a radius is >= 1.
    channels : dict, optional
        Signal name -> channel names for the limiting mode's channel.
    extra_notes : sequence of str
        Notes added (e.g. the adaptive grid's tolerance).
    what : str
        How the speeds were chosen (in the error message).
    """
    prog = radii.prog
    speeds = np.unique(np.atleast_1d(np.asarray(speeds, float)))
    vals = [radii(s) for s in speeds]
    r_on = np.array([v[0] for v in vals])
    r_off = np.array([v[1] for v in vals])
    notes = linear_notes(prog)
    for n, sp in radii.frozen.items():
        notes.append(f"{n} states of angle-event blocks hold constant at "
                     f"{', '.join(f'{x:g}' for x in sorted(set(sp))[:4])} Hz (no angle events "
                     f"there, e.g. at a stop or below a minimum speed): left out as constant "
                     f"inputs to the loop, not modes of it")
    for h in radii.hidden:
        notes.append(f"hidden mode at {h['speed_hz']:g} Hz (gates {h['gates']}): eigenvalue "
                     f"{complex(*h['eigenvalue']):.9g} (|z| = {h['modulus']:.12f}, "
                     f"x{h['multiplicity']}) of block(s) {', '.join(h['blocks'])}: {h['why']}; "
                     f"left out of the spectral radius")
    notes.extend(extra_notes)
    cert = Certificate(speeds, r_on, r_off, bool(np.all(r_on < 1) and np.all(r_off < 1)),
                       notes=notes, hidden=list(radii.hidden), assumes=linear_notes(prog))
    if radii.periodic:
        cert.period_ticks = np.array([v[2] for v in vals], np.int64)
        cert.spectral_radius_period = np.array([v[3] for v in vals])
    sp, r = cert.worst
    on = float(np.max(r_on)) >= float(np.max(r_off))
    m, states = radii.matrix(sp, on)
    if m.size:  # a loop without states has no mode
        cert.limiting = limiting_mode(radii.lin, m, states, sp, radii.time(sp, on),
                                      radii.period(sp), channels)
    if raise_on_failure and not cert.stable:
        which = "with the plug-ins on" if on else "before switch-on"
        per = (" (per-tick equivalent of the monodromy over the angle-event period)"
               if radii.periodic else "")
        lim = f", limited by {cert.limiting.describe()}" if cert.limiting is not None else ""
        err = UnstableDesignError(
            f"stability certification failed {which}: spectral radius of the one-step matrix "
            f"of the loop as implemented is {r:.9f} >= 1 at speed {sp:.7g} Hz "
            f"(by {r - 1:.3g}){per}{lim}{what}; the design is not simulated")
        err.certificate = cert  # the speeds, radii and limiting mode, for a caller
        raise err
    return cert


def certify(prog: Program, speeds_hz: Sequence[float], *, t_on_s: float = 1e9,
            raise_on_failure: bool = True,
            channels: dict[str, list[str]] | None = None) -> Certificate:
    """Certify the loop as implemented at frozen speeds (spectral radius of ``M`` < 1).

    Parameters
    ----------
    prog : Program
    speeds_hz : sequence of float
        Frozen speeds [Hz] to check (e.g. a grid over the speed profile's range; a range
        is certified without gaps by :func:`amblab.sim.certify_grid.certify_range`).
    t_on_s : float
        A time [s] after every plug-in switch-on (gates on); the gates-off loop is checked
        at ``t = 0``.
    raise_on_failure : bool
        Raise :class:`UnstableDesignError` when a radius is >= 1.
    channels : dict, optional
        Signal name -> channel names, to name the channel of the limiting mode.

    Returns
    -------
    Certificate
    """
    return conclude(SpeedRadii(prog, t_on_s), speeds_hz, raise_on_failure=raise_on_failure,
                    channels=channels)

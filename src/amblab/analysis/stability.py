"""The stability report of a loop from its MIMO sensitivity: per axis and MIMO.

Per axis (loop at a time): axis ``i``'s loop gain ``L_i`` is the transfer from the error of
channel ``i`` to its measurement with the loop broken there and every other channel closed
(``e_j = -y_j``). Its sensitivity ``1/(1 + L_i)`` is the diagonal entry ``S_ii`` of the
MIMO sensitivity ``S``: what ISO 14839-3 measures by injecting at one axis with all loops
closed. So ``L_i = 1/S_ii - 1`` (:func:`loop_from_sensitivity`), on the states of ``S_ii``'s
own path (:func:`axis_sensitivity`, structural). :func:`sensitivity_report` is the one
computation of the verdicts from ``S``: margins, peak ``|S|`` and its ISO zone from
:func:`amblab.analysis.loop.loop_margins`, peak ``|T|``, the peak of ``sigma_max(S)`` (over
groups of coupled channels) and the stability of the loop (the poles of ``S`` without its
hidden modes: a minimal realization where one of them could change the verdict). A
scenario's loop comes as implemented (:mod:`amblab.analysis.implemented`, off the engine);
:func:`stability_report` takes a plant and a controller (``S = (I + P C)^-1``, or
``(I + C P)^-1`` at the control inputs of a non-square plant). The caller chooses the speeds;
the loop's zone is the worst of every axis at every speed.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import control
import numpy as np
import scipy.optimize as so

from ..errors import ConfigError, SimulationError
from ..linear.minreal import minimal_realization
from ..linear.systems import freqresp, path_states, zoh
from .iso import ISO_ZONE_BOUNDARIES
from .loop import LoopMargins, margins_with, response_evaluator

__all__ = ["AxisStability", "StabilityReport", "loop_at_a_time", "stability_report",
           "sensitivity_report", "sensitivity_of", "axis_sensitivity", "loop_from_sensitivity",
           "sensitivity_frequency_data", "loop_frequency_data", "controller_diagonal", "ZONES"]

ZONES = ("A", "B", "C", "D")
_N_GRID = 1200  # log-spaced points for |T|, sigma_max(S) and the stored responses


@dataclass(frozen=True)
class AxisStability:
    """One axis of the loop at one speed.

    Attributes
    ----------
    axis : str
        Channel name (plant output, or control input for a non-square plant).
    speed_hz : float
        Rotor speed of the evaluation [Hz].
    margins : LoopMargins
        Gain margins lower and upper [-] with their frequencies [Hz], phase margin [deg] at
        its frequency, peak |S| [-] at its frequency, ISO 14839-3 zone, stability.
    peak_t : float
        Peak ``|T| = |L/(1 + L)|`` [-].
    peak_t_freq_hz : float
        Its frequency [Hz].
    nstates : int
        States of the minimal realization of ``L_i``.
    """

    axis: str
    speed_hz: float
    margins: LoopMargins
    peak_t: float
    peak_t_freq_hz: float
    nstates: int

    def as_dict(self) -> dict:
        """Flat dict (JSON-like) for the run's metadata."""
        m = self.margins
        return {"speed_hz": self.speed_hz, "gm_lower": m.gm_lower,
                "gm_lower_freq_hz": m.gm_lower_freq_hz, "gm_upper": m.gm_upper,
                "gm_upper_freq_hz": m.gm_upper_freq_hz,
                "phase_margin_deg": m.phase_margin_deg, "pm_freq_hz": m.pm_freq_hz,
                "peak_s": m.peak_sensitivity, "peak_s_freq_hz": m.peak_sensitivity_freq_hz,
                "peak_t": self.peak_t, "peak_t_freq_hz": self.peak_t_freq_hz,
                "iso_zone": m.iso_zone, "stable": m.stable, "nstates": self.nstates}


@dataclass
class StabilityReport:
    """Stability of a loop over its axes and speeds.

    Attributes
    ----------
    channels : str
        ``"outputs"`` (loops broken at the measurements) or ``"inputs"`` (at the actuators).
    axes : list of str
        Channel names.
    speeds_hz : list of float
        Speeds evaluated [Hz].
    per_speed : list of list of AxisStability
        ``per_speed[k][i]``: axis ``i`` at ``speeds_hz[k]``.
    sigma_s_peak : list of float
        Peak over frequency of the largest singular value of ``S`` at each speed [-].
    sigma_s_freq_hz : list of float
        Its frequency [Hz].
    stable : list of bool
        The whole MIMO closed loop's poles inside the unit circle, at each speed.
    boundaries : tuple of float
        ISO zone boundaries on peak |S| [-].
    complete : bool
        False for a report of the verdicts only (``peak_only``: per axis peak ``|S|``, its
        zone and the stability; the margins, peak ``|T|`` and a coupled group's
        ``sigma_max`` peak are NaN).
    """

    channels: str
    axes: list[str]
    speeds_hz: list[float]
    per_speed: list[list[AxisStability]]
    sigma_s_peak: list[float]
    sigma_s_freq_hz: list[float]
    stable: list[bool]
    boundaries: tuple[float, float, float] = field(default=ISO_ZONE_BOUNDARIES)
    complete: bool = True

    @property
    def worst(self) -> AxisStability:
        """The axis and speed with the worst zone (then the largest peak |S|)."""
        items = [a for row in self.per_speed for a in row]
        return max(items, key=lambda a: (ZONES.index(a.margins.iso_zone),
                                         a.margins.peak_sensitivity))

    @property
    def zone(self) -> str:
        """The loop's ISO 14839-3 zone: the worst axis at the worst speed (``D`` if the MIMO
        closed loop is unstable at any speed)."""
        return "D" if not all(self.stable) else self.worst.margins.iso_zone

    def as_dict(self) -> dict:
        """JSON-like dict for ``meta["stability"]``: per axis the worst speed's numbers."""
        per_axis = {}
        for i, ax in enumerate(self.axes):
            rows = [row[i] for row in self.per_speed]
            w = max(rows, key=lambda a: (ZONES.index(a.margins.iso_zone),
                                         a.margins.peak_sensitivity))
            per_axis[ax] = w.as_dict()
            if len(rows) > 1:
                per_axis[ax]["at_speeds"] = [r.as_dict() for r in rows]
        k = int(np.argmax(self.sigma_s_peak))
        w = self.worst
        return {"zone": self.zone, "channels": self.channels, "axes": per_axis,
                "speeds_hz": list(self.speeds_hz),
                "mimo": {"sigma_max_s": self.sigma_s_peak[k],
                         "sigma_max_s_freq_hz": self.sigma_s_freq_hz[k],
                         "speed_hz": self.speeds_hz[k], "stable": all(self.stable)},
                "worst": {"axis": w.axis, "speed_hz": w.speed_hz,
                          "peak_s": w.margins.peak_sensitivity,
                          "peak_s_freq_hz": w.margins.peak_sensitivity_freq_hz},
                "iso_boundaries": list(self.boundaries)}


def _open_loop(plant_c: control.StateSpace, controller: control.StateSpace
               ) -> tuple[control.StateSpace, str]:
    """``P C`` (square plant, from errors to outputs) or ``C P`` (from control to control)."""
    pd = zoh(plant_c, float(controller.dt))
    if plant_c.noutputs == plant_c.ninputs:
        return control.series(controller, pd), "outputs"
    return control.series(pd, controller), "inputs"


def sensitivity_of(open_loop: control.StateSpace) -> control.StateSpace:
    """The MIMO sensitivity ``S = (I + L)^-1`` of a loop gain ``L`` (negative feedback)."""
    n = open_loop.noutputs
    return control.feedback(control.ss([], [], [], np.eye(n), open_loop.dt), open_loop)


def axis_sensitivity(sens: control.StateSpace, i: int) -> control.StateSpace:
    """``S_ii`` of a MIMO sensitivity on the states of its own path (unminimized).

    The path is structural (exact zeros: a kernel's one-step matrix holds the loop's
    structure; a threshold relative to the largest entry would cut the weak couplings of a
    badly scaled loop, metres against amperes per second).
    """
    a = np.asarray(sens.A, float)
    b, c, d = (np.asarray(m, float) for m in (sens.B, sens.C, sens.D))
    st = path_states(a, b[:, i], c[i], rtol=0.0) if a.size else np.zeros(0, int)
    return control.ss(a[np.ix_(st, st)], b[np.ix_(st, [i])], c[np.ix_([i], st)],
                      d[np.ix_([i], [i])], sens.dt)


def loop_from_sensitivity(s_ii: control.StateSpace) -> control.StateSpace:
    """The loop gain ``L_i = 1/S_ii - 1`` of one axis (loop broken there, the others closed).

    ``S_ii = 1/(1 + L_i)`` (the definition of the loop at a time); the inverse system of
    ``(A, b, c, d)`` is ``(A - b c/d, b/d, -c/d, 1/d)``, then ``- 1`` on the feedthrough.

    Raises
    ------
    SimulationError
        If ``d = 0`` (no direct path from the injection to the broken signal: ill-posed).
    """
    a = np.asarray(s_ii.A, float)
    b, c = np.asarray(s_ii.B, float), np.asarray(s_ii.C, float)
    d = float(np.asarray(s_ii.D, float)[0, 0])
    if abs(d) < 1e-12:
        raise SimulationError(f"the sensitivity at an axis has no feedthrough (D = {d:g}): "
                              "the loop gain 1/S - 1 is not proper")
    return control.ss(a - b @ c / d, b / d, -c / d, [[1.0 / d - 1.0]], s_ii.dt)


def loop_at_a_time(plant_c: control.StateSpace, controller: control.StateSpace
                   ) -> tuple[list[control.StateSpace], control.StateSpace, str]:
    """Per-channel loop gains with the other channels closed, and the MIMO loop gain.

    Parameters
    ----------
    plant_c : control.StateSpace
        Continuous plant from the control inputs to the measured outputs (``dt = 0``).
    controller : control.StateSpace
        Discrete controller from the errors to the control inputs (``dt > 0`` [s]).

    Returns
    -------
    loops : list of control.StateSpace
        Minimal SISO ``L_i`` (discrete), one per channel: ``1/S_ii - 1``
        (:func:`loop_from_sensitivity`, the same path the loop as implemented takes).
    open_loop : control.StateSpace
        MIMO ``P C`` (or ``C P``), negative feedback ``e = -y``.
    channels : str
        ``"outputs"`` or ``"inputs"``.

    Examples
    --------
    >>> p = control.ss([[0.0, 1.0], [100.0, 0.0]], [[0.0], [1.0]], [[1.0, 0.0]], 0)
    >>> c = control.ss([], [], [], [[300.0]], 1e-3)
    >>> loops, _, side = loop_at_a_time(p, c)
    >>> side, loops[0].nstates
    ('outputs', 2)
    """
    lo, side = _open_loop(plant_c, controller)
    sens = sensitivity_of(lo)
    loops = [minimal_realization(loop_from_sensitivity(axis_sensitivity(sens, i)))
             for i in range(lo.noutputs)]
    return loops, lo, side


def _peak(fun: Callable[[float], float], f: np.ndarray, vals: np.ndarray) -> tuple[float, float]:
    i = int(np.argmax(vals))
    peak, fp = float(vals[i]), float(f[i])
    if f.size > 2 and np.isfinite(peak):
        lo, hi = f[max(i - 1, 0)], f[min(i + 1, f.size - 1)]
        res = so.minimize_scalar(lambda x: -fun(x), bounds=(lo, hi), method="bounded",
                                 options={"xatol": 1e-10 * hi})
        if res.success and -res.fun > peak:
            peak, fp = float(-res.fun), float(res.x)
    return peak, fp


def _grid(dt: float, extra: Sequence[float]) -> np.ndarray:
    f_nyq = 0.5 / dt
    f = np.geomspace(f_nyq * 1e-4, f_nyq, _N_GRID)
    pts = [x for x in extra if np.isfinite(x) and 0 < x <= f_nyq]
    near = np.concatenate([np.asarray(pts) * (1 + d) for d in (-1e-3, 0.0, 1e-3)]) \
        if pts else np.zeros(0)
    f = np.unique(np.concatenate([f, near]))
    return f[(f > 0) & (f <= f_nyq)]


def _evaluator(sys: control.StateSpace):
    """``f_hz -> H`` (:func:`amblab.analysis.loop.response_evaluator`), at least 1-D; a
    discrete model of more than ``_LARGE_LOOP`` states made mostly of delay lines (a
    repetitive controller's memory) by :func:`_delay_line_evaluator`."""
    ev = _delay_line_evaluator(sys) if sys.nstates > _LARGE_LOOP else None
    if ev is None:
        ev = response_evaluator(sys)
    return lambda f: np.atleast_1d(ev(f))


def _reduce_delay_lines(a: np.ndarray, b: np.ndarray, c: np.ndarray):
    """Eliminate the states of delay lines from ``x+ = A x + B u``, ``y = C x + D u``.

    A state whose row of ``A`` holds a single entry ``a_ij`` off the diagonal and whose row
    of ``B`` is zero is a delay: ``z x_i = a_ij x_j``, so ``x_i = a_ij z^-1 x_j``. Put in
    every row that reads ``x_i``, a chain of ``L`` such states becomes one term
    ``c z^-L`` (exact: a product of the chain's gains, no rounding for unit gains). What is
    left, the *core* states ``k``, satisfies ``z x_k = sum_j P_kj(z^-1) x_j + b_k u`` and
    ``y_r = sum_j Q_rj(z^-1) x_j + D u``, with polynomials ``P``, ``Q`` in ``z^-1``.

    Returns
    -------
    core : ndarray of int
        The states not eliminated.
    rows, outs : list of dict
        ``rows[k][j]`` (core ``k``) and ``outs[r][j]``: ``{power of z^-1: coefficient}``.
    """
    n = a.shape[0]
    rows: list[dict] = [{} for _ in range(n)]
    outs: list[dict] = [{} for _ in range(c.shape[0])]
    readers = [set() for _ in range(n)]      # state rows that read x_j
    out_readers = [set() for _ in range(n)]  # output rows that read x_j
    for k, j in zip(*np.nonzero(a), strict=True):
        rows[k][int(j)] = {0: float(a[k, j])}
        readers[j].add(int(k))
    for r, j in zip(*np.nonzero(c), strict=True):
        outs[r][int(j)] = {0: float(c[r, j])}
        out_readers[j].add(int(r))
    fed = np.any(b != 0, axis=1)

    def delay(i: int) -> bool:
        return not fed[i] and len(rows[i]) == 1 and i not in rows[i]

    alive = np.ones(n, bool)
    todo = [i for i in range(n) if delay(i)]
    while todo:
        i = todo.pop()
        if not alive[i] or not delay(i):
            continue
        (j, p_ij), = rows[i].items()
        shifted = {p + 1: v for p, v in p_ij.items()}      # x_i = z^-1 P_ij x_j
        for table, who in ((rows, readers), (outs, out_readers)):
            for k in who[i]:
                acc = table[k].setdefault(j, {})
                for p1, v1 in table[k].pop(i).items():
                    for p2, v2 in shifted.items():
                        acc[p1 + p2] = acc.get(p1 + p2, 0.0) + v1 * v2
                who[j].add(k)
                if table is rows and delay(k):
                    todo.append(k)
            who[i] = set()
        readers[j].discard(i)
        alive[i] = False
        rows[i] = {}
    return np.flatnonzero(alive), rows, outs


def _delay_line_evaluator(sys: control.StateSpace):
    """``f_hz -> H`` of a discrete model through its delay lines eliminated
    (:func:`_reduce_delay_lines`), or None (continuous, or fewer than half the states are
    delays).

    At each point ``z = exp(j 2 pi f dt)`` the core system ``(z I - P(z^-1)) x = B_core u``
    is solved (LU, a few states), ``H = Q(z^-1) x + D``: the transfer function of the whole
    model, ``C (z I - A)^-1 B + D``, without its ``n x n`` Schur form (a 989-state
    repetitive controller: 6 core states, the same response to ~1e-13 where a dense LU
    solve of ``(z I - A)`` agrees with it to 1e-13 and the Schur evaluation to 1e-9 near its
    poles; notes/suite-time.md). ``inf`` on a pole; shape as
    :func:`amblab.analysis.loop.response_evaluator`.
    """
    if not sys.dt:
        return None
    a = np.asarray(sys.A, float)
    b, c, d = (np.asarray(m, float) for m in (sys.B, sys.C, sys.D))
    delays = (np.count_nonzero(a, axis=1) == 1) & (np.diag(a) == 0) & ~np.any(b != 0, axis=1)
    if 2 * np.count_nonzero(delays) < a.shape[0]:  # not a delay-line model: no dicts built
        return None
    core, rows, outs = _reduce_delay_lines(a, b, c)
    m = core.size
    if 2 * m > a.shape[0]:
        return None
    pos = {int(k): i for i, k in enumerate(core)}
    terms = [(pos[int(k)] * m + pos[j], p, v) for k in core for j, poly in rows[k].items()
             for p, v in poly.items()]
    oterms = [(r * m + pos[j], p, v) for r in range(c.shape[0]) for j, poly in outs[r].items()
              for p, v in poly.items()]
    mi, mp, mc = (np.array(x) for x in zip(*terms, strict=True)) if terms else \
        (np.zeros(0, int), np.zeros(0), np.zeros(0))
    oi, op, oc = (np.array(x) for x in zip(*oterms, strict=True)) if oterms else \
        (np.zeros(0, int), np.zeros(0), np.zeros(0))
    bc = b[core].astype(complex)
    ny, nu = d.shape
    dt = float(sys.dt)
    diag = np.arange(m)

    def ev(f_hz) -> np.ndarray:
        f = np.atleast_1d(np.asarray(f_hz, dtype=float))
        w = 2 * np.pi * f * dt
        nf = f.size
        mat = np.zeros((nf, m * m), complex)
        np.add.at(mat, (slice(None), mi), -mc[None, :] * np.exp(-1j * np.outer(w, mp)))
        mat = mat.reshape(nf, m, m)
        mat[:, diag, diag] += np.exp(1j * w)[:, None]
        cq = np.zeros((nf, ny * m), complex)
        np.add.at(cq, (slice(None), oi), oc[None, :] * np.exp(-1j * np.outer(w, op)))
        rhs = np.broadcast_to(bc, (nf, m, nu))
        bad = np.zeros(nf, bool)
        try:
            x = np.linalg.solve(mat, rhs)
        except np.linalg.LinAlgError:  # a point on a pole: inf there
            x = np.zeros((nf, m, nu), complex)
            for k in range(nf):
                try:
                    x[k] = np.linalg.solve(mat[k], rhs[k])
                except np.linalg.LinAlgError:
                    bad[k] = True
        with np.errstate(all="ignore"):
            h = cq.reshape(nf, ny, m) @ x + d[None]
        h[bad] = complex(np.inf, 0.0)
        h[~np.isfinite(h)] = complex(np.inf, 0.0)
        h = h.transpose(1, 2, 0)
        return h[0, 0] if (ny, nu) == (1, 1) else h

    return ev


def _sigma_max_s(sens: control.StateSpace, f: np.ndarray, ev=None) -> np.ndarray:
    """Largest singular value of the MIMO sensitivity ``S`` at ``f`` [Hz]."""
    h = (ev or _evaluator(sens))(f)
    if h.ndim == 1:
        return np.abs(h)
    return np.array([np.linalg.svd(h[:, :, k], compute_uv=False)[0] for k in range(f.size)])


_LARGE_LOOP = 300   # states of L_i above which the margins' grid is not clustered per root
_N_LINEAR = 6000    # linear grid points up to Nyquist for a large loop


def _large_loop_grid(li: control.StateSpace, cl_poles: np.ndarray | None = None
                     ) -> np.ndarray | None:
    """``None`` (the margins' default grid, clustered around every pole and zero) for a loop
    of at most ``_LARGE_LOOP`` states; for a larger one (a repetitive controller's delay line
    of hundreds of samples: hundreds of lightly damped poles, the clustered grid would hold
    ~50 points each) 3000 log-spaced points over 6 decades, 6000 linear points up to Nyquist
    and clusters around the 64 closed-loop poles nearest the unit circle (``cl_poles``: the
    eigenvalues of ``A - B C / (1 + D)`` when already computed)."""
    if li.nstates <= _LARGE_LOOP:
        return None
    dt = float(li.dt)
    f_nyq = 0.5 / dt
    a, b = np.asarray(li.A, float), np.asarray(li.B, float)
    c, d = np.asarray(li.C, float), float(np.asarray(li.D, float)[0, 0])
    poles = np.linalg.eigvals(a - b @ c / (1.0 + d)) if cl_poles is None else cl_poles
    poles = poles[np.argsort(-np.abs(poles))][:64]
    poles = poles[np.abs(poles) > 0]
    s_pl = np.log(poles) / dt
    parts = [np.geomspace(f_nyq * 1e-6, f_nyq, 3000), np.linspace(0.0, f_nyq, _N_LINEAR)]
    offsets = np.concatenate([-np.geomspace(10, 1e-3, 25), [0.0], np.geomspace(1e-3, 10, 25)])
    for sk in s_pl:
        fk = abs(sk.imag) / (2 * np.pi)
        if fk > 0:
            parts.append(fk + max(abs(sk.real) / (2 * np.pi), 1e-6 * fk) * offsets)
    f = np.unique(np.concatenate(parts))
    return f[(f >= 0) & (f <= f_nyq)]


def _inside(a: np.ndarray) -> bool:
    return bool(np.all(np.abs(np.linalg.eigvals(a)) < 1.0)) if a.size else True


def _minimal_if_needed(sys: control.StateSpace
                       ) -> tuple[control.StateSpace, np.ndarray | None]:
    """``sys`` itself when its closed loop ``feedback(sys, 1)`` has every pole inside the
    unit circle (its hidden modes then cannot make it unstable: the verdict and the response
    are those of the minimal realization), else its minimal realization (a hidden marginal or
    unstable mode, e.g. an internal model at DC, is not a pole of the loop). The staircase
    of a 270-state loop (a repetitive controller's memory) costs seconds: done only when it
    can change the answer. Also the closed-loop poles when ``sys`` itself is returned (else
    None): one eigenvalue computation of a large loop, not two."""
    a, b = np.asarray(sys.A, float), np.asarray(sys.B, float)
    c, d = np.asarray(sys.C, float), float(np.asarray(sys.D, float)[0, 0])
    if a.size and abs(1.0 + d) > 1e-12:
        poles = np.linalg.eigvals(a - b @ c / (1.0 + d))
        if np.all(np.abs(poles) < 1.0):
            return sys, poles
    return minimal_realization(sys), None


def _axis_row(sens: control.StateSpace, names: Sequence[str], sp: float,
              boundaries: Sequence[float], peak_only: bool = False) -> list[AxisStability]:
    """Every axis of ``S`` at one speed: margins of ``L_i = 1/S_ii - 1``, peak ``|T|``
    (``peak_only``: peak ``|S|``, zone and stability only, the rest NaN)."""
    row = []
    for i, name in enumerate(names):
        li, cl_poles = _minimal_if_needed(loop_from_sensitivity(axis_sensitivity(sens, i)))
        ev = _evaluator(li)  # one evaluator for the margins and |T|
        m = margins_with(li, ev, _large_loop_grid(li, cl_poles), boundaries,
                         peak_only=peak_only)
        if peak_only:
            row.append(AxisStability(name, float(sp), m, math.nan, math.nan, li.nstates))
            continue
        f = _grid(float(li.dt), [m.peak_sensitivity_freq_hz, m.pm_freq_hz])
        hl = ev(f)

        def t_abs(x, ev=ev):
            v = complex(ev([x])[0])
            return abs(v / (1.0 + v))

        with np.errstate(divide="ignore", invalid="ignore"):
            tv = np.abs(hl / (1.0 + hl))
        pt, ptf = _peak(t_abs, f, np.where(np.isfinite(tv), tv, 0.0))
        row.append(AxisStability(name, float(sp), m, pt, ptf, li.nstates))
    return row


def _coupled_groups(sens: control.StateSpace) -> list[list[int]]:
    """Channels in groups of a block-diagonal ``S`` (``S_ij`` structurally zero between
    groups: no path from input ``j`` to output ``i`` through the states, ``D_ij = 0``)."""
    a = np.asarray(sens.A, float)
    b, c, d = (np.asarray(m, float) for m in (sens.B, sens.C, sens.D))
    n = d.shape[0]
    group = list(range(n))

    def root(i: int) -> int:
        while group[i] != i:
            i = group[i]
        return i

    for i in range(n):
        for j in range(n):
            if i != j and root(i) != root(j) and (
                    d[i, j] != 0.0 or (a.size and path_states(a, b[:, j], c[i], rtol=0.0).size)):
                group[root(j)] = root(i)
    out: dict[int, list[int]] = {}
    for i in range(n):
        out.setdefault(root(i), []).append(i)
    return list(out.values())


def _mimo(sens: control.StateSpace, row: list[AxisStability], peak_only: bool = False
          ) -> tuple[float, float, bool]:
    """Peak of ``sigma_max(S)`` [-], its frequency [Hz], and the stability of the loop (the
    poles of the minimal ``S``: the closed loop's modes that the injections excite and the
    broken signals see). ``S`` is block diagonal over groups of coupled channels: a group
    of one channel is its axis's ``|S_ii|`` and stability; a coupled group is evaluated on
    its own states (minimal realization of that block). ``peak_only``: a coupled group's
    stability only (its ``sigma_max`` peak NaN)."""
    pk, pf, stable = -1.0, float("nan"), True
    a = np.asarray(sens.A, float)
    b, c, d = (np.asarray(m, float) for m in (sens.B, sens.C, sens.D))
    for grp in _coupled_groups(sens):
        if len(grp) == 1:
            m = row[grp[0]].margins
            gp, gf, ok = m.peak_sensitivity, m.peak_sensitivity_freq_hz, m.stable
        else:
            st = sorted({int(k) for i in grp for j in grp
                         for k in (path_states(a, b[:, j], c[i], rtol=0.0) if a.size else [])})
            sub = control.ss(a[np.ix_(st, st)], b[np.ix_(st, grp)], c[np.ix_(grp, st)],
                             d[np.ix_(grp, grp)], sens.dt)
            if not _inside(np.asarray(sub.A, float)):
                sub = minimal_realization(sub)  # hidden modes are not the loop's poles
            if peak_only:
                stable = stable and _inside(np.asarray(sub.A, float))
                pk, pf = math.nan, math.nan  # not computed (comparisons with NaN: stays)
                continue
            f = _grid(float(sens.dt), [row[i].margins.peak_sensitivity_freq_hz for i in grp])
            ev = _evaluator(sub)
            sv = _sigma_max_s(sub, f, ev)
            gp, gf = _peak(lambda x, sub=sub, ev=ev: float(_sigma_max_s(sub, np.array([x]),
                                                                          ev)[0]), f, sv)
            ok = _inside(np.asarray(sub.A, float))
        stable = stable and ok
        if gp > pk:
            pk, pf = float(gp), float(gf)
    return pk, pf, stable


def sensitivity_report(sensitivity_at: Callable[[float], control.StateSpace],
                       axes: Sequence[str], speeds_hz: Sequence[float], channels: str, *,
                       boundaries: Sequence[float] = ISO_ZONE_BOUNDARIES,
                       peak_only: bool = False) -> StabilityReport:
    """The stability report of a loop given by its MIMO sensitivity at a few speeds.

    The one computation of every verdict: per axis ``L_i = 1/S_ii - 1``
    (:func:`loop_from_sensitivity`), its margins (:func:`amblab.analysis.loop.loop_margins`),
    peak ``|S|``, ``|T|`` and ISO 14839-3 zone; the peak of ``sigma_max(S)`` and the
    stability of the whole loop.

    Parameters
    ----------
    sensitivity_at : callable
        ``speed_hz -> S``: discrete MIMO sensitivity from the injection at each channel to
        the signal there (``S = (I + L)^-1``).
    axes : sequence of str
        Channel names.
    speeds_hz : sequence of float
        Speeds to evaluate [Hz].
    channels : str
        ``"outputs"`` or ``"inputs"`` (where the loops are broken).
    boundaries : sequence of 3 float
        ISO zone boundaries on peak |S| [-].
    peak_only : bool
        The verdicts only (a sweep point's columns): per axis peak ``|S|`` with its
        frequency, ISO zone and stability, and the whole loop's stability, the same numbers
        as the whole report's; the margins, ``|T|`` and ``sigma_max`` of coupled channels are
        not computed (NaN; ``StabilityReport.complete`` False).

    Returns
    -------
    StabilityReport
    """
    per_speed, sig_pk, sig_f, stable = [], [], [], []
    for sp in speeds_hz:
        sens = sensitivity_at(sp)
        row = _axis_row(sens, axes, sp, boundaries, peak_only)
        per_speed.append(row)
        pk, pf, ok = _mimo(sens, row, peak_only)
        sig_pk.append(pk)
        sig_f.append(pf)
        stable.append(ok)
    return StabilityReport(channels, list(axes), [float(s) for s in speeds_hz], per_speed,
                           sig_pk, sig_f, stable, tuple(float(b) for b in boundaries),
                           complete=not peak_only)


def stability_report(plant_at: Callable[[float], control.StateSpace],
                     controller_at: Callable[[float], control.StateSpace],
                     axes: Sequence[str], speeds_hz: Sequence[float], *,
                     inputs: Sequence[str] | None = None,
                     boundaries: Sequence[float] = ISO_ZONE_BOUNDARIES) -> StabilityReport:
    """The stability report of a plant and a discrete controller at a few speeds.

    The loop ``S = (I + P C)^-1`` (square plant; ``(I + C P)^-1`` at the control inputs
    otherwise) handed to :func:`sensitivity_report`. A scenario's loop is reported as
    implemented instead (:mod:`amblab.analysis.implemented`, with delays and plug-ins).

    Parameters
    ----------
    plant_at : callable
        ``speed_hz -> continuous plant`` from the control inputs to the measured outputs.
    controller_at : callable
        ``speed_hz -> discrete controller`` from the errors to the control inputs.
    axes : sequence of str
        Names of the measured outputs.
    speeds_hz : sequence of float
        Speeds to evaluate [Hz].
    inputs : sequence of str, optional
        Names of the control inputs (the channels of a non-square plant).
    boundaries : sequence of 3 float
        ISO zone boundaries on peak |S| [-].

    Returns
    -------
    StabilityReport
    """
    def sens_at(sp: float) -> control.StateSpace:
        return sensitivity_of(_open_loop(plant_at(sp), controller_at(sp))[0])

    if not speeds_hz:
        raise ConfigError("speeds_hz", list(speeds_hz), "at least one speed [Hz]")
    lo, side = _open_loop(plant_at(speeds_hz[0]), controller_at(speeds_hz[0]))
    names = list(axes) if side == "outputs" else list(inputs or [])
    if len(names) != lo.noutputs:
        names = [f"ch{i}" for i in range(lo.noutputs)]
    return sensitivity_report(sens_at, names, speeds_hz, side, boundaries=boundaries)


def sensitivity_frequency_data(sens: control.StateSpace, f_hz: np.ndarray
                               ) -> dict[str, np.ndarray]:
    """Frequency responses of a loop given by its MIMO sensitivity, per channel.

    Parameters
    ----------
    sens : control.StateSpace
        Discrete MIMO ``S`` (as in :func:`sensitivity_report`).
    f_hz : ndarray
        Frequencies [Hz], up to the Nyquist frequency.

    Returns
    -------
    dict
        ``"L"`` (channels, nf) complex loop gains ``L_i = 1/S_ii - 1``; ``"S"``, ``"T"``
        (channels, nf) complex ``S_ii``, ``1 - S_ii``; ``"sigma_s"`` (nf,) the largest
        singular value of ``S``.
    """
    f = np.asarray(f_hz, float)
    s = np.array([np.atleast_1d(freqresp(axis_sensitivity(sens, i), f))
                  for i in range(sens.noutputs)])
    with np.errstate(divide="ignore", invalid="ignore"):
        ls = 1.0 / s - 1.0
    ev = _evaluator(sens) if sens.nstates else None
    return {"L": ls, "S": s, "T": 1.0 - s,
            "sigma_s": _sigma_max_s(sens, f, ev) if ev else np.abs(s).max(axis=0)}


def loop_frequency_data(plant_c: control.StateSpace, controller: control.StateSpace,
                        f_hz: np.ndarray) -> dict[str, np.ndarray]:
    """Frequency responses of a plant and controller for figures, per channel.

    Parameters
    ----------
    plant_c, controller : control.StateSpace
        As in :func:`loop_at_a_time`.
    f_hz : ndarray
        Frequencies [Hz], up to the Nyquist frequency.

    Returns
    -------
    dict
        ``"f_hz"``, ``"L"``, ``"S"``, ``"T"``, ``"sigma_s"`` of
        :func:`sensitivity_frequency_data`, and ``"C"`` (channels, nf) the controller's
        diagonal entries ``C_ii``.
    """
    lo, _ = _open_loop(plant_c, controller)
    f = np.asarray(f_hz, float)
    out = {"f_hz": f, **sensitivity_frequency_data(sensitivity_of(lo), f)}
    out["C"] = controller_diagonal(controller, f)[:lo.noutputs]
    return out


def controller_diagonal(controller: control.StateSpace, f_hz: np.ndarray) -> np.ndarray:
    """The diagonal entries ``C_ii`` of a controller at ``f_hz`` [Hz], shape (n, nf)."""
    hc = freqresp(controller, np.asarray(f_hz, float))
    return hc[None, :] if hc.ndim == 1 else np.array([hc[i, i]
                                                      for i in range(min(hc.shape[:2]))])

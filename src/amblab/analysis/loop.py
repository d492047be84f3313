"""Sensitivity, complementary sensitivity and stability margins of a sampled SISO loop.

Convention (negative feedback): error ``e = r - y``, control ``u = C e``, output ``y = P u``,
loop gain ``L = P C``, sensitivity ``S = 1/(1 + L)`` (from ``r`` to ``e``) and complementary
sensitivity ``T = L/(1 + L)`` (from ``r`` to ``y``), ``S + T = 1``. A continuous plant seen by
a discrete controller through a zero-order hold is ``ZOH(P)(z)``, so ``L`` is evaluated on
the unit circle, ``z = exp(j 2 pi f dt)``, up to the Nyquist frequency ``1/(2 dt)`` [Hz].

Margins are read off the Nyquist plot of ``L`` with the gain scaled by a positive factor
``k`` (``k L``): the closed-loop poles can only cross the stability boundary where
``k L = -1``, i.e. where ``L`` crosses the negative real axis (phase crossover) at
``k = -1/Re L``. Between the nearest such critical gains below and above 1 the loop stays
as it is at ``k = 1``. Open-loop-unstable plants such as an AMB rotor (negative stiffness)
need a minimum gain, so they have a lower gain margin ``gm_lower < 1`` as well as an upper
one ``gm_upper > 1``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import control
import numpy as np
import scipy.linalg as sla
import scipy.optimize as so
from numpy.typing import ArrayLike

from ..errors import ConfigError
from ..linear.minreal import balance_scaling, minimal_realization
from ..linear.systems import as_statespace, freqresp, is_discrete, zoh
from .iso import ISO_ZONE_BOUNDARIES, iso_zone
from .spectrum import to_db

__all__ = [
    "response_evaluator",
    "loop_gain",
    "sensitivity",
    "complementary_sensitivity",
    "LoopMargins",
    "loop_margins",
    "margins_with",
]

_N_GRID = 3000          # log-spaced grid points
_GRID_DECADES = 6       # below the Nyquist frequency (discrete loops)
_POLE_AT = 1e-10        # |z - 1| or |s| below which a pole sits at DC (or Nyquist)


def _siso(sys, field: str) -> control.StateSpace:
    ss = as_statespace(sys, field=field)
    if ss.ninputs != 1 or ss.noutputs != 1:
        raise ConfigError(field, f"{ss.noutputs}x{ss.ninputs} system",
                          "a SISO system (1 input, 1 output)")
    if ss.dt is True:
        raise ConfigError(f"{field}.dt", True, "a numeric sample period [s] or 0")
    return ss


def loop_gain(plant_c, controller_d) -> control.StateSpace:
    """Sampled loop gain ``L(z) = ZOH(P)(z) C(z)`` of a continuous plant and a discrete controller.

    Parameters
    ----------
    plant_c : system accepted by :func:`amblab.linear.systems.as_statespace`
        Continuous SISO plant ``P`` (``dt = 0``), from control input to measured output.
    controller_d : system accepted by :func:`amblab.linear.systems.as_statespace`
        Discrete SISO controller ``C`` (``dt > 0`` [s]) from error ``e = r - y`` to control
        ``u``; its ``dt`` is the sample period of the hold.

    Returns
    -------
    control.StateSpace
        Discrete ``L`` (``dt`` of the controller), input ``e``, output ``y``.

    Examples
    --------
    >>> lg = loop_gain(([1.0], [1.0, 0.0]), control.ss([], [], [], [[2.0]], 0.1))
    >>> complex(control.evalfr(lg, -1.0))   # 2 * 0.1 / (z - 1) at z = -1
    (-0.1+0j)
    """
    p = _siso(plant_c, "plant_c")
    if is_discrete(p):
        raise ConfigError("plant_c.dt", p.dt, "a continuous-time plant (dt = 0)")
    c = _siso(controller_d, "controller_d")
    if not is_discrete(c):
        raise ConfigError("controller_d.dt", c.dt, "a discrete controller (dt > 0 [s])")
    pd = zoh(p, float(c.dt))
    return control.series(c, pd)  # e -> C -> u -> ZOH(P) -> y


_MODAL_COND = 1e6  # largest condition number of the eigenvectors for the modal sum
_LARGE_SCHUR = 300  # states above which single points are solved by LAPACK (trtrs)


def response_evaluator(sys: control.StateSpace):
    """A fast evaluator ``f_hz -> H`` of a state-space model on many frequencies.

    With well-conditioned eigenvectors (``cond(V) <= 1e6`` after a diagonal scaling of the
    states) the modal sum ``H(p) = D + sum_k (C v_k)(w_k B) / (p - lambda_k)``, O(n) per
    frequency; otherwise (repeated or defective poles, e.g. delay lines) the complex Schur form
    ``A = Z T Z^H`` and a back substitution in ``(p I - T)``, O(n^2) per frequency and
    backward stable (a few points of a model of more than 300 states: LAPACK's triangular
    solve, the same substitution without the Python loop over rows).
    ``p = exp(j 2 pi f dt)`` (discrete) or ``j 2 pi f`` (continuous).

    Returns
    -------
    callable
        ``f_hz -> ndarray`` of shape (nf,) for a SISO model, else (ny, nu, nf); ``inf`` on
        a pole.
    """
    a = np.asarray(sys.A, float)
    b, c, d = (np.asarray(m, float) for m in (sys.B, sys.C, sys.D))
    dt = float(sys.dt) if is_discrete(sys) else 0.0
    siso = d.shape == (1, 1)
    n = a.shape[0]

    def points(f_hz) -> np.ndarray:
        f = np.atleast_1d(np.asarray(f_hz, dtype=float))
        return np.exp(2j * np.pi * f * dt) if dt else 2j * np.pi * f

    if n == 0:
        return lambda f_hz: (np.broadcast_to(d[:, :, None], (*d.shape, points(f_hz).size))
                             .astype(complex)[0, 0] if siso else
                             np.broadcast_to(d[:, :, None], (*d.shape, points(f_hz).size))
                             .astype(complex))
    sc = balance_scaling(a, b, c)  # x = diag(sc) x': the eigenvectors' conditioning
    a, b, c = a * (1.0 / sc)[:, None] * sc[None, :], b / sc[:, None], c * sc
    lam, v = np.linalg.eig(a)
    cond = np.linalg.cond(v)
    if np.isfinite(cond) and cond <= _MODAL_COND:
        w = np.linalg.solve(v, b)
        cv = c @ v

        def modal(f_hz) -> np.ndarray:
            pts = points(f_hz)
            with np.errstate(divide="ignore", invalid="ignore"):
                inv = 1.0 / (pts[:, None] - lam[None, :])
                h = np.einsum("pn,kn,nm->pmk", cv, inv, w) + d[:, :, None]
            h[:, :, ~np.all(np.isfinite(inv), axis=1)] = complex(np.inf, 0.0)
            return h[0, 0] if siso else h

        return modal
    t, z = sla.schur(a.astype(complex), output="complex")
    bt = z.conj().T @ b          # (n, m)
    cz = c @ z                   # (p, n)
    diag = np.diag(t)
    work = -t if n > _LARGE_SCHUR else None  # p I - T with its diagonal set per point
    on_diag = np.diag_indices(n)

    def schur(f_hz) -> np.ndarray:
        pts = points(f_hz)
        m = b.shape[1]
        if work is not None and pts.size <= 4:  # a few points of a large model: LAPACK's
            out = np.empty((c.shape[0], m, pts.size), dtype=complex)  # triangular solve
            for k, p in enumerate(pts):
                tk = work
                tk[on_diag] = p - diag
                try:
                    xk = sla.solve_triangular(tk, bt, check_finite=False)
                except sla.LinAlgError:
                    xk = np.full((n, m), np.inf, dtype=complex)
                out[:, :, k] = cz @ xk + d
            out[~np.isfinite(out)] = complex(np.inf, 0.0)
            return out[0, 0] if siso else out
        x = np.zeros((n, pts.size * m), dtype=complex)   # row i: x_i at every (p, input)
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = np.repeat(1.0 / (pts[None, :] - diag[:, None]), m, axis=1)
            rhs0 = np.tile(bt, (1, pts.size))
            for i in range(n - 1, -1, -1):  # (p I - T) x = Z^H B, T upper triangular
                x[i] = (rhs0[i] + t[i, i + 1:] @ x[i + 1:]) * inv[i]
            h = (cz @ x).reshape(c.shape[0], pts.size, m).transpose(0, 2, 1) + d[:, :, None]
        h[~np.isfinite(h)] = complex(np.inf, 0.0)
        return h[0, 0] if siso else h

    return schur


def _response(lss: control.StateSpace, f_hz: ArrayLike) -> np.ndarray:
    """``L`` on ``f_hz`` [Hz]; a point exactly on a pole gives ``inf``."""
    f = np.atleast_1d(np.asarray(f_hz, dtype=float))
    try:
        return np.atleast_1d(freqresp(lss, f))
    except np.linalg.LinAlgError:
        out = np.empty(f.size, dtype=complex)
        for i, fi in enumerate(f):
            try:
                out[i] = freqresp(lss, [fi])[0]
            except np.linalg.LinAlgError:
                out[i] = complex(np.inf, 0.0)
        return out


def _check_f(f_hz: ArrayLike) -> np.ndarray:
    f = np.atleast_1d(np.asarray(f_hz, dtype=float))
    if f.ndim != 1 or not np.all(np.isfinite(f)) or np.any(f < 0):
        raise ConfigError("f_hz", f_hz, "finite frequencies >= 0 [Hz]")
    return f


def sensitivity(L, f_hz: ArrayLike) -> np.ndarray:
    """Sensitivity ``S = 1/(1 + L)`` on a frequency grid.

    Parameters
    ----------
    L : system accepted by :func:`amblab.linear.systems.as_statespace`
        SISO loop gain (discrete: evaluated at ``z = exp(j 2 pi f dt)``; continuous: at
        ``s = j 2 pi f``).
    f_hz : array_like
        Frequencies [Hz], >= 0.

    Returns
    -------
    numpy.ndarray of complex, shape (len(f_hz),)
        ``S`` [-] (``inf`` where ``L = -1``).

    Examples
    --------
    >>> lg = control.ss([], [], [], [[1.0]], 0.001)
    >>> sensitivity(lg, [10.0]).round(12).tolist()
    [(0.5+0j)]
    """
    lss = _siso(L, "L")
    lf = _response(lss, _check_f(f_hz))
    with np.errstate(divide="ignore", invalid="ignore"):
        return 1.0 / (1.0 + lf)


def complementary_sensitivity(L, f_hz: ArrayLike) -> np.ndarray:
    """Complementary sensitivity ``T = L/(1 + L)`` on a frequency grid.

    Parameters
    ----------
    L : system accepted by :func:`amblab.linear.systems.as_statespace`
        SISO loop gain.
    f_hz : array_like
        Frequencies [Hz], >= 0.

    Returns
    -------
    numpy.ndarray of complex, shape (len(f_hz),)
        ``T`` [-] (``S + T = 1``).

    Examples
    --------
    >>> lg = control.ss([], [], [], [[3.0]], 0.001)
    >>> complementary_sensitivity(lg, [10.0]).round(12).tolist()
    [(0.75+0j)]
    """
    lss = _siso(L, "L")
    lf = _response(lss, _check_f(f_hz))
    with np.errstate(divide="ignore", invalid="ignore"):
        return lf / (1.0 + lf)


@dataclass(frozen=True)
class LoopMargins:
    """Stability margins and peak sensitivity of a SISO loop.

    Attributes
    ----------
    gain_margin : float
        The critical gain factor nearest to 1 (in dB): ``gm_upper`` or ``gm_lower``,
        whichever is closer (python-control's choice); ``inf`` if there is none [-].
    gain_margin_db : float
        ``20 log10(gain_margin)`` [dB] (negative when the lower margin is the nearer one).
    gm_freq_hz : float
        Phase-crossover frequency of ``gain_margin`` [Hz] (NaN if none).
    phase_margin_deg : float
        ``angle(L) + 180`` wrapped to [-180, 180) at the gain crossover with the smallest
        ``|margin|`` [deg]; ``inf`` if ``|L|`` never crosses 1.
    pm_freq_hz : float
        That gain-crossover frequency [Hz] (NaN if none).
    peak_sensitivity : float
        ``max |S|`` over frequency [-] (evaluated the same way for an unstable loop, where
        it is not a steady-state gain).
    peak_sensitivity_freq_hz : float
        Frequency of the peak [Hz].
    iso_zone : str
        ISO 14839-3 zone of ``peak_sensitivity``; ``"D"`` whenever the closed loop is unstable.
    stable : bool
        All poles of ``feedback(L, 1)`` inside the unit circle (discrete) or in the open left
        half plane (continuous).
    gm_lower : float
        Largest critical gain factor below 1 [-] (0 if none: any gain reduction is tolerated).
    gm_lower_freq_hz : float
        Its phase-crossover frequency [Hz] (NaN if none; 0 for a crossing at DC).
    gm_upper : float
        Smallest critical gain factor above 1 [-] (``inf`` if none).
    gm_upper_freq_hz : float
        Its phase-crossover frequency [Hz] (NaN if none).
    """

    gain_margin: float
    gain_margin_db: float
    gm_freq_hz: float
    phase_margin_deg: float
    pm_freq_hz: float
    peak_sensitivity: float
    peak_sensitivity_freq_hz: float
    iso_zone: str
    stable: bool
    gm_lower: float
    gm_lower_freq_hz: float
    gm_upper: float
    gm_upper_freq_hz: float


def _closed_loop_poles(lss: control.StateSpace) -> np.ndarray | None:
    """Poles of ``feedback(L, 1)``; None if ``1 + D = 0`` (ill-posed loop)."""
    d = float(np.asarray(lss.D)[0, 0])
    if abs(1.0 + d) < 1e-12 * max(1.0, abs(d)):
        return None
    cl = control.feedback(lss, 1)
    a = np.asarray(cl.A, dtype=float)
    return np.linalg.eigvals(a) if a.size else np.zeros(0, dtype=complex)


_SLYCOT: list[bool] = []


def _zeros(lss: control.StateSpace) -> np.ndarray:
    """``control.zeros(lss)``: without slycot, its own fallback here (the same QZ of
    ``[[A, B], [C, D]]`` against ``[[I, 0], [0, 0]]``, the same numbers) without its
    ``import slycot`` attempt on every call (a failed import searches the path each time:
    about 1.4 ms, a tenth of a sweep point's peak |S|)."""
    if not _SLYCOT:
        import importlib.util

        _SLYCOT.append(importlib.util.find_spec("slycot") is not None)
    if _SLYCOT[0] or not lss.nstates:
        return control.zeros(lss)
    a, b, c, d = lss.A, lss.B, lss.C, lss.D
    if c.shape[0] != d.shape[1]:
        raise NotImplementedError("zeros of a non-square system")
    big = np.concatenate((np.concatenate((a, b), axis=1), np.concatenate((c, d), axis=1)),
                         axis=0)
    m = np.pad(np.eye(a.shape[0]), ((0, c.shape[0]), (0, b.shape[1])), "constant")
    return np.array([x for x in sla.eigvals(big, m, overwrite_a=True) if not np.isinf(x)],
                    dtype=complex)


def _grid(lss: control.StateSpace, f_max: float | None, cl_poles: np.ndarray | None
          ) -> np.ndarray:
    """Default grid: log-spaced, plus clusters at the frequencies of open-/closed-loop poles
    and zeros (so lightly damped resonances are resolved)."""
    a = np.asarray(lss.A, dtype=float)
    roots = [np.linalg.eigvals(a) if a.size else np.zeros(0)]
    if cl_poles is not None:
        roots.append(cl_poles)
    try:
        roots.append(np.asarray(_zeros(lss), dtype=complex))
    except Exception:  # zeros only refine the grid; never fail because of them
        pass
    r = np.concatenate(roots).astype(complex)
    if f_max is not None:  # discrete: equivalent s-plane roots
        dt = 0.5 / f_max
        r = r[np.abs(r) > 0]
        s = np.log(r) / dt
    else:
        s = r
    s = s[np.isfinite(s)]
    fp = np.abs(s.imag) / (2 * np.pi)
    sig = np.abs(s.real) / (2 * np.pi)
    if f_max is not None:
        lo, hi = f_max * 10.0 ** -_GRID_DECADES, f_max
    else:
        char = np.abs(s[np.abs(s) > 0]) / (2 * np.pi)
        lo = char.min() / 100 if char.size else 1e-3
        hi = char.max() * 100 if char.size else 1e3
    parts = [np.geomspace(lo, hi, _N_GRID)]
    offsets = np.concatenate([-np.geomspace(10, 1e-3, 25), [0.0], np.geomspace(1e-3, 10, 25)])
    for fk, sk in zip(fp, sig, strict=True):
        if fk <= 0:
            continue
        width = max(sk, 1e-6 * fk)
        parts.append(fk + width * offsets)
    f = np.concatenate(parts)
    f = f[(f >= lo) & (f <= hi)]
    return np.unique(f)


def _pole_at(lss: control.StateSpace, point: complex) -> bool:
    a = np.asarray(lss.A, dtype=float)
    return bool(a.size) and bool(np.any(np.abs(np.linalg.eigvals(a) - point) < _POLE_AT))


def loop_margins(L, f_hz: ArrayLike | None = None, *,
                 boundaries: Sequence[float] = ISO_ZONE_BOUNDARIES,
                 minimal: bool = True) -> LoopMargins:
    """Gain and phase margins, peak sensitivity, ISO zone and closed-loop stability.

    ``L`` is evaluated on a grid (default: 3000 log-spaced points over the 6 decades below
    the Nyquist frequency, plus clusters around the frequencies of the open- and
    closed-loop poles and zeros), then every crossing is refined with ``scipy.optimize.brentq``
    (``|L| = 1`` for the phase margin, ``Im L = 0`` with ``Re L < 0`` for the gain margins)
    and the peak of ``|S|`` with a bounded scalar search. DC and the Nyquist frequency, where
    ``L`` is real, are checked exactly for a negative-real-axis crossing (python-control's
    ``stability_margins`` omits the Nyquist one). Stability comes from the poles of
    ``control.feedback(L, 1)``, not from the grid.

    Parameters
    ----------
    L : system accepted by :func:`amblab.linear.systems.as_statespace`
        SISO loop gain, discrete (``dt > 0``, e.g. from :func:`loop_gain`) or continuous
        (default grid then spans 1/100 of the slowest to 100 times the fastest pole/zero).
    f_hz : array_like, optional
        Grid [Hz] replacing the default one (discrete: at most the Nyquist frequency).
    boundaries : sequence of 3 float
        ISO zone boundaries on peak |S| [-] (default :data:`ISO_ZONE_BOUNDARIES`).
    minimal : bool
        Work on a minimal realization of ``L`` (:func:`amblab.linear.minreal.minimal_realization`,
        default True): modes that ``L`` cannot excite or see, such as the other axes' states
        of a sliced MIMO controller (``controller[0, 0]``), are not closed-loop poles of it.

    Returns
    -------
    LoopMargins
        Margins, crossover frequencies [Hz], peak |S| and stability.

    Examples
    --------
    >>> lg = control.ss([[0.0]], [[1.0]], [[0.5]], [[0.0]], 1e-3)   # L = 0.5 / z
    >>> m = loop_margins(lg)
    >>> round(m.peak_sensitivity, 9), m.peak_sensitivity_freq_hz, m.gm_upper, m.iso_zone
    (2.0, 500.0, 2.0, 'A')
    """
    lss = _siso(L, "L")
    if minimal:
        lss = minimal_realization(lss)
    ev = response_evaluator(lss)

    def resp(f):
        return np.atleast_1d(ev(f))

    return _loop_margins(lss, resp, f_hz, boundaries)


def margins_with(lss: control.StateSpace, resp, f_hz=None,
                 boundaries: Sequence[float] = ISO_ZONE_BOUNDARIES, *,
                 peak_only: bool = False) -> LoopMargins:
    """:func:`loop_margins` of a SISO ``lss`` (taken as it is, not minimized) evaluated by
    ``resp(f_hz) -> L`` (e.g. its :func:`response_evaluator`, shared with other uses).

    ``peak_only``: only the peak ``|S|`` (its frequency), the ISO zone and the stability,
    the same numbers as the whole computation (the same grid, evaluations and search); the
    gain and phase margins and their frequencies are NaN (not searched: most of the cost)."""
    return _loop_margins(_siso(lss, "L"), resp, f_hz, boundaries, peak_only)


def _loop_margins(lss: control.StateSpace, resp, f_hz, boundaries,
                  peak_only: bool = False) -> LoopMargins:
    """:func:`loop_margins` of a SISO ``lss`` evaluated by ``resp(f_hz)``."""
    discrete = is_discrete(lss)
    f_max = 1.0 / (2.0 * float(lss.dt)) if discrete else None
    cl_poles = _closed_loop_poles(lss)
    if f_hz is None:
        f = _grid(lss, f_max, cl_poles)
    else:
        f = np.unique(_check_f(f_hz))
        if f_max is not None and f[-1] > f_max * (1 + 1e-12):
            raise ConfigError("f_hz", float(f[-1]),
                              f"frequencies up to the Nyquist frequency {f_max:g} Hz")
    interior = f[(f > 0) & ((f < f_max * (1 - 1e-9)) if f_max is not None else True)]
    # exact real endpoints: DC, and the Nyquist frequency of a discrete loop
    ends: list[tuple[float, complex]] = []
    if not _pole_at(lss, 1.0 if discrete else 0.0):
        ends.append((0.0, complex(resp([0.0])[0])))
    if discrete and not _pole_at(lss, -1.0):
        ends.append((f_max, complex(resp([f_max])[0])))

    def lf(fv: float) -> complex:
        return complex(resp([fv])[0])

    l_int = resp(interior)
    f_all = np.concatenate([interior, [e[0] for e in ends]])
    l_all = np.concatenate([l_int, np.array([e[1] for e in ends], dtype=complex)])
    order = np.argsort(f_all)
    f_all, l_all = f_all[order], l_all[order]

    if peak_only:
        return _peak_margins(lf, f_all, l_all, cl_poles, discrete, boundaries)

    # phase margin: |L| = 1
    pm, pm_f = float("inf"), float("nan")
    mag1 = np.abs(l_all) - 1.0
    ok = np.isfinite(mag1)
    for i in np.flatnonzero(ok[:-1] & ok[1:] & (mag1[:-1] * mag1[1:] < 0)):
        fc = so.brentq(lambda fv: abs(lf(fv)) - 1.0, f_all[i], f_all[i + 1],
                       xtol=1e-12 * f_all[i + 1])
        p = float(np.remainder(np.degrees(np.angle(lf(fc))), 360.0) - 180.0)
        if abs(p) < abs(pm):
            pm, pm_f = p, float(fc)

    # gain margins: crossings of the negative real axis
    crossings: list[tuple[float, float]] = []  # (critical gain, frequency)
    for fe, le in ends:
        if le.real < 0 and np.isfinite(le.real):
            crossings.append((-1.0 / le.real, fe))
    im = l_int.imag
    ok = np.isfinite(im)
    for i in np.flatnonzero(ok[:-1] & ok[1:] & (im[:-1] * im[1:] < 0)):
        fc = so.brentq(lambda fv: lf(fv).imag, interior[i], interior[i + 1],
                       xtol=1e-12 * interior[i + 1])
        lc = lf(fc)
        if np.isfinite(lc) and lc.real < 0 and abs(lc.imag) <= 1e-6 * abs(lc) and abs(lc) < 1e12:
            crossings.append((-1.0 / lc.real, float(fc)))
    below = [c for c in crossings if c[0] < 1.0]
    above = [c for c in crossings if c[0] >= 1.0]
    gm_lo, gm_lo_f = max(below) if below else (0.0, float("nan"))
    gm_up, gm_up_f = min(above) if above else (float("inf"), float("nan"))
    if not below and not above:
        gm, gm_f = float("inf"), float("nan")
    elif not below or (above and np.log(gm_up) <= -np.log(gm_lo)):
        gm, gm_f = gm_up, gm_up_f
    else:
        gm, gm_f = gm_lo, gm_lo_f

    peak, peak_f, zone, stable = _peak_zone(lf, f_all, l_all, cl_poles, discrete, boundaries)
    return LoopMargins(
        gain_margin=float(gm), gain_margin_db=float(to_db(gm)), gm_freq_hz=float(gm_f),
        phase_margin_deg=float(pm), pm_freq_hz=float(pm_f),
        peak_sensitivity=peak, peak_sensitivity_freq_hz=peak_f, iso_zone=zone, stable=stable,
        gm_lower=float(gm_lo), gm_lower_freq_hz=float(gm_lo_f),
        gm_upper=float(gm_up), gm_upper_freq_hz=float(gm_up_f),
    )


def _peak_margins(lf, f_all, l_all, cl_poles, discrete, boundaries) -> LoopMargins:
    """:class:`LoopMargins` with only the peak ``|S|``, zone and stability (margins NaN)."""
    peak, peak_f, zone, stable = _peak_zone(lf, f_all, l_all, cl_poles, discrete, boundaries)
    nan = float("nan")
    return LoopMargins(
        gain_margin=nan, gain_margin_db=nan, gm_freq_hz=nan, phase_margin_deg=nan,
        pm_freq_hz=nan, peak_sensitivity=peak, peak_sensitivity_freq_hz=peak_f,
        iso_zone=zone, stable=stable, gm_lower=nan, gm_lower_freq_hz=nan, gm_upper=nan,
        gm_upper_freq_hz=nan)


def _peak_zone(lf, f_all, l_all, cl_poles, discrete, boundaries
               ) -> tuple[float, float, str, bool]:
    """Peak ``|S|`` [-] (grid maximum refined by a bounded search), its frequency [Hz], the
    ISO 14839-3 zone and the closed loop's stability (from its poles ``cl_poles``)."""
    # peak sensitivity
    with np.errstate(divide="ignore", invalid="ignore"):
        s_abs = np.abs(1.0 / (1.0 + l_all))
    s_abs = np.where(np.isnan(s_abs), np.inf, s_abs)
    i = int(np.argmax(s_abs))
    peak, peak_f = float(s_abs[i]), float(f_all[i])
    if np.isfinite(peak) and f_all.size > 1:
        lo_b, hi_b = f_all[max(i - 1, 0)], f_all[min(i + 1, f_all.size - 1)]
        res = so.minimize_scalar(lambda fv: -abs(1.0 / (1.0 + lf(fv))), bounds=(lo_b, hi_b),
                                 method="bounded", options={"xatol": 1e-10 * hi_b})
        if res.success and -res.fun > peak * (1 + 1e-12):
            peak, peak_f = float(-res.fun), float(res.x)

    if cl_poles is None:
        stable = False
    elif discrete:
        stable = bool(np.all(np.abs(cl_poles) < 1.0))
    else:
        stable = bool(np.all(cl_poles.real < 0.0))
    zone = iso_zone(peak, boundaries) if stable else "D"
    return peak, peak_f, zone, stable

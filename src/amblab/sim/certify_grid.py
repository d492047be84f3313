"""Certification of a speed *range*: an adaptive grid that does not miss an unstable speed.

A fixed grid (five or nine speeds) certifies those speeds only: a loop whose spectral radius
has a narrow peak between two of them is certified and then simulated through it. Here the
grid starts from ``n0`` evenly spaced speeds (with the speeds the caller must include, e.g. a
speed-dependent plant's tabulation nodes, where its interpolated matrices have kinks) and is
refined by bisection, best interval first, while

* an interval may hide a radius >= 1: the local Lipschitz bound
  ``(r_a + r_b) / 2 + L h / 2`` reaches ``1 - delta``, with ``L`` the largest secant slope
  ``|r_b - r_a| / h`` of the interval and of its two neighbours (the slope and curvature
  the points show: a peak hides between two points only where the neighbouring slopes
  are steep enough to reach it) and ``delta = dt / T_MARGIN_S`` (a loop whose slowest
  mode decays over more than ``T_MARGIN_S`` = 10 s is near-marginal: an angle loop's
  radius then varies with the event pattern at every scale of speed, by more than its
  margin, e.g. the Okada 20 Hz design at 150..210 Hz: 0.9999974 at 188 Hz, 1.0000072 at
  188.5 Hz; such intervals are split down to the resolution), or
* it is next to the worst speed found so far (the worst speed is located to within the
  tolerance),

and the interval is wider than ``tol_hz`` (default: the range / 32). The refinement stops at
the first radius >= 1 when the certificate is to raise (the design is refused there), or
after ``max_points`` speeds (then an interval that may still hide a peak is named in
:attr:`Certificate.notes`). Speeds in ``(0, floor_hz)`` are not evaluated (angle loops: below
the speed whose event period the certificate can run); 0 itself is.

The radius is the one of :class:`amblab.sim.certify.SpeedRadii` (per tick; monodromy over the
angle-event period for angle loops), the maximum of gates on and gates off.
"""

from __future__ import annotations

import heapq
from collections.abc import Sequence
from fractions import Fraction

import numpy as np

from ..errors import ConfigError
from .built import Program
from .certify import Certificate, SpeedRadii, conclude, event_period_ticks

__all__ = ["certify_range", "refine", "snap_speed", "P_CAP", "P_KEEP", "DEFAULT_N0",
           "DEFAULT_MAX_POINTS", "TOL_FRACTION", "T_MARGIN_S"]

DEFAULT_N0 = 9
#: angle loops: speeds are moved to a nearby one whose event pattern repeats soonest, within
#: this many ticks at most (the monodromy's cost is proportional to it)
P_CAP = 4000
#: a speed whose event pattern repeats within this many ticks is not moved
P_KEEP = 500
#: decay time [s] below which a radius counts as near-marginal (see the module docstring)
T_MARGIN_S = 10.0
DEFAULT_MAX_POINTS = 48
#: default speed resolution: the range divided by this
TOL_FRACTION = 32


def _bounds(s: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Lipschitz bound of the radius inside each interval (see the module docstring)."""
    h = np.diff(s)
    slope = np.abs(np.diff(r)) / h
    lip = slope.copy()
    lip[1:] = np.maximum(lip[1:], slope[:-1])
    lip[:-1] = np.maximum(lip[:-1], slope[1:])
    return 0.5 * (r[:-1] + r[1:]) + 0.5 * lip * h


def refine(fn, lo_hz: float, hi_hz: float, *, n0: int = DEFAULT_N0,
           tol_hz: float | None = None, include: Sequence[float] = (),
           floor_hz: float = 0.0, max_points: int = DEFAULT_MAX_POINTS,
           stop_at_one: bool = True, margin: float = 0.0, snap=None,
           ) -> tuple[np.ndarray, np.ndarray, list[tuple[float, float]]]:
    """Adaptive speeds of a radius curve ``fn(speed) -> radius`` over ``[lo_hz, hi_hz]``.

    Parameters
    ----------
    fn : callable
        Radius at a speed [Hz] (memoize it: it is called once per new speed).
    lo_hz, hi_hz : float
        The range [Hz].
    n0 : int
        Evenly spaced starting speeds (>= 2).
    tol_hz : float, optional
        Intervals this narrow are not split (default ``(hi - lo) / 32``).
    include : sequence of float
        Speeds always evaluated (within the range).
    floor_hz : float
        Speeds in ``(0, floor_hz)`` are not evaluated.
    max_points : int
        At most this many speeds.
    stop_at_one : bool
        Stop at the first radius >= 1.
    margin : float
        Intervals whose bound reaches ``1 - margin`` are split (``delta``).
    snap : callable, optional
        ``(speed, window) -> speed`` applied to every speed evaluated but the range's ends
        (angle loops: the speed within an eighth of the interval whose event pattern
        repeats soonest, :func:`snap_speed`).

    Returns
    -------
    (speeds, radii, open) : (ndarray, ndarray, list)
        The speeds evaluated (increasing), their radii and the intervals left that may still
        hide a radius >= 1 (``max_points`` reached).
    """
    lo, hi = float(lo_hz), float(hi_hz)
    if not (np.isfinite(lo) and np.isfinite(hi) and hi >= lo):
        raise ConfigError("speed range", (lo_hz, hi_hz), "finite lo <= hi [Hz]")
    if hi == lo:
        return np.array([lo]), np.array([fn(lo)]), []
    tol = (hi - lo) / TOL_FRACTION if tol_hz is None else float(tol_hz)

    def ok(x: float) -> bool:
        return not (0.0 < abs(x) < floor_hz)

    def sn(x: float, w: float) -> float:
        return float(snap(x, w)) if snap is not None else float(x)

    h0 = (hi - lo) / (max(int(n0), 2) - 1)
    pts = {sn(x, 0.0 if x in (lo, hi) else h0 / 8) for x in np.linspace(lo, hi, max(int(n0), 2))}
    pts |= {float(x) for x in include if lo <= x <= hi}
    pts = {x for x in pts if ok(x)}
    val = {x: float(fn(x)) for x in sorted(pts)}
    while len(val) < max_points:
        s = np.array(sorted(val))
        r = np.array([val[x] for x in s])
        if stop_at_one and np.max(r) >= 1.0:
            break
        if len(s) < 2:
            break
        b = _bounds(s, r)
        iw = int(np.argmax(r))
        heap = []
        for i in range(len(s) - 1):
            a, c = s[i], s[i + 1]
            m = sn(0.5 * (a + c), (c - a) / 8)
            if c - a <= tol or not ok(m) or m in val or not a < m < c:
                continue
            near = i in (iw - 1, iw)
            if b[i] >= 1.0 - margin or near:
                # possible hidden peaks first (by their bound), then the worst's neighbours
                key = b[i] if b[i] >= 1.0 - margin else b[i] - 1.0
                heapq.heappush(heap, (-key, i, m))
        if not heap:
            break
        _, _, m = heapq.heappop(heap)
        val[float(m)] = float(fn(m))
    s = np.array(sorted(val))
    r = np.array([val[x] for x in s])
    left = []
    if len(s) > 1 and not (stop_at_one and np.max(r) >= 1.0):
        b = _bounds(s, r)
        left = [(float(s[i]), float(s[i + 1])) for i in range(len(s) - 1)
                if b[i] >= 1.0 - margin and s[i + 1] - s[i] > tol]
    return s, r, left


def _simplest(a: Fraction, b: Fraction) -> Fraction:
    """The fraction of smallest denominator in ``[a, b]`` (``0 < a <= b``), by continued
    fractions (Stern-Brocot)."""
    fl = a.numerator // a.denominator
    if fl == a or fl + 1 <= b:
        return Fraction(fl) if fl == a else Fraction(fl + 1)
    return fl + 1 / _simplest(1 / (b - fl), 1 / (a - fl))


def snap_speed(speed_hz: float, dt: float, window_hz: float, p_cap: int = P_CAP) -> float:
    """A speed [Hz] within ``window_hz`` of ``speed_hz`` whose angle events repeat soonest.

    A speed whose pattern repeats within ``P_KEEP`` ticks stays as it is (e.g. the round
    speeds of a fixed grid: 0, 50, 100, 150, 200 Hz at 0.1 ms). Else ``f dt = R / P`` with
    whole ``R`` (revolutions) and ``P`` (ticks) as small as possible (the simplest fraction
    in the window: the monodromy runs ``P`` ticks), at most ``p_cap`` (else the best
    approximation with ``P <= p_cap``); 0 stays 0.
    """
    f = float(speed_hz)
    if f == 0.0:
        return 0.0
    p, exact = event_period_ticks(f, dt, max_ticks=P_KEEP)
    if exact and p <= P_KEEP:
        return f
    lo = Fraction(max(abs(f) - abs(window_hz), abs(f) * 0.5)) * Fraction(dt)
    hi = Fraction(abs(f) + abs(window_hz)) * Fraction(dt)
    fr = _simplest(lo, hi) if window_hz > 0 else Fraction(0)
    if fr == 0 or fr.denominator > p_cap:
        fr = Fraction(abs(f) * dt).limit_denominator(int(p_cap))
    if fr.numerator == 0:
        return f
    return float(np.copysign(fr.numerator / (fr.denominator * dt), f))


def certify_range(prog: Program, lo_hz: float, hi_hz: float, *, t_on_s: float = 1e9,
                  raise_on_failure: bool = True, n0: int = DEFAULT_N0,
                  tol_hz: float | None = None, include: Sequence[float] = (),
                  floor_hz: float = 0.0, max_points: int = DEFAULT_MAX_POINTS,
                  channels: dict[str, list[str]] | None = None) -> Certificate:
    """Certify the loop as implemented over a speed range (adaptive grid, see the module).

    Parameters
    ----------
    prog : Program
    lo_hz, hi_hz : float
        The range of the speed profile [Hz].
    t_on_s : float
        A time [s] after every plug-in switch-on.
    raise_on_failure : bool
        Raise :class:`~amblab.errors.UnstableDesignError` at a radius >= 1.
    n0, tol_hz, include, floor_hz, max_points
        The grid (:func:`refine`).
    channels : dict, optional
        Signal name -> channel names, to name the limiting mode's channel.

    Returns
    -------
    Certificate
        ``speeds_hz`` every speed evaluated, ``tolerance_hz`` the resolution.
    """
    radii = SpeedRadii(prog, t_on_s)
    snap = (lambda x, w: snap_speed(x, prog.dt, w)) if radii.periodic else None

    def fn(x: float) -> float:
        r_on, r_off, _p, _rp = radii(x)
        return max(r_on, r_off)

    s, _r, left = refine(fn, lo_hz, hi_hz, n0=n0, tol_hz=tol_hz, include=include,
                         floor_hz=floor_hz, max_points=max_points,
                         stop_at_one=raise_on_failure, margin=prog.dt / T_MARGIN_S,
                         snap=snap)
    tol = (hi_hz - lo_hz) / TOL_FRACTION if tol_hz is None else float(tol_hz)
    notes = []
    if hi_hz > lo_hz:
        notes.append(f"adaptive speed grid over {lo_hz:g}..{hi_hz:g} Hz: {len(s)} speeds, "
                     f"resolution {tol:.3g} Hz (an interval is split while its local "
                     f"Lipschitz bound of the radius reaches 1 - dt/{T_MARGIN_S:g} s, or it is "
                     f"next to the worst speed)")
    if left:
        notes.append(f"{len(left)} interval(s) may still come within the margin of 1 after "
                     f"{len(s)} speeds (first {left[0][0]:g}..{left[0][1]:g} Hz)")
    what = (f" (adaptive grid over {lo_hz:g}..{hi_hz:g} Hz, {len(s)} speeds)"
            if hi_hz > lo_hz else "")
    cert = conclude(radii, s, raise_on_failure=raise_on_failure, channels=channels,
                    extra_notes=notes, what=what)
    cert.tolerance_hz = tol if hi_hz > lo_hz else None
    return cert

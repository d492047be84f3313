"""The runner's stability report of a scenario's loop, the zone check and the loop's responses.

Every loop gets a report of the loop *as implemented* (:mod:`amblab.analysis.implemented`:
the engine's one-step matrices at frozen speeds, with computation delays, converters,
measurement path and every plug-in), whatever its stabilizer (built-in or a user's
controller): it lands in ``meta["stability"]`` and ``summary.json``. ``[checks] max_zone =
"B"`` refuses, before anything is simulated, a loop whose ISO 14839-3 zone (plug-ins on,
worst axis at the worst speed of the run's grid) is worse
(:class:`amblab.errors.UnstableDesignError`); without it a zone C or D loop is run, with a
:class:`StabilityWarning` and ``meta["warnings"]``.

The frequency responses the figures draw (``Results.loop``) come from the same model
(:func:`amblab.analysis.implemented.loop_responses`): per axis ``L``, ``S``, ``T`` of the
loop as implemented with the plug-ins off and (``S_plugins``, ``L_plugins``, ``T_plugins``)
on, at the frozen speed ``speed_hz`` (the grid speed nearest the run's mean), and the
stabilizer's diagonal ``C`` (its own response, not a verdict).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence

import control
import numpy as np

from ..analysis.implemented import LoopReport
from ..analysis.implemented import loop_report as implemented_report
from ..analysis.implemented import loop_responses as implemented_responses
from ..analysis.modes import N_SPEEDS, ModesTable, closed_loop_modes
from ..analysis.stability import ZONES, controller_diagonal
from ..errors import StabilityWarning, UnstableDesignError
from ..plants.base import Plant
from ..sim import Program

__all__ = ["StabilityWarning", "loop_report", "check_zone", "zone_warning", "loop_responses",
           "loop_responses_source", "MAX_ZONE_CHOICES", "report_speeds", "loop_channels",
           "loop_modes"]

MAX_ZONE_CHOICES = ZONES
_N_FREQ = 900           # log-spaced points of the stored responses


def report_speeds(speed_hz: np.ndarray, varies: bool) -> list[float]:
    """Speeds [Hz] of a stabilizer's own report: the mean speed, or slowest, mean, fastest."""
    lo, hi, mean = (float(np.min(speed_hz)), float(np.max(speed_hz)),
                    float(np.mean(speed_hz)))
    if not varies or hi <= lo:
        return [mean]
    return sorted({lo, mean, hi})


def loop_channels(plant: Plant) -> tuple[str, list[str]]:
    """Where the loops are broken: ``("outputs", outputs)`` for a square plant, else
    ``("inputs", control inputs)``."""
    if len(plant.outputs) == len(plant.inputs):
        return "outputs", list(plant.outputs)
    return "inputs", list(plant.inputs)


def loop_report(program: Program, plant: Plant, speeds_hz: Sequence[float],
                plugins: bool, peak_only: bool = False) -> LoopReport:
    """The stability report of a built loop as implemented over the run's speed grid [Hz]
    (``peak_only``: its verdicts only, :func:`amblab.analysis.implemented.loop_report`)."""
    side, axes = loop_channels(plant)
    return implemented_report(program, axes, speeds_hz, plugins=plugins, channels=side,
                              peak_only=peak_only)


def check_zone(report: LoopReport, max_zone: str | None, run_label: str) -> None:
    """Refuse a loop worse than ``max_zone`` (before simulation).

    Raises
    ------
    UnstableDesignError
        Naming the axis, the speed, the peak |S| and its frequency.
    """
    if max_zone is None:
        return
    if ZONES.index(report.zone) > ZONES.index(max_zone):
        w = report.worst
        m = w.margins
        why = "the MIMO closed loop is unstable" if not all(report.stable) else (
            f"axis {w.axis} at {w.speed_hz:g} Hz has peak |S| = {m.peak_sensitivity:.3g} "
            f"({20 * math.log10(m.peak_sensitivity):.1f} dB) at "
            f"{m.peak_sensitivity_freq_hz:.4g} Hz in the loop as implemented"
            + (" with its plug-ins" if report.with_plugins is not None else ""))
        raise UnstableDesignError(
            f"run '{run_label}': the loop is in ISO 14839-3 zone {report.zone}, worse than "
            f"[checks] max_zone = \"{max_zone}\": {why}")


def zone_warning(report: LoopReport, run_label: str, stacklevel: int = 3) -> str | None:
    """The warning of a zone C/D loop (also issued as a :class:`StabilityWarning` with
    ``stacklevel``: the default names the caller of this function's caller), or None."""
    if report.zone not in ("C", "D"):
        return None
    w = report.worst
    m = w.margins
    what = {"C": "restricted operation", "D": "damage may occur"}[report.zone]
    msg = (f"run '{run_label}': ISO 14839-3 zone {report.zone} ({what}): axis {w.axis} peak "
           f"|S| = {m.peak_sensitivity:.3g} at {m.peak_sensitivity_freq_hz:.4g} Hz"
           f" ({w.speed_hz:g} Hz rotor speed)"
           + ("" if m.stable and all(report.stable) else ", closed loop unstable")
           + "; set [checks] max_zone to refuse such loops")
    warnings.warn(msg, StabilityWarning, stacklevel=stacklevel)
    return msg


def _freq_grid(dt: float, speed_hz: np.ndarray, orders: list[float]) -> np.ndarray:
    f_nyq = 0.5 / dt
    f = np.geomspace(f_nyq * 1e-4, f_nyq, _N_FREQ)
    sp = float(np.mean(np.abs(speed_hz)))
    if sp > 0:  # resolve the plug-ins' notches at the harmonics of the mean speed
        h = np.array([o * sp for o in orders if o * sp < f_nyq])
        if h.size:
            f = np.concatenate([f, (h[:, None] * (1 + np.linspace(-0.02, 0.02, 41))).ravel()])
    f = np.unique(f)
    return f[(f > 0) & (f <= f_nyq)]


def loop_responses(plant: Plant, controller: control.StateSpace, program: Program,
                   speed_hz: float, orders: list[float], channels: str = "outputs",
                   plugins: bool = False, harmonics_hz: float | None = None) -> dict:
    """The frequency responses stored in ``Results.loop`` (see the module docstring).

    Parameters
    ----------
    plant : Plant
    controller : control.StateSpace
        Discrete stabilizer ``C1`` (at the mean speed if scheduled): its diagonal ``C``.
    program : Program
        The loop as built: ``L``, ``S``, ``T`` (plug-ins off) and ``S_plugins`` ... (on).
    speed_hz : float
        The frozen speed of the responses [Hz] (``"speed_hz"``).
    orders : list of float
        Harmonic orders: the grid is refined around them at ``harmonics_hz``.
    channels : str
        ``"outputs"`` or ``"inputs"`` (:func:`loop_channels`).
    plugins : bool
        The loop has plug-ins: also the responses with them on.
    harmonics_hz : float, optional
        The speed whose harmonics the grid resolves [Hz] (default ``speed_hz``).
    """
    sp = float(speed_hz)
    f = _freq_grid(float(program.dt), np.array([sp if harmonics_hz is None else harmonics_hz]),
                   orders)
    c = controller_diagonal(controller, f)
    axes = list(plant.outputs if channels == "outputs" else plant.inputs)
    out = {"f_hz": f, "axes": axes, "channels": channels,
           **implemented_responses(program, sp, f, plugins=plugins, channels=channels),
           "C": c[:len(plant.outputs)], "controller_axes": list(plant.outputs[:c.shape[0]])}
    return out


def loop_responses_source(loop, orders: list[float]) -> Callable[[], dict]:
    """A callable computing :func:`loop_responses` of a built loop later (for the figures).

    It keeps the program, plant and controller, not the loop's exogenous arrays. The frozen
    speed is the speed of the report's worst axis (so the figures draw the peak the report
    gives), else the run's mean speed.
    """
    plant, ctrl, prog = loop.plant, loop.controller, loop.program
    st = loop.speed_stats if loop.speed_hz is None else None  # a long run: no speed array
    speed = (np.array([st.min, st.mean, st.max]) if st is not None else
             np.array([np.min(loop.speed_hz), np.mean(loop.speed_hz), np.max(loop.speed_hz)]))
    rep = loop.stability
    channels = rep.channels if rep is not None else loop_channels(plant)[0]
    frozen = float(rep.worst.speed_hz) if rep is not None else float(speed[1])
    plugins = bool(loop.plugin_on_s)
    orders = list(orders)

    def source() -> dict:
        data = loop_responses(plant, ctrl, prog, frozen, orders, channels, plugins)
        data["speed_range_hz"] = [float(speed[0]), float(speed[2])]
        data["speed_note"] = ("the worst axis's speed of the stability report"
                              if rep is not None else "the run's mean speed")
        return data

    return source


def loop_modes(loop, speeds_hz: Sequence[float], orders: Sequence[float]) -> ModesTable | None:
    """The closed-loop modes over the run's speed range (:mod:`amblab.analysis.modes`), on
    :data:`~amblab.analysis.modes.N_SPEEDS` speeds from its slowest to its fastest (the
    certification's 9 among them); None for a run at one speed (no Campbell diagram).

    Parameters
    ----------
    loop : Loop
        The built loop (its program and plant).
    speeds_hz : sequence of float
        The run's speed grid [Hz].
    orders : sequence of float
        The analysed orders (``[analysis] orders``): the critical speeds' order lines.
    """
    lo, hi = float(min(speeds_hz)), float(max(speeds_hz))
    if not hi > lo:
        return None
    return closed_loop_modes(loop, np.linspace(lo, hi, N_SPEEDS),
                             orders=[float(o) for o in orders if float(o) > 0] or [1.0])

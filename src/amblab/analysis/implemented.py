"""The loop as implemented, analysed once: every stability verdict of a scenario's loop.

One linear model of the loop at a frozen speed, read off the engine
(:func:`amblab.sim.frozen.frozen_sensitivity`): the plant with its amplifiers, the sampled
stabilizer, every plug-in as it is at that speed (resonators, notches, GNF, repetitive
memories, gates), computation and converter delays, quantizers and other nonlinear blocks
by their linear stand-ins (unit gain), the measurement path. Its MIMO sensitivity ``S``
goes to :func:`amblab.analysis.stability.sensitivity_report`: per axis (loop broken at that
axis, the others closed) ``L_i = 1/S_ii - 1``, gain margins lower and upper, phase margin,
peak ``|S|`` and ``|T|`` with their frequencies, the ISO 14839-3 zone; the peak of
``sigma_max(S)`` and the loop's stability. Twice: with every plug-in off (gates before any
switch-on) and on.

:func:`loop_report` is the one source of ``meta["stability"]``, ``[checks] max_zone``, the
CLI table, the sweep's ``peak_s`` / ``zone`` columns and the shoot-out's peak ``|S|``;
:func:`loop_responses` of the figures' data (``sensitivity.png``, ``nyquist.png``).

Speeds: the caller passes the run's speed grid (the certification's 9 speeds over the
profile's range). A loop whose one-step matrix is the same at the slowest, middle and
fastest speed (exactly, off the kernel) does not depend on speed: it is evaluated once, at
the middle speed, and the report says it covers the range. The verdict is the worst axis at
the worst speed.

Angle-triggered blocks (``angle_lti``, ``angle_rc``: plug-ins firing on rotor-angle events)
make the loop periodic at a frozen speed, not time-invariant: it has no single transfer
function ``S(z)``. What is reported for such a loop is the loop with those plug-ins off
(the stabilizer, delays and the other blocks as implemented), stated in ``note``; their
stability with the plug-ins on is the certificate's (the monodromy over the event pattern,
:mod:`amblab.sim.certify`), not a sensitivity. A lifted frequency response over a revolution
is not built.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..sim.blocks import BLOCKS
from ..sim.frozen import frozen_sensitivity, tick_maps
from ..sim.program import Program
from .iso import ISO_ZONE_BOUNDARIES
from .stability import (
    AxisStability,
    StabilityReport,
    sensitivity_frequency_data,
    sensitivity_report,
)

__all__ = ["GATES_OFF_S", "GATES_ON_S", "LoopReport", "loop_report", "loop_responses",
           "has_angle_blocks", "depends_on_speed"]

GATES_OFF_S = -1.0   # a time before every switch-on: every plug-in off [s]
GATES_ON_S = 1e9     # a time after every switch-on: every plug-in on [s]


def has_angle_blocks(prog: Program) -> bool:
    """True if a block of the loop fires on rotor-angle events (periodic at a frozen speed)."""
    return any(BLOCKS[pc.kind].angle_driven for pc in prog.pieces)


def depends_on_speed(prog: Program, speeds_hz: Sequence[float], t_s: float) -> bool:
    """True if the one-step matrix differs between the slowest, middle and fastest speed."""
    sp = sorted(float(s) for s in speeds_hz)
    if len(sp) < 2 or sp[0] == sp[-1]:
        return False
    ref = tick_maps(prog, sp[len(sp) // 2], t_s)
    for s in (sp[0], sp[-1]):
        other = tick_maps(prog, s, t_s)
        if any(not np.array_equal(a, b) for a, b in zip(ref, other, strict=True)):
            return True
    return False


def _middle(speeds_hz: Sequence[float]) -> float:
    sp = sorted(float(s) for s in speeds_hz)
    return sp[len(sp) // 2]


@dataclass
class LoopReport:
    """The stability report of a loop as implemented, plug-ins off and on.

    Attributes
    ----------
    without_plugins : StabilityReport or None
        Every plug-in gated off (the stabilizer, delays, converters, measurement path); None
        in a report of the verdicts only (``peak_only``) of a loop whose verdicts are those
        with its plug-ins on.
    with_plugins : StabilityReport or None
        Every plug-in on; None when the loop has none, or angle-triggered ones (``note``).
    has_plugins : bool
        The loop has plug-ins.
    speed_range_hz : tuple of float
        The run's slowest and fastest speed [Hz] the report covers.
    speed_dependent : dict
        ``{"off": bool, "on": bool}``: the loop changes with speed (evaluated on the whole
        grid), or not (once, at the middle speed); None for a report not computed.
    note : str or None
        What is reported when not every plug-in could be (angle-triggered blocks).
    """

    without_plugins: StabilityReport | None
    with_plugins: StabilityReport | None
    has_plugins: bool
    speed_range_hz: tuple[float, float]
    speed_dependent: dict
    note: str | None = None

    @property
    def verdict(self) -> StabilityReport:
        """The report the verdicts are taken from: plug-ins on where reported, else off."""
        return self.with_plugins if self.with_plugins is not None else self.without_plugins

    @property
    def zone(self) -> str:
        """ISO 14839-3 zone of the loop as it runs (worst axis and speed; D if unstable)."""
        return self.verdict.zone

    @property
    def worst(self) -> AxisStability:
        """The worst axis at its worst speed."""
        return self.verdict.worst

    @property
    def stable(self) -> list[bool]:
        """Stability of the whole loop at each speed evaluated."""
        return self.verdict.stable

    @property
    def channels(self) -> str:
        """``"outputs"`` or ``"inputs"``: where the loops are broken."""
        return self.verdict.channels

    @property
    def axes(self) -> list[str]:
        """Channel names."""
        return self.verdict.axes

    def worst_per_axis(self) -> dict[str, AxisStability]:
        """Each axis at its worst speed (zone, then peak ``|S|``)."""
        out = {}
        rep = self.verdict
        for i, ax in enumerate(rep.axes):
            rows = [row[i] for row in rep.per_speed]
            out[ax] = max(rows, key=lambda a: (("A", "B", "C", "D").index(a.margins.iso_zone),
                                               a.margins.peak_sensitivity))
        return out

    def as_dict(self) -> dict:
        """JSON-like ``meta["stability"]``: the verdict report's numbers (per axis at its
        worst speed) with ``"loop"``, ``"plugins"``, ``"speed_range_hz"``,
        ``"speed_dependent"``, ``"note"`` and, with plug-ins, ``"without_plugins"``."""
        out = self.verdict.as_dict()
        out["loop"] = "as implemented"
        out["plugins"] = ("none" if not self.has_plugins else
                          "on" if self.with_plugins is not None else "off (see note)")
        out["speed_range_hz"] = [float(v) for v in self.speed_range_hz]
        out["speed_dependent"] = dict(self.speed_dependent)
        if not self.verdict.complete:  # a sweep point's report: margins not computed (NaN)
            out["complete"] = False
        if self.note:
            out["note"] = self.note
        if self.with_plugins is not None and self.without_plugins is not None:
            off = self.without_plugins.as_dict()
            out["without_plugins"] = {k: off[k] for k in ("zone", "axes", "worst", "mimo",
                                                          "speeds_hz")}
        return out


def _report(prog: Program, axes: Sequence[str], speeds_hz: Sequence[float], t_s: float,
            channels: str, boundaries, peak_only: bool = False
            ) -> tuple[StabilityReport, bool]:
    varies = depends_on_speed(prog, speeds_hz, t_s)
    speeds = sorted({float(s) for s in speeds_hz}) if varies else [_middle(speeds_hz)]
    rep = sensitivity_report(lambda sp: frozen_sensitivity(prog, sp, t_s, channels=channels),
                             axes, speeds, channels, boundaries=boundaries,
                             peak_only=peak_only)
    return rep, varies


def loop_report(prog: Program, axes: Sequence[str], speeds_hz: Sequence[float], *,
                plugins: bool, channels: str = "outputs",
                boundaries: Sequence[float] = ISO_ZONE_BOUNDARIES,
                peak_only: bool = False) -> LoopReport:
    """The stability report of a loop as implemented (see the module docstring).

    Parameters
    ----------
    prog : Program
        The loop as built (:func:`amblab.runner.build_loop`).
    axes : sequence of str
        Channel names (the measured outputs, or the control inputs with
        ``channels = "inputs"``).
    speeds_hz : sequence of float
        The run's speed grid [Hz].
    plugins : bool
        The loop has plug-ins (gated blocks): report it with them off and on.
    channels : str
        ``"outputs"`` (broken at the measurements) or ``"inputs"`` (at the plant's control
        inputs: a non-square plant).
    boundaries : sequence of 3 float
        ISO 14839-3 zone boundaries on peak ``|S|`` [-].
    peak_only : bool
        The verdicts only (a sweep point's ``peak_s`` / ``zone`` columns, ``[checks]
        max_zone``): :func:`amblab.analysis.stability.sensitivity_report`'s ``peak_only``,
        and of a loop with plug-ins (not angle-triggered) only the loop with them on, whose
        report the verdicts are taken from (``without_plugins`` None).

    Returns
    -------
    LoopReport
    """
    speeds = [float(s) for s in speeds_hz]
    angle = plugins and has_angle_blocks(prog)
    off, var_off = None, None
    if not (peak_only and plugins and not angle):  # verdicts only: those of the plug-ins on
        off, var_off = _report(prog, axes, speeds, GATES_OFF_S, channels, boundaries,
                               peak_only)
    on, var_on, note = None, var_off, None
    if angle:
        note = ("angle-triggered plug-ins: the loop is periodic at a frozen speed (no single "
                "S(z)); reported with the plug-ins off, their stability is the certificate's "
                "monodromy over the event pattern")
    elif plugins:
        on, var_on = _report(prog, axes, speeds, GATES_ON_S, channels, boundaries, peak_only)
    rng = (min(speeds), max(speeds)) if speeds else (float("nan"), float("nan"))
    return LoopReport(off, on, bool(plugins), rng, {"off": var_off, "on": var_on}, note)


def loop_responses(prog: Program, speed_hz: float, f_hz: np.ndarray, *, plugins: bool,
                   channels: str = "outputs") -> dict:
    """Frequency responses of the loop as implemented at one frozen speed (the figures).

    Parameters
    ----------
    prog : Program
    speed_hz : float
        The frozen speed [Hz] (stored as ``"speed_hz"``).
    f_hz : ndarray
        Frequencies [Hz], up to the Nyquist frequency.
    plugins : bool
        Also the loop with the plug-ins on (``"S_plugins"``, ``"L_plugins"``,
        ``"T_plugins"``); angle-triggered ones: ``"S_plugins_note"`` instead.
    channels : str
        ``"outputs"`` or ``"inputs"``.

    Returns
    -------
    dict
        ``"speed_hz"``, ``"L"``, ``"S"``, ``"T"`` (axes, nf) and ``"sigma_s"`` (nf,) of the
        loop with its plug-ins off, and the same with them on.
    """
    f = np.asarray(f_hz, float)
    out = {"speed_hz": float(speed_hz),
           **sensitivity_frequency_data(
               frozen_sensitivity(prog, speed_hz, GATES_OFF_S, channels=channels), f)}
    if plugins and has_angle_blocks(prog):
        out["S_plugins_note"] = ("angle-triggered plug-ins: no frequency response of the "
                                 "periodic loop")
    elif plugins:
        on = sensitivity_frequency_data(
            frozen_sensitivity(prog, speed_hz, GATES_ON_S, channels=channels), f)
        out.update({"S_plugins": on["S"], "L_plugins": on["L"], "T_plugins": on["T"],
                    "sigma_s_plugins": on["sigma_s"]})
    return out

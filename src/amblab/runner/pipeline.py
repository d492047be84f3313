"""Scenario -> loop -> simulation -> :class:`~amblab.results.Results` (``amblab.run``).

The loop every scenario builds (signals in brackets, all vectors over the plant's axes)::

    [d_in] ----------------------------+
                                       v
    [e_c] -> C1 -> [u_c] -(+ control plug-ins)-> [u] -> plant P([u, d_in]) -> [y_p] ...
      ^                                   ... [y_p] -(+ d_out)-> [y] -(+ d_sens)-> [ym]
      |                                                                              |
      +---- [e] + sum of plug-in outputs [w_i] (each gated on at its on_s) <-- [e] = -ym

(a plant with performance outputs, e.g. transmitted force, also writes them as ``[z]``, and
their estimates from the measured outputs ``[ym]``, if it has them, as ``[z_est]``)

* ``d_out``: unbalance displacement runout (the rotor really moves: part of ``y``);
* ``d_sens``: sensor-runout harmonics and sensor noise (seen by the sensor only);
* ``d_in``: unbalance force and input (amplifier) noise, through the plant's disturbance
  inputs.

A plug-in's output is added to the error at the input of C1 (``u = C1(e + w)``, Kang & Tsao
(2016) Fig. 5: the system a plug-in sees is ``G = P C1 / (1 + P C1)``), or with
``inject = "control"`` to the control after C1 (feed-forward).

A scenario with ``[[variant]]`` tables runs the base scenario and each variant (every loop is
built and certified before any is simulated); the variants' results hang off the base's
:attr:`Results.variants` and ``tables["comparison"]`` sets them side by side.
"""

from __future__ import annotations

import copy
import inspect
import math
import time
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field, replace

import control
import numpy as np

from .._version import __version__
from ..analysis.convergence import harmonic_convergence_table
from ..analysis.implemented import LoopReport
from ..analysis.metrics import convergence_time
from ..analysis.modes import ModesTable
from ..analysis.tables import compute_across_runs, compute_tables, load_tables, table_names
from ..analysis.variants import comparison_table
from ..design.cache import DESIGN_CACHE, design_key, speed_signature
from ..design.model import DesignTables, design_models, design_table, plant_from_table
from ..design.user_systems import controller_table
from ..errors import ScenarioError
from ..plants.base import Plant
from ..plugins import PLUGINS, PluginContext, PluginOutputs, plugin_table
from ..results import Results, Window
from ..results.stopped import stopped_results
from ..scenario import Scenario, load_scenario, scenario_from_dict
from ..scenario.limits import add_actuator, add_adc, add_checks
from ..scenario.measurement import sensor_gains
from ..sim import LoopBuilder, Program
from ..sim.c_engine import prepare_libraries
from ..sim.certify import MAX_PERIOD_TICKS, Certificate, linearized
from ..sim.certify_grid import certify_range
from ..sim.rate_check import check_speed_rate, segment_spans
from ..sim.simulate import engine_for
from ..stabilizers.cross_feedback import report_speeds
from ..stabilizers.from_table import STABILIZERS, stabilizer_table
from .contact import (
    FAULT_GATE,
    ContactPlan,
    add_contact_plant,
    add_sensor_faults,
    contact_plan,
    controller_off_s,
    healthy_program,
)
from .cost import RunCost, check_temp_space, estimate_cost
from .guards import check_stabilized, design_errors
from .inputs import InputSpec, RunInputs, SpeedStats
from .loop_checks import check_zone, loop_modes, loop_report, loop_responses_source, zone_warning
from .record import RecordPlan, record_run, use_stream
from .unbalance import unbalance_table

__all__ = ["run", "build_loop", "Loop", "resolve_plant", "PLUGINS"]

def resolve_plant(table) -> Plant:
    """The plant named by a scenario's ``[plant]`` table (with its ``gain_scale`` /
    ``pole_scale``, :mod:`amblab.design.model`).

    From Python, ``Scenario.plant`` may also be a :class:`~amblab.plants.Plant`, a continuous
    python-control system or a callable ``speed_hz -> system``
    (:func:`amblab.design.user_systems.as_plant`).
    """
    return plant_from_table(table, "plant")  # [[plant.plane]], rotor_mass_kg: any preset


@dataclass
class Loop:
    """A scenario's loop, built and ready to simulate.

    Attributes
    ----------
    program : Program
    plant : Plant
    stabilizer : object
        What the stabilizer design returned (e.g. a list of per-axis designs).
    controller : control.StateSpace
        Discrete stabilizer ``C1`` from ``e_c`` to ``u`` (for a speed-scheduled stabilizer,
        its value at the mean speed of the run).
    exo : dict
        Exogenous signal arrays.
    speed_hz, theta_rad : ndarray
        True rotor speed [Hz] and angle [rad] at the ticks.
    plugin_on_s : list of float
        Switch-on times of the plug-ins [s].
    plugin_reports : list of dict
        Each plug-in's design report (``PluginContext.reports``).
    speed_meas_hz, theta_meas_rad : ndarray or None
        Measured speed [Hz] and angle [rad] (``[measurement]``; None: the true ones).
    design_plant : Plant or None
        The model the stabilizer and plug-ins were designed on (:mod:`amblab.design.model`).
    """

    program: Program
    plant: Plant
    stabilizer: object
    controller: control.StateSpace
    exo: dict
    speed_hz: np.ndarray
    theta_rad: np.ndarray
    plugin_on_s: list[float] = field(default_factory=list)
    plugin_reports: list[dict] = field(default_factory=list)
    speed_meas_hz: np.ndarray | None = None
    theta_meas_rad: np.ndarray | None = None
    design_plant: Plant | None = None
    stability: LoopReport | None = None
    modes: ModesTable | None = None  # closed-loop modes over the speed range (analysis/modes)
    warnings: list[str] = field(default_factory=list)
    speed_segments: list[tuple[float, float]] | None = None  # a piecewise profile's spans
    limits: dict = field(default_factory=dict)  # the physical limits in the loop (limits.py)
    inputs: RunInputs | None = None
    speed_stats: SpeedStats | None = None
    contact: ContactPlan | None = None  # touchdown = "contact": the nonlinear rotor
    healthy: Program | None = None  # the loop before its [[event]] faults (certified)
    signal_channels: dict = field(default_factory=dict)  # name -> (channels, units)
    #: what ``amblab.run`` computes after the simulation (:func:`_deferred_reports`): the
    #: stability report and the modes, so that the first tick does not wait for them
    deferred: tuple[bool, bool] = (False, False)

    def analysed(self) -> Loop:
        """The loop the certificate and the stability report read: before the faults."""
        return self if self.healthy is None else replace(self, program=self.healthy)


def _speed_grid(speed: np.ndarray | SpeedStats) -> list[float]:
    """9 speeds [Hz] over the run's range (one if the speed is constant)."""
    if isinstance(speed, SpeedStats):
        lo, hi = speed.min, speed.max
    else:
        lo, hi = float(np.min(speed)), float(np.max(speed))
    return list(np.linspace(lo, hi, 9)) if hi > lo else [lo]


@dataclass(frozen=True)
class _Design:
    """The stabilizer designed on the design model (what the plug-ins' designs read).

    Attributes
    ----------
    plant : Plant
        The simulated plant.
    model : Plant
        The design model (:mod:`amblab.design.model`; ``plant`` itself without
        ``[design_plant]``).
    model_key : str
        The design model's cache key (:func:`amblab.design.cache.design_key`).
    design : object
        What the stabilizer design returned.
    c1 : control.StateSpace or callable
        The discrete stabilizer, or ``speed_hz -> StateSpace`` for a speed-scheduled one.
    stab_key : str
        The stabilizer design's cache key.
    """

    plant: Plant
    model: Plant
    model_key: str
    design: object
    c1: object
    stab_key: str


def _design_stabilizer(plant_table, design_plant: Mapping | None, stabilizer: Mapping,
                       dt_s: float) -> _Design:
    """The plant, the design model and the stabilizer designed on it (cached)."""
    plant = resolve_plant(plant_table)
    source, dfield = design_table(plant_table, design_plant)
    model = plant if source == plant_table else plant_from_table(source, dfield)
    model_key = design_key("design model", source)
    # checked at load: the same check, for a table set on a loaded Scenario from Python
    stype = stabilizer_table(stabilizer)
    with design_errors("stabilizer", stabilizer):
        design, c1, stab_key = DESIGN_CACHE.stabilizer(STABILIZERS[stype], stabilizer,
                                                       model, model_key, dt_s)
    return _Design(plant, model, model_key, design, c1, stab_key)


@dataclass
class _Ticks:
    """The run's inputs as the loop's build reads them: the whole-run arrays of a run held in
    memory, or (``stream``) the speed statistics and, for the plug-ins' designs, the speed."""

    speed: np.ndarray | None  # [Hz]; None: a streamed run without plug-ins
    theta: np.ndarray | None  # [rad]
    speed_m: np.ndarray | None  # measured [Hz]
    theta_m: np.ndarray | None  # measured [rad]
    exo: dict | None
    stats: SpeedStats | None  # a streamed run's statistics

    def grid(self) -> list[float]:
        """9 speeds [Hz] over the run's range (:func:`_speed_grid`)."""
        return _speed_grid(self.stats or self.speed)

    def mean_hz(self) -> float:
        """The run's mean speed [Hz]."""
        return self.stats.mean if self.stats else float(np.mean(self.speed))

    def signature(self) -> tuple[float, ...]:
        """The speed statistics a design reads (:func:`amblab.design.cache.speed_signature`)."""
        return self.stats.signature() if self.stats else speed_signature(self.speed)


def _ticks(src: RunInputs, n_steps: int, stream: bool, has_plugins: bool) -> _Ticks:
    """The run's inputs for the build (:class:`_Ticks`)."""
    if stream:  # a long run: statistics by chunk, the arrays made as the run goes
        stats = src.speed_stats()
        # the plug-ins' designs read the speed profile (8 bytes per tick), made by blocks
        speed = (np.concatenate([s for _, s in src.speed_blocks()]) if has_plugins
                 else None)
        return _Ticks(speed, None, None, None, None, stats)
    c = src.chunk(0, n_steps)
    return _Ticks(c.speed_hz, c.theta_rad, c.speed_meas_hz, c.theta_meas_rad, dict(c.exo),
                  None)


def _plant_part(dt_s: float, plant: Plant, limits, measurement, ticks: _Ticks,
                plant_grid_hz: list[float] | None = None,
                plan: ContactPlan | None = None, events: list = ()) -> LoopBuilder:
    """A builder holding the plant side of the loop: ``u`` (actuator) -> P -> ``y`` -> ``ym``
    (sensor) -> ``e`` (ADC); ``ticks.exo`` loses ``d_in`` when the plant has no such input;
    a speed-dependent plant tabulated at ``plant_grid_hz`` (default the run's grid).
    ``plan``: the nonlinear rotor in place of P (``touchdown = "contact"``,
    :mod:`amblab.runner.contact`); ``events``: the ``[[event]]`` faults' gates."""
    gains = sensor_gains(measurement, plant.outputs)
    p = len(plant.outputs)
    b = LoopBuilder(dt_s)
    b.signal("d_out", p)
    b.signal("d_sens", p)
    inputs = [add_actuator(b, limits, "u", plant)]  # u, or u_amp after DAC/amplifier
    off_s = controller_off_s(events)
    if plan is None and math.isfinite(off_s):  # [[event]] controller_off: the input gated
        b.gate("u_on", inputs[0], t_on_s=0.0, t_off_s=off_s)
        b.specs[-1].name = FAULT_GATE + "u_on"
        inputs[0] = "u_on"
    if plan is None and plant.n_disturbance:
        b.signal("d_in", plant.n_disturbance)
        inputs.append("d_in")
    elif plan is None and ticks.exo is not None:
        ticks.exo.pop("d_in")
    grid = ((sorted(float(v) for v in plant_grid_hz) if plant_grid_hz is not None else
             ticks.grid()) if plant.speed_dependent else None)
    if plan is not None:
        first = ticks.stats.first if ticks.stats else float(ticks.speed[0])
        add_contact_plant(b, plan, inputs[0], events, first)
    elif plant.performance:
        q = len(plant.performance)
        b.plant("P", plant, u=inputs, y="y_all", speed_grid_hz=grid)
        b.sum("y_p", [(f"y_all[0:{p}]", 1.0)])
        b.sum("z", [(f"y_all[{p}:{p + q}]", 1.0)])
    else:
        b.plant("P", plant, u=inputs, y="y_p", speed_grid_hz=grid)
    b.sum("y", [("y_p", 1.0), ("d_out", 1.0)])
    lost = any(e.type == "sensor_lost" for e in events)
    ym0 = "ym_sensed" if lost else "ym"  # [[event]] sensor_lost: gated after the sensors
    if gains is None:
        b.sum(ym0, [("y", 1.0), ("d_sens", 1.0)])
    else:  # [measurement] sensor_gain: ym = g y + d_sens
        b.gain("sensor_gain", np.diag(gains), u="y", y="y_s")
        b.sum(ym0, [("y_s", 1.0), ("d_sens", 1.0)])
    if lost:
        add_sensor_faults(b, events, plant, ym0, "ym")
    if plant.estimates:  # performance estimated from the measured outputs (signal z_est)
        b.gain("Z_est", plant.estimate_matrix, u="ym", y="z_est")
    b.sum("e", [(add_adc(b, limits, "ym", plant), -1.0)])  # ym, or ym_adc
    return b


@dataclass
class _Plugins:
    """What the plug-ins added to the loop."""

    terms: dict[str, list[tuple[str, float]]]  # the sums at "error" and at "control"
    on_times: list[float] = field(default_factory=list)  # [s]
    reports: list[dict] = field(default_factory=list)


def _add_plugins(b: LoopBuilder, tables: list[dict], d: _Design, c1, c1_at, ticks: _Ticks,
                 dt_s: float, duration_s: float) -> _Plugins:
    """Design each plug-in (cached) on the stabilized loop and add it, gated at its on_s."""
    out = _Plugins({"error": [("e", 1.0)], "control": [("u_c", 1.0)]})
    keys = []
    earlier: list[PluginOutputs] = []  # what each plug-in declares for the later ones
    sig = ticks.signature()
    for i, table in enumerate(tables):
        fld = f"plugin[{i}]"
        spec = plugin_table(table, fld, duration_s)  # checked at load: the same check
        ptype, on, inject, label, own = spec.type, spec.on_s, spec.inject, spec.name, spec.own
        ctx = PluginContext(plant=d.model, controller=c1,
                            controller_at=c1_at or (lambda _s, c=c1: c), stabilizer=d.design,
                            dt_s=dt_s, index=i, speed_hz=ticks.speed, duration_s=duration_s,
                            inject=inject, on_s=float(on), earlier=tuple(earlier))
        with design_errors(fld, own):
            raw, key = DESIGN_CACHE.plugin(PLUGINS[ptype], b, own, fld, ctx,
                                           (float(on), inject, i, d.model_key, d.stab_key,
                                            dt_s, duration_s, sig, tuple(keys)))
        keys.append(key)
        signals = getattr(PLUGINS[ptype], "signals", {})
        earlier.append(PluginOutputs(ptype, float(on),
                                     {k: v.format(index=i) for k, v in signals.items()}))
        b.gate(f"w{i}", raw, t_on_s=float(on))
        out.terms[inject].append((f"w{i}", 1.0))
        out.on_times.append(float(on))
        out.reports.append({"type": ptype, "name": label, "on_s": float(on), "inject": inject,
                            **ctx.reports})
    return out


def _add_controller(b: LoopBuilder, c1, c1_at, terms: dict, delay_samples: int,
                    ticks: _Ticks) -> None:
    """``e_c`` -> C1 (scheduled over the run's speeds if ``c1_at``) -> ``u_c`` (+ control
    plug-ins) -> ``u`` (after the computation delay)."""
    b.sum("e_c", terms["error"])
    u_out = "u_k" if delay_samples else "u"
    c1_out = "u_c" if len(terms["control"]) > 1 else u_out
    if c1_at is None:
        b.lti("C1", c1, u="e_c", y=c1_out)
    else:
        sgrid = ticks.grid()
        b.scheduled_lti("C1", [c1_at(sp) for sp in sgrid], sgrid, u="e_c", y=c1_out)
    if c1_out == "u_c":
        b.sum(u_out, terms["control"])
    if delay_samples:  # the command computed at t_k is applied later
        b.delay("u", u_out, delay_samples)


def _stability_report(loop: Loop, stabilizer: Mapping, grid_hz: list[float],
                      peak_only: bool = False) -> LoopReport:
    """The loop as implemented (delays, converters, plug-ins) on the run's speed grid,
    before anything is simulated (cached; ``peak_only``: the verdicts only)."""
    plant = loop.plant
    with design_errors("stabilizer", stabilizer):  # e.g. gains that overflow the loop
        prog = loop.analysed().program  # one report per lowered loop (variants of noise)
        has_plugins = bool(loop.plugin_on_s)
        extra = ("verdicts",) if peak_only else ()  # the whole report's key unchanged
        return DESIGN_CACHE.report(
            lambda: loop_report(prog, plant, grid_hz, has_plugins, peak_only),
            dict(prog.arrays), float(prog.dt), grid_hz, has_plugins,
            list(plant.outputs), list(plant.inputs), *extra)


def build_loop(scn: Scenario, *, stability_report: bool | str = True, stream: bool = False,
               plant_grid_hz: list[float] | None = None, modes: bool | None = None) -> Loop:
    """Build the loop of a scenario (plant, stabilizer, plug-ins, disturbances).

    The stabilizer and the plug-ins are designed on the design model and taken from
    :data:`amblab.design.cache.DESIGN_CACHE` when the same design was made before.
    The stability report is of the loop as implemented, computed on the built program before
    anything is simulated (:func:`amblab.runner.loop_checks.loop_report`);
    ``stability_report=False`` leaves it out (``Loop.stability`` None) unless ``[checks]
    max_zone`` needs it; ``"verdicts"`` computes only its verdicts (per axis peak ``|S|``,
    zone, stability: a sweep point's columns and ``max_zone``, the margins NaN).
    ``stream=True`` makes no whole-run input arrays (``Loop.exo``, ``speed_hz``, ... are
    None; ``Loop.inputs`` makes them by chunk: a long run,
    :mod:`amblab.scenario.recording`). ``plant_grid_hz``: the speeds [Hz] a speed-dependent
    plant is tabulated at (default: the run's 9-speed grid; the unbalance response over a
    wider speed range, :mod:`amblab.analysis.unbalance`). ``modes``: the closed-loop modes
    over speed (``Loop.modes``, a run whose speed changes; default: as
    ``stability_report``); a sweep's points leave them out (no column reads them).
    """
    d = _design_stabilizer(scn.plant, scn.design_plant, scn.stabilizer, scn.dt_s)
    plant = d.plant
    # touchdown = "contact": the nonlinear rotor in place of the plant (runner/contact.py)
    plan = contact_plan(scn, plant) if scn.limits.touchdown == "contact" else None
    spec = InputSpec.of(scn)
    src = (RunInputs(spec, plant) if plan is None else
           RunInputs(replace(spec, disturbances=plan.disturbances), plant, extra=plan.exo,
                     d_in=False))
    ticks = _ticks(src, scn.n_steps, stream, bool(scn.plugins))
    b = _plant_part(scn.dt_s, plant, scn.limits, scn.measurement, ticks, plant_grid_hz,
                    plan, scn.events)
    c1 = d.c1
    if callable(c1) and not isinstance(c1, control.LTI):
        c1_at = c1
        c1 = c1_at(ticks.mean_hz())
    else:
        c1_at = None
    mean_hz = ticks.mean_hz()
    check_stabilized(d.model.statespace(mean_hz), c1, scn.dt_s, mean_hz)  # what plug-ins see
    plugins = _add_plugins(b, scn.plugins, d, c1, c1_at, ticks, scn.dt_s, scn.duration_s)
    _add_controller(b, c1, c1_at, plugins.terms, scn.computation_delay_samples, ticks)
    used = add_checks(b, scn.limits, plant, scn.computation_delay_samples)
    loop = Loop(b.build(), plant, d.design, c1, ticks.exo, ticks.speed, ticks.theta,
                plugins.on_times, plugins.reports, ticks.speed_m, ticks.theta_m, d.model)
    loop.limits = used
    loop.healthy = healthy_program(b)  # the fault gates held on (None: no [[event]])
    if plan is not None:
        loop.contact, loop.signal_channels = plan, plan.channels()
        cb = plan.model.rotor.backup.clearance_m
        used["touchdown"] = {"mode": "contact", "clearance_m": {"A": cb, "B": cb}}
    if scn.events:
        used["events"] = [{k: v for k, v in vars(e).items() if v is not None}
                          for e in scn.events]
    if stability_report or scn.max_zone is not None:
        loop.stability = _stability_report(loop, scn.stabilizer, ticks.grid(),
                                           stability_report == "verdicts")
        check_zone(loop.stability, scn.max_zone, scn.label)
    if stability_report if modes is None else modes:  # Campbell / damping maps of the loop
        loop.modes = loop_modes(loop, ticks.grid(), scn.orders)
    loop.inputs, loop.speed_stats = src, ticks.stats
    loop.speed_segments = segment_spans(scn.speed)
    return loop


def _with_user_systems(runs: list[Scenario], plant, controller, method: str) -> list[Scenario]:
    """The runs with the user's plant and controller in place of the scenario's own."""
    base = runs[0]
    out = []
    for r in runs:
        r = copy.copy(r)
        own_plant = r is not base and r.raw.get("plant") != base.raw.get("plant")
        if plant is not None and not own_plant:
            r.plant = plant
        own_ctrl = r is not base and r.raw.get("stabilizer") != base.raw.get("stabilizer")
        if controller is not None and not own_ctrl:
            r.stabilizer = controller_table(controller, method)
        out.append(r)
    out[0].variants = out[1:]
    return out


def _certify_loop(loop: Loop, raise_on_failure: bool = True) -> Certificate:
    loop = loop.analysed()  # the loop before its [[event]] faults
    sp = loop.speed_hz if loop.speed_hz is not None else loop.speed_stats.points()
    lo, hi = float(np.min(sp)), float(np.max(sp))
    f_min = 0.0
    if loop.program.angle_driven:
        # the certificate of an angle-triggered loop runs one event period at each speed
        f_min = 1.0 / (MAX_PERIOD_TICKS * loop.program.dt)
        speeds = np.linspace(lo, hi, 5) if hi > lo else [lo]
        tiny = [float(s) for s in speeds if 0.0 < abs(s) < f_min]
        if tiny:
            raise ScenarioError("speed", tiny[0],
                                f"0 Hz or a speed of at least {f_min:.3g} Hz for a loop with "
                                f"angle-triggered blocks (certified over one revolution, at "
                                f"most {MAX_PERIOD_TICKS} ticks)")
    # the speeds the plant block P is tabulated at (build_loop's _plant_part: the same grid)
    grid = ([float(s) for s in _speed_grid(loop.speed_stats or loop.speed_hz)]
            if loop.plant.speed_dependent else None)
    t_on = max(loop.plugin_on_s, default=0.0)
    cert = certify_range(loop.program, lo, hi, t_on_s=t_on, raise_on_failure=raise_on_failure,
                         include=list(grid) if grid is not None else (), floor_hz=f_min,
                         channels={"e": list(loop.plant.outputs), "u": list(loop.plant.inputs)})
    if cert.stable:  # before the run: the profile's rate of change against the loop
        check_speed_rate(loop, cert, loop.speed_segments)
    return cert


def _as_scenario(scenario: Scenario | str | Mapping, plant, controller,
                 controller_method: str) -> Scenario:
    """The scenario to run, with the user's plant and controller in place (see :func:`run`)."""
    given = {}
    if plant is not None:
        given["plant"] = plant
    if controller is not None:
        given["controller"] = controller
    if isinstance(scenario, Scenario):
        scn = scenario
        if given:
            scn = _with_user_systems([scn, *scn.variants], plant, controller,
                                     controller_method)[0]
    elif isinstance(scenario, Mapping):
        d = {**scenario, **given}
        if controller is not None:
            d.pop("stabilizer", None)
        scn = scenario_from_dict(d)
    else:
        scn = load_scenario(scenario, overrides=given)
    if controller is not None and controller_method != "tustin":
        scn = _with_user_systems([scn, *scn.variants], None, controller, controller_method)[0]
    return scn


def _check_tables(runs: list[Scenario]) -> None:
    """Every run's ``[analysis] tables`` are known names (their modules loaded); a contact
    run gets the drop report (``drop``, studies/drop_table.py)."""
    for r in runs:
        if r.limits.touchdown == "contact" and "drop" not in r.tables:
            r.tables = [*r.tables, "drop"]
        for i, name in enumerate(r.tables):
            if name not in table_names():
                raise ScenarioError(f"analysis.tables[{i}]", name, f"one of {table_names()}")
        load_tables(r.tables)


@contextmanager
def _in_variant(r: Scenario, base: Scenario) -> Iterator[None]:
    """An exception of the body says which variant failed (``r`` other than ``base``)."""
    try:
        yield
    except Exception as exc:
        if r is not base:
            exc.add_note(f"in variant '{r.label}'")
        raise


def _build_loops(runs: list[Scenario], stream: bool | None) -> list[tuple[Scenario, Loop]]:
    """Every run's loop, built and its recorded signals checked. The stability report and
    the modes are left for after the simulation (:func:`_deferred_reports`), except the
    report of a run whose ``[checks] max_zone`` refuses a loop (that one comes first)."""
    loops = []
    for r in runs:
        with _in_variant(r, runs[0]):
            loop = build_loop(r, stream=use_stream(r, stream), stability_report=False,
                              modes=False)
            loop.deferred = (loop.stability is None, True)
            _check_signals(r, loop)
        loops.append((r, loop))
    return loops


def _deferred_reports(scn: Scenario, loop: Loop) -> None:
    """The stability report and the modes of a loop built by :func:`_build_loops`, computed
    once its simulation has run (the same functions and grid as :func:`build_loop`), and the
    warning of a zone C/D loop (it names the caller of :func:`run`)."""
    report, modes = loop.deferred
    loop.deferred = (False, False)
    grid = _speed_grid(loop.speed_stats or loop.speed_hz)
    if report:
        loop.stability = _stability_report(loop, scn.stabilizer, grid)
        msg = zone_warning(loop.stability, scn.label, stacklevel=6)
        if msg:
            loop.warnings.append(msg)
    if modes:
        loop.modes = loop_modes(loop, grid, scn.orders)


def _prepare_engines(loops: list[tuple[Scenario, Loop]]) -> None:
    """The C libraries of the built loops' structures (each run's program and the linearized
    copy its certification reads) compiled side by side, before the cost probe and the
    certification ask for them one after the other (:func:`amblab.sim.c_engine.
    prepare_libraries`; only where the run takes the C engine)."""
    progs = []
    for r, loop in loops:
        if engine_for(loop.program, r.n_steps) == "c":
            progs += [loop.program, linearized(loop.analysed().program)]
    prepare_libraries(progs)


def _checked_cost(loops: list[tuple[Scenario, Loop]], max_wall_s: float | None,
                  stream: bool | None, on_cost: Callable[[RunCost], None] | None) -> RunCost:
    """The runs' cost, measured on the built loops; refused above ``max_wall_s`` [s] or when
    the temporary recording would not fit; handed to ``on_cost``."""
    cost = estimate_cost([(r, loop, None) for r, loop in loops], _record_names, stream)
    if max_wall_s is not None and cost.wall_s > max_wall_s:
        raise ScenarioError("simulation.max_wall_s", max_wall_s,
                            f"a limit above this run's cost ({cost.describe()}), or a shorter "
                            "run")
    if any(use_stream(r, stream) for r, _ in loops):  # the temporary recording must fit
        check_temp_space(cost)
    if on_cost is not None:
        on_cost(cost)
    return cost


def _certify_loops(loops: list[tuple[Scenario, Loop]], certify_first: bool
                   ) -> list[tuple[Scenario, Loop, Certificate | None]]:
    """Every loop certified (if ``certify_first``)."""
    built = []
    for r, loop in loops:
        with _in_variant(r, loops[0][0]):
            cert = _certify_loop(loop) if certify_first else None
        built.append((r, loop, cert))
    return built


def _simulate_all(built: list[tuple[Scenario, Loop, Certificate | None]],
                  progress: Callable[[int, int], None] | None, stream: bool | None,
                  chunk_steps: int | None, phase: Callable[[str], None] | None
                  ) -> list[Results]:
    """Every run simulated in turn, the progress counted over all of them."""
    total = sum(r.n_steps for r, _, _ in built)
    results, done = [], 0
    for r, loop, cert in built:
        cb = None
        if progress is not None:
            progress(done, total)  # the simulation starts: the ETA's rate counts from here

            def cb(d, _t, off=done):
                progress(off + d, total)
        results.append(_run_one(r, loop, cert, cb, stream, chunk_steps, phase))
        done += r.n_steps
    return results


def _combine(runs: list[Scenario], results: list[Results], reference_run: str | None,
             tables: list[str], cost: RunCost) -> Results:
    """The base run's results with the variants, their comparison and the across-runs
    tables."""
    base = results[0]
    if len(results) > 1:
        base.variants = {r.label: res for r, res in zip(runs[1:], results[1:], strict=True)}
        base.tables["comparison"] = comparison_table(
            {r.label: res for r, res in zip(runs, results, strict=True)},
            reference=reference_run)
    base.meta["cost_estimate"] = cost.as_dict()
    base.tables.update(compute_across_runs(base, tables))
    return base


def run(scenario: Scenario | str, *, plant=None, controller=None,
        controller_method: str = "tustin",
        progress: Callable[[int, int], None] | None = None,
        certify_first: bool = True, stream: bool | None = None,
        chunk_steps: int | None = None,
        on_cost: Callable[[RunCost], None] | None = None) -> Results:
    """Run a scenario (and its ``[[variant]]`` runs side by side).

    Parameters
    ----------
    scenario : Scenario, str, Path or mapping
        A validated scenario, a TOML path / text for :func:`amblab.scenario.load_scenario`,
        or a scenario dictionary (the parsed TOML) for
        :func:`amblab.scenario.scenario_from_dict`.
    plant : Plant, python-control system or callable, optional
        The user's plant, replacing the scenario's ``[plant]`` (in the variants too, unless
        a variant has a plant of its own): a :class:`~amblab.plants.Plant`, a continuous
        ``StateSpace``/``TransferFunction`` or a callable ``speed_hz -> system``
        (:func:`amblab.design.user_systems.as_plant`; names and units from the signal labels).
    controller : python-control system or callable, optional
        The user's controller from the errors to the control inputs, replacing
        ``[stabilizer]``: discrete with the scenario's ``dt_s``, or continuous (discretized
        with ``controller_method``), or a callable ``speed_hz -> system``.
    controller_method : str
        ``control.sample_system`` method for a continuous controller (default ``"tustin"``).
    progress : callable, optional
        ``progress(done_steps, total_steps)`` over all runs; if it has a ``phase(name)``
        method (:class:`amblab.cli.progress.Progress`), that is called first with
        ``"compiling and certifying"``.
    certify_first : bool
        Certify every loop as implemented (spectral radius at frozen speeds over the
        profile's range, plug-ins off and on) before simulating any; an unstable design
        raises :class:`amblab.errors.UnstableDesignError` and nothing is simulated.
    stream : bool, optional
        Record to a temporary HDF5 file as the run goes, the Results reading it by window
        (:attr:`Results.lazy`; :mod:`amblab.runner.record`). Default None: when a run has more
        than :data:`amblab.runner.record.STREAM_ABOVE_TICKS` ticks. False: in memory.
    chunk_steps : int, optional
        Ticks per chunk of the run (inputs made and outputs recorded per chunk).
    on_cost : callable, optional
        ``on_cost(cost)`` with the :class:`amblab.runner.cost.RunCost` measured on the built
        loops, before anything is simulated (``amblab run`` prints it and may refuse); a
        ``[simulation] max_wall_s`` below the estimate refuses the run
        (:class:`~amblab.errors.ScenarioError`).

    Returns
    -------
    Results
        The base run; ``.variants`` holds the variants' results by name and
        ``.tables["comparison"]`` compares them (when there are variants).
    """
    scn = _as_scenario(scenario, plant, controller, controller_method)
    runs = [scn, *scn.variants]
    _check_tables(runs)
    capture = None
    if scn.compare_to is not None:  # refused before anything is simulated
        from ..capture.compare import load_compare_to

        capture = load_compare_to(scn.compare_to, scn.windows)
    phase = getattr(progress, "phase", None)
    if callable(phase):  # design and certification come first; the first run compiles
        phase("compiling and certifying")
    loops = _build_loops(runs, stream)
    _prepare_engines(loops)
    # the cost, measured on the built loops before the certification's passes over the run
    cost = _checked_cost(loops, scn.max_wall_s, stream, on_cost)
    built = _certify_loops(loops, certify_first)
    for r, loop, _ in built:  # warned here: the warning names the caller of run
        if loop.stability is None:  # computed after the simulation (_deferred_reports)
            continue
        msg = zone_warning(loop.stability, r.label)
        if msg:
            loop.warnings.append(msg)
    results = _simulate_all(built, progress, stream, chunk_steps,
                            phase if callable(phase) else None)
    base = _combine(runs, results, scn.reference_run, scn.tables, cost)
    if capture is not None:
        from ..capture.compare import attach_capture

        attach_capture(base, capture)
    return base


def _record_names(scn: Scenario, loop: Loop) -> list[str]:
    if scn.record:
        return scn.record
    z = "z" in loop.program.signals  # the contact loop has no linear plant's z
    return (["y", "ym", "u", "e"] + (["z"] if loop.plant.performance and z else [])
            + (["z_est"] if loop.plant.estimates else [])
            + (["u_amp"] if "u_amp" in loop.program.signals else [])
            + list(loop.signal_channels))


def _check_signals(scn: Scenario, loop: Loop) -> None:
    """Recorded and summarized signals exist (checked before anything is simulated)."""
    known = sorted(loop.program.signals)
    record = _record_names(scn, loop)
    for i, name in enumerate(record):
        if name not in loop.program.signals:
            raise ScenarioError(f"simulation.record[{i}]", name, f"a signal of the loop: {known}")
    ana = scn.raw.get("analysis", {})
    if not (isinstance(ana, dict) and "signals" in ana):  # the default: what is recorded of it
        scn.signals = [name for name in scn.signals if name in record]
    for i, name in enumerate(scn.signals):
        if name not in record:
            raise ScenarioError(f"analysis.signals[{i}]", name,
                                f"a recorded signal: one of {record} (simulation.record)")


def _run_one(scn: Scenario, loop: Loop, cert: Certificate | None,
             progress: Callable[[int, int], None] | None, stream: bool | None = None,
             chunk_steps: int | None = None,
             phase: Callable[[str], None] | None = None) -> Results:
    meta: dict = {"name": scn.name, "run": scn.label, "description": scn.description,
                  "amblab": __version__, "dt_s": scn.dt_s, "duration_s": scn.duration_s,
                  "n_steps": scn.n_steps, "plant": loop.plant.name,
                  "stabilizer": scn.stabilizer.get("type")}
    if loop.design_plant is not None and loop.design_plant is not loop.plant:
        meta["design_plant"] = loop.design_plant.name
    # which model each design was made on
    meta["design_models"] = design_models(DesignTables.of(scn))
    if cert is not None:
        # speeds, radii, the limiting mode, notes; "assumes": nonlinear blocks' stand-ins
        meta["certificate"] = cert.as_dict()
    later = any(loop.deferred)  # computed after the simulation: their places kept
    if loop.stability is not None or later:
        meta["stability"] = loop.stability.as_dict() if loop.stability is not None else None
    if loop.modes is not None or later:
        meta["modes"] = loop.modes.as_dict() if loop.modes is not None else None
    if loop.warnings or later:
        meta["warnings"] = list(loop.warnings)
    if scn.compress:
        meta["hdf5_compress"] = True
    machine = loop.plant.machine()
    if machine is not None:  # bearing planes / rotor mass: ISO verdicts in the summary
        machine.balance_grade_mm_s = scn.balance_grade_mm_s
        meta["machine"] = machine.to_meta()
    report = getattr(loop.stabilizer, "report", None)
    if callable(report):  # at the run's speeds when the report takes them
        takes = "speeds_hz" in inspect.signature(report).parameters
        meta["stabilizer_report"] = (report(speeds_hz=report_speeds(
            loop.speed_hz if loop.speed_hz is not None else loop.speed_stats.points())) if takes
                                     else report())
    if loop.plugin_reports:
        meta["plugin_reports"] = loop.plugin_reports
    record = _record_names(scn, loop)
    meta["limits"] = loop.limits
    if loop.contact is not None:  # the nonlinear rotor's parameters, what was assumed
        meta["contact"] = {**loop.contact.model.describe(), "substeps": loop.contact.substeps}
    chans, units = _channels(record, loop)
    if not scn.recording.trivial:
        meta["record_every"] = scn.recording.every
        meta["record_dt_s"] = scn.recording.every * scn.dt_s
        meta["record_antialias"] = scn.recording.antialias
        if scn.recording.windows:
            meta["record_window"] = [list(w) for w in scn.recording.windows]
    unbalance = (unbalance_table(scn, loop, build_loop)  # before the run: bad planes stop it
                 if getattr(scn, "unbalance_response", None) is not None else None)
    t0 = time.perf_counter()
    rec = record_run(RecordPlan.of(scn, stream), loop, record, chans, units, progress,
                     chunk_steps=chunk_steps)
    wall = time.perf_counter() - t0
    if later:  # the stability report and the modes (amblab.run: after the simulation)
        _deferred_reports(scn, loop)
        for key, val in (("stability", loop.stability), ("modes", loop.modes)):
            if val is None:
                meta.pop(key)
            else:
                meta[key] = val.as_dict()
        if loop.warnings:
            meta["warnings"] = list(loop.warnings)
        else:
            meta.pop("warnings")
    meta["wall_s"] = wall
    meta["wall_ms_per_simulated_s"] = 1e3 * wall / scn.duration_s
    if rec.store is not None:
        meta["recorded_to_file"] = True
        if phase is not None:  # the tables read the file by blocks: say so, not a still bar
            phase("analysing")
    ser = rec.series
    windows = [Window(w.name, w.start_s, w.end_s) for w in scn.windows]
    if rec.end.stopped:  # the results up to the stop, marked (amblab.results.stopped); raises
        stopped_results(rec.end.error, ser, meta, chans, units, windows, label=scn.label,
                        dt_s=scn.dt_s, orders=scn.orders, summary_signals=scn.signals,
                        scenario_toml=scn.text, speed_hz=loop.speed_hz,
                        theta_rad=loop.theta_rad, n_ticks=rec.end.n_done, store=rec.store,
                        finish=rec.finish)
    signals = [s for s in scn.signals if s in record]
    res = Results(time_s=ser["time_s"], signals={k: ser[k] for k in record}, channels=chans,
                  units=units, speed_hz=ser["speed_hz"], theta_rad=ser["theta_rad"],
                  scenario_toml=scn.text, meta=meta, windows=windows, orders=scn.orders,
                  summary_signals=signals, tables={})
    if rec.store is not None:
        res._store = rec.store
    conv = _convergence(ser, loop, scn, chans)
    if conv:
        res.tables["convergence_s"] = conv
    conv = harmonic_convergence_table(ser["time_s"], {s: ser[s] for s in signals},
                                      chans, ser["theta_rad"], ser["speed_hz"],
                                      loop.plugin_on_s, scn.plugins, scn.orders)
    if conv:
        res.tables["harmonic_convergence_s"] = conv
    # the loop's frequency responses, computed when a figure or a file first asks for them
    res._loop_source = loop_responses_source(loop.analysed(), scn.orders)
    res.tables.update(compute_tables(res, scn.tables, loop))
    if unbalance is not None:
        res.tables["unbalance_response"] = unbalance
    rec.finish(res)
    return res


def _channels(record: list[str], loop: Loop) -> tuple[dict, dict]:
    """Channel names and units of the recorded signals."""
    p = loop.plant
    chans, units = {}, {}
    for name in record:
        w = loop.program.width(name)
        if name in loop.signal_channels:  # the drop signals of the contact loop
            chans[name], units[name] = (list(x) for x in loop.signal_channels[name])
        elif name in ("u", "u_c", "u_amp"):
            chans[name], units[name] = list(p.inputs), list(p.input_units)
        elif name == "d_in":
            chans[name], units[name] = list(p.disturbance_names), list(p.disturbance_units)
        elif name == "z":
            chans[name], units[name] = list(p.performance), list(p.performance_units)
        elif name == "z_est":
            chans[name], units[name] = list(p.estimates), list(p.estimate_units)
        elif w == len(p.outputs):
            chans[name], units[name] = list(p.outputs), list(p.output_units)
        else:
            chans[name], units[name] = [f"{name}{i}" for i in range(w)], ["-"] * w
    return chans, units


def _convergence(out: dict, loop: Loop, scn: Scenario, chans: dict) -> dict:
    """Convergence time [s] of each summarized signal after each plug-in switch-on, from the
    moving RMS (table ``convergence_s``; with sensor noise it is the noise's RMS that must
    settle: table ``harmonic_convergence_s`` tracks the targeted orders instead).

    Moving RMS over one revolution at the switch-on speed (10 ms at zero speed), 5 % band
    (:func:`amblab.analysis.metrics.convergence_time`); ``null`` if it never settles.
    """
    table = {}
    for j, t_on in enumerate(loop.plugin_on_s):
        k_on = min(int(round(t_on / scn.dt_s)), scn.n_steps - 1)
        sp = abs(float(loop.speed_hz[k_on] if loop.speed_hz is not None
                       else loop.inputs.speed_angle(k_on, k_on + 1)[0][0]))
        window = 1.0 / sp if sp > 0 else 0.01
        if k_on * scn.dt_s < window or (scn.duration_s - t_on) < 3 * window:
            continue
        entry: dict = {"on_s": t_on, "window_s": window}
        for name in scn.signals:
            if name not in out:
                continue
            c = np.atleast_1d(convergence_time(out["time_s"], out[name], t_on,
                                               window_s=window))  # by blocks (lazy too)
            entry[name] = {ch: (float(v) if np.isfinite(v) else None)
                           for ch, v in zip(chans[name], c, strict=True)}
        table[f"plugin{j}"] = entry
    return table

"""Scenario -> loop -> simulation -> :class:`~amblab.results.Results` (``amblab.run``).

The loop every scenario builds (signals in brackets, all vectors over the plant's axes)::

    [d_in] ----------------------------+
                                       v
    [e_c] -> C1 -> [u] -> plant P([u, d_in]) -> [y_p] -(+ d_out)-> [y] -(+ d_sens)-> [ym]
      ^                                                                              |
      +---- [e] + sum of plug-in outputs [w_i] (each gated on at its on_s) <-- [e] = -ym

* ``d_out``: unbalance displacement runout (the rotor really moves: part of ``y``);
* ``d_sens``: sensor-runout harmonics and sensor noise (seen by the sensor only);
* ``d_in``: unbalance force and input (amplifier) noise, through the plant's disturbance
  inputs.

The plug-in output is added to the error at the input of C1 (``u = C1(e + w)``, Kang & Tsao
(2016) Fig. 5), so the system a plug-in sees is ``G = P C1 / (1 + P C1)``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import control
import numpy as np

from . import __version__
from .analysis.metrics import convergence_time
from .errors import ScenarioError
from .plants.base import Plant
from .plants.presets import PLANT_PRESETS
from .plugins import PLUGINS
from .results import Results, Window
from .scenario import Scenario, load_scenario
from .sim import LoopBuilder, Program, simulate
from .sim.certify import Certificate, certify
from .stabilizers.from_table import STABILIZERS

__all__ = ["run", "build_loop", "Loop", "resolve_plant", "PLUGINS"]

def resolve_plant(table: dict | Plant) -> Plant:
    """The plant named by a scenario's ``[plant]`` table.

    From Python, ``Scenario.plant`` may also be a :class:`~amblab.plants.Plant` (for instance
    ``Plant.from_lti(my_python_control_model)``).
    """
    if isinstance(table, Plant):
        return table
    preset = table.get("preset")
    if preset not in PLANT_PRESETS:
        raise ScenarioError("plant.preset", preset, f"one of {sorted(PLANT_PRESETS)}")
    return PLANT_PRESETS[preset](table)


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
        Discrete stabilizer ``C1`` from ``e_c`` to ``u``.
    exo : dict
        Exogenous signal arrays.
    speed_hz, theta_rad : ndarray
        True rotor speed [Hz] and angle [rad] at the ticks.
    plugin_on_s : list of float
        Switch-on times of the plug-ins [s].
    """

    program: Program
    plant: Plant
    stabilizer: object
    controller: control.StateSpace
    exo: dict
    speed_hz: np.ndarray
    theta_rad: np.ndarray
    plugin_on_s: list[float] = field(default_factory=list)


def _disturbance_arrays(scn: Scenario, plant: Plant, speed: np.ndarray, theta: np.ndarray):
    n = scn.n_steps
    p = len(plant.outputs)
    out = {"d_out": np.zeros((n, p)), "d_sens": np.zeros((n, p)),
           "d_in": np.zeros((n, plant.n_disturbance))}
    for i, d in enumerate(scn.disturbances):
        if d.type == "unbalance" and d.kind == "runout":
            target = "d_out"
        elif d.where == "input":
            target = "d_in"
        else:
            target = "d_sens"
        names = plant.outputs if target != "d_in" else plant.disturbance_names
        sig = d.evaluate(theta, speed, scn.dt_s)
        for ch, x in sig.items():
            if ch not in names:
                what = "disturbance inputs" if target == "d_in" else "outputs"
                raise ScenarioError(f"disturbance[{i}].channels", ch,
                                    f"a channel of the plant's {what}: {names}")
            out[target][:, names.index(ch)] += x
    return out


def build_loop(scn: Scenario) -> Loop:
    """Build the loop of a scenario (plant, stabilizer, plug-ins, disturbances)."""
    plant = resolve_plant(scn.plant)
    stype = scn.stabilizer.get("type")
    if stype not in STABILIZERS:
        raise ScenarioError("stabilizer.type", stype, f"one of {sorted(STABILIZERS)}")
    design, c1 = STABILIZERS[stype](scn.stabilizer, plant, scn.dt_s)
    speed, theta = scn.speed.samples(scn.dt_s, scn.n_steps)
    exo = _disturbance_arrays(scn, plant, speed, theta)
    p = len(plant.outputs)
    b = LoopBuilder(scn.dt_s)
    b.signal("d_out", p)
    b.signal("d_sens", p)
    inputs = ["u"]
    if plant.n_disturbance:
        b.signal("d_in", plant.n_disturbance)
        inputs.append("d_in")
    else:
        exo.pop("d_in")
    grid = None
    if plant.speed_dependent:
        lo, hi = float(np.min(speed)), float(np.max(speed))
        grid = np.linspace(lo, hi, 9) if hi > lo else [lo]
    b.plant("P", plant, u=inputs, y="y_p", speed_grid_hz=grid)
    b.sum("y", [("y_p", 1.0), ("d_out", 1.0)])
    b.sum("ym", [("y", 1.0), ("d_sens", 1.0)])
    b.sum("e", [("ym", -1.0)])
    terms = [("e", 1.0)]
    on_times = []
    for i, table in enumerate(scn.plugins):
        fld = f"plugin[{i}]"
        ptype = table.get("type")
        if ptype not in PLUGINS:
            raise ScenarioError(f"{fld}.type", ptype, f"one of {sorted(PLUGINS)}")
        on = table.get("on_s", 0.0)
        if isinstance(on, bool) or not isinstance(on, int | float) or not 0 <= on < scn.duration_s:
            raise ScenarioError(f"{fld}.on_s", on, f"a time in [0, {scn.duration_s}) s")
        raw = PLUGINS[ptype](b, table, fld, plant, scn.dt_s, i)
        b.gate(f"w{i}", raw, t_on_s=float(on))
        terms.append((f"w{i}", 1.0))
        on_times.append(float(on))
    b.sum("e_c", terms)
    b.lti("C1", c1, u="e_c", y="u")
    return Loop(b.build(), plant, design, c1, exo, speed, theta, on_times)


def _certify_loop(loop: Loop) -> Certificate:
    lo, hi = float(np.min(loop.speed_hz)), float(np.max(loop.speed_hz))
    speeds = np.linspace(lo, hi, 5) if hi > lo else [lo]
    if loop.plant.speed_dependent:
        grid = next(sp for sp in loop.program.specs if sp.name == "P").data["grid"]
        speeds = np.asarray(grid)
    t_on = max(loop.plugin_on_s, default=0.0)
    return certify(loop.program, speeds, t_on_s=t_on)


def run(scenario: Scenario | str, *, progress: Callable[[int, int], None] | None = None,
        certify_first: bool = True) -> Results:
    """Run a scenario.

    Parameters
    ----------
    scenario : Scenario, str or Path
        A validated scenario, or a TOML path / text for :func:`amblab.scenario.load_scenario`.
    progress : callable, optional
        ``progress(done_steps, total_steps)``.
    certify_first : bool
        Certify the loop as implemented (spectral radius at frozen speeds over the profile's
        range, plug-ins off and on) before simulating; an unstable design raises
        :class:`amblab.errors.UnstableDesignError` and nothing is simulated.

    Returns
    -------
    Results
    """
    scn = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    loop = build_loop(scn)
    meta: dict = {"name": scn.name, "description": scn.description, "amblab": __version__,
                  "dt_s": scn.dt_s, "duration_s": scn.duration_s, "n_steps": scn.n_steps,
                  "plant": loop.plant.name, "stabilizer": scn.stabilizer.get("type")}
    if certify_first:
        cert = _certify_loop(loop)
        meta["certificate"] = {
            "speeds_hz": cert.speeds_hz.tolist(),
            "spectral_radius": cert.spectral_radius.tolist(),
            "spectral_radius_before_switch_on": cert.spectral_radius_off.tolist(),
        }
    report = getattr(loop.stabilizer, "report", None)
    if callable(report):
        meta["stabilizer_report"] = report()
    record = scn.record or ["y", "ym", "u", "e"]
    t0 = time.perf_counter()
    out = simulate(loop.program, scn.n_steps, exo=loop.exo, speed_hz=loop.speed_hz,
                   theta_rad=loop.theta_rad, record=record, progress=progress)
    wall = time.perf_counter() - t0
    meta["wall_s"] = wall
    meta["wall_ms_per_simulated_s"] = 1e3 * wall / scn.duration_s
    p = loop.plant
    chans, units = {}, {}
    for name in record:
        w = out[name].shape[1]
        if name in ("u",):
            chans[name], units[name] = list(p.inputs), list(p.input_units)
        elif name == "d_in":
            chans[name], units[name] = list(p.disturbance_names), list(p.disturbance_units)
        elif w == len(p.outputs):
            chans[name], units[name] = list(p.outputs), list(p.output_units)
        else:
            chans[name], units[name] = [f"{name}{i}" for i in range(w)], ["-"] * w
    windows = [Window(w.name, w.start_s, w.end_s) for w in scn.windows]
    tables = {}
    conv = _convergence(out, loop, scn, chans)
    if conv:
        tables["convergence_s"] = conv
    signals = [s for s in scn.signals if s in out]
    return Results(time_s=out["t_s"], signals={k: out[k] for k in record}, channels=chans,
                   units=units, speed_hz=loop.speed_hz, theta_rad=loop.theta_rad,
                   scenario_toml=scn.text, meta=meta, windows=windows, orders=scn.orders,
                   summary_signals=signals, tables=tables)


def _convergence(out: dict, loop: Loop, scn: Scenario, chans: dict) -> dict:
    """Convergence time [s] of each summarized signal after each plug-in switch-on.

    Moving RMS over one revolution at the switch-on speed (10 ms at zero speed), 5 % band
    (:func:`amblab.analysis.metrics.convergence_time`); ``null`` if it never settles.
    """
    table = {}
    for j, t_on in enumerate(loop.plugin_on_s):
        k_on = int(round(t_on / scn.dt_s))
        sp = abs(float(loop.speed_hz[min(k_on, len(loop.speed_hz) - 1)]))
        window = 1.0 / sp if sp > 0 else 0.01
        if k_on * scn.dt_s < window or (scn.duration_s - t_on) < 3 * window:
            continue
        entry: dict = {"on_s": t_on, "window_s": window}
        for name in scn.signals:
            if name not in out:
                continue
            c = np.atleast_1d(convergence_time(out["t_s"], out[name], t_on, window_s=window))
            entry[name] = {ch: (float(v) if np.isfinite(v) else None)
                           for ch, v in zip(chans[name], c, strict=True)}
        table[f"plugin{j}"] = entry
    return table

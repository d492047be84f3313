"""Scenario files (TOML) -> a validated :class:`Scenario`.

Every field is checked here, at the boundary, with errors that name the field, the value and
what is allowed (:class:`amblab.errors.ScenarioError`); degrees are converted to radians here.
The layout of a scenario file is documented in ``amblab example mbc500-lqgi``.
"""

from __future__ import annotations

import copy
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from .. import validate
from ..analysis.unbalance import UnbalanceSpec, unbalance_spec
from ..disturbances import SpeedProfile, disturbance_from_dict, profile_from_dict
from ..errors import ScenarioError
from ..plants.base import Plant
from ..plugins import plugin_table
from ..stabilizers.from_table import stabilizer_table
from .contact import contact_tables
from .events import Event, events_from_dicts
from .integration import DEFAULT_INTEGRATION, integration_table
from .limits import Limits, limits_from_dict
from .measurement import Measurement, measurement_from_dict
from .recording import RecordSpec, check_analysis_windows, record_spec_from_table

__all__ = [
    "Scenario",
    "AnalysisWindow",
    "load_scenario",
    "scenario_from_dict",
    "example_names",
    "example_text",
    "MAX_SAMPLES",
    "MAX_FILE_BYTES",
    "MAX_DEPTH",
    "MAX_ARRAY",
    "MAX_ANALYSIS_ORDERS",
    "MAX_PLUGINS",
    "VARIANT_KEYS",
]

MAX_SAMPLES = 200_000_000  # guard against a typo in dt_s / duration_s filling the memory
#: limits on a scenario file: size, nesting of tables/arrays, entries of one array
MAX_FILE_BYTES = 10_000_000
MAX_DEPTH = 16
MAX_ARRAY = 10_000
#: most harmonic orders an analysis reports, and most [[plugin]] tables of one scenario
MAX_ANALYSIS_ORDERS = 100
MAX_PLUGINS = 32

_TOP_KEYS = ("meta", "simulation", "plant", "stabilizer", "speed", "disturbance", "analysis",
             "plugin", "variant", "checks", "controller", "design_plant", "measurement",
             "sweep", "limits", "event", "actuator", "backup_bearing", "integration")

#: top-level keys a ``[[variant]]`` may replace (wholesale) for a side-by-side run
VARIANT_KEYS = ("plant", "stabilizer", "speed", "disturbance", "plugin", "simulation",
                "controller", "design_plant", "measurement", "limits", "event", "actuator",
                "backup_bearing", "integration")


@dataclass
class AnalysisWindow:
    """A time window of a run to analyze [s]."""

    name: str
    start_s: float
    end_s: float


@dataclass
class Scenario:
    """A validated scenario.

    Attributes
    ----------
    name, description : str
        From ``[meta]``.
    dt_s : float
        Controller sample period [s].
    duration_s : float
        Simulated time [s].
    n_steps : int
        Number of ticks, ``round(duration_s / dt_s)``.
    plant : dict, Plant, python-control system or callable
        ``[plant]`` table (validated against the preset registry by the runner), or a
        user's plant (:func:`amblab.design.user_systems.as_plant`).
    stabilizer : dict
        ``[stabilizer]`` table (a user's ``controller`` becomes ``type = "given"``).
    speed : SpeedProfile
        Rotor speed profile.
    disturbances : list
        Parsed ``[[disturbance]]`` entries (:func:`amblab.disturbances.disturbance_from_dict`).
    plugins : list of dict
        ``[[plugin]]`` tables.
    orders : list of float
        Harmonic orders to report.
    signals : list of str
        Signals summarized.
    windows : list of AnalysisWindow
    record : list of str or None
        Signals to record (None: the default set).
    text : str
        The TOML text the scenario came from.
    base_dir : Path or None
        Directory relative paths in the scenario are resolved against.
    raw : dict
        The parsed TOML.
    tables : list of str
        Post-run tables to compute (:data:`amblab.analysis.tables.TABLES`).
    label : str
        Label of this run among the variants (``[meta] base_name``, default ``"base"``; a
        variant's ``name``).
    variants : list of Scenario
        Runs side by side with this one (``[[variant]]``): the base scenario with some
        top-level tables replaced.
    reference_run : str or None
        ``[analysis] reference_run``: the run the comparison table compares the others with.
    design_plant : dict, Plant or None
        ``[design_plant]``: the model the stabilizer and plug-ins are designed on (None:
        ``[plant]`` without its truth knobs; :mod:`amblab.design.model`).
    measurement : Measurement
        ``[measurement]``: sensor gain and speed / angle measurement errors
        (:mod:`amblab.scenario.measurement`).
    computation_delay_samples : int
        ``[simulation] computation_delay_samples``: ticks between the sample and the
        application of the control it gives (default 0).
    max_zone : str or None
        ``[checks] max_zone``: the worst ISO 14839-3 zone (``"A"`` .. ``"D"``) a loop may have;
        a worse loop is refused before simulation.
    compress : bool
        ``[simulation] compress``: gzip the HDF5 signals (default False).
    recording : RecordSpec
        ``[simulation] record_every``, ``record_antialias``, ``record_window``
        (:mod:`amblab.scenario.recording`; default: every tick).
    compare_to : Path or None
        ``[analysis] compare_to``: a measured capture (``.csv``, ``.h5``, ``.mat``, or a
        ``.toml`` file with a ``[capture]`` table) set beside the base run.
    balance_grade_mm_s : float or None
        ``[analysis] balance_grade_mm_s``: ISO 21940-11 grade to pass (plants with a mass).
    unbalance_response : UnbalanceSpec or None
        ``[analysis] unbalance_response``: the unbalance response over speed and its API 617
        / ISO 14839-2 verdicts (:mod:`amblab.analysis.unbalance`).
    limits : Limits
        ``[limits]``: clearance / touchdown, amplifier, slew, ADC and DAC limits
        (:mod:`amblab.scenario.limits`).
    events : list of Event
        ``[[event]]``: faults at times (:mod:`amblab.scenario.events`).
    actuator, backup_bearing : dict
        ``[actuator]``, ``[backup_bearing]`` with ``touchdown = "contact"``
        (:mod:`amblab.scenario.contact`; only the keys given).
    substeps : int
        ``[simulation] substeps``: RK4 substeps per tick of the nonlinear rotor (default 10,
        even: the error estimate integrates the tick again with half as many).
    integration : dict
        ``[integration]``: the nonlinear rotor's method between ticks, ``"rk4"`` (with
        ``substeps``) or ``"adaptive"`` (``rtol``, ``atol``, ``max_substeps``)
        (:mod:`amblab.scenario.integration`).
    """

    name: str
    description: str
    dt_s: float
    duration_s: float
    n_steps: int
    plant: dict
    stabilizer: dict
    speed: SpeedProfile
    disturbances: list
    plugins: list[dict]
    orders: list[float]
    signals: list[str]
    windows: list[AnalysisWindow]
    record: list[str] | None = None
    text: str = ""
    base_dir: Path | None = None
    raw: dict = field(default_factory=dict)
    tables: list[str] = field(default_factory=list)
    label: str = "base"
    variants: list[Scenario] = field(default_factory=list)
    reference_run: str | None = None
    design_plant: dict | Plant | None = None
    measurement: Measurement = field(default_factory=Measurement)
    computation_delay_samples: int = 0
    max_zone: str | None = None
    compress: bool = False
    compare_to: Path | None = None
    balance_grade_mm_s: float | None = None
    limits: Limits = field(default_factory=Limits)
    recording: RecordSpec = field(default_factory=RecordSpec)
    max_wall_s: float | None = None
    unbalance_response: UnbalanceSpec | None = None
    events: list[Event] = field(default_factory=list)
    substeps: int = 10
    integration: dict = field(default_factory=lambda: dict(DEFAULT_INTEGRATION))
    actuator: dict = field(default_factory=dict)
    backup_bearing: dict = field(default_factory=dict)


def _table(d: Mapping, key: str, field_: str, required: bool = True) -> dict:
    if key not in d:
        if required:
            raise ScenarioError(f"{field_}{key}", None, f"a [{field_}{key}] table (required)")
        return {}
    val = d[key]
    if not isinstance(val, Mapping):
        raise ScenarioError(f"{field_}{key}", val, "a table")
    return dict(val)


def _keys(d: Mapping, allowed: tuple[str, ...], field_: str) -> None:
    validate.check_keys(d, field_, allowed, ScenarioError)


def _str_list(d: Mapping, key: str, field_: str, default: list[str] | None) -> list[str] | None:
    if key not in d:
        return default
    val = d[key]
    if not isinstance(val, list) or not all(isinstance(v, str) for v in val):
        raise ScenarioError(f"{field_}.{key}", val, "a list of signal names")
    return list(val)


@dataclass(frozen=True)
class _Simulation:
    """``[simulation]`` checked: the ticks and what is recorded of them."""

    table: dict
    dt_s: float
    duration_s: float
    n_steps: int
    compress: bool
    record: list[str] | None
    recording: RecordSpec


def _simulation(d: Mapping) -> _Simulation:
    """``[simulation]``: keys, ``compress``, ``dt_s``, ``duration_s`` (the number of samples),
    ``record`` and the recording spec."""
    sim = _table(d, "simulation", "")
    _keys(sim, ("dt_s", "duration_s", "record", "compress", "computation_delay_samples",
                "record_every", "record_antialias", "record_window", "max_wall_s",
                "substeps"),
          "simulation")
    compress = sim.get("compress", False)
    if not isinstance(compress, bool):
        raise ScenarioError("simulation.compress", compress, "true or false")
    dt = validate.table_number(sim, "dt_s", "simulation", lo=0.0, lo_open=True, unit="s")
    dur = validate.table_number(sim, "duration_s", "simulation", lo=0.0, lo_open=True, unit="s")
    ratio = dur / dt  # inf for dt_s = 1e-310: refused as too many samples below
    if not math.isfinite(ratio) or ratio > MAX_SAMPLES + 0.5:
        raise ScenarioError("simulation.duration_s", dur,
                            f"at most {MAX_SAMPLES} samples (duration_s / dt_s = {ratio:.3g})")
    n = int(round(ratio))
    if n < 2:
        raise ScenarioError("simulation.duration_s", dur, f"at least 2 samples of dt_s = {dt} s")
    if n > MAX_SAMPLES:
        raise ScenarioError("simulation.duration_s", dur,
                            f"at most {MAX_SAMPLES} samples (duration_s / dt_s = {n})")
    record = _str_list(sim, "record", "simulation", None)
    recording = record_spec_from_table(sim, dur, dt, n)
    return _Simulation(sim, dt, dur, n, compress, record, recording)


def _max_zone(d: Mapping) -> str | None:
    """``[checks] max_zone``."""
    checks = _table(d, "checks", "", required=False)
    _keys(checks, ("max_zone",), "checks")
    max_zone = checks.get("max_zone")
    if max_zone is not None and max_zone not in ("A", "B", "C", "D"):
        raise ScenarioError("checks.max_zone", max_zone, 'one of ["A", "B", "C", "D"]')
    return max_zone


def _disturbances(d: Mapping, base_dir: Path | None) -> list:
    """``[[disturbance]]`` parsed."""
    raw_dist = d.get("disturbance", [])
    if not isinstance(raw_dist, list):
        raise ScenarioError("disturbance", raw_dist, "an array of tables [[disturbance]]")
    return [disturbance_from_dict(x, field=f"disturbance[{i}]", base_dir=base_dir)
            for i, x in enumerate(raw_dist)]


def _plugin_tables(d: Mapping, duration_s: float) -> list:
    """``[[plugin]]``: each table's declared fields checked, before any design."""
    raw_plug = d.get("plugin", [])
    if not isinstance(raw_plug, list) or not all(isinstance(p, Mapping) for p in raw_plug):
        raise ScenarioError("plugin", raw_plug, "an array of tables [[plugin]]")
    if len(raw_plug) > MAX_PLUGINS:
        raise ScenarioError("plugin", f"{len(raw_plug)} plug-ins", f"at most {MAX_PLUGINS}")
    for i, table in enumerate(raw_plug):  # each declared field, before any design
        plugin_table(table, f"plugin[{i}]", duration_s)
    return raw_plug


def _orders(ana: Mapping) -> list:
    """``[analysis] orders`` (default 1, 2, 3)."""
    orders = ana.get("orders", [1, 2, 3])
    if not isinstance(orders, list) or not 0 < len(orders) <= MAX_ANALYSIS_ORDERS:
        raise ScenarioError("analysis.orders", orders,
                            f"a list of 1 to {MAX_ANALYSIS_ORDERS} harmonic orders")
    return [validate.order(o, f"analysis.orders[{i}]", ScenarioError)
            for i, o in enumerate(orders)]


def _windows(ana: Mapping, sim: _Simulation) -> list[AnalysisWindow]:
    """``[[analysis.window]]`` (default: the recorded windows, or the whole run)."""
    dt, dur, recording = sim.dt_s, sim.duration_s, sim.recording
    windows = []
    raw_w = ana.get("window", [])
    if not isinstance(raw_w, list):
        raise ScenarioError("analysis.window", raw_w, "an array of tables [[analysis.window]]")
    if len(raw_w) > validate.MAX_WINDOWS:
        raise ScenarioError("analysis.window", f"{len(raw_w)} windows",
                            f"at most {validate.MAX_WINDOWS} analysis windows")
    for i, w in enumerate(raw_w):
        f = f"analysis.window[{i}]"
        if not isinstance(w, Mapping):
            raise ScenarioError(f, w, "a table with name, start_s, end_s")
        _keys(w, ("name", "start_s", "end_s"), f)
        name = validate.name(w.get("name", f"window{i}"), f"{f}.name", ScenarioError)
        if name in [w_.name for w_ in windows]:
            raise ScenarioError(f"{f}.name", name, "a name not used by another window")
        a = validate.table_number(w, "start_s", f, lo=0.0, unit="s")
        b = validate.table_number(w, "end_s", f, default=dur, unit="s")
        if not a < b <= dur + 1e-12:
            raise ScenarioError(f"{f}.end_s", b, f"start_s ({a}) < end_s <= duration_s ({dur})")
        step = dt * recording.every  # the recorded sample period [s]
        if b - a < 2 * step * (1 - 1e-9):  # the analysis needs two samples (refused after the
            raise ScenarioError(f"{f}.end_s", b, f"a window of at least two recorded samples: "
                                f"end_s >= start_s + {2 * step:g} s")  # run otherwise)
        windows.append(AnalysisWindow(name, a, b))
    if not windows:
        windows = ([AnalysisWindow(f"record{i}", a, b)
                    for i, (a, b) in enumerate(recording.windows)]
                   or [AnalysisWindow("all", 0.0, dur)])
    check_analysis_windows(recording, windows)
    return windows


def _meta_names(meta: Mapping) -> tuple[str, str, str]:
    """``[meta]`` name, description and base_name (the base run's label)."""
    name = meta.get("name", "scenario")
    desc = meta.get("description", "")
    validate.name(name, "meta.name", ScenarioError)
    validate.text(desc, "meta.description", ScenarioError)
    label = validate.name(meta.get("base_name", "base"), "meta.base_name", ScenarioError,
                          slash=False)
    return name, desc, label


def _set_models_and_limits(scn: Scenario, d: Mapping, sim: _Simulation, max_zone: str | None,
                           base_dir: Path | None) -> None:
    """The design model, plant files, measurement, delay, checks and limits of ``scn``."""
    table, n = sim.table, sim.n_steps
    scn.design_plant = _table(d, "design_plant", "") if "design_plant" in d else None
    scn.plant = _plant_file(scn.plant, base_dir)  # issue 23: identified plant files
    scn.design_plant = _plant_file(scn.design_plant, base_dir)
    scn.measurement = measurement_from_dict(d.get("measurement"), sim.duration_s)
    scn.computation_delay_samples = int(validate.table_number(
        table, "computation_delay_samples", "simulation", 0, lo=0, hi=n - 1, integer=True))
    scn.max_zone, scn.compress, scn.recording = max_zone, sim.compress, sim.recording
    if "max_wall_s" in table:  # refuse a run estimated to take longer (amblab.runner.cost)
        scn.max_wall_s = validate.table_positive(table, "max_wall_s", "simulation", unit="s")
    scn.limits = limits_from_dict(d.get("limits"))
    _set_contact(scn, d, table, sim.duration_s)


def _set_contact(scn: Scenario, d: Mapping, table: Mapping, duration_s: float) -> None:
    """``[[event]]``, ``[actuator]``, ``[backup_bearing]``, ``[integration]`` and
    ``[simulation] substeps`` (issue 25: :mod:`.events`, :mod:`.contact`,
    :mod:`.integration`)."""
    scn.events = events_from_dicts(d.get("event", []), duration_s=duration_s,
                                   channels=_ANY_NAME)
    for i, ev in enumerate(scn.events):
        if ev.type == "power_loss" and scn.limits.touchdown != "contact":
            raise ScenarioError(f"event[{i}].type", ev.type,
                                "'controller_off' or 'sensor_lost'; 'power_loss' needs "
                                "[limits] touchdown = 'contact' (the nonlinear actuator, "
                                "whose coil currents decay through L / R)")
    scn.actuator, scn.backup_bearing = contact_tables(d, scn.limits.touchdown)
    scn.integration = integration_table(d, scn.limits.touchdown, table)
    scn.substeps = scn.integration["substeps"]


def _set_runs_and_analysis(scn: Scenario, d: Mapping, ana: Mapping, text: str,
                           base_dir: Path | None) -> None:
    """The variants, the reference run, the capture, the unbalance response and the balance
    grade of ``scn``."""
    label = scn.label
    scn.variants = _variants(d, text, base_dir, label)
    ref = ana.get("reference_run")
    names = [label] + [v.label for v in scn.variants]
    if ref is not None and ref not in names:
        raise ScenarioError("analysis.reference_run", ref, f"the name of a run: one of {names}")
    scn.reference_run = ref
    scn.compare_to = _compare_to(ana, base_dir)
    scn.unbalance_response = (unbalance_spec(ana["unbalance_response"])  # issue 20 item 3
                              if "unbalance_response" in ana else None)
    if "balance_grade_mm_s" in ana:
        scn.balance_grade_mm_s = validate.table_positive(ana, "balance_grade_mm_s", "analysis",
                                                         unit="mm/s")


def scenario_from_dict(d: Mapping, *, text: str = "", base_dir: Path | None = None) -> Scenario:
    """Validate a scenario dictionary (the parsed TOML).

    Parameters
    ----------
    d : mapping
        Parsed TOML.
    text : str
        The TOML text (kept in the results).
    base_dir : Path, optional
        Directory for relative paths (CSV speed profiles).

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        Naming the field, the value and what is allowed.
    """
    if not isinstance(d, Mapping):
        raise ScenarioError("scenario", type(d).__name__, "a TOML table")
    _check_shape(d, "", 0)
    _keys(d, _TOP_KEYS, "")
    meta = _table(d, "meta", "", required=False)
    _keys(meta, ("name", "description", "base_name"), "meta")
    sim = _simulation(d)
    plant, stab = _plant_and_stabilizer(d)
    max_zone = _max_zone(d)
    speed = profile_from_dict(_table(d, "speed", ""), base_dir=base_dir)
    dists = _disturbances(d, base_dir)
    raw_plug = _plugin_tables(d, sim.duration_s)
    ana = _table(d, "analysis", "", required=False)
    _keys(ana, ("orders", "signals", "window", "tables", "reference_run", "compare_to",
                "balance_grade_mm_s", "unbalance_response"), "analysis")
    tables = _str_list(ana, "tables", "analysis", [])
    orders = _orders(ana)
    signals = _str_list(ana, "signals", "analysis", ["y"])
    windows = _windows(ana, sim)
    name, desc, label = _meta_names(meta)
    scn = Scenario(name, desc, sim.dt_s, sim.duration_s, sim.n_steps, plant, stab, speed,
                   dists, [dict(p) for p in raw_plug], [float(o) for o in orders], signals,
                   windows, sim.record, text, base_dir, dict(d), tables, label)
    _set_models_and_limits(scn, d, sim, max_zone, base_dir)
    _set_runs_and_analysis(scn, d, ana, text, base_dir)
    return scn


class _AnyName(tuple):
    """The channel names a scenario's ``sensor_lost`` may give before the plant is known:
    any non-empty string (checked against the plant's outputs by the runner)."""

    def __contains__(self, x: object) -> bool:
        return isinstance(x, str) and bool(x)

    def __repr__(self) -> str:
        return "a measured output's name"


_ANY_NAME = _AnyName()


def _plant_file(table: Any, base_dir: Path | None) -> Any:
    """An identified plant's ``file`` relative to the scenario file's folder (issue 23)."""
    if (not isinstance(table, Mapping) or "file" not in table or base_dir is None
            or "identified" not in (table.get("type"), table.get("preset"))
            or not isinstance(table["file"], str) or Path(table["file"]).is_absolute()):
        return table
    return {**table, "file": str(Path(base_dir) / table["file"])}


def _plant_and_stabilizer(d: Mapping) -> tuple[Any, dict]:
    """``[plant]`` (a table or a user's system) and ``[stabilizer]`` (or a user's controller)."""
    from ..design.user_systems import controller_table, is_system_source

    raw_plant = d.get("plant")
    if raw_plant is not None and not isinstance(raw_plant, Mapping):
        if not is_system_source(raw_plant):
            raise ScenarioError("plant", type(raw_plant).__name__,
                                "a [plant] table, an amblab Plant, a continuous python-control "
                                "system or a callable speed_hz -> one")
        plant = raw_plant
    else:
        plant = _table(d, "plant", "")
    if "controller" in d:
        if "stabilizer" in d:
            raise ScenarioError("controller", type(d["controller"]).__name__,
                                "either a controller or a [stabilizer] table, not both")
        stab = controller_table(d["controller"])
    else:
        stab = _table(d, "stabilizer", "")
    stabilizer_table(stab)  # each declared field, before any design
    return plant, stab


def _compare_to(ana: Mapping, base_dir: Path | None) -> Path | None:
    """``[analysis] compare_to``: an existing capture file, relative to the scenario file."""
    raw = ana.get("compare_to")
    if raw is None:
        return None
    if not isinstance(raw, str) or not raw:
        raise ScenarioError("analysis.compare_to", raw,
                            "a capture file (.csv, .h5, .mat, or .toml with [capture])")
    path = Path(raw)
    if not path.is_absolute() and base_dir is not None:
        path = Path(base_dir) / path
    if not path.is_file():
        raise ScenarioError("analysis.compare_to", raw,
                            f"an existing capture file (looked for {path})")
    return path


def _variants(d: Mapping, text: str, base_dir: Path | None, base_label: str) -> list[Scenario]:
    """The ``[[variant]]`` runs: the base scenario with top-level tables replaced."""
    raw = d.get("variant", [])
    if not isinstance(raw, list) or not all(isinstance(v, Mapping) for v in raw):
        raise ScenarioError("variant", raw, "an array of tables [[variant]]")
    out: list[Scenario] = []
    labels = {base_label}
    for i, v in enumerate(raw):
        fld = f"variant[{i}]"
        _keys(v, ("name",) + VARIANT_KEYS, fld)
        name = validate.name(v.get("name"), f"{fld}.name", ScenarioError, slash=False)
        if name in labels:
            raise ScenarioError(f"{fld}.name", name,
                                f"a name not used by the base run or another variant "
                                f"({sorted(labels)})")
        labels.add(name)
        sub = {k: copy.deepcopy(val) for k, val in d.items() if k != "variant"}
        if "controller" in v:  # a variant's own controller replaces the base's stabilizer
            sub.pop("stabilizer", None)
        if "stabilizer" in v:
            sub.pop("controller", None)
        for k in VARIANT_KEYS:
            if k in v:
                sub[k] = copy.deepcopy(v[k])
        if isinstance(sub.get("analysis"), Mapping):  # the comparison belongs to the base
            sub["analysis"] = {k: a for k, a in sub["analysis"].items()
                               if k not in ("reference_run", "compare_to")}
        meta = dict(sub.get("meta", {}))
        meta["base_name"] = name
        sub["meta"] = meta
        try:
            scn = scenario_from_dict(sub, text=text, base_dir=base_dir)
        except ScenarioError as exc:
            raise ScenarioError(f"{fld}({name}).{exc.field}", exc.value, exc.allowed) from None
        out.append(scn)
    return out


def load_scenario(source: str | Path, *, base_dir: Path | None = None,
                  overrides: Mapping | None = None) -> Scenario:
    """Load a scenario from a TOML file path or TOML text.

    Parameters
    ----------
    source : str or Path
        A path to a ``.toml`` file, or the TOML text itself (a string containing a newline).
    base_dir : Path, optional
        Directory for relative paths; default the file's directory.
    overrides : mapping, optional
        Top-level entries replacing the file's before validation, e.g. ``{"plant": P,
        "controller": C}`` (what ``amblab.run(..., plant=, controller=)`` passes).

    Returns
    -------
    Scenario
    """
    if isinstance(source, Path) or ("\n" not in str(source)):
        path = Path(source)
        try:
            found = path.is_file()
            data = path.read_bytes() if found else b""
        except (OSError, ValueError) as exc:
            raise ScenarioError("scenario", str(source),
                                f"a readable TOML file ({getattr(exc, 'strerror', exc)})") from None
        if not found:
            raise ScenarioError("scenario", str(source), "an existing TOML file")
        if len(data) > MAX_FILE_BYTES:
            raise ScenarioError("scenario", str(source),
                                f"a TOML file of at most {MAX_FILE_BYTES // 1_000_000} MB")
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise ScenarioError("scenario", str(source),
                                f"a UTF-8 text file (byte {exc.start} is not UTF-8)") from None
        base_dir = base_dir or path.parent
    else:
        text = str(source)
    try:
        d = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError("scenario", str(exc), "valid TOML") from None
    except RecursionError:
        raise ScenarioError("scenario", "(nested too deeply to parse)",
                            f"TOML nested at most {MAX_DEPTH} levels") from None
    _check_shape(d, "", 0)
    if overrides:  # the user's plant / controller objects: not TOML, after the shape check
        d = {**d, **overrides}
        if "controller" in overrides:
            d.pop("stabilizer", None)
    return scenario_from_dict(d, text=text, base_dir=base_dir)


def _check_shape(value: Any, where: str, depth: int) -> None:
    """Bound the nesting and the array lengths of a parsed scenario (stated limits)."""
    if depth > MAX_DEPTH:
        raise ScenarioError(where or "scenario", "(nested deeper)",
                            f"tables and arrays nested at most {MAX_DEPTH} levels")
    if isinstance(value, Mapping):
        for k, x in value.items():
            _check_shape(x, f"{where}.{k}" if where else str(k), depth + 1)
    elif isinstance(value, list):
        if len(value) > MAX_ARRAY:
            raise ScenarioError(where, f"an array of {len(value)} entries",
                                f"arrays of at most {MAX_ARRAY} entries (put long data in a CSV "
                                "file)")
        for i, x in enumerate(value):
            _check_shape(x, f"{where}[{i}]", depth + 1)


def example_names() -> list[str]:
    """Names of the built-in example scenarios."""
    files = resources.files("amblab") / "examples"
    return sorted(p.name[:-5] for p in files.iterdir() if p.name.endswith(".toml"))


def example_text(name: str) -> str:
    """TOML text of a built-in example."""
    names = example_names()
    if name not in names:
        raise ScenarioError("example", name, f"one of {names}")
    return (resources.files("amblab") / "examples" / f"{name}.toml").read_text(encoding="utf-8")

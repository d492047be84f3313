"""Physical limits of a loop: the ``[limits]`` table and the blocks it puts in the loop.

What an AMB has physically, declared by the plant (bearing planes with their clearance) and
by a scenario's ``[limits]`` table (SI units in the names)::

    [limits]
    clearance_m = 2.5e-4          # radial clearance per bearing plane [m] (one, or one per
                                  # plane; overrides the planes' own clearance_m)
    touchdown = "stop"            # "stop" (default): TouchdownError naming the plane | "off"
                                  # | "contact": the rotor runs on into its backup bearings
                                  # ([actuator], [backup_bearing]: scenario/contact.py; refused
                                  # by plants without force inputs at their planes, e.g. the
                                  # MBC500; ROSS rotors on two bearings run as the
                                  # flexible flex_rotor; issue 25)
    amp_voltage_v = 10.0          # amplifier output limit +-V on the control inputs in V
    amp_current_a = 3.0           # +-A on the control inputs in A (current-commanded)
    slew_v_per_s = 2.0e5          # slew-rate limit of the inputs in V [V/s]
    slew_a_per_s = 1.0e4          # of the inputs in A [A/s]
    adc_bits = 12                 # sensor ADC: bits and full-scale half range (+-V) of ym
    adc_range = 10.0
    dac_bits = 12                 # command DAC: bits and half range of u
    dac_range = 10.0
    diverged_above = { V = 1e4 }  # divergence bounds by unit (defaults DIVERGED_ABOVE)

Each number may be one value or one per channel (per plane for ``clearance_m``). The
computation delay of whole samples is ``[simulation] computation_delay_samples`` (a ``delay``
block between the controller and the plant, linear and exact: certified as it runs).

The loop (:func:`amblab.runner.build_loop`)::

    ym -> [ADC: quantize] -> e = -ym_adc ... C1 -> u -> [DAC: quantize] -> [amplifier:
    saturation] -> [slew] -> u_amp -> plant;  touchdown(planes of y), divergence(y, u)

Without limits the loop is the one before (``u`` feeds the plant): a limit that is never
reached leaves every signal bit-identical. The divergence check is always there: a channel of
``y`` or ``u`` that is not finite or beyond its unit's bound stops the run (a loop that leaves
those bounds has diverged, whatever the certificate said).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from .. import validate
from ..errors import ScenarioError
from ..sim.blocks.quantize import MAX_BITS

__all__ = ["Limits", "limits_from_dict", "add_adc", "add_actuator", "add_checks",
           "DIVERGED_ABOVE", "DIVERGED_ABOVE_OTHER", "TOUCHDOWN_MODES", "LIMIT_KEYS"]

#: divergence bounds by unit: no coil carries 10 kA, no rotor moves a metre (1000 x any air
#: gap) or turns a radian; signals in V get 1e6 V, 1000 x the largest command of the shipped
#: examples (the Xu (2017) preset's controller units, k_s = 1.5e7 V/m, reach 6.4e3 V): a loop
#: beyond them has diverged
DIVERGED_ABOVE = {"V": 1e6, "A": 1e4, "m": 1.0, "rad": 1.0}
#: the bound of a channel in any other unit
DIVERGED_ABOVE_OTHER = 1e9
TOUCHDOWN_MODES = ("stop", "off", "contact")
LIMIT_KEYS = ("clearance_m", "touchdown", "amp_voltage_v", "amp_current_a", "slew_v_per_s",
              "slew_a_per_s", "adc_bits", "adc_range", "dac_bits", "dac_range",
              "diverged_above")


@dataclass
class Limits:
    """A validated ``[limits]`` table (None: not limited / the plant's declaration)."""

    clearance_m: list[float] | None = None
    touchdown: str = "stop"
    amp_voltage_v: list[float] | None = None
    amp_current_a: list[float] | None = None
    slew_v_per_s: list[float] | None = None
    slew_a_per_s: list[float] | None = None
    adc_bits: int | None = None
    adc_range: list[float] | None = None
    dac_bits: int | None = None
    dac_range: list[float] | None = None
    diverged_above: dict[str, float] = field(default_factory=dict)


def _positive_list(table: Mapping, key: str, unit: str) -> list[float] | None:
    if key not in table:
        return None
    raw = table[key]
    vals = raw if isinstance(raw, list) else [raw]
    if not vals:
        raise ScenarioError(f"limits.{key}", raw, f"a number > 0 [{unit}] or one per channel")
    return [float(validate.number(v, f"limits.{key}" + (f"[{i}]" if isinstance(raw, list)
                                                        else ""),
                                  lo=0.0, lo_open=True, unit=unit, error=ScenarioError))
            for i, v in enumerate(vals)]


def limits_from_dict(table: object) -> Limits:
    """Validate a ``[limits]`` table (:class:`ScenarioError` naming the field)."""
    if table is None:
        return Limits()
    table = validate.mapping(table, "limits", ScenarioError)
    validate.check_keys(table, "limits", LIMIT_KEYS, ScenarioError)
    lim = Limits()
    lim.clearance_m = _positive_list(table, "clearance_m", "m")
    lim.touchdown = validate.choice(table.get("touchdown", "stop"), "limits.touchdown",
                                    TOUCHDOWN_MODES, ScenarioError)
    for key, unit in (("amp_voltage_v", "V"), ("amp_current_a", "A"),
                      ("slew_v_per_s", "V/s"), ("slew_a_per_s", "A/s")):
        setattr(lim, key, _positive_list(table, key, unit))
    for conv in ("adc", "dac"):
        bits, rng = f"{conv}_bits", f"{conv}_range"
        if (bits in table) != (rng in table):
            missing = rng if bits in table else bits
            raise ScenarioError(f"limits.{missing}", None,
                                f"{conv}_bits and {conv}_range together (a converter needs "
                                "both)")
        if bits in table:
            setattr(lim, bits, int(validate.number(table[bits], f"limits.{bits}", lo=1,
                                                   hi=MAX_BITS, integer=True,
                                                   error=ScenarioError)))
            setattr(lim, rng, _positive_list(table, rng, "signal units"))
    div = table.get("diverged_above", {})
    div = validate.mapping(div, "limits.diverged_above", ScenarioError)
    lim.diverged_above = {str(u): float(validate.number(v, f"limits.diverged_above.{u}",
                                                        lo=0.0, lo_open=True,
                                                        error=ScenarioError))
                          for u, v in div.items()}
    return lim


def _per_channel(vals: list[float], n: int, fld: str, what: str) -> np.ndarray:
    return validate.one_or_each(vals, n, fld, what, ScenarioError)


def _by_unit(vals: list[float] | None, units: list[str], unit: str, fld: str,
             fill: float) -> np.ndarray | None:
    """Per-channel values on the channels in ``unit`` (``fill`` elsewhere); None if unset."""
    if vals is None:
        return None
    idx = [i for i, u in enumerate(units) if u == unit]
    if not idx:
        raise ScenarioError(fld, vals, f"a plant with control inputs in {unit} (this plant's "
                                       f"inputs are in {sorted(set(units))})")
    out = np.full(len(units), fill)
    out[idx] = _per_channel(vals, len(idx), fld, f"control input in {unit}")
    return out


def _volt_amp(lim: Limits, key_v: str, key_a: str, units: list[str]) -> np.ndarray | None:
    """Per-input limits from a key on the inputs in V and one on those in A (inf elsewhere)."""
    out = None
    for key, unit in ((key_v, "V"), (key_a, "A")):
        h = _by_unit(getattr(lim, key), units, unit, f"limits.{key}", np.inf)
        if h is not None:
            out = h if out is None else np.minimum(out, h)
    return out


def add_adc(b, lim: Limits, ym: str, plant) -> str:
    """The sensor ADC on ``ym`` (if ``adc_bits``): the signal the controller reads."""
    if lim.adc_bits is None:
        return ym
    rng = _per_channel(lim.adc_range, len(plant.outputs), "limits.adc_range", "output")
    b.quantize(f"{ym}_adc", ym, bits=lim.adc_bits, range_=rng)
    return f"{ym}_adc"


def add_actuator(b, lim: Limits, u: str, plant) -> str:
    """DAC, amplifier limits and slew limit after ``u``: the signal the plant reads."""
    units = list(plant.input_units)
    sig = u
    if lim.dac_bits is not None:
        rng = _per_channel(lim.dac_range, len(units), "limits.dac_range", "control input")
        b.quantize("u_dac", sig, bits=lim.dac_bits, range_=rng)
        sig = "u_dac"
    hi = _volt_amp(lim, "amp_voltage_v", "amp_current_a", units)
    rate = _volt_amp(lim, "slew_v_per_s", "slew_a_per_s", units)
    if sig == u and hi is None and rate is None:
        return u
    if hi is not None:
        out = "u_amp" if rate is None else "u_sat"
        b.saturation(out, sig, lo=-hi, hi=hi)
        sig = out
    if rate is not None:
        b.slew("u_amp", sig, rate_per_s=rate)
        sig = "u_amp"
    if sig != "u_amp":
        b.sum("u_amp", [(sig, 1.0)])
    return "u_amp"


def _planes(lim: Limits, plant) -> list:
    machine = plant.machine()
    planes = list(machine.planes) if machine is not None else []
    if lim.clearance_m is not None:
        if not planes:
            raise ScenarioError("limits.clearance_m", lim.clearance_m,
                                "a plant with bearing planes ([[plant.plane]] or a preset "
                                "that declares them)")
        c = _per_channel(lim.clearance_m, len(planes), "limits.clearance_m", "bearing plane")
        planes = [_with_clearance(p, float(ci)) for p, ci in zip(planes, c, strict=True)]
    return [p for p in planes if p.clearance_m is not None]


def _with_clearance(plane, c: float):
    from dataclasses import replace

    return replace(plane, clearance_m=c)


def _signal_channels(plant, signal: str) -> tuple[str, list[str]]:
    """(loop signal, its channel names) a plane's displacement is read from."""
    if signal in ("y", "ym", "y_p"):
        return signal, list(plant.outputs)
    if signal == "z" and plant.performance:
        return "z", list(plant.performance)
    raise ScenarioError("plant.plane.signal", signal,
                        "a displacement signal of the loop: y, ym, y_p or z")


def add_checks(b, lim: Limits, plant, delay_samples: int = 0) -> dict:
    """Touchdown per bearing plane and the divergence check of ``y`` and ``u``.

    Returns the limits the loop uses (``Results.meta["limits"]``; ``delay_samples``: the
    scenario's ``computation_delay_samples``, listed there when > 0).
    """
    used: dict = {}
    if lim.touchdown == "contact":
        # issue 25: a contact model needs forces at the bearing planes and mass properties;
        # the runner has put the nonlinear rotor in (runner/contact.py): no touchdown stop
        from ..plants.drop import refuse_contact

        refuse_contact(plant)
    if delay_samples:
        used["computation_delay_samples"] = int(delay_samples)
    planes = _planes(lim, plant) if lim.touchdown == "stop" else []
    if planes:
        refs, cols = [], {}
        for p in planes:
            sig, names = _signal_channels(plant, p.signal)
            for ch in p.channels():
                if ch not in names:
                    raise ScenarioError(f"plane '{p.name}'.x", ch,
                                        f"a channel of signal '{sig}': one of {names}")
                key = (sig, ch)
                if key not in cols:
                    cols[key] = len(refs)
                    j = names.index(ch)
                    refs.append(f"{sig}[{j}:{j + 1}]")
        w = np.zeros((2 * len(planes), len(refs)))
        for k, p in enumerate(planes):
            for row, comb in ((2 * k, p.x), (2 * k + 1, p.y)):
                for ch, wt in comb.items():
                    w[row, cols[(p.signal, ch)]] += wt
        b.touchdown("planes_m", refs, w, clearance_m=[p.clearance_m for p in planes],
                    planes=[p.name for p in planes])
        used["touchdown"] = {"mode": lim.touchdown,
                             "clearance_m": {p.name: p.clearance_m for p in planes}}
    bounds = {**DIVERGED_ABOVE, **lim.diverged_above}
    chans = [f"y.{c}" for c in plant.outputs] + [f"u.{c}" for c in plant.inputs]
    units = list(plant.output_units) + list(plant.input_units)
    bd = [bounds.get(u, DIVERGED_ABOVE_OTHER) for u in units]
    b.divergence("divergence_ratio", ["y", "u"], bound=bd, channels=chans, units=units)
    used["diverged_above"] = dict(zip(chans, bd, strict=True))
    for key in ("amp_voltage_v", "amp_current_a", "slew_v_per_s", "slew_a_per_s", "adc_bits",
                "adc_range", "dac_bits", "dac_range"):
        if getattr(lim, key) is not None:
            used[key] = getattr(lim, key)
    return used

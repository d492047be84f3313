"""Angular-coordinate optimal repetitive control (Okada, Nagai & Karino), plug-in ``angular_rc``.

The design (angle-domain transform Eq. 6-8, expanded system Eq. 12-16, Riccati gains Eq.
17-20) lives in :mod:`amblab.plugins.angular_rc_design` and is re-exported here. The plug-in
adds one :meth:`~amblab.sim.program.LoopBuilder.angle_rc` block: it fires on the rotor-angle
events (``N`` per revolution) inside the fixed-rate loop, holds its output between events and
indexes its memories by the encoder index ``k mod N``.

Scenario keys (``[[plugin]] type = "angular_rc"``; the paper's structure is
``inject = "control"``, Eq. 5 ``B_c u_r``):

``n``               samples per revolution ``N`` (default 15, the paper's)
``speed_hz``        design speed [Hz] (required; the paper: 20)
``q_e``, ``h``      weights ``Q(1,1)`` and ``h`` of Eq. 17 (default 10 and 1, the paper's)
``q_x``             diagonal weights on ``alpha x`` (default none)
``min_speed_hz``    below it (and in reverse) nothing is learned (default ``speed_hz / 2``)
``gated``           output below ``min_speed_hz`` / in reverse: ``"zero"`` (default) or ``"hold"``
``observer_ratio``  speed of the ``alpha x`` estimator (default 1e6)
``internal_model``  ``"auto"`` (default), ``"alpha"`` (the paper's ``1 - z^-N``) or ``"no_dc"``
                    (``(1 - z^-N)/(1 - z^-1)``; chosen by ``"auto"`` when the stabilizer has an
                    integrator, which cancels the DC mode of ``1/alpha``)

Below the minimum speed or in reverse rotation (Eq. 6 needs ``omega > 0``) the block does not
fire: no learning, memories kept and still aligned to the angle (indexing by ``k mod N``). Its
output is 0 by default (``gated = "zero"``: the loop is the certified stabilized loop, and at
a stop, where an unbalance force vanishes, no stale correction is left as a static error) or
held at its last value (``"hold"``: keeps a learned static correction, e.g. of a constant
force, at the price of a static error ``G(1) u_r`` when the correction was a harmonic one).
The event counter follows the angle, so resuming forward rotation causes no burst.
"""

from __future__ import annotations

import math

import numpy as np

from ..analysis import residual as _residual  # noqa: F401  (registers its table)
from ..errors import ConfigError, ScenarioError, UnstableDesignError
from ..sim.program import LoopBuilder
from .angular_rc_design import (
    AngularRCDesign,
    angle_domain_model,
    design_angular_rc,
    event_closed_loop,
    expanded_system,
    observer_gain,
    riccati_gains,
    stabilized_loop,
)
from .context import PluginContext

__all__ = [
    "angular_rc_plugin",
    "add_angular_rc",
    "AngularRCDesign",
    "angle_domain_model",
    "design_angular_rc",
    "event_closed_loop",
    "expanded_system",
    "observer_gain",
    "riccati_gains",
    "stabilized_loop",
]

_KEYS = ("n", "speed_hz", "q_e", "h", "q_x", "min_speed_hz", "gated", "observer_ratio",
         "internal_model")


def add_angular_rc(b: LoopBuilder, des: AngularRCDesign, name: str, u: str, y: str, *,
                   min_speed_hz: float, t_on_s: float = 0.0, gated: str = "zero") -> None:
    """Add the block of a design to a loop (Python API; the plug-in calls it)."""
    b.angle_rc(name, u, y, f_e=des.f_e, f_x=des.f_x, a_z=des.a, b_z=des.b.ravel(),
               c_z=des.c.ravel(), l_z=des.obs_gain, min_speed_hz=min_speed_hz,
               t_on_s=t_on_s, gated=gated, dc=des.dc)


def _num(table: dict, key: str, fld: str, default, *, positive=True) -> float:
    v = table.get(key, default)
    if v is None or isinstance(v, bool) or not isinstance(v, int | float) or \
            not math.isfinite(v) or (positive and v <= 0) or v < 0:
        raise ScenarioError(f"{fld}.{key}", v, "a finite number > 0" if positive
                            else "a finite number >= 0")
    return float(v)


def angular_rc_plugin(b: LoopBuilder, table: dict, fld: str, ctx: PluginContext) -> str:
    """Builder of ``[[plugin]] type = "angular_rc"`` (keys: module docstring).

    Returns
    -------
    str
        Name of the raw output signal (the repetitive input ``u_r`` [V]).
    """
    extra = sorted(set(table) - set(_KEYS))
    if extra:
        raise ScenarioError(f"{fld}.{extra[0]}", table[extra[0]],
                            f"one of {sorted(_KEYS)} (or the common keys on_s, inject, name)")
    plant = ctx.plant
    if len(plant.outputs) != 1 or len(plant.inputs) != 1:
        raise ScenarioError(f"{fld}.type", "angular_rc",
                            f"a single-axis plant (one output, one control input); "
                            f"{plant.name} has {len(plant.outputs)} outputs")
    n = table.get("n", 15)
    if isinstance(n, bool) or not isinstance(n, int) or n < 2:
        raise ScenarioError(f"{fld}.n", n, "an integer number of samples per revolution >= 2")
    speed = _num(table, "speed_hz", fld, None)
    min_speed = _num(table, "min_speed_hz", fld, 0.5 * speed, positive=False)
    gated = table.get("gated", "zero")
    if gated not in ("hold", "zero"):
        raise ScenarioError(f"{fld}.gated", gated, '"hold" or "zero"')
    q_x = table.get("q_x")
    try:
        model = stabilized_loop(plant.statespace(speed), ctx.controller_at(speed),
                                inject=ctx.inject)
        des = design_angular_rc(model, speed, n, q_e=_num(table, "q_e", fld, 10.0),
                                h=_num(table, "h", fld, 1.0), q_x=q_x,
                                observer_ratio=_num(table, "observer_ratio", fld, 1e6),
                                internal_model=table.get("internal_model", "auto"))
    except ConfigError as exc:
        raise ScenarioError(f"{fld}.{exc.field}", exc.value, exc.allowed) from None
    except UnstableDesignError as exc:
        raise UnstableDesignError(f"{fld}: {exc}") from None
    name = f"plugin{ctx.index}"
    add_angular_rc(b, des, name, ctx.error, f"{name}_raw", min_speed_hz=min_speed,
                   t_on_s=ctx.on_s, gated=gated)
    rep = des.report()
    rep.update(min_speed_hz=min_speed, gated=gated)
    lo = max(min_speed, float(np.min(np.abs(ctx.speed_hz))))
    hi = float(np.max(np.abs(ctx.speed_hz)))
    if hi > 0 and hi >= lo:
        grid = sorted({lo, speed, hi}) if lo > 0 else sorted({speed, hi})
        rep["per_rev_radius_at_hz"] = {
            f"{s:g}": float(max(abs(np.linalg.eigvals(des.at_speed(s, model))))) for s in grid}
    ctx.reports["angular_rc"] = rep
    return f"{name}_raw"

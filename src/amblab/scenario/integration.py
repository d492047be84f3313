"""The ``[integration]`` table of a scenario: how the nonlinear rotor is integrated between
control ticks (issue 25, item 4).

Read with ``[limits] touchdown = "contact"`` (the nonlinear rotor
:mod:`amblab.sim.blocks.nl_rotor`; a linear loop advances by its exact ZOH matrices and has
nothing to choose)::

    [integration]
    method = "rk4"         # fixed-step classical RK4 (default): `substeps` steps per tick,
    substeps = 10          #   even (its Richardson estimate integrates the tick again with
                           #   half as many); [simulation] substeps says the same (not both)

    [integration]
    method = "adaptive"    # Dormand-Prince 5(4) with step-size control, the steps landing
    rtol = 1e-7            #   on every tick; error norm sc = atol + rtol max(|x|, |x'|)
    atol = 1e-13           #   over the rotor's states in SI units
    max_substeps = 1000    # the smallest step is dt / max_substeps

Both locate every contact onset and end. :func:`integration_table` validates it
(:class:`~amblab.errors.ScenarioError`, a :class:`~amblab.errors.ConfigError`, naming
``integration.<key>``, the value and what is allowed).
"""

from __future__ import annotations

from collections.abc import Mapping

from .. import validate
from ..errors import ScenarioError

__all__ = ["integration_table", "INTEGRATION_KEYS", "DEFAULT_INTEGRATION"]

#: the keys of [integration]
INTEGRATION_KEYS = ("method", "substeps", "rtol", "atol", "max_substeps")
#: what a scenario without [integration] gets (today's RK4, 10 substeps)
DEFAULT_INTEGRATION = {"method": "rk4", "substeps": 10, "rtol": 1e-6, "atol": 1e-12,
                       "max_substeps": 1000}
_ADAPTIVE_ONLY = ("rtol", "atol", "max_substeps")


def integration_table(d: Mapping, touchdown: str, simulation: Mapping) -> dict:
    """The validated ``[integration]`` (with ``[simulation] substeps``), every key filled.

    Parameters
    ----------
    d : mapping
        The scenario's top-level tables.
    touchdown : str
        ``[limits] touchdown`` (the table is refused unless ``"contact"``).
    simulation : mapping
        The ``[simulation]`` table (its ``substeps``, the older spelling).

    Returns
    -------
    dict
        ``method`` ("rk4" | "adaptive"), ``substeps``, ``rtol``, ``atol``, ``max_substeps``.
    """
    out = dict(DEFAULT_INTEGRATION)
    raw = d.get("integration")
    table = {} if raw is None else dict(validate.mapping(raw, "integration", ScenarioError))
    if raw is not None and touchdown != "contact":
        raise ScenarioError("integration", table, "a table used with [limits] touchdown = "
                            "'contact' only (the nonlinear rotor's integration between ticks)")
    validate.check_keys(table, "integration", INTEGRATION_KEYS, ScenarioError)
    if "method" in table:
        out["method"] = validate.choice(table["method"], "integration.method",
                                        ("rk4", "adaptive"), ScenarioError)
    if "substeps" in table and "substeps" in simulation:
        raise ScenarioError("integration.substeps", table["substeps"],
                            "[integration] substeps or [simulation] substeps, not both")
    src, fld = (table, "integration") if "substeps" in table else (simulation, "simulation")
    if out["method"] == "adaptive":
        if "substeps" in src:
            raise ScenarioError(f"{fld}.substeps", src["substeps"],
                                "no substeps with method = 'adaptive' (its steps come from "
                                "rtol, atol and max_substeps)")
        out["rtol"] = float(validate.table_number(table, "rtol", "integration", 1e-6,
                                                  lo=1e-14, hi=1.0, hi_open=True,
                                                  error=ScenarioError))
        out["atol"] = float(validate.table_number(table, "atol", "integration", 1e-12,
                                                  lo=0.0, lo_open=True, hi=1.0,
                                                  error=ScenarioError))
        out["max_substeps"] = int(validate.table_number(
            table, "max_substeps", "integration", 1000, lo=1, hi=1_000_000, integer=True,
            error=ScenarioError))
        return out
    for k in _ADAPTIVE_ONLY:
        if k in table:
            raise ScenarioError(f"integration.{k}", table[k],
                                "with method = 'adaptive' only (rk4 takes substeps)")
    n = int(validate.table_number(src, "substeps", fld, 10, lo=2, hi=1000, integer=True,
                                  error=ScenarioError))
    if n % 2:
        raise ScenarioError(f"{fld}.substeps", n,
                            "an even number (the error estimate takes half as many)")
    out["substeps"] = n
    return out

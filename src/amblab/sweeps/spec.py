"""The ``[sweep]`` table: parameters, how they are combined, what is kept.

::

    [sweep]
    mode = "grid"            # "grid" (every combination), "random" (n seeded draws) or "lhs"
    n = 1000                 # random / lhs: number of draws
    seed = 1                 # random / lhs: seed of the PCG64 generator
    keep = "worst"           # time series kept: "worst", "all" or N (the N worst runs)
    objective = "rms.steady.ym.max"   # the column that ranks the runs (largest = worst)
    metrics = ["db.steady.ym.XT.1x"]  # columns drawn against the parameters (figures)

    [[sweep.parameter]]
    path = "plugin[0].rho"   # a field of the scenario (amblab.sweeps.paths)
    values = [0.98, 0.99]    # a list (random mode: drawn uniformly from it), or
    # start = 0.9, stop = 1.1, num = 5         a range (numpy.linspace; integers if start,
    #                                          stop and every step are), or, random / lhs only:
    # uniform = [lo, hi]                       a distribution:
    # normal = [mean, std], bounds = [lo, hi]  (bounds optional: truncated)
    # lognormal = [mu, sigma], bounds = [...]  (ln x ~ N(mu, sigma^2), numpy's convention)

    [sweep.onset]            # optional: the smallest value at which a 0 / 1 column sets in
    flag = "drop.backward_whirl"              # (amblab.sweeps.onset; in summary.json)

Draws are inverse-CDF transforms of seeded uniforms (truncated to ``bounds``), so a Latin
hypercube (``mode = "lhs"``, one draw in each of ``n`` equal-probability strata per parameter)
uses the same distributions. Each run is the scenario with its parameters set; every error of
this table names its field (``sweep.parameter[1].normal``).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.special import ndtr, ndtri

from .. import validate
from ..errors import ScenarioError
from .onset import OnsetSpec, onset_from_dict
from .paths import parse_path

__all__ = ["Parameter", "SweepSpec", "sweep_from_dict", "MODES", "DISTRIBUTIONS"]

MODES = ("grid", "random", "lhs")
DISTRIBUTIONS = ("uniform", "normal", "lognormal")
_PARAM_KEYS = ("path", "values", "start", "stop", "num", "bounds") + DISTRIBUTIONS
_KEYS = ("mode", "n", "seed", "parameter", "keep", "objective", "metrics", "jobs", "dask",
         "scheduler", "onset")
MAX_RUNS = 1_000_000


@dataclass(frozen=True)
class Parameter:
    """One swept field.

    Attributes
    ----------
    path : str
        Its path in the scenario.
    values : list or None
        The values of a list or a range.
    distribution : str or None
        ``"uniform"``, ``"normal"`` or ``"lognormal"``.
    args : tuple of float
        ``(lo, hi)``, ``(mean, std)`` or ``(mu, sigma)``.
    bounds : tuple of float or None
        Truncation of a normal / lognormal.
    """

    path: str
    values: list | None = None
    distribution: str | None = None
    args: tuple[float, ...] = ()
    bounds: tuple[float, float] | None = None

    def _cdf(self, x: float) -> float:
        if self.distribution == "normal":
            return float(ndtr((x - self.args[0]) / self.args[1]))
        if x <= 0.0:
            return 0.0
        return float(ndtr((math.log(x) - self.args[0]) / self.args[1]))

    def from_uniform(self, u: np.ndarray) -> list:
        """The parameter's values for uniforms ``u`` in [0, 1) (inverse CDF)."""
        if self.values is not None:
            idx = np.minimum((u * len(self.values)).astype(int), len(self.values) - 1)
            return [self.values[i] for i in idx]
        if self.distribution == "uniform":
            lo, hi = self.args
            return (lo + u * (hi - lo)).tolist()
        lo, hi = self.bounds if self.bounds is not None else (-math.inf, math.inf)
        p0 = self._cdf(lo) if math.isfinite(lo) else 0.0
        p1 = self._cdf(hi) if math.isfinite(hi) else 1.0
        z = ndtri(np.clip(p0 + u * (p1 - p0), 1e-300, 1.0 - 1e-16))
        x = self.args[0] + self.args[1] * z
        x = np.exp(x) if self.distribution == "lognormal" else x
        return np.clip(x, lo, hi).tolist()


@dataclass
class SweepSpec:
    """A validated ``[sweep]`` table (see the module docstring)."""

    mode: str
    parameters: list[Parameter]
    n: int | None = None
    seed: int = 0
    keep: str | int = "worst"
    objective: str | None = None
    metrics: list[str] = field(default_factory=list)
    jobs: int | None = None
    dask: bool = False
    scheduler: str | None = None
    onset: OnsetSpec | None = None

    @property
    def paths(self) -> list[str]:
        """The parameters' paths, in order."""
        return [p.path for p in self.parameters]

    def runs(self) -> list[dict[str, Any]]:
        """Every run's parameter values, ``{path: value}``, in run order.

        Grid: the first parameter varies slowest. Random / lhs: ``n`` draws from
        ``numpy.random.Generator(PCG64(seed))``, parameter by parameter.
        """
        if self.mode == "grid":
            combos = itertools.product(*[p.values for p in self.parameters])
            return [dict(zip(self.paths, c, strict=True)) for c in combos]
        rng = np.random.Generator(np.random.PCG64(self.seed))
        n = int(self.n)
        cols = []
        for p in self.parameters:
            if self.mode == "lhs":
                u = (rng.permutation(n) + rng.random(n)) / n
            else:
                u = rng.random(n)
            cols.append(p.from_uniform(u))
        return [dict(zip(self.paths, vals, strict=True)) for vals in zip(*cols, strict=True)]


def _pair(value: Any, fld: str, allowed: str) -> tuple[float, float]:
    if not isinstance(value, list) or len(value) != 2:
        raise ScenarioError(fld, value, allowed)
    return (float(validate.number(value[0], f"{fld}[0]", error=ScenarioError)),
            float(validate.number(value[1], f"{fld}[1]", error=ScenarioError)))


def _parameter(p: Any, i: int, mode: str) -> Parameter:
    fld = f"sweep.parameter[{i}]"
    validate.mapping(p, fld, ScenarioError)
    validate.check_keys(p, fld, _PARAM_KEYS, ScenarioError)
    path = p.get("path")
    parse_path(path, f"{fld}.path")
    kinds = [k for k in ("values", "start") + DISTRIBUTIONS if k in p]
    if len(kinds) != 1:
        raise ScenarioError(fld, sorted(k for k in p if k != "path"),
                            "exactly one of values, start/stop/num, " + ", ".join(DISTRIBUTIONS))
    kind = kinds[0]
    if "bounds" in p and kind not in ("normal", "lognormal"):
        raise ScenarioError(f"{fld}.bounds", p["bounds"], "bounds only with normal or lognormal")
    if any(k in p for k in ("stop", "num")) and kind != "start":
        raise ScenarioError(f"{fld}.{'stop' if 'stop' in p else 'num'}", p.get("stop", p.get(
            "num")), "stop and num only with start (a range)")
    if kind == "values":
        vals = p["values"]
        if not isinstance(vals, list) or not vals:
            raise ScenarioError(f"{fld}.values", vals, "a non-empty list of values")
        return Parameter(path, values=list(vals))
    if kind == "start":
        a = validate.table_number(p, "start", fld)
        b = validate.table_number(p, "stop", fld)
        num = validate.table_number(p, "num", fld, lo=1, hi=MAX_RUNS, integer=True)
        if num > 1 and a == b:
            raise ScenarioError(f"{fld}.stop", b, f"a value other than start ({a}) for num > 1")
        vals = np.linspace(a, b, num)
        whole = all(isinstance(p[k], int) and not isinstance(p[k], bool)
                    for k in ("start", "stop")) and np.all(vals == np.round(vals))
        return Parameter(path, values=[int(v) for v in vals] if whole else vals.tolist())
    if mode == "grid":
        raise ScenarioError(f"{fld}.{kind}", p[kind], 'a list or a range in mode = "grid" '
                            '(a distribution needs mode = "random" or "lhs")')
    if kind == "uniform":
        lo, hi = _pair(p[kind], f"{fld}.uniform", "[lo, hi] with lo < hi")
        if not lo < hi:
            raise ScenarioError(f"{fld}.uniform", p[kind], "[lo, hi] with lo < hi")
        return Parameter(path, distribution="uniform", args=(lo, hi))
    what = "[mean, std] with std > 0" if kind == "normal" else "[mu, sigma] with sigma > 0"
    a, s = _pair(p[kind], f"{fld}.{kind}", what)
    if not s > 0:
        raise ScenarioError(f"{fld}.{kind}", p[kind], what)
    bounds = None
    if "bounds" in p:
        lo, hi = _pair(p["bounds"], f"{fld}.bounds", "[lo, hi] with lo < hi")
        if not lo < hi or (kind == "lognormal" and hi <= 0):
            raise ScenarioError(f"{fld}.bounds", p["bounds"], "[lo, hi] with lo < hi"
                                + (" and hi > 0 (a lognormal is positive)"
                                   if kind == "lognormal" else ""))
        bounds = (lo, hi)
    par = Parameter(path, distribution=kind, args=(a, s), bounds=bounds)
    if bounds is not None:
        mass = par._cdf(bounds[1]) - par._cdf(bounds[0])
        if not mass > 1e-12:
            raise ScenarioError(f"{fld}.bounds", p["bounds"],
                                f"bounds that hold some of the {kind} distribution "
                                f"(probability {mass:.3g} between them)")
    return par


def sweep_from_dict(table: Mapping | None) -> SweepSpec:
    """Validate a ``[sweep]`` table.

    Raises
    ------
    ScenarioError
        Naming ``sweep.<key>`` or ``sweep.parameter[i].<key>``.

    Examples
    --------
    >>> spec = sweep_from_dict({"parameter": [{"path": "plugin[0].rho", "values": [0.98, 0.99]},
    ...                                       {"path": "plant.gain_scale", "start": 0.9,
    ...                                        "stop": 1.1, "num": 3}]})
    >>> len(spec.runs()), spec.runs()[1]
    (6, {'plugin[0].rho': 0.98, 'plant.gain_scale': 1.0})
    """
    if table is None:
        raise ScenarioError("sweep", None, "a [sweep] table with [[sweep.parameter]] entries")
    validate.mapping(table, "sweep", ScenarioError)
    validate.check_keys(table, "sweep", _KEYS, ScenarioError)
    mode = validate.choice(table.get("mode", "grid"), "sweep.mode", MODES, ScenarioError)
    raw = table.get("parameter")
    if not isinstance(raw, list) or not raw:
        raise ScenarioError("sweep.parameter", raw, "a non-empty array of tables "
                            "[[sweep.parameter]]")
    params = [_parameter(p, i, mode) for i, p in enumerate(raw)]
    paths = [p.path for p in params]
    dup = sorted({x for x in paths if paths.count(x) > 1})
    if dup:
        raise ScenarioError("sweep.parameter", dup[0], "each path once")
    n = None
    if mode == "grid":
        if "n" in table:
            raise ScenarioError("sweep.n", table["n"], 'no n in mode = "grid" (the grid has '
                                f"{math.prod(len(p.values) for p in params)} runs)")
        total = math.prod(len(p.values) for p in params)
    else:
        n = total = int(validate.table_number(table, "n", "sweep", lo=1, integer=True))
    if total > MAX_RUNS:
        raise ScenarioError("sweep.n" if mode != "grid" else "sweep.parameter", total,
                            f"at most {MAX_RUNS} runs")
    keep = table.get("keep", "worst")
    if not (keep in ("worst", "all") or (isinstance(keep, int) and not isinstance(keep, bool)
                                         and keep >= 0)):
        raise ScenarioError("sweep.keep", keep, '"worst", "all" or a number of runs >= 0 '
                            "(the N worst)")
    objective = table.get("objective")
    if objective is not None and not isinstance(objective, str):
        raise ScenarioError("sweep.objective", objective, "the name of a column of sweep.csv")
    metrics = table.get("metrics", [])
    if not isinstance(metrics, list) or not all(isinstance(m, str) for m in metrics):
        raise ScenarioError("sweep.metrics", metrics, "a list of column names of sweep.csv")
    jobs = table.get("jobs")
    if jobs is not None:
        jobs = int(validate.number(jobs, "sweep.jobs", lo=1, integer=True, error=ScenarioError))
    dask = table.get("dask", False)
    if not isinstance(dask, bool):
        raise ScenarioError("sweep.dask", dask, "true or false")
    sched = table.get("scheduler")
    if sched is not None and (not isinstance(sched, str) or "://" not in sched):
        raise ScenarioError("sweep.scheduler", sched, 'a Dask scheduler address '
                            '"tcp://HOST:PORT"')
    onset = (onset_from_dict(table["onset"], paths) if table.get("onset") is not None
             else None)
    return SweepSpec(mode, params, n, int(validate.table_number(table, "seed", "sweep", 0, lo=0,
                                                                integer=True)),
                     keep, objective, list(metrics), jobs, dask, sched, onset)

"""Sweeps and Monte Carlo studies of a scenario: design once, vary the truth.

A scenario's ``[sweep]`` table (:mod:`.spec`) names parameters by their path in the scenario
(:mod:`.paths`) with a list, a range or a distribution, combined as a grid or as seeded random
draws (Latin hypercube optional). :func:`sweep` checks every run first, then executes them
here, on a process pool or on Dask (:mod:`.execute`), one row per run (:mod:`.point`), keeps
the finished rows to resume an interrupted sweep (:mod:`.store`) and writes ``sweep.csv``,
``sweep.h5``, ``summary.json`` (:mod:`.output`; ``[sweep.onset]``: :mod:`.onset`) and
figures (:mod:`.figures`). The designs of
a run come from the design cache (:mod:`amblab.design.cache`): when only the truth varies
they are computed once per process.
"""

from .api import SweepResults, sweep
from .onset import OnsetSpec, onset_from_dict, onset_summary
from .paths import get_path, parse_path, set_path
from .spec import Parameter, SweepSpec, sweep_from_dict

__all__ = ["sweep", "SweepResults", "SweepSpec", "Parameter", "sweep_from_dict", "parse_path",
           "get_path", "set_path", "OnsetSpec", "onset_from_dict", "onset_summary"]

"""Post-run tables: named analyses computed from a run's :class:`~amblab.results.Results`.

A scenario asks for them by name (``[analysis] tables = ["name", ...]``); each is computed
after the run into ``results.tables[name]`` (in ``summary.json`` and the HDF5 file). Method
modules register their paper's tables in :data:`TABLES` at import, e.g.::

    from amblab.analysis.tables import TABLES
    TABLES["xu_force_db"] = my_table   # my_table(results) -> JSON-able dict
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

__all__ = ["TABLES", "compute_tables"]

#: table name -> ``fn(results) -> dict`` (JSON-able)
TABLES: dict[str, Callable[[Any], dict]] = {}


def compute_tables(results: Any, names: list[str]) -> dict[str, dict]:
    """Compute the named tables of a run.

    Parameters
    ----------
    results : Results
        The run.
    names : list of str
        Names registered in :data:`TABLES` (validated by the scenario loader).

    Returns
    -------
    dict
        name -> table.
    """
    return {name: TABLES[name](results) for name in names}

"""A run a block stopped (touchdown, divergence): its results up to the stop, marked.

The contract, in one place:

* :func:`amblab.sim.simulate` raises the block's error (``TouchdownError`` or
  ``SimulationError``) carrying ``exc.stop`` (the stop record: ``reason``, ``block``,
  ``plane`` or ``channel`` or ``state``, ``t_s``, ``speed_hz``) and ``exc.partial`` (the
  recorded signals of the whole ticks before the stop, the dict a whole run returns);
* the runner turns them into a :class:`~amblab.results.Results` of those ticks
  (:func:`stopped_results`: analysis windows cut at the stop, no post-run tables,
  ``meta["stopped"]`` = the stop record), attaches it as ``exc.results`` and raises the
  error again: ``amblab.run`` never returns a stopped run as if it had finished (a stop
  within the first two ticks leaves ``exc.results`` unset: nothing to write);
* ``amblab run`` writes ``exc.results`` (``results.h5`` with the attribute ``stopped`` on
  ``/meta``, ``summary.json`` with ``"stopped"``, figures), prints one line
  ``amblab: error: ...`` and exits with :data:`amblab.cli._common.EXIT_STOPPED` (3).
"""

from __future__ import annotations

import numpy as np

from .results import Results, Window

__all__ = ["stopped_results", "stop_record"]


def stop_record(exc: BaseException) -> dict | None:
    """The stop record of an error (None: not a stop)."""
    rec = getattr(exc, "stop", None)
    return dict(rec) if isinstance(rec, dict) else None


def _cut(windows: list[Window], t_end: float, dt: float) -> list[Window]:
    """The windows cut at ``t_end`` (those starting after it dropped)."""
    out = [Window(w.name, w.start_s, min(w.end_s, t_end)) for w in windows
           if w.start_s + 2 * dt <= t_end]
    return out


def stopped_results(exc: BaseException, scn, loop, out: dict, meta: dict, chans: dict,
                    units: dict, windows: list[Window]) -> Results:
    """Raise ``exc`` again with ``exc.results``: the run's :class:`Results` up to the stop.

    Parameters
    ----------
    exc : SimulationError
        The stop (with ``exc.stop``).
    scn, loop
        The run's scenario and loop.
    out : dict
        ``exc.partial``: recorded signals of the ticks before the stop, and ``"t_s"``.
    meta, chans, units : dict
        The run's ``meta`` (``"stopped"`` is added), channels and units by signal.
    windows : list of Window
        The scenario's analysis windows (cut at the stop).
    """
    n = len(out["t_s"])
    if n < 2:  # stopped at its first or second tick: nothing to write (exc.results None)
        exc.add_note(f"the run stopped after {n} whole tick(s): no results were written")
        raise exc
    meta["stopped"] = {**stop_record(exc), "run": scn.label}
    meta["n_steps_run"] = n
    t_end = n * scn.dt_s
    res = Results(time_s=out["t_s"], signals={k: out[k] for k in chans},
                  channels=chans, units=units, speed_hz=np.asarray(loop.speed_hz[:n]),
                  theta_rad=np.asarray(loop.theta_rad[:n]), scenario_toml=scn.text,
                  meta=meta, windows=_cut(windows, t_end, scn.dt_s), orders=scn.orders,
                  summary_signals=[s for s in scn.signals if s in out], tables={})
    exc.results = res
    raise exc

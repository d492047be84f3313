"""A scenario run's chunk loop: inputs by chunk -> kernel -> recorder (memory or file).

:func:`record_run` drives :func:`amblab.sim.simulate_chunks` with the loop's inputs
(:class:`amblab.runner.inputs.RunInputs`, or slices of the whole-run arrays a short run holds) and
a :class:`amblab.results.recorder.Recorder`. Where the recorded series go:

- in memory (arrays) when the run is short: ``stream=None`` and at most
  :data:`STREAM_ABOVE_TICKS` ticks, or ``stream=False``;
- otherwise to a temporary HDF5 file (``$AMBLAB_TMPDIR`` or the system's temporary
  directory; the results layout, chunked, the signals gzip compressed only with
  ``[simulation] compress = true``: :class:`amblab.results.recorder.Recorder`), read back lazily
  (:mod:`amblab.results.lazy`) and removed with the last ``Results`` reading it;
  :func:`amblab.write_results` copies it into the output directory.

The stop contract: a block that stops the run at tick ``k`` (or a non-finite state) leaves the
recorder, and the file, with the recorded ticks ``< k``; :attr:`RunRecord.end` carries the
error (not raised) and the runner hands it to :func:`amblab.results.stopped.stopped_results` (the
results up to the stop, marked, the file completed by :meth:`RunRecord.finish`, attached as
``error.results``), which raises it.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from dataclasses import dataclass

import h5py

from ..results.io import write_rest, write_root_attrs
from ..results.lazy import H5Series, H5Store, LazySignals
from ..results.recorder import BUFFER_ROWS, Recorder
from ..scenario.recording import RecordSpec
from ..sim.simulate import Chunk, RunEnd, simulate_chunks

__all__ = ["record_run", "RecordPlan", "RunRecord", "STREAM_ABOVE_TICKS", "STREAM_CHUNK_TICKS",
           "use_stream"]

#: ``stream=None``: runs longer than this many ticks record to a file (100 s at 10 kHz: the
#: recorded signals of mbc500-lqgi would take about 130 MB in memory)
STREAM_ABOVE_TICKS = 1_000_000
#: ticks per chunk of a streamed run (inputs and outputs of one chunk: about 15 MB there)
STREAM_CHUNK_TICKS = 1 << 16


def use_stream(scn, stream: bool | None) -> bool:
    """Whether a run of ``scn`` records to a file (see the module docstring)."""
    return bool(stream) if stream is not None else scn.n_steps > STREAM_ABOVE_TICKS


@dataclass(frozen=True)
class RecordPlan:
    """What :func:`record_run` reads of a run.

    Attributes
    ----------
    recording : RecordSpec
        What is kept of the ticks (:mod:`amblab.scenario.recording`).
    n_steps : int
        Ticks of the run.
    dt_s : float
        Sample time [s].
    to_file : bool
        Record to a temporary file (:func:`use_stream`).
    compress : bool
        gzip the recorded signals in the file (``[simulation] compress``).
    """

    recording: RecordSpec
    n_steps: int
    dt_s: float
    to_file: bool
    compress: bool = False

    @classmethod
    def of(cls, scn, stream: bool | None) -> RecordPlan:
        """The plan of a :class:`~amblab.scenario.Scenario`'s run (``stream`` as for
        :func:`record_run`'s callers: None, a long run records to a file)."""
        return cls(scn.recording, scn.n_steps, scn.dt_s, use_stream(scn, stream),
                   bool(getattr(scn, "compress", False)))


@dataclass
class RunRecord:
    """What a run recorded.

    Attributes
    ----------
    series : dict
        ``time_s``, ``speed_hz``, ``theta_rad`` and each recorded signal: arrays, or
        :class:`~amblab.results.lazy.H5Series` of :attr:`store`.
    store : H5Store or None
        The temporary file of a streamed run.
    end : RunEnd
        How the run ended (``end.error``: a stop, not raised).
    n_rows : int
        Recorded samples.
    """

    series: dict
    store: H5Store | None
    end: RunEnd
    n_rows: int

    def finish(self, res) -> None:
        """Write the rest of the layout (scenario, meta, analysis, tables) into the file of
        a streamed run: a complete ``results.h5``, also after a stop."""
        if self.store is None:
            return
        self.store.close()
        with h5py.File(self.store.path, "r+") as f:
            write_rest(res, f)


def record_run(plan: RecordPlan, loop, record: list[str], channels: dict, units: dict,
               progress: Callable[[int, int], None] | None = None, *,
               chunk_steps: int | None = None, buffer_rows: int | None = None) -> RunRecord:
    """Simulate a built loop chunk by chunk and record it (see the module docstring).

    Parameters
    ----------
    plan : RecordPlan
        The recording spec, ticks, sample time and whether to record to a file.
    loop : runner.Loop
        Built with ``stream=True`` (inputs by chunk) or not (whole-run arrays, sliced).
    record : list of str
        Signals to record.
    channels, units : dict
        Their channel names and units.
    progress : callable, optional
        ``progress(done_ticks, n_steps)``.
    chunk_steps, buffer_rows : int, optional
        Ticks per chunk (default 0.5 s of simulated time in memory,
        :data:`STREAM_CHUNK_TICKS` to a file) and recorded rows per write.
    """
    spec, n, dt = plan.recording, plan.n_steps, plan.dt_s
    to_file = plan.to_file
    if chunk_steps is None:
        chunk_steps = STREAM_CHUNK_TICKS if to_file else max(1, int(0.5 / dt))
    inputs = loop.inputs if loop.exo is None else None
    if inputs is not None:
        inputs.rewind()
    path = store = f = None
    if to_file:
        fd, path = tempfile.mkstemp(prefix="amblab-run-", suffix=".h5",
                                    dir=os.environ.get("AMBLAB_TMPDIR"))
        os.close(fd)
        store = H5Store(path, temporary=True)  # removed with the last Results reading it
        f = h5py.File(path, "w", track_order=True)
        write_root_attrs(f)
    try:
        rec = Recorder(spec, record, channels, units, dt, h5=f,
                       buffer_rows=buffer_rows or BUFFER_ROWS,
                       n_rows_total=None if to_file else spec.n_kept(n, dt),
                       compress=plan.compress)

        def source(k0: int, k1: int) -> Chunk:
            if inputs is not None:
                c = inputs.chunk(k0, k1)
            else:
                sl = slice(k0, k1)
                c = Chunk({k: v[sl] for k, v in loop.exo.items()}, loop.speed_hz[sl],
                          loop.theta_rad[sl],
                          None if loop.speed_meas_hz is None else loop.speed_meas_hz[sl],
                          None if loop.theta_meas_rad is None else loop.theta_meas_rad[sl])
            rec.inputs(k0, c.speed_hz, c.theta_rad)
            return c

        end = simulate_chunks(loop.program, n, source, rec, record=record, progress=progress,
                              chunk_steps=chunk_steps)
        n_rows = rec.close()
    except BaseException:  # an input error, Ctrl-C: no temporary file left behind
        if f is not None:
            f.close()
            f = None
            store.release()
            os.unlink(path)
        raise
    finally:
        if f is not None:
            f.close()
    if store is None:
        arrays = rec.arrays()
        return RunRecord(arrays, None, end, n_rows)
    series = {k: H5Series(store, k) for k in ("time_s", "speed_hz", "theta_rad")}
    series.update(LazySignals(store, record))
    return RunRecord(series, store, end, n_rows)

"""The sink of a chunked run: the recorded ticks appended to ``results.h5`` as the run goes.

:class:`Recorder` receives each chunk of ticks from :func:`amblab.sim.simulate_chunks` (the
recorded signals, and the speed and angle of the same ticks from the run's inputs), filters
and decimates them (:mod:`amblab.scenario.recording`) and appends the recorded ticks to the HDF5
datasets of the results layout (:func:`amblab.results.io.create_series`: the same dataset
names, attributes, links and dimension scales as a file written at the end; chunks of
``buffer_rows`` rows written in threads by :class:`amblab.results.h5_chunks.ChunkWriter`;
with ``compress`` shuffle + gzip, compressed there, else stored as they are, see
:class:`Recorder`). Memory: a few chunks and the filters' states,
whatever the duration. Without a file (``h5=None``) the rows go into arrays of the whole
run's length, allocated at the start.

After :meth:`Recorder.close` the file holds every recorded tick before the end (or the stop)
of the run; the runner then writes the rest of the layout (meta, analysis, tables) into it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from ..scenario.recording import Decimator, RecordSpec
from .h5_chunks import ChunkWriter
from .io import create_series

__all__ = ["Recorder", "STREAM_GZIP_LEVEL", "BUFFER_ROWS"]

#: gzip level of streamed series (1: the fastest; float64 noise compresses little more at 4)
STREAM_GZIP_LEVEL = 1
#: recorded ticks per HDF5 chunk and per write
BUFFER_ROWS = 1 << 15


class Recorder:
    """Append the recorded ticks of a chunked run to an HDF5 file (or to memory).

    Parameters
    ----------
    spec : RecordSpec
        Which ticks, and the anti-alias filter.
    names : sequence of str
        Recorded signals, in order.
    channels, units : mapping
        Signal name -> channel names / units (the datasets' attributes).
    dt_s : float
        Tick period [s] (``t_k = k dt_s``).
    h5 : h5py.File or h5py.Group, optional
        Where to create the series; None: keep them in memory (:meth:`arrays`), in arrays of
        ``n_rows_total`` rows allocated at the start.
    buffer_rows : int
        Recorded ticks per write (and per HDF5 chunk).
    n_rows_total : int, optional
        (In memory.) The number of recorded ticks of the whole run.
    compress : bool
        (To a file.) shuffle + gzip every series (``[simulation] compress = true``); by
        default none, as a run written at its end stores them: gzip shrank the float64
        signals of mbc500-lqgi with noise only to 0.81-0.85 of their size, and cost about
        25 ms (zlib) or 2.5 ms (ISA-L) per MB written and 3-4 ms per MB at every read by the
        summary and the figures (an hour: 5.5 GB, read about ten times); the time, speed
        and angle (9-200x smaller) cost more to read inflated than the signals plain.
    """

    def __init__(self, spec: RecordSpec, names: Sequence[str], channels: Mapping,
                 units: Mapping, dt_s: float, h5=None, buffer_rows: int = BUFFER_ROWS,
                 n_rows_total: int | None = None, compress: bool = False) -> None:
        self.spec, self.names, self.dt = spec, list(names), float(dt_s)
        self.widths = {n: len(channels[n]) for n in self.names}
        self.buffer_rows = max(1, int(buffer_rows))
        self.filters = {n: Decimator(spec, w) for n, w in self.widths.items()}
        self.ds = None
        if h5 is not None:
            gz = {"compression": "gzip", "compression_opts": STREAM_GZIP_LEVEL,
                  "shuffle": True}
            layout = {"time_s": 0, "speed_hz": 0, "theta_rad": 0, **self.widths}
            self.ds = create_series(h5, layout, channels, units, gz if compress else {},
                                    self.buffer_rows)
            self._writer = ChunkWriter(self.ds, self.buffer_rows,
                                       STREAM_GZIP_LEVEL if compress else None)
        self._mem = None
        if h5 is None:
            total = int(n_rows_total or 0)
            self._mem = {k: np.zeros((total,) if self.widths.get(k) is None
                                     else (total, self.widths[k])) for k in self._keys()}
        self.n_rows = 0      # rows written (or kept)
        self.n_ticks = 0     # ticks seen
        self._speed = self._theta = None

    def _keys(self) -> list[str]:
        return ["time_s", "speed_hz", "theta_rad", *self.names]

    def inputs(self, k0: int, speed_hz: np.ndarray, theta_rad: np.ndarray) -> None:
        """The speed [Hz] and angle [rad] of the chunk that starts at tick ``k0``."""
        self._k0, self._speed, self._theta = k0, speed_hz, theta_rad

    def __call__(self, k0: int, k1: int, signals: Mapping[str, np.ndarray]) -> None:
        """Take ticks ``k0 .. k1 - 1`` (the sink of :func:`~amblab.sim.simulate_chunks`)."""
        if k0 != self.n_ticks:
            raise ValueError(f"ticks arrive in order: expected {self.n_ticks}, got {k0}")
        keep = self.spec.keep(k0, k1, self.dt)
        off = k0 - self._k0  # the inputs' chunk starts at _k0 (the same chunk: off = 0)
        rows = {"time_s": (k0 + keep) * self.dt,
                "speed_hz": self._speed[off + keep], "theta_rad": self._theta[off + keep]}
        for name in self.names:
            rows[name] = self.filters[name](np.asarray(signals[name]))[keep]
        self.n_ticks = k1
        if keep.size == 0:
            return
        if self._mem is not None:  # straight into the run's arrays
            for key, val in rows.items():
                self._mem[key][self.n_rows : self.n_rows + keep.size] = val
            self.n_rows += keep.size
            return
        self._writer.append(rows)
        self.n_rows = self._writer.n_rows

    def close(self) -> int:
        """Write what the buffer holds; returns the number of recorded rows."""
        if self.ds is not None:
            self.n_rows = self._writer.close()
            self.ds["time_s"].file.flush()
        return self.n_rows

    def arrays(self) -> dict[str, np.ndarray]:
        """The recorded series held in memory (``h5=None``): the rows recorded (all of them,
        or those before a stop)."""
        return {k: (v if v.shape[0] == self.n_rows else v[: self.n_rows])
                for k, v in self._mem.items()}

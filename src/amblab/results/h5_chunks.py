"""Append rows to chunked, shuffled + gzip-compressed HDF5 datasets, compressing in threads.

HDF5's own filter pipeline compresses a chunk on the writing thread while nothing else runs
(h5py holds its lock, the simulation kernel waits): for a long run the gzip of the recorded
signals took about three times the simulation. :class:`ChunkWriter` cuts the rows into whole
chunks, applies the datasets' filters itself - HDF5's byte shuffle (byte ``j`` of every element,
then byte ``j + 1``, ...) and zlib ``compress`` (what HDF5's deflate filter writes) - in a
thread pool (zlib releases the GIL: compression overlaps the kernel) and writes the compressed
chunks with ``write_direct_chunk``. The file is an ordinary chunked, shuffle + gzip file: any
HDF5 reader (h5py, MATLAB, netCDF / xarray) decompresses it with its usual filters.

The deflate stream is written by ISA-L (the ``isal`` package, extra ``fast``) when it is
installed: the same zlib format (RFC 1950/1951, what HDF5's deflate filter and zlib inflate),
about ten times faster than zlib at level 1 for the recorded float64 signals (2.5 ms against
25 ms per 1 MB chunk here, compressed to 0.818 against 0.813 of their size); without it,
zlib. The bytes of the compressed chunks differ between the two, the values they hold do not.
"""

from __future__ import annotations

import zlib
from collections import deque
from concurrent.futures import Future, ThreadPoolExecutor
from types import ModuleType

import numpy as np

from ..diskspace import APPEND_MARGIN_BYTES, ensure_space
from ..errors import ConfigError

__all__ = ["ChunkWriter", "pack_chunk", "deflate_codec", "CODECS"]

#: the deflate writers :func:`deflate_codec` knows, fastest first
CODECS = ("isal", "zlib")


def deflate_codec(name: str = "auto") -> ModuleType:
    """The module whose ``compress(data, level)`` writes the chunks' zlib streams.

    Parameters
    ----------
    name : {"auto", "isal", "zlib"}
        ``"auto"``: ISA-L (``isal.isal_zlib``) if it is installed, else ``zlib``.

    Raises
    ------
    ConfigError
        For another name, or ``"isal"`` when it is not installed.
    """
    if name not in ("auto", *CODECS):
        raise ConfigError("codec", name, '"auto", "isal" or "zlib"')
    if name == "zlib":
        return zlib
    try:
        from isal import isal_zlib
    except ImportError:
        if name == "isal":
            raise ConfigError("codec", name, '"zlib" or "auto" (the package isal is not '
                              'installed: pip install "amblab[fast]")') from None
        return zlib
    return isal_zlib


def pack_chunk(block: np.ndarray, rows: int, level: int, codec: ModuleType = zlib) -> bytes:
    """One chunk of ``rows`` rows (zero-padded) through HDF5's shuffle and deflate filters.

    Parameters
    ----------
    block : ndarray, (m,) or (m, width), m <= rows
        float64 rows of the chunk.
    rows : int
        Rows per chunk of the dataset.
    level : int or None
        zlib level (ISA-L's levels are 0 to 3: a higher one is taken as 3); None: a dataset
        without filters, the chunk's bytes as they are.
    codec : module
        :func:`deflate_codec`'s ``zlib`` or ``isal.isal_zlib``.
    """
    a = np.asarray(block, dtype=np.float64)
    if a.shape[0] < rows:
        a = np.concatenate([a, np.zeros((rows - a.shape[0], *a.shape[1:]))])
    a = np.ascontiguousarray(a)
    if level is None:
        return a.tobytes()
    shuffled = a.view(np.uint8).reshape(-1, a.itemsize).T.tobytes()
    if codec is not zlib:
        level = min(int(level), 3)
    return codec.compress(shuffled, level)


class ChunkWriter:
    """Append rows to datasets of ``rows``-row chunks (see the module docstring).

    Parameters
    ----------
    datasets : dict
        Name -> ``h5py.Dataset``: float64, extendable along axis 0, chunks of ``rows`` rows
        (the whole width), filters shuffle then gzip.
    rows : int
        Rows per chunk.
    level : int, None or dict
        gzip level (the datasets' ``compression_opts``); None: datasets without filters;
        a dict: name -> level or None, dataset by dataset.
    workers : int
        Compression threads.
    codec : {"auto", "isal", "zlib"}
        The deflate writer (:func:`deflate_codec`).
    """

    def __init__(self, datasets: dict, rows: int, level: int | None | dict, workers: int = 2,
                 codec: str = "auto") -> None:
        self.ds, self.rows = datasets, int(rows)
        self.levels = (dict(level) if isinstance(level, dict)
                       else {k: level for k in datasets})
        self.codec = deflate_codec(codec)
        self._pool = ThreadPoolExecutor(max_workers=workers)
        self._workers = workers
        self._buf: dict[str, list[np.ndarray]] = {k: [] for k in datasets}
        self._held = 0
        self._pending: deque[tuple[int, int, dict[str, Future]]] = deque()
        self._next_chunk = 0
        self.n_rows = 0  # rows appended

    def append(self, block: dict[str, np.ndarray]) -> None:
        """Append the same number of rows to every dataset (``block[name]``)."""
        m = next(iter(block.values())).shape[0]
        if m == 0:
            return
        for k, v in block.items():
            self._buf[k].append(v)
        self._held += m
        self.n_rows += m
        while self._held >= self.rows:
            self._submit(self.rows)
        while len(self._pending) > 2 * self._workers:
            self._write_oldest()

    def _submit(self, m: int) -> None:
        futures = {}
        for k, parts in self._buf.items():
            whole = parts[0] if len(parts) == 1 else np.concatenate(parts)
            rest = whole[m:]
            self._buf[k] = [rest] if rest.shape[0] else []
            futures[k] = self._pool.submit(pack_chunk, np.array(whole[:m]), self.rows,
                                           self.levels[k], self.codec)
        self._held -= m
        self._pending.append((self._next_chunk, m, futures))
        self._next_chunk += 1

    def _write_oldest(self) -> None:
        i, m, futures = self._pending.popleft()
        end = i * self.rows + m
        data = {k: fut.result() for k, fut in futures.items()}
        # HDF5 does not survive a refused write (amblab.diskspace): the room checked first
        f = next(iter(self.ds.values())).file
        ensure_space(f.filename, sum(len(b) for b in data.values()) + APPEND_MARGIN_BYTES,
                     f"the recording {f.filename}")
        for k in futures:
            ds = self.ds[k]
            if ds.shape[0] < end:
                ds.resize(end, axis=0)
            offset = (i * self.rows,) + (0,) * (ds.ndim - 1)
            ds.id.write_direct_chunk(offset, data[k], 0)

    def close(self) -> int:
        """Write the last (partial) chunk and everything pending; returns the rows written."""
        try:
            if self._held:
                self._submit(self._held)
            while self._pending:
                self._write_oldest()
        finally:
            self._pool.shutdown(wait=True, cancel_futures=True)
        return self.n_rows

"""The recording's chunk writer: ISA-L and zlib streams that HDF5's own filters read back.

The reference is HDF5 itself: a dataset written by ``ChunkWriter`` (its shuffle and deflate
applied in Python, the chunks written raw) is read with h5py, i.e. through the library's
shuffle and deflate filters, and must give the rows appended, bit for bit; and the raw chunk
decompressed by ``zlib`` (the reference inflate) and unshuffled gives the same bytes.
"""

from __future__ import annotations

import zlib

import h5py
import numpy as np
import pytest

from amblab.errors import ConfigError
from amblab.results.h5_chunks import ChunkWriter, deflate_codec, pack_chunk
from amblab.results.io import create_series


def _write(path, codec: str, rows: int = 512, n: int = 1900):
    rng = np.random.default_rng(7)
    data = {"time_s": np.arange(n) * 1e-4, "speed_hz": np.full(n, 200.0),
            "theta_rad": np.cumsum(rng.random(n)), "y": rng.standard_normal((n, 4))}
    with h5py.File(path, "w") as f:
        gz = {"compression": "gzip", "compression_opts": 1, "shuffle": True}
        ds = create_series(f, {"time_s": 0, "speed_hz": 0, "theta_rad": 0, "y": 4},
                           {"y": list("abcd")}, {"y": ["V"] * 4}, gz, rows)
        w = ChunkWriter(ds, rows, 1, workers=2, codec=codec)
        for a in range(0, n, 300):  # appends that do not fall on chunk boundaries
            w.append({k: v[a:a + 300] for k, v in data.items()})
        assert w.close() == n
    return data


@pytest.mark.parametrize("codec", ["isal", "zlib", "auto"])
def test_chunks_read_back_through_hdf5_filters(tmp_path, codec):
    path = tmp_path / f"{codec}.h5"
    data = _write(path, codec)
    with h5py.File(path, "r") as f:
        for k, v in data.items():
            ds = f[f"signals/{k}"]
            assert ds.compression == "gzip" and ds.shuffle
            assert np.array_equal(ds[()], v), k  # HDF5's inflate + unshuffle


def test_isal_stream_is_a_zlib_stream():
    """The chunk ISA-L writes inflates with zlib to the shuffled bytes of the rows."""
    rng = np.random.default_rng(3)
    block = rng.standard_normal((1000, 4))
    raw = zlib.decompress(pack_chunk(block, 1024, 1, deflate_codec("isal")))
    padded = np.concatenate([block, np.zeros((24, 4))])
    shuffled = padded.view(np.uint8).reshape(-1, 8).T.tobytes()  # HDF5's byte shuffle
    assert raw == shuffled
    assert raw == zlib.decompress(pack_chunk(block, 1024, 1, deflate_codec("zlib")))


def test_auto_takes_isal_when_installed_and_unknown_codec_refused():
    assert deflate_codec("auto").__name__ == "isal.isal_zlib"
    assert deflate_codec("zlib") is zlib
    with pytest.raises(ConfigError, match="codec"):
        deflate_codec("lzf")


@pytest.mark.parametrize("compress", [False, True])
def test_recorder_stores_signals_plain_unless_compress(tmp_path, compress):
    """A recording's series without filters by default (``[simulation] compress`` off, as a
    run written at its end), shuffle + gzip with it; the rows read back through HDF5 are the
    ticks given, bit for bit."""
    from amblab.results.recorder import Recorder
    from amblab.scenario.recording import RecordSpec

    rng = np.random.default_rng(5)
    n, dt = 2500, 1e-4
    y = rng.standard_normal((n, 2))
    theta = np.cumsum(np.full(n, 2 * np.pi * 200.0 * dt))
    path = tmp_path / "rec.h5"
    with h5py.File(path, "w") as f:
        rec = Recorder(RecordSpec(), ["y"], {"y": ["a", "b"]}, {"y": ["m", "m"]}, dt, h5=f,
                       buffer_rows=256, compress=compress)
        for k0 in range(0, n, 700):
            k1 = min(n, k0 + 700)
            rec.inputs(k0, np.full(k1 - k0, 200.0), theta[k0:k1])
            rec(k0, k1, {"y": y[k0:k1]})
        assert rec.close() == n
    with h5py.File(path, "r") as f:
        ds = f["signals/y"]
        assert (ds.compression, ds.shuffle) == (("gzip", True) if compress else (None, False))
        assert ds.chunks == (256, 2)
        for name in ("time_s", "speed_hz", "theta_rad"):
            assert f[name].compression == ("gzip" if compress else None)
        assert np.array_equal(ds[()], y)
        assert np.array_equal(f["theta_rad"][()], theta)
        assert np.array_equal(f["time_s"][()], np.arange(n) * dt)

"""The C engine (the loop as C compiled at run time) against the numba engine.

Every block kind's loop (tests/_block_cases.py) runs on both engines: every signal at every
tick and the state after the run are equal bit for bit (``np.array_equal``), also when the
run is split into chunks. The stops (a touchdown, a diverged signal, a non-finite state) stop
both at the same tick with the same record. With the compiler hidden from the ``PATH``,
``engine="auto"`` runs numba and ``engine="c"`` says what is missing.
"""

from __future__ import annotations

import control
import numpy as np
import pytest

from _block_cases import CASES, DT, N
from amblab.errors import ConfigError, SimulationError, TouchdownError
from amblab.sim import LoopBuilder, c_engine, simulate
from amblab.sim.blocks import BLOCKS
from amblab.sim.simulate import (
    Chunk,
    _exo_index,
    _exo_rows,
    engine_for,
    initial_state,
    run_ticks,
    simulate_chunks,
)


def _all_signals(prog, exo, speed, theta, n, engine, chunk=None):
    """Every signal of ``n`` ticks on ``engine`` (``run_ticks`` in chunks of ``chunk``
    ticks, each with its own arrays: ``row0`` = the chunk's first tick) and the state."""
    exo_idx = _exo_index(prog)
    rec_idx = np.arange(prog.n_signals, dtype=np.int64)
    rec = np.zeros((n, len(rec_idx)))
    sim = initial_state(prog)
    sp = np.ascontiguousarray(np.broadcast_to(np.asarray(speed, float), (n,)))
    th = np.ascontiguousarray(np.broadcast_to(np.asarray(theta, float), (n,)))
    ex = _exo_rows(prog, exo, 0, n)
    step = chunk or n
    for k0 in range(0, n, step):
        k1 = min(n, k0 + step)
        part = np.zeros((k1 - k0, len(rec_idx)))
        status = run_ticks(prog, k0, k1, 0.0, sim, ex[k0:k1], exo_idx, sp[k0:k1], th[k0:k1],
                           sp[k0:k1], th[k0:k1], rec_idx, part, np.zeros(prog.scratch_size + 8),
                           1000, row0=k0, engine=engine)
        assert status == 0
        rec[k0:k1] = part
    return rec, sim.state, sim.sig


@pytest.mark.parametrize("case", sorted(CASES))
def test_c_engine_equals_numba_bit_for_bit(case):
    b, exo, speed, theta = CASES[case]()
    prog = b.build()
    rec_n, x_n, sig_n = _all_signals(prog, exo, speed, theta, N, "numba")
    rec_c, x_c, sig_c = _all_signals(prog, exo, speed, theta, N, "c", chunk=1100)
    assert np.array_equal(rec_c, rec_n)
    assert np.array_equal(x_c, x_n)
    assert np.array_equal(sig_c, sig_n)
    # a real run: the block's output moved (the state too, for a kind with state)
    y = prog.index("y")
    assert np.any(rec_n[:, y] != 0) and np.all(np.isfinite(rec_n))


@pytest.mark.parametrize("case", ["saturation", "slew", "quantize", "touchdown", "divergence"])
def test_linearized_blocks_equal(case):
    """Certification runs the nonlinear kinds switched off (``linearized``: the identity,
    the stops off); the C of the switched-off piece is the numba step's."""
    from amblab.sim.certify import linearized

    b, exo, speed, theta = CASES[case]()
    prog = linearized(b.build())
    pc = prog.pieces[0]
    assert BLOCKS[pc.kind].layout.unpack(pc)["active"] == 0   # the switch field: off
    rec_n, x_n, _ = _all_signals(prog, exo, speed, theta, N, "numba")
    rec_c, x_c, _ = _all_signals(prog, exo, speed, theta, N, "c")
    assert np.array_equal(rec_c, rec_n) and np.array_equal(x_c, x_n)
    u, y = prog.index("u"), prog.index("y")
    if case in ("saturation", "slew", "quantize"):   # off: the identity
        assert np.array_equal(rec_c[:, y], rec_c[:, u])


def test_the_library_is_cached_in_the_kernel_folder():
    b, exo, speed, theta = CASES["lti"]()
    prog = b.build()
    eng = c_engine.c_engine(prog)
    assert eng.path.exists() and eng.path.with_suffix(".c").exists()
    c_engine._MEMO.clear()
    again = c_engine.c_engine(b.build())   # a new program of the same arrays: loaded
    assert again.path == eng.path and not again.compiled
    # the source is the loop's: the lti block by name, the state vector X
    src = eng.path.with_suffix(".c").read_text()
    assert "/* C (lti) */" in src and "X[" in src


def test_stops_equal_across_engines():
    """A touchdown and a non-finite state: the same tick, the same stop record and the same
    record of the ticks before, on both engines, at the tick the loop's arithmetic gives."""

    b = LoopBuilder(DT)   # the touchdown block case's kinds: its kernel serves
    b.signal("x", 1)
    b.touchdown("planes", ["x", "x"], np.eye(2), clearance_m=[1e-3], planes=["A"])
    prog = b.build()
    n = 120_000
    ramp = (np.arange(n) * 1e-8)[:, None]   # x_k = k 1e-8 m
    out = {}
    for eng in ("c", "numba"):
        with pytest.raises(TouchdownError) as exc:
            simulate(prog, n, exo={"x": ramp}, engine=eng, chunk_steps=50_000)
        out[eng] = exc.value
    assert out["c"].stop == out["numba"].stop and out["c"].stop["reason"] == "touchdown"
    assert np.array_equal(out["c"].partial["planes"], out["numba"].partial["planes"])
    # 2 x^2 > 1e-6 first at x = 7.0711e-4: tick 70711 of x_k = k 1e-8
    assert round(out["c"].stop["t_s"] / DT) == 70711
    assert len(out["c"].partial["planes"]) == 70711

    b = LoopBuilder(DT)
    b.signal("f", 1)
    b.lti("G", control.ss([[1.5]], [[1.0]], [[1.0]], [[0.0]], DT), u="f", y="x")
    prog = b.build()
    n = 5000   # 1.5^k overflows past k = 1750: the check every 1000 ticks sees it at 2000
    errs = {}
    for eng in ("c", "numba"):
        with pytest.raises(SimulationError) as exc:
            simulate(prog, n, exo={"f": np.ones((n, 1))}, engine=eng)
        errs[eng] = exc.value
    assert errs["c"].stop == errs["numba"].stop
    assert errs["c"].stop["reason"] == "non-finite" and errs["c"].stop["block"] == "G"
    assert abs(errs["c"].stop["t_s"] - 2000 * DT) < 1e-12
    assert np.array_equal(errs["c"].partial["x"], errs["numba"].partial["x"])


def test_chunked_stream_equals_one_call():
    """``simulate_chunks`` on C (chunks of 777 ticks, arrays per chunk) equals ``simulate``
    on numba in one call."""
    b, exo, speed, theta = CASES["resonator"]()
    prog = b.build()
    ref = simulate(prog, N, exo=exo, speed_hz=speed, theta_rad=theta, engine="numba",
                   record=["y", "u"])
    got = {"y": [], "u": [], "t_s": []}

    def source(k0, k1):
        return Chunk({k: v[k0:k1] for k, v in exo.items()}, np.full(k1 - k0, speed),
                     np.full(k1 - k0, theta))

    def sink(k0, k1, sig):
        for k, v in sig.items():
            got[k].append(v.copy())

    end = simulate_chunks(prog, N, source, sink, record=["y", "u", "t_s"], chunk_steps=777,
                          engine="c")
    assert end.n_done == N and end.error is None
    for k in ("y", "u"):
        assert np.array_equal(np.vstack(got[k]), ref[k])
    assert np.array_equal(np.vstack(got["t_s"])[:, 0], np.arange(N) * DT)   # t_k = k dt


def test_without_a_compiler_auto_runs_numba(tmp_path, monkeypatch):
    """The compiler hidden: the PATH is an empty folder, no $CC."""
    b, exo, speed, theta = CASES["gain"]()
    prog = b.build()
    ref = simulate(prog, N, exo=exo, engine="c")
    monkeypatch.setenv("PATH", str(tmp_path))
    monkeypatch.delenv("CC", raising=False)
    monkeypatch.delenv("AMBLAB_ENGINE", raising=False)
    assert c_engine.find_cc() is None
    fresh = b.build()
    assert engine_for(fresh, N) == "numba"
    assert engine_for(fresh, 10 ** 9) == "numba"   # even a long run
    out = simulate(fresh, N, exo=exo)
    assert all(np.array_equal(out[k], ref[k]) for k in ref)
    c_engine._MEMO.clear()
    with pytest.raises(ConfigError, match="cc or gcc"):
        simulate(b.build(), N, exo=exo, engine="c")


def test_engine_choice(monkeypatch):
    b, exo, speed, theta = CASES["gain"]()
    prog = b.build()
    monkeypatch.delenv("AMBLAB_KERNEL", raising=False)
    monkeypatch.setenv("AMBLAB_ENGINE", "numba")
    assert engine_for(prog, 10 ** 9) == "numba"
    monkeypatch.setenv("AMBLAB_ENGINE", "c")
    assert engine_for(prog, 1) == "c"
    assert engine_for(prog, 1, engine="numba") == "numba"   # the keyword wins
    monkeypatch.setenv("AMBLAB_ENGINE", "gpu")
    with pytest.raises(ConfigError, match="AMBLAB_ENGINE"):
        engine_for(prog, 1)
    monkeypatch.delenv("AMBLAB_ENGINE")
    with pytest.raises(ConfigError, match="engine"):
        simulate(prog, 10, exo={"u": exo["u"][:10]}, engine="fortran")
    assert engine_for(prog, 10 ** 9) == "c"                       # long: C
    assert engine_for(prog, 10 ** 9, kernel="specialized") == "numba"  # a numba kernel named


_COLD_RULE = """
import control
import numpy as np
from amblab.sim import LoopBuilder, c_engine
from amblab.sim.simulate import C_COLD_COMPILES, engine_for

def loop(n, kind, k=2.0):
    # an n-state controller (dense matrices: the same storage variant, the same kinds);
    # the state count makes another structure, k (not 0 or 1) only other coefficients
    b = LoopBuilder(1e-3)
    b.signal("r", 1)
    b.plant("P", control.tf([1.0], [1.0, 1.0]), u="u", y="y")
    b.sum("e", [("r", 1.0), ("y", -1.0)])
    if kind == "lti":
        b.lti("C", control.ss(np.full((n, n), 0.5 / n), np.ones((n, 1)),
                              np.full((1, n), 0.2), [[k]], 1e-3), u="e", y="u")
    else:
        b.gain("C", [[k]], u="e", y="u")
    return b.build()

seen = []
for i in range(C_COLD_COMPILES):         # new structures of one set of kinds: C, compiled
    prog = loop(1 + i, "lti")
    seen.append(engine_for(prog, 100))
    assert c_engine.c_engine(prog).compiled
print(" ".join(seen))
print(c_engine.compiles_done(), engine_for(loop(20, "lti"), 100),
      engine_for(loop(1, "lti", k=5.0), 100), engine_for(loop(1, "gain"), 100))
"""


def test_the_c_engine_is_taken_for_the_first_programs_of_each_kinds(tmp_path):
    """``engine="auto"`` with numba's kernels not compiled (a fresh kernel folder, a new
    process): C for the first ``C_COLD_COMPILES`` new structures of one set of block kinds,
    then numba (one kernel for all the programs of those kinds); new coefficients of a
    structure already built are C (its library reads them at run time); a program of other
    kinds is still C: the count is per kinds, not per process."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    from amblab.sim.simulate import C_COLD_COMPILES

    env = dict(os.environ, AMBLAB_CACHE_DIR=str(tmp_path / "cache"),
               PYTHONPATH=str(Path(__file__).resolve().parents[1] / "src"))
    for var in ("AMBLAB_ENGINE", "AMBLAB_KERNEL"):
        env.pop(var, None)
    res = subprocess.run([sys.executable, "-c", _COLD_RULE], env=env, capture_output=True,
                         text=True, check=True, timeout=600)
    first, last = res.stdout.strip().splitlines()[-2:]
    assert first.split() == ["c"] * C_COLD_COMPILES
    assert last.split() == [str(C_COLD_COMPILES), "numba", "c", "c"]


def test_read_only_inputs_run_the_kernel_compiled_for_writable_ones():
    """numba types a read-only array apart (another compilation of the kernel): the engine
    hands the kernel writable copies of read-only inputs (a ``broadcast_to`` view), so the
    signatures of the kernel stay those of writable arrays and the record is the same."""
    from numba.types import Array

    from amblab.sim import kernel as K

    b, exo, speed, theta = CASES["sched_gain"]()     # an array speed: a read-only view
    prog = b.build()
    sp = np.broadcast_to(np.asarray(speed, float), (N,))
    assert not sp.flags.writeable
    rec_ro, x_ro, _ = _all_signals(prog, exo, sp, theta, N, "numba")
    kern = K.kernel_of(prog)
    sigs = list(kern.signatures)
    assert sigs and all(t.mutable for sig in sigs for t in sig if isinstance(t, Array))
    rec_w, x_w, _ = _all_signals(prog, exo, np.array(sp), theta, N, "numba")
    assert list(kern.signatures) == sigs
    assert np.array_equal(rec_ro, rec_w) and np.array_equal(x_ro, x_w)

"""Run a built :class:`~amblab.sim.program.Program` with the compiled kernel."""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError, SignalError, SimulationError
from . import kernel as K
from .blocks import BLOCKS
from .built import Program

__all__ = ["simulate", "simulate_chunks", "Chunk", "RunEnd", "SimState", "initial_state",
           "run_ticks", "engine_run", "stop_error", "engine_for", "SPECIALIZE_ABOVE", "C_ABOVE",
           "C_COLD_COMPILES", "ENGINES"]

CHECK_EVERY = 1000  # ticks between checks of the state for NaN/inf
#: ``kernel="auto"`` specializes runs of at least this many piece-ticks (ticks x pieces):
#: there the compilation (seconds to a minute, once per structure) pays for itself
SPECIALIZE_ABOVE = 500_000_000
#: the engines: ``"c"`` (:mod:`amblab.sim.c_engine`), ``"numba"`` (the kernels of
#: :mod:`amblab.sim.kernel` and :mod:`amblab.sim.specialize`), ``"auto"`` (:func:`engine_for`)
ENGINES = ("auto", "c", "numba")
#: ``engine="auto"`` takes the C engine for calls of at least this many piece-ticks even
#: where numba's kernel is compiled: the C compile (0.15-0.8 s) pays for itself there
C_ABOVE = 4_000_000
#: ``engine="auto"``, numba's kernel of the program's kinds not compiled yet: the C engine
#: for the first this many programs of those kinds (the same opcodes) a process compiles,
#: then numba's kernel (compiled once per machine, for every program of those kinds: a sweep
#: of new programs does not compile one library per run). Counted per kinds, not per
#: process: a process that runs programs of many kinds (a session of scenarios, a test
#: suite) compiles a library of each (0.15-0.8 s) instead of a numba kernel of each kinds
#: (seconds each) once it has compiled this many libraries of any kinds
C_COLD_COMPILES = 8


@dataclass
class SimState:
    """Explicit state of a run between chunks: block states and the signal vector."""

    state: np.ndarray
    sig: np.ndarray


def initial_state(prog: Program, initial: Mapping[str, np.ndarray] | None = None) -> SimState:
    """Zero initial state, optionally with the state of named blocks set.

    Parameters
    ----------
    prog : Program
    initial : mapping, optional
        Block name -> initial state vector (its length must match the block's states, in
        the order of the block's split pieces).
    """
    st = prog.arrays["state0"].copy()
    for name, x0 in (initial or {}).items():
        if name not in prog.state_slices:
            raise ConfigError("initial", name, f"a block with state, one of "
                              f"{sorted(prog.state_slices)}")
        x0 = np.asarray(x0, float).ravel()
        pos = 0
        for a, b in prog.state_slices[name]:
            st[a:b] = x0[pos : pos + (b - a)]
            pos += b - a
    return SimState(st, np.zeros(prog.n_signals))


def _cc_on_path() -> str | None:
    """The C compiler of the current ``PATH`` and ``$CC`` (looked up once per value)."""
    key = (os.environ.get("PATH", ""), os.environ.get("CC", ""))
    if key not in _CC:
        from .c_engine import find_cc

        _CC[key] = find_cc()
    return _CC[key]


_CC: dict[tuple[str, str], str | None] = {}
_NUMBA_READY: dict[tuple, bool] = {}


def _numba_ready(prog: Program) -> bool:
    """True when numba's generic kernel of the program's kinds is compiled in this process
    or in numba's cache on disk (loading it is a fraction of a second)."""
    key = K.program_opcodes(prog)
    if key >= K.all_opcodes():
        key = None
    disp = K._KERNELS.get(key)
    if disp is not None and getattr(disp, "signatures", None):
        return True  # compiled (or loaded) in this process
    from .kernel_files import kernel_folder

    folder = kernel_folder()
    if (key, folder) not in _NUMBA_READY:  # looked up once per process and kernel folder
        ready = False                      # (the engine asks on every call)
        if (folder / f"g_{K.source_tag(key)}.py").exists():
            disp = K.kernel_for(key)  # imported, not compiled
            index = getattr(getattr(getattr(disp, "_cache", None), "_cache_file", None),
                            "_index_path", None)
            ready = bool(index) and os.path.exists(index)
        _NUMBA_READY[(key, folder)] = ready
    return _NUMBA_READY[(key, folder)]


def engine_for(prog: Program, n_ticks: int, engine: str = "auto", kernel: str = "auto"
               ) -> str:
    """The engine a run of ``n_ticks`` takes: ``"c"`` or ``"numba"``.

    ``engine`` ``"auto"`` (or ``$AMBLAB_ENGINE``): numba if a numba kernel is named
    (``kernel`` ``"generic"`` / ``"specialized"``) or no C compiler is found; else C where
    the program's library is built (this process or on disk) or for a call of at least
    :data:`C_ABOVE` piece-ticks, numba where its kernel of the program's kinds is compiled
    (this process or on disk), C while this process has compiled fewer than
    :data:`C_COLD_COMPILES` libraries of programs of the same kinds (opcodes), numba
    after. Both engines compute the same
    operations in the same order: the results are bit-identical.
    """
    if engine not in ENGINES:
        raise ConfigError("engine", engine, '"auto", "c" or "numba"')
    if engine == "auto":
        engine = os.environ.get("AMBLAB_ENGINE", "auto") or "auto"
        if engine not in ENGINES:
            raise ConfigError("AMBLAB_ENGINE", engine, '"auto", "c" or "numba"')
    if engine != "auto":
        return engine
    if kernel != "auto" or os.environ.get("AMBLAB_KERNEL", "auto") != "auto":
        return "numba"
    cc = _cc_on_path()
    if prog.__dict__.get("_c_refused") or cc is None:
        return "numba"
    from .c_engine import compiles_done, is_cached

    if int(n_ticks) * len(prog.pieces) >= C_ABOVE or is_cached(prog, cc):
        return "c"
    if _numba_ready(prog):
        return "numba"
    return "c" if compiles_done(prog) < C_COLD_COMPILES else "numba"


def _c_run(prog: Program, engine: str):
    """The C engine of a program, or None for numba (``engine`` ``"auto"``: a program the C
    engine cannot run is remembered and runs on numba; ``"c"``: its error is raised)."""
    from .c_engine import c_engine

    try:
        return c_engine(prog, _cc_on_path())
    except (ConfigError, SimulationError) as exc:
        if engine == "c":
            raise
        prog.__dict__["_c_refused"] = str(exc)
        return None


def run_ticks(prog: Program, k0: int, k1: int, t_base: float, sim: SimState, exo, exo_idx,
              speed, theta, speed_meas, theta_meas, rec_idx, rec, scratch,
              check_every: int, info: np.ndarray | None = None, row0: int = 0,
              kern=None, engine: str = "auto") -> int:
    """One call of the engine over ticks ``k0 <= k < k1`` (see ``run_kernel``).

    Returns the kernel's status (0: every tick ran); ``info`` (int64, ``K.INFO_SIZE``)
    receives the tick, piece and details of a stop. The arrays ``exo``, ``speed``, ...,
    ``rec`` hold tick ``k`` at row ``k - row0`` (0: whole-run arrays). ``kern``: a generic
    numba kernel (default :func:`~amblab.sim.kernel.kernel_of` the program: the kernel of
    the block kinds it uses). ``engine``: ``"auto"``, ``"c"`` or ``"numba"``
    (:func:`engine_for`; a given ``kern`` is numba).
    """
    return engine_run(prog, k1 - k0, engine, kern)(
        k0, k1, t_base, sim, exo, exo_idx, speed, theta, speed_meas, theta_meas, rec_idx, rec,
        scratch, check_every, info, row0)


def engine_run(prog: Program, n_ticks: int, engine: str = "auto", kern=None
               ) -> Callable[..., int]:
    """:func:`run_ticks` of ``prog`` with its engine chosen once, for calls of ``n_ticks``
    ticks: ``run(k0, k1, t_base, sim, exo, exo_idx, speed, theta, speed_meas, theta_meas,
    rec_idx, rec, scratch, check_every, info=None, row0=0) -> status``.

    For a caller that makes many short calls of one program (the tick maps: one call per
    state): the choice (:func:`engine_for`) and the C library's look-up are made once, not
    per call; each call computes what :func:`run_ticks` computes.
    """
    a = prog.arrays
    crun = None
    if kern is None and engine_for(prog, n_ticks, engine) == "c":
        crun = _c_run(prog, engine)
    if crun is not None:
        def run_c(k0, k1, t_base, sim, exo, exo_idx, speed, theta, speed_meas, theta_meas,
                  rec_idx, rec, scratch, check_every, info=None, row0=0) -> int:
            if info is None:
                info = np.zeros(K.INFO_SIZE, np.int64)
            return crun(k0, k1, prog.dt, t_base, sim.sig, sim.state, exo, exo_idx, speed,
                        theta, speed_meas, theta_meas, rec_idx, rec, info, check_every, row0)
        return run_c
    kernel = kern or K.kernel_of(prog)

    def run_numba(k0, k1, t_base, sim, exo, exo_idx, speed, theta, speed_meas, theta_meas,
                  rec_idx, rec, scratch, check_every, info=None, row0=0) -> int:
        if info is None:
            info = np.zeros(K.INFO_SIZE, np.int64)
        shared = np.zeros(K.SHARED_SIZE)
        exo, exo_idx, speed, theta, speed_meas, theta_meas, rec_idx = (
            _writable(x) for x in (exo, exo_idx, speed, theta, speed_meas, theta_meas,
                                   rec_idx))
        return kernel(k0, k1, prog.dt, t_base, sim.sig, sim.state, a["ops"], a["feed"],
                      a["order"], a["in_ptr"], a["in_idx"], a["out_ptr"], a["out_idx"],
                      a["p_ptr"], a["par"], a["q_ptr"], a["ipar"], a["s_ptr"], exo, exo_idx,
                      speed, theta, speed_meas, theta_meas, rec_idx, rec, scratch, shared,
                      info, check_every, row0)
    return run_numba


def _writable(a):
    """``a``, or a writable copy of a read-only array (a ``broadcast_to`` view, an HDF5
    read): numba types a read-only array apart, so each read-only combination of the
    kernel's inputs would be another compilation of the kernel (seconds to a minute); the
    kernel only reads these arrays, so the copy computes the same."""
    return a.copy() if isinstance(a, np.ndarray) and not a.flags.writeable else a


def stop_error(prog: Program, status: int, info: np.ndarray, t_base: float = 0.0,
               speed_hz: float = 0.0) -> Exception:
    """The amblab error of a kernel stop (``status != 0``), naming the block and the time.

    The error carries ``exc.stop``: ``{"reason", "block", "t_s", "speed_hz", ...}`` (the
    kind adds e.g. ``"plane"`` or ``"channel"``; a non-finite state adds ``"state"``).
    """
    tick = int(info[0])
    t = t_base + tick * prog.dt
    if status == K.STATUS_NONFINITE:
        where, block, state = "", None, None
        i = int(info[2])
        for name, spans in prog.state_slices.items():
            pos = 0
            for a_, b_ in spans:
                if a_ <= i < b_:
                    where = f" in block {name!r} (state {pos + i - a_})"
                    block, state = name, pos + i - a_
                pos += b_ - a_
        exc = SimulationError(
            f"the loop state became non-finite by t = {t:.6g} s (tick {tick}, speed "
            f"{speed_hz:.6g} Hz){where}: the loop as simulated is unstable; certify the "
            "design before simulating")
        exc.stop = {"reason": "non-finite", "block": block, "state": state, "t_s": t,
                    "speed_hz": float(speed_hz)}
        return exc
    piece = int(info[1])
    spec = prog.specs[prog.piece_spec[piece]]
    return BLOCKS[spec.kind].stop_error(spec, status, info[2:K.INFO_SIZE - 1], t, speed_hz)


def _choose_kernel(prog: Program, kernel: str, n_steps: int, exo_idx, rec_idx):
    """The specialized kernel to run, or None for the generic one (see ``simulate``)."""
    if kernel not in ("auto", "generic", "specialized"):
        raise ConfigError("kernel", kernel, '"auto", "generic" or "specialized"')
    kernel = os.environ.get("AMBLAB_KERNEL", kernel) if kernel == "auto" else kernel
    if kernel == "generic":
        return None
    from . import specialize

    memo = prog.__dict__.setdefault("_kernels", {})  # this program's kernels, by signal set
    key = (np.asarray(exo_idx).tobytes(), np.asarray(rec_idx).tobytes())
    if key in memo:
        return memo[key]
    if kernel == "auto" and not (n_steps * len(prog.pieces) >= SPECIALIZE_ABOVE or
                                 specialize.is_cached(prog, exo_idx, rec_idx)):
        return None
    memo[key] = specialize.specialized_kernel(prog, exo_idx, rec_idx)
    return memo[key]


def _all_finite(arr: np.ndarray) -> bool:
    """True when every element is finite: the sum of the elements first (one pass, no
    temporary array; a NaN or an infinity makes it non-finite), element by element only
    when that sum is not finite (finite values whose sum overflows)."""
    return bool(np.isfinite(np.sum(arr))) or bool(np.all(np.isfinite(arr)))


def _series(name: str, x, n: int, default: float | np.ndarray | None) -> np.ndarray:
    if x is None:
        if default is None:
            raise ConfigError(name, None, f"an array of {n} samples")
        x = default
    arr = np.asarray(x, float)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise ConfigError(name, arr.shape, f"shape ({n},)")
    if not _all_finite(arr):
        bad = ~np.isfinite(arr)
        raise SignalError(f"{name} has a non-finite value at sample {int(np.argmax(bad))}")
    return np.ascontiguousarray(arr)


def _exo_rows(prog: Program, exo: Mapping[str, np.ndarray], k0: int, n: int,
              blocks: bool = False) -> np.ndarray | list[np.ndarray]:
    """The exogenous signals of ticks ``k0 .. k0 + n - 1`` side by side ``(n, width)``, in
    the program's order, each checked (present, shape ``(n, width)``, finite); ``blocks``:
    the list of the signals' arrays ``(n, width)`` instead (the C engine reads them where
    they are, :func:`_stacked` makes the array)."""
    cols = []
    for name in prog.exogenous:
        w = prog.width(name)
        if name not in exo:
            raise ConfigError(f"exo.{name}", None, f"an array of shape ({n}, {w})")
        arr = np.asarray(exo[name], float)
        if arr.ndim == 1 and w == 1:
            arr = arr[:, None]
        if arr.shape != (n, w):
            raise ConfigError(f"exo.{name}", arr.shape, f"shape ({n}, {w})")
        if not _all_finite(arr):
            bad = np.argwhere(~np.isfinite(arr))[0]
            raise SignalError(f"exogenous signal {name!r} channel {int(bad[1])} is not finite "
                              f"at sample {k0 + int(bad[0])} "
                              f"(t = {k0 * prog.dt + bad[0] * prog.dt:.6g} s)")
        cols.append(np.ascontiguousarray(arr))
    return cols if blocks else _stacked(cols, n)


def _stacked(cols, n: int) -> np.ndarray:
    """The exogenous blocks of :func:`_exo_rows` as one array ``(n, width)`` (numba's)."""
    if not isinstance(cols, list):
        return cols
    return np.ascontiguousarray(np.hstack(cols)) if cols else np.zeros((n, 0))


def _exo_index(prog: Program) -> np.ndarray:
    """Signal indices of the exogenous signals' channels, in the order of :func:`_exo_rows`."""
    return (np.concatenate([prog.index(nm) for nm in prog.exogenous]).astype(np.int64)
            if prog.exogenous else np.zeros(0, np.int64))


def simulate(prog: Program, n_steps: int, *, exo: Mapping[str, np.ndarray] | None = None,
             speed_hz=None, theta_rad=None, speed_meas_hz=None, theta_meas_rad=None,
             record: Sequence[str] | None = None, state: SimState | None = None,
             progress: Callable[[int, int], None] | None = None,
             chunk_steps: int | None = None, kernel: str = "auto",
             engine: str = "auto") -> dict[str, np.ndarray]:
    """Simulate ``n_steps`` ticks of a loop.

    Parameters
    ----------
    prog : Program
        Built loop.
    n_steps : int
        Number of ticks, at ``t_k = k dt``.
    exo : mapping
        Exogenous signal name -> array ``(n_steps, width)`` (or ``(n_steps,)`` for width 1).
    speed_hz, theta_rad : array_like or float
        True rotor speed [Hz] and angle [rad] at the ticks (default 0).
    speed_meas_hz, theta_meas_rad : array_like, optional
        Measured speed and angle (default: the true ones).
    record : sequence of str, optional
        Signals to record (default: every block output and exogenous signal).
    state : SimState, optional
        State to start from; it is advanced in place (explicit state for chunked runs).
    progress : callable, optional
        ``progress(done_steps, n_steps)`` called between chunks.
    chunk_steps : int, optional
        Ticks per kernel call (default: about 0.5 s of wall time).
    kernel : {"auto", "generic", "specialized"}
        ``"generic"``: the kernel that interprets a program (the dispatch over the
        block kinds it uses, :func:`amblab.sim.kernel.kernel_of`); ``"specialized"``: a
        kernel generated for this program's structure (:mod:`amblab.sim.specialize`,
        several times faster, compiled once per structure and machine, a few seconds to a
        minute); ``"auto"``
        (default): the specialized kernel if it was generated before or the run is long
        (:data:`SPECIALIZE_ABOVE` piece-ticks), else the generic one. Both compute the same
        operations in the same order: results are bit-identical.
    engine : {"auto", "c", "numba"}
        ``"c"``: the loop as C compiled by the system compiler (:mod:`amblab.sim.c_engine`,
        a fraction of a second once per program and machine, then loaded); ``"numba"``:
        the numba kernel ``kernel``; ``"auto"`` (default, or ``$AMBLAB_ENGINE``): see
        :func:`engine_for` (C where a compiler is found, numba where its kernel is ready or
        a numba ``kernel`` is named). Results are bit-identical.

    Returns
    -------
    dict
        Signal name -> array ``(n_steps, width)``; also ``"t_s"``.

    Raises
    ------
    SimulationError
        If the state becomes non-finite (an unstable loop) or a block stops the run (a
        touchdown, :class:`~amblab.errors.TouchdownError`; a diverged signal), naming the
        block, the time and the speed. It carries ``exc.stop`` (the stop record, see
        :func:`stop_error`) and ``exc.partial``: the recorded signals (and ``"t_s"``) of the
        ticks before the stop, the same dict this function returns for a whole run.
    """
    n_steps = int(n_steps)
    if n_steps < 1:
        raise ConfigError("n_steps", n_steps, "an integer >= 1")
    exo = dict(exo or {})
    unknown = set(exo) - set(prog.exogenous)
    if unknown:
        raise ConfigError("exo", sorted(unknown), f"exogenous signals among {prog.exogenous}")
    c_first = engine_for(prog, n_steps, engine, kernel) == "c"  # blocks, not stacked
    exo_arr = _exo_rows(prog, exo, 0, n_steps, blocks=c_first)
    exo_idx = _exo_index(prog)
    speed = _series("speed_hz", speed_hz, n_steps, 0.0)
    theta = _series("theta_rad", theta_rad, n_steps, 0.0)
    speed_m = _series("speed_meas_hz", speed_meas_hz, n_steps, speed)
    theta_m = _series("theta_meas_rad", theta_meas_rad, n_steps, theta)

    rec_slices, rec_idx_arr = _record_layout(prog, record)
    rec = np.zeros((n_steps, len(rec_idx_arr)))

    st = state if state is not None else initial_state(prog)

    def fetch(_k0, _k1):
        return exo_arr, speed, theta, speed_m, theta_m, 0

    end = _drive(prog, n_steps, fetch, rec_idx_arr, exo_idx, rec, None, st, chunk_steps,
                 kernel, progress, engine)
    if end.error is not None:  # the record up to the last whole tick travels with it
        tick = end.n_done
        end.error.partial = {name: rec[:tick, a_:b_] for name, (a_, b_) in rec_slices.items()}
        end.error.partial["t_s"] = np.arange(tick) * prog.dt
        raise end.error
    out = {name: rec[:, a_:b_] for name, (a_, b_) in rec_slices.items()}
    out["t_s"] = np.arange(n_steps) * prog.dt
    return out


def _drive(prog: Program, n_steps: int, fetch, rec_idx, exo_idx, rec, emit, st: SimState,
           chunk_steps: int | None, kernel: str, progress, engine: str = "auto") -> RunEnd:
    """The chunk loop of :func:`simulate` and :func:`simulate_chunks` (one place).

    ``fetch(k0, k1)`` gives ``(exo, speed, theta, speed_meas, theta_meas, row0)`` holding
    ticks ``k0 .. k1 - 1`` at rows ``k - row0``; the kernel writes the recorded signals to
    ``rec`` at the same rows; ``emit(k0, k, rec)`` (if given) receives the rows of ticks
    ``k0 <= tick < k`` after each kernel call, also the ticks before a stop.
    """
    scratch = np.zeros(prog.scratch_size + 8)
    if kernel not in ("auto", "generic", "specialized"):
        raise ConfigError("kernel", kernel, '"auto", "generic" or "specialized"')
    crun = None
    if engine_for(prog, n_steps, engine, kernel) == "c":
        crun = _c_run(prog, engine)
    spec = None if crun is not None else _choose_kernel(prog, kernel, n_steps, exo_idx,
                                                        rec_idx)
    if chunk_steps is None:
        chunk_steps = max(1, int(0.5 / prog.dt))
    chunk_steps = int(chunk_steps)
    if chunk_steps < 1:
        raise ConfigError("chunk_steps", chunk_steps, "an integer >= 1")
    info = np.zeros(K.INFO_SIZE, np.int64)
    k = 0
    while k < n_steps:
        k1 = min(n_steps, k + chunk_steps)
        exo_arr, speed, theta, speed_m, theta_m, row0 = fetch(k, k1)
        if crun is not None:
            status = crun(k, k1, prog.dt, 0.0, st.sig, st.state, exo_arr, exo_idx, speed,
                          theta, speed_m, theta_m, rec_idx, rec, info, CHECK_EVERY, row0)
        elif spec is None:
            exo_arr = _stacked(exo_arr, k1 - row0)
            status = run_ticks(prog, k, k1, 0.0, st, exo_arr, exo_idx, speed, theta, speed_m,
                               theta_m, rec_idx, rec, scratch, CHECK_EVERY, info, row0,
                               engine="numba")
        else:
            exo_arr = _stacked(exo_arr, k1 - row0)
            a = prog.arrays
            status = spec(k, k1, prog.dt, 0.0, st.sig, st.state, a["par"], a["ipar"],
                          a["in_idx"], a["out_idx"], exo_arr, speed, theta, speed_m, theta_m,
                          rec, scratch, np.zeros(K.SHARED_SIZE), info, CHECK_EVERY, row0)
        if status != K.STATUS_OK:
            stop = int(info[0])  # the tick that stopped the run: ticks before it are recorded
            if emit is not None and stop > k:
                emit(k, stop, rec[k - row0 : stop - row0])
            err = stop_error(prog, status, info, speed_hz=float(speed[stop - row0]))
            return RunEnd(stop, err, status)
        if emit is not None:
            emit(k, k1, rec[k - row0 : k1 - row0])
        k = k1
        if progress is not None:
            progress(k, n_steps)
    return RunEnd(n_steps, None, K.STATUS_OK)


@dataclass
class Chunk:
    """The inputs of ticks ``k0 .. k1 - 1`` (what a chunk source returns).

    Attributes
    ----------
    exo : dict
        Exogenous signal name -> array ``(k1 - k0, width)``.
    speed_hz, theta_rad : ndarray
        True speed [Hz] and angle [rad] at the ticks.
    speed_meas_hz, theta_meas_rad : ndarray or None
        Measured speed and angle (None: the true ones).
    """

    exo: Mapping[str, np.ndarray]
    speed_hz: np.ndarray
    theta_rad: np.ndarray
    speed_meas_hz: np.ndarray | None = None
    theta_meas_rad: np.ndarray | None = None


@dataclass
class RunEnd:
    """How a chunked run ended.

    Attributes
    ----------
    n_done : int
        Ticks simulated and handed to the sink: ``n_steps``, or the tick ``k`` a block
        stopped the run at (ticks ``0 .. k - 1`` were emitted).
    error : Exception or None
        The amblab error of the stop (:func:`stop_error`), not raised: the caller marks its
        output as stopped and raises it.
    status : int
        The kernel's status (0: every tick ran).
    """

    n_done: int
    error: Exception | None
    status: int

    @property
    def stopped(self) -> bool:
        """True when a block (or a non-finite state) stopped the run before the end."""
        return self.error is not None


def simulate_chunks(prog: Program, n_steps: int, source: Callable[[int, int], Chunk],
                    sink: Callable[[int, int, dict[str, np.ndarray]], None], *,
                    record: Sequence[str] | None = None, state: SimState | None = None,
                    progress: Callable[[int, int], None] | None = None,
                    chunk_steps: int | None = None, kernel: str = "auto",
                    engine: str = "auto") -> RunEnd:
    """Simulate ``n_steps`` ticks in chunks, inputs made and outputs consumed chunk by chunk.

    The same kernel calls and floating-point operations as :func:`simulate` (results are
    bit-identical for any ``chunk_steps``); memory holds one chunk of inputs and recorded
    signals, whatever ``n_steps``.

    Parameters
    ----------
    prog : Program
    n_steps : int
        Number of ticks, at ``t_k = k dt``.
    source : callable
        ``source(k0, k1) -> Chunk``: the inputs of ticks ``k0 .. k1 - 1``, called in order.
    sink : callable
        ``sink(k0, k1, signals)`` with ``signals[name]`` of shape ``(k1 - k0, width)`` (a view
        reused for the next chunk: copy or write it out); called after every chunk, and for
        the ticks before a stop.
    record : sequence of str, optional
        Signals to record (default: every block output and exogenous signal).
    state, progress, kernel, engine
        As :func:`simulate`.
    chunk_steps : int, optional
        Ticks per chunk (default: 0.5 s of simulated time).

    Returns
    -------
    RunEnd
        ``n_done`` ticks and the stop's error (not raised): a stop at tick ``k`` leaves the
        sink with ticks ``< k``; the caller marks its output stopped, then raises ``error``.
    """
    n_steps = int(n_steps)
    if n_steps < 1:
        raise ConfigError("n_steps", n_steps, "an integer >= 1")
    exo_idx = _exo_index(prog)
    rec_slices, rec_idx_arr = _record_layout(prog, record)
    if chunk_steps is None:
        chunk_steps = max(1, int(0.5 / prog.dt))
    m = max(1, min(int(chunk_steps), n_steps))
    rec = np.zeros((m, len(rec_idx_arr)))

    c_first = engine_for(prog, n_steps, engine, kernel) == "c"  # blocks, not stacked

    def fetch(k0, k1):
        c = source(k0, k1)
        n = k1 - k0
        exo_arr = _exo_rows(prog, c.exo, k0, n, blocks=c_first)
        sp = _series("speed_hz", c.speed_hz, n, 0.0)
        th = _series("theta_rad", c.theta_rad, n, 0.0)
        return (exo_arr, sp, th, _series("speed_meas_hz", c.speed_meas_hz, n, sp),
                _series("theta_meas_rad", c.theta_meas_rad, n, th), k0)

    def emit(k0, k1, rows):
        sink(k0, k1, {name: rows[:, a_:b_] for name, (a_, b_) in rec_slices.items()})

    st = state if state is not None else initial_state(prog)
    return _drive(prog, n_steps, fetch, rec_idx_arr, exo_idx, rec, emit, st, m, kernel,
                  progress, engine)


def _record_layout(prog: Program, record: Sequence[str] | None):
    """Columns of the record array: name -> (first, last + 1), and the signal indices."""
    if record is None:
        record = list(prog.exogenous) + [s.output for s in prog.specs]
    rec_slices, rec_idx = {}, []
    pos = 0
    for name in record:
        ii = prog.index(name)
        rec_slices[name] = (pos, pos + len(ii))
        rec_idx.append(ii)
        pos += len(ii)
    rec_idx_arr = np.concatenate(rec_idx).astype(np.int64) if rec_idx else np.zeros(0, np.int64)
    return rec_slices, rec_idx_arr

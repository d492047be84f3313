"""The C engine: a program's whole loop as C, compiled at run time and called through ctypes.

Every block kind's C emitter (:meth:`amblab.sim.blocks.Block.emit_c`, written into a
:class:`~amblab.sim.cwriter.CWriter`) computes what its numba step computes, in the same order
of IEEE operations. This module writes all of a program's pieces into one C99 function with
the numba kernel's contract (:data:`amblab.sim.kernel.run_kernel`)::

    int amblab_ticks(k0, k1, dt, t_base, sig, X, exo, exo_w, nblk, exo_idx, speed, theta,
                     speed_meas, theta_meas, rec_idx, nrec, rec, info, check_every, row0,
                     amb_P)

ticks ``k0 <= k < k1`` at ``t_k = t_base + k dt``; ``X`` is the engine's state vector (every
piece's state at its offset ``s_ptr``, event counters included: the state the numba kernel
runs on, so a run may go on with either engine), ``sig`` the signal vector (read at the call's
start and written back at its end); the exogenous blocks (``exo[b]``, ``exo_w[b]`` columns
each, the columns ``exo_idx`` in order), speed, angle and record arrays hold tick ``k`` at row
``k - row0``; ``amb_P`` the coefficients. Stops as in the kernel: a block's status
(touchdown, divergence: ``info[0]`` the tick, ``info[1]`` the piece, ``info[2]`` the plane
or channel) after that piece's output, and a non-finite state every ``check_every`` ticks
and at the call's last tick (``info[1] = -1``, ``info[2]`` the state index).

The source is compiled by the system C compiler (``$CC``, else ``cc`` or ``gcc`` on the
``PATH``) with :data:`CFLAGS` (``-O2``, ``-ffp-contract=off``: no fused multiply-add, no
fast-math, so the double operations are the kernel's) into ``c_HASH.so`` in the kernel folder
(:func:`amblab.sim.kernel_files.kernel_folder`), its source beside it (``c_HASH.c``). The
coefficients (the emitters' double tables and literals) are not in the source: they are the
run-time array ``amb_P`` (the last argument), the same doubles, so the source holds the
structure only and HASH is the hash of the source, the compiler and the flags: the variants
of a scenario, the points of a Monte Carlo and the linearized copy certification runs share
one library with the program they come from, compiled once per machine.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile
from collections import Counter, OrderedDict
from pathlib import Path

import numpy as np

from ..errors import ConfigError, SimulationError
from .blocks import BLOCKS
from .blocks._base import STATUS_NONFINITE, STATUS_OK
from .built import Program
from .cwriter import CWriter, c_double
from .kernel import program_opcodes
from .signals import N_SPECIAL, SIG_SPEED, SIG_SPEED_MEAS, SIG_T, SIG_THETA, SIG_THETA_MEAS, TWO_PI

__all__ = ["CFLAGS", "find_cc", "engine_source", "engine_parts", "c_engine", "CEngine",
           "compiles_done", "is_cached", "prepare_libraries"]

#: flags of the engine's library: the double operations exactly as written (no contraction
#: into fused multiply-adds, no fast-math); ``-fPIC -shared`` for a library ctypes loads
CFLAGS = ("-std=c99", "-O2", "-ffp-contract=off", "-fno-fast-math", "-fPIC", "-shared")

_PRELUDE = """#include <math.h>
typedef double amb_real;
#define AMB_R(x) x
#define AMB_COS cos
#define AMB_SIN sin
#define AMB_INF HUGE_VAL
"""

_FUNC = """
int amblab_ticks(long long k0, long long k1, double dt, double t_base,
                 double *restrict sig, double *restrict X,
                 const double *const *exo, const long long *restrict exo_w,
                 long long nblk, const long long *restrict exo_idx,
                 const double *restrict speed, const double *restrict theta,
                 const double *restrict speed_meas, const double *restrict theta_meas,
                 const long long *restrict rec_idx, long long nrec, double *restrict rec,
                 long long *restrict info, long long check_every, long long row0,
                 const double *restrict amb_P)
{{
    amb_real s[{nsig}];
    long long k, j, b;
    int amb_status = 0;
    /* the next tick k % check_every == 0 (a counter: no division per tick) */
    long long amb_check = check_every > 0 ? (k0 + check_every - 1) / check_every * check_every
                                          : -1;
    for (j = 0; j < {nsig}; ++j) s[j] = sig[j];
    for (k = k0; k < k1; ++k) {{
        const long long r_ = k - row0;
        const double t_s = t_base + (double)k * dt;
        const double spd = speed[r_], th = theta[r_];
        const double spd_m = speed_meas[r_], th_m = theta_meas[r_];
{decl}
        (void)t_s; (void)spd; (void)th; (void)spd_m; (void)th_m; (void)amb_status;
        s[{t}] = t_s;
        s[{speed}] = spd;
        s[{theta}] = th;
        s[{speed_m}] = spd_m;
        s[{theta_m}] = th_m;
        for (b = 0, j = 0; b < nblk; ++b) {{  /* block b: rows of exo_w[b] columns */
            const double *e_ = exo[b] + r_ * exo_w[b];
            long long c_;
            for (c_ = 0; c_ < exo_w[b]; ++c_, ++j) s[exo_idx[j]] = e_[c_];
        }}
        /* ---- output phase ---- */
{output}
        /* ---- update phase ---- */
{update}
        for (j = 0; j < nrec; ++j) rec[r_ * nrec + j] = s[rec_idx[j]];
        if (check_every > 0 && (k == amb_check || k == k1 - 1)) {{
            if (k == amb_check) amb_check += check_every;
            for (j = 0; j < {nx}; ++j) {{
                if (!isfinite(X[j])) {{
                    info[0] = k;
                    info[1] = -1;
                    info[2] = j;
                    for (j = 0; j < {nsig}; ++j) sig[j] = s[j];
                    return {nonfinite};
                }}
            }}
        }}
    }}
    for (j = 0; j < {nsig}; ++j) sig[j] = s[j];
    return {ok};
}}
"""


def find_cc() -> str | None:
    """The C compiler: ``$CC`` if set (a name on the ``PATH`` or a path), else ``cc`` or
    ``gcc`` on the ``PATH``; None if there is none."""
    env = os.environ.get("CC")
    for cc in ((env,) if env else ()) + ("cc", "gcc"):
        path = shutil.which(cc)
        if path:
            return path
    return None


def _table(ctype: str, name: str, vals: np.ndarray) -> str:
    """A ``static const`` table of integers (part of the structure: in the source)."""
    items = [str(int(v)) for v in vals]
    body = ",\n    ".join(", ".join(items[i:i + 6]) for i in range(0, len(items), 6))
    return f"static const {ctype} {name}[{max(len(vals), 1)}] = {{\n    {body or '0'}\n}};"


def _params(tables: list, lits: list[float]) -> tuple[list[str], np.ndarray]:
    """The run-time parameters: every double table at its offset in ``amb_P`` (a ``#define``
    of its name), the literals ``amb_L`` after them; the static integer tables."""
    lines, parts, off = [], [], 0
    for ctype, name, vals in tables:
        if ctype == "int":
            lines.append(_table(ctype, name, vals))
            continue
        lines.append(f"#define {name} (amb_P + {off})")
        parts.append(np.asarray(vals, np.float64))
        off += len(vals)
    lines.append(f"#define amb_L (amb_P + {off})")
    parts.append(np.asarray(lits, np.float64))
    return lines, np.ascontiguousarray(np.concatenate(parts))


def _indent(code: str, n: int) -> str:
    pad = " " * n
    return "\n".join(pad + ln if ln.strip() else "" for ln in code.splitlines())


def engine_source(prog: Program) -> str:
    """The C99 source of a program's engine function (the module docstring).

    Raises
    ------
    ConfigError
        Naming the block, if a piece cannot be emitted.
    """
    return engine_parts(prog)[0]


def engine_parts(prog: Program) -> tuple[str, np.ndarray]:
    """The engine's source and its run-time parameters ``amb_P`` (the coefficients).

    Every coefficient of the emitters (their double tables and literals) is read from
    ``amb_P`` at run time, the same double values the numba kernel reads from ``par``: the
    source holds the structure only, so programs that differ only in coefficients (a
    variant's plant, a Monte Carlo's gains, the linearized copy certification runs) share
    one library.

    Raises
    ------
    ConfigError
        Naming the block, if a piece cannot be emitted.
    """
    nsig = prog.n_signals
    special = {SIG_T: "t_s", SIG_SPEED: "spd", SIG_THETA: "th", SIG_SPEED_MEAS: "spd_m",
               SIG_THETA_MEAS: "th_m"}
    slots = {i: f"s[{i}]" for i in range(N_SPECIAL, nsig)}
    s_ptr = prog.arrays["s_ptr"]
    offsets = {p: int(s_ptr[p]) for p in range(len(prog.pieces))}
    cw = CWriter(slots, special, prefix="K", whole_loop=True, dt=prog.dt,
                 state_offsets=offsets, runtime_params=True)
    order = [int(p) for p in prog.arrays["order"]]
    for p in order:
        pc = prog.pieces[p]
        blk = BLOCKS[pc.kind]
        cw.begin(p, prog.specs[prog.piece_spec[p]].name, pc, blk.counter_states(pc))
        blk.emit_c(pc, cw)
    out = []
    for p in order:  # the kernel's output order; a stop after the piece's output
        text = "\n".join(cw.out_code.get(p, []))
        if not text:
            continue
        out.append(f"{{   /* {prog.specs[prog.piece_spec[p]].name} ({prog.pieces[p].kind}) */")
        if p in cw.stops:
            out.append("    amb_status = 0;")
        out.append(_indent(text, 4))
        if p in cw.stops:
            out += ["    if (amb_status != 0) {", "        info[0] = k;",
                    f"        info[1] = {p};",
                    f"        for (j = 0; j < {nsig}; ++j) sig[j] = s[j];",
                    "        return amb_status;", "    }"]
        out.append("}")
    upd = []
    for p in range(len(prog.pieces)):  # the update phase in piece order
        text = "\n".join(cw.upd_code.get(p, []))
        if text:
            upd += [f"{{   /* {prog.specs[prog.piece_spec[p]].name} ({prog.pieces[p].kind}) */",
                    _indent(text, 4), "}"]
    decl = []
    if "kt" in cw.needs:  # the Kang & Tsao cos cache of one tick: speed, lift, cos
        decl = ["double kt_spd = -1.0;", "int kt_nl = -1;", "amb_real kt_c1 = AMB_R(0.0);"]
    lines, params = _params(cw.tables, cw.params)
    tables = "\n".join(lines)
    head = (f"/* amblab C engine (generated by amblab.sim.c_engine; do not edit) */\n"
            f"{_PRELUDE}#define AMB_TWO_PI {c_double(TWO_PI)}\n\n{tables}\n")
    return head + _FUNC.format(
        nsig=max(nsig, 1), nx=len(prog.arrays["state0"]), decl=_indent("\n".join(decl), 8),
        t=SIG_T, speed=SIG_SPEED, theta=SIG_THETA, speed_m=SIG_SPEED_MEAS,
        theta_m=SIG_THETA_MEAS, output=_indent("\n".join(out), 8),
        update=_indent("\n".join(upd), 8), nonfinite=STATUS_NONFINITE, ok=STATUS_OK), params


_P = ctypes.c_void_p
_L = ctypes.c_longlong
_D = ctypes.c_double
_ARGTYPES = [_L, _L, _D, _D, _P, _P, _P, _P, _L, _P, _P, _P, _P, _P, _P, _L, _P, _P, _L, _L,
             _P]


class CEngine:
    """A program's compiled engine function (:func:`c_engine`), called like the kernel.

    Attributes
    ----------
    path : Path
        The shared library (one per structure: every program of that source).
    compiled : bool
        True when this process compiled it (False: loaded from the kernel folder or shared
        with a program of the same structure).
    params : ndarray
        The program's run-time parameters (``amb_P``: its coefficients).
    """

    def __init__(self, path: Path, compiled: bool, params: np.ndarray | None = None,
                 fn=None):
        self.path = path
        self.compiled = compiled
        self.params = np.ascontiguousarray(np.zeros(1) if params is None or not len(params)
                                           else params, np.float64)
        self._fn = fn if fn is not None else _load(path)
        self._p = self.params.ctypes.data

    def __call__(self, k0: int, k1: int, dt: float, t_base: float, sig: np.ndarray,
                 state: np.ndarray, exo, exo_idx: np.ndarray, speed, theta,
                 speed_meas, theta_meas, rec_idx: np.ndarray, rec: np.ndarray,
                 info: np.ndarray, check_every: int, row0: int) -> int:
        """Run ticks ``k0 <= k < k1`` in place (the kernel's arguments and status).

        ``exo``: the exogenous columns ``(rows, len(exo_idx))``, or a list of blocks of
        consecutive columns (each ``(rows, width)``, read where they are: no stacked copy).
        """
        n_rows = k1 - row0
        ins = [_c_in(a, np.float64) for a in (speed, theta, speed_meas, theta_meas)]
        blocks = [_c_in(a, np.float64) for a in (exo if isinstance(exo, list | tuple)
                                                 else [exo])]
        exo_i = _c_in(exo_idx, np.int64)
        rec_i = _c_in(rec_idx, np.int64)
        for a in ins:
            if a.shape[0] < n_rows:
                raise ValueError("an input array is shorter than the ticks")
        widths = np.array([a.shape[1] if a.ndim == 2 else -1 for a in blocks], np.int64)
        if np.any(widths < 0) or widths.sum() != exo_i.shape[0] or \
                (exo_i.shape[0] and min(a.shape[0] for a in blocks) < n_rows):
            raise ValueError("exo does not hold the ticks' exogenous columns")
        if rec.ndim != 2 or rec.shape[1] != rec_i.shape[0] or \
                (rec_i.shape[0] and rec.shape[0] < n_rows):
            raise ValueError("rec does not hold the ticks' recorded columns")
        ptrs = (ctypes.c_void_p * max(len(blocks), 1))(*(a.ctypes.data for a in blocks))
        return int(self._fn(k0, k1, dt, t_base, _c_out(sig, np.float64),
                            _c_out(state, np.float64), ptrs, widths.ctypes.data, len(blocks),
                            exo_i.ctypes.data, *(a.ctypes.data for a in ins),
                            rec_i.ctypes.data, rec_i.shape[0], _c_out(rec, np.float64),
                            _c_out(info, np.int64), check_every, row0, self._p))


def _c_in(a, dtype) -> np.ndarray:
    return np.ascontiguousarray(a, dtype)


def _c_out(a: np.ndarray, dtype) -> int:
    """The address of an array the C writes in place (C-contiguous, of ``dtype``)."""
    if a.dtype != dtype or not a.flags.c_contiguous or not a.flags.writeable:
        raise ValueError(f"the C engine writes in place into a C-contiguous {dtype} array")
    return a.ctypes.data


#: programs' engines in this process, by the hash of their arrays (linearized copies of one
#: program, as certification makes them, share one entry)
_MEMO: OrderedDict[str, CEngine] = OrderedDict()
_MEMO_SIZE = 64
#: libraries this process compiled, by the opcodes (block kinds) of their programs
_COMPILES: Counter[frozenset[int]] = Counter()
#: the libraries loaded in this process (path -> the engine function), one per structure
_LIBS: dict[Path, object] = {}


def compiles_done(prog: Program | None = None) -> int:
    """How many libraries this process compiled (not loaded from the kernel folder): in all,
    or of programs with ``prog``'s opcodes (its block kinds and storage variants,
    :func:`~amblab.sim.kernel.program_opcodes`: the programs one numba kernel runs)."""
    if prog is None:
        return sum(_COMPILES.values())
    return _COMPILES[program_opcodes(prog)]


def _load(path: Path):
    """The engine function of a library (loaded once per process)."""
    if path not in _LIBS:
        fn = ctypes.CDLL(str(path)).amblab_ticks
        fn.restype = ctypes.c_int
        fn.argtypes = _ARGTYPES
        _LIBS[path] = fn
    return _LIBS[path]


def _program_key(prog: Program) -> str:
    """The hash of a program's arrays (memo of this process; cached on the program)."""
    key = prog.__dict__.get("_c_key")
    if key is None:
        h = hashlib.sha256(repr(float(prog.dt)).encode())
        for name in ("ops", "feed", "order", "in_ptr", "in_idx", "out_ptr", "out_idx",
                     "p_ptr", "par", "q_ptr", "ipar", "s_ptr", "state0"):
            a = np.ascontiguousarray(prog.arrays[name])
            h.update(name.encode() + str(a.dtype).encode() + a.tobytes())
        h.update(repr([pc.kind for pc in prog.pieces]).encode())
        h.update(str(prog.n_signals).encode())
        key = prog.__dict__["_c_key"] = h.hexdigest()
    return key


def _parts(prog: Program) -> tuple[str, np.ndarray]:
    """:func:`engine_parts` of a program, emitted once per program object."""
    parts = prog.__dict__.get("_c_parts")
    if parts is None:
        parts = prog.__dict__["_c_parts"] = engine_parts(prog)
    return parts


def _library_path(prog: Program, cc: str) -> Path:
    """``c_HASH.so`` in the kernel folder: the hash of the engine's source (the structure:
    the coefficients are run-time parameters), the compiler (path, size, time stamp) and
    the flags."""
    from .kernel_files import kernel_folder

    folder = kernel_folder()
    memo = prog.__dict__.setdefault("_c_paths", {})  # the engine asks on every call
    if (cc, folder) not in memo:
        st = os.stat(cc)
        h = hashlib.sha256(_parts(prog)[0].encode())
        h.update(repr((cc, st.st_size, st.st_mtime_ns, CFLAGS)).encode())
        memo[(cc, folder)] = folder / f"c_{h.hexdigest()[:24]}.so"
    return memo[(cc, folder)]


def is_cached(prog: Program, cc: str | None = None) -> bool:
    """True when the program's library (that of its structure) is loaded in this process or
    built on disk (the program's source is emitted to know its structure)."""
    if _program_key(prog) in _MEMO:
        return True
    cc = cc or find_cc()
    if cc is None:
        return False
    path = _library_path(prog, cc)
    return path in _LIBS or path.exists()


def c_engine(prog: Program, cc: str | None = None) -> CEngine:
    """The compiled engine of a program: its structure's library loaded (this process or
    the kernel folder) or compiled there, bound to the program's coefficients.

    Raises
    ------
    ConfigError
        If no C compiler is found, or a piece cannot be emitted (naming the block).
    SimulationError
        If the compiler fails (its message attached).
    """
    key = _program_key(prog)
    if key in _MEMO:
        _MEMO.move_to_end(key)
        return _MEMO[key]
    cc = cc or find_cc()
    if cc is None:
        raise ConfigError("C compiler", None, "cc or gcc on the PATH (or $CC)")
    path = _library_path(prog, cc)
    compiled = False
    if path not in _LIBS and not path.exists():
        _compile(cc, _parts(prog)[0], path.parent, path)
        compiled = True
        _COMPILES[program_opcodes(prog)] += 1
    eng = CEngine(path, compiled, _parts(prog)[1], _load(path))
    prog.__dict__.pop("_c_parts", None)  # the source is not needed any more
    _MEMO[key] = eng
    if len(_MEMO) > _MEMO_SIZE:
        _MEMO.popitem(last=False)
    return eng


def prepare_libraries(progs, cc: str | None = None) -> int:
    """Compile the libraries of the programs' structures not built yet side by side (one
    compiler process per structure, at most one per core), before they are asked for: a
    scenario's runs then wait for the slowest compile, not for their sum. A program the
    emitters refuse, or a failed compile, is left to :func:`c_engine` (which says why).

    Returns
    -------
    int
        The libraries compiled.
    """
    cc = cc or find_cc()
    if cc is None:
        return 0
    todo: dict[Path, str] = {}
    kinds: dict[Path, frozenset[int]] = {}
    for prog in progs:
        try:
            path = _library_path(prog, cc)
        except ConfigError:
            continue
        if path not in _LIBS and not path.exists() and path not in todo:
            todo[path] = _parts(prog)[0]
            kinds[path] = program_opcodes(prog)
    if len(todo) < 2:  # one compile: made when it is asked for
        return 0

    def build(item: tuple[Path, str]) -> Path | None:
        try:
            _compile(cc, item[1], item[0].parent, item[0])
        except SimulationError:
            return None
        return item[0]

    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(max_workers=min(len(todo), os.cpu_count() or 1)) as pool:
        built = [p for p in pool.map(build, todo.items()) if p is not None]
    for path in built:
        _COMPILES[kinds[path]] += 1
    return len(built)


def _compile(cc: str, src: str, folder: Path, path: Path) -> None:
    """Compile ``src`` into ``path``: built under a temporary name, then linked into place
    (concurrent processes never load half a library; an existing one is never rewritten)."""
    with tempfile.TemporaryDirectory(dir=folder) as tmp:
        c_file = Path(tmp) / "engine.c"
        c_file.write_text(src)
        so = Path(tmp) / "engine.so"
        cmd = [cc, *CFLAGS, "-o", str(so), str(c_file), "-lm"]
        res = subprocess.run(cmd, capture_output=True, text=True, check=False)
        if res.returncode != 0:
            raise SimulationError(f"the C engine did not compile ({' '.join(cmd)}):\n"
                                  f"{res.stderr[-4000:]}")
        if not path.with_suffix(".c").exists():  # the source beside it, to read
            _link(c_file, path.with_suffix(".c"))
        _link(so, path)


def _link(src: Path, dst: Path) -> None:
    try:
        os.link(src, dst)
    except FileExistsError:
        pass
    except OSError:  # a file system without hard links
        os.replace(src, dst)

"""The C engine: a program's whole loop as C, compiled at run time and called through ctypes.

Every block kind's C emitter (:meth:`amblab.sim.blocks.Block.emit_c`, written into a
:class:`~amblab.sim.cwriter.CWriter`) computes what its numba step computes, in the same order
of IEEE operations. This module writes all of a program's pieces into one C99 function with
the numba kernel's contract (:data:`amblab.sim.kernel.run_kernel`)::

    int amblab_ticks(k0, k1, dt, t_base, sig, X, exo, exo_idx, nexo, speed, theta,
                     speed_meas, theta_meas, rec_idx, nrec, rec, info, check_every, row0)

ticks ``k0 <= k < k1`` at ``t_k = t_base + k dt``; ``X`` is the engine's state vector (every
piece's state at its offset ``s_ptr``, event counters included: the state the numba kernel
runs on, so a run may go on with either engine), ``sig`` the signal vector (read at the call's
start and written back at its end); the exogenous, speed, angle and record arrays hold tick
``k`` at row ``k - row0``. Stops as in the kernel: a block's status (touchdown, divergence:
``info[0]`` the tick, ``info[1]`` the piece, ``info[2]`` the plane or channel) after that
piece's output, and a non-finite state every ``check_every`` ticks and at the call's last
tick (``info[1] = -1``, ``info[2]`` the state index).

The source is compiled by the system C compiler (``$CC``, else ``cc`` or ``gcc`` on the
``PATH``) with :data:`CFLAGS` (``-O2``, ``-ffp-contract=off``: no fused multiply-add, no
fast-math, so the double operations are the kernel's) into ``c_HASH.so`` in the kernel folder
(:func:`amblab.sim.kernel_files.kernel_folder`), its source beside it (``c_HASH.c``): a
program compiled once on a machine is loaded afterwards. The name is the hash of
the program's arrays, of the emitting modules' files, of the compiler and the flags (known
before any source is written: a warm run emits nothing). The coefficients are written into
the source as constants, so each program (not each structure) is one library.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile
from collections import OrderedDict
from pathlib import Path

import numpy as np

from ..errors import ConfigError, SimulationError
from .blocks import BLOCKS
from .blocks._base import STATUS_NONFINITE, STATUS_OK
from .built import Program
from .cwriter import CWriter, c_double
from .signals import N_SPECIAL, SIG_SPEED, SIG_SPEED_MEAS, SIG_T, SIG_THETA, SIG_THETA_MEAS, TWO_PI

__all__ = ["CFLAGS", "find_cc", "engine_source", "c_engine", "CEngine", "compiles_done",
           "is_cached"]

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
                 const double *restrict exo, const long long *restrict exo_idx,
                 long long nexo, const double *restrict speed, const double *restrict theta,
                 const double *restrict speed_meas, const double *restrict theta_meas,
                 const long long *restrict rec_idx, long long nrec, double *restrict rec,
                 long long *restrict info, long long check_every, long long row0)
{{
    amb_real s[{nsig}];
    long long k, j;
    int amb_status = 0;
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
        for (j = 0; j < nexo; ++j) s[exo_idx[j]] = exo[r_ * nexo + j];
        /* ---- output phase ---- */
{output}
        /* ---- update phase ---- */
{update}
        for (j = 0; j < nrec; ++j) rec[r_ * nrec + j] = s[rec_idx[j]];
        if (check_every > 0 && (k % check_every == 0 || k == k1 - 1)) {{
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
    if ctype == "int":
        items = [str(int(v)) for v in vals]
    elif ctype == "double":
        items = [c_double(v) for v in vals]
    else:
        ctype = "amb_real"
        items = [c_double(v) for v in vals]
    body = ",\n    ".join(", ".join(items[i:i + 6]) for i in range(0, len(items), 6))
    return f"static const {ctype} {name}[{max(len(vals), 1)}] = {{\n    {body or '0'}\n}};"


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
    nsig = prog.n_signals
    special = {SIG_T: "t_s", SIG_SPEED: "spd", SIG_THETA: "th", SIG_SPEED_MEAS: "spd_m",
               SIG_THETA_MEAS: "th_m"}
    slots = {i: f"s[{i}]" for i in range(N_SPECIAL, nsig)}
    s_ptr = prog.arrays["s_ptr"]
    offsets = {p: int(s_ptr[p]) for p in range(len(prog.pieces))}
    cw = CWriter(slots, special, prefix="K", whole_loop=True, dt=prog.dt,
                 state_offsets=offsets)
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
    tables = "\n\n".join(_table(ct, nm, v) for ct, nm, v in cw.tables)
    head = (f"/* amblab C engine (generated by amblab.sim.c_engine; do not edit) */\n"
            f"{_PRELUDE}#define AMB_TWO_PI {c_double(TWO_PI)}\n\n{tables}\n")
    return head + _FUNC.format(
        nsig=max(nsig, 1), nx=len(prog.arrays["state0"]), decl=_indent("\n".join(decl), 8),
        t=SIG_T, speed=SIG_SPEED, theta=SIG_THETA, speed_m=SIG_SPEED_MEAS,
        theta_m=SIG_THETA_MEAS, output=_indent("\n".join(out), 8),
        update=_indent("\n".join(upd), 8), nonfinite=STATUS_NONFINITE, ok=STATUS_OK)


_P = ctypes.c_void_p
_L = ctypes.c_longlong
_D = ctypes.c_double
_ARGTYPES = [_L, _L, _D, _D, _P, _P, _P, _P, _L, _P, _P, _P, _P, _P, _L, _P, _P, _L, _L]


class CEngine:
    """A program's compiled engine function (:func:`c_engine`), called like the kernel.

    Attributes
    ----------
    path : Path
        The shared library.
    compiled : bool
        True when this process compiled it (False: loaded from the kernel folder).
    """

    def __init__(self, path: Path, compiled: bool):
        self.path = path
        self.compiled = compiled
        self._lib = ctypes.CDLL(str(path))
        self._fn = self._lib.amblab_ticks
        self._fn.restype = ctypes.c_int
        self._fn.argtypes = _ARGTYPES

    def __call__(self, k0: int, k1: int, dt: float, t_base: float, sig: np.ndarray,
                 state: np.ndarray, exo: np.ndarray, exo_idx: np.ndarray, speed, theta,
                 speed_meas, theta_meas, rec_idx: np.ndarray, rec: np.ndarray,
                 info: np.ndarray, check_every: int, row0: int) -> int:
        """Run ticks ``k0 <= k < k1`` in place (the kernel's arguments and status)."""
        n_rows = k1 - row0
        ins = [_c_in(a, np.float64) for a in (speed, theta, speed_meas, theta_meas)]
        exo_c = _c_in(exo, np.float64)
        exo_i = _c_in(exo_idx, np.int64)
        rec_i = _c_in(rec_idx, np.int64)
        for a in ins:
            if a.shape[0] < n_rows:
                raise ValueError("an input array is shorter than the ticks")
        if exo_c.ndim != 2 or exo_c.shape[1] != exo_i.shape[0] or \
                (exo_i.shape[0] and exo_c.shape[0] < n_rows):
            raise ValueError("exo does not hold the ticks' exogenous columns")
        if rec.ndim != 2 or rec.shape[1] != rec_i.shape[0] or \
                (rec_i.shape[0] and rec.shape[0] < n_rows):
            raise ValueError("rec does not hold the ticks' recorded columns")
        return int(self._fn(k0, k1, dt, t_base, _c_out(sig, np.float64),
                            _c_out(state, np.float64), exo_c.ctypes.data, exo_i.ctypes.data,
                            exo_i.shape[0], *(a.ctypes.data for a in ins), rec_i.ctypes.data,
                            rec_i.shape[0], _c_out(rec, np.float64), _c_out(info, np.int64),
                            check_every, row0))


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
_COMPILES = [0]


def compiles_done() -> int:
    """How many libraries this process compiled (not loaded from the kernel folder)."""
    return _COMPILES[0]


def _program_key(prog: Program) -> str:
    h = hashlib.sha256(repr(float(prog.dt)).encode())
    for name in ("ops", "feed", "order", "in_ptr", "in_idx", "out_ptr", "out_idx", "p_ptr",
                 "par", "q_ptr", "ipar", "s_ptr", "state0"):
        a = np.ascontiguousarray(prog.arrays[name])
        h.update(name.encode() + str(a.dtype).encode() + a.tobytes())
    h.update(repr([pc.kind for pc in prog.pieces]).encode())
    h.update(str(prog.n_signals).encode())
    return h.hexdigest()


def _emitters_tag() -> str:
    """A hash of every module the engine source is written by (block modules, the writer,
    this module, the rotor's C): an edited emitter names new libraries."""
    if not _EMITTERS:
        here = Path(__file__).parent
        files = sorted({*(here / "blocks").glob("*.py"), here / "cwriter.py",
                        here / "nl_rotor_c.py", here / "flex_rotor_c.py", here / "signals.py",
                        Path(__file__)})
        h = hashlib.sha256()
        for f in files:
            h.update(f.name.encode() + f.read_bytes())
        _EMITTERS.append(h.hexdigest())
    return _EMITTERS[0]


_EMITTERS: list[str] = []


def _library_path(prog: Program, cc: str) -> Path:
    """``c_HASH.so`` in the kernel folder: the hash of the program's arrays, the emitters,
    the compiler (path, size, time stamp) and the flags, known without writing the source."""
    from .kernel_files import kernel_folder

    key = prog.__dict__.get("_c_key") or _program_key(prog)
    prog.__dict__["_c_key"] = key
    folder = kernel_folder()
    memo = prog.__dict__.setdefault("_c_paths", {})  # the engine asks on every call
    if (cc, folder) not in memo:
        st = os.stat(cc)
        h = hashlib.sha256(key.encode() + _emitters_tag().encode())
        h.update(repr((cc, st.st_size, st.st_mtime_ns, CFLAGS)).encode())
        memo[(cc, folder)] = folder / f"c_{h.hexdigest()[:24]}.so"
    return memo[(cc, folder)]


def is_cached(prog: Program, cc: str | None = None) -> bool:
    """True when the program's library is loaded in this process or built on disk."""
    key = prog.__dict__.get("_c_key") or _program_key(prog)
    prog.__dict__["_c_key"] = key
    if key in _MEMO:
        return True
    cc = cc or find_cc()
    return cc is not None and _library_path(prog, cc).exists()


def c_engine(prog: Program, cc: str | None = None) -> CEngine:
    """The compiled engine of a program: loaded from the kernel folder, or compiled there.

    Raises
    ------
    ConfigError
        If no C compiler is found, or a piece cannot be emitted (naming the block).
    SimulationError
        If the compiler fails (its message attached).
    """
    key = prog.__dict__.get("_c_key") or _program_key(prog)
    prog.__dict__["_c_key"] = key
    if key in _MEMO:
        _MEMO.move_to_end(key)
        return _MEMO[key]
    cc = cc or find_cc()
    if cc is None:
        raise ConfigError("C compiler", None, "cc or gcc on the PATH (or $CC)")
    path = _library_path(prog, cc)
    compiled = False
    if not path.exists():
        _compile(cc, engine_source(prog), path.parent, path)
        compiled = True
        _COMPILES[0] += 1
    eng = CEngine(path, compiled)
    _MEMO[key] = eng
    if len(_MEMO) > _MEMO_SIZE:
        _MEMO.popitem(last=False)
    return eng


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

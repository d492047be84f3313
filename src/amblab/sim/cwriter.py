"""What a block's C emitter writes into: per-piece names, tables, statements and flop counts.

A block kind's ``emit_c(piece, cw)`` (:meth:`amblab.sim.blocks.Block.emit_c`) writes C99 that
computes exactly what its numba step computes, in the same order of operations, so the double
build reproduces the engine to rounding (the same IEEE operations; zero coefficients may be
skipped: adding ``0 * x`` to a sum does not change it for finite ``x``). It uses:

* :meth:`CWriter.i` / :meth:`CWriter.o`: the piece's input and output signals (``s[..]``);
* :meth:`CWriter.x`: element ``k`` of the piece's state (``st->x[..]``, or ``st->ev[..]`` for
  the event counters, kept in double in the float build too);
* :meth:`CWriter.table`: a ``static const`` table of coefficients (``amb_real``);
* :meth:`CWriter.lit` / :meth:`CWriter.dlit`: literals (``AMB_R(..)`` single in the float
  build, or double);
* :meth:`CWriter.out` / :meth:`CWriter.upd`: statements of the output and update phases;
* :meth:`CWriter.flop`: the floating-point operations (+, -, *, /) of one step, and
  :meth:`CWriter.fcall` the calls of ``cos``/``sin``/``floor``;
* :meth:`CWriter.stop_if`: a block's stop (touchdown, divergence), written only for the C
  engine (:mod:`amblab.sim.c_engine`); a controller or benchmark loop has no stop.

The C engine writes the pieces with ``state_offsets`` (piece -> its offset in the engine's
state vector): every state element, event counters included, is then ``X[offset + k]`` of the
engine's state vector (double), so the C runs on the state the numba kernel runs on.

Measured inputs: ``t_s`` (double), ``spd_m`` and ``th_m`` (measured speed [Hz] and angle [rad],
double); the true ``spd`` and ``th`` exist only in a whole-loop program (plant included).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..errors import ConfigError

__all__ = ["CWriter", "c_double", "c_real"]


def c_double(v: float) -> str:
    """A C double literal that parses to exactly ``v`` (``HUGE_VAL`` for infinities)."""
    v = float(v)
    if math.isinf(v):
        return "HUGE_VAL" if v > 0 else "(-HUGE_VAL)"
    if math.isnan(v):
        raise ConfigError("codegen literal", v, "a finite number")
    r = repr(v)
    if "e" not in r and "." not in r:
        r += ".0"
    return r


def c_real(v: float) -> str:
    """An ``amb_real`` literal: double in the double build, float (``AMB_R``) in the float one."""
    v = float(v)
    if math.isinf(v):
        return "AMB_INF" if v > 0 else "(-AMB_INF)"
    if v != 0 and not (1e-37 < abs(v) < 3e38):
        raise ConfigError("codegen literal", v, "a number within the range of float")
    return f"AMB_R({c_double(v)})"


class CWriter:
    """Collects the C of one program (see the module docstring).

    Parameters
    ----------
    sig_slot : dict
        Program signal index -> C expression of that signal (``s[3]``).
    special : dict
        Program signal index of a built-in signal -> C name (``t_s``, ``spd_m``, ...).
    prefix : str
        Prefix of the generated tables' names.
    """

    def __init__(self, sig_slot: dict[int, str], special: dict[int, str], prefix: str = "K",
                 whole_loop: bool = False, dt: float = 0.0,
                 state_offsets: dict[int, int] | None = None, runtime_params: bool = False):
        self.sig_slot = sig_slot
        self.special = special
        self.prefix = prefix
        #: the program includes the plant (the benchmark's whole loop), not a controller only
        self.whole_loop = whole_loop
        #: sample period [s]
        self.dt = dt
        #: the C engine's layout (piece -> offset in its state vector ``X``), or None
        self.state_offsets = state_offsets
        #: the C engine's one library per structure: the literals of :meth:`lit` and
        #: :meth:`dlit` are elements of the run-time array ``amb_L`` (:attr:`params`), the
        #: double tables of :meth:`table` are read from ``amb_P`` by the caller's layout
        self.runtime_params = runtime_params
        #: the values of the run-time literals ``amb_L[i]``, in order
        self.params: list[float] = []
        #: pieces whose output code may stop the run (:meth:`stop_if`)
        self.stops: set[int] = set()
        #: shared per-step helpers the emitted code needs ("kt": the Kang & Tsao cos cache)
        self.needs: set[str] = set()
        self.tables: list[tuple[str, str, np.ndarray]] = []   # (ctype, name, values)
        self._table_ids: dict[tuple, str] = {}
        self.out_code: dict[int, list[str]] = {}
        self.upd_code: dict[int, list[str]] = {}
        self._pi = -1
        self.flops = 0
        self.calls: dict[str, int] = {}
        self.nx = 0   # amb_real states
        self.nev = 0  # double states (event counters)
        # per piece (set by :meth:`begin`)
        self.block_name = ""
        self.piece = None
        self._ins: list[int] = []
        self._outs: list[int] = []
        self._xmap: list[str] = []

    # -- per piece ----------------------------------------------------------------------------
    def begin(self, index: int, block_name: str, piece, counters: Sequence[int]) -> None:
        """Start piece ``index``: its signals and its state (``counters`` in double)."""
        self._pi = index
        self.out_code[index] = []
        self.upd_code[index] = []
        self.block_name = block_name
        self.piece = piece
        self._ins = [int(i) for i in piece.inputs]
        self._outs = [int(i) for i in piece.outputs]
        cset = set(counters)
        self._xmap = []
        if self.state_offsets is not None:  # the engine's state vector, counters included
            off = int(self.state_offsets[index])
            self._xmap = [f"X[{off + k}]" for k in range(len(piece.state0))]
            return
        for k in range(len(piece.state0)):
            if k in cset:
                self._xmap.append(f"st->ev[{self.nev}]")
                self.nev += 1
            else:
                self._xmap.append(f"st->x[{self.nx}]")
                self.nx += 1

    def _signal(self, idx: int) -> str:
        if idx in self.special:
            return self.special[idx]
        if idx not in self.sig_slot:
            raise ConfigError(f"codegen block {self.block_name}", idx, "a signal of the program")
        return self.sig_slot[idx]

    def i(self, j: int) -> str:
        """C expression of the piece's input ``j``."""
        return self._signal(self._ins[j])

    def o(self, i: int) -> str:
        """C lvalue of the piece's output ``i``."""
        return self._signal(self._outs[i])

    def x(self, k: int) -> str:
        """C lvalue of the piece's state element ``k``."""
        return self._xmap[k]

    def x_base(self, k: int = 0) -> str:
        """``st->x + offset`` of state element ``k`` (a contiguous run of amb_real states)."""
        ref = self._xmap[k]
        for name in ("st->x", "X"):
            if ref.startswith(name + "["):
                return f"{name} + " + ref[len(name) + 1:-1]
        raise ValueError("not an amb_real state")

    # -- numbers ------------------------------------------------------------------------------
    def lit(self, v: float) -> str:
        """An ``amb_real`` literal (:func:`c_real`; in the C engine, double only, so without
        the float build's range check; with ``runtime_params``, a finite value is the next
        element of ``amb_L``, read at run time: the same double, so the same operations)."""
        if self.state_offsets is None:
            return c_real(v)
        v = float(v)
        if math.isinf(v):
            return "AMB_INF" if v > 0 else "(-AMB_INF)"
        if self.runtime_params:
            return self._param(v)
        return f"AMB_R({c_double(v)})"

    def dlit(self, v: float) -> str:
        """A double literal (:func:`c_double`; with ``runtime_params``, an element of
        ``amb_L`` as :meth:`lit`)."""
        if self.runtime_params and math.isfinite(float(v)):
            return self._param(float(v))
        return c_double(v)

    def switch(self, active) -> str | None:
        """A nonlinear block's switch field (``active``; 0 in the linearized copy that
        certification runs): None when the code is statically off (the identity or no stop),
        ``""`` when statically on, or with ``runtime_params`` a C condition read at run time
        (the program and its linearized copy then share one source)."""
        if self.runtime_params:
            return f"({self._param(float(active))} != 0.0)"
        return "" if active else None

    def _param(self, v: float) -> str:
        c_double(v)  # a finite number (NaN refused as in a literal)
        self.params.append(v)
        return f"amb_L[{len(self.params) - 1}]"

    def table(self, values, ctype: str = "amb_real") -> str:
        """Name of a ``static const`` table holding ``values`` (identical tables shared)."""
        if ctype not in ("amb_real", "double", "int"):
            raise ValueError(ctype)
        arr = np.asarray(values, np.float64 if ctype != "int" else np.int64).ravel()
        if ctype == "amb_real" and self.state_offsets is None:
            for v in arr:
                c_real(v)  # range check
        key = (ctype, arr.tobytes())
        if key in self._table_ids:
            return self._table_ids[key]
        name = f"{self.prefix}{len(self.tables)}"
        self.tables.append((ctype, name, arr))
        self._table_ids[key] = name
        return name

    # -- code ---------------------------------------------------------------------------------
    def out(self, code: str | Sequence[str]) -> None:
        """Statements of the output phase (run in the kernel's output order)."""
        self.out_code[self._pi].append(code if isinstance(code, str) else "\n".join(code))

    def upd(self, code: str | Sequence[str]) -> None:
        """Statements of the update phase (pieces without direct feedthrough)."""
        self.upd_code[self._pi].append(code if isinstance(code, str) else "\n".join(code))

    def stop_if(self, cond: str, status: int, detail: int) -> list[str]:
        """The C of a block's stop: at the first ``cond`` of the piece in this tick, the run
        stops with ``status`` after the piece's output (``info[2] = detail``), as the
        kernel's step returns its status. Empty outside the C engine."""
        if self.state_offsets is None:
            return []
        self.stops.add(self._pi)
        return [f"if (amb_status == 0 && ({cond})) {{",
                f"    info[2] = {int(detail)};", f"    amb_status = {int(status)};", "}"]

    def refuse(self, why: str) -> ConfigError:
        """The error of a piece that cannot be emitted (names the block)."""
        return ConfigError(f"codegen block {self.block_name!r}", self.piece.kind, why)

    def flop(self, n: int) -> None:
        """Count ``n`` floating-point operations of one step (the path with most work)."""
        self.flops += int(n)

    def fcall(self, name: str, n: int = 1) -> None:
        """Count ``n`` calls of a math function per step."""
        self.calls[name] = self.calls.get(name, 0) + int(n)

    def affine(self, parts: Sequence[tuple], dst: Sequence[str], w: str = "") -> list[str]:
        """``dst[i] = sum_j M1[i, j] v1[j] + sum_j M2[i, j] v2[j] + ...`` as C statements.

        ``parts``: ``(M, values)`` with ``M`` of shape ``(rows, len(values))``, or for a matrix
        interpolated in speed ``(M, values, (ga, gb))`` with ``M`` of shape ``(ng, rows,
        len(values))`` and ``ga``, ``gb`` C expressions of the offsets of the two grid points
        in its table (weight ``w``): each element then ``((1 - w) M[g] + w M[g1])``. One
        expression per row, terms in the order of the numba sums (``M1`` columns ascending,
        then ``M2`` ...), left-associated like them; structural zeros skipped (adding
        ``0 * x`` does not change a sum), coefficients 1 and -1 without a product.
        """
        rows = len(dst)
        exprs: list[list[tuple[str, str]]] = [[] for _ in range(rows)]
        for part in parts:
            mat, vals = np.asarray(part[0], np.float64), part[1]
            ncol = len(vals)
            if ncol == 0 or rows == 0:
                continue
            if len(part) == 2:
                mat = mat.reshape(rows, ncol)
                prods = [c for c in mat[mat != 0] if c not in (1.0, -1.0)]
                tab = self.table(prods) if prods else ""
                pos = 0
                for i in range(rows):
                    for j in range(ncol):
                        c = mat[i, j]
                        if c == 0.0:
                            continue
                        if c == 1.0:
                            exprs[i].append(("+", vals[j]))
                        elif c == -1.0:
                            exprs[i].append(("-", vals[j]))
                        else:
                            exprs[i].append(("+", f"{tab}[{pos}] * {vals[j]}"))
                            self.flop(1)
                            pos += 1
            else:
                ga, gb = part[2]
                mat = mat.reshape(-1, rows, ncol)
                nz = np.any(mat != 0, axis=0)
                tab = self.table(mat) if nz.any() else ""
                for i in range(rows):
                    for j in range(ncol):
                        if not nz[i, j]:
                            continue
                        r = i * ncol + j
                        exprs[i].append(("+", f"((AMB_R(1.0) - {w}) * {tab}[{ga} + {r}] + "
                                              f"{w} * {tab}[{gb} + {r}]) * {vals[j]}"))
                        self.flop(5)
        out = []
        for i in range(rows):
            if not exprs[i]:
                out.append(f"{dst[i]} = AMB_R(0.0);")
                continue
            sgn, e = exprs[i][0]
            text = e if sgn == "+" else f"-{e}"
            for sgn, e in exprs[i][1:]:
                text += f" {sgn} {e}"
                self.flop(1)
            out.append(f"{dst[i]} = {text};")
        return out

    def interp(self, grid: Sequence[float], speed: str) -> list[str]:
        """C of the interpolation weights in a speed grid (``interp_weights`` of the kernel).

        Declares ``int g, g1`` and ``amb_real w`` (``g1 = g``, ``w = 0`` for one speed).
        """
        grid = np.asarray(grid, np.float64)
        ng = len(grid)
        if ng == 1:
            return ["const int g = 0, g1 = 0;", "const amb_real w = AMB_R(0.0);"]
        tab = self.table(grid, "double")
        self.flop(3)
        return ["int g = 0, g1;", "amb_real w = AMB_R(0.0);",
                f"if ({speed} >= {tab}[{ng - 1}]) {{",
                f"    g = {ng - 2};", "    w = AMB_R(1.0);",
                f"}} else if ({speed} > {tab}[0]) {{",
                f"    while ({tab}[g + 1] < {speed}) ++g;",
                f"    w = (amb_real)(({speed} - {tab}[g]) / ({tab}[g + 1] - {tab}[g]));",
                "}", "g1 = g + 1;"]

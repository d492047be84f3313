"""``quantize``: an ADC or DAC of ``bits`` bits over ``[-range, range)`` (mid-tread).

Mid-tread: zero is an output level (a loop at rest gives 0, not +-q/2), the levels span
``-range .. range - q`` and an input beyond the range is clipped to the end codes.

Nonlinear: certification and the python-control twin take it as the identity (quantization
off).

Equations
---------
Step ``q = 2 range / 2^bits``; code ``n = floor(u / q + 1/2)`` (round to nearest, ties up),
clamped to the converter's codes ``-2^(bits-1) .. 2^(bits-1) - 1``; ``y = n q`` on every
channel (direct feedthrough; a NaN stays NaN, for the divergence check to name). The linear
stand-in is ``y = u`` (``active = 0``).

States
------
None: its layout has no state fields (a static block).

Inputs / outputs
----------------
Input: one signal reference of any width ``w``; output ``y``: width ``w``; ``range`` one for
every channel or one per channel.

Units
-----
Unit-agnostic: ``range`` (the full-scale half range) and ``q`` are in the units of ``u``
(e.g. [V] at a converter); ``y`` in those units.

Source
------
amblab (a uniform mid-tread quantizer as a converter model).
"""

from __future__ import annotations

import math

import numpy as np

from ...errors import ConfigError
from ._base import Block, BlockSpec, Layout, Piece

__all__ = ["BLOCK", "add", "MAX_BITS"]

MAX_BITS = 32
LAYOUT = Layout(ints=("active",), floats=("q", "nmin", "nmax"))
_ACT, _Q, _NMIN, _NMAX = (LAYOUT.at(n) for n in ("active", "q", "nmin", "nmax"))


def add(b, y: str, u: str, bits: int, range_: float | list) -> None:
    """``y = quantized u`` (``bits`` bits over ``[-range_, range_)``, mid-tread).

    Parameters
    ----------
    y, u : str
        Output signal and input signal reference.
    bits : int
        Converter resolution, 1 .. :data:`MAX_BITS`.
    range_ : float or sequence of float
        Full-scale half range (one or per channel, > 0, in the units of ``u``).
    """
    if isinstance(bits, bool) or not isinstance(bits, int | np.integer) or \
            not 1 <= bits <= MAX_BITS:
        raise ConfigError(f"quantize {y}.bits", bits, f"an integer 1 .. {MAX_BITS}")
    r = np.atleast_1d(np.asarray(range_, float))
    if r.ndim != 1 or not np.all(np.isfinite(r)) or np.any(r <= 0):
        raise ConfigError(f"quantize {y}.range", range_, "finite ranges > 0 (one or per "
                          "channel)")
    b._add(BlockSpec(BLOCK.kind, f"quant:{y}", [u], y, {"bits": int(bits), "range": r}))


def output(sig, state, par, ipar, in_idx, out_idx, i0, ni, o0, no, p0, q0, s0, scratch,
           shared, info, dt):
    act = ipar[q0 + _ACT]
    qa = p0 + ipar[q0 + _Q]
    lo = p0 + ipar[q0 + _NMIN]
    hi = p0 + ipar[q0 + _NMAX]
    for i in range(no):
        x = sig[in_idx[i0 + i]]
        if act:
            v = x / par[qa + i] + 0.5
            if v < par[lo + i] + 1.0:  # floor(v) <= nmin: the lowest code
                n = par[lo + i]
            elif v >= par[hi + i]:
                n = par[hi + i]
            elif v == v:
                n = float(math.floor(v))
            else:  # NaN stays NaN (the divergence check names it)
                n = v
            x = n * par[qa + i]
        sig[out_idx[o0 + i]] = x
    return 0


class _Quantize(Block):
    kind = "quantize"
    linear = False
    linear_note = "treated as the identity (quantization off)"
    layout = LAYOUT
    switch_field = "active"
    add = staticmethod(add)
    output = staticmethod(output)

    def check_inputs(self, spec, in_widths, out_width):
        self.one_or_per_channel(spec, "range", out_width)

    def lower(self, spec, in_idx, out_idx, dt):
        w = len(in_idx)
        half = 2.0 ** (spec.data["bits"] - 1)
        q = np.broadcast_to(spec.data["range"], w) / half
        par, ipar, st0 = LAYOUT.pack(active=1, q=q, nmin=np.full(w, -half),
                                     nmax=np.full(w, half - 1.0))
        yield Piece(self.kind, True, in_idx, out_idx, par, ipar, st0)

    statespace = staticmethod(Block.identity_twin)

    def emit_c(self, piece, cw):
        f = LAYOUT.unpack(piece)
        cw.out("double v, n;")
        act = cw.switch(f["active"])  # off (certification): the identity
        for i in range(len(piece.outputs)):
            if act is None:
                cw.out(f"{cw.o(i)} = {cw.i(i)};")
                continue
            q, lo, hi = (cw.dlit(float(f[k][i])) for k in ("q", "nmin", "nmax"))
            lo1 = cw.dlit(float(f["nmin"][i]) + 1.0)
            code = [f"v = (double){cw.i(i)} / {q} + 0.5;",
                    f"if (v < {lo1}) n = {lo}; else if (v >= {hi}) n = {hi};",
                    "else if (v == v) n = floor(v); else n = v;",
                    f"{cw.o(i)} = (amb_real)(n * {q});"]
            if act:
                code = [f"if ({act}) {{", *(f"    {c}" for c in code), "} else {",
                        f"    {cw.o(i)} = {cw.i(i)};", "}"]
            cw.out(code)
            cw.fcall("floor")
            cw.flop(3)


BLOCK = _Quantize()

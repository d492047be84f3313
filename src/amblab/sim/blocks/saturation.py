"""``saturation``: ``y = clip(u, lo, hi)`` per channel (e.g. an amplifier's output limits).

Nonlinear: certification and the python-control twin treat it as the identity (limits off),
and :attr:`amblab.sim.certify.Certificate.notes` says so.

Equations
---------
On every channel ``i`` (direct feedthrough)::

    y_i = lo_i   if u_i < lo_i
          hi_i   if u_i > hi_i
          u_i    otherwise (a NaN passes through)

``-inf`` / ``inf`` for a one-sided limit; the linear stand-in is ``y = u`` (``active = 0``).

States
------
None: its layout has no state fields (a static block).

Inputs / outputs
----------------
Input: one signal reference of any width ``w``; output ``y``: width ``w``; ``lo``, ``hi`` one
for every channel or one per channel.

Units
-----
Unit-agnostic: ``lo``, ``hi`` are in the units of ``u`` (e.g. [V] of an amplifier's output);
``y`` in those units.

Source
------
amblab (a physical limit).
"""

from __future__ import annotations

import numpy as np

from ...errors import ConfigError
from ._base import Block, BlockSpec, Layout, Piece

__all__ = ["BLOCK", "add"]

LAYOUT = Layout(ints=("active",), floats=("lo", "hi"))
_ACT, _LO, _HI = LAYOUT.at("active"), LAYOUT.at("lo"), LAYOUT.at("hi")


def add(b, y: str, u: str, lo, hi) -> None:
    """``y = clip(u, lo, hi)`` on every channel of ``u``.

    Parameters
    ----------
    y, u : str
        Output signal name and input signal reference.
    lo, hi : float or sequence of float
        Lower and upper limit (one for every channel, or one per channel) in the units of
        ``u``; ``lo < hi``, ``-inf`` / ``inf`` for a one-sided limit.
    """
    lo_ = np.atleast_1d(np.asarray(lo, float))
    hi_ = np.atleast_1d(np.asarray(hi, float))
    if lo_.ndim != 1 or hi_.ndim != 1 or np.any(np.isnan(lo_)) or np.any(np.isnan(hi_)):
        raise ConfigError(f"saturation {y}.lo", (lo, hi), "numbers or one per channel")
    if len(lo_) != len(hi_) and 1 not in (len(lo_), len(hi_)):
        raise ConfigError(f"saturation {y}.hi", (lo, hi), "as many upper as lower limits")
    if np.any(np.broadcast_to(lo_, max(len(lo_), len(hi_))) >=
              np.broadcast_to(hi_, max(len(lo_), len(hi_)))):
        raise ConfigError(f"saturation {y}.lo", (lo, hi), "lo < hi on every channel")
    b._add(BlockSpec(BLOCK.kind, f"sat:{y}", [u], y, {"lo": lo_, "hi": hi_}))


def output(sig, state, par, ipar, in_idx, out_idx, i0, ni, o0, no, p0, q0, s0, scratch,
           shared, info, dt):
    act = ipar[q0 + _ACT]
    lo0 = p0 + ipar[q0 + _LO]
    hi0 = p0 + ipar[q0 + _HI]
    for i in range(no):
        x = sig[in_idx[i0 + i]]
        if act:
            if x < par[lo0 + i]:
                x = par[lo0 + i]
            elif x > par[hi0 + i]:
                x = par[hi0 + i]
        sig[out_idx[o0 + i]] = x
    return 0


class _Saturation(Block):
    kind = "saturation"
    linear = False
    linear_note = "treated as the identity (saturation off)"
    layout = LAYOUT
    switch_field = "active"
    add = staticmethod(add)
    output = staticmethod(output)

    def check_inputs(self, spec, in_widths, out_width):
        for key in ("lo", "hi"):
            self.one_or_per_channel(spec, key, out_width)

    def lower(self, spec, in_idx, out_idx, dt):
        w = len(in_idx)
        par, ipar, st0 = LAYOUT.pack(active=1, lo=np.broadcast_to(spec.data["lo"], w),
                                     hi=np.broadcast_to(spec.data["hi"], w))
        yield Piece(self.kind, True, in_idx, out_idx, par, ipar, st0)

    statespace = staticmethod(Block.identity_twin)


    def emit_c(self, piece, cw):
        f = LAYOUT.unpack(piece)
        cw.out("amb_real v;")
        act = cw.switch(f["active"])  # off (certification): the identity
        for i in range(len(piece.outputs)):
            lines = [f"v = {cw.i(i)};"]
            lo, hi = float(f["lo"][i]), float(f["hi"][i])
            cond = []
            if act is None:
                lo, hi = -np.inf, np.inf
            if lo > -np.inf:
                cond.append(f"if (v < {cw.lit(lo)}) v = {cw.lit(lo)};")
            if hi < np.inf:
                cond.append(("else " if cond else "") + f"if (v > {cw.lit(hi)}) v = {cw.lit(hi)};")
            if act and cond:
                cond = [f"if ({act}) {{", *(f"    {c}" for c in cond), "}"]
            cw.out(lines + cond + [f"{cw.o(i)} = v;"])


BLOCK = _Saturation()

"""``slew``: a slew-rate limit ``|y[k] - y[k-1]| <= rate dt`` per channel (an amplifier's).

Nonlinear: certification and the python-control twin take it as the identity (slew limit
off; its state, the last output, is then ``u[k-1]`` and enters nothing).

Equations
---------
``y[k] = y[k-1] + clip(u[k] - y[k-1], -rate dt, rate dt)``, ``y[-1] = 0``: the output follows
the input at most ``rate`` units per second (e.g. V/s of an amplifier's output voltage). Direct
feedthrough; ``y[k]`` is stored as the next tick's ``y[k-1]``. The linear stand-in is ``y = u``
(``active = 0``).

States
------
``last``
    Per channel, the last output ``y[k-1]`` (one float per channel, 0 at the start).

Inputs / outputs
----------------
Input: one signal reference of any width ``w``; output ``y``: width ``w``; ``rate_per_s`` one
for every channel or one per channel.

Units
-----
Unit-agnostic: ``rate_per_s`` is in the units of ``u`` per second (e.g. [V/s]); ``y`` in the
units of ``u``; ``dt`` [s].

Source
------
amblab (a physical limit).
"""

from __future__ import annotations

import numpy as np

from ...errors import ConfigError
from ._base import Block, BlockSpec, Layout, Piece

__all__ = ["BLOCK", "add"]

LAYOUT = Layout(ints=("active",), floats=("step",), states=("last",))
_ACT, _STEP = LAYOUT.at("active"), LAYOUT.at("step")


def add(b, y: str, u: str, rate_per_s) -> None:
    """``y`` follows ``u`` at most ``rate_per_s`` units per second (one or per channel, > 0,
    ``inf``: no limit)."""
    r = np.atleast_1d(np.asarray(rate_per_s, float))
    if r.ndim != 1 or np.any(np.isnan(r)) or np.any(r <= 0):
        raise ConfigError(f"slew {y}.rate_per_s", rate_per_s,
                          "rates > 0 per second (one or per channel)")
    b._add(BlockSpec(BLOCK.kind, f"slew:{y}", [u], y, {"rate": r}))


def output(sig, state, par, ipar, in_idx, out_idx, i0, ni, o0, no, p0, q0, s0, scratch,
           shared, info, dt):
    act = ipar[q0 + _ACT]
    m0 = p0 + ipar[q0 + _STEP]
    for i in range(no):
        x = sig[in_idx[i0 + i]]
        if act:
            last = state[s0 + i]
            d = x - last
            if d > par[m0 + i]:
                x = last + par[m0 + i]
            elif d < -par[m0 + i]:
                x = last - par[m0 + i]
        state[s0 + i] = x
        sig[out_idx[o0 + i]] = x
    return 0


class _Slew(Block):
    kind = "slew"
    linear = False
    linear_note = "treated as the identity (slew-rate limit off)"
    layout = LAYOUT
    switch_field = "active"
    add = staticmethod(add)
    output = staticmethod(output)

    def check_inputs(self, spec, in_widths, out_width):
        self.one_or_per_channel(spec, "rate", out_width)

    def lower(self, spec, in_idx, out_idx, dt):
        w = len(in_idx)
        par, ipar, st0 = LAYOUT.pack(active=1, step=np.broadcast_to(spec.data["rate"], w) * dt,
                                     last=np.zeros(w))
        yield Piece(self.kind, True, in_idx, out_idx, par, ipar, st0)

    statespace = staticmethod(Block.identity_twin)

    def emit_c(self, piece, cw):
        f = LAYOUT.unpack(piece)
        cw.out("amb_real v, d;")
        act = cw.switch(f["active"])  # off (certification): the identity
        for i in range(len(piece.outputs)):
            m = float(f["step"][i])
            lines = [f"v = {cw.i(i)};"]
            if m < np.inf and act is not None:
                lim = [f"d = v - {cw.x(i)};",
                       f"if (d > {cw.lit(m)}) v = {cw.x(i)} + {cw.lit(m)};",
                       f"else if (d < -{cw.lit(m)}) v = {cw.x(i)} - {cw.lit(m)};"]
                lines += [f"if ({act}) {{", *(f"    {c}" for c in lim), "}"] if act else lim
                cw.flop(2)
            cw.out(lines + [f"{cw.x(i)} = v;", f"{cw.o(i)} = v;"])


BLOCK = _Slew()

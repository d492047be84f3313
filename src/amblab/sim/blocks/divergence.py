"""``divergence``: stop the run when a signal is not finite or beyond a stated bound.

``y = max_i |u_i| / bound_i`` (one channel: how close the worst channel is to its bound,
read by nothing); when a channel is NaN, infinite or ``|u_i| > bound_i`` (to rounding: the
step multiplies by ``1 / bound_i``) the step returns :data:`STATUS` and the run stops at
that tick with a :class:`amblab.errors.SimulationError` naming the signal, the channel, the
time and the speed ("the loop diverged"). The runner puts one on the plant outputs ``y`` and
the commands ``u`` of every loop (bounds: :data:`amblab.scenario.limits.DIVERGED_ABOVE`), so
that a run never ends normally with 1e12 V.

Certification takes it with the stop off; its python-control twin is 0 (the output is
nonlinear and nothing reads it).

Equations
---------
::

    r_i = |u_i| (1 / bound_i),   y_k = max(0, max_i r_i)
    stop (status STATUS) at the first channel i with not r_i <= 1 (NaN included)

States
------
None: its layout has no state fields (a static check).

Inputs / outputs
----------------
Input: the checked references ``u`` concatenated, any width ``w``; output ``y``: one channel.
``bound`` one for every channel or one per channel; ``channels``, ``units`` (``w`` names,
optional) only for the error.

Units
-----
Unit-agnostic: each bound is in its channel's units (``units`` names them for the error); the
output is dimensionless (a fraction of the bound).

Source
------
amblab (a guard of the run).
"""

from __future__ import annotations

from collections.abc import Sequence

import control
import numpy as np

from ...errors import ConfigError, SimulationError
from ._base import Block, BlockSpec, Layout, Piece, listify

__all__ = ["BLOCK", "STATUS", "add"]

STATUS = 3  # a checked signal is not finite or beyond its bound
LAYOUT = Layout(ints=("active",), floats=("inv_bound",))
_ACT, _B = LAYOUT.at("active"), LAYOUT.at("inv_bound")


def add(b, y: str, u: str | Sequence[str], bound, channels: Sequence[str] | None = None,
        units: Sequence[str] | None = None) -> None:
    """``y = max_i |u_i| / bound_i``; stop when a channel of ``u`` is not finite or
    ``|u_i| > bound_i``.

    Parameters
    ----------
    y : str
        Output signal (one channel: the worst channel's fraction of its bound).
    u : str or sequence of str
        Checked signal references (concatenated).
    bound : float or sequence of float
        One bound for every channel or one per channel (> 0, in the channels' units).
    channels, units : sequence of str, optional
        Names ``"signal.channel"`` and units of the channels (for the error).
    """
    bd = np.atleast_1d(np.asarray(bound, float))
    if bd.ndim != 1 or np.any(np.isnan(bd)) or np.any(bd <= 0):
        raise ConfigError(f"divergence {y}.bound", bound, "bounds > 0 (one or per channel)")
    refs = listify(u)
    b._add(BlockSpec(BLOCK.kind, "divergence:" + "+".join(refs), refs, y,
                     {"bound": bd, "channels": list(channels or []),
                      "units": list(units or [])}))


def output(sig, state, par, ipar, in_idx, out_idx, i0, ni, o0, no, p0, q0, s0, scratch,
           shared, info, dt):
    act = ipar[q0 + _ACT]
    b0 = p0 + ipar[q0 + _B]
    status = 0
    worst = 0.0
    for i in range(ni):
        r = abs(sig[in_idx[i0 + i]]) * par[b0 + i]   # |x| / bound
        if r > worst:
            worst = r
        if act and status == 0 and not r <= 1.0:  # NaN fails every comparison
            info[2] = i
            status = STATUS
    sig[out_idx[o0]] = worst
    return status


class _Divergence(Block):
    kind = "divergence"
    linear = False
    linear_note = "the divergence stop off (its output read by nothing)"
    layout = LAYOUT
    switch_field = "active"
    add = staticmethod(add)
    output = staticmethod(output)

    def check_inputs(self, spec, in_widths, out_width):
        w = sum(in_widths)
        spec.data["width"] = w
        for key in ("channels", "units"):
            if spec.data[key] and len(spec.data[key]) != w:
                raise ConfigError(f"{spec.name}.{key}", spec.data[key], f"{w} names")
        self.one_or_per_channel(spec, "bound", w)

    def out_width(self, spec, in_width):
        return 1

    def lower(self, spec, in_idx, out_idx, dt):
        par, ipar, st0 = LAYOUT.pack(active=1, inv_bound=1.0 / np.broadcast_to(spec.data["bound"],
                                                                           len(in_idx)))
        yield Piece(self.kind, True, in_idx, out_idx, par, ipar, st0)

    def statespace(self, spec, ctx):  # its output is nonlinear and read by nothing: 0
        return control.ss([], [], [], np.zeros((1, spec.data["width"])), ctx.dt)

    def stop_error(self, spec, status, info, t_s, speed_hz):
        i = int(info[0])
        names, units = spec.data["channels"], spec.data["units"]
        ch = names[i] if names else f"{spec.inputs}[{i}]"
        unit = units[i] if units else ""
        bd = spec.data["bound"]
        bound = float(bd[i] if len(bd) > 1 else bd[0])
        exc = SimulationError(
            f"the loop diverged: {ch} is not finite or beyond {bound:.3g} {unit} at "
            f"t = {t_s:.6g} s (speed {speed_hz:.6g} Hz; block {spec.name!r})")
        exc.stop = {"reason": "diverged", "block": spec.name, "channel": ch, "bound": bound,
                    "unit": unit, "t_s": float(t_s), "speed_hz": float(speed_hz)}
        return exc

    def emit_c(self, piece, cw):
        # the worst channel's |x| / bound; the stop only in the C engine (cw.stop_if)
        f = LAYOUT.unpack(piece)
        inv = f["inv_bound"]
        lines = ["amb_real worst = AMB_R(0.0), r;"]
        act = cw.switch(f["active"])  # off (certification): no stop
        for i in range(len(piece.inputs)):
            lines += [f"r = fabs({cw.i(i)}) * {cw.lit(float(inv[i]))};",
                      "if (r > worst) worst = r;"]
            if act is not None:
                cond = "!(r <= AMB_R(1.0))"  # NaN included
                lines += cw.stop_if(f"{act} && {cond}" if act else cond, STATUS, i)
        cw.flop(len(piece.inputs))
        cw.out(lines + [f"{cw.o(0)} = worst;"])


BLOCK = _Divergence()

"""``divergence``: stop the run when a signal is not finite or beyond a stated bound.

``y = u`` (a pass-through nobody needs to read); when a channel is NaN, infinite or
``|u_i| > bound_i`` the step returns :data:`STATUS` and the run stops at that tick with a
:class:`amblab.errors.SimulationError` naming the signal, the channel, the time and the speed
("the loop diverged"). The runner puts one on the plant outputs ``y`` and the commands ``u``
of every loop (bounds: :data:`amblab.limits.DIVERGED_ABOVE`), so that a run never ends
normally with 1e12 V.

Certification and the python-control twin take it as the identity with the stop off.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ...errors import ConfigError, SimulationError
from ._base import Block, BlockSpec, Layout, Piece, listify

__all__ = ["BLOCK", "STATUS", "add"]

STATUS = 3  # a checked signal is not finite or beyond its bound
LAYOUT = Layout(ints=("active",), floats=("bound",))
_ACT, _B = LAYOUT.at("active"), LAYOUT.at("bound")


def add(b, y: str, u: str | Sequence[str], bound, channels: Sequence[str] | None = None,
        units: Sequence[str] | None = None) -> None:
    """``y = u``; stop when a channel of ``u`` is not finite or ``|u_i| > bound_i``.

    Parameters
    ----------
    y : str
        Output signal (a copy of the inputs).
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
    b._add(BlockSpec("divergence", "divergence:" + "+".join(refs), refs, y,
                     {"bound": bd, "channels": list(channels or []),
                      "units": list(units or [])}))


def output(sig, state, par, ipar, in_idx, out_idx, i0, ni, o0, no, p0, q0, s0, scratch,
           shared, info, dt):
    act = ipar[q0 + _ACT]
    b0 = p0 + ipar[q0 + _B]
    status = 0
    for i in range(no):
        x = sig[in_idx[i0 + i]]
        sig[out_idx[o0 + i]] = x
        if act and status == 0 and not abs(x) <= par[b0 + i]:  # NaN fails every comparison
            info[2] = i
            status = STATUS
    return status


class _Divergence(Block):
    kind = "divergence"
    method = "divergence"
    opcode = 17
    linear = False
    linear_note = "the identity with the divergence stop off"
    layout = LAYOUT
    switch_field = "active"
    add = staticmethod(add)
    output = staticmethod(output)

    def check_inputs(self, spec, in_widths, out_width):
        w = sum(in_widths)
        for key in ("channels", "units"):
            if spec.data[key] and len(spec.data[key]) != w:
                raise ConfigError(f"{spec.name}.{key}", spec.data[key], f"{w} names")
        self.one_or_per_channel(spec, "bound", w)

    def out_width(self, spec, in_width):
        total, i = 0, 0
        while i < len(spec.inputs):
            total += in_width(i)
            i += 1
        return total

    def lower(self, spec, in_idx, out_idx, dt):
        par, ipar, st0 = LAYOUT.pack(active=1,
                                     bound=np.broadcast_to(spec.data["bound"], len(in_idx)))
        yield Piece("divergence", True, in_idx, out_idx, par, ipar, st0)

    statespace = staticmethod(Block.identity_twin)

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
        # the pass-through; the stop is the engine's (a check of the plant side)
        for i in range(len(piece.outputs)):
            cw.out(f"{cw.o(i)} = {cw.i(i)};")


BLOCK = _Divergence()

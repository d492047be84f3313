"""``touchdown``: the radial displacement of each bearing plane against its clearance.

Output: each plane's ``x``, ``y`` [m] (``2 P`` channels, ``W u``: the plane's channel
combinations, weights to metres, :class:`amblab.plants.planes.BearingPlane`). When a plane's
radial displacement ``sqrt(x^2 + y^2)`` exceeds its clearance ``c`` (the air gap / backup
bearing clearance, compared as ``x^2 + y^2 > c^2``) the step returns :data:`STATUS` and the
run stops at that tick with :class:`amblab.errors.TouchdownError` naming the plane, the time
and the speed (``touchdown = "stop"``). No contact model: the rotor is not continued into the
backup bearing (``touchdown = "contact"`` is not built; see notes/issue14a.md).

Certification and the python-control twin take the block as its linear part (the gain ``W``)
with the stop off: the certificate is about the linear loop inside the clearance.

Equations
---------
::

    [x_p, y_p] = rows 2p, 2p + 1 of W u_k          (output, direct feedthrough)
    stop (status STATUS) if x_p^2 + y_p^2 > c_p^2   for the first such plane p

The C code emits ``W u`` only (the stop is the engine's, a check of the plant side).

States
------
None: its layout has no state fields (a static gain and a check).

Inputs / outputs
----------------
Input: the references ``u`` concatenated, width ``W.shape[1]``; output ``y``: ``2 P`` channels,
``x`` then ``y`` of plane 0, then of plane 1, ...

Units
-----
``W`` converts the inputs' units to metres: the output is in [m], ``clearance_m`` [m] (> 0;
``inf``: never stops).

Source
------
amblab (a physical limit: a stop at the clearance, no contact model).
"""

from __future__ import annotations

from collections.abc import Sequence

import control
import numpy as np

from ...errors import ConfigError, TouchdownError
from ._base import Block, BlockSpec, Layout, Piece, listify
from ._kern import dot_acc

__all__ = ["BLOCK", "STATUS", "add"]

STATUS = 2  # a plane's radial displacement exceeded its clearance
LAYOUT = Layout(ints=("active", "planes"), floats=("w", "c2"))
_ACT, _NP, _W, _C2 = (LAYOUT.at(n) for n in ("active", "planes", "w", "c2"))


def add(b, y: str, u: str | Sequence[str], weights, clearance_m, planes: Sequence[str]) -> None:
    """Bearing planes' ``x``, ``y`` [m] as signal ``y``; stop when one leaves its clearance.

    Parameters
    ----------
    y : str
        Output signal (``2 P`` channels: ``x``, ``y`` of plane 0, then of plane 1, ...).
    u : str or sequence of str
        Input signal references (concatenated).
    weights : array_like, shape (2 P, n)
        Rows: a plane's ``x`` then ``y`` as weighted sums of the inputs (weights to m).
    clearance_m : sequence of float
        Radial clearance of each plane [m] (> 0; ``inf``: never stops).
    planes : sequence of str
        Plane names (for the error).
    """
    w = np.atleast_2d(np.asarray(weights, float))
    c = np.atleast_1d(np.asarray(clearance_m, float))
    names = [str(p) for p in planes]
    if w.ndim != 2 or w.shape[0] != 2 * len(names) or not np.all(np.isfinite(w)):
        raise ConfigError(f"touchdown {y}.weights", w.shape, f"finite weights of shape "
                          f"({2 * len(names)}, inputs): x and y of each of {len(names)} planes")
    if c.shape != (len(names),) or np.any(np.isnan(c)) or np.any(c <= 0):
        raise ConfigError(f"touchdown {y}.clearance_m", clearance_m,
                          f"{len(names)} clearances [m] > 0, one per plane")
    b._add(BlockSpec(BLOCK.kind, f"touchdown:{y}", listify(u), y,
                     {"W": w, "c": c, "planes": names}))


def output(sig, state, par, ipar, in_idx, out_idx, i0, ni, o0, no, p0, q0, s0, scratch,
           shared, info, dt):
    k0 = p0 + ipar[q0 + _W]
    c0 = p0 + ipar[q0 + _C2]
    act = ipar[q0 + _ACT]
    status = 0
    for j in range(ni):
        scratch[j] = sig[in_idx[i0 + j]]
    for i in range(no):
        acc = dot_acc(0.0, par, k0 + i * ni, scratch, 0, ni)
        sig[out_idx[o0 + i]] = acc
        scratch[ni + i] = acc
    if act:
        for p in range(ipar[q0 + _NP]):
            x = scratch[ni + 2 * p]
            y = scratch[ni + 2 * p + 1]
            if status == 0 and x * x + y * y > par[c0 + p]:
                info[2] = p
                status = STATUS
    return status


class _Touchdown(Block):
    kind = "touchdown"
    linear = False
    linear_note = ("the planes' displacements (linear) with the touchdown stop off: the "
                   "certificate is the loop inside the clearance")
    layout = LAYOUT
    switch_field = "active"
    add = staticmethod(add)
    output = staticmethod(output)

    def out_width(self, spec, in_width):
        return spec.data["W"].shape[0]

    def check_inputs(self, spec, in_widths, out_width):
        self._need(spec, in_widths, spec.data["W"].shape[1])

    def lower(self, spec, in_idx, out_idx, dt):
        c = spec.data["c"]
        par, ipar, st0 = LAYOUT.pack(active=1, planes=len(c), w=spec.data["W"], c2=c * c)
        yield Piece(self.kind, True, in_idx, out_idx, par, ipar, st0)

    def statespace(self, spec, ctx):
        return control.ss([], [], [], spec.data["W"], ctx.dt)

    def stop_error(self, spec, status, info, t_s, speed_hz):
        p = int(info[0])
        plane, c = spec.data["planes"][p], float(spec.data["c"][p])
        exc = TouchdownError(
            f"touchdown: plane {plane!r} left its clearance of {c * 1e6:.6g} um at "
            f"t = {t_s:.6g} s (speed {speed_hz:.6g} Hz; block {spec.name!r})")
        exc.stop = {"reason": "touchdown", "block": spec.name, "plane": plane,
                    "clearance_m": c, "t_s": float(t_s), "speed_hz": float(speed_hz)}
        return exc

    def error(self, status, info, name, t_s):
        return TouchdownError(f"touchdown in block {name!r} (plane {int(info[0])}) at "
                              f"t = {t_s:.6g} s")

    def emit_c(self, piece, cw):
        # the planes' displacements; the stop only in the C engine (cw.stop_if)
        f = LAYOUT.unpack(piece)
        w = f["w"]
        ni, no = len(piece.inputs), len(piece.outputs)
        lines = cw.affine([(w.reshape(no, ni), [cw.i(j) for j in range(ni)])],
                          [cw.o(i) for i in range(no)])
        act = cw.switch(f["active"])  # off (certification): no stop
        if act is not None:
            for p in range(f["planes"]):
                x, y = cw.o(2 * p), cw.o(2 * p + 1)
                cond = f"{x} * {x} + {y} * {y} > {cw.dlit(float(f['c2'][p]))}"
                lines += cw.stop_if(f"{act} && {cond}" if act else cond, STATUS, p)
        cw.out(lines)


BLOCK = _Touchdown()

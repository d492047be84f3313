"""Lowering of the Okada blocks: the angular repetitive controller and the tick delay.

Kept out of :mod:`amblab.sim.program` so the builder stays small; the builder methods
:meth:`LoopBuilder.angle_rc` and :meth:`LoopBuilder.delay` validate with the functions here.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ConfigError
from . import kernel as K

__all__ = ["angle_rc_data", "lower_angle_rc", "lower_delay", "counter_states"]


def _vec(name: str, x, n: int | None = None) -> np.ndarray:
    arr = np.asarray(x, float).ravel()
    if (n is not None and arr.shape != (n,)) or not np.all(np.isfinite(arr)):
        raise ConfigError(name, np.shape(x), f"{n} finite numbers" if n else "finite numbers")
    return arr


def _coeffs(name: str, f_e, f_x, a_z, b_z, c_z, l_z, dc: bool):
    f_e = _vec(f"{name}.f_e", f_e)
    if not dc:
        f_e = np.concatenate([f_e, [0.0]])
    if len(f_e) < 2:
        raise ConfigError(f"{name}.f_e", len(f_e), "N >= 2 gains (one per sample of a "
                          "revolution)")
    f_x = _vec(f"{name}.f_x", f_x)
    nz = len(f_x)
    a_z = np.asarray(a_z, float).reshape(nz, nz) if nz else np.zeros((0, 0))
    if not np.all(np.isfinite(a_z)):
        raise ConfigError(f"{name}.a_z", "non-finite", "finite numbers")
    return np.concatenate([f_e, f_x, a_z.ravel(), _vec(f"{name}.b_z", b_z, nz),
                           _vec(f"{name}.c_z", c_z, nz), _vec(f"{name}.l_z", l_z, nz)]), \
        len(f_e), nz


def angle_rc_data(name: str, f_e, f_x, a_z, b_z, c_z, l_z, min_speed_hz: float,
                  t_on_s: float, gated: str, dc: bool = True, grid_hz=None) -> dict:
    """Validated coefficients of an angular repetitive-controller block.

    ``dc=False`` (DC-free internal model): ``f_e`` has ``N - 1`` gains; stored padded to N.
    ``grid_hz`` (gain scheduling): each coefficient argument is a list with one entry per
    grid speed [Hz]; they are interpolated linearly in the measured speed (clamped).
    """
    if grid_hz is None:
        grid = [0.0]
        sets = [(f_e, f_x, a_z, b_z, c_z, l_z)]
    else:
        grid = [float(g) for g in grid_hz]
        if len(grid) < 1 or any(not math.isfinite(g) for g in grid) or \
                any(b <= a for a, b in zip(grid, grid[1:], strict=False)):
            raise ConfigError(f"{name}.grid_hz", grid_hz, "increasing finite speeds [Hz]")
        sets = list(zip(f_e, f_x, a_z, b_z, c_z, l_z, strict=True))
        if len(sets) != len(grid):
            raise ConfigError(f"{name}.grid_hz", len(grid), f"{len(sets)} speeds, one per "
                              "coefficient set")
    blocks = [_coeffs(name, *cs, dc) for cs in sets]
    n, nz = blocks[0][1], blocks[0][2]
    if any(bl[1] != n or bl[2] != nz for bl in blocks):
        raise ConfigError(f"{name}.f_e", "shape change over the grid", "equal N and n_x")
    if not (math.isfinite(min_speed_hz) and min_speed_hz >= 0):
        raise ConfigError(f"{name}.min_speed_hz", min_speed_hz, "a speed >= 0 [Hz]")
    if not (math.isfinite(t_on_s) and t_on_s >= 0):
        raise ConfigError(f"{name}.t_on_s", t_on_s, "a time >= 0 [s]")
    if gated not in ("hold", "zero"):
        raise ConfigError(f"{name}.gated", gated, '"hold" or "zero"')
    return {"grid": np.array(grid), "blocks": np.concatenate([bl[0] for bl in blocks]),
            "nz": nz, "min_speed": float(min_speed_hz), "t_on": float(t_on_s),
            "hold": 1.0 if gated == "hold" else 0.0, "N": n, "dc": 1.0 if dc else 0.0}


def lower_angle_rc(d: dict, in_idx: np.ndarray, out_idx: np.ndarray):
    """Kernel piece ``(op, feed, in, out, par, ipar, state0)`` of an angle RC block."""
    n = d["N"]
    nz = d["nz"]
    par = np.concatenate([d["grid"], d["blocks"],
                          [d["min_speed"], d["t_on"], d["hold"], d["dc"]]])
    ipar = np.array([n, nz, len(d["grid"])], np.int64)
    st0 = np.concatenate([np.zeros(2 * n + nz + 1), [-1e300]])
    return (K.OP_ANGLE_RC, 1, in_idx, out_idx, par, ipar, st0)


def lower_delay(ticks: int, in_idx: np.ndarray, out_idx: np.ndarray):
    """Kernel piece of a delay of ``ticks`` samples on every channel."""
    w = len(in_idx)
    return (K.OP_DELAY, 0, in_idx, out_idx, np.zeros(0), np.array([ticks], np.int64),
            np.zeros(w * ticks))


def counter_states(prog) -> np.ndarray:
    """Indices of the event-counter states (not linear states) of the angle blocks."""
    a = prog.arrays
    out = [int(a["s_ptr"][b + 1]) - 1 for b in range(len(a["ops"]))
           if a["ops"][b] in (K.OP_ANGLE_LTI, K.OP_ANGLE_RC)]
    return np.array(out, np.int64)

"""The controller side of a scenario's loop as C99, with a trace of a run to replay it.

The controller side is every block the runner builds except the plant: fed by the measured
output ``ym``, the measured speed and angle and the time, producing the control ``u``
(:func:`amblab.runner.build_loop`: ``e = -ym``, the plug-ins and their gates, ``e_c``, the
stabilizer ``C1``, ``u``). :func:`controller_pieces` finds it by walking back from ``u`` to
``ym``; a block on that path that reads anything else (an unmeasured signal, the true speed)
is refused with an amblab error naming it, never emitted as wrong C.

:func:`write_controller` writes into a directory ``amblab_controller.h`` / ``.c``
(``amblab_init``, ``amblab_step``), ``replay.c``, ``trace.bin`` (``t``, speed, angle, ``ym``
and the ``u`` the engine computed, from a run of the scenario), ``Makefile`` (``make check``:
``cc -std=c99 -O2 -Wall -Werror``, replays the trace, prints ``max relative error`` and ``ns
per step``; ``make check-float``: the single-precision build) and ``controller.json`` (sizes,
flops, channels).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ConfigError
from ..outdir import check_outdir, write_staged
from ..sim import simulate
from ..sim.built import Program
from ..sim.signals import SIG_SPEED, SIG_THETA, SPECIAL_SIGNALS
from .program import CProgram, emit_program
from .templates import MAKEFILE, REPLAY_C

__all__ = ["controller_pieces", "emit_controller", "Trace", "record_trace", "write_trace",
           "write_controller", "TRACE_MAGIC"]

TRACE_MAGIC = b"AMBTRACE"
STEM = "amblab_controller"


def controller_pieces(prog: Program, inputs=("ym",), output: str = "u") -> list[int]:
    """Indices of the pieces that compute ``output`` from ``inputs`` and the measured signals.

    Raises
    ------
    ConfigError
        Naming the block, if one of them reads a signal that is not computed from the
        inputs, the time and the measured speed and angle (e.g. the true speed).
    """
    given = {int(i) for n in inputs for i in prog.index(n)}
    allowed_special = {SPECIAL_SIGNALS[k] for k in ("t_s", "speed_meas_hz", "theta_meas_rad")}
    writer = {int(i): p for p, pc in enumerate(prog.pieces) for i in pc.outputs}
    names = {i: nm for nm, (o, w) in prog.signals.items() for i in range(o, o + w)}
    need = [int(i) for i in prog.index(output)]
    seen_sig: set[int] = set()
    chosen: set[int] = set()
    while need:
        i = need.pop()
        if i in seen_sig or i in given or i in allowed_special:
            continue
        seen_sig.add(i)
        p = writer.get(i)
        if p is None:
            reader = next(prog.specs[prog.piece_spec[q]].name for q in sorted(chosen)
                          if i in {int(j) for j in prog.pieces[q].inputs})
            what = ("the true rotor speed/angle" if i in (SIG_SPEED, SIG_THETA)
                    else f"signal {names.get(i, i)!r}")
            raise ConfigError(f"codegen block {reader!r}.inputs", names.get(i, i),
                              f"signals computed from {', '.join(inputs)} and the measured "
                              f"speed, angle and time, not {what}")
        if p in chosen:
            continue
        chosen.add(p)
        need.extend(int(j) for j in prog.pieces[p].inputs)
    return sorted(chosen)


def _units(loop) -> tuple[list[str], list[str], list[str], list[str]]:
    plant = loop.plant
    return (list(plant.outputs), list(plant.output_units), list(plant.inputs),
            list(plant.input_units))


def emit_controller(loop, name: str = "amblab") -> CProgram:
    """The controller of a built scenario loop (:class:`amblab.runner.Loop`) as C."""
    prog = loop.program
    pieces = controller_pieces(prog)
    ych, yun, uch, uun = _units(loop)
    comment = "\n".join([
        f"Controller of amblab scenario loop ({loop.plant.name}); sample period "
        f"{prog.dt:.9g} s.",
        "ym: measured outputs " + ", ".join(f"{c} [{u}]" for c, u in zip(ych, yun,
                                                                        strict=False)) + ";",
        "u: control outputs " + ", ".join(f"{c} [{u}]" for c, u in zip(uch, uun,
                                                                      strict=False)) + ";",
        "t_s: time since start [s]; speed_hz: measured rotor speed [Hz];",
        "theta_rad: measured rotor angle [rad] (encoder, unwrapped).",
        "amblab_step(st, ym, t_s, speed_hz, theta_rad, u) once per sample; -DAMBLAB_FLOAT",
        "builds it in single precision (angles, times and event counters stay double)."])
    return emit_program(prog, pieces, ["ym"], ["u"], name=name, stem=STEM, comment=comment)


@dataclass
class Trace:
    """A run of the loop as the controller sees it (what ``trace.bin`` holds).

    Attributes
    ----------
    dt : float
        Sample period [s].
    t_s, speed_hz, theta_rad : ndarray (n,)
        Time, measured speed [Hz] and angle [rad] at the ticks.
    ym : ndarray (n, n_ym)
        Measured outputs.
    u : ndarray (n, n_u)
        The control the engine computed.
    """

    dt: float
    t_s: np.ndarray
    speed_hz: np.ndarray
    theta_rad: np.ndarray
    ym: np.ndarray
    u: np.ndarray


def record_trace(loop, n_ticks: int) -> Trace:
    """Run the scenario's loop with the engine for ``n_ticks`` and record ``ym`` and ``u``."""
    prog = loop.program
    n = int(min(n_ticks, len(loop.speed_hz)))
    if n < 1:
        raise ConfigError("codegen trace ticks", n_ticks, "at least one tick")
    exo = {k: v[:n] for k, v in loop.exo.items()}
    out = simulate(prog, n, exo=exo, speed_hz=loop.speed_hz[:n], theta_rad=loop.theta_rad[:n],
                   record=["ym", "u"])
    return Trace(prog.dt, np.arange(n) * prog.dt, np.asarray(loop.speed_hz[:n], float),
                 np.asarray(loop.theta_rad[:n], float), out["ym"], out["u"])


def write_trace(trace: Trace, path: str | os.PathLike) -> None:
    """``trace.bin``: magic, int64 n, n_ym, n_u, float64 dt, then per tick ``t, speed, angle,
    ym[n_ym], u[n_u]`` (float64, little-endian)."""
    n, nym = trace.ym.shape
    nu = trace.u.shape[1]
    rec = np.column_stack([trace.t_s, trace.speed_hz, trace.theta_rad, trace.ym, trace.u])
    with open(path, "wb") as f:
        f.write(TRACE_MAGIC)
        f.write(np.array([n, nym, nu], "<i8").tobytes())
        f.write(np.array([trace.dt], "<f8").tobytes())
        f.write(np.ascontiguousarray(rec, "<f8").tobytes())


def _info(cprog: CProgram, loop, trace: Trace) -> dict:
    ych, yun, uch, uun = _units(loop)
    return {"dt_s": loop.program.dt, "ym": {"channels": ych, "units": yun},
            "u": {"channels": uch, "units": uun},
            "flops_per_step": cprog.flops, "math_calls_per_step": cprog.calls,
            "states": cprog.n_states, "event_counters": cprog.n_counters,
            "coefficients": cprog.n_coefficients,
            "int_coefficients": cprog.n_int_coefficients,
            "double_coefficients": cprog.n_double_coefficients,
            "bytes_double_build": {"state": cprog.state_bytes(8),
                                   "coefficients": cprog.coefficient_bytes(8)},
            "bytes_float_build": {"state": cprog.state_bytes(4),
                                  "coefficients": cprog.coefficient_bytes(4)},
            "trace_ticks": len(trace.t_s)}


def write_controller(loop, outdir: str | os.PathLike, n_ticks: int) -> dict[str, Path]:
    """Write the controller, the replay harness, a trace and the Makefile into ``outdir``.

    Everything is generated before anything is written; files go to a temporary sibling
    directory first and are then moved into place (no partly written directory).

    Parameters
    ----------
    loop : amblab.runner.Loop
        A built scenario loop.
    outdir : path
        Output directory (created; files of the same names in it are replaced).
    n_ticks : int
        Length of the trace [ticks] (from the start of the run).

    Returns
    -------
    dict
        File name -> path.
    """
    cprog = emit_controller(loop)
    trace = record_trace(loop, n_ticks)
    info = _info(cprog, loop, trace)
    files = {f"{STEM}.h": cprog.header, f"{STEM}.c": cprog.source, "replay.c": REPLAY_C,
             "Makefile": MAKEFILE, "controller.json": json.dumps(info, indent=2) + "\n"}
    outdir = check_outdir(outdir)

    def write(tmp: Path) -> list[str]:
        for fname, text in files.items():
            (tmp / fname).write_text(text, encoding="utf-8")
        write_trace(trace, tmp / "trace.bin")
        return [*files, "trace.bin"]

    names = write_staged(outdir, write)
    return {fname: outdir / fname for fname in names}

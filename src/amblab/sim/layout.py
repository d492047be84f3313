"""Lowering and layout: a :class:`~amblab.sim.program.LoopBuilder`'s blocks -> kernel arrays.

Each block is lowered by its kind (:data:`amblab.sim.blocks.BLOCKS`) to one or more kernel
:class:`~amblab.sim.blocks.Piece` s (block-diagonal systems split into independent pieces); the
output phase is ordered so every feedthrough piece runs after the writers of its inputs (an
algebraic loop raises :class:`~amblab.errors.ConfigError`); then everything is concatenated into
the flat arrays :func:`amblab.sim.kernel.run_kernel` reads.
"""

from __future__ import annotations

import numpy as np

from ..errors import ConfigError
from .blocks import BLOCKS
from .built import Program, parse_ref
from .signals import N_SPECIAL, SPECIAL_SIGNALS

__all__ = ["build_program"]


def _ref_width(ref: str, widths: dict[str, int]) -> int:
    name, lo, hi = parse_ref(ref)
    if name not in widths:
        raise KeyError(name)
    return widths[name] if lo is None else hi - lo


def build_program(bld) -> Program:
    """Check the wiring of a builder's blocks and lay the loop out (``LoopBuilder.build``)."""
    widths: dict[str, int] = {k: 1 for k in SPECIAL_SIGNALS}
    widths.update(bld._exo)
    producer: dict[str, str] = {}
    for s in bld.specs:
        if s.output in widths or s.output in producer:
            raise ConfigError(f"block {s.name}.output", s.output,
                              "a signal written by no other block and not exogenous")
        producer[s.output] = s.name
    # widths of block outputs, resolved iteratively (sum/gate take the width of their input)
    pending = list(bld.specs)
    for _ in range(len(pending) + 1):
        rest = []
        for s in pending:
            try:
                widths[s.output] = BLOCKS[s.kind].out_width(
                    s, lambda i, s=s: _ref_width(s.inputs[i], widths))
            except KeyError:
                rest.append(s)
        pending = rest
        if not pending:
            break
    for s in pending:
        for r in s.inputs:
            name = parse_ref(r)[0]
            if name not in widths and name not in producer:
                raise ConfigError(f"block {s.name}.inputs", r,
                                  f"a declared signal, one of {sorted(widths)}")
    if pending:
        raise ConfigError("loop", [s.name for s in pending], "resolvable signal widths")

    # signal layout: specials first, then exogenous, then block outputs in declaration order
    signals: dict[str, tuple[int, int]] = {k: (v, 1) for k, v in SPECIAL_SIGNALS.items()}
    off = N_SPECIAL
    for name in list(bld._exo) + [s.output for s in bld.specs]:
        signals[name] = (off, widths[name])
        off += widths[name]
    prog = Program(bld.dt, signals, list(bld._exo), list(bld.specs), {}, {}, 0)

    # check input references and widths
    for s in bld.specs:
        for r in s.inputs:
            prog.index(r)
        BLOCKS[s.kind].check_inputs(s, [len(prog.index(r)) for r in s.inputs],
                                    prog.width(s.output))

    pieces = []  # (spec index, Piece)
    for bi, s in enumerate(bld.specs):
        in_idx = np.concatenate([prog.index(r) for r in s.inputs])
        out_idx = prog.index(s.output)
        for pc in BLOCKS[s.kind].lower(s, in_idx, out_idx, bld.dt):
            pieces.append((bi, pc))
    _layout(pieces, prog)
    return prog


def _layout(pieces, prog: Program) -> None:
    """Order the output phase and concatenate the pieces into the program's flat arrays."""
    specs = prog.specs
    npc = len(pieces)
    # which piece writes each signal index
    writer = {}
    for pi, (_, pc) in enumerate(pieces):
        for i in pc.outputs:
            writer[int(i)] = pi
    # dependencies: a feedthrough piece needs the writers of its inputs to have run first
    deps = [set() for _ in range(npc)]
    for pi, (_, pc) in enumerate(pieces):
        if pc.feed:
            for i in pc.inputs:
                w = writer.get(int(i))
                if w is not None:
                    deps[pi].add(w)
    order, state = [], [0] * npc  # 0 new, 1 visiting, 2 done

    def visit(p, path):
        if state[p] == 2:
            return
        if state[p] == 1:
            names = [specs[pieces[q][0]].name for q in path[path.index(p):]]
            raise ConfigError("loop", " -> ".join(names),
                              "no algebraic loop: close loops through a block without "
                              "direct feedthrough (plant, strictly proper filter)")
        state[p] = 1
        for q in sorted(deps[p]):
            visit(q, path + [q])
        state[p] = 2
        order.append(p)

    # pieces without feedthrough first (their outputs come from state alone)
    for p in sorted(range(npc), key=lambda q: (pieces[q][1].feed, q)):
        visit(p, [p])

    def cat(items, dtype):
        ptr = np.zeros(len(items) + 1, np.int64)
        for i, it in enumerate(items):
            ptr[i + 1] = ptr[i] + len(it)
        flat = np.concatenate(items).astype(dtype) if items else np.zeros(0, dtype)
        return ptr, flat

    pcs = [pc for _, pc in pieces]
    in_ptr, in_idx = cat([pc.inputs for pc in pcs], np.int64)
    out_ptr, out_idx = cat([pc.outputs for pc in pcs], np.int64)
    p_ptr, par = cat([pc.par for pc in pcs], np.float64)
    q_ptr, ipar = cat([pc.ipar for pc in pcs], np.int64)
    s_ptr, state0 = cat([pc.state0 for pc in pcs], np.float64)
    scratch = 4
    for pc in pcs:
        scratch = max(scratch, BLOCKS[pc.kind].scratch_size(pc))
    slices: dict[str, list[tuple[int, int]]] = {}
    for pi, (bi, _) in enumerate(pieces):
        slices.setdefault(specs[bi].name, []).append((int(s_ptr[pi]), int(s_ptr[pi + 1])))
    prog.arrays = {
        "ops": np.array([BLOCKS[pc.kind].opcode_of(pc) for pc in pcs], np.int64),
        "feed": np.array([int(pc.feed) for pc in pcs], np.int64),
        "order": np.array(order, np.int64),
        "in_ptr": in_ptr, "in_idx": in_idx, "out_ptr": out_ptr, "out_idx": out_idx,
        "p_ptr": p_ptr, "par": par, "q_ptr": q_ptr, "ipar": ipar, "s_ptr": s_ptr,
        "state0": state0,
    }
    prog.state_slices = slices
    prog.scratch_size = scratch
    prog.pieces = pcs
    prog.piece_spec = [bi for bi, _ in pieces]

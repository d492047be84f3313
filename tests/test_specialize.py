"""The kernel specialized to a program's structure computes what the generic kernel computes."""

from __future__ import annotations

import dataclasses
import re

import control
import numpy as np
import pytest

import _ema_block  # noqa: F401  (registers the kind "ema": every registered opcode below)
from _block_cases import CASES, DT, N
from amblab.errors import ConfigError, SimulationError
from amblab.sim import LoopBuilder, simulate
from amblab.sim import kernel as K
from amblab.sim.built import parse_ref
from amblab.sim.specialize import is_cached, specialized_source


def _prefixed(ref: str, pre: str) -> str:
    name, lo, hi = parse_ref(ref)
    if name in ("t_s", "speed_hz", "theta_rad", "speed_meas_hz", "theta_meas_rad"):
        return ref
    return pre + ref


_MADE: dict = {}


def _case(case):
    """A block case, made once (the lti case draws a random system: the whole program and
    a group hold the same one)."""
    if case not in _MADE:
        _MADE[case] = CASES[case]()
    return _MADE[case]


def _side_by_side(cases, with_ema: bool = False):
    """The block cases ``cases`` side by side in one program (one compilation); ``with_ema``:
    and the test's own kind (tests/_ema_block.py, registered in every worker that collects
    tests/test_register_block.py), so the program holds every registered opcode."""
    b = LoopBuilder(DT)
    exo = {}
    if with_ema:
        b.signal("ema__u", 1)
        exo["ema__u"] = np.sin(np.arange(N) * 0.01)[:, None]
        b.ema("ema__F", 0.9, u="ema__u", y="ema__y")
    for case in cases:
        bc, ex, _, _ = _case(case)
        pre = f"{case}__"
        for name, w in bc._exo.items():
            b.signal(pre + name, w)
            exo[pre + name] = ex[name]
        for spec in bc.specs:
            b._add(dataclasses.replace(spec, name=pre + spec.name,
                                       inputs=[_prefixed(r, pre) for r in spec.inputs],
                                       output=pre + spec.output))
    return b.build(), exo


def _run(prog, exo, kernel):
    t = np.arange(N) * DT
    speed = 150.0 + 2000.0 * t   # the coefficients follow a moving speed
    theta = 2 * np.pi * (150.0 * t + 1000.0 * t**2)
    return simulate(prog, N, exo=exo, speed_hz=speed, theta_rad=theta, kernel=kernel)


#: the specialized kernels are compiled for groups of cases: the compilation of one function
#: grows faster than its length (every case at once 58 s, a quarter 5 s: notes/suite-time.md;
#: 8 groups since flex_rotor and the adaptive nl_rotor: 4 groups took 24 + 56 + 18 + <5 s)
GROUPS = 8


@pytest.fixture(scope="module")
def every_kind_run():
    """Every block case side by side, run by the generic kernel: the kernel of every kind
    (the program has every opcode), compiled once for the suite (tests/test_kernel_files.py,
    the same xdist group)."""
    prog, exo = _side_by_side(sorted(CASES), with_ema=True)
    assert {int(o) for o in prog.arrays["ops"]} >= K.all_opcodes()
    assert K.kernel_of(prog) is K.kernel_for(None)
    return _run(prog, exo, "generic")


@pytest.mark.xdist_group("every_kind_kernel")  # as tests/test_kernel_files.py: one compile
@pytest.mark.parametrize("group", range(GROUPS))
def test_specialized_kernel_is_bit_identical_for_every_block_kind(group, every_kind_run):
    cases = sorted(CASES)[group::GROUPS]    # the groups together: every case
    prog, exo = _side_by_side(cases)
    b = _run(prog, exo, "specialized")
    a = every_kind_run
    def case_of(name):
        return next((c for c in CASES if name.startswith(c + "__")), None)

    assert set(b) == {n for n in a if case_of(n) in (*cases, None)  # None: t_s
                      and not n.startswith("ema__")}  # the test kind: not a case
    assert {case_of(n) for n in b} == {*cases, None}
    for name in b:
        assert np.array_equal(a[name], b[name]), name
    rec = np.concatenate([prog.index(n) for n in prog.exogenous + [s.output for s in
                                                                    prog.specs]])
    exo_idx = np.concatenate([prog.index(e) for e in prog.exogenous])
    assert is_cached(prog, exo_idx, rec)
    # the structure is specialized away: no opcode dispatch, no offsets read at run time
    src = specialized_source(prog, exo_idx, rec)
    assert "ops[" not in src and "p_ptr" not in src and "order[" not in src


def test_specialized_kernel_stops_like_the_generic_one():
    b = LoopBuilder(DT)
    b.signal("r", 1)
    b.plant("P", control.tf([1.0], [1.0, 0.0, -1.0e4]), u="u", y="y")
    b.sum("e", [("r", 1.0), ("y", -1.0)])
    b.lti("C", control.ss([], [], [], [[0.5]], DT), u="e", y="u")
    prog = b.build()
    n = 200_000
    msgs = []
    for kernel in ("generic", "specialized"):
        with pytest.raises(SimulationError, match="non-finite") as exc:
            simulate(prog, n, exo={"r": np.ones(n)}, kernel=kernel)
        msgs.append(str(exc.value))
    assert msgs[0] == msgs[1] and re.search(r"in block 'P'", msgs[0])
    with pytest.raises(ConfigError, match="kernel"):
        simulate(prog, 10, exo={"r": np.ones(10)}, kernel="fast")

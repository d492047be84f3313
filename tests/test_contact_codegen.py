"""``amblab codegen`` of a contact scenario (issue 25): the controller alone is emitted.

The nonlinear rotor (``nl_rotor``) and the faults' gates are plant side (the amplifiers'
power, the commands switched off after the plant entry, the sensors lost before the
controller's input): the C is the stabilizer's, its trace a run of the whole contact loop
through the trip (the rotor simulated by the engine), replayed by ``make check`` to 1e-12.
"""

from __future__ import annotations

import json
import re
import subprocess

import numpy as np

from amblab.cli import main


def test_codegen_of_the_rotor_drop_emits_the_controller_and_replays_its_drop(tmp_path):
    out = tmp_path / "c"
    assert main(["codegen", "--example", "rotor-drop", "--seconds", "0.15",
                 "--out", str(out)]) == 0
    res = subprocess.run(["make", "-s", "-C", str(out), "check"], capture_output=True,
                         text=True, check=False)
    assert res.returncode == 0, res.stdout + res.stderr
    assert float(re.search(r"max relative error: (\S+)", res.stdout).group(1)) <= 1e-12
    info = json.loads((out / "controller.json").read_text())
    assert info["u"]["channels"] == ["v_ax", "v_bx", "v_ay", "v_by"]   # the Xu plant's inputs
    src = (out / "amblab_controller.c").read_text()
    assert "tanh" not in src and "nl_rotor" not in src   # no rotor, no friction law in it
    raw = np.fromfile(out / "trace.bin", np.uint8)
    n, nym, nu = np.frombuffer(raw[8:32].tobytes(), "<i8")
    rec = np.frombuffer(raw[40:].tobytes(), "<f8").reshape(n, 3 + nym + nu)
    t, ym = rec[:, 0], rec[:, 3:3 + nym]
    # the trace runs through the trip at 0.1 s: the rotor falls, the y sensors (s_ay, s_by)
    # leave their levitated orbit by more than 10 times its amplitude
    lev = np.max(np.abs(ym[(t > 0.05) & (t < 0.1), 2:4]))
    assert np.max(np.abs(ym[t > 0.12, 2:4])) > 10 * lev

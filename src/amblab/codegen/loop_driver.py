"""Compile and run an emitted whole-loop program (plant included) on recorded inputs.

Used by the tests (every block kind's C against its numba step, sample by sample) and by the
benchmarks (the same loop emitted as C, timed beside the engine). The driver reads the inputs
from a binary file, runs the ticks ``t_k = k dt`` like the kernel, writes the outputs and
prints the best wall time per step over several repeats.
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from ..errors import ConfigError
from .program import CProgram

__all__ = ["CFLAGS", "compile_loop", "run_loop", "find_cc"]

CFLAGS = ("-std=c99", "-O2", "-Wall", "-Werror", "-ffp-contract=off")

_DRIVER = r"""/* driver of a whole-loop program: in.bin -> out.bin, best ns per step on stdout */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "NAME.h"

static double now_ns(clockid_t clk)
{
    struct timespec ts;
    clock_gettime(clk, &ts);
    return 1e9 * (double)ts.tv_sec + (double)ts.tv_nsec;
}

int main(int argc, char **argv)
{
    long long hdr[4];  /* n ticks, inputs per tick, outputs per tick, repeats */
    double dt, best = 1e300, best_cpu = 1e300;
    FILE *f;
    double *spd, *th, *spdm, *thm, *in, *out;
    long long n, nin, nout, rep, r, k;
    static NAME_state st;
    if (argc != 3) return 2;
    f = fopen(argv[1], "rb");
    if (!f || fread(hdr, sizeof hdr, 1, f) != 1 || fread(&dt, sizeof dt, 1, f) != 1) return 3;
    n = hdr[0]; nin = hdr[1]; nout = hdr[2]; rep = hdr[3];
    if (nin != UPNAME_N_IN || nout != UPNAME_N_OUT) return 4;
    spd = malloc(sizeof(double) * n); th = malloc(sizeof(double) * n);
    spdm = malloc(sizeof(double) * n); thm = malloc(sizeof(double) * n);
    in = malloc(sizeof(double) * (n * nin + 1)); out = malloc(sizeof(double) * (n * nout + 1));
    if (!spd || !th || !spdm || !thm || !in || !out) return 5;
    if (fread(spd, sizeof(double), n, f) != (size_t)n || fread(th, sizeof(double), n, f)
        != (size_t)n || fread(spdm, sizeof(double), n, f) != (size_t)n
        || fread(thm, sizeof(double), n, f) != (size_t)n
        || fread(in, sizeof(double), n * nin, f) != (size_t)(n * nin)) return 6;
    fclose(f);
    for (r = 0; r < rep; ++r) {
        double t0 = now_ns(CLOCK_MONOTONIC), c0 = now_ns(CLOCK_PROCESS_CPUTIME_ID), t1, c1;
        NAME_init(&st);
        for (k = 0; k < n; ++k)
            NAME_step(&st, in + k * nin, (double)k * dt, spd[k], th[k], spdm[k], thm[k],
                      out + k * nout);
        t1 = now_ns(CLOCK_MONOTONIC);
        c1 = now_ns(CLOCK_PROCESS_CPUTIME_ID);
        if ((t1 - t0) / (double)n < best) best = (t1 - t0) / (double)n;
        if ((c1 - c0) / (double)n < best_cpu) best_cpu = (c1 - c0) / (double)n;
    }
    f = fopen(argv[2], "wb");
    if (!f || fwrite(out, sizeof(double), n * nout, f) != (size_t)(n * nout)) return 7;
    fclose(f);
    printf("ns per step: %.3f\n", best);
    printf("cpu ns per step: %.3f\n", best_cpu);
    return 0;
}
"""


def find_cc() -> str:
    """The C compiler (``cc``, else ``gcc``); :class:`ConfigError` if there is none."""
    for cc in ("cc", "gcc"):
        path = shutil.which(cc)
        if path:
            return path
    raise ConfigError("C compiler", None, "cc or gcc on the PATH")


def compile_loop(cprog: CProgram, workdir: str | Path, *, float_build: bool = False,
                 cc: str | None = None) -> Path:
    """Write the program and the driver into ``workdir`` and compile them (-O2).

    Returns
    -------
    Path
        The executable.
    """
    work = Path(workdir)
    work.mkdir(parents=True, exist_ok=True)
    (work / f"{cprog.stem}.h").write_text(cprog.header)
    (work / f"{cprog.stem}.c").write_text(cprog.source)
    (work / "driver.c").write_text(_DRIVER.replace('"NAME.h"', f'"{cprog.stem}.h"')
                                   .replace("UPNAME", cprog.name.upper())
                                   .replace("NAME", cprog.name))
    exe = work / ("loop_float" if float_build else "loop")
    cmd = [cc or find_cc(), *CFLAGS, *(["-DAMBLAB_FLOAT"] if float_build else []),
           "-o", str(exe), str(work / "driver.c"), str(work / f"{cprog.stem}.c"), "-lm"]
    res = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if res.returncode != 0:
        raise RuntimeError(f"C compilation failed ({' '.join(cmd)}):\n{res.stderr}")
    return exe


def run_loop(exe: str | Path, inputs: np.ndarray, dt: float, speed_hz, theta_rad,
             speed_meas_hz=None, theta_meas_rad=None, n_outputs: int = 1,
             repeats: int = 1, cpu: bool = False) -> tuple[np.ndarray, float]:
    """Run a compiled whole loop over ``len(inputs)`` ticks.

    Returns
    -------
    (outputs, ns_per_step) : (ndarray (n, n_outputs), float)
        The recorded outputs and the best time per step [ns] over ``repeats``: wall time, or
        with ``cpu`` the process's CPU time (robust to other load on the machine).
    """
    inputs = np.ascontiguousarray(np.asarray(inputs, np.float64).reshape(len(inputs), -1))
    n = len(inputs)

    def col(x, default):
        x = default if x is None else x
        return np.ascontiguousarray(np.broadcast_to(np.asarray(x, np.float64), (n,)))

    spd, th = col(speed_hz, 0.0), col(theta_rad, 0.0)
    spdm, thm = col(speed_meas_hz, spd), col(theta_meas_rad, th)
    with tempfile.TemporaryDirectory() as tmp:
        fin, fout = Path(tmp) / "in.bin", Path(tmp) / "out.bin"
        with open(fin, "wb") as f:
            f.write(np.array([n, inputs.shape[1], n_outputs, repeats], np.int64).tobytes())
            f.write(np.array([dt], np.float64).tobytes())
            for a in (spd, th, spdm, thm, inputs):
                f.write(a.tobytes())
        res = subprocess.run([str(exe), str(fin), str(fout)], capture_output=True, text=True,
                             check=False)
        if res.returncode != 0:
            raise RuntimeError(f"{exe} failed with status {res.returncode}: {res.stderr}")
        out = np.fromfile(fout, np.float64).reshape(n, n_outputs)
    vals = dict(line.split(":") for line in res.stdout.strip().splitlines())
    return out, float(vals["cpu ns per step" if cpu else "ns per step"])

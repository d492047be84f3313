"""The compiled sampled-data kernel: one interpreter loop for every method.

A loop is a flat *program* (see :mod:`amblab.sim.program`): blocks with an opcode, index lists
into a signal vector, float and integer parameters and an explicit state vector. The kernel runs
ticks ``k0 <= k < k1``; all state lives in arrays the caller owns, so a run can be split into
chunks (for a progress bar) and resumed exactly.

Tick order at ``t_k``:

1. exogenous columns, time, true and measured speed/angle are written into the signal vector;
2. blocks compute their outputs in the precomputed order (blocks without direct feedthrough
   from their state alone; blocks with feedthrough also advance their state here);
3. blocks without feedthrough advance their state with this tick's inputs;
4. recorded signals are copied out.

Compiled with numba (``cache=True``: a second process does not compile again).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

__all__ = [
    "OP_PLANT",
    "OP_LTI",
    "OP_SUM",
    "OP_GAIN",
    "OP_GATE",
    "OP_TVSOS",
    "OP_ANGLE_LTI",
    "SIG_T",
    "SIG_SPEED",
    "SIG_THETA",
    "SIG_SPEED_MEAS",
    "SIG_THETA_MEAS",
    "N_SPECIAL",
    "run_kernel",
]

OP_PLANT = 0  # continuous plant, ZOH-exact propagation, tables over speed
OP_LTI = 1  # discrete state space
OP_SUM = 2  # y = sum_j g_j u_j (elementwise)
OP_GAIN = 3  # y = K u (dense matrix)
OP_GATE = 4  # y = u for t_on <= t < t_off, else 0
OP_TVSOS = 5  # cascade of biquads whose coefficients follow the measured speed
OP_ANGLE_LTI = 6  # discrete state space advanced on rotor-angle events, output held

SIG_T = 0
SIG_SPEED = 1
SIG_THETA = 2
SIG_SPEED_MEAS = 3
SIG_THETA_MEAS = 4
N_SPECIAL = 5

# biquad section kinds for OP_TVSOS
SOS_FIXED = 0  # coefficients b0 b1 b2 a1 a2 given
SOS_NOTCH = 1  # Kang & Tsao (2016) Eq. 5 section at order * measured speed (rho, beta)

TWO_PI = 2.0 * math.pi


@nb.njit(cache=True, inline="always")
def _matvec_add(out, o0, mat, m0, nrow, ncol, vec, v0):
    """out[o0:o0+nrow] += mat[m0: m0+nrow*ncol].reshape(nrow, ncol) @ vec[v0:v0+ncol]."""
    for i in range(nrow):
        acc = 0.0
        base = m0 + i * ncol
        for j in range(ncol):
            acc += mat[base + j] * vec[v0 + j]
        out[o0 + i] += acc


@nb.njit(cache=True)
def _block_output(b, op, sig, in_idx, i0, ni, out_idx, o0, no, par, p0, ipar, q0, st, s0,
                  scratch, dt):
    """Output phase of block b (and the state update of feedthrough blocks)."""
    if op == OP_PLANT:
        n = ipar[q0]
        m = ipar[q0 + 1]
        ng = ipar[q0 + 3]
        # params: grid(ng) | Phi(ng*n*n) | Gamma(ng*n*m) | C(p*n) | D(p*m)
        c0 = p0 + ng + ng * n * n + ng * n * m
        d0 = c0 + no * n
        for i in range(no):
            scratch[i] = 0.0
        _matvec_add(scratch, 0, par, c0, no, n, st, s0)
        _matvec_add(scratch, 0, par, d0, no, m, st, s0 + n)
        for i in range(no):
            sig[out_idx[o0 + i]] = scratch[i]
    elif op == OP_LTI:
        n = ipar[q0]
        feed = ipar[q0 + 3]
        # params: A(n*n) | B(n*m) | C(p*n) | D(p*m)
        m = ni
        a0 = p0
        b0 = a0 + n * n
        c0 = b0 + n * m
        d0 = c0 + no * n
        # gather input
        for j in range(m):
            scratch[j] = sig[in_idx[i0 + j]]
        for i in range(no):
            scratch[m + i] = 0.0
        _matvec_add(scratch, m, par, c0, no, n, st, s0)
        if feed:
            _matvec_add(scratch, m, par, d0, no, m, scratch, 0)
        for i in range(no):
            sig[out_idx[o0 + i]] = scratch[m + i]
        if feed:
            # advance the state now: x <- A x + B u
            for i in range(n):
                scratch[m + no + i] = 0.0
            _matvec_add(scratch, m + no, par, a0, n, n, st, s0)
            _matvec_add(scratch, m + no, par, b0, n, m, scratch, 0)
            for i in range(n):
                st[s0 + i] = scratch[m + no + i]
    elif op == OP_SUM:
        k = ipar[q0]
        for i in range(no):
            acc = 0.0
            for j in range(k):
                acc += par[p0 + j] * sig[in_idx[i0 + j * no + i]]
            sig[out_idx[o0 + i]] = acc
    elif op == OP_GAIN:
        for j in range(ni):
            scratch[j] = sig[in_idx[i0 + j]]
        for i in range(no):
            acc = 0.0
            for j in range(ni):
                acc += par[p0 + i * ni + j] * scratch[j]
            sig[out_idx[o0 + i]] = acc
    elif op == OP_GATE:
        t = sig[SIG_T]
        on = t >= par[p0] - 1e-9 * dt and t < par[p0 + 1] - 1e-9 * dt
        for i in range(no):
            sig[out_idx[o0 + i]] = sig[in_idx[i0 + i]] if on else 0.0
    elif op == OP_TVSOS:
        nsec = ipar[q0]
        speed = sig[SIG_SPEED_MEAS]
        x = sig[in_idx[i0]]
        for s in range(nsec):
            q = p0 + 8 * s
            kind = int(par[q])
            if kind == SOS_NOTCH:
                # Kang & Tsao (2016) Eq. 5: (1 - 2 beta cos w z^-1 + beta^2 z^-2) /
                #                            (1 - 2 rho  cos w z^-1 + rho^2  z^-2)
                order = par[q + 1]
                rho = par[q + 2]
                beta = par[q + 3]
                cw = math.cos(TWO_PI * order * speed * dt)
                bb0 = 1.0
                bb1 = -2.0 * beta * cw
                bb2 = beta * beta
                aa1 = -2.0 * rho * cw
                aa2 = rho * rho
            else:
                bb0 = par[q + 1]
                bb1 = par[q + 2]
                bb2 = par[q + 3]
                aa1 = par[q + 4]
                aa2 = par[q + 5]
            # direct form II transposed, state kept across coefficient changes
            z1 = st[s0 + 2 * s]
            z2 = st[s0 + 2 * s + 1]
            y = bb0 * x + z1
            st[s0 + 2 * s] = bb1 * x - aa1 * y + z2
            st[s0 + 2 * s + 1] = bb2 * x - aa2 * y
            x = y
        sig[out_idx[o0]] = x
    elif op == OP_ANGLE_LTI:
        n = ipar[q0]
        npr = ipar[q0 + 2]  # events per revolution
        m = ni
        a0 = p0
        b0 = a0 + n * n
        c0 = b0 + n * m
        d0 = c0 + no * n
        min_speed = par[d0 + no * m]
        # state layout: x(n) | y_held(no) | last event index (float)
        held = s0 + n
        last = s0 + n + no
        theta = sig[SIG_THETA_MEAS]
        idx = float(math.floor(theta * npr / TWO_PI + 1e-9))
        if st[last] < -1e299:
            st[last] = idx - 1.0  # first tick: the event at the start angle fires once
        if abs(sig[SIG_SPEED_MEAS]) < min_speed or idx < st[last]:
            # Gated below the minimum speed, or reverse rotation: no event fires, output and
            # state are held, and the event counter follows the angle so that no burst of
            # events fires when forward rotation resumes.
            st[last] = idx
        elif idx > st[last]:
            nev = int(idx - st[last])
            for j in range(m):
                scratch[j] = sig[in_idx[i0 + j]]
            for _ in range(nev):
                for i in range(no):
                    scratch[m + i] = 0.0
                _matvec_add(scratch, m, par, c0, no, n, st, s0)
                _matvec_add(scratch, m, par, d0, no, m, scratch, 0)
                for i in range(no):
                    st[held + i] = scratch[m + i]
                for i in range(n):
                    scratch[m + no + i] = 0.0
                _matvec_add(scratch, m + no, par, a0, n, n, st, s0)
                _matvec_add(scratch, m + no, par, b0, n, m, scratch, 0)
                for i in range(n):
                    st[s0 + i] = scratch[m + no + i]
            st[last] = idx
        for i in range(no):
            sig[out_idx[o0 + i]] = st[held + i]


@nb.njit(cache=True)
def _block_update(b, op, sig, in_idx, i0, ni, par, p0, ipar, q0, st, s0, scratch, speed):
    """State update of a block without direct feedthrough."""
    if op == OP_PLANT:
        n = ipar[q0]
        m = ipar[q0 + 1]
        ng = ipar[q0 + 3]
        phi0 = p0 + ng
        gam0 = phi0 + ng * n * n
        for j in range(m):
            scratch[j] = sig[in_idx[i0 + j]]
        for i in range(n):
            scratch[m + i] = 0.0
        if ng == 1:
            _matvec_add(scratch, m, par, phi0, n, n, st, s0)
            _matvec_add(scratch, m, par, gam0, n, m, scratch, 0)
        else:
            # linear interpolation of the ZOH matrices on the speed grid (clamped at the ends)
            g = 0
            if speed <= par[p0]:
                g = 0
                w = 0.0
            elif speed >= par[p0 + ng - 1]:
                g = ng - 2
                w = 1.0
            else:
                while par[p0 + g + 1] < speed:
                    g += 1
                w = (speed - par[p0 + g]) / (par[p0 + g + 1] - par[p0 + g])
            for i in range(n):
                acc = 0.0
                ra = phi0 + g * n * n + i * n
                rb = ra + n * n
                for j in range(n):
                    acc += ((1.0 - w) * par[ra + j] + w * par[rb + j]) * st[s0 + j]
                ga = gam0 + g * n * m + i * m
                gb = ga + n * m
                for j in range(m):
                    acc += ((1.0 - w) * par[ga + j] + w * par[gb + j]) * scratch[j]
                scratch[m + i] = acc
        for i in range(n):
            st[s0 + i] = scratch[m + i]
        for j in range(m):
            st[s0 + n + j] = scratch[j]
    elif op == OP_LTI:
        n = ipar[q0]
        m = ni
        a0 = p0
        b0 = a0 + n * n
        for j in range(m):
            scratch[j] = sig[in_idx[i0 + j]]
        for i in range(n):
            scratch[m + i] = 0.0
        _matvec_add(scratch, m, par, a0, n, n, st, s0)
        _matvec_add(scratch, m, par, b0, n, m, scratch, 0)
        for i in range(n):
            st[s0 + i] = scratch[m + i]


@nb.njit(cache=True)
def run_kernel(k0, k1, dt, t_base, sig, state, ops, feed, order, in_ptr, in_idx, out_ptr, out_idx,
               p_ptr, par, q_ptr, ipar, s_ptr, exo, exo_idx, speed, theta, speed_meas,
               theta_meas, rec_idx, rec, scratch, check_every):
    """Run ticks ``k0 <= k < k1`` in place (tick ``k`` at time ``t_base + k dt``).

    Returns
    -------
    int
        -1 when all ticks ran with finite state, else the tick at which a non-finite state was
        found (checked every ``check_every`` ticks and at the end).
    """
    nb_ = ops.shape[0]
    nexo = exo_idx.shape[0]
    nrec = rec_idx.shape[0]
    for k in range(k0, k1):
        sig[SIG_T] = t_base + k * dt
        sig[SIG_SPEED] = speed[k]
        sig[SIG_THETA] = theta[k]
        sig[SIG_SPEED_MEAS] = speed_meas[k]
        sig[SIG_THETA_MEAS] = theta_meas[k]
        for j in range(nexo):
            sig[exo_idx[j]] = exo[k, j]
        for ii in range(nb_):
            b = order[ii]
            _block_output(b, ops[b], sig, in_idx, in_ptr[b], in_ptr[b + 1] - in_ptr[b],
                          out_idx, out_ptr[b], out_ptr[b + 1] - out_ptr[b], par, p_ptr[b],
                          ipar, q_ptr[b], state, s_ptr[b], scratch, dt)
        for b in range(nb_):
            if not feed[b]:
                _block_update(b, ops[b], sig, in_idx, in_ptr[b], in_ptr[b + 1] - in_ptr[b],
                              par, p_ptr[b], ipar, q_ptr[b], state, s_ptr[b], scratch,
                              speed[k])
        for j in range(nrec):
            rec[k, j] = sig[rec_idx[j]]
        if check_every > 0 and (k % check_every == 0 or k == k1 - 1):
            for i in range(state.shape[0]):
                if not math.isfinite(state[i]):
                    return k
    return -1


def empty_int(n: int = 0) -> np.ndarray:
    """An int64 array (helper for program assembly)."""
    return np.zeros(n, dtype=np.int64)

"""An adaptive reference for the nonlinear rotor: embedded Runge-Kutta with event location at
every contact onset and end (issue 25, item 4: "fixed-step RK4 or an adaptive step with event
location; measure both").

:func:`rotor_rhs` is the equations of :mod:`amblab.sim.blocks.nl_rotor` (its module
docstring) written again, independently of the kernel step, in plain Python for the case the
engine cannot check by linearization: the amplifiers off (``power < 0.5``: coil voltages 0),
so the inputs play no part and a drop is one initial-value problem. :func:`adaptive_drop`
integrates it with :func:`scipy.integrate.solve_ivp` (``RK45``, Dormand-Prince 5(4), or
``DOP853``) whose terminal events are ``r^2 - c_b^2 = 0`` per plane: each contact onset and
end is located by the solver's root finding on its dense output and the integration restarts
there, so the contact force's kink lies on a step boundary. :func:`kernel_drop` runs the same
drop on the engine (the block alone, its fixed RK4 substeps), for the error and cost table of
``benchmarks/drop_integration.py`` and the test against the reference.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping

import numpy as np

from ..sim import LoopBuilder, simulate
from ..sim import initial_state as sim_initial_state
from ..sim.blocks.nl_rotor import AUX_NFEV, NX, X_OM, X_PHI, X_RACE

__all__ = ["rotor_rhs", "adaptive_drop", "kernel_drop", "initial_state",
           "integration_counts"]


def initial_state(p: Mapping, spin_hz: float) -> np.ndarray:
    """The rotor centred at rest, the coils at bias, spinning at ``spin_hz`` [Hz]."""
    x = np.zeros(NX)
    x[X_OM] = 2 * math.pi * spin_hz
    return x


def rotor_rhs(p: Mapping, spin_hz: float, modes: tuple[bool, bool] | None = None):
    """``f(t, x)`` of the unpowered rotor (parameters by :data:`nl_rotor.PARAMS` name; the
    spin held at ``spin_hz`` unless ``spin_free``).

    ``modes``: each plane in contact or not, held over a segment between events (the hybrid
    form: the force law continued smoothly past the crossing, so an adaptive step sees a
    smooth right-hand side and the event locates the switch); None: ``r > c_b`` as in the
    kernel."""
    m, it, ip, g = p["m_kg"], p["it_kg_m2"], p["ip_kg_m2"], p["g_m_s2"]
    zs = (p["z_a_m"], p["z_b_m"])
    k, g0, i0, fsat = p["k_mag_n_m2_a2"], p["gap_m"], p["bias_a"], p["f_sat_n"]
    L, R = p["coil_l_h"], p["coil_r_ohm"]
    cb, kc, dc, law, mu = p["clearance_m"], p["k_c"], p["d_c"], p["law"], p["mu"]
    veps, rr, jr = p["v_eps_m_s"], p["r_rotor_m"], p["j_race_kg_m2"]
    cv, tc, we = p["race_visc_n_m_s"], p["race_coulomb_n_m"], p["w_eps_rad_s"]
    ub = (p["unbalance_a_kg_m"], p["unbalance_b_kg_m"])
    uph = (p["unbalance_a_phase_rad"], p["unbalance_b_phase_rad"])
    free = p["spin_free"] > 0.5
    om_held = 2 * math.pi * spin_hz

    def f(t, x):
        d = [0.0] * NX
        om = x[X_OM] if free else om_held
        phi = x[X_PHI]
        fx_c, fy_c, mb, mg, torque = 0.0, -m * g, 0.0, 0.0, 0.0
        for pl in (0, 1):
            z = zs[pl]
            pos = (x[0] + z * x[2], x[1] + z * x[3])
            vel = (x[4] + z * x[6], x[5] + z * x[7])
            force = [0.0, 0.0]
            for ax in (0, 1):
                j = 8 + 4 * pl + 2 * ax
                ip_, im_ = i0 + x[j], i0 + x[j + 1]   # coil currents of the pair
                # Schweitzer & Maslen (2009) Eq. 2.40, each magnet limited to F_sat
                fp = k * ip_**2 / max(g0 - pos[ax], 0.05 * g0) ** 2
                fm = k * im_**2 / max(g0 + pos[ax], 0.05 * g0) ** 2
                if fsat > 0:
                    fp, fm = min(fp, fsat), min(fm, fsat)
                force[ax] += fp - fm
                d[j], d[j + 1] = -R * ip_ / L, -R * im_ / L   # L i' = v - R i, v = 0
            if ub[pl] > 0:   # static unbalance U Omega^2 at the spin angle
                force[0] += ub[pl] * om * om * math.cos(phi + uph[pl])
                force[1] += ub[pl] * om * om * math.sin(phi + uph[pl])
            r2 = pos[0] ** 2 + pos[1] ** 2
            wr = x[X_RACE + pl]
            torque_race = 0.0
            p_fric = p_damp = 0.0
            if (r2 > cb * cb) if modes is None else modes[pl]:
                r = math.sqrt(r2)
                nx, ny = pos[0] / r, pos[1] / r
                pen = r - cb
                dpen = vel[0] * nx + vel[1] * ny
                vt = vel[1] * nx - vel[0] * ny
                if law == 0:   # Kelvin-Voigt over the whole contact
                    n = kc * pen + dc * dpen
                    p_damp = dc * dpen * dpen
                else:          # Hunt & Crossley (1975)
                    p15 = max(pen, 0.0) ** 1.5
                    n = max(kc * p15 + dc * p15 * dpen, 0.0)
                    p_damp = dc * p15 * dpen * dpen if n > 0 else 0.0
                vrel = vt + om * rr - wr * (rr + cb)
                ff = -mu * n * math.tanh(vrel / veps)   # Coulomb, regularized
                p_fric = -ff * vrel
                force[0] += -n * nx - ff * ny
                force[1] += -n * ny + ff * nx
                torque += ff * rr
                torque_race = -ff * (rr + cb)
            d[X_RACE + pl] = ((torque_race - cv * wr - tc * math.tanh(wr / we)) / jr
                              if jr > 0 else 0.0)
            d[20 + 2 * pl], d[21 + 2 * pl] = p_fric, p_damp
            fx_c += force[0]
            fy_c += force[1]
            mb += z * force[0]
            mg += z * force[1]
        d[0:4] = x[4:8]
        d[4], d[5] = fx_c / m, fy_c / m
        # rigid rotor with gyroscopic coupling (module docstring of nl_rotor)
        d[6] = (mb - ip * om * x[7]) / it
        d[7] = (mg + ip * om * x[6]) / it
        d[X_PHI] = om
        d[X_OM] = torque / ip if free else 0.0
        return d

    return f


def _plane_xy(p: Mapping, x: np.ndarray) -> np.ndarray:
    """``x_a, y_a, x_b, y_b`` [m] of states (n, NX)."""
    za, zb = p["z_a_m"], p["z_b_m"]
    return np.column_stack([x[:, 0] + za * x[:, 2], x[:, 1] + za * x[:, 3],
                            x[:, 0] + zb * x[:, 2], x[:, 1] + zb * x[:, 3]])


def adaptive_drop(p: Mapping, spin_hz: float, t_end_s: float, dt_s: float, *,
                  method: str = "RK45", rtol: float = 1e-8, atol: float = 1e-13,
                  locate: bool = True, x0: np.ndarray | None = None) -> dict:
    """The unpowered drop by ``solve_ivp`` with contact events (see the module docstring),
    from ``x0`` (the 24 states of :mod:`amblab.sim.blocks.nl_rotor`; default
    :func:`initial_state`).

    Returns
    -------
    dict
        ``t_s`` (the ticks ``k dt``), ``planes_m`` (n, 4), ``nfev`` (derivative
        evaluations), ``wall_s``, ``events`` (located contact onsets and ends).
    """
    from scipy.integrate import solve_ivp

    cb2 = p["clearance_m"] ** 2
    za, zb = p["z_a_m"], p["z_b_m"]

    def ev(z, direction):
        def g(t, x):
            return (x[0] + z * x[2]) ** 2 + (x[1] + z * x[3]) ** 2 - cb2
        g.terminal = True
        g.direction = direction   # the next crossing of this plane (onset +1, end -1)
        return g

    n = int(round(t_end_s / dt_s))
    t_eval = np.arange(n) * dt_s
    x, t0 = (initial_state(p, spin_hz) if x0 is None else np.array(x0, float)), 0.0
    # each plane's mode from the start (inside its clearance: the next crossing is an onset)
    modes = [bool((x[0] + z * x[2]) ** 2 + (x[1] + z * x[3]) ** 2 > cb2) for z in (za, zb)]
    dirs = [-1.0 if md else 1.0 for md in modes]
    out = np.empty((n, NX))
    k, nfev, located = 0, 0, 0
    w0 = time.perf_counter()
    while k < n:
        events = [ev(za, dirs[0]), ev(zb, dirs[1])] if locate else None
        f = rotor_rhs(p, spin_hz, tuple(modes) if locate else None)
        sol = solve_ivp(f, (t0, t_eval[-1] + 0.5 * dt_s), x, method=method, rtol=rtol,
                        atol=atol, events=events, dense_output=True)
        nfev += sol.nfev
        t1 = sol.t[-1]
        stop = int(np.searchsorted(t_eval, t1, side="right")) if sol.status == 1 else n
        if stop > k:
            out[k:stop] = sol.sol(t_eval[k:stop]).T
        k = stop
        if sol.status != 1:
            if sol.status < 0:
                raise RuntimeError(f"solve_ivp failed at t = {t1} s: {sol.message}")
            break
        located += 1
        x, t0 = sol.y[:, -1].copy(), t1
        for j, z in enumerate((za, zb)):
            if len(sol.t_events[j]):   # the plane whose contact began or ended
                modes[j] = not modes[j]
            else:
                # a plane at its clearance at the same instant (a symmetric rotor: both
                # planes cross together; the solver may report one): its mode from the
                # direction it moves, so that no zero-length segment follows
                px, py = x[0] + z * x[2], x[1] + z * x[3]
                dg = px * (x[4] + z * x[6]) + py * (x[5] + z * x[7])
                if abs(px * px + py * py - cb2) <= 1e-6 * cb2 and dg != 0.0:
                    modes[j] = dg > 0
            dirs[j] = -1.0 if modes[j] else 1.0
    return {"t_s": t_eval, "planes_m": _plane_xy(p, out), "nfev": nfev,
            "wall_s": time.perf_counter() - w0, "events": located}


def kernel_drop(p: Mapping, spin_hz: float, t_end_s: float, dt_s: float, *,
                substeps: int = 10, locate: bool = True, error_check: bool = False,
                repeats: int = 1, method: str = "rk4", rtol: float = 1e-6,
                atol: float = 1e-12, max_substeps: int = 1000,
                initial: Mapping | None = None) -> dict:
    """The same drop on the engine: the ``nl_rotor`` block alone, power off, RK4 substeps
    (``method = "rk4"``) or the adaptive Dormand-Prince 5(4) step (``"adaptive"`` with
    ``rtol``, ``atol``, ``max_substeps``; see :func:`amblab.sim.blocks.nl_rotor.add`).

    Returns
    -------
    dict
        ``t_s``, ``planes_m`` (n, 4), ``outputs`` (n, 20: the block's
        :data:`~amblab.sim.blocks.nl_rotor.OUTPUTS`), ``err_m`` (the block's running estimate, with
        ``error_check``), ``wall_s``, ``cpu_s`` (the simulation, compiled kernel, wall
        and process time; the best of ``repeats``), ``nfev`` (the block's count of
        right-hand-side evaluations: every stage, the error check's pass, the location's
        redone parts, the adaptive step's rejected steps and the end-of-tick evaluation),
        ``forced`` (adaptive: steps accepted at ``dt / max_substeps`` above the
        tolerance).
    """
    b = LoopBuilder(dt_s)
    b.signal("i_cmd", 4)
    b.signal("power", 1)
    b.nl_rotor("rotor", p, u=["i_cmd", "power"], y="y", substeps=substeps,
               error_check=error_check, initial={"spin0_hz": spin_hz, **(initial or {})},
               locate_contact=locate, method=method, rtol=rtol, atol=atol,
               max_substeps=max_substeps)
    prog = b.build()
    n = int(round(t_end_s / dt_s))
    t = np.arange(n) * dt_s
    exo = {"i_cmd": np.zeros((n, 4)), "power": np.zeros((n, 1))}
    kw = dict(exo=exo, speed_hz=spin_hz, theta_rad=2 * np.pi * spin_hz * t, record=["y"])
    simulate(prog, 2, **{**kw, "exo": {k: v[:2] for k, v in exo.items()},
                         "theta_rad": kw["theta_rad"][:2]})   # compiled before the clock
    wall = cpu = np.inf
    for _ in range(max(1, repeats)):
        st = sim_initial_state(prog)
        w0, c0 = time.perf_counter(), time.process_time()
        y = simulate(prog, n, state=st, **kw)["y"]
        wall = min(wall, time.perf_counter() - w0)
        cpu = min(cpu, time.process_time() - c0)
    counts = integration_counts(prog, st, "rotor")
    return {"t_s": t, "planes_m": y[:, 0:4], "err_m": float(np.max(y[:, 19])),
            "wall_s": wall, "cpu_s": cpu, "outputs": y, **counts}


def integration_counts(prog, st, name: str) -> dict:
    """``nfev`` (right-hand-side evaluations) and ``forced`` (adaptive steps accepted at the
    floor above the tolerance) counted by the ``nl_rotor`` block ``name`` in the state
    ``st`` (:class:`~amblab.sim.simulate.SimState`) of a run of ``prog``."""
    a = prog.state_slices[name][0][0]
    return {"nfev": float(st.state[a + NX + AUX_NFEV]),
            "forced": int(st.state[a + NX + AUX_NFEV + 1])}

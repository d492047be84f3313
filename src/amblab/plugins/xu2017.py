"""The loop of Xu, Chen & Liu (2017) Figs. 3-6 on the 4-DOF rotor, built on the engine.

Signals (all 4-wide; sensor/stator channel order ``ax, bx, ay, by``; generalized order
``x, beta, y, -alpha``)::

    d_in = [imbalance forces (4), amplifier noise (4)] --+
                                                         v
    u -> plant P(speed) -> y_p = [s (V), i (A), z = fx, fy, palpha, pbeta]
    e = -(s + runout)                                   sensor error [V]
    y_f = GNF(e)                                        synchronous estimate (Eq. 8-11)
    e_c = e - gate(y_f)                                 the stabilizer sees G_nf e
    u0 = C1(e_c)                                        PID + cross feedback (Eq. 4)
    i_ref = T (diag(C_rf, C_of, C_rf, C_of) T^-1 y_f)  reference current (Eq. 14)
    e_rc = gate(i_ref - i)                              current error [A]
    u = u0 + gate(T RC(T^-1 e_rc))                      plug-in RC (Figs. 5-6, Eq. 15-20)

The GNF with the voltage feed-forward of Eq. 13 alone (Figs. 3-4, no RC) is not built: the
method uses Eq. 14 as the RC's reference (Eq. 13 is available as ``gnf.eq13_gains``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import control
import numpy as np

from ..analysis.tables import TABLES
from ..errors import ConfigError, ScenarioError
from ..plants.rigid_rotor import (
    RigidRotorParams,
    current_to_stator,
    imbalance_forces,
    rigid_rotor_ss,
    runout_signals,
    stator_to_current,
    xu2017_data,
    xu2017_params,
)
from ..sim import LoopBuilder, Program
from ..stabilizers.cross_feedback import CrossFeedbackGains, design_cross_feedback, xu2017_gains
from .gnf import feedforward_gains
from .repetitive import (
    RCDesign,
    design_rc,
    eq20_delay_s,
    eq20_omega_l_whole_samples,
    rc_statespace,
)

__all__ = ["XuConfig", "XuLoop", "build_xu_loop", "xu2017_config", "xu_gnf_plugin",
           "xu_rc_plugin", "xu_force_table", "PAPER_DB", "rc_open_loop", "rc_sensitivity_exact",
           "config_from_scenario", "xu_rc_table"]


@dataclass
class XuConfig:
    """Everything the Xu (2017) loop needs (SI units).

    Attributes
    ----------
    params : RigidRotorParams
        Rotor, bearings, sensors and amplifiers of the *simulated* plant.
    design_params : RigidRotorParams
        What the controller designer believes (the nominal plant); differs from ``params``
        in the amplifier-mismatch cases.
    gains : CrossFeedbackGains
    speed_hz, dt_s, duration_s : float
    method_on_s : float or None
        Switch-on time of GNF + feed-forward + RC [s]; None: stabilizer only.
    xi_rad_s : float
        GNF bandwidth [rad/s].
    k_cr, k_co : float
        RC gains [V/A].
    omega_l_rad_s : float
        ``F_L`` cutoff [rad/s].
    m_max : int
    q : float
        DC gain of ``F_L`` (1 as printed).
    hp_hz : float
        DC-blocking high-pass in the RC's filter [Hz] (0 as printed; the fix).
    imbalance : tuple
        ``(epsilon_m, chi_rad, sigma_rad, delta_rad)`` (Eq. 1).
    runout : dict
        ``{order: (s_as [V], alpha_s [rad], s_bs [V], beta_s [rad])}`` (Eq. 2).
    noise_std_a : float
        Amplifier output noise, standard deviation per sample [A].
    seed : int
    """

    params: RigidRotorParams
    design_params: RigidRotorParams
    gains: CrossFeedbackGains
    speed_hz: float
    dt_s: float
    duration_s: float
    method_on_s: float | None
    xi_rad_s: float = 100.0
    k_cr: float = 960.0
    k_co: float = 1100.0
    omega_l_rad_s: float = 1.0e4
    m_max: int = 5
    q: float = 1.0
    hp_hz: float = 0.0
    hp_where: str = "q"
    hp_order: int = 1
    fir_half: int = 0
    k_omega: float | None = None
    imbalance: tuple = (0.0, 0.0, 0.0, 0.0)
    runout: dict = field(default_factory=dict)
    noise_std_a: float = 0.0
    seed: int = 2017

    @property
    def n_steps(self) -> int:
        """Number of ticks."""
        return int(round(self.duration_s / self.dt_s))


def xu2017_config(*, fix: bool = False, **override) -> XuConfig:
    """Table 1 as an :class:`XuConfig` (the paper's gains, imbalance, runout and noise).

    ``xi_rad_s`` defaults to ``xi_m dt`` = 297 rad/s (Table 1's ``xi_m`` read as the gain
    of a sum without ``dt``, see :mod:`amblab.plugins.gnf`). With
    ``fix=False`` the RC is as printed (``k_omega`` at Eq. 17's bound, ``omega_L = 1e4``,
    no high-pass: it fails certification); ``fix=True`` gives the example's design
    (harmonic high-pass FIR of 24 half-taps, ``k_omega = 0.12``, ``omega_L`` retuned for a
    whole-sample Eq. 20).
    """
    d = xu2017_data()
    p = xu2017_params()
    m, im, ro = d["method"], d["imbalance"], d["runout"]
    cfg = {
        "params": p, "design_params": p, "gains": xu2017_gains(),
        "speed_hz": d["source"]["nominal_speed_hz"], "dt_s": d["source"]["sample_period_s"],
        "duration_s": 2.0, "method_on_s": 0.5, "k_cr": m["k_cr"], "k_co": m["k_co"],
        "xi_rad_s": m["xi_m"] * d["source"]["sample_period_s"],
        "omega_l_rad_s": m["omega_l_rad_s"], "m_max": m["m_max"],
        "imbalance": (im["epsilon_m"], im["chi_rad"], im["sigma_rad"], im["delta_rad"]),
        "runout": {3: tuple(ro["order3"]), 5: tuple(ro["order5"])},
        "noise_std_a": d["noise"]["current_std_a"],
    }
    if fix:
        cfg.update(fir_half=FIR_HALF_DEFAULT, k_omega=K_OMEGA_DEFAULT,
                   omega_l_rad_s=eq20_omega_l_whole_samples(
                       cfg["speed_hz"], m["omega_l_rad_s"], cfg["dt_s"]))
    cfg.update(override)
    return XuConfig(**cfg)


@dataclass
class XuLoop:
    """A built Xu loop: program, exogenous inputs, speed/angle, and the designs."""

    program: Program
    exo: dict
    speed_hz: np.ndarray
    theta_rad: np.ndarray
    controller: control.StateSpace
    rc: tuple[RCDesign, RCDesign] | None
    config: XuConfig

    def simulate(self, record=("z", "y_p", "u")) -> dict:
        """Run the loop (engine); returns recorded signals."""
        from ..sim import simulate

        return simulate(self.program, self.config.n_steps, exo=self.exo,
                        speed_hz=self.speed_hz, theta_rad=self.theta_rad, record=list(record))


def _check(cfg: XuConfig) -> None:
    if cfg.method_on_s is not None and not 0 <= cfg.method_on_s < cfg.duration_s:
        raise ConfigError("method_on_s", cfg.method_on_s, f"a time in [0, {cfg.duration_s}) s")
    if not (math.isfinite(cfg.speed_hz) and cfg.speed_hz > 0):
        raise ConfigError("speed_hz", cfg.speed_hz, "a rotor speed > 0 [Hz] (the method "
                          "needs a rotating rotor)")


def build_xu_loop(cfg: XuConfig, *, rc_open: bool = False) -> XuLoop:
    """Assemble the loop of Figs. 5-6 (or 3-4) on the engine.

    Parameters
    ----------
    cfg : XuConfig
    rc_open : bool
        Open the loop at the repetitive controller (for the regeneration spectrum and
        Eq. 15): the RC is replaced by an exogenous generalized command ``v_ext`` [V]
        and the generalized current error is exposed as ``e_rc_g`` [A].

    Returns
    -------
    XuLoop
    """
    _check(cfg)
    dt, n = cfg.dt_s, cfg.n_steps
    t = np.arange(n) * dt
    speed = np.full(n, float(cfg.speed_hz))
    theta = 2 * math.pi * cfg.speed_hz * t
    plant = rigid_rotor_ss(cfg.params, cfg.speed_hz)
    c1 = design_cross_feedback(cfg.gains, cfg.speed_hz, dt)
    b = LoopBuilder(dt)
    b.signal("d_in", 8)
    b.signal("d_sens", 4)
    b.plant("P", plant, u=["u", "d_in"], y="y_p")
    b.sum("z", [("y_p[8:12]", 1.0)])
    b.sum("e", [("y_p[0:4]", -1.0), ("d_sens", -1.0)])
    rc = None
    if cfg.method_on_s is None:
        b.lti("C1", c1, u="e", y="u")
    else:
        on = float(cfg.method_on_s)
        t_in, t_out = stator_to_current(), current_to_stator()
        b.gnf("GNF", "e", "y_f", cfg.xi_rad_s)
        b.gate("y_f_on", "y_f", t_on_s=on)
        b.sum("e_c", [("e", 1.0), ("y_f_on", -1.0)])
        b.lti("C1", c1, u="e_c", y="u0")
        crf, cof = feedforward_gains(cfg.design_params)
        kff = t_out @ np.diag([crf, cof, crf, cof]) @ t_in
        b.gain("FF", kff, "y_f", "i_ref")
        b.sum("e_rc", [("i_ref", 1.0), ("y_p[4:8]", -1.0)])
        b.gate("e_rc_on", "e_rc", t_on_s=on)
        pd = cfg.design_params
        rct = design_rc(cfg.k_cr, cfg.speed_hz, pd.omega_w_rad_s, cfg.omega_l_rad_s, dt,
                        m_max=cfg.m_max, q=cfg.q, hp_hz=cfg.hp_hz,
                        hp_where=cfg.hp_where, hp_order=cfg.hp_order,
                        fir_half=cfg.fir_half, k_omega=cfg.k_omega)
        rco = design_rc(cfg.k_co, cfg.speed_hz, pd.omega_w_rad_s, cfg.omega_l_rad_s, dt,
                        m_max=cfg.m_max, q=cfg.q, hp_hz=cfg.hp_hz,
                        hp_where=cfg.hp_where, hp_order=cfg.hp_order,
                        fir_half=cfg.fir_half, k_omega=cfg.k_omega)
        rc = (rct, rco)
        if rc_open:
            b.signal("v_ext", 4)
            b.gain("T_v", t_out, "v_ext", "v_on")
            b.gain("T_e", t_in, "e_rc_on", "e_rc_g")
            b.sum("u", [("u0", 1.0), ("v_on", 1.0)])
            exo = _exo(cfg, theta, speed, n)
            exo["v_ext"] = np.zeros((n, 4))
            return XuLoop(b.build(), exo, speed, theta, c1, rc, cfg)
        st, so = rc_statespace(rct), rc_statespace(rco)
        gen = control.append(st, so, st, so)
        rc4 = control.ss(gen.A, gen.B @ t_in, t_out @ gen.C, t_out @ gen.D @ t_in, dt)
        b.lti("RC", rc4, u="e_rc_on", y="v_rc")
        b.gate("v_on", "v_rc", t_on_s=on)
        b.sum("u", [("u0", 1.0), ("v_on", 1.0)])
    return XuLoop(b.build(), _exo(cfg, theta, speed, n), speed, theta, c1, rc, cfg)


def _exo(cfg: XuConfig, theta: np.ndarray, speed: np.ndarray, n: int) -> dict:
    exo = {"d_in": np.zeros((n, 8)), "d_sens": np.zeros((n, 4))}
    eps, chi, sig, dlt = cfg.imbalance
    exo["d_in"][:, :4] = imbalance_forces(theta, speed, cfg.params, eps, chi, sig, dlt)
    if cfg.noise_std_a > 0:
        rng = np.random.Generator(np.random.PCG64(cfg.seed))
        exo["d_in"][:, 4:] = cfg.noise_std_a * rng.standard_normal((n, 4))
    if cfg.runout:
        exo["d_sens"][:] = runout_signals(theta, cfg.runout)
    return exo


# ------------------------------------------------------------------- scenario plug-ins
#: printed results of Sect. 4 (simulation, Figs. 8-9) [dB]
PAPER_DB = {"fx": {"before": [41.7, 17.8, 13.1], "after": [8.6, 6.7, 5.4]},
            "palpha": {"before": [5.4, -5.8, -5.6], "after": [-14.2, -13.1, -13.5]}}

#: default of the RC lead parameter: below Eq. 17's bound (0.268 at 200 Hz, m_max = 5), for
#: more lead gain at 3x-5x (Table 1 does not give k_omega; see notes/issue4.md)
K_OMEGA_DEFAULT = 0.12
#: half length of the harmonic high-pass FIR of the fix (samples)
FIR_HALF_DEFAULT = 24


def _num(table: dict, key: str, fld: str, default, lo=0.0, integer=False):
    v = table.get(key, default)
    ok = not isinstance(v, bool) and isinstance(v, int if integer else int | float)
    if not ok or not math.isfinite(v) or v <= lo:
        raise ScenarioError(f"{fld}.{key}", v, f"a{'n integer' if integer else ' number'} > {lo}")
    return v


def _extra(table: dict, allowed: set[str], fld: str) -> None:
    extra = sorted(set(table) - allowed)
    if extra:
        raise ScenarioError(f"{fld}.{extra[0]}", table[extra[0]], f"one of {sorted(allowed)}")


def _check_plant(ctx, fld: str) -> None:
    if ctx.plant.outputs[:4] != ["s_ax", "s_bx", "s_ay", "s_by"] or len(ctx.plant.inputs) != 4:
        raise ScenarioError(f"{fld}.type", "Xu (2017) plug-in",
                            'a 4-DOF rigid-rotor plant (preset "xu2017": sensors then currents)')


def xu_gnf_plugin(b: LoopBuilder, table: dict, fld: str, ctx) -> str:
    """``[[plugin]] type = "xu_gnf"``: closed-loop GNF on the four sensor errors (Eq. 8-11).

    Injected at the error (``u = C1(e - y_f)``: the stabilizer sees ``G_nf e``). Key
    ``xi_rad_s`` (default ``xi_m dt``: Table 1's ``2e6`` read as the gain of a sum without
    ``dt``, 297 rad/s at 148.6 us). The synchronous estimate is the signal
    ``plugin<i>_yf`` [V], read by ``xu_rc``.
    """
    _extra(table, {"xi_rad_s"}, fld)
    _check_plant(ctx, fld)
    if ctx.inject != "error":
        raise ScenarioError(f"{fld}.inject", ctx.inject, '"error" (the GNF notches the '
                            "stabilizer's input)")
    xi = float(_num(table, "xi_rad_s", fld, xu2017_data()["method"]["xi_m"] * ctx.dt_s))
    name = f"plugin{ctx.index}"
    try:
        b.gnf(f"{name}_gnf", f"{ctx.error}[0:4]", f"{name}_yf", xi)
    except ConfigError as exc:
        raise ScenarioError(f"{fld}.xi_rad_s", xi, exc.allowed) from None
    k = np.zeros((ctx.output_width, 4))
    k[:4, :4] = -np.eye(4)
    b.gain(f"{name}_w", k, f"{name}_yf", f"{name}_raw")
    ctx.reports["gnf"] = {"xi_rad_s": xi, "identification_time_constant_s": 2.0 / xi,
                          "xi_m_printed": xu2017_data()["method"]["xi_m"],
                          "xi_m_printed_times_dt": xu2017_data()["method"]["xi_m"] * ctx.dt_s}
    return f"{name}_raw"


def xu_rc_plugin(b: LoopBuilder, table: dict, fld: str, ctx) -> str:
    """``[[plugin]] type = "xu_rc"``: feed-forward reference (Eq. 14) + plug-in RC (Figs. 5-6).

    Injected at the control (``inject = "control"``). Keys: ``gnf`` (index of the
    ``xu_gnf`` plug-in, required), ``k_cr``, ``k_co`` [V/A] (Table 1), ``omega_l_rad_s``
    (Table 1, retuned so that Eq. 20 is a whole number of samples unless
    ``tune_omega_l = false``), ``k_omega`` (default 0.12), ``m_max`` (5), ``speed_hz``
    (design speed; default the run's mean speed), ``fix``: ``"harmonic_highpass"``
    (default: the documented fix) or ``"none"`` (as printed: fails certification),
    ``fir_half`` (24 samples), ``q`` (1). The design uses the nominal Table 1 plant, not the
    simulated one. The RC's input is switched on with the GNF plug-in.
    """
    _extra(table, {"gnf", "k_cr", "k_co", "omega_l_rad_s", "tune_omega_l", "k_omega", "m_max",
                   "speed_hz", "fix", "fir_half", "q"}, fld)
    _check_plant(ctx, fld)
    if ctx.inject != "control":
        raise ScenarioError(f"{fld}.inject", ctx.inject, '"control" (the RC adds a command '
                            "after the stabilizer)")
    g = table.get("gnf")
    gate = next((s for s in b.specs if s.name == f"gate:w{g}"), None)
    src = next((s for s in b.specs if s.name == f"plugin{g}_gnf"), None)
    if isinstance(g, bool) or not isinstance(g, int) or gate is None or src is None:
        raise ScenarioError(f"{fld}.gnf", g, "the index of an earlier xu_gnf plug-in")
    d = xu2017_data()["method"]
    fix = table.get("fix", "harmonic_highpass")
    if fix not in ("harmonic_highpass", "none"):
        raise ScenarioError(f"{fld}.fix", fix, '"harmonic_highpass" or "none" (as printed)')
    speed = float(table.get("speed_hz", float(np.mean(ctx.speed_hz))))
    if not (math.isfinite(speed) and speed > 0):
        raise ScenarioError(f"{fld}.speed_hz", speed, "a design speed > 0 [Hz]")
    wl = float(_num(table, "omega_l_rad_s", fld, d["omega_l_rad_s"]))
    tune = table.get("tune_omega_l", True)
    if not isinstance(tune, bool):
        raise ScenarioError(f"{fld}.tune_omega_l", tune, "true or false")
    p = xu2017_params()
    try:
        if tune:
            wl = eq20_omega_l_whole_samples(speed, wl, ctx.dt_s)
        kw = dict(m_max=int(_num(table, "m_max", fld, d["m_max"], integer=True)),
                  k_omega=float(_num(table, "k_omega", fld, K_OMEGA_DEFAULT)),
                  q=float(_num(table, "q", fld, 1.0)),
                  fir_half=(int(_num(table, "fir_half", fld, FIR_HALF_DEFAULT, integer=True))
                            if fix != "none" else 0))
        rct = design_rc(float(_num(table, "k_cr", fld, d["k_cr"])), speed, p.omega_w_rad_s,
                        wl, ctx.dt_s, **kw)
        rco = design_rc(float(_num(table, "k_co", fld, d["k_co"])), speed, p.omega_w_rad_s,
                        wl, ctx.dt_s, **kw)
    except ConfigError as exc:
        raise ScenarioError(f"{fld}.{exc.field}", exc.value, exc.allowed) from None
    name = f"plugin{ctx.index}"
    t_in, t_out = stator_to_current(), current_to_stator()
    crf, cof = feedforward_gains(p)
    b.gain(f"{name}_ff", t_out @ np.diag([crf, cof, crf, cof]) @ t_in, f"plugin{g}_yf",
           f"{name}_iref")
    # e = -ym: e[4:8] = -i (measured currents), so i_ref - i = i_ref + e[4:8]
    b.sum(f"{name}_erc", [(f"{name}_iref", 1.0), (f"{ctx.error}[4:8]", 1.0)])
    b.gate(f"{name}_erc_on", f"{name}_erc", t_on_s=gate.data["t_on"])
    st, so = rc_statespace(rct), rc_statespace(rco)
    gen = control.append(st, so, st, so)
    rc4 = control.ss(gen.A, gen.B @ t_in, t_out @ gen.C, t_out @ gen.D @ t_in, ctx.dt_s)
    b.lti(f"{name}_rc", rc4, u=f"{name}_erc_on", y=f"{name}_raw")
    ctx.reports["rc"] = {"translation": rct.to_dict(), "tilt": rco.to_dict(), "fix": fix,
                         "omega_l_rad_s": wl, "eq20_delay_s": eq20_delay_s(speed, wl),
                         "c_rf_a_per_v": crf, "c_of_a_per_v": cof, "design_speed_hz": speed}
    return f"{name}_raw"


def xu_force_table(results) -> dict:
    """Post-run table ``xu2017_force_db``: ``f_x`` and ``p_alpha`` at 1x, 3x, 5x per window.

    Harmonic amplitudes by least squares on the rotor angle over the window's whole
    revolutions (:meth:`Results.window_span`), in dB re 1 N and 1 N m
    (``20 log10(A)``, ``A`` the amplitude of ``A cos(n theta + phi)``), beside the paper's
    printed simulation values (an FFT in dB; the paper does not state its scaling).
    """
    from ..analysis.harmonics import harmonics

    if "z" not in results.signals:
        return {"note": 'record "z" (the transmitted force/torque) for this table'}
    chans = results.channels["z"]
    orders = [1, 3, 5]
    out: dict = {"orders": orders, "db_ref": {"fx": "1 N", "palpha": "1 N m"},
                 "method": "least squares on the rotor angle over whole revolutions",
                 "paper": PAPER_DB, "windows": {}}
    for w in results.windows:
        span, reason = results.window_span(w)
        if reason is not None:
            out["windows"][w.name] = {"note": reason}
            continue
        th = results.theta_rad[span]
        entry = {"revolutions": float((th[-1] - th[0] + (th[1] - th[0])) / (2 * math.pi)),
                 "n_samples": int(th.size)}
        for ch in ("fx", "palpha"):
            x = results.signals["z"][span, chans.index(ch)]
            c = harmonics(x, th, orders)
            entry[ch] = [float(20 * np.log10(max(abs(v), 1e-15))) for v in c]
        out["windows"][w.name] = entry
    names = list(out["windows"])
    if {"before", "after"} <= set(names) and "fx" in out["windows"]["after"]:
        out["suppression_db"] = {ch: [a - b for a, b in zip(out["windows"]["before"][ch],
                                                             out["windows"]["after"][ch],
                                                             strict=True)]
                                 for ch in ("fx", "palpha")}
    return out


TABLES["xu2017_force_db"] = xu_force_table


# ------------------------------------------------------------------- RC loop analysis
def _evaluator(sys: control.StateSpace):
    """``z -> C (z I - A)^-1 B + D`` of a SISO system with plain numpy (fast, no copies)."""
    a, b, c, d = (np.asarray(m, float) for m in (sys.A, sys.B, sys.C, sys.D))
    eye = np.eye(a.shape[0])

    def ev(z: complex) -> complex:
        if a.shape[0] == 0:
            return complex(d[0, 0])
        return complex((c @ np.linalg.solve(z * eye - a, b))[0, 0] + d[0, 0])

    return ev


def rc_open_loop(cfg: XuConfig, speed_hz: float | None = None):
    """The loop opened at the RC, at a frozen speed, through python-control.

    Returns
    -------
    h : control.StateSpace
        Discrete ``H(z)``: generalized RC command ``[v_x, v_beta, v_y, -v_alpha]`` [V] ->
        generalized current error ``i_ref - i`` [A], every other loop closed (stabilizer
        with the GNF notch, feed-forward reference), assembled by
        :func:`amblab.sim.lti.assemble_lti` from the engine program.
    q_of_z, cb_of_z : callable
        ``z -> (4, 4)`` diagonal ``Q(z) z^{K}`` (the FIR's bulk delay moved to the memory
        delay) and ``C_b(z)``.
    n_mem : int
        Delay of the memory ``N - K`` [samples] (``Q z^-n_mem`` is the RC's loop filter).
    """
    from ..sim.lti import assemble_lti
    from .repetitive import _parts

    sp = cfg.speed_hz if speed_hz is None else float(speed_hz)
    loop = build_xu_loop(cfg, rc_open=True)
    full = assemble_lti(loop.program, sp, outputs=["e_rc_g"], t_s=cfg.duration_s)
    cols = slice(12, 16)             # exogenous order: d_in (8), d_sens (4), v_ext (4)
    h = control.ss(full.A, full.B[:, cols], full.C, full.D[:, cols], full.dt)
    rct, rco = loop.rc
    (qt, cbt), (qo, cbo) = (_evaluator(x) for x in _parts(rct)), (_evaluator(x)
                                                                for x in _parts(rco))

    def q_of_z(z):
        a, b = qt(z), qo(z)
        return np.diag([a, b, a, b])

    def cb_of_z(z):
        a, b = cbt(z), cbo(z)
        return np.diag([a, b, a, b])

    return h, q_of_z, cb_of_z, rct.n_delay - rct.fir_half


def rc_sensitivity_exact(cfg: XuConfig, orders=(1, 3, 5)) -> dict[str, list[float]]:
    """``|M|`` [dB] of the implemented loop at harmonics, per generalized channel kind.

    ``M = (I - G (I + H C_b))^-1 (I - G)``, ``G = Q z^-N`` on the unit circle at
    ``k * speed``; translation from the ``x`` channel, tilt from the complex form of the
    ``(beta, -alpha)`` pair at the harmonic's whirl (forward for 1x, 5x; backward for 3x).
    """
    h, q, cb, n = rc_open_loop(cfg)
    out: dict[str, list[float]] = {"translation": [], "tilt": []}
    # (alpha, beta) from generalized (q1 = beta, q3 = -alpha)
    for k in orders:
        whirl = -1 if k % 4 == 3 else 1
        z = np.exp(2j * np.pi * k * cfg.speed_hz * cfg.dt_s)
        hz = h.C @ np.linalg.solve(z * np.eye(h.nstates) - h.A, h.B) + h.D
        g = q(z) * z ** (-n)
        m = np.linalg.solve(np.eye(4) - g @ (np.eye(4) + hz @ cb(z)), np.eye(4) - g)
        out["translation"].append(float(20 * np.log10(abs(m[0, 0]))))
        # tilt pair in (alpha, beta): alpha = -q3, beta = q1
        t = np.array([[0.0, -1.0], [1.0, 0.0]])       # (alpha, beta) = t @ (q1, q3)
        mab = t @ m[np.ix_([1, 3], [1, 3])] @ t.T
        if whirl < 0:
            mab = mab.conj()   # M(e^{-jw}) = conj M(e^{jw}) for the backward component
        gc = np.array([1.0, 1j]) @ mab @ np.array([0.5, -0.5j])
        out["tilt"].append(float(20 * np.log10(abs(gc))))
    return out


def config_from_scenario(text: str, run: str | None = None) -> XuConfig:
    """The :class:`XuConfig` equivalent to a scenario using ``xu_gnf`` + ``xu_rc``.

    Reads the plant preset's amplifier scales, the speed (constant), ``dt_s`` and the plug-in
    keys (of the ``[[variant]]`` named ``run``, if any, over the base); disturbances are not
    needed for the loop analyses.
    """
    import tomllib

    d = tomllib.loads(text)
    for var in d.get("variant", []):
        if run is not None and var.get("name") == run:
            d.update({k: v for k, v in var.items() if k != "name"})
    plugs = d.get("plugin", [])
    gnf = next((p for p in plugs if p.get("type") == "xu_gnf"), None)
    rc = next((p for p in plugs if p.get("type") == "xu_rc"), None)
    if gnf is None or rc is None:
        raise ScenarioError("plugin", [p.get("type") for p in plugs],
                            "an xu_gnf and an xu_rc plug-in")
    speed = d.get("speed", {})
    if speed.get("type") != "constant":
        raise ScenarioError("speed.type", speed.get("type"), '"constant" for the RC analysis')
    plant = d.get("plant", {})
    p0 = xu2017_params()
    p = p0.replace(k_w_a_per_v=p0.k_w_a_per_v * plant.get("amplifier_gain_scale", 1.0),
                   omega_w_rad_s=p0.omega_w_rad_s * plant.get("amplifier_bandwidth_scale", 1.0))
    dt = float(d["simulation"]["dt_s"])
    m = xu2017_data()["method"]
    sp = float(rc.get("speed_hz", speed["speed_hz"]))
    wl = float(rc.get("omega_l_rad_s", m["omega_l_rad_s"]))
    if rc.get("tune_omega_l", True):
        wl = eq20_omega_l_whole_samples(sp, wl, dt)
    fix = rc.get("fix", "harmonic_highpass")
    return xu2017_config(
        params=p, speed_hz=sp, dt_s=dt, duration_s=float(d["simulation"]["duration_s"]),
        method_on_s=float(gnf.get("on_s", 0.0)),
        xi_rad_s=float(gnf.get("xi_rad_s", m["xi_m"] * dt)),
        k_cr=float(rc.get("k_cr", m["k_cr"])), k_co=float(rc.get("k_co", m["k_co"])),
        omega_l_rad_s=wl, m_max=int(rc.get("m_max", m["m_max"])),
        k_omega=float(rc.get("k_omega", K_OMEGA_DEFAULT)), q=float(rc.get("q", 1.0)),
        fir_half=int(rc.get("fir_half", FIR_HALF_DEFAULT)) if fix != "none" else 0)


def xu_rc_table(results) -> dict:
    """Post-run table ``xu2017_rc_analysis``: regeneration spectrum and Eq. 15 vs the exact
    loop for the run's design (loop opened at the RC at the run's constant speed).

    ``rho`` = ``sigma_max(Q (I + H C_b))`` (< 1 everywhere is sufficient for stability);
    ``sensitivity_db``: ``|M|`` at 1x, 3x, 5x of the implemented (sampled) loop and of
    Eq. 15 as printed (continuous, GNF ignored); tilt at each harmonic's whirl.
    """
    from ..analysis.regeneration import eq15_sensitivity, regeneration_spectrum

    cfg = config_from_scenario(results.scenario_toml, results.meta.get("run"))
    h, q, cb, _ = rc_open_loop(cfg)
    nyq = 0.5 / cfg.dt_s
    f = np.concatenate([np.linspace(0.0, 60.0, 121), np.linspace(60.0, nyq, 700)])
    reg = regeneration_spectrum(h, q, cb, f)
    exact = rc_sensitivity_exact(cfg)
    nominal = xu2017_params()
    designs = [design_rc(k, cfg.speed_hz, nominal.omega_w_rad_s, cfg.omega_l_rad_s, cfg.dt_s,
                         m_max=cfg.m_max, k_omega=cfg.k_omega, q=cfg.q) for k in (cfg.k_cr,
                                                                                 cfg.k_co)]
    eq15 = {"translation": [], "tilt": []}
    for k in (1, 3, 5):
        whirl = -1 if k % 4 == 3 else 1
        eq15["translation"].append(float(20 * np.log10(abs(eq15_sensitivity(
            cfg.params, cfg.gains, designs[0], cfg.speed_hz, k * cfg.speed_hz)))))
        eq15["tilt"].append(float(20 * np.log10(abs(eq15_sensitivity(
            cfg.params, cfg.gains, designs[1], cfg.speed_hz, whirl * k * cfg.speed_hz,
            tilt=True)))))
    f_pk, r_pk = reg.peak
    return {"orders": [1, 3, 5], "regeneration_peak": {"f_hz": f_pk, "rho": r_pk},
            "regeneration_at_orders": [reg.at(k * cfg.speed_hz) for k in (1, 3, 5)],
            "small_gain_condition_holds": reg.stable,
            "sensitivity_db": {"exact": exact, "eq15": eq15},
            "spectrum": {"f_hz": reg.f_hz[::8].tolist(), "rho": reg.rho[::8].tolist()}}


TABLES["xu2017_rc_analysis"] = xu_rc_table

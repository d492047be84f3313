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

The GNF path alone (no RC) with the voltage feed-forward of Eq. 13 is ``mode = "ff"``
(``u = u0 + gate(G_rf y_f)``, ``G_rf`` a fixed complex gain realized at the design speed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import control
import numpy as np

from ..errors import ConfigError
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
from .repetitive import RCDesign, design_rc, rc_statespace

__all__ = ["XuConfig", "XuLoop", "build_xu_loop", "xu2017_config"]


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
    mode : {"rc", "ff"}
        ``"rc"``: Figs. 5-6; ``"ff"``: Figs. 3-4 with Eq. 13.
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
    mode: str = "rc"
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


def xu2017_config(**override) -> XuConfig:
    """Table 1 as an :class:`XuConfig` (the paper's gains, imbalance, runout and noise).

    ``xi_rad_s`` defaults to 100 rad/s (see :mod:`amblab.plugins.gnf` on ``xi_m``).
    """
    d = xu2017_data()
    p = xu2017_params()
    m, im, ro = d["method"], d["imbalance"], d["runout"]
    cfg = {
        "params": p, "design_params": p, "gains": xu2017_gains(),
        "speed_hz": d["source"]["nominal_speed_hz"], "dt_s": d["source"]["sample_period_s"],
        "duration_s": 2.0, "method_on_s": 0.5, "k_cr": m["k_cr"], "k_co": m["k_co"],
        "omega_l_rad_s": m["omega_l_rad_s"], "m_max": m["m_max"],
        "imbalance": (im["epsilon_m"], im["chi_rad"], im["sigma_rad"], im["delta_rad"]),
        "runout": {3: tuple(ro["order3"]), 5: tuple(ro["order5"])},
        "noise_std_a": d["noise"]["current_std_a"],
    }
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
    if cfg.mode not in ("rc", "ff"):
        raise ConfigError("mode", cfg.mode, '"rc" or "ff"')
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
        if cfg.mode == "rc":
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
        else:
            # Eq. 13: G_rf(j Omega) y_f with the complex gain realized on the synchronous
            # signal as a + b / Omega d/dt, the derivative by the GNF's own quadrature state
            raise ConfigError("mode", cfg.mode, '"rc" (the "ff" path is not implemented yet)')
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

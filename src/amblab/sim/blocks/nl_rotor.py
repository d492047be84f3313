"""``nl_rotor``: a rigid rotor on nonlinear AMB actuators and backup bearings, integrated
between ticks by fixed-step RK4 or an adaptive Dormand-Prince 5(4) step (issue 25).

The first *nonlinear continuous* block kind: where ``plant`` advances a linear plant by its
exact ZOH matrices, this block integrates its equations of motion over each tick with
``nsub`` classical Runge-Kutta (RK4) substeps of ``h = dt / nsub``, the inputs held (ZOH)
over the tick like the plant's. Contact onsets and ends are events (``locate_contact``, the
hybrid form): each plane's contact mode is held over a step (the force law continued
smoothly a little past the clearance), a step whose end state is across the clearance from
its plane's mode is redone up to the crossing, located by linear interpolation of ``r^2 -
c_b^2`` and one regula falsi step (two partial RK4 steps), the mode switched there and the
rest of the substep integrated in the new mode: the force's kink lies on a step boundary
(at most four crossings per substep; ``benchmarks/drop_integration.py`` measures it against
an adaptive DOP853 / RK45 with located events, ``amblab.studies.drop_reference``). With
``error_check`` every tick is also integrated with ``nsub / 2`` substeps from the same
state; the Richardson estimate ``|x_h - x_2h| / 15`` of the plane displacements' local error
is kept as a running maximum (output ``err_m``).

``method = "adaptive"`` (layout field ``method`` 1) integrates the tick instead by the
Dormand & Prince (1980) 5(4) pair (Hairer, Norsett & Wanner (1993), *Solving Ordinary
Differential Equations I*, Sect. II.5 Table 5.2; the 5th-order solution kept, local
extrapolation) with the step-size control of Sect. II.4: the error norm Eq. (4.11) ``err =
sqrt(mean((y5 - y4)_i / sc_i)^2)``, ``sc_i = atol + rtol max(|x0_i|, |x1_i|)`` over the
integrated states (``NX``) in SI units, a step accepted when ``err <= 1``, the next one Eq.
(4.13) ``h min(10, max(0.2, 0.9 err^(-1/5)))`` (at most ``h`` right after a rejection). The
steps land on every tick: the remaining part of the tick is split into ``ceil(rest / h)``
equal steps (the inputs, held over the tick, do not jump inside a step); the proposed step
is carried to the next tick (state ``aux``). The smallest step is ``dt / max_substeps``: a
step there is accepted even above the tolerance and counted (``aux``). Contact onsets and
ends are located as for RK4 (the accepted step redone up to the crossing, the modes held
over a step) but to ``|r^2 - c_b^2| <= 1e-12 c_b^2`` by the Illinois variant of regula falsi
(up to 16 partial steps: the adaptive steps are long, up to a tick in free flight, and the
located time sets the force's switch); the steps after a crossing are error-controlled
again. Its estimate ``err_m`` is the embedded ``|y5 - y4|`` of the plane displacements
summed over a tick's steps (an estimate of the 4th-order solution's error, so pessimistic
for the 5th-order one kept), the run's largest. The block counts its right-hand-side
evaluations (``aux``, read by :func:`amblab.studies.drop_reference.integration_counts`) for
either method.

Certification and the python-control twin take the linearized block (``active = 0``): the
forces ``k_i i + k_x s`` about the centred rotor at bias, linear coils, no saturation, no
voltage limit, no contact, gravity, unbalance or power loss, the spin at the frozen speed
and the spin angle, race, energy and bookkeeping states at zero; the certificate covers the
linearized loop only.

Equations
---------
Two bearing planes A, B at axial positions ``z_a``, ``z_b`` from the centre of mass; sensor,
actuator and backup bearing of a plane at the same place:

* rotor: centre of mass ``(xc, yc)``, tilts ``beta`` (``x(z) = xc + z beta``) and ``gamma``
  (``y(z) = yc + z gamma``); ``m xc'' = sum F_x``, ``m yc'' = sum F_y - m g``,
  ``I_t beta'' + I_p Omega gamma' = sum z F_x``, ``I_t gamma'' - I_p Omega beta' = sum z F_y``
  (rigid rotor with gyroscopic coupling, small tilts; the nutation is a forward whirl);
* actuator per axis, a differential pair with bias ``i0``:
  ``F = k (i0 + c+)^2 / (g0 - s)^2 - k (i0 + c-)^2 / (g0 + s)^2`` (Schweitzer & Maslen
  (2009) Eq. 2.40 with the pair's two magnets), linearized ``k_i = 4 k i0 / g0^2``,
  ``k_x = 4 k i0^2 / g0^3``; flux saturation as the force limit it implies per magnet,
  ``F <= F_sat = A B_sat^2 / mu0`` (``F = A B^2 / mu0`` with the flux density held at
  ``B_sat``; ``F_sat = 0``: off; exact below it, so the linearization is untouched);
* optional eddy-current lag (``eddy_tau_s = tau > 0``; 0: none, the force law above as it
  is): eddy currents in the iron oppose every change of a magnet's flux, so the flux (and
  with it the force ``F = k psi^2``, ``psi = i / g`` [A/m] the flux of the magnet per
  ``k``) lags the flux its coil current would set at the present gap by a first-order lag,
  ``tau psi' = (i0 + c) / g - psi``; whatever moves the flux (the coil current or the gap)
  is lagged alike. Small signal: the pair's force ``(k_i i + k_x s) / (1 + s tau)``, a
  phase lag ``atan(omega tau)`` behind the current; a step of the (held) control current
  at the centred rotor gives ``k_i i (1 - exp(-t / tau))`` exactly (the pair is linear in
  a symmetric control current there). The first-order (lumped, one time constant) form is
  the low-frequency approximation of the diffusion of the field into the iron; for solid
  (non-laminated) iron the flux-to-current response is of half order (Knospe & Zhu (2011),
  IEEE Trans. Control Syst. Technol. 19(2) 327-336, "Performance limitations of
  non-laminated magnetic suspension systems"; the paper "Analytic model for a nonlaminated
  cylindrical magnetic actuator including eddy currents" derives such a model and its
  half-order simplification), not built here. The coil's own voltage equation is left
  without the eddy currents' back-EMF (the current loop holds the current);
* coils ``L i' = v - R i`` (constant ``L``), or with ``inductance_gap = 1`` the
  gap-dependent ``L(g) = L0 g0 / g`` of each magnet (``g = g0 -+ s``) with Faraday's
  ``d(L i)/dt = v - R i``: ``L i' = v - R i -+ i L s' / g`` (the motional EMF; it matters
  where the currents are not held by the amplifier: after a power loss, at the voltage
  limit: with ``R = 0`` the flux linkage is conserved, so ``i`` falls as the gap closes and
  the pair's force stays at its bias value; its linearization adds ``-+ i0 s' / g0``);
  voltage amplifier with current loop
  ``v = clip(K_a (i_ref - i) + R i_ref, -V, V)``, ``i_ref = max(i0 +/- i_cmd, 0)``; power lost
  (input ``power < 0.5``): ``v = 0``, the currents decay with ``L / R``;
* backup bearing per plane, clearance ``c_b``: penetration ``delta = r - c_b`` (``r`` the
  plane's radial displacement); ``law = 0`` linear Kelvin-Voigt ``N = k_c delta + d_c
  delta'`` (over the whole contact, the small tension at its end kept: this is the law whose
  restitution is ``exp(-zeta pi / sqrt(1 - zeta^2))``), ``law = 1`` Hertz with Hunt &
  Crossley (1975) damping ``N = max(k_c delta^1.5 + d_c delta^1.5 delta', 0)``; Coulomb
  friction ``-mu N tanh(v_rel / v_eps)`` at the contact point, ``v_rel = v_t + Omega R -
  omega_r (R + c_b)`` (rotor radius ``R``, race inner radius ``R + c_b``); the race has
  inertia ``J_r`` (``0``: fixed) and its own bearing drag ``c_v omega_r + T_c tanh(omega_r /
  w_eps)``; gravity ``-g`` on ``y``; a static unbalance per plane ``U Omega^2`` at the spin
  angle plus the plane's phase (``unbalance_a_phase_rad``, ``unbalance_b_phase_rad``);
* spin: held at the true speed (``spin_free = 0``: a drive holds it), or free
  (``Omega' = sum(torques) / I_p``, from ``spin0_hz``).

States
------
``x``
    The integrated state (32 floats): ``xc, yc, beta, gamma`` and their rates, the eight coil
    current deviations (per axis ``c+``, ``c-``), spin angle and speed, the two race speeds,
    four energies (friction and contact damping per plane), the eight lagged magnet fluxes
    (eddy currents).
``aux``
    Bookkeeping, not a linear state (10 floats): of the last tick the contact forces
    ``N_a``, ``N_b``, penetrations, friction powers; the running error estimate, the
    adaptive step's proposed step [s], the count of right-hand-side evaluations and of
    steps forced at ``dt / max_substeps``.

Inputs / outputs
----------------
Inputs ``[i_cmd (A x, A y, B x, B y) [A], power [-]]``; outputs (from the state at ``t_k``)
``[x_a, y_a, x_b, y_b [m], i_ax, i_ay, i_bx, i_by [A] (the control currents
(c+ - c-)/2), N_a, N_b [N], delta_a, delta_b [m], P_fa, P_fb [W] (friction power),
race_a_hz, race_b_hz, spin_hz, E_a, E_b [J] (dissipated by friction and contact damping),
err_m]`` (:data:`OUTPUTS`). The true speed is read from the signal vector.

Units
-----
SI throughout: displacements [m], tilts [rad], currents [A], voltages [V], forces [N],
powers [W], energies [J], speeds of the outputs [Hz] (``race_*_hz``, ``spin_hz``).

Source
------
Schweitzer & Maslen (2009) Eq. 2.40 (the force of a magnet pair), Hunt & Crossley (1975)
(Hertz contact damping); the rotor, coil, amplifier, friction and race models, RK4 with
contact location and the Richardson estimate: amblab (issue 25, notes/i25-drop.md); the
adaptive pair and its step control: Dormand & Prince (1980), Hairer, Norsett & Wanner (1993)
Sect. II.4, II.5 (notes/i25-adaptive.md).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import control
import numpy as np

from ...errors import ConfigError
from ..signals import SIG_SPEED
from ._base import Block, BlockSpec, Layout, Piece, listify

__all__ = ["AUX_NFEV", "BLOCK", "METHODS", "OUTPUTS", "PARAMS", "add", "linear_model"]

#: parameter names (SI units), in storage order
PARAMS = ("m_kg", "it_kg_m2", "ip_kg_m2", "g_m_s2", "z_a_m", "z_b_m", "k_mag_n_m2_a2",
          "gap_m", "bias_a", "f_sat_n", "coil_l_h", "coil_r_ohm", "amp_ka_v_a", "amp_v_max",
          "clearance_m", "k_c", "d_c", "law", "mu", "v_eps_m_s", "r_rotor_m", "j_race_kg_m2",
          "race_visc_n_m_s", "race_coulomb_n_m", "w_eps_rad_s", "spin_free",
          "unbalance_a_kg_m", "unbalance_b_kg_m", "unbalance_b_phase_rad",
          "unbalance_a_phase_rad", "inductance_gap", "eddy_tau_s")
(P_M, P_IT, P_IP, P_G, P_ZA, P_ZB, P_K, P_G0, P_I0, P_FS, P_L, P_R, P_KA, P_V, P_CB, P_KC,
 P_DC, P_LAW, P_MU, P_VE, P_RR, P_JR, P_CV, P_TC, P_WE, P_SF, P_UA, P_UB, P_PB, P_PA,
 P_LG, P_ED) = range(32)
P_KI, P_KX = 32, 33  # derived: k_i [N/A], k_x [N/m]
NPAR = 34
#: parameters a mapping may leave out, with their defaults (0: no eddy-current lag)
OPTIONAL = {"eddy_tau_s": 0.0}

#: output channel names
OUTPUTS = ("x_a", "y_a", "x_b", "y_b", "i_ax", "i_ay", "i_bx", "i_by", "contact_a_n",
           "contact_b_n", "penetration_a_m", "penetration_b_m", "friction_a_w",
           "friction_b_w", "race_a_hz", "race_b_hz", "spin_hz", "dissipated_a_j",
           "dissipated_b_j", "err_m")
OUTPUT_UNITS = ("m", "m", "m", "m", "A", "A", "A", "A", "N", "N", "m", "m", "W", "W", "Hz",
                "Hz", "Hz", "J", "J", "m")
#: integrated state: q (xc, yc, beta, gamma), q', 8 coil deviations (per axis c+, c-), spin
#: angle, spin speed, 2 race speeds, 4 energies (friction, damping per plane), 8 lagged
#: magnet fluxes (eddy currents; per axis +, -, as the coils; deviations from i0 / g0 [A/m])
NX = 32
X_PHI, X_OM, X_RACE, X_EN, X_ED = 16, 17, 18, 20, 24
NAUX = 10  # N_a, N_b, delta_a, delta_b, P_fa, P_fb, err, h proposed, evaluations, forced
AUX_NFEV = 8  # in aux: the running count of right-hand-side evaluations, then forced steps
_TWO_PI = 2.0 * math.pi
_SB = 8  # scratch: [0:5] inputs, then the RK4 buffers of NX each
_SX0, _SXS, _SKA, _SKD, _SXF = _SB, _SB + NX, _SB + 2 * NX, _SB + 3 * NX, _SB + 4 * NX
_SXT, _SAUX = _SB + 5 * NX, _SB + 6 * NX
_SMD = _SAUX + NAUX + 1  # the two planes' contact modes held over a step (locate_contact)
_SKS = _SMD + 2  # the adaptive pair's 7 stage derivatives, NX each
_SXE = _SKS + 7 * NX  # its error estimate y5 - y4 of the last step
#: integration methods (layout field ``method``)
METHODS = ("rk4", "adaptive")
# Dormand & Prince (1980) 5(4) pair, Hairer, Norsett & Wanner (1993) Sect. II.5 Table 5.2:
# a (7 x 7, row = stage), b (5th order, the solution kept: local extrapolation) and
# e = b - b_hat (the embedded 4th-order solution's difference: the error estimate)
_DP_A = np.zeros((7, 7))
_DP_A[1, 0] = 1 / 5
_DP_A[2, :2] = [3 / 40, 9 / 40]
_DP_A[3, :3] = [44 / 45, -56 / 15, 32 / 9]
_DP_A[4, :4] = [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729]
_DP_A[5, :5] = [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656]
_DP_A[6, :6] = [35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84]
_DP_B = _DP_A[6].copy()
_DP_BHAT = np.array([5179 / 57600, 0.0, 7571 / 16695, 393 / 640, -92097 / 339200,
                     187 / 2100, 1 / 40])
_DP_E = _DP_B - _DP_BHAT
_RK_A, _RK_B, _RK_E = 2, 51, 58  # in the ``rk`` field: rtol, atol, a, b, e

LAYOUT = Layout(ints=("active", "nsub", "check", "locate", "method", "maxsub"),
                floats=("prm", "rk"), states=("x", "aux"))
_ACT, _NSUB, _CHK, _LOC, _MTH, _MXS = (LAYOUT.at(k) for k in ("active", "nsub", "check",
                                                             "locate", "method", "maxsub"))
_PRM, _RK, _SXX, _SAX = LAYOUT.at("prm"), LAYOUT.at("rk"), LAYOUT.at("x"), LAYOUT.at("aux")

_INITIAL = ("xc_m", "yc_m", "beta_rad", "gamma_rad", "vx_m_s", "vy_m_s", "vbeta_rad_s",
            "vgamma_rad_s", "spin0_hz")


def _check(name: str, p: Mapping) -> np.ndarray:
    p = {**OPTIONAL, **p}
    missing = [k for k in PARAMS if k not in p]
    if missing:
        raise ConfigError(f"nl_rotor {name}.params", missing, f"every one of {list(PARAMS)}")
    v = np.array([float(p[k]) for k in PARAMS])
    for k, x in zip(PARAMS, v, strict=True):
        if not math.isfinite(x):
            raise ConfigError(f"nl_rotor {name}.{k}", x, "a finite number")
    positive = ("m_kg", "it_kg_m2", "ip_kg_m2", "k_mag_n_m2_a2", "gap_m", "coil_l_h",
                "amp_v_max", "clearance_m", "v_eps_m_s", "r_rotor_m", "w_eps_rad_s")
    for k in positive:
        if not p[k] > 0:
            raise ConfigError(f"nl_rotor {name}.{k}", p[k], "> 0")
    for k in ("g_m_s2", "bias_a", "f_sat_n", "coil_r_ohm", "amp_ka_v_a", "k_c", "d_c", "mu",
              "j_race_kg_m2", "race_visc_n_m_s", "race_coulomb_n_m", "unbalance_a_kg_m",
              "unbalance_b_kg_m", "eddy_tau_s"):
        if p[k] < 0:
            raise ConfigError(f"nl_rotor {name}.{k}", p[k], ">= 0")
    if not p["clearance_m"] < p["gap_m"]:
        raise ConfigError(f"nl_rotor {name}.clearance_m", p["clearance_m"],
                          f"a backup clearance smaller than the magnetic gap {p['gap_m']} m")
    if p["law"] not in (0, 1) or p["spin_free"] not in (0, 1) or \
            p["inductance_gap"] not in (0, 1):
        raise ConfigError(f"nl_rotor {name}.law/spin_free/inductance_gap",
                          (p["law"], p["spin_free"], p["inductance_gap"]),
                          "law 0 (linear) or 1 (Hertz); spin_free, inductance_gap 0 or 1")
    if p["z_a_m"] == p["z_b_m"]:
        raise ConfigError(f"nl_rotor {name}.z_b_m", p["z_b_m"], "a plane apart from plane A")
    k, g0, i0 = v[P_K], v[P_G0], v[P_I0]
    # linearization at the centred rotor at bias (Schweitzer & Maslen (2009) Eq. 2.41)
    return np.concatenate([v, [4.0 * k * i0 / g0**2, 4.0 * k * i0**2 / g0**3]])


def add(b, name: str, params: Mapping, u: str | Sequence[str], y: str, substeps: int = 10,
        error_check: bool = True, initial: Mapping | None = None,
        locate_contact: bool = True, method: str = "rk4", rtol: float = 1e-6,
        atol: float = 1e-12, max_substeps: int = 1000) -> None:
    """Rigid rotor on nonlinear AMBs and backup bearings, RK4 or an adaptive step between
    ticks.

    Parameters
    ----------
    name : str
        Block name.
    params : mapping
        Every key of :data:`PARAMS` (SI units; see the module docstring).
    u : str or list of str
        Input references: 4 current commands [A] (A x, A y, B x, B y), then power [-].
    y : str
        Output signal (:data:`OUTPUTS`).
    substeps : int
        RK4 substeps per tick (>= 1; even for the error estimate).
    error_check : bool
        Integrate every tick also with ``substeps / 2`` steps (Richardson error estimate,
        output ``err_m``; costs half again).
    initial : mapping, optional
        Initial ``xc_m, yc_m, beta_rad, gamma_rad, vx_m_s, vy_m_s, vbeta_rad_s,
        vgamma_rad_s, spin0_hz`` (default 0).
    locate_contact : bool
        Contact onsets and ends as located events (the module docstring): each plane's
        contact mode held over a step, a step across the clearance redone up to the
        crossing (linear interpolation and one regula falsi step), the mode switched there.
        False: the contact force tested at every RK4 stage (its kink inside steps).
    method : {"rk4", "adaptive"}
        ``"rk4"``: ``substeps`` classical RK4 steps per tick (the Richardson estimate with
        ``error_check``). ``"adaptive"``: the Dormand-Prince 5(4) pair with step-size
        control (the module docstring), the steps landing on every tick; ``substeps`` and
        ``error_check`` are not used (its embedded estimate is the error check).
    rtol, atol : float
        Adaptive: the tolerances of the error norm, ``sc_i = atol + rtol max(|x_i|,
        |x_i'|)`` over the integrated states in their SI units (``0 < rtol < 1``, ``atol > 0``).
    max_substeps : int
        Adaptive: the smallest step is ``dt / max_substeps`` (a step at it is accepted
        even above the tolerance and counted; its estimate enters ``err_m``).
    """
    prm = _check(name, params)
    if method not in METHODS:
        raise ConfigError(f"nl_rotor {name}.method", method, f"one of {list(METHODS)}")
    integ = {"method": method, "rtol": 1e-6, "atol": 1e-12, "max_substeps": 1000}
    if method == "adaptive":
        for key, val in (("rtol", rtol), ("atol", atol)):
            ok = isinstance(val, (int, float)) and not isinstance(val, bool) and \
                math.isfinite(val) and (1e-14 <= val < 1.0 if key == "rtol" else val > 0.0)
            if not ok:
                raise ConfigError(f"nl_rotor {name}.{key}", val,
                                  "a number in [1e-14, 1)" if key == "rtol" else
                                  "a finite number > 0 (in the states' SI units)")
        if isinstance(max_substeps, bool) or not isinstance(max_substeps, (int, np.integer)) \
                or not 1 <= max_substeps <= 1_000_000:
            raise ConfigError(f"nl_rotor {name}.max_substeps", max_substeps,
                              "a whole number in [1, 1000000]")
        integ.update(rtol=float(rtol), atol=float(atol), max_substeps=int(max_substeps))
        substeps, error_check = 2, False
    n = int(substeps)
    if n != substeps or n < 1 or (error_check and n % 2):
        raise ConfigError(f"nl_rotor {name}.substeps", substeps,
                          "a whole number >= 1 (even with error_check)")
    init = dict(initial or {})
    bad = set(init) - set(_INITIAL)
    if bad:
        raise ConfigError(f"nl_rotor {name}.initial", sorted(bad), f"keys of {_INITIAL}")
    b._add(BlockSpec(BLOCK.kind, name, listify(u), y,
                     {"prm": prm, "nsub": n, "check": bool(error_check),
                      "locate": bool(locate_contact), "integration": integ,
                      "initial": {k: float(init.get(k, 0.0)) for k in _INITIAL}}))


def output(sig, state, par, ipar, in_idx, out_idx, i0, ni, o0, no, p0, q0, s0, scratch,
           shared, info, dt):
    pp = p0 + ipar[q0 + _PRM]
    sx = s0 + ipar[q0 + _SXX]
    sa = s0 + ipar[q0 + _SAX]
    for pl in range(2):
        z = par[pp + P_ZA + pl]
        sig[out_idx[o0 + 2 * pl]] = state[sx + 0] + z * state[sx + 2]
        sig[out_idx[o0 + 2 * pl + 1]] = state[sx + 1] + z * state[sx + 3]
    for ax in range(4):
        sig[out_idx[o0 + 4 + ax]] = 0.5 * (state[sx + 8 + 2 * ax] - state[sx + 9 + 2 * ax])
    for j in range(6):
        sig[out_idx[o0 + 8 + j]] = state[sa + j]
    sig[out_idx[o0 + 14]] = state[sx + X_RACE] / _TWO_PI
    sig[out_idx[o0 + 15]] = state[sx + X_RACE + 1] / _TWO_PI
    sig[out_idx[o0 + 16]] = state[sx + X_OM] / _TWO_PI
    sig[out_idx[o0 + 17]] = state[sx + X_EN] + state[sx + X_EN + 1]
    sig[out_idx[o0 + 18]] = state[sx + X_EN + 2] + state[sx + X_EN + 3]
    sig[out_idx[o0 + 19]] = state[sa + 6]
    return 0


def update(sig, state, par, ipar, in_idx, out_idx, i0, ni, o0, no, p0, q0, s0, scratch,
           shared, info, dt):
    act = ipar[q0 + _ACT]
    nsub = ipar[q0 + _NSUB]
    pp = p0 + ipar[q0 + _PRM]
    sx = s0 + ipar[q0 + _SXX]
    sa = s0 + ipar[q0 + _SAX]
    for j in range(5):
        scratch[j] = sig[in_idx[i0 + j]]
    powered = act == 0 or scratch[4] >= 0.5
    free = act == 1 and par[pp + P_SF] > 0.5
    if not free:
        state[sx + X_OM] = _TWO_PI * sig[SIG_SPEED]
    npass = 2 if (act == 1 and ipar[q0 + _CHK] == 1) else 1
    loc = ipar[q0 + _LOC] if act == 1 else 0
    adp = ipar[q0 + _MTH]  # 1: the Dormand-Prince 5(4) pair with step control; 0: RK4
    pk = p0 + ipar[q0 + _RK]
    if adp == 1:
        npass = 1  # the embedded estimate is the error check
    nstg = 7 if adp == 1 else 4
    hmin = dt / ipar[q0 + _MXS]
    hprop = state[sa + 7] if state[sa + 7] > 0.0 else dt
    nfev = state[sa + 8]
    nforce = state[sa + 9]
    ea0 = 0.0  # the tick's embedded estimates of x_a, y_a, x_b, y_b (summed over its steps)
    ea1 = 0.0
    ea2 = 0.0
    ea3 = 0.0
    errn = 0.0
    m = par[pp + P_M]
    it = par[pp + P_IT]
    ipol = par[pp + P_IP]
    kmag = par[pp + P_K]
    g0 = par[pp + P_G0]
    ib = par[pp + P_I0]
    fsat = par[pp + P_FS]
    coil_l = par[pp + P_L]
    coil_r = par[pp + P_R]
    ka = par[pp + P_KA]
    vmax = par[pp + P_V]
    cb = par[pp + P_CB]
    kc = par[pp + P_KC]
    dc = par[pp + P_DC]
    law = par[pp + P_LAW]
    mu = par[pp + P_MU]
    veps = par[pp + P_VE]
    rr = par[pp + P_RR]
    jr = par[pp + P_JR]
    kil = par[pp + P_KI]
    kxl = par[pp + P_KX]
    grav = par[pp + P_G] if act == 1 else 0.0
    lgap = par[pp + P_LG]
    tau = par[pp + P_ED]
    for ps in range(npass):
        ns = 1 if adp == 1 else (nsub if ps == 0 else nsub // 2)
        h = dt / ns
        for j in range(NX):
            scratch[_SX0 + j] = state[sx + j]
        nsd = 0       # whole substeps done
        hh = h        # the step tried
        rest = h      # what is left of the substep
        fresh = True  # at a substep's start: the contact modes from the state
        nsplit = 0
        refine = 0    # partial steps left to locate a crossing (regula falsi)
        wp = 0
        ta = 0.0
        tb = 1.0
        gta = 0.0
        gtb = 0.0
        th = 1.0
        tdone = 0.0       # adaptive: the part of the tick done
        pick = adp == 1   # adaptive: the next step from the controller
        land = False      # adaptive: the step tried ends on the tick
        atmin = False     # adaptive: the step at its floor dt / max_substeps
        rejected = False  # adaptive: the last step tried was rejected
        side = 0          # the end of the bracket replaced last (Illinois, adaptive)
        while True:
            if fresh and loc == 1:
                # contact modes held over the step (the force law continued smoothly past
                # the clearance inside it): the hybrid form an event-located step needs
                for pl in range(2):
                    z = par[pp + P_ZA + pl]
                    xa = scratch[_SX0 + 0] + z * scratch[_SX0 + 2]
                    ya = scratch[_SX0 + 1] + z * scratch[_SX0 + 3]
                    scratch[_SMD + pl] = 1.0 if xa * xa + ya * ya > cb * cb else 0.0
                fresh = False
            if pick:
                # the controller's step, evened so that the steps land on the tick
                rem = dt - tdone
                hq = max(hprop, hmin)
                atmin = hq <= hmin
                nq = math.ceil(rem / hq)
                if nq <= 1:
                    hh = rem
                    land = True
                else:
                    hh = rem / nq
                    land = False
                pick = False
            last = nsd == ns  # the extra pass: the contact quantities at the end state
            for j in range(NX):
                scratch[_SKA + j] = 0.0
            for stg in range(nstg):
                if stg == 0:
                    for j in range(NX):
                        scratch[_SXS + j] = scratch[_SX0 + j]
                elif adp == 1:
                    for j in range(NX):
                        acc = 0.0
                        for i in range(stg):
                            acc += par[pk + _RK_A + 7 * stg + i] * scratch[_SKS + i * NX + j]
                        scratch[_SXS + j] = scratch[_SX0 + j] + hh * acc
                else:
                    cst = 0.5 * hh if stg < 3 else hh
                    for j in range(NX):
                        scratch[_SXS + j] = scratch[_SX0 + j] + cst * scratch[_SKD + j]
                # ---- derivative of scratch[_SXS:] into scratch[_SKD:] --------------------
                nfev += 1.0
                om = scratch[_SXS + X_OM]
                phi = scratch[_SXS + X_PHI]
                fxc = 0.0
                fyc = -m * grav
                mb = 0.0
                mg = 0.0
                trot = 0.0
                for pl in range(2):
                    z = par[pp + P_ZA + pl]
                    xp = scratch[_SXS + 0] + z * scratch[_SXS + 2]
                    yp = scratch[_SXS + 1] + z * scratch[_SXS + 3]
                    vxp = scratch[_SXS + 4] + z * scratch[_SXS + 6]
                    vyp = scratch[_SXS + 5] + z * scratch[_SXS + 7]
                    fxp = 0.0
                    fyp = 0.0
                    for ax in range(2):
                        s = xp if ax == 0 else yp
                        kk = _SXS + 8 + 4 * pl + 2 * ax
                        cp = scratch[kk]
                        cm = scratch[kk + 1]
                        icmd = scratch[2 * pl + ax]
                        ke = _SXS + X_ED + 4 * pl + 2 * ax  # the pair's lagged fluxes
                        if act == 1:
                            # Schweitzer & Maslen (2009) Eq. 2.40, a differential pair
                            ipl = ib + cp
                            imi = ib + cm
                            gp = max(g0 - s, 0.05 * g0)
                            gm = max(g0 + s, 0.05 * g0)
                            fpl = kmag * ipl * ipl / (gp * gp)
                            fmi = kmag * imi * imi / (gm * gm)
                            if tau > 0.0:
                                # eddy currents: each magnet's flux (i / g [A/m]) lags by
                                # tau psi' = i / g - psi; F = k psi^2 (the module docstring)
                                bq = ib / g0
                                epl = bq + scratch[ke]
                                emi = bq + scratch[ke + 1]
                                fpl = kmag * epl * epl
                                fmi = kmag * emi * emi
                                scratch[ke + _SKD - _SXS] = (ipl / gp - epl) / tau
                                scratch[ke + _SKD - _SXS + 1] = (imi / gm - emi) / tau
                            else:
                                scratch[ke + _SKD - _SXS] = 0.0
                                scratch[ke + _SKD - _SXS + 1] = 0.0
                            if fsat > 0.0:
                                fpl = min(fpl, fsat)
                                fmi = min(fmi, fsat)
                            f = fpl - fmi
                            if powered:
                                rpl = max(ib + icmd, 0.0)
                                rmi = max(ib - icmd, 0.0)
                                vpl = min(max(ka * (rpl - ipl) + coil_r * rpl, -vmax), vmax)
                                vmi = min(max(ka * (rmi - imi) + coil_r * rmi, -vmax), vmax)
                            else:
                                vpl = 0.0
                                vmi = 0.0
                            if lgap > 0.5:
                                # L(g) = L0 g0 / g: Faraday d(L i)/dt = v - R i, so
                                # L i' = v - R i - i L s'/g (+ for the magnet at g0 + s)
                                sd = vxp if ax == 0 else vyp
                                lp = coil_l * g0 / gp
                                lm = coil_l * g0 / gm
                                dcp = (vpl - coil_r * ipl - ipl * lp / gp * sd) / lp
                                dcm = (vmi - coil_r * imi + imi * lm / gm * sd) / lm
                            else:
                                dcp = (vpl - coil_r * ipl) / coil_l
                                dcm = (vmi - coil_r * imi) / coil_l
                        else:
                            f = kil * 0.5 * (cp - cm) + kxl * s
                            if tau > 0.0:
                                # the lagged fluxes linearized: psi+- = i0/g0 + e+-, e+-
                                # follows (c+- / g0 +- i0 s / g0^2), f = 2 k i0 / g0 (e+ - e-)
                                f = 0.5 * kil * g0 * (scratch[ke] - scratch[ke + 1])
                                sq = ib * s / (g0 * g0)
                                scratch[ke + _SKD - _SXS] = (cp / g0 + sq - scratch[ke]) / tau
                                scratch[ke + _SKD - _SXS + 1] = (cm / g0 - sq -
                                                                 scratch[ke + 1]) / tau
                            else:
                                scratch[ke + _SKD - _SXS] = 0.0
                                scratch[ke + _SKD - _SXS + 1] = 0.0
                            dcp = (ka + coil_r) * (icmd - cp) / coil_l
                            dcm = (ka + coil_r) * (-icmd - cm) / coil_l
                            if lgap > 0.5:  # the motional EMF linearized: -+ i0 s' / g0
                                sd = vxp if ax == 0 else vyp
                                dcp = dcp - ib / g0 * sd
                                dcm = dcm + ib / g0 * sd
                        scratch[kk + _SKD - _SXS] = dcp
                        scratch[kk + _SKD - _SXS + 1] = dcm
                        if ax == 0:
                            fxp += f
                        else:
                            fyp += f
                    dwr = 0.0
                    pfr = 0.0
                    pdm = 0.0
                    nrm = 0.0
                    pen = 0.0
                    if act == 1:
                        ub = par[pp + P_UA + pl]
                        if ub > 0.0:
                            ang = phi + (par[pp + P_PB] if pl == 1 else par[pp + P_PA])
                            fxp += ub * om * om * math.cos(ang)
                            fyp += ub * om * om * math.sin(ang)
                        r2 = xp * xp + yp * yp
                        wr = scratch[_SXS + X_RACE + pl]
                        if loc == 1 and not last:
                            inc = scratch[_SMD + pl] > 0.5
                        else:
                            inc = r2 > cb * cb
                        if inc:
                            r = math.sqrt(r2)
                            pen = r - cb
                            nx_ = xp / r
                            ny_ = yp / r
                            dpen = vxp * nx_ + vyp * ny_
                            vt = vyp * nx_ - vxp * ny_
                            if law == 0.0:
                                nrm = kc * pen + dc * dpen
                                pdm = dc * dpen * dpen
                            else:
                                pq = max(pen, 0.0)  # a held contact before its onset
                                p15 = pq * math.sqrt(pq)
                                nrm = max(kc * p15 + dc * p15 * dpen, 0.0)
                                pdm = dc * p15 * dpen * dpen if nrm > 0.0 else 0.0
                            vrel = vt + om * rr - wr * (rr + cb)
                            ff = -mu * nrm * math.tanh(vrel / veps)
                            pfr = -ff * vrel
                            fxp += -nrm * nx_ - ff * ny_
                            fyp += -nrm * ny_ + ff * nx_
                            trot += ff * rr
                            dwr = -ff * (rr + cb)
                        if jr > 0.0:
                            dwr = (dwr - par[pp + P_CV] * wr - par[pp + P_TC] *
                                   math.tanh(wr / par[pp + P_WE])) / jr
                        else:
                            dwr = 0.0
                    scratch[_SKD + X_RACE + pl] = dwr
                    scratch[_SKD + X_EN + 2 * pl] = pfr
                    scratch[_SKD + X_EN + 2 * pl + 1] = pdm
                    if last and ps == 0:
                        scratch[_SAUX + pl] = nrm
                        scratch[_SAUX + 2 + pl] = pen
                        scratch[_SAUX + 4 + pl] = pfr
                    fxc += fxp
                    fyc += fyp
                    mb += z * fxp
                    mg += z * fyp
                for j in range(4):
                    scratch[_SKD + j] = scratch[_SXS + 4 + j]
                scratch[_SKD + 4] = fxc / m
                scratch[_SKD + 5] = fyc / m
                scratch[_SKD + 6] = (mb - ipol * om * scratch[_SXS + 7]) / it
                scratch[_SKD + 7] = (mg + ipol * om * scratch[_SXS + 6]) / it
                scratch[_SKD + X_PHI] = om
                scratch[_SKD + X_OM] = trot / ipol if free else 0.0
                # ---- end of the derivative -----------------------------------------------
                if last:
                    break
                if adp == 1:
                    for j in range(NX):
                        scratch[_SKS + stg * NX + j] = scratch[_SKD + j]
                else:
                    wst = 1.0 if (stg == 0 or stg == 3) else 2.0
                    for j in range(NX):
                        scratch[_SKA + j] += wst * scratch[_SKD + j]
            if last:
                break
            if adp == 1:
                # the 5th-order solution and the embedded difference; the error's norm
                # Hairer, Norsett & Wanner (1993) II.4 Eq. (4.11) (sc from rtol, atol)
                errn = 0.0
                for j in range(NX):
                    acc = 0.0
                    acce = 0.0
                    for i in range(7):
                        acc += par[pk + _RK_B + i] * scratch[_SKS + i * NX + j]
                        acce += par[pk + _RK_E + i] * scratch[_SKS + i * NX + j]
                    xn = scratch[_SX0 + j] + hh * acc
                    scratch[_SXT + j] = xn
                    ej = hh * acce
                    scratch[_SXE + j] = ej
                    sc = par[pk + 1] + par[pk] * max(abs(scratch[_SX0 + j]), abs(xn))
                    errn += (ej / sc) * (ej / sc)
                errn = math.sqrt(errn / NX)
            else:
                for j in range(NX):
                    scratch[_SXT + j] = scratch[_SX0 + j] + hh / 6.0 * scratch[_SKA + j]
            redo = False
            if adp == 1 and refine == 0:
                # step control, Hairer, Norsett & Wanner (1993) II.4 Eq. (4.13): h (0.9
                # (1/err)^(1/5)) within [0.2, 10] h (at most h right after a rejection)
                fq = 0.9 * math.pow(errn, -0.2) if errn > 0.0 else 10.0
                if errn > 1.0 and not atmin:
                    hprop = hh * max(fq, 0.2)
                    pick = True
                    redo = True
                    rejected = True
                else:
                    if errn > 1.0:
                        nforce += 1.0  # accepted at the floor above the tolerance
                    hprop = hh * min(max(fq, 0.2), 1.0 if rejected else 10.0)
                    rejected = False
                    rest = hh
            if loc == 1 and refine > 0 and not redo:
                # locating a crossing of plane wp: regula falsi on r^2 - c_b^2 over the part
                z = par[pp + P_ZA + wp]
                xb = scratch[_SXT + 0] + z * scratch[_SXT + 2]
                yb = scratch[_SXT + 1] + z * scratch[_SXT + 3]
                gt = xb * xb + yb * yb - cb * cb
                if (gt > 0.0) == (gta > 0.0):
                    ta = th
                    gta = gt
                    if adp == 1 and side == 1:
                        gtb = 0.5 * gtb  # Illinois: the end kept twice, its value halved
                    side = 1
                else:
                    tb = th
                    gtb = gt
                    if adp == 1 and side == 2:
                        gta = 0.5 * gta
                    side = 2
                refine -= 1
                if adp == 1 and abs(gt) <= 1e-12 * cb * cb:
                    refine = 0  # adaptive: located to 1e-12 of c_b^2 (its long steps)
                if refine > 0 and gta != gtb:
                    th = ta + (tb - ta) * gta / (gta - gtb)
                    hh = th * rest
                    redo = True
                else:
                    refine = -1  # accept this partial step: the crossing
            elif loc == 1 and nsplit < 4 and not redo:
                # a plane whose end state is across the clearance from its held mode: the
                # step is redone up to the crossing (first guess: linear interpolation)
                th = 1.0
                for pl in range(2):
                    z = par[pp + P_ZA + pl]
                    xa = scratch[_SX0 + 0] + z * scratch[_SX0 + 2]
                    ya = scratch[_SX0 + 1] + z * scratch[_SX0 + 3]
                    xb = scratch[_SXT + 0] + z * scratch[_SXT + 2]
                    yb = scratch[_SXT + 1] + z * scratch[_SXT + 3]
                    ga = xa * xa + ya * ya - cb * cb
                    gb = xb * xb + yb * yb - cb * cb
                    if (gb > 0.0) != (scratch[_SMD + pl] > 0.5) and ga != gb:
                        tq = min(max(ga / (ga - gb), 1e-3), 1.0)
                        if tq < th:
                            th = tq
                            wp = pl
                            gta = ga
                            gtb = gb
                if th < 0.999:
                    nsplit += 1
                    ta = 0.0
                    tb = 1.0
                    refine = 16 if adp == 1 else 2
                    side = 0
                    hh = th * rest
                    redo = True
            if not redo:
                for j in range(NX):
                    scratch[_SX0 + j] = scratch[_SXT + j]
                if adp == 1:
                    za = par[pp + P_ZA]
                    zb = par[pp + P_ZA + 1]
                    ea0 += abs(scratch[_SXE + 0] + za * scratch[_SXE + 2])
                    ea1 += abs(scratch[_SXE + 1] + za * scratch[_SXE + 3])
                    ea2 += abs(scratch[_SXE + 0] + zb * scratch[_SXE + 2])
                    ea3 += abs(scratch[_SXE + 1] + zb * scratch[_SXE + 3])
                    tdone += hh
                    pick = True
                if refine == -1:
                    # the crossing: plane wp changes mode, the rest of the substep follows
                    refine = 0
                    scratch[_SMD + wp] = 1.0 - scratch[_SMD + wp]
                    if adp == 0:
                        rest = rest - hh
                        hh = rest
                else:
                    if adp == 0 or land:
                        nsd += 1
                    hh = h
                    rest = h
                    nsplit = 0
                    fresh = True
        if ps == 0:
            for j in range(NX):
                scratch[_SXF + j] = scratch[_SX0 + j]
    err = state[sa + 6]
    if npass == 2:
        # Richardson: the local error of RK4 with h is about |x_h - x_2h| / 15
        for pl in range(2):
            z = par[pp + P_ZA + pl]
            ex = (scratch[_SXF + 0] - scratch[_SX0 + 0]) + z * (scratch[_SXF + 2] -
                                                                scratch[_SX0 + 2])
            ey = (scratch[_SXF + 1] - scratch[_SX0 + 1]) + z * (scratch[_SXF + 3] -
                                                                scratch[_SX0 + 3])
            err = max(err, abs(ex) / 15.0, abs(ey) / 15.0)
    if adp == 1:
        err = max(err, max(max(ea0, ea1), max(ea2, ea3)))
    for j in range(NX):
        state[sx + j] = scratch[_SXF + j]
    for j in range(6):
        state[sa + j] = scratch[_SAUX + j]
    state[sa + 6] = err
    state[sa + 7] = hprop if adp == 1 else 0.0
    state[sa + 8] = nfev
    state[sa + 9] = nforce
    if act == 0:
        for j in range(X_PHI, NX if tau <= 0.0 else X_ED):  # the lagged fluxes are linear
            state[sx + j] = 0.0
        for j in range(NAUX):
            state[sa + j] = 0.0
    return 0


def linear_model(prm: np.ndarray, speed_hz: float = 0.0) -> control.StateSpace:
    """The linearized block as a continuous python-control system (the twin's plant).

    States ``[xc, yc, beta, gamma, q', c (8)]`` and, with ``eddy_tau_s > 0``, the 8 lagged
    flux deviations ``e``; inputs ``[i_cmd (4), power]``, outputs :data:`OUTPUTS` (the
    first 8 rows nonzero). Built from the equations of the module docstring with numpy (not
    the kernel step).
    """
    prm = np.asarray(prm, float)
    m, it, ip = prm[P_M], prm[P_IT], prm[P_IP]
    za, zb = prm[P_ZA], prm[P_ZB]
    ki, kx = prm[P_KI], prm[P_KX]
    a_c = (prm[P_KA] + prm[P_R]) / prm[P_L]
    om = 2 * np.pi * float(speed_hz)
    # plane displacements from q: rows x_a, y_a, x_b, y_b
    t = np.array([[1, 0, za, 0], [0, 1, 0, za], [1, 0, zb, 0], [0, 1, 0, zb]], float)
    minv = np.diag([1 / m, 1 / m, 1 / it, 1 / it])
    g = np.zeros((4, 4))
    g[2, 3], g[3, 2] = ip * om, -ip * om   # I_t beta'' + I_p Om gamma' ..., I_t gamma'' - ...
    # force per axis f = k_i (c+ - c-)/2 + k_x s, generalized forces t^T f
    sel = np.zeros((4, 8))
    for ax in range(4):
        sel[ax, 2 * ax], sel[ax, 2 * ax + 1] = 0.5, -0.5
    a = np.zeros((16, 16))
    a[0:4, 4:8] = np.eye(4)
    a[4:8, 0:4] = minv @ t.T @ (kx * t)
    a[4:8, 4:8] = -minv @ g
    a[4:8, 8:16] = minv @ t.T @ (ki * sel)
    a[8:16, 8:16] = -a_c * np.eye(8)
    if prm[P_LG] > 0.5:  # the motional EMF of L(g) = L0 g0 / g: c+' -= i0 s'/g0, c-' += ..
        for ax in range(4):
            a[8 + 2 * ax, 4:8] = -prm[P_I0] / prm[P_G0] * t[ax]
            a[9 + 2 * ax, 4:8] = prm[P_I0] / prm[P_G0] * t[ax]
    b = np.zeros((16, 5))
    for ax in range(4):
        b[8 + 2 * ax, ax], b[9 + 2 * ax, ax] = a_c, -a_c
    c = np.zeros((len(OUTPUTS), 16))
    c[0:4, 0:4] = t
    c[4:8, 8:16] = sel
    tau = prm[P_ED]
    if tau > 0:
        # eddy-current lag: tau e+-' = c+- / g0 +- i0 s / g0^2 - e+-, and the force
        # k_i (c+ - c-)/2 + k_x s becomes 2 k i0 / g0 (e+ - e-) = (k_i g0 / 2) (e+ - e-)
        g0, i0 = prm[P_G0], prm[P_I0]
        ae = np.zeros((24, 24))
        ae[:16, :16] = a
        ae[4:8, 0:4] = 0.0
        ae[4:8, 8:16] = 0.0
        esel = ki * g0 * sel                     # force per axis from e (sel: +-1/2)
        ae[4:8, 16:24] = minv @ t.T @ esel
        for ax in range(4):
            for sgn, row in ((1.0, 16 + 2 * ax), (-1.0, 17 + 2 * ax)):
                ae[row, 8 + 2 * ax + (0 if sgn > 0 else 1)] = 1.0 / (g0 * tau)
                ae[row, 0:4] = sgn * i0 / g0**2 * t[ax] / tau
                ae[row, row] = -1.0 / tau
        be = np.vstack([b, np.zeros((8, 5))])
        ce = np.hstack([c, np.zeros((len(OUTPUTS), 8))])
        return control.ss(ae, be, ce, np.zeros((len(OUTPUTS), 5)))
    return control.ss(a, b, c, np.zeros((len(OUTPUTS), 5)))


class _NlRotor(Block):
    kind = "nl_rotor"
    linear = False
    linear_note = ("linearized about the centred rotor at bias (forces k_i i + k_x s, linear "
                   "coils; no saturation, voltage limit, contact, friction, gravity, unbalance "
                   "or power loss): the certificate covers the linearized loop only")
    layout = LAYOUT
    switch_field = "active"
    counter_fields = ("aux",)
    add = staticmethod(add)
    output = staticmethod(output)
    update = staticmethod(update)

    def out_width(self, spec, in_width):
        return len(OUTPUTS)

    def check_inputs(self, spec, in_widths, out_width):
        self._need(spec, in_widths, 5)

    def scratch_size(self, piece):
        return _SXE + NX

    def lower(self, spec, in_idx, out_idx, dt):
        d = spec.data
        ini = d["initial"]
        x = np.zeros(NX)
        x[:8] = [ini[k] for k in _INITIAL[:8]]
        x[X_OM] = _TWO_PI * ini["spin0_hz"]
        prm = d["prm"]
        if prm[P_ED] > 0.0:  # the lagged fluxes at rest: i0 / g per magnet (deviations)
            g0, ib = prm[P_G0], prm[P_I0]
            for pl in range(2):
                z = prm[P_ZA + pl]
                for ax in range(2):
                    s = x[ax] + z * x[2 + ax]
                    k = X_ED + 4 * pl + 2 * ax
                    x[k] = ib / max(g0 - s, 0.05 * g0) - ib / g0
                    x[k + 1] = ib / max(g0 + s, 0.05 * g0) - ib / g0
        ig = d.get("integration", {"method": "rk4", "rtol": 1e-6, "atol": 1e-12,
                                   "max_substeps": 1000})
        rk = np.concatenate([[ig["rtol"], ig["atol"]], _DP_A.ravel(), _DP_B, _DP_E])
        par, ipar, st0 = LAYOUT.pack(active=1, nsub=d["nsub"], check=int(d["check"]),
                                     locate=int(d.get("locate", True)),
                                     method=METHODS.index(ig["method"]),
                                     maxsub=int(ig["max_substeps"]), prm=d["prm"], rk=rk,
                                     x=x, aux=np.zeros(NAUX))
        yield Piece(self.kind, False, in_idx, out_idx, par, ipar, st0)

    def statespace(self, spec, ctx):
        # the linearized block discretized by python-control (ZOH); the kernel integrates the
        # same linear equations by RK4 (linearized piece): equal to its integration error
        sc = linear_model(spec.data["prm"], ctx.speed_hz)
        return control.sample_system(sc, ctx.dt, method="zoh")

    def emit_c(self, piece, cw):
        if not cw.whole_loop:
            raise cw.refuse("a controller block (the rotor is simulated, not emitted)")
        from ..nl_rotor_c import emit

        consts = {k: v for k, v in globals().items() if k.startswith(("P_", "X_"))
                  and isinstance(v, int)}
        emit(piece, cw, LAYOUT, NX, NAUX, consts, _TWO_PI, (_RK_A, _RK_B, _RK_E))


BLOCK = _NlRotor()

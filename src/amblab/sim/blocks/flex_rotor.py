"""``flex_rotor``: a flexible (modal) rotor on AMB actuators and backup bearings, integrated
between ticks by fixed-step RK4 with located contact onsets (issue 25, ROSS rotors).

The flexible sibling of :mod:`amblab.sim.blocks.nl_rotor`: the same stated method (``nsub``
classical RK4 substeps of ``h = dt / nsub``, the inputs held over the tick, contact onsets
and ends located by linear interpolation of ``r^2 - c_b^2`` and one regula falsi step, the
Richardson estimate ``|x_h - x_2h| / 15`` of the plane displacements with ``error_check``),
the same actuator, contact, friction and race laws per bearing plane, on a *linear flexible
core* in place of the rigid body: ``nm`` mass-normalized modes of a rotor (ROSS's ``M q'' +
(C + Omega G) q' + K q = f`` reduced as :func:`amblab.plants.ross.plant_from_ross` reduces
it, ``q = Phi eta``, ``Phi^T M Phi = I``)::

    eta'' = -K_m eta - (C_m + Omega G_m) eta' + sum_p T_p^T f_p - g f_g

(``K_m = Phi^T K Phi``, ``C_m = Phi^T C Phi`` + the modal damping, ``G_m = Phi^T G Phi``;
``T_p`` the rows of ``Phi`` at plane ``p``'s node in x and y; ``f_g = Phi^T M r_y`` with
``r_y`` the unit translation in y: gravity as the static force ``-g M r_y`` on the nodes,
the mass distribution from ``M``). A new module rather than a generalization of
``nl_rotor`` (decision, notes/i25-flex.md): its state is sized by the modes and planes,
its forces enter through mode shapes, and two other branches change ``nl_rotor`` itself.

Per plane ``p`` (a bearing node; the backup bearing at the same node):

* actuator ``amode = 1``: the differential pair of ``nl_rotor`` (Schweitzer & Maslen (2009)
  Eq. 2.40), force limit ``F_sat`` per magnet, coils ``L i' = v - R i`` (or ``L(g) = L0 g0 /
  g`` with its motional EMF), voltage amplifier ``v = clip(K_a (i_ref - i) + R i_ref, +-V)``,
  ``power < 0.5``: ``v = 0``; ``amode = 0``: the linear plant's law ``f = k_i i_cmd + k_x s``
  while powered and ``f = 0`` once the power is lost (no coils: the force is cut at once; the
  current outputs are the applied currents of the tick before);
* backup bearing: the contact laws of ``nl_rotor`` (linear Kelvin-Voigt, Hertz / Hunt &
  Crossley), Coulomb friction ``-mu N tanh(v_rel / v_eps)``, ``v_rel = v_t + Omega R -
  omega_r (R + c_b)``, race inertia and its own drag; static unbalance ``U Omega^2`` at the
  spin angle plus the plane's phase;
* spin: held at the true speed (a drive), or free, ``Omega' = sum(mu N R) / I_p``.

States ``x``: ``eta (nm)``, ``eta' (nm)``, coil deviations (4 per plane: per axis ``c+``,
``c-``), spin angle, spin speed, race speeds (1 per plane), energies (friction and contact
damping per plane); ``aux`` (bookkeeping, not linear states): contact force, penetration,
friction power per plane, the running error estimate.

Inputs ``[i_cmd (A x, A y, B x, B y, ...) [A], power [-]]``; outputs (:func:`output_names`):
plane ``x, y`` [m], sensor ``x, y`` [m] (the plant's outputs, ``Phi`` rows at the sensor
nodes), control currents [A], contact force [N], penetration [m], friction power [W], race
speed [Hz] per plane, spin [Hz], dissipated energy [J] per plane, ``err_m``.

Certification and the python-control twin (:func:`linear_model`) take the linearized block
(``active = 0``): ``k_i i + k_x s`` (with the coils' current loop for ``amode = 1``), no
contact, gravity, unbalance or power loss, the spin at the frozen speed: with ``amode = 0``
exactly the ROSS plant's state space (``K_m - sum T_p^T k_x T_p`` is its ``Phi^T (K + K_amb)
Phi``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import control
import numpy as np

from ...errors import ConfigError
from ..signals import SIG_SPEED
from ._base import Block, BlockSpec, Layout, Piece, listify

__all__ = ["BLOCK", "SCALARS", "PLANE_PARAMS", "add", "linear_model", "output_names",
           "output_units", "output_spans", "state_size"]

#: scalar parameters (SI), in storage order (shared by every plane)
SCALARS = ("g_m_s2", "ip_kg_m2", "coil_l_h", "coil_r_ohm", "amp_ka_v_a", "amp_v_max",
           "inductance_gap", "clearance_m", "k_c", "d_c", "law", "mu", "v_eps_m_s",
           "r_rotor_m", "j_race_kg_m2", "race_visc_n_m_s", "race_coulomb_n_m", "w_eps_rad_s",
           "spin_free", "amode")
(S_G, S_IP, S_L, S_R, S_KA, S_V, S_LG, S_CB, S_KC, S_DC, S_LAW, S_MU, S_VE, S_RR, S_JR,
 S_CV, S_TC, S_WE, S_SF, S_AM) = range(20)
NS = 20
#: per-plane parameters (one value per plane each), stored after the scalars
PLANE_PARAMS = ("k_mag_n_m2_a2", "gap_m", "bias_a", "f_sat_n", "k_i_n_per_a",
                "k_x_n_per_m", "unbalance_kg_m", "unbalance_phase_rad")
A_K, A_G0, A_I0, A_FS, A_KI, A_KX, A_U, A_PH = range(8)
NA = 8
_TWO_PI = 2.0 * math.pi

LAYOUT = Layout(ints=("active", "nsub", "check", "locate", "nm", "npl", "okq", "ocq", "ogq",
                      "otp", "ots", "ofg"),
                floats=("prm",), states=("x", "aux"))
(_ACT, _NSUB, _CHK, _LOC, _NM, _NPL, _OKQ, _OCQ, _OGQ, _OTP, _OTS, _OFG) = (
    LAYOUT.at(k) for k in ("active", "nsub", "check", "locate", "nm", "npl", "okq", "ocq",
                           "ogq", "otp", "ots", "ofg"))
_PRM, _SXX, _SAX = LAYOUT.at("prm"), LAYOUT.at("x"), LAYOUT.at("aux")


def state_size(nm: int, npl: int) -> int:
    """Length of the integrated state ``x`` (see the module docstring)."""
    return 2 * nm + 7 * npl + 2


def output_spans(npl: int) -> dict[str, tuple[int, int]]:
    """Output groups -> ``(first, last + 1)`` channel (planes in order A, B, ...)."""
    widths = (("plane_displacement", 2 * npl), ("sensor", 2 * npl), ("coil_current", 2 * npl),
              ("contact_force", npl), ("penetration", npl), ("friction_power", npl),
              ("race_speed", npl), ("spin_speed", 1), ("dissipated_energy", npl),
              ("integration_error", 1))
    out, pos = {}, 0
    for name, w in widths:
        out[name] = (pos, pos + w)
        pos += w
    return out


def output_names(labels: Sequence[str]) -> list[str]:
    """Output channel names for planes ``labels``."""
    pl = [str(v) for v in labels]
    xy = [f"{a}_{p}" for p in pl for a in "xy"]
    return (xy + [f"s{n}" for n in xy] + [f"i_{a}{p}" for p in pl for a in "xy"]
            + [f"contact_{p}_n" for p in pl] + [f"penetration_{p}_m" for p in pl]
            + [f"friction_{p}_w" for p in pl] + [f"race_{p}_hz" for p in pl] + ["spin_hz"]
            + [f"dissipated_{p}_j" for p in pl] + ["err_m"])


def output_units(npl: int) -> list[str]:
    """SI units of the outputs."""
    return (["m"] * 4 * npl + ["A"] * 2 * npl + ["N"] * npl + ["m"] * npl + ["W"] * npl
            + ["Hz"] * npl + ["Hz"] + ["J"] * npl + ["m"])


def _matrix(name: str, key: str, v, shape: tuple[int, int]) -> np.ndarray:
    a = np.asarray(v, float)
    if a.shape != shape or not np.all(np.isfinite(a)):
        raise ConfigError(f"flex_rotor {name}.{key}", list(np.shape(a)),
                          f"a finite array of shape {shape}")
    return a


def _check(name: str, p: Mapping) -> tuple[np.ndarray, int, int, dict]:
    """The packed parameter vector, modes, planes and offsets of a parameter mapping."""
    need = set(SCALARS) | set(PLANE_PARAMS) | {"k_modal", "c_modal", "g_modal", "t_plane",
                                                "t_sensor", "f_gravity"}
    missing = sorted(need - set(p))
    if missing:
        raise ConfigError(f"flex_rotor {name}.params", missing, f"every one of {sorted(need)}")
    fg = np.asarray(p["f_gravity"], float).ravel()
    nm = fg.size
    tp = np.asarray(p["t_plane"], float)
    if nm < 1 or tp.ndim != 2 or tp.shape[1] != nm or tp.shape[0] % 2 or tp.shape[0] < 2:
        raise ConfigError(f"flex_rotor {name}.t_plane", list(np.shape(tp)),
                          f"(2 x planes, {nm} modes): the x and y rows of each plane")
    npl = tp.shape[0] // 2
    mats = [_matrix(name, k, p[k], (nm, nm)) for k in ("k_modal", "c_modal", "g_modal")]
    tp = _matrix(name, "t_plane", tp, (2 * npl, nm))
    ts = _matrix(name, "t_sensor", p["t_sensor"], (2 * npl, nm))
    sc = np.array([float(p[k]) for k in SCALARS])
    for k, x in zip(SCALARS, sc, strict=True):
        if not math.isfinite(x):
            raise ConfigError(f"flex_rotor {name}.{k}", x, "a finite number")
    for k in ("ip_kg_m2", "coil_l_h", "amp_v_max", "clearance_m", "v_eps_m_s", "r_rotor_m",
              "w_eps_rad_s"):
        if not p[k] > 0:
            raise ConfigError(f"flex_rotor {name}.{k}", p[k], "> 0")
    for k in ("g_m_s2", "coil_r_ohm", "amp_ka_v_a", "k_c", "d_c", "mu", "j_race_kg_m2",
              "race_visc_n_m_s", "race_coulomb_n_m"):
        if p[k] < 0:
            raise ConfigError(f"flex_rotor {name}.{k}", p[k], ">= 0")
    for k in ("law", "spin_free", "inductance_gap", "amode"):
        if p[k] not in (0, 1):
            raise ConfigError(f"flex_rotor {name}.{k}", p[k], "0 or 1")
    per = []
    for k in PLANE_PARAMS:
        v = np.asarray(p[k], float).ravel()
        if v.size != npl or not np.all(np.isfinite(v)):
            raise ConfigError(f"flex_rotor {name}.{k}", v.tolist(), f"{npl} finite values, "
                              "one per plane")
        per.append(v)
    if np.any(per[A_G0] <= 0) or np.any(per[A_K] < 0) or np.any(per[A_U] < 0):
        raise ConfigError(f"flex_rotor {name}.gap_m/k_mag_n_m2_a2/unbalance_kg_m",
                          (per[A_G0].tolist(), per[A_K].tolist(), per[A_U].tolist()),
                          "gaps > 0, force constants and unbalances >= 0")
    if np.any(p["clearance_m"] >= per[A_G0]):
        raise ConfigError(f"flex_rotor {name}.clearance_m", p["clearance_m"],
                          f"a backup clearance smaller than the magnetic gaps "
                          f"{per[A_G0].tolist()} m")
    off = {"okq": NS + NA * npl}
    off["ocq"] = off["okq"] + nm * nm
    off["ogq"] = off["ocq"] + nm * nm
    off["otp"] = off["ogq"] + nm * nm
    off["ots"] = off["otp"] + 2 * npl * nm
    off["ofg"] = off["ots"] + 2 * npl * nm
    prm = np.concatenate([sc] + per + [m.ravel() for m in mats] + [tp.ravel(), ts.ravel(), fg])
    return prm, nm, npl, off


def add(b, name: str, params: Mapping, u: str | Sequence[str], y: str, substeps: int = 10,
        error_check: bool = True, initial: Mapping | None = None,
        locate_contact: bool = True) -> None:
    """Flexible modal rotor on AMBs and backup bearings, RK4 between ticks.

    Parameters
    ----------
    name : str
        Block name.
    params : mapping
        Every key of :data:`SCALARS` and :data:`PLANE_PARAMS` (one value per plane), and the
        modal model: ``k_modal``, ``c_modal``, ``g_modal`` (nm x nm: stiffness [1/s^2],
        damping [1/s], gyroscopic matrix per unit spin [-], mass-normalized), ``t_plane``,
        ``t_sensor`` (2 planes x nm: the mode shapes at each plane's and sensor's node in x,
        y [m per modal unit]), ``f_gravity`` (nm: ``Phi^T M r_y`` [kg per modal unit]).
        ``plants.flex_drop.FlexDropRotor.params()`` makes them from a ROSS plant.
    u : str or list of str
        Input references: 2 current commands per plane [A] (A x, A y, B x, ...), then power.
    y : str
        Output signal (:func:`output_names`).
    substeps : int
        RK4 substeps per tick (>= 1; even with ``error_check``).
    error_check : bool
        Integrate every tick also with ``substeps / 2`` (the Richardson estimate ``err_m``).
    initial : mapping, optional
        ``eta`` (nm modal displacements), ``eta_dot`` (nm modal velocities) and
        ``spin0_hz`` (default 0).
    locate_contact : bool
        Contact onsets and ends as located events (as :mod:`nl_rotor`).
    """
    prm, nm, npl, off = _check(name, params)
    n = int(substeps)
    if n != substeps or n < 1 or (error_check and n % 2):
        raise ConfigError(f"flex_rotor {name}.substeps", substeps,
                          "a whole number >= 1 (even with error_check)")
    init = dict(initial or {})
    bad = set(init) - {"eta", "eta_dot", "spin0_hz"}
    if bad:
        raise ConfigError(f"flex_rotor {name}.initial", sorted(bad),
                          "keys eta, eta_dot, spin0_hz")
    x0 = np.zeros(state_size(nm, npl))
    for key, at in (("eta", 0), ("eta_dot", nm)):
        if key in init:
            v = np.asarray(init[key], float).ravel()
            if v.size != nm or not np.all(np.isfinite(v)):
                raise ConfigError(f"flex_rotor {name}.initial.{key}", v.tolist(),
                                  f"{nm} finite values")
            x0[at:at + nm] = v
    x0[2 * nm + 4 * npl + 1] = _TWO_PI * float(init.get("spin0_hz", 0.0))
    b._add(BlockSpec(BLOCK.kind, name, listify(u), y,
                     {"prm": prm, "nm": nm, "npl": npl, "off": off, "nsub": n,
                      "check": bool(error_check), "locate": bool(locate_contact), "x0": x0}))


def output(sig, state, par, ipar, in_idx, out_idx, i0, ni, o0, no, p0, q0, s0, scratch,
           shared, info, dt):
    nm = ipar[q0 + _NM]
    npl = ipar[q0 + _NPL]
    pp = p0 + ipar[q0 + _PRM]
    sx = s0 + ipar[q0 + _SXX]
    sa = s0 + ipar[q0 + _SAX]
    otp = pp + ipar[q0 + _OTP]
    xc0 = 2 * nm
    xrace = xc0 + 4 * npl + 2
    xen = xrace + npl
    for r in range(4 * npl):  # plane rows, then sensor rows (stored after them)
        acc = 0.0
        for k in range(nm):
            acc += par[otp + r * nm + k] * state[sx + k]
        sig[out_idx[o0 + r]] = acc
    for ax in range(2 * npl):
        sig[out_idx[o0 + 4 * npl + ax]] = 0.5 * (state[sx + xc0 + 2 * ax] -
                                                 state[sx + xc0 + 2 * ax + 1])
    for j in range(3 * npl):
        sig[out_idx[o0 + 6 * npl + j]] = state[sa + j]
    for pl in range(npl):
        sig[out_idx[o0 + 9 * npl + pl]] = state[sx + xrace + pl] / _TWO_PI
        sig[out_idx[o0 + 10 * npl + 1 + pl]] = state[sx + xen + 2 * pl] + \
            state[sx + xen + 2 * pl + 1]
    sig[out_idx[o0 + 10 * npl]] = state[sx + xrace - 1] / _TWO_PI
    sig[out_idx[o0 + 11 * npl + 1]] = state[sa + 3 * npl]
    return 0


def update(sig, state, par, ipar, in_idx, out_idx, i0, ni, o0, no, p0, q0, s0, scratch,
           shared, info, dt):
    act = ipar[q0 + _ACT]
    nsub = ipar[q0 + _NSUB]
    nm = ipar[q0 + _NM]
    npl = ipar[q0 + _NPL]
    pp = p0 + ipar[q0 + _PRM]
    sx = s0 + ipar[q0 + _SXX]
    sa = s0 + ipar[q0 + _SAX]
    okq = pp + ipar[q0 + _OKQ]
    ocq = pp + ipar[q0 + _OCQ]
    ogq = pp + ipar[q0 + _OGQ]
    otp = pp + ipar[q0 + _OTP]
    ofg = pp + ipar[q0 + _OFG]
    pa = pp + NS  # per-plane parameters: pa + A_* * npl + plane
    nx = 2 * nm + 7 * npl + 2
    xc0 = 2 * nm             # coil deviations
    xphi = xc0 + 4 * npl     # spin angle, then spin speed
    xom = xphi + 1
    xrace = xphi + 2
    xen = xrace + npl
    nin = 2 * npl + 1
    sx0 = nin                # scratch: inputs, then X0, XS, KA, KD, XF, XT, F, AUX, MD
    sxs = sx0 + nx
    ska = sxs + nx
    skd = ska + nx
    sxf = skd + nx
    sxt = sxf + nx
    sfo = sxt + nx
    sau = sfo + 2 * npl
    smd = sau + 3 * npl
    for j in range(nin):
        scratch[j] = sig[in_idx[i0 + j]]
    powered = act == 0 or scratch[2 * npl] >= 0.5
    free = act == 1 and par[pp + S_SF] > 0.5
    if not free:
        state[sx + xom] = _TWO_PI * sig[SIG_SPEED]
    npass = 2 if (act == 1 and ipar[q0 + _CHK] == 1) else 1
    loc = ipar[q0 + _LOC] if act == 1 else 0
    amode = par[pp + S_AM]
    ipol = par[pp + S_IP]
    coil_l = par[pp + S_L]
    coil_r = par[pp + S_R]
    ka = par[pp + S_KA]
    vmax = par[pp + S_V]
    lgap = par[pp + S_LG]
    cb = par[pp + S_CB]
    kc = par[pp + S_KC]
    dc = par[pp + S_DC]
    law = par[pp + S_LAW]
    mu = par[pp + S_MU]
    veps = par[pp + S_VE]
    rr = par[pp + S_RR]
    jr = par[pp + S_JR]
    grav = par[pp + S_G] if act == 1 else 0.0
    for ps in range(npass):
        ns = nsub if ps == 0 else nsub // 2
        h = dt / ns
        for j in range(nx):
            scratch[sx0 + j] = state[sx + j]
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
        while True:
            if fresh and loc == 1:
                for pl in range(npl):
                    xa = 0.0
                    ya = 0.0
                    for k in range(nm):
                        xa += par[otp + 2 * pl * nm + k] * scratch[sx0 + k]
                        ya += par[otp + (2 * pl + 1) * nm + k] * scratch[sx0 + k]
                    scratch[smd + pl] = 1.0 if xa * xa + ya * ya > cb * cb else 0.0
                fresh = False
            last = nsd == ns  # the extra pass: the contact quantities at the end state
            for j in range(nx):
                scratch[ska + j] = 0.0
            for stg in range(4):
                if stg == 0:
                    for j in range(nx):
                        scratch[sxs + j] = scratch[sx0 + j]
                else:
                    cst = 0.5 * hh if stg < 3 else hh
                    for j in range(nx):
                        scratch[sxs + j] = scratch[sx0 + j] + cst * scratch[skd + j]
                # ---- derivative of scratch[sxs:] into scratch[skd:] -----------------------
                om = scratch[sxs + xom]
                phi = scratch[sxs + xphi]
                trot = 0.0
                for pl in range(npl):
                    rx = otp + 2 * pl * nm
                    ry = rx + nm
                    xp = 0.0
                    yp = 0.0
                    vxp = 0.0
                    vyp = 0.0
                    for k in range(nm):
                        xp += par[rx + k] * scratch[sxs + k]
                        yp += par[ry + k] * scratch[sxs + k]
                        vxp += par[rx + k] * scratch[sxs + nm + k]
                        vyp += par[ry + k] * scratch[sxs + nm + k]
                    kmag = par[pa + A_K * npl + pl]
                    g0 = par[pa + A_G0 * npl + pl]
                    ib = par[pa + A_I0 * npl + pl]
                    fsat = par[pa + A_FS * npl + pl]
                    kil = par[pa + A_KI * npl + pl]
                    kxl = par[pa + A_KX * npl + pl]
                    fxp = 0.0
                    fyp = 0.0
                    for ax in range(2):
                        s = xp if ax == 0 else yp
                        kk = sxs + xc0 + 4 * pl + 2 * ax
                        cp = scratch[kk]
                        cm = scratch[kk + 1]
                        icmd = scratch[2 * pl + ax]
                        if amode < 0.5:
                            # the linear plant's law f = k_i i + k_x s, cut by a power loss
                            f = kil * icmd + kxl * s if powered else 0.0
                            dcp = 0.0
                            dcm = 0.0
                        elif act == 1:
                            # Schweitzer & Maslen (2009) Eq. 2.40, a differential pair
                            ipl = ib + cp
                            imi = ib + cm
                            gp = max(g0 - s, 0.05 * g0)
                            gm = max(g0 + s, 0.05 * g0)
                            fpl = kmag * ipl * ipl / (gp * gp)
                            fmi = kmag * imi * imi / (gm * gm)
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
                                # L(g) = L0 g0 / g: L i' = v - R i -+ i L s'/g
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
                            dcp = (ka + coil_r) * (icmd - cp) / coil_l
                            dcm = (ka + coil_r) * (-icmd - cm) / coil_l
                            if lgap > 0.5:  # the motional EMF linearized: -+ i0 s' / g0
                                sd = vxp if ax == 0 else vyp
                                dcp = dcp - ib / g0 * sd
                                dcm = dcm + ib / g0 * sd
                        scratch[kk + skd - sxs] = dcp
                        scratch[kk + skd - sxs + 1] = dcm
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
                        ub = par[pa + A_U * npl + pl]
                        if ub > 0.0:
                            ang = phi + par[pa + A_PH * npl + pl]
                            fxp += ub * om * om * math.cos(ang)
                            fyp += ub * om * om * math.sin(ang)
                        r2 = xp * xp + yp * yp
                        wr = scratch[sxs + xrace + pl]
                        if loc == 1 and not last:
                            inc = scratch[smd + pl] > 0.5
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
                            dwr = (dwr - par[pp + S_CV] * wr - par[pp + S_TC] *
                                   math.tanh(wr / par[pp + S_WE])) / jr
                        else:
                            dwr = 0.0
                    scratch[skd + xrace + pl] = dwr
                    scratch[skd + xen + 2 * pl] = pfr
                    scratch[skd + xen + 2 * pl + 1] = pdm
                    if last and ps == 0:
                        scratch[sau + pl] = nrm
                        scratch[sau + npl + pl] = pen
                        scratch[sau + 2 * npl + pl] = pfr
                    scratch[sfo + 2 * pl] = fxp
                    scratch[sfo + 2 * pl + 1] = fyp
                # modal accelerations: eta'' = -K eta - (C + Om G) eta' + T^T f - g f_g
                for k in range(nm):
                    scratch[skd + k] = scratch[sxs + nm + k]
                    acc = -grav * par[ofg + k]
                    for r in range(2 * npl):
                        acc += par[otp + r * nm + k] * scratch[sfo + r]
                    for j in range(nm):
                        acc -= par[okq + k * nm + j] * scratch[sxs + j]
                        acc -= (par[ocq + k * nm + j] + om * par[ogq + k * nm + j]) * \
                            scratch[sxs + nm + j]
                    scratch[skd + nm + k] = acc
                scratch[skd + xphi] = om
                scratch[skd + xom] = trot / ipol if free else 0.0
                # ---- end of the derivative ------------------------------------------------
                if last:
                    break
                wst = 1.0 if (stg == 0 or stg == 3) else 2.0
                for j in range(nx):
                    scratch[ska + j] += wst * scratch[skd + j]
            if last:
                break
            for j in range(nx):
                scratch[sxt + j] = scratch[sx0 + j] + hh / 6.0 * scratch[ska + j]
            redo = False
            if loc == 1 and refine > 0:
                # locating a crossing of plane wp: regula falsi on r^2 - c_b^2 over the part
                xb = 0.0
                yb = 0.0
                for k in range(nm):
                    xb += par[otp + 2 * wp * nm + k] * scratch[sxt + k]
                    yb += par[otp + (2 * wp + 1) * nm + k] * scratch[sxt + k]
                gt = xb * xb + yb * yb - cb * cb
                if (gt > 0.0) == (gta > 0.0):
                    ta = th
                    gta = gt
                else:
                    tb = th
                    gtb = gt
                refine -= 1
                if refine > 0 and gta != gtb:
                    th = ta + (tb - ta) * gta / (gta - gtb)
                    hh = th * rest
                    redo = True
                else:
                    refine = -1  # accept this partial step: the crossing
            elif loc == 1 and nsplit < 4:
                # a plane whose end state is across the clearance from its held mode: the
                # step is redone up to the crossing (first guess: linear interpolation)
                th = 1.0
                for pl in range(npl):
                    xa = 0.0
                    ya = 0.0
                    xb = 0.0
                    yb = 0.0
                    for k in range(nm):
                        xa += par[otp + 2 * pl * nm + k] * scratch[sx0 + k]
                        ya += par[otp + (2 * pl + 1) * nm + k] * scratch[sx0 + k]
                        xb += par[otp + 2 * pl * nm + k] * scratch[sxt + k]
                        yb += par[otp + (2 * pl + 1) * nm + k] * scratch[sxt + k]
                    ga = xa * xa + ya * ya - cb * cb
                    gb = xb * xb + yb * yb - cb * cb
                    if (gb > 0.0) != (scratch[smd + pl] > 0.5) and ga != gb:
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
                    refine = 2
                    hh = th * rest
                    redo = True
            if not redo:
                for j in range(nx):
                    scratch[sx0 + j] = scratch[sxt + j]
                if refine == -1:
                    refine = 0
                    scratch[smd + wp] = 1.0 - scratch[smd + wp]
                    rest = rest - hh
                    hh = rest
                else:
                    nsd += 1
                    hh = h
                    rest = h
                    nsplit = 0
                    fresh = True
        if ps == 0:
            for j in range(nx):
                scratch[sxf + j] = scratch[sx0 + j]
    err = state[sa + 3 * npl]
    if npass == 2:
        # Richardson: the local error of RK4 with h is about |x_h - x_2h| / 15
        for r in range(2 * npl):
            ex = 0.0
            for k in range(nm):
                ex += par[otp + r * nm + k] * (scratch[sxf + k] - scratch[sx0 + k])
            err = max(err, abs(ex) / 15.0)
    for j in range(nx):
        state[sx + j] = scratch[sxf + j]
    if amode < 0.5:
        # no coils: the current outputs echo the currents applied over this tick
        for ax in range(2 * npl):
            icmd = scratch[ax] if powered else 0.0
            state[sx + xc0 + 2 * ax] = icmd
            state[sx + xc0 + 2 * ax + 1] = -icmd
    for j in range(3 * npl):
        state[sa + j] = scratch[sau + j]
    state[sa + 3 * npl] = err
    if act == 0:
        for j in range(xphi, nx):
            state[sx + j] = 0.0
        for j in range(3 * npl + 1):
            state[sa + j] = 0.0
    return 0


def linear_model(data: Mapping, speed_hz: float = 0.0) -> control.StateSpace:
    """The linearized block, continuous, as python-control (the twin's plant).

    ``amode = 1``: states ``[eta, eta', coils (4 per plane)]``; ``amode = 0``: ``[eta,
    eta']`` (the coil-echo states are added after sampling by the twin). Inputs ``[i_cmd,
    power]``, outputs those of :func:`output_names` (plane, sensor and current rows
    nonzero). Built with numpy from the module docstring's equations, not from the kernel.
    """
    prm, nm, npl = np.asarray(data["prm"], float), int(data["nm"]), int(data["npl"])
    off = data["off"]
    kq = prm[off["okq"]:off["ocq"]].reshape(nm, nm)
    cq = prm[off["ocq"]:off["ogq"]].reshape(nm, nm)
    gq = prm[off["ogq"]:off["otp"]].reshape(nm, nm)
    tp = prm[off["otp"]:off["ots"]].reshape(2 * npl, nm)
    ts = prm[off["ots"]:off["ofg"]].reshape(2 * npl, nm)
    per = prm[NS:NS + NA * npl].reshape(NA, npl)
    kx = np.repeat(per[A_KX], 2)
    ki = np.repeat(per[A_KI], 2)
    om = 2 * np.pi * float(speed_hz)
    coils = prm[S_AM] > 0.5
    nc = 4 * npl if coils else 0
    n = 2 * nm + nc
    a = np.zeros((n, n))
    a[:nm, nm:2 * nm] = np.eye(nm)
    a[nm:2 * nm, :nm] = -kq + tp.T @ (kx[:, None] * tp)
    a[nm:2 * nm, nm:2 * nm] = -(cq + om * gq)
    b = np.zeros((n, 2 * npl + 1))
    nout = 11 * npl + 2
    c = np.zeros((nout, n))
    c[:2 * npl, :nm] = tp
    c[2 * npl:4 * npl, :nm] = ts
    if coils:
        a_c = (prm[S_KA] + prm[S_R]) / prm[S_L]
        sel = np.zeros((2 * npl, 4 * npl))
        for ax in range(2 * npl):
            sel[ax, 2 * ax], sel[ax, 2 * ax + 1] = 0.5, -0.5
            b[2 * nm + 2 * ax, ax], b[2 * nm + 2 * ax + 1, ax] = a_c, -a_c
        a[nm:2 * nm, 2 * nm:] = tp.T @ (ki[:, None] * sel)
        a[2 * nm:, 2 * nm:] = -a_c * np.eye(4 * npl)
        if prm[S_LG] > 0.5:  # the motional EMF of L(g): c+' -= i0 s'/g0, c-' += ...
            i0g = np.repeat(per[A_I0] / per[A_G0], 2)
            for ax in range(2 * npl):
                a[2 * nm + 2 * ax, nm:2 * nm] = -i0g[ax] * tp[ax]
                a[2 * nm + 2 * ax + 1, nm:2 * nm] = i0g[ax] * tp[ax]
        c[4 * npl:6 * npl, 2 * nm:] = sel
    else:
        b[nm:2 * nm, :2 * npl] = tp.T * ki[None, :]
    return control.ss(a, b, c, np.zeros((nout, 2 * npl + 1)))


class _FlexRotor(Block):
    kind = "flex_rotor"
    linear = False
    linear_note = ("linearized about the centred rotor (forces k_i i + k_x s at the bearing "
                   "nodes, linear coils; no saturation, voltage limit, contact, friction, "
                   "gravity, unbalance or power loss): the certificate covers the linearized "
                   "loop only")
    layout = LAYOUT
    switch_field = "active"
    counter_fields = ("aux",)
    add = staticmethod(add)
    output = staticmethod(output)
    update = staticmethod(update)

    def out_width(self, spec, in_width):
        return 11 * spec.data["npl"] + 2

    def check_inputs(self, spec, in_widths, out_width):
        self._need(spec, in_widths, 2 * spec.data["npl"] + 1)

    def scratch_size(self, piece):
        f = self.layout.unpack(piece)
        nm, npl = f["nm"], f["npl"]
        return 2 * npl + 1 + 6 * state_size(nm, npl) + 6 * npl + 2

    def lower(self, spec, in_idx, out_idx, dt):
        d = spec.data
        par, ipar, st0 = LAYOUT.pack(active=1, nsub=d["nsub"], check=int(d["check"]),
                                     locate=int(d["locate"]), nm=d["nm"], npl=d["npl"],
                                     prm=d["prm"], x=d["x0"], aux=np.zeros(3 * d["npl"] + 1),
                                     **d["off"])
        yield Piece(self.kind, False, in_idx, out_idx, par, ipar, st0)

    def statespace(self, spec, ctx):
        d = spec.data
        sd = control.sample_system(linear_model(d, ctx.speed_hz), ctx.dt, method="zoh")
        if d["prm"][S_AM] > 0.5:
            return sd
        # amode 0: the current outputs echo the applied currents of the tick before
        npl, n = d["npl"], sd.A.shape[0]
        w = 2 * npl
        a = np.block([[sd.A, np.zeros((n, w))], [np.zeros((w, n + w))]])
        b = np.vstack([sd.B, np.hstack([np.eye(w), np.zeros((w, 1))])])
        c = np.hstack([sd.C, np.zeros((sd.C.shape[0], w))])
        c[4 * npl:6 * npl, n:] = np.eye(w)
        return control.ss(a, b, c, sd.D, ctx.dt)

    def emit_c(self, piece, cw):
        if not cw.whole_loop:
            raise cw.refuse("a controller block (the rotor is simulated, not emitted)")
        from ..flex_rotor_c import emit

        consts = {k: v for k, v in globals().items() if k.startswith(("S_", "A_"))
                  and isinstance(v, int)}
        emit(piece, cw, LAYOUT, NS, consts, _TWO_PI)


BLOCK = _FlexRotor()

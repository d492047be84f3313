"""The C99 of the ``nl_rotor`` block (whole-loop programs only: the rotor is simulated).

The same operations in the same order as :func:`amblab.sim.blocks.nl_rotor.update` and
``output`` (kept outside ``sim/blocks/`` so that editing it does not recompile the kernel).
"""

from __future__ import annotations

__all__ = ["emit"]

_BODY = r"""
const amb_real *P = {tab};
const amb_real *RK = {rktab};
amb_real X0[{nx}], XS[{nx}], KA[{nx}], KD[{nx}], XF[{nx}], XT[{nx}], AUX[6], U[5], MD[2];
amb_real KS[7 * {nx}], XE[{nx}];
const int act = {act};
const int nsub = {nsub};
const int adp = {adp};
int j, ps, stg, pl, ax, last, npass, ns, powered, freesp, nsd, redo, loc, fresh, nsplit;
int refine, wp, nstg, pick, land, atmin, rejected, side;
amb_real h, hh, rest, ta, tb, gta, gtb, th;
amb_real hmin, hprop, nfev, nforce, ea0, ea1, ea2, ea3, errn, tdone;
amb_real m, it, ipol, kmag, g0, ib, fsat, coil_l, coil_r, ka, vmax, cb, kc, dc;
amb_real law, mu, veps, rr, jr, kil, kxl, grav, err, lgap, tau;
{inputs}
powered = act == 0 || U[4] >= 0.5;
freesp = act == 1 && P[{P_SF}] > 0.5;
if (!freesp) {xom} = {twopi} * spd;
npass = (act == 1 && {chk} == 1) ? 2 : 1;
loc = act == 1 ? {loc} : 0;
if (adp == 1) npass = 1;
nstg = adp == 1 ? 7 : 4;
hmin = {dt} / {maxsub};
hprop = {xh} > 0.0 ? {xh} : {dt};
nfev = {xnf};
nforce = {xfo};
ea0 = 0.0;
ea1 = 0.0;
ea2 = 0.0;
ea3 = 0.0;
errn = 0.0;
m = P[{P_M}]; it = P[{P_IT}]; ipol = P[{P_IP}]; kmag = P[{P_K}]; g0 = P[{P_G0}];
ib = P[{P_I0}]; fsat = P[{P_FS}]; coil_l = P[{P_L}]; coil_r = P[{P_R}]; ka = P[{P_KA}];
vmax = P[{P_V}]; cb = P[{P_CB}]; kc = P[{P_KC}]; dc = P[{P_DC}]; law = P[{P_LAW}];
mu = P[{P_MU}]; veps = P[{P_VE}]; rr = P[{P_RR}]; jr = P[{P_JR}]; kil = P[{P_KI}];
kxl = P[{P_KX}];
grav = act == 1 ? P[{P_G}] : 0.0;
lgap = P[{P_LG}];
tau = P[{P_ED}];
for (j = 0; j < 6; j++) AUX[j] = 0.0;
for (ps = 0; ps < npass; ps++) {{
    ns = adp == 1 ? 1 : (ps == 0 ? nsub : nsub / 2);
    h = {dt} / ns;
    {load}
    nsd = 0;
    hh = h;
    rest = h;
    fresh = 1;
    nsplit = 0;
    refine = 0;
    wp = 0;
    ta = 0.0;
    tb = 1.0;
    gta = 0.0;
    gtb = 0.0;
    th = 1.0;
    tdone = 0.0;
    pick = adp == 1;
    land = 0;
    atmin = 0;
    rejected = 0;
    side = 0;
    for (;;) {{
        if (fresh && loc == 1) {{
            for (pl = 0; pl < 2; pl++) {{
                amb_real z = P[{P_ZA} + pl];
                amb_real xa = X0[0] + z * X0[2], ya = X0[1] + z * X0[3];
                MD[pl] = xa * xa + ya * ya > cb * cb ? 1.0 : 0.0;
            }}
            fresh = 0;
        }}
        if (pick) {{
            amb_real rem = {dt} - tdone;
            amb_real hq = fmax(hprop, hmin);
            amb_real nq;
            atmin = hq <= hmin;
            nq = ceil(rem / hq);
            if (nq <= 1.0) {{
                hh = rem;
                land = 1;
            }} else {{
                hh = rem / nq;
                land = 0;
            }}
            pick = 0;
        }}
        last = nsd == ns;
        for (j = 0; j < {nx}; j++) KA[j] = 0.0;
        for (stg = 0; stg < nstg; stg++) {{
            amb_real om, phi, fxc, fyc, mb, mg, trot;
            if (stg == 0) {{
                for (j = 0; j < {nx}; j++) XS[j] = X0[j];
            }} else if (adp == 1) {{
                int i;
                for (j = 0; j < {nx}; j++) {{
                    amb_real acc = 0.0;
                    for (i = 0; i < stg; i++) acc += RK[{rka} + 7 * stg + i] * KS[i * {nx} + j];
                    XS[j] = X0[j] + hh * acc;
                }}
            }} else {{
                amb_real cst = stg < 3 ? 0.5 * hh : hh;
                for (j = 0; j < {nx}; j++) XS[j] = X0[j] + cst * KD[j];
            }}
            nfev += 1.0;
            om = XS[{X_OM}];
            phi = XS[{X_PHI}];
            fxc = 0.0;
            fyc = -m * grav;
            mb = 0.0;
            mg = 0.0;
            trot = 0.0;
            for (pl = 0; pl < 2; pl++) {{
                amb_real z = P[{P_ZA} + pl];
                amb_real xp = XS[0] + z * XS[2];
                amb_real yp = XS[1] + z * XS[3];
                amb_real vxp = XS[4] + z * XS[6];
                amb_real vyp = XS[5] + z * XS[7];
                amb_real fxp = 0.0, fyp = 0.0, dwr = 0.0, pfr = 0.0, pdm = 0.0, nrm = 0.0;
                amb_real pen = 0.0;
                for (ax = 0; ax < 2; ax++) {{
                    amb_real s = ax == 0 ? xp : yp;
                    int kk = 8 + 4 * pl + 2 * ax;
                    amb_real cp = XS[kk], cm = XS[kk + 1], icmd = U[2 * pl + ax];
                    amb_real f, dcp, dcm;
                    int ke = {X_ED} + 4 * pl + 2 * ax;
                    if (act == 1) {{
                        amb_real ipl = ib + cp, imi = ib + cm;
                        amb_real gp = fmax(g0 - s, 0.05 * g0), gm = fmax(g0 + s, 0.05 * g0);
                        amb_real fpl = kmag * ipl * ipl / (gp * gp);
                        amb_real fmi = kmag * imi * imi / (gm * gm);
                        amb_real vpl, vmi;
                        if (tau > 0.0) {{
                            amb_real bq = ib / g0;
                            amb_real epl = bq + XS[ke], emi = bq + XS[ke + 1];
                            fpl = kmag * epl * epl;
                            fmi = kmag * emi * emi;
                            KD[ke] = (ipl / gp - epl) / tau;
                            KD[ke + 1] = (imi / gm - emi) / tau;
                        }} else {{
                            KD[ke] = 0.0;
                            KD[ke + 1] = 0.0;
                        }}
                        if (fsat > 0.0) {{
                            fpl = fmin(fpl, fsat);
                            fmi = fmin(fmi, fsat);
                        }}
                        f = fpl - fmi;
                        if (powered) {{
                            amb_real rpl = fmax(ib + icmd, 0.0), rmi = fmax(ib - icmd, 0.0);
                            vpl = fmin(fmax(ka * (rpl - ipl) + coil_r * rpl, -vmax), vmax);
                            vmi = fmin(fmax(ka * (rmi - imi) + coil_r * rmi, -vmax), vmax);
                        }} else {{
                            vpl = 0.0;
                            vmi = 0.0;
                        }}
                        if (lgap > 0.5) {{
                            amb_real sd = ax == 0 ? vxp : vyp;
                            amb_real lp = coil_l * g0 / gp, lm = coil_l * g0 / gm;
                            dcp = (vpl - coil_r * ipl - ipl * lp / gp * sd) / lp;
                            dcm = (vmi - coil_r * imi + imi * lm / gm * sd) / lm;
                        }} else {{
                            dcp = (vpl - coil_r * ipl) / coil_l;
                            dcm = (vmi - coil_r * imi) / coil_l;
                        }}
                    }} else {{
                        f = kil * 0.5 * (cp - cm) + kxl * s;
                        if (tau > 0.0) {{
                            amb_real sq = ib * s / (g0 * g0);
                            f = 0.5 * kil * g0 * (XS[ke] - XS[ke + 1]);
                            KD[ke] = (cp / g0 + sq - XS[ke]) / tau;
                            KD[ke + 1] = (cm / g0 - sq - XS[ke + 1]) / tau;
                        }} else {{
                            KD[ke] = 0.0;
                            KD[ke + 1] = 0.0;
                        }}
                        dcp = (ka + coil_r) * (icmd - cp) / coil_l;
                        dcm = (ka + coil_r) * (-icmd - cm) / coil_l;
                        if (lgap > 0.5) {{
                            amb_real sd = ax == 0 ? vxp : vyp;
                            dcp = dcp - ib / g0 * sd;
                            dcm = dcm + ib / g0 * sd;
                        }}
                    }}
                    KD[kk] = dcp;
                    KD[kk + 1] = dcm;
                    if (ax == 0) fxp += f; else fyp += f;
                }}
                if (act == 1) {{
                    amb_real ub = P[{P_UA} + pl], r2, wr;
                    if (ub > 0.0) {{
                        amb_real ang = phi + (pl == 1 ? P[{P_PB}] : P[{P_PA}]);
                        fxp += ub * om * om * cos(ang);
                        fyp += ub * om * om * sin(ang);
                    }}
                    r2 = xp * xp + yp * yp;
                    wr = XS[{X_RACE} + pl];
                    if ((loc == 1 && !last) ? MD[pl] > 0.5 : r2 > cb * cb) {{
                        amb_real r = sqrt(r2), nx_, ny_, dpen, vt, vrel, ff;
                        pen = r - cb;
                        nx_ = xp / r;
                        ny_ = yp / r;
                        dpen = vxp * nx_ + vyp * ny_;
                        vt = vyp * nx_ - vxp * ny_;
                        if (law == 0.0) {{
                            nrm = kc * pen + dc * dpen;
                            pdm = dc * dpen * dpen;
                        }} else {{
                            amb_real pq = fmax(pen, 0.0);
                            amb_real p15 = pq * sqrt(pq);
                            nrm = fmax(kc * p15 + dc * p15 * dpen, 0.0);
                            pdm = nrm > 0.0 ? dc * p15 * dpen * dpen : 0.0;
                        }}
                        vrel = vt + om * rr - wr * (rr + cb);
                        ff = -mu * nrm * tanh(vrel / veps);
                        pfr = -ff * vrel;
                        fxp += -nrm * nx_ - ff * ny_;
                        fyp += -nrm * ny_ + ff * nx_;
                        trot += ff * rr;
                        dwr = -ff * (rr + cb);
                    }}
                    if (jr > 0.0) {{
                        dwr = (dwr - P[{P_CV}] * wr - P[{P_TC}] * tanh(wr / P[{P_WE}])) / jr;
                    }} else {{
                        dwr = 0.0;
                    }}
                }}
                KD[{X_RACE} + pl] = dwr;
                KD[{X_EN} + 2 * pl] = pfr;
                KD[{X_EN} + 2 * pl + 1] = pdm;
                if (last && ps == 0) {{
                    AUX[pl] = nrm;
                    AUX[2 + pl] = pen;
                    AUX[4 + pl] = pfr;
                }}
                fxc += fxp;
                fyc += fyp;
                mb += z * fxp;
                mg += z * fyp;
            }}
            for (j = 0; j < 4; j++) KD[j] = XS[4 + j];
            KD[4] = fxc / m;
            KD[5] = fyc / m;
            KD[6] = (mb - ipol * om * XS[7]) / it;
            KD[7] = (mg + ipol * om * XS[6]) / it;
            KD[{X_PHI}] = om;
            KD[{X_OM}] = freesp ? trot / ipol : 0.0;
            if (last) break;
            if (adp == 1) {{
                for (j = 0; j < {nx}; j++) KS[stg * {nx} + j] = KD[j];
            }} else {{
                amb_real wst = (stg == 0 || stg == 3) ? 1.0 : 2.0;
                for (j = 0; j < {nx}; j++) KA[j] += wst * KD[j];
            }}
        }}
        if (last) break;
        if (adp == 1) {{
            int i;
            errn = 0.0;
            for (j = 0; j < {nx}; j++) {{
                amb_real acc = 0.0, acce = 0.0, xn, ej, sc;
                for (i = 0; i < 7; i++) {{
                    acc += RK[{rkb} + i] * KS[i * {nx} + j];
                    acce += RK[{rke} + i] * KS[i * {nx} + j];
                }}
                xn = X0[j] + hh * acc;
                XT[j] = xn;
                ej = hh * acce;
                XE[j] = ej;
                sc = RK[1] + RK[0] * fmax(fabs(X0[j]), fabs(xn));
                errn += (ej / sc) * (ej / sc);
            }}
            errn = sqrt(errn / {nx});
        }} else {{
            for (j = 0; j < {nx}; j++) XT[j] = X0[j] + hh / 6.0 * KA[j];
        }}
        redo = 0;
        if (adp == 1 && refine == 0) {{
            amb_real fq = errn > 0.0 ? 0.9 * pow(errn, -0.2) : 10.0;
            if (errn > 1.0 && !atmin) {{
                hprop = hh * fmax(fq, 0.2);
                pick = 1;
                redo = 1;
                rejected = 1;
            }} else {{
                if (errn > 1.0) nforce += 1.0;
                hprop = hh * fmin(fmax(fq, 0.2), rejected ? 1.0 : 10.0);
                rejected = 0;
                rest = hh;
            }}
        }}
        if (loc == 1 && refine > 0 && !redo) {{
            amb_real z = P[{P_ZA} + wp];
            amb_real xb = XT[0] + z * XT[2], yb = XT[1] + z * XT[3];
            amb_real gt = xb * xb + yb * yb - cb * cb;
            if ((gt > 0.0) == (gta > 0.0)) {{
                ta = th;
                gta = gt;
                if (adp == 1 && side == 1) gtb = 0.5 * gtb;
                side = 1;
            }} else {{
                tb = th;
                gtb = gt;
                if (adp == 1 && side == 2) gta = 0.5 * gta;
                side = 2;
            }}
            refine -= 1;
            if (adp == 1 && fabs(gt) <= 1e-12 * cb * cb) refine = 0;
            if (refine > 0 && gta != gtb) {{
                th = ta + (tb - ta) * gta / (gta - gtb);
                hh = th * rest;
                redo = 1;
            }} else {{
                refine = -1;
            }}
        }} else if (loc == 1 && nsplit < 4 && !redo) {{
            th = 1.0;
            for (pl = 0; pl < 2; pl++) {{
                amb_real z = P[{P_ZA} + pl];
                amb_real xa = X0[0] + z * X0[2], ya = X0[1] + z * X0[3];
                amb_real xb = XT[0] + z * XT[2], yb = XT[1] + z * XT[3];
                amb_real ga = xa * xa + ya * ya - cb * cb, gb = xb * xb + yb * yb - cb * cb;
                if ((gb > 0.0) != (MD[pl] > 0.5) && ga != gb) {{
                    amb_real tq = fmin(fmax(ga / (ga - gb), 1e-3), 1.0);
                    if (tq < th) {{
                        th = tq;
                        wp = pl;
                        gta = ga;
                        gtb = gb;
                    }}
                }}
            }}
            if (th < 0.999) {{
                nsplit += 1;
                ta = 0.0;
                tb = 1.0;
                refine = adp == 1 ? 16 : 2;
                side = 0;
                hh = th * rest;
                redo = 1;
            }}
        }}
        if (!redo) {{
            for (j = 0; j < {nx}; j++) X0[j] = XT[j];
            if (adp == 1) {{
                amb_real za = P[{P_ZA}], zb = P[{P_ZA} + 1];
                ea0 += fabs(XE[0] + za * XE[2]);
                ea1 += fabs(XE[1] + za * XE[3]);
                ea2 += fabs(XE[0] + zb * XE[2]);
                ea3 += fabs(XE[1] + zb * XE[3]);
                tdone += hh;
                pick = 1;
            }}
            if (refine == -1) {{
                refine = 0;
                MD[wp] = 1.0 - MD[wp];
                if (adp == 0) {{
                    rest = rest - hh;
                    hh = rest;
                }}
            }} else {{
                if (adp == 0 || land) nsd += 1;
                hh = h;
                rest = h;
                nsplit = 0;
                fresh = 1;
            }}
        }}
    }}
    if (ps == 0) {{
        for (j = 0; j < {nx}; j++) XF[j] = X0[j];
    }}
}}
err = {xerr};
if (npass == 2) {{
    for (pl = 0; pl < 2; pl++) {{
        amb_real z = P[{P_ZA} + pl];
        amb_real ex = (XF[0] - X0[0]) + z * (XF[2] - X0[2]);
        amb_real ey = (XF[1] - X0[1]) + z * (XF[3] - X0[3]);
        err = fmax(fmax(err, fabs(ex) / 15.0), fabs(ey) / 15.0);
    }}
}}
if (adp == 1) err = fmax(err, fmax(fmax(ea0, ea1), fmax(ea2, ea3)));
{store}
{xerr} = err;
{xh} = adp == 1 ? hprop : 0.0;
{xnf} = nfev;
{xfo} = nforce;
if (act == 0) {{
    {zero}
}}
"""


def emit(piece, cw, layout, nx: int, naux: int, consts: dict, two_pi_value: float,
         rk_at: tuple[int, int, int] = (2, 51, 58)) -> None:
    """Write the piece's output and update steps (see the module docstring).

    ``consts``: the block module's ``P_*`` (parameter) and ``X_*`` (state) indices;
    ``rk_at``: where the adaptive pair's ``a``, ``b``, ``e`` start in the ``rk`` field.
    """
    f = layout.unpack(piece)
    sx0, _ = f["x"]
    sa0, _ = f["aux"]
    xs = [cw.x(sx0 + j) for j in range(nx)]
    aux = [cw.x(sa0 + j) for j in range(naux)]
    prm = f["prm"]
    tab = cw.table(prm)
    two_pi = cw.lit(two_pi_value)
    c = consts
    # output phase (from the state at t_k)
    out = []
    for pl in range(2):
        z = cw.lit(float(prm[c['P_ZA'] + pl]))
        out.append(f"{cw.o(2 * pl)} = {xs[0]} + {z} * {xs[2]};")
        out.append(f"{cw.o(2 * pl + 1)} = {xs[1]} + {z} * {xs[3]};")
    for ax in range(4):
        out.append(f"{cw.o(4 + ax)} = 0.5 * ({xs[8 + 2 * ax]} - {xs[9 + 2 * ax]});")
    for j in range(6):
        out.append(f"{cw.o(8 + j)} = {aux[j]};")
    out.append(f"{cw.o(14)} = {xs[c['X_RACE']]} / {two_pi};")
    out.append(f"{cw.o(15)} = {xs[c['X_RACE'] + 1]} / {two_pi};")
    out.append(f"{cw.o(16)} = {xs[c['X_OM']]} / {two_pi};")
    out.append(f"{cw.o(17)} = {xs[c['X_EN']]} + {xs[c['X_EN'] + 1]};")
    out.append(f"{cw.o(18)} = {xs[c['X_EN'] + 2]} + {xs[c['X_EN'] + 3]};")
    out.append(f"{cw.o(19)} = {aux[6]};")
    cw.out(out)
    body = _BODY.format(
        tab=tab, nx=nx, act=int(f["active"]), nsub=int(f["nsub"]), chk=int(f["check"]),
        loc=int(f["locate"]), adp=int(f["method"]), maxsub=int(f["maxsub"]),
        rktab=cw.table(f["rk"]), rka=rk_at[0], rkb=rk_at[1], rke=rk_at[2],
        xh=aux[7], xnf=aux[8], xfo=aux[9],
        inputs="\n".join(f"U[{j}] = {cw.i(j)};" for j in range(5)),
        xom=xs[c['X_OM']], twopi=two_pi, dt=cw.lit(cw.dt),
        load="\n    ".join(f"X0[{j}] = {xs[j]};" for j in range(nx)),
        store="\n".join([f"{xs[j]} = XF[{j}];" for j in range(nx)]
                        + [f"{aux[j]} = AUX[{j}];" for j in range(6)]),
        zero="\n    ".join([f"{xs[j]} = 0.0;" for j in range(
            c['X_PHI'], nx if float(prm[c['P_ED']]) <= 0.0 else c['X_ED'])]
                           + [f"{aux[j]} = 0.0;" for j in range(naux)]),
        xerr=aux[6], **consts)
    cw.upd(body.splitlines())
    cw.fcall("tanh", 12 * int(f["nsub"]))
    cw.flop(400 * int(f["nsub"]))

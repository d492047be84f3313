"""The C99 of the ``flex_rotor`` block (whole-loop programs only: the rotor is simulated).

The same operations in the same order as :func:`amblab.sim.blocks.flex_rotor.update` and
``output`` (kept outside ``sim/blocks/`` so that editing it does not recompile the kernel).
"""

from __future__ import annotations

__all__ = ["emit"]

_BODY = r"""
const amb_real *P = {tab};
amb_real X0[{nx}], XS[{nx}], KA[{nx}], KD[{nx}], XF[{nx}], XT[{nx}];
amb_real U[{nin}], FO[{nf}], AUX[{naux}], MD[{npl}];
const int act = {act};
const int nsub = {nsub};
const int nm = {nm};
const int npl = {npl};
int j, k, r, ps, stg, pl, ax, last, npass, ns, powered, freesp, nsd, redo, loc, fresh;
int nsplit, refine, wp;
amb_real h, hh, rest, ta, tb, gta, gtb, th, err;
amb_real amode, ipol, coil_l, coil_r, ka, vmax, lgap, cb, kc, dc, law, mu, veps, rr, jr;
amb_real grav;
{inputs}
powered = act == 0 || U[{ipow}] >= 0.5;
freesp = act == 1 && P[{S_SF}] > 0.5;
if (!freesp) {xom} = {twopi} * spd;
npass = (act == 1 && {chk} == 1) ? 2 : 1;
loc = act == 1 ? {loc} : 0;
amode = P[{S_AM}]; ipol = P[{S_IP}]; coil_l = P[{S_L}]; coil_r = P[{S_R}];
ka = P[{S_KA}]; vmax = P[{S_V}]; lgap = P[{S_LG}]; cb = P[{S_CB}]; kc = P[{S_KC}];
dc = P[{S_DC}]; law = P[{S_LAW}]; mu = P[{S_MU}]; veps = P[{S_VE}]; rr = P[{S_RR}];
jr = P[{S_JR}];
grav = act == 1 ? P[{S_G}] : 0.0;
for (j = 0; j < {naux}; j++) AUX[j] = 0.0;
for (ps = 0; ps < npass; ps++) {{
    ns = ps == 0 ? nsub : nsub / 2;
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
    for (;;) {{
        if (fresh && loc == 1) {{
            for (pl = 0; pl < npl; pl++) {{
                amb_real xa = 0.0, ya = 0.0;
                for (k = 0; k < nm; k++) {{
                    xa += P[{otp} + 2 * pl * nm + k] * X0[k];
                    ya += P[{otp} + (2 * pl + 1) * nm + k] * X0[k];
                }}
                MD[pl] = xa * xa + ya * ya > cb * cb ? 1.0 : 0.0;
            }}
            fresh = 0;
        }}
        last = nsd == ns;
        for (j = 0; j < {nx}; j++) KA[j] = 0.0;
        for (stg = 0; stg < 4; stg++) {{
            amb_real om, phi, trot;
            if (stg == 0) {{
                for (j = 0; j < {nx}; j++) XS[j] = X0[j];
            }} else {{
                amb_real cst = stg < 3 ? 0.5 * hh : hh;
                for (j = 0; j < {nx}; j++) XS[j] = X0[j] + cst * KD[j];
            }}
            om = XS[{xom_i}];
            phi = XS[{xphi}];
            trot = 0.0;
            for (pl = 0; pl < npl; pl++) {{
                int rx = {otp} + 2 * pl * nm, ry = {otp} + (2 * pl + 1) * nm;
                amb_real xp = 0.0, yp = 0.0, vxp = 0.0, vyp = 0.0;
                amb_real kmag, g0, ib, fsat, kil, kxl;
                amb_real fxp = 0.0, fyp = 0.0, dwr = 0.0, pfr = 0.0, pdm = 0.0, nrm = 0.0;
                amb_real pen = 0.0;
                for (k = 0; k < nm; k++) {{
                    xp += P[rx + k] * XS[k];
                    yp += P[ry + k] * XS[k];
                    vxp += P[rx + k] * XS[nm + k];
                    vyp += P[ry + k] * XS[nm + k];
                }}
                kmag = P[{pa} + {A_K} * npl + pl];
                g0 = P[{pa} + {A_G0} * npl + pl];
                ib = P[{pa} + {A_I0} * npl + pl];
                fsat = P[{pa} + {A_FS} * npl + pl];
                kil = P[{pa} + {A_KI} * npl + pl];
                kxl = P[{pa} + {A_KX} * npl + pl];
                for (ax = 0; ax < 2; ax++) {{
                    amb_real s = ax == 0 ? xp : yp;
                    int kk = {xc0} + 4 * pl + 2 * ax;
                    amb_real cp = XS[kk], cm = XS[kk + 1], icmd = U[2 * pl + ax];
                    amb_real f, dcp, dcm;
                    if (amode < 0.5) {{
                        f = powered ? kil * icmd + kxl * s : 0.0;
                        dcp = 0.0;
                        dcm = 0.0;
                    }} else if (act == 1) {{
                        amb_real ipl = ib + cp, imi = ib + cm;
                        amb_real gp = fmax(g0 - s, 0.05 * g0), gm = fmax(g0 + s, 0.05 * g0);
                        amb_real fpl = kmag * ipl * ipl / (gp * gp);
                        amb_real fmi = kmag * imi * imi / (gm * gm);
                        amb_real vpl, vmi;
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
                    amb_real ub = P[{pa} + {A_U} * npl + pl], r2, wr;
                    if (ub > 0.0) {{
                        amb_real ang = phi + P[{pa} + {A_PH} * npl + pl];
                        fxp += ub * om * om * cos(ang);
                        fyp += ub * om * om * sin(ang);
                    }}
                    r2 = xp * xp + yp * yp;
                    wr = XS[{xrace} + pl];
                    if ((loc == 1 && !last) ? MD[pl] > 0.5 : r2 > cb * cb) {{
                        amb_real rd = sqrt(r2), nx_, ny_, dpen, vt, vrel, ff;
                        pen = rd - cb;
                        nx_ = xp / rd;
                        ny_ = yp / rd;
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
                        dwr = (dwr - P[{S_CV}] * wr - P[{S_TC}] * tanh(wr / P[{S_WE}])) / jr;
                    }} else {{
                        dwr = 0.0;
                    }}
                }}
                KD[{xrace} + pl] = dwr;
                KD[{xen} + 2 * pl] = pfr;
                KD[{xen} + 2 * pl + 1] = pdm;
                if (last && ps == 0) {{
                    AUX[pl] = nrm;
                    AUX[npl + pl] = pen;
                    AUX[2 * npl + pl] = pfr;
                }}
                FO[2 * pl] = fxp;
                FO[2 * pl + 1] = fyp;
            }}
            for (k = 0; k < nm; k++) {{
                amb_real acc;
                KD[k] = XS[nm + k];
                acc = -grav * P[{ofg} + k];
                for (r = 0; r < 2 * npl; r++) acc += P[{otp} + r * nm + k] * FO[r];
                for (j = 0; j < nm; j++) {{
                    acc -= P[{okq} + k * nm + j] * XS[j];
                    acc -= (P[{ocq} + k * nm + j] + om * P[{ogq} + k * nm + j]) * XS[nm + j];
                }}
                KD[nm + k] = acc;
            }}
            KD[{xphi}] = om;
            KD[{xom_i}] = freesp ? trot / ipol : 0.0;
            if (last) break;
            {{
                amb_real wst = (stg == 0 || stg == 3) ? 1.0 : 2.0;
                for (j = 0; j < {nx}; j++) KA[j] += wst * KD[j];
            }}
        }}
        if (last) break;
        for (j = 0; j < {nx}; j++) XT[j] = X0[j] + hh / 6.0 * KA[j];
        redo = 0;
        if (loc == 1 && refine > 0) {{
            amb_real xb = 0.0, yb = 0.0, gt;
            for (k = 0; k < nm; k++) {{
                xb += P[{otp} + 2 * wp * nm + k] * XT[k];
                yb += P[{otp} + (2 * wp + 1) * nm + k] * XT[k];
            }}
            gt = xb * xb + yb * yb - cb * cb;
            if ((gt > 0.0) == (gta > 0.0)) {{
                ta = th;
                gta = gt;
            }} else {{
                tb = th;
                gtb = gt;
            }}
            refine -= 1;
            if (refine > 0 && gta != gtb) {{
                th = ta + (tb - ta) * gta / (gta - gtb);
                hh = th * rest;
                redo = 1;
            }} else {{
                refine = -1;
            }}
        }} else if (loc == 1 && nsplit < 4) {{
            th = 1.0;
            for (pl = 0; pl < npl; pl++) {{
                amb_real xa = 0.0, ya = 0.0, xb = 0.0, yb = 0.0, ga, gb;
                for (k = 0; k < nm; k++) {{
                    xa += P[{otp} + 2 * pl * nm + k] * X0[k];
                    ya += P[{otp} + (2 * pl + 1) * nm + k] * X0[k];
                    xb += P[{otp} + 2 * pl * nm + k] * XT[k];
                    yb += P[{otp} + (2 * pl + 1) * nm + k] * XT[k];
                }}
                ga = xa * xa + ya * ya - cb * cb;
                gb = xb * xb + yb * yb - cb * cb;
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
                refine = 2;
                hh = th * rest;
                redo = 1;
            }}
        }}
        if (!redo) {{
            for (j = 0; j < {nx}; j++) X0[j] = XT[j];
            if (refine == -1) {{
                refine = 0;
                MD[wp] = 1.0 - MD[wp];
                rest = rest - hh;
                hh = rest;
            }} else {{
                nsd += 1;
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
    for (r = 0; r < 2 * npl; r++) {{
        amb_real ex = 0.0;
        for (k = 0; k < nm; k++) ex += P[{otp} + r * nm + k] * (XF[k] - X0[k]);
        err = fmax(err, fabs(ex) / 15.0);
    }}
}}
if (amode < 0.5) {{
    for (ax = 0; ax < 2 * npl; ax++) {{
        amb_real icmd = powered ? U[ax] : 0.0;
        XF[{xc0} + 2 * ax] = icmd;
        XF[{xc0} + 2 * ax + 1] = -icmd;
    }}
}}
{store}
{xerr} = err;
if (act == 0) {{
    {zero}
}}
"""


def emit(piece, cw, layout, ns_: int, consts: dict, two_pi_value: float) -> None:
    """Write the piece's output and update steps (see the module docstring).

    ``consts``: the block module's ``S_*`` (scalar) and ``A_*`` (per-plane) indices; the
    parameter table is the piece's ``prm`` (offsets relative to its start).
    """
    f = layout.unpack(piece)
    nm, npl = int(f["nm"]), int(f["npl"])
    nx = 2 * nm + 7 * npl + 2
    naux = 3 * npl + 1
    sx0, _ = f["x"]
    sa0, _ = f["aux"]
    xs = [cw.x(sx0 + j) for j in range(nx)]
    aux = [cw.x(sa0 + j) for j in range(naux)]
    prm = f["prm"]
    tab = cw.table(prm)
    two_pi = cw.lit(two_pi_value)
    xc0 = 2 * nm
    xphi = xc0 + 4 * npl
    xrace = xphi + 2
    xen = xrace + npl
    otp = int(f["otp"])
    # output phase (from the state at t_k): plane rows, sensor rows, currents, aux, ...
    out = []
    for r in range(4 * npl):
        adds = " ".join(f"acc += {cw.lit(float(prm[otp + r * nm + k]))} * {xs[k]};"
                        for k in range(nm))
        out.append(f"{{ amb_real acc = 0.0; {adds} {cw.o(r)} = acc; }}")
    for ax in range(2 * npl):
        out.append(f"{cw.o(4 * npl + ax)} = 0.5 * ({xs[xc0 + 2 * ax]} - "
                   f"{xs[xc0 + 2 * ax + 1]});")
    for j in range(3 * npl):
        out.append(f"{cw.o(6 * npl + j)} = {aux[j]};")
    for pl in range(npl):
        out.append(f"{cw.o(9 * npl + pl)} = {xs[xrace + pl]} / {two_pi};")
        out.append(f"{cw.o(10 * npl + 1 + pl)} = {xs[xen + 2 * pl]} + "
                   f"{xs[xen + 2 * pl + 1]};")
    out.append(f"{cw.o(10 * npl)} = {xs[xrace - 1]} / {two_pi};")
    out.append(f"{cw.o(11 * npl + 1)} = {aux[3 * npl]};")
    cw.out(out)
    body = _BODY.format(
        tab=tab, nx=nx, nin=2 * npl + 1, nf=2 * npl, naux=naux, npl=npl, nm=nm,
        act=int(f["active"]), nsub=int(f["nsub"]), chk=int(f["check"]), loc=int(f["locate"]),
        ipow=2 * npl,
        inputs="\n".join(f"U[{j}] = {cw.i(j)};" for j in range(2 * npl + 1)),
        xom=xs[xphi + 1], xom_i=xphi + 1, xphi=xphi, xrace=xrace, xen=xen, xc0=xc0,
        twopi=two_pi, dt=cw.lit(cw.dt), pa=ns_, otp=otp, okq=int(f["okq"]),
        ocq=int(f["ocq"]), ogq=int(f["ogq"]), ofg=int(f["ofg"]),
        load="\n    ".join(f"X0[{j}] = {xs[j]};" for j in range(nx)),
        store="\n".join([f"{xs[j]} = XF[{j}];" for j in range(nx)]
                        + [f"{aux[j]} = AUX[{j}];" for j in range(3 * npl)]),
        zero="\n    ".join([f"{xs[j]} = 0.0;" for j in range(xphi, nx)]
                           + [f"{aux[j]} = 0.0;" for j in range(naux)]),
        xerr=aux[3 * npl], **consts)
    cw.upd(body.splitlines())
    cw.fcall("tanh", 6 * npl * int(f["nsub"]))
    cw.flop((200 * npl + 8 * nm * nm) * int(f["nsub"]))

"""Compiled (C) kernel of the 10-DOF car: the same equations as :mod:`his.models.car10dof`.

The numpy implementation in ``Car10DOF.evaluate`` is the reference. This module holds a
line-by-line C transcription of it (docs/vehicle-10dof.md, D1-D14) and of the Magic
Formula (:mod:`his.tyre.magic_formula`). It is compiled with the system C compiler on first
use into a per-user cache (``$XDG_CACHE_HOME/his`` or ``~/.cache/his``, keyed by the hash of
the source) and loaded with :mod:`ctypes`. If no compiler is available, or
``HIS_NO_C_KERNEL=1`` is set, :func:`load_kernel` returns None and the numpy path is used;
results agree to round-off (``tests/unit/models/test_car10dof.py``).

Entry points (all arrays C-contiguous float64)::

    deriv(p, x[24], u[14], dx[24], aux[30])
    run(p, x0[24], n, h, U[(2n+1), 14], X[(n+1), 24], AUX[(n+1), 30])   # RK4, n steps
    eval_many(p, n, X[n, 24], U[n, 14], DX[n, 24], AUX[n, 30])
    step(p, x[24], h, u1[14], u2[14], u4[14], xn[24], us[14], dx[24], aux[30])  # 1 RK4 step

``step`` is one RK4 step with the inputs u1 at t, u2 at t + h/2 (stages 2 and 3) and u4
at t + h; when ``us`` is not NULL and ``xn`` is finite it also writes the derivative and
aux at ``(xn, us)`` (the new sample). It returns 1 if ``xn`` is not finite, else 0.
``step_plan(plan, with_sample)`` is ``step`` with its fixed buffers in one array of
addresses ``plan = [p, x, &h, u1, u2, u4, xn, dx, aux, f_act, u_out]`` and ``us = u4``
when ``with_sample`` (one ctypes argument instead of ten): it first writes ``f_act`` (4)
into the f_act columns of u1, u2 and u4, and with the sample copies u4 to ``u_out`` (14).

with ``u = [delta_sw, ax_demand, z_g(4), z_g_dot(4), f_act(4)]`` and
``aux = [fz_raw(4), fz(4), fx(4), fy(4), mz(4), alpha(4), kappa(4), ax, ay]``. ``U`` holds
the inputs at t_k (row 2k) and t_k + h/2 (row 2k + 1) for time-tabulated inputs.
"""

import ctypes

import numpy as np

from his.ckernel import load, ptr
from his.tyre.magic_formula import A_MU, COEFFICIENTS

N_U, N_AUX = 14, 30
#: Layout of the parameter vector: (name, length).
P_LAYOUT = (('wx', 4), ('wy', 4), ('m_s', 1), ('m_u', 4), ('m_t', 1), ('k_s', 4), ('c_s', 4),
            ('k_t', 4), ('I_yy', 1), ('ri', 4), ('f_z0', 4), ('sh_b', 4), ('sh_d', 4),
            ('ratio', 1), ('h_s', 1), ('h_cg', 1), ('h_rc', 1), ('roll_g', 1), ('v_min', 1),
            ('v_stop', 1), ('g', 1), ('rsteer', 1), ('tyre', len(COEFFICIENTS) + 1))

_C_BODY = r"""
#include <math.h>
#define EPS 1e-9
#define NEWTON 6
static double sgn0(double v) { return (v > 0) - (v < 0); }
static double dmin(double a, double b) { return a < b ? a : b; }
static double mf(double B, double C, double E, double x) {
    double bx = B * x; return sin(C * atan(bx - E * (bx - atan(bx)))); }
static double weight(double B, double C, double E, double x, double sh) {
    double bxs = B * (x + sh), bsh = B * sh;
    double num = cos(C * atan(bxs - E * (bxs - atan(bxs))));
    if (sh == 0.0) return num;       /* the denominator is cos(0) = 1 exactly */
    return num / cos(C * atan(bsh - E * (bsh - atan(bsh))));
}
static double cos_atan(double v) { return 1.0 / sqrt(1.0 + v * v); }
static double solve_u(double w, double e) {
    double u = w; int i;
    for (i = 0; i < NEWTON; i++) {
        double g = (1.0 - e) * u + e * atan(u) - w;
        u -= g / ((1.0 - e) + e / (1.0 + u * u));
    }
    return u;
}
/* pure longitudinal terms */
static void fx0_terms(const double *T, double fz, double kappa, double *kx, double *bx,
                      double *dx, double *ex, double *svx, double *kxk) {
    double dfz = (fz - Fz0) / Fz0;
    *kx = kappa + pHx1 + pHx2 * dfz;
    *dx = (pDx1 + pDx2 * dfz) * MU * fz;
    *ex = dmin((pEx1 + pEx2 * dfz + pEx3 * dfz * dfz) * (1.0 - pEx4 * sgn0(*kx)), 1.0);
    *kxk = fz * (pKx1 + pKx2 * dfz) * exp(pKx3 * dfz);
    *bx = *kxk / (pCx1 * *dx + EPS);
    *svx = fz * (pVx1 + pVx2 * dfz) * MUP;
}
static double kappa_for_fx(const double *T, double fz, double fx) {
    double kx, bx, dx, ex, svx, kxk, s, y, w, u;
    if (fz < 0) fz = 0;
    s = fx < 0 ? -0.01 : 0.01;
    fx0_terms(T, fz, s, &kx, &bx, &dx, &ex, &svx, &kxk);
    y = (fx - svx) / (dx > EPS ? dx : EPS);
    if (y > 1) y = 1; if (y < -1) y = -1;
    w = tan(asin(y) / pCx1);
    u = solve_u(w, ex);
    if (!(fz > 0)) return 0.0;
    return (bx > EPS ? u / bx : 0.0) - (kx - s);
}
static void tyre_forces(const double *T, double fz, double kappa, double alpha, double vsgn,
                        double *fx_o, double *fy_o, double *mz_o) {
    double dfz, kx, bx, dx, ex, svx, kxk, fx0, shy, ay, muy, dy, ey, kya, by, svy, fy0;
    double bxa, exa, fx, byk, eyk, shyk, gyk, dvyk, svyk, fy, sg, cos_a, at, bt, ct, dt, et;
    double kya_s, ar, br, dr, ratio2, at_eq, ar_eq, bta, trail, mzr, s;
    if (fz < 0) fz = 0;
    dfz = (fz - Fz0) / Fz0;
    fx0_terms(T, fz, kappa, &kx, &bx, &dx, &ex, &svx, &kxk);
    fx0 = dx * mf(bx, pCx1, ex, kx) + svx;
    shy = pHy1 + pHy2 * dfz;
    ay = alpha + shy;
    muy = (pDy1 + pDy2 * dfz) * MU;
    dy = muy * fz;
    ey = dmin((pEy1 + pEy2 * dfz) * (1.0 - pEy3 * sgn0(ay)), 1.0);
    { double q = fz / (pKy2 * Fz0); kya = pKy1 * Fz0 * (2.0 * q / (1.0 + q * q)); }
    by = kya / (pCy1 * dy + EPS);
    svy = fz * (pVy1 + pVy2 * dfz) * MUP;
    fy0 = dy * mf(by, pCy1, ey, ay) + svy;
    bxa = rBx1 * cos_atan(rBx2 * kappa);
    exa = dmin(rEx1 + rEx2 * dfz, 1.0);
    fx = weight(bxa, rCx1, exa, alpha, rHx1) * fx0;
    byk = rBy1 * cos_atan(rBy2 * (alpha - rBy3));
    eyk = dmin(rEy1 + rEy2 * dfz, 1.0);
    shyk = rHy1 + rHy2 * dfz;
    gyk = weight(byk, rCy1, eyk, kappa, shyk);
    dvyk = muy * fz * (rVy1 + rVy2 * dfz) * cos_atan(rVy4 * alpha);
    svyk = dvyk * sin(rVy5 * atan(rVy6 * kappa));
    fy = gyk * fy0 + svyk;
    sg = vsgn < 0 ? -1.0 : 1.0;
    cos_a = cos(alpha);
    at = alpha + qHz1 + qHz2 * dfz;
    bt = (qBz1 + qBz2 * dfz + qBz3 * dfz * dfz) / MU;
    ct = qCz1;
    dt = fz * (R0 / Fz0) * (qDz1 + qDz2 * dfz) * sg;
    et = dmin((qEz1 + qEz2 * dfz + qEz3 * dfz * dfz)
              * (1.0 + qEz4 * (2.0 / M_PI) * atan(bt * ct * at)), 1.0);
    kya_s = fabs(kya) > EPS ? kya : -EPS;
    ar = alpha + shy + svy / kya_s;
    br = qBz9 / MU + qBz10 * by * pCy1;
    dr = fz * R0 * (qDz6 + qDz7 * dfz) * MU * cos_a * sg;
    ratio2 = (kxk / kya_s) * (kxk / kya_s) * kappa * kappa;
    at_eq = atan(sqrt(tan(at) * tan(at) + ratio2)) * sgn0(at);
    ar_eq = atan(sqrt(tan(ar) * tan(ar) + ratio2)) * sgn0(ar);
    bta = bt * at_eq;
    trail = dt * cos(ct * atan(bta - et * (bta - atan(bta)))) * cos_a;
    mzr = dr * cos_atan(br * ar_eq);
    s = R0 * (ssz1 + ssz2 * fy / Fz0);
    *fx_o = fx; *fy_o = fy; *mz_o = -trail * (fy - svyk) + mzr + s * fx;
}
void deriv(const double *p, const double *x, const double *u, double *dx, double *aux) {
    const double *T = p + OFF_tyre, *wx = p + OFF_wx, *wy = p + OFF_wy, *ri = p + OFF_ri;
    double vx = x[3], vy = x[4], r = x[5], zs = x[6], th = x[7], ph = x[8], w = x[13];
    double thd = x[14], phd = x[15];
    double sth = sin(th), cth = cos(th), sph = sin(ph), cph = cos(ph);
    double delta_f = u[0] / p[OFF_ratio], axd = u[1], fade, m_s = p[OFF_m_s];
    double fsusp[4], fzr[4], fz[4], fx[4], fy[4], mz[4], al[4], ka[4], fxv[4], fyv[4];
    double vjack[4], sfx = 0, sfy = 0, ax, ay, mztot = 0, mroll = 0, mpitch, fyl = 0;
    double sfs = 0, svj = 0, xfs = 0, xvj = 0, yfs = 0;
    double cdf = cos(delta_f), sdf = sin(delta_f), del_r = p[OFF_rsteer] * ph;
    double cdr = cos(del_r), sdr = sin(del_r);
    int i;
    fade = vx > 0 ? (vx < p[OFF_v_stop] ? vx / p[OFF_v_stop] : 1.0) : 0.0;
    for (i = 0; i < 4; i++) {
        double d = zs - wx[i] * sth + wy[i] * sph - x[9 + i];
        double dr = w - wx[i] * (cth * thd) + wy[i] * (cph * phd) - x[16 + i];
        double cd = i < 2 ? cdf : cdr, sd = i < 2 ? sdf : sdr;
        double vxi = vx - r * wy[i], vyi = vy + r * wx[i];
        double vl = vxi * cd + vyi * sd, vt = vyi * cd - vxi * sd, den = fabs(vl);
        fsusp[i] = u[10 + i] - p[OFF_k_s + i] * d - p[OFF_c_s + i] * dr;
        fzr[i] = p[OFF_f_z0 + i] + p[OFF_k_t + i] * (u[2 + i] - x[9 + i]);
        fz[i] = fzr[i] > 0 ? fzr[i] : 0.0;
        al[i] = atan(vt / (den > p[OFF_v_min] ? den : p[OFF_v_min]));
        if (axd < 0) ka[i] = kappa_for_fx(T, fz[i], (p[OFF_m_t] * axd * fade) * p[OFF_sh_b + i]);
        else if (axd > 0) ka[i] = kappa_for_fx(T, fz[i], (p[OFF_m_t] * axd) * p[OFF_sh_d + i]);
        else ka[i] = 0.0;
        tyre_forces(T, fz[i], ka[i], al[i], sgn0(vl), &fx[i], &fy[i], &mz[i]);
        fxv[i] = fx[i] * cd - fy[i] * sd;
        fyv[i] = fx[i] * sd + fy[i] * cd;
        sfx += fxv[i]; sfy += fyv[i];
    }
    ax = sfx / p[OFF_m_t]; ay = sfy / p[OFF_m_t];
    for (i = 0; i < 4; i++) {
        double fl = fyv[i] - p[OFF_m_u + i] * ay;
        mztot += wx[i] * fyv[i] - wy[i] * fxv[i] + mz[i];
        vjack[i] = -fl * p[OFF_h_rc] / wy[i];
        fyl += fl; sfs += fsusp[i]; svj += vjack[i];
        xfs += wx[i] * fsusp[i]; xvj += wx[i] * vjack[i]; yfs += wy[i] * fsusp[i];
    }
    mroll = yfs * cph + p[OFF_h_s] * fyl;
    if (p[OFF_roll_g] != 0) mroll += m_s * p[OFF_g] * p[OFF_h_s] * sph;
    mpitch = -xfs * cth - xvj - p[OFF_h_cg] * m_s * ax;
    dx[0] = vx * cos(x[2]) - vy * sin(x[2]);
    dx[1] = vx * sin(x[2]) + vy * cos(x[2]);
    dx[2] = r;
    dx[3] = ax + r * vy;
    dx[4] = ay - r * vx;
    dx[5] = ri[2] * mroll + ri[3] * mztot;
    for (i = 0; i < 7; i++) dx[6 + i] = x[13 + i];
    dx[13] = (sfs + svj) / m_s;
    dx[14] = mpitch / p[OFF_I_yy];
    dx[15] = ri[0] * mroll + ri[1] * mztot;
    for (i = 0; i < 4; i++) {
        dx[16 + i] = (fz[i] - p[OFF_f_z0 + i] - fsusp[i] - vjack[i]) / p[OFF_m_u + i];
        dx[20 + i] = vx - r * wy[i];
    }
    if (aux) {
        for (i = 0; i < 4; i++) {
            aux[i] = fzr[i]; aux[4 + i] = fz[i]; aux[8 + i] = fx[i]; aux[12 + i] = fy[i];
            aux[16 + i] = mz[i]; aux[20 + i] = al[i]; aux[24 + i] = ka[i];
        }
        aux[28] = ax; aux[29] = ay;
    }
}
/* One RK4 step from x (inputs u1 at t, u2 at t + h/2, u4 at t + h) into xn; returns 1 if
   xn is not finite. aux1: the aux of the first stage (or 0); us: the inputs of the new
   sample, whose derivative and aux go to dx, aux (or 0). static: a call from step_plan
   must not bind (through the PLT) to another library's exported "step". */
static int rk4_step(const double *p, const double *x, double h, const double *u1,
                    const double *u2, const double *u4, double *xn, const double *us,
                    double *dx, double *aux, double *aux1) {
    double k1[24], k2[24], k3[24], k4[24], xs[24];
    int i, bad = 0;
    deriv(p, x, u1, k1, aux1);
    for (i = 0; i < 24; i++) xs[i] = x[i] + 0.5 * h * k1[i];
    deriv(p, xs, u2, k2, 0);
    for (i = 0; i < 24; i++) xs[i] = x[i] + 0.5 * h * k2[i];
    deriv(p, xs, u2, k3, 0);
    for (i = 0; i < 24; i++) xs[i] = x[i] + h * k3[i];
    deriv(p, xs, u4, k4, 0);
    for (i = 0; i < 24; i++) {
        xn[i] = x[i] + (h / 6.0) * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
        if (!isfinite(xn[i])) bad = 1;
    }
    if (us && !bad) deriv(p, xn, us, dx, aux);
    return bad;
}
int run(const double *p, const double *x0, long n, double h, const double *U, double *X,
        double *AUX) {
    double k1[24];
    long k; int i;
    for (i = 0; i < 24; i++) X[i] = x0[i];
    for (k = 0; k < n; k++) {
        const double *u1 = U + 14 * (2 * k);
        if (rk4_step(p, X + 24 * k, h, u1, u1 + 14, u1 + 28, X + 24 * (k + 1), 0, 0, 0,
                     AUX + 30 * k)) return (int)(k + 1);
    }
    deriv(p, X + 24 * n, U + 14 * (2 * n), k1, AUX + 30 * n);
    return 0;
}
int step(const double *p, const double *x, double h, const double *u1, const double *u2,
         const double *u4, double *xn, const double *us, double *dx, double *aux) {
    return rk4_step(p, x, h, u1, u2, u4, xn, us, dx, aux, 0);
}
int step_plan(void *const *plan, int with_sample) {
    const double *fa = (const double *)plan[9];
    double *u1 = (double *)plan[3], *u2 = (double *)plan[4], *u4 = (double *)plan[5];
    int i, bad;
    for (i = 0; i < 4; i++) u1[10 + i] = u2[10 + i] = u4[10 + i] = fa[i];
    bad = rk4_step((const double *)plan[0], (const double *)plan[1], *(const double *)plan[2],
                   u1, u2, u4, (double *)plan[6], with_sample ? u4 : 0, (double *)plan[7],
                   (double *)plan[8], 0);
    if (with_sample) for (i = 0; i < 14; i++) ((double *)plan[10])[i] = u4[i];
    return bad;
}
void eval_many(const double *p, long n, const double *X, const double *U, double *DX,
               double *AUX) {
    long k;
    for (k = 0; k < n; k++) deriv(p, X + 24 * k, U + 14 * k, DX + 24 * k, AUX + 30 * k);
}
"""


def _source():
    lines, off = [], 0
    for name, size in P_LAYOUT:
        lines.append(f'#define OFF_{name} {off}')
        off += size
    for i, name in enumerate(COEFFICIENTS):
        lines.append(f'#define {name} (T[{i}])')
    lines.append(f'#define MU (T[{len(COEFFICIENTS)}])')
    # lambda'_mu of eq 4.E8 (A_mu = 10), as his.tyre.magic_formula.damped_mu_scale
    lines.append(f'#define MUP ({A_MU!r} * MU / (1.0 + ({A_MU!r} - 1.0) * MU))')
    return '\n'.join(lines) + '\n' + _C_BODY, off


SOURCE, P_SIZE = _source()


def pack_params(car, gravity, v_min_slip, v_stop):
    """The parameter vector of a :class:`Car10DOF` in :data:`P_LAYOUT` order.

    ``gravity`` (m/s^2), ``v_min_slip`` and ``v_stop`` (m/s): the model constants of
    :mod:`his.models.car10dof` (passed in: the model imports this kernel, not back).
    """
    t = car.tyre
    vals = {
        'wx': car.wheel_x, 'wy': car.wheel_y, 'm_s': car.m_s, 'm_u': car.m_u, 'm_t': car.m_t,
        'k_s': car.k_s, 'c_s': car.c_s, 'k_t': car.k_t, 'I_yy': car.I_yy,
        'ri': car._roll_yaw_inv.ravel(), 'f_z0': car.f_z0, 'sh_b': car._share_brake,
        'sh_d': car._share_drive, 'ratio': car.steering_ratio, 'h_s': car.h_s,
        'h_cg': car.h_cg, 'h_rc': car.h_rc, 'roll_g': float(car.roll_gravity),
        'v_min': v_min_slip, 'v_stop': v_stop, 'g': gravity, 'rsteer': car.roll_steer_rear,
        'tyre': [t.coeffs[k] for k in COEFFICIENTS] + [t.mu_scale],
    }
    out = np.concatenate([np.atleast_1d(np.asarray(vals[k], dtype=float)) for k, _ in P_LAYOUT])
    assert out.size == P_SIZE
    return out


def load_kernel():
    """The compiled kernel (a ctypes CDLL with ``deriv`` and ``run``), or None."""
    return load('car10dof', SOURCE, _declare, '10-DOF',
                'the numpy reference, about 100x slower')


def _declare(lib):
    dp = ctypes.POINTER(ctypes.c_double)
    lib.deriv.argtypes = [dp, dp, dp, dp, dp]
    lib.deriv.restype = None
    lib.run.argtypes = [dp, dp, ctypes.c_long, ctypes.c_double, dp, dp, dp]
    lib.run.restype = ctypes.c_int
    lib.eval_many.argtypes = [dp, ctypes.c_long, dp, dp, dp, dp]
    lib.eval_many.restype = None
    lib.step.argtypes = [dp, dp, ctypes.c_double, dp, dp, dp, dp, dp, dp, dp]
    lib.step.restype = ctypes.c_int


__all__ = ['load_kernel', 'pack_params', 'ptr']   # ptr: his.ckernel.ptr

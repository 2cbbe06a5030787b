"""Compiled (C) per-sample work of the streaming estimator: the plane inference, and the
whole fast-path step.

Line-by-line C transcriptions of numpy code that stays the reference (and runs when no C
compiler is available, or with ``HIS_NO_C_KERNEL=1``; built and cached by
:mod:`his.ckernel`).

``infer2`` is :meth:`his.nn.classifier.StreamingEstimator._infer` up to the class outputs.
Per plane i (pitch, roll), with ``z_i = [s, s_dot(, s_ddot)]`` (k,):

1. the quadratic energy forms ``q_ij = z_i' A_ij z_i`` (j: bounce potential, other
   potential, bounce kinetic, other kinetic), from the block-diagonal ``ab`` (8k, 2k);
2. the three scale-free inputs of the network and the plane total ``t_i = sum_j q_ij``;
3. the hidden layer ``tanh(w1 x + b1)`` (w1 in the tanh(v/2) form of eq 4.4) and the 11
   outputs ``w2 h + b2`` clipped to [-1, 1];
4. the nearest point of the class-code polyline (:func:`his.nn.interpret.segment_projection`):
   segment index and position t.

``out`` (28,): y (2 x 11), t_0, t_1, segment_0, segment_1, position_0, position_1.

``step2`` is one whole sample of :meth:`StreamingEstimator._step_fast` (all four channels
valid and finite, rate filters running): the plane signals, the rate (and second-derivative)
filter update (:class:`his.nn.features.SavGolRate` on a full history: the FIR weights on
uniform stamps, the least-squares fit on the actual ones otherwise; or the 5 ms low-pass of
version-1 files), ``infer2``, the interpretation (eqs 4.11-4.12: segment,
thesis or floor), the confidence and the plane combination (section 4.6). It works on the
estimator's own arrays in place, so the Python paths and it share one state; it returns 0,
having changed nothing, when the sample is outside it (a non-positive interval, a history
not yet full), and the Python path runs instead. At 1 kHz the cost of a
step is the number of Python and numpy calls it makes (each starts cold), so one call
instead of about forty is the point (docs/nn.md "Latency").
"""

import ctypes

import numpy as np

from his.ckernel import load, ptr
from his.nn.features import SavGolRate
from his.nn.interpret import R_FLOOR

SOURCE = r"""
#include <math.h>

void infer2(const double *z, int k, const double *ab, const double *w1, const double *b1,
            int nh, const double *w2, const double *b2, double *out)
{
    int n2 = 2 * k;
    double q[8], x[6], h[512];
    for (int i = 0; i < 2; i++)
        for (int j = 0; j < 4; j++) {
            double acc = 0.0;
            for (int c = 0; c < k; c++) {
                const double *row = ab + (long)(i * 4 * k + j * k + c) * n2;
                double v = 0.0;
                for (int r = 0; r < n2; r++) v += row[r] * z[r];
                acc += v * z[i * k + c];
            }
            q[i * 4 + j] = acc;
        }
    for (int i = 0; i < 2; i++) {
        double pb = q[4 * i], po = q[4 * i + 1], kb = q[4 * i + 2], ko = q[4 * i + 3];
        double t = pb + po + kb + ko, inv = t > 0 ? 1.0 / t : 0.0;
        x[3 * i] = (po + ko - pb - kb) * inv;
        x[3 * i + 1] = (kb - pb) * inv;
        x[3 * i + 2] = (ko - po) * inv;
        out[22 + i] = t;
    }
    for (int r = 0; r < nh; r++) {
        double v = 0.0;
        for (int c = 0; c < 6; c++) v += w1[r * 6 + c] * x[c];
        h[r] = tanh(v + b1[r]);
    }
    for (int r = 0; r < 22; r++) {
        double v = 0.0;
        for (int c = 0; c < nh; c++) v += w2[(long)r * nh + c] * h[c];
        v += b2[r];
        out[r] = v > 1.0 ? 1.0 : (v < -1.0 ? -1.0 : v);
    }
    for (int i = 0; i < 2; i++) {
        const double *y = out + 11 * i;
        double sy = 0.0, syy = 0.0;
        for (int c = 0; c < 11; c++) { sy += y[c]; syy += y[c] * y[c]; }
        double base = syy + 2.0 * sy + 11.0, best_d = INFINITY, best_t = 0.0;
        int best = 0;
        for (int c = 0; c < 10; c++) {
            double traw = (y[c + 1] - y[c] + 2.0) * 0.25;
            double t = traw < 0.0 ? 0.0 : (traw > 1.0 ? 1.0 : traw);
            double d2 = base - 4.0 * y[c] - 16.0 * t * traw + 8.0 * t * t;
            if (d2 < best_d) { best_d = d2; best = c; best_t = t; }
        }
        out[24 + i] = best;
        out[26 + i] = best_t;
    }
}

/* the estimator's arrays (field order = FusedState in Python) */
typedef struct {
    int kind;              /* 0: 5 ms low-pass, 1: Savitzky-Golay */
    int W;                 /* Savitzky-Golay window */
    int order;             /* Savitzky-Golay polynomial degree (<= MAX_ORDER) */
    int k;                 /* plane input length: 4 (s, s_dot) or 6 (+ s_ddot) */
    int nh;                /* hidden units of both planes */
    int method;            /* 0 segment, 1 thesis, 2 floor */
    int combination;       /* 0 energy, 1 thesis */
    int has_acc;           /* second derivative from the fit (k == 6) */
    double tau;            /* low-pass time constant (s) */
    double rfloor;         /* interpret.R_FLOOR */
    double *st;            /* (10,): per plane head, t_last, dt_last, uniform, m */
    double *buf0, *tb0, *buf1, *tb1;   /* the two filters' double ring buffers */
    const double *wr, *wa; /* (W,): slope and curvature weights of a full window */
    double *prev, *rate, *acc;         /* (2, 2) each */
    const double *ab, *w1, *b1, *w2, *b2, *classes;
    double *z;             /* (2, k) */
    double *kout;          /* (28,): infer2's out */
    double *probs, *ratios, *energies; /* (2, 11), (2,), (2,) */
    double *res;           /* (29,): bounce pitch roll a b confidence energy probs(22) */
} Est;

#define MAX_ORDER 7

/* SavGolRate._stamp_fit: least-squares polynomial of degree deg through the stamps tb (m,)
   and the two channels hist (m, 2), in u = (t - t_newest) / (dt (m - 1)); normal equations
   by Cholesky (the Gram matrix is SPD for distinct stamps). Slope and curvature at u = 0. */
static void stamp_fit(const double *tb, const double *hist, int m, int deg, double dt,
                      int want_acc, double *rate, double *acc)
{
    int n = deg + 1;
    double span = m - 1 > 1 ? m - 1 : 1, tl = tb[m - 1];
    double G[MAX_ORDER + 1][MAX_ORDER + 1] = {{0}}, R[MAX_ORDER + 1][2] = {{0}};
    double pw[2 * MAX_ORDER + 1];
    for (int j = 0; j < m; j++) {
        double u = (tb[j] - tl) / (dt * span);
        pw[0] = 1.0;
        for (int a = 1; a < 2 * n - 1; a++) pw[a] = pw[a - 1] * u;
        for (int a = 0; a < n; a++) {
            for (int b = 0; b < n; b++) G[a][b] += pw[a + b];
            R[a][0] += pw[a] * hist[2 * j];
            R[a][1] += pw[a] * hist[2 * j + 1];
        }
    }
    for (int a = 0; a < n; a++) {          /* G = L L' in place (lower triangle) */
        for (int b = 0; b <= a; b++) {
            double v = G[a][b];
            for (int c = 0; c < b; c++) v -= G[a][c] * G[b][c];
            G[a][b] = a == b ? sqrt(v) : v / G[b][b];
        }
    }
    for (int c = 0; c < 2; c++) {          /* L y = r, then L' x = y */
        double y[MAX_ORDER + 1];
        for (int a = 0; a < n; a++) {
            double v = R[a][c];
            for (int b = 0; b < a; b++) v -= G[a][b] * y[b];
            y[a] = v / G[a][a];
        }
        for (int a = n - 1; a >= 0; a--) {
            double v = y[a];
            for (int b = a + 1; b < n; b++) v -= G[b][a] * y[b];
            y[a] = v / G[a][a];
        }
        rate[c] = y[1] / (span * dt);
        if (want_acc) acc[c] = deg >= 2 ? 2.0 * y[2] / ((span * dt) * (span * dt)) : 0.0;
    }
}

/* SavGolRate.step on a full history (m = W): push, then the FIR weights when the last
   W - 2 intervals are equal (to 1e-6), else the fit on the actual stamps. */
static void savgol_step(double *st, double *buf, double *tb, int W, int order,
                        const double *sig, double dt, const double *wr, const double *wa,
                        double *rate, double *acc)
{
    int h = ((int)st[0] + 1) % W;
    double t = st[1] + dt, last = st[2];
    st[3] = fabs(dt - last) <= 1e-6 * last ? st[3] + 1.0 : 0.0;
    st[0] = h; st[1] = t; st[2] = dt;
    buf[2 * h] = buf[2 * (h + W)] = sig[0];
    buf[2 * h + 1] = buf[2 * (h + W) + 1] = sig[1];
    tb[h] = tb[h + W] = t;
    const double *hist = buf + 2 * (h + 1);
    if (st[3] < W - 2) {
        stamp_fit(tb + h + 1, hist, W, order < W - 1 ? order : W - 1, dt, wa != 0, rate, acc);
        return;
    }
    for (int c = 0; c < 2; c++) {
        double r = 0.0, a = 0.0;
        for (int j = 0; j < W; j++) r += wr[j] * hist[2 * j + c];
        rate[c] = r / dt;
        if (wa) {
            for (int j = 0; j < W; j++) a += wa[j] * hist[2 * j + c];
            acc[c] = a / (dt * dt);
        }
    }
}

int step2(Est *e, double s0, double s1, double s2, double s3, double dt)
{
    if (!(dt > 0) || !isfinite(dt)) return 0;
    if (e->kind == 1 && !(e->st[4] == e->W && e->st[9] == e->W))
        return 0;                          /* a history not yet full: Python */
    double sig[4] = {(s0 + s1) * 0.5, (s2 + s3) * 0.5, (s0 + s2) * 0.5, (s1 + s3) * 0.5};
    if (e->kind == 1) {
        const double *wa = e->has_acc ? e->wa : 0;
        savgol_step(e->st, e->buf0, e->tb0, e->W, e->order, sig, dt, e->wr, wa, e->rate,
                    e->acc);
        savgol_step(e->st + 5, e->buf1, e->tb1, e->W, e->order, sig + 2, dt, e->wr, wa,
                    e->rate + 2, e->acc + 2);
    } else {
        double a = dt / (e->tau + dt);
        for (int i = 0; i < 4; i++) e->rate[i] += a * ((sig[i] - e->prev[i]) / dt - e->rate[i]);
    }
    for (int i = 0; i < 4; i++) e->prev[i] = sig[i];
    int k = e->k;
    for (int i = 0; i < 2; i++) {
        double *z = e->z + i * k;
        z[0] = sig[2 * i]; z[1] = sig[2 * i + 1];
        z[2] = e->rate[2 * i]; z[3] = e->rate[2 * i + 1];
        if (k == 6) { z[4] = e->acc[2 * i]; z[5] = e->acc[2 * i + 1]; }
    }
    infer2(e->z, k, e->ab, e->w1, e->b1, e->nh, e->w2, e->b2, e->kout);
    const double *c = e->classes;
    double spread[2];
    for (int i = 0; i < 2; i++) {
        double *p = e->probs + 11 * i, r = 0.0, s = 0.0;
        if (e->method == 0) {              /* segment: two neighbouring classes */
            int g = (int)e->kout[24 + i];
            double u = e->kout[26 + i];
            for (int j = 0; j < 11; j++) p[j] = 0.0;
            p[g] = 1.0 - u;
            p[g + 1] += u;
            r = (1.0 - u) * c[g] + u * c[g + 1];
            s = (1.0 - u) * (c[g] - r) * (c[g] - r) + u * (c[g + 1] - r) * (c[g + 1] - r);
        } else {                           /* eqs 4.11-4.12, 'thesis' or 'floor' */
            const double *y = e->kout + 11 * i;
            double sy = 0.0, syy = 0.0, rs = 0.0, d[11];
            for (int j = 0; j < 11; j++) { sy += y[j]; syy += y[j] * y[j]; }
            for (int j = 0; j < 11; j++) {
                double d2 = syy + 2.0 * sy + 11.0 - 4.0 * y[j];
                d2 = d2 > 0.0 ? d2 : 0.0;
                double v = 1.0 - sqrt(d2) * (1.0 / (2.0 * sqrt(2.0)));
                v = v > 0.0 ? v : 0.0;
                if (e->method == 2) { v -= e->rfloor; v = v > 0.0 ? v : 0.0; }
                d[j] = v;
                rs += v;
            }
            for (int j = 0; j < 11; j++) p[j] = rs > 0.0 ? d[j] / rs : 1.0 / 11;
            for (int j = 0; j < 11; j++) r += p[j] * c[j];
            for (int j = 0; j < 11; j++) s += p[j] * (c[j] - r) * (c[j] - r);
        }
        e->ratios[i] = r;
        e->energies[i] = e->kout[22 + i];
        double sh = 1.0 - 2.0 * sqrt(s);
        spread[i] = sh > 0.0 ? sh : 0.0;
    }
    double a = e->ratios[0], b = e->ratios[1], *res = e->res;
    if (e->combination == 0) {             /* interpret.combine_energy, scalar form */
        double sp = e->energies[0] > 0.0 ? e->energies[0] : 0.0;
        double sr = e->energies[1] > 0.0 ? e->energies[1] : 0.0;
        double e0 = (1.0 - a) * sp, e1 = a * sp, e2 = b * sr, et = e0 + e1 + e2;
        if (et > 0) { res[0] = e0 / et; res[1] = e1 / et; res[2] = e2 / et; }
        else res[0] = res[1] = res[2] = 1.0 / 3.0;
    } else {                               /* interpret.combine */
        double ac = a < 0.0 ? 0.0 : (a > 1.0 ? 1.0 : a), bc = b < 0.0 ? 0.0 : (b > 1.0 ? 1.0 : b);
        double den = 1.0 - ac * bc;
        if (den > 1e-12) {
            res[0] = (1 - ac) * (1 - bc) / den; res[1] = ac * (1 - bc) / den;
            res[2] = bc * (1 - ac) / den;
        } else { res[0] = 0.0; res[1] = 0.5; res[2] = 0.5; }
    }
    double conf = spread[0] < spread[1] ? spread[0] : spread[1];
    res[3] = a; res[4] = b;
    res[5] = conf < 0.0 ? 0.0 : (conf > 1.0 ? 1.0 : conf);
    res[6] = e->energies[0] + e->energies[1];
    for (int j = 0; j < 22; j++) res[7 + j] = e->probs[j];
    return 1;
}
"""

MAX_HIDDEN = 512        # h[512] in the C source: both planes' hidden units together
MAX_ORDER = 7           # MAX_ORDER in the C source: Savitzky-Golay degree of step2's fit


def load_library():
    """The compiled kernel (ctypes CDLL with ``infer2`` and ``step2``), or None (numpy
    reference)."""
    return load('nn_infer', SOURCE, _declare, 'NN', 'the numpy reference')


def _declare(lib):
    dp = ctypes.POINTER(ctypes.c_double)
    lib.infer2.argtypes = [dp, ctypes.c_int, dp, dp, dp, ctypes.c_int, dp, dp, dp]
    lib.infer2.restype = None
    lib.step2.argtypes = [ctypes.c_void_p] + [ctypes.c_double] * 5
    lib.step2.restype = ctypes.c_int


class InferKernel:
    """The C inference bound to one estimator's matrices, with persistent buffers.

    Write the plane inputs into :attr:`z` (2, k) and call :meth:`run`; the result is
    :attr:`out` (28,) as in the module docstring. Use :func:`make` to get one (or None).
    """

    def __init__(self, lib, ab, w1, b1, w2, b2, k):
        self._keep = [np.ascontiguousarray(a, dtype=float) for a in (ab, w1, b1, w2, b2)]
        ab, w1, b1, w2, b2 = self._keep
        self.z = np.zeros((2, k))
        self.out = np.zeros(28)
        args = (ptr(self.z), ctypes.c_int(k), ptr(ab), ptr(w1), ptr(b1),
                ctypes.c_int(w1.shape[0]), ptr(w2), ptr(b2), ptr(self.out))
        fn = lib.infer2
        self.run = lambda: fn(*args)


def make(ab, w1, b1, w2, b2, k):
    """An :class:`InferKernel`, or None when the library is unavailable or the shapes are
    outside the kernel's (then the caller's numpy path runs)."""
    lib = load_library()
    if lib is None or w1.shape[0] > MAX_HIDDEN or w1.shape[1] != 6 or w2.shape[0] != 22:
        return None
    return InferKernel(lib, ab, w1, b1, w2, b2, k)


_DP = ctypes.POINTER(ctypes.c_double)


class FusedState(ctypes.Structure):
    """The C ``Est`` struct: sizes, codes and pointers to the estimator's arrays."""

    _fields_ = ([(name, ctypes.c_int) for name in
                 ('kind', 'W', 'order', 'k', 'nh', 'method', 'combination', 'has_acc')]
                + [('tau', ctypes.c_double), ('rfloor', ctypes.c_double)]
                + [(name, _DP) for name in
                   ('st', 'buf0', 'tb0', 'buf1', 'tb1', 'wr', 'wa', 'prev', 'rate', 'acc', 'ab',
                    'w1', 'b1', 'w2', 'b2', 'classes', 'z', 'kout', 'probs', 'ratios',
                    'energies', 'res')])


METHODS = {'segment': 0, 'thesis': 1, 'floor': 2}
COMBINATIONS = {'energy': 0, 'thesis': 1}


class FusedStep:
    """``step2`` bound to one :class:`~his.nn.classifier.StreamingEstimator` (see the module
    docstring). Use :func:`make_fused` to get one (or None).

    While :attr:`owns` is True the Savitzky-Golay filters' scalar state (head, last stamp,
    last interval, uniform count, history length) lives in :attr:`st`; :meth:`load` copies it
    in from the filter objects, :meth:`unload` back, so the Python path always sees the
    current state. The ring buffers, rates, probabilities, ratios and energies are the
    estimator's own arrays, shared in place.
    """

    def __init__(self, lib, est, kernel):
        self.est = est
        sg = not est.lowpass
        f0, f1 = est.filters
        self.st = np.zeros(10)
        self.res = np.zeros(29)
        self.owns = False
        wr = wa = np.zeros(1)
        if sg:
            wr = np.ascontiguousarray(f0._w[f0.window], dtype=float)
            wa = (np.ascontiguousarray(f0._w2[f0.window], dtype=float) if f0.with_accel
                  else np.zeros(1))
        ab, w1, b1, w2, b2 = kernel._keep
        self._keep = [wr, wa, est._classes_c]
        bufs = (f0._buf, f0._tb, f1._buf, f1._tb) if sg else (np.zeros(1),) * 4
        self._keep += list(bufs)
        self.c = FusedState(
            kind=1 if sg else 0, W=f0.window if sg else 0, order=f0.order if sg else 0,
            k=est._k, nh=w1.shape[0],
            method=METHODS[est.clf.method], combination=COMBINATIONS[est.clf.combination],
            has_acc=int(est.second), tau=est.tau, rfloor=float(R_FLOOR),
            st=ptr(self.st), buf0=ptr(bufs[0]), tb0=ptr(bufs[1]), buf1=ptr(bufs[2]),
            tb1=ptr(bufs[3]), wr=ptr(wr), wa=ptr(wa), prev=ptr(est.prev), rate=ptr(est.rate),
            acc=ptr(est.acc), ab=ptr(ab), w1=ptr(w1), b1=ptr(b1), w2=ptr(w2), b2=ptr(b2),
            classes=ptr(est._classes_c), z=ptr(kernel.z), kout=ptr(kernel.out),
            probs=ptr(est.probs), ratios=ptr(est.ratios), energies=ptr(est.energies),
            res=ptr(self.res))
        self.sg = sg
        fn, ref = lib.step2, ctypes.byref(self.c)
        self.run = lambda s0, s1, s2, s3, dt: fn(ref, s0, s1, s2, s3, dt)

    def load(self):
        """Take the filters' scalar state (before the first C step after a Python one)."""
        if self.sg:
            self.st[:] = [v for f in self.est.filters for v in
                          (f._head, f._t_last, f._dt_last, f._uniform, f._m)]
        self.est.have[:] = True            # (it always is once the filters run)
        self.owns = True

    def unload(self):
        """Give the scalar state back to the filter objects (before a Python step)."""
        if self.sg:
            st = self.st.tolist()
            for i, f in enumerate(self.est.filters):
                h, t, dt, u, m = st[5 * i:5 * i + 5]
                f._head, f._t_last, f._dt_last, f._uniform, f._m = (int(h), t, dt, int(u),
                                                                     int(m))
        self.owns = False


def make_fused(est):
    """A :class:`FusedStep` for estimator ``est``, or None (no library, no inference kernel,
    a rate filter or interpretation outside ``step2``): then the Python fast path runs."""
    lib = load_library()
    kernel = est._kernel
    if lib is None or kernel is None or est.clf.method not in METHODS or \
            est.clf.combination not in COMBINATIONS:
        return None
    if not est.lowpass:
        if not all(isinstance(f, SavGolRate) and f.n == 2 and f.order <= MAX_ORDER
                   for f in est.filters) or (est.second and not est.filters[0].with_accel):
            return None
    return FusedStep(lib, est, kernel)

"""Compiled (C) per-sample inference of the two plane networks, for the streaming estimator.

A line-by-line C transcription of the numpy code of
:meth:`his.nn.classifier.StreamingEstimator._infer`, which stays the reference (and runs
when no C compiler is available, or with ``HIS_NO_C_KERNEL=1``; built and cached by
:mod:`his.ckernel`). Per plane i (pitch, roll), with ``z_i = [s, s_dot(, s_ddot)]`` (k,):

1. the quadratic energy forms ``q_ij = z_i' A_ij z_i`` (j: bounce potential, other
   potential, bounce kinetic, other kinetic), from the block-diagonal ``ab`` (8k, 2k);
2. the three scale-free inputs of the network and the plane total ``t_i = sum_j q_ij``;
3. the hidden layer ``tanh(w1 x + b1)`` (w1 in the tanh(v/2) form of eq 4.4) and the 11
   outputs ``w2 h + b2`` clipped to [-1, 1];
4. the nearest point of the class-code polyline (:func:`his.nn.interpret.segment_projection`):
   segment index and position t.

``out`` (28,): y (2 x 11), t_0, t_1, segment_0, segment_1, position_0, position_1.
"""

import ctypes
import subprocess
import warnings

import numpy as np

from his.ckernel import compile_shared, disabled, ptr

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
"""

MAX_HIDDEN = 512        # h[512] in the C source: both planes' hidden units together
_LIB = []


def load_library():
    """The compiled kernel (ctypes CDLL with ``infer2``), or None (numpy reference)."""
    if _LIB:
        return _LIB[0]
    lib = None
    if not disabled():
        try:
            lib = compile_shared('nn_infer', SOURCE)
            dp = ctypes.POINTER(ctypes.c_double)
            lib.infer2.argtypes = [dp, ctypes.c_int, dp, dp, dp, ctypes.c_int, dp, dp, dp]
            lib.infer2.restype = None
        except (OSError, subprocess.SubprocessError) as exc:
            warnings.warn(f'NN C kernel unavailable ({exc}); using the numpy reference',
                          RuntimeWarning, stacklevel=2)
            lib = None
    _LIB.append(lib)
    return lib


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

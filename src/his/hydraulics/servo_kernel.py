"""Compiled (C) RK4 step of the servo pressure unit with the flow limit (1 kHz plant path).

A line-by-line C transcription of the Python-float step in
:meth:`his.hydraulics.actuator.ActuatorModel._rk4` (the right-hand side of
:meth:`~his.hydraulics.pressure_unit.PressureControlUnit.derivatives_with_flow` for the
two-state unit of eq 7.15, rated valve flow and relief valve): the same operations in the
same order, so the two agree bit for bit (tests/unit/hydraulics/test_actuator_rk4.py). Built
and cached by :mod:`his.ckernel`; ``HIS_NO_C_KERNEL=1`` (or no compiler) selects the
Python path.

Entry point::

    servo_rk4(c[12], x0, x1, u, flow, q0, qh, q1, dt, out[2])

with ``c = [a00, a01, a10, a11, b0, b1, c0, c1, dp_max (Pa), flow_max (m^3/s),
C_h (m^3/Pa), c0^2 + c1^2]``, ``u`` the saturated pressure command (Pa), ``flow`` 0 for
eq 7.15 alone, else the load flows (m^3/s) at t0, t0 + dt/2 and t0 + dt, and ``out`` the
state after ``dt`` (s).
"""

import ctypes

from his.ckernel import load

SOURCE = r"""
#include <math.h>
static void rhs(const double *c, double u, double x0, double x1, int flow, double q,
                double *d0o, double *d1o) {
    double d0 = c[0] * x0 + c[1] * x1 + c[4] * u;
    double d1 = c[2] * x0 + c[3] * x1 + c[5] * u;
    if (flow) {
        double c0 = c[6], c1 = c[7], lim = c[8], qmax = c[9], cap = c[10], cc = c[11];
        double rate = c0 * d0 + c1 * d1;             /* pressure rate eq 7.15 asks for */
        double qv = cap * rate + q, actual, p;
        if (-qmax > qv) qv = -qmax;                  /* Python min(max(qv, -qmax), qmax) */
        if (qmax < qv) qv = qmax;
        actual = (qv - q) / cap;
        p = c0 * x0 + c1 * x1;
        if (fabs(p) >= lim && actual * p > 0) actual = 0.0;   /* relief valve */
        if (actual != rate) {
            d0 += (actual - rate) * c0 / cc;
            d1 += (actual - rate) * c1 / cc;
        }
    }
    *d0o = d0; *d1o = d1;
}
void servo_rk4(const double *c, double x0, double x1, double u, int flow, double q0,
               double qh, double q1, double dt, double *out) {
    double k10, k11, k20, k21, k30, k31, k40, k41;
    rhs(c, u, x0, x1, flow, q0, &k10, &k11);
    rhs(c, u, x0 + dt / 2 * k10, x1 + dt / 2 * k11, flow, qh, &k20, &k21);
    rhs(c, u, x0 + dt / 2 * k20, x1 + dt / 2 * k21, flow, qh, &k30, &k31);
    rhs(c, u, x0 + dt * k30, x1 + dt * k31, flow, q1, &k40, &k41);
    out[0] = x0 + dt / 6 * (k10 + 2 * k20 + 2 * k30 + k40);
    out[1] = x1 + dt / 6 * (k11 + 2 * k21 + 2 * k31 + k41);
}
"""


def load_servo():
    """``servo_rk4`` of the compiled kernel (void* / double arguments), or None."""
    lib = load('servo', SOURCE, _declare, 'servo', 'the Python-float step')
    return None if lib is None else lib.servo_rk4


def _declare(lib):
    vp, d = ctypes.c_void_p, ctypes.c_double
    lib.servo_rk4.argtypes = [vp, d, d, d, ctypes.c_int, d, d, d, d, vp]
    lib.servo_rk4.restype = None


__all__ = ['SOURCE', 'load_servo']

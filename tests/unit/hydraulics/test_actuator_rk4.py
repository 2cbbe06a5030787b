"""ActuatorModel's servo step on Python floats (``_rk4``, the 1 kHz plant path) against the
numpy form it replaced: RK4 of ``PressureControlUnit.derivatives`` /
``derivatives_with_flow`` with ``q_load = float(area * valves.pattern(tau) @ s_dot)``
(his.hydraulics.pressure_unit, the reference). Same equations, so they agree to round-off
(1e-12 relative) through valve switches, the rated-flow limit and the relief valve."""

import numpy as np
import pytest

from his.hydraulics.actuator import ActuatorModel


def numpy_step(act, x, held, sd, t0, dt):
    """The numpy RK4 of eq 7.15 over [t0, t0 + dt] (the form before the float rewrite)."""
    pcu = act.pcu
    if sd is None:
        def f(x, tau):
            return pcu.derivatives(x, held)
    else:
        def f(x, tau):
            q_load = float(act.area * act.valves.pattern(tau) @ sd)
            return pcu.derivatives_with_flow(x, held, q_load)[0]
    k1 = f(x, t0)
    k2 = f(x + dt / 2 * k1, t0 + dt / 2)
    k3 = f(x + dt / 2 * k2, t0 + dt / 2)
    k4 = f(x + dt * k3, t0 + dt)
    return x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


@pytest.mark.parametrize('flow', (None, 0.02, 0.5))      # strut rates scale (m/s)
def test_float_rk4_equals_the_numpy_form(flow):
    rng = np.random.default_rng(7)
    act = ActuatorModel('active_his', 'model', timeout_s=0.05)
    x = np.array([0.0, 0.0])
    configs = (1, 2, 3, 4, 0)
    clipped = 0
    for k in range(600):
        t = k * 1e-3
        if k % 100 == 0:
            act.set_config(configs[(k // 100) % 5], t)      # switches (40 ms) on the way
        held = float(rng.uniform(-9e6, 9e6))                 # beyond dp_max = 6 MPa too
        sd = None if flow is None else rng.normal(size=4) * flow
        want = numpy_step(act, x, held, sd, t, 1e-3)
        got = act._rk4(x, held, sd, t, 1e-3)
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-9)
        if sd is not None:
            q = float(act.area * act.valves.pattern(t) @ sd)
            q_v = act.pcu.derivatives_with_flow(x, held, q)[1]
            clipped += abs(q_v) >= act.pcu.limits.flow_max
        x = want
    if flow == 0.5:      # the fast strut rates drove the valve into its rated flow
        assert clipped > 0

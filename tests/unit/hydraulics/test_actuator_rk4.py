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


@pytest.mark.parametrize('flow', (None, 0.02, 0.5))
def test_compiled_servo_step_equals_the_float_step_bit_for_bit(flow):
    """his.hydraulics.servo_kernel transcribes the Python-float step: equal bit for bit,
    through switches, the rated flow (0.5 m/s strut rates) and the relief valve (9 MPa
    commands against dp_max = 6 MPa)."""
    act = ActuatorModel('active_his', 'model', timeout_s=0.05)
    if act._servo is None:
        pytest.skip('no C compiler (or HIS_NO_C_KERNEL): the float step is the only one')
    rng = np.random.default_rng(11)
    x = np.array([0.0, 0.0])
    configs = (1, 2, 3, 4, 0)
    for k in range(600):
        t = k * 1e-3
        if k % 100 == 0:
            act.set_config(configs[(k // 100) % 5], t)
        held = float(rng.uniform(-9e6, 9e6))
        sd = None if flow is None else rng.normal(size=4) * flow
        act.use_c = False
        want = act._rk4(x, held, sd, t, 1e-3)
        act.use_c = True
        got = act._rk4(x, held, sd, t, 1e-3)
        np.testing.assert_array_equal(got, want)
        x = got
    assert abs(act.pcu.output(x)) > 0


def test_settled_valves_give_one_load_for_the_three_stages():
    """Settled valves: the stage loads are the pattern at t0 (a switch that ends inside
    the step still evaluates each stage), against the numpy form."""
    act = ActuatorModel('active_his', 'model', timeout_s=0.05, switch_time_s=0.04)
    act.set_config(3, 0.0)                   # roll, switching over [0, 40 ms]
    sd = np.array([0.3, -0.2, 0.1, 0.05])
    x = np.array([0.0, 0.0])
    for t in (0.0395, 0.0399, 0.04, 0.05):   # across the end of the switch
        want = numpy_step(act, x, 2e6, sd, t, 1e-3)
        for use_c in (False, True):
            act.use_c = use_c
            np.testing.assert_allclose(act._rk4(x, 2e6, sd, t, 1e-3), want, rtol=1e-12,
                                       atol=1e-9)

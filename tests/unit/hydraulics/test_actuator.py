"""The plant's actuator (his.hydraulics.actuator): ideal, servo model, timeout, flow limit.

Moved here from the integration tests: the actuator is core physics, no ROS needed.
"""

import math

import numpy as np

from his.control.supervisor import CONFIGS
from his.hydraulics.actuator import DEFAULT_AREA_M2, ActuatorModel, PressureUnitModel
from his.hydraulics.pressure_unit import LOAD_CAPACITANCE, PressureLimits

ROLL, PITCH, BOUNCE = (CONFIGS.index(c) for c in ('roll', 'pitch', 'bounce'))


def test_actuator_model_ideal_and_hydraulic():
    """his.hydraulics.actuator: f = a dp s(config); the servo model settles to the same force."""
    ideal = ActuatorModel('active_his', hydraulics='ideal', timeout_s=0.05)
    assert np.all(ideal.forces(0.0) == 0)                         # no command yet: stale
    ideal.set_config(ROLL, 0.0)
    ideal.set_command(0.0, 0, True, 2e6, np.zeros(4))
    np.testing.assert_allclose(ideal.forces(0.001), DEFAULT_AREA_M2 * 2e6 * np.array(
        [1, -1, 1, -1]), rtol=1e-12)
    assert np.all(ideal.forces(0.2) == 0) and ideal.counts['stale'] == 2   # 0.2 s > timeout
    ideal.set_command(0.2, 1, False, 2e6, np.zeros(4))
    assert np.all(ideal.forces(0.2) == 0) and ideal.counts['disabled'] == 1
    assert not ideal.set_command(0.3, 2, True, math.nan, np.zeros(4))
    full = ActuatorModel('full_active', timeout_s=0.05)
    full.set_command(0.0, 0, True, 0.0, [1.0, 2.0, 3.0, 4.0])
    np.testing.assert_array_equal(full.forces(0.01), [1.0, 2.0, 3.0, 4.0])
    hyd = ActuatorModel('active_his', hydraulics='model', timeout_s=1.0, switch_time_s=0.04)
    hyd.set_config(PITCH, 0.0)
    hyd.set_command(0.0, 0, True, 2e6, np.zeros(4))
    f = [hyd.forces(k * 1e-3) for k in range(301)]
    # eq 7.15 is a unit-DC-gain second-order loop (68 Hz): settled after 0.3 s; the valves
    # (40 ms) are switched by then; pitch pattern (+,+,-,-) of his.hydraulics.valves
    np.testing.assert_allclose(f[-1], hyd.area * 2e6 * np.array([1, 1, -1, -1]), rtol=1e-3)
    assert abs(f[5][0]) < 0.5 * abs(f[-1][0])       # the servo has a rise time: not instant


def test_stale_command_commands_zero():
    """ActuatorModel (his/hydraulics/actuator.py): older than timeout_s -> counted, zero."""

    ideal = ActuatorModel('active_his', 'ideal', timeout_s=0.05)
    ideal.set_config(BOUNCE, 0.0)
    ideal.set_command(0.0, 0, True, 1e5, np.zeros(4))
    assert np.all(ideal.forces(0.01) > 0)                   # fresh: f = a dp s, bounce
    assert np.all(ideal.forces(0.06) == 0) and ideal.counts['stale'] == 1
    servo = ActuatorModel('active_his', 'model', timeout_s=0.05)
    servo.set_config(BOUNCE, 0.0)
    servo.set_command(0.0, 0, True, 1e5, np.zeros(4))
    for k in range(51):
        servo.forces(k * 1e-3)                               # valves set after 40 ms
    assert servo.dp > 0.9e5 and servo.counts['stale'] == 0
    for k in range(51, 151):
        f = servo.forces(k * 1e-3)
    # 100 ms of zero command: eq 7.15 (w_n 2 pi 68, zeta 0.57) decays by ~exp(-24)
    assert servo.counts['stale'] == 100 and abs(servo.dp) < 1.0 and np.abs(f).max() < 1e-2


def test_actuator_servo_is_flow_limited_by_the_strut_rates():
    """ActuatorModel.forces(t, s_dot) runs PressureControlUnit.derivatives_with_flow with
    q_load = a pattern . s_dot (the offline studies' ActiveHIS(flow_limited=True)).

    From rest with a zero command eq 7.15 asks for no pressure rate, so the valve delivers
    only the load flow, clipped to the rating: C_h dp_dot = q_max - q_load exactly over the
    step (continuity of the load volume, pressure_unit module docstring). With q_load =
    2 q_max, one RK4 step of h gives dp = -h q_max / C_h; without rates (None, the old path)
    or with the flow limit off, dp stays 0; at rest (s_dot = 0) nothing moves either."""

    q_max, h = PressureLimits().flow_max, 1e-5

    def one_step(s_dot, **kw):
        act = ActuatorModel('active_his', 'model', timeout_s=0.05, **kw)
        act.set_config(BOUNCE, -1.0)           # valves set (40 ms) long before
        rates = None if s_dot is None else np.full(4, s_dot / act.area.sum())
        act.forces(0.0, rates)
        f = act.forces(h, rates)
        return act.dp, f, act
    dp, f, act = one_step(2 * q_max)
    np.testing.assert_allclose(dp, -h * q_max / LOAD_CAPACITANCE, rtol=1e-9)
    np.testing.assert_allclose(f, act.area * dp * np.ones(4), rtol=1e-12)   # bounce pattern
    for s_dot, kw in ((None, {}), (2 * q_max, {'flow_limited': False}), (0.0, {})):
        assert one_step(s_dot, **kw)[0] == 0.0, (s_dot, kw)


def test_pressure_unit_model_is_the_exact_zoh_discretisation():
    """PressureUnitModel.advance = expm of [[A, B], [0, 0]] dt (zero-order hold): two half
    steps equal one whole step (exact discretisation of an LTI system), and a held command
    settles to the unit's DC gain (eq 7.15: dp -> dp_cmd)."""
    a, b = PressureUnitModel(), PressureUnitModel()
    for _ in range(2):
        a.advance(0.0005, 1e6)
    b.advance(0.001, 1e6)
    np.testing.assert_allclose(a.x, b.x, rtol=1e-12, atol=1e-9)
    for _ in range(2000):
        b.advance(0.001, 1e6)
    dp, dp_dot = b.states(1e6)
    np.testing.assert_allclose(dp, 1e6, rtol=1e-6)
    assert abs(dp_dot) < 1.0                       # Pa/s: settled
    b.advance(0.0, 5e6)                            # dt <= 0: no step
    assert b.states(1e6)[0] == dp

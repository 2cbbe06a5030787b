"""Directional-valve set: sign patterns, positions, switching (Figure 6.15, §6.4)."""

import numpy as np
import pytest

from his.errors import ParameterError
from his.hydraulics.valves import (
    CONFIGURATIONS,
    VALVE_POSITIONS,
    DirectionalValveSet,
    configuration_of_positions,
    sign_pattern,
    switch_pressure_transient,
)
from his.models import build_model
from his.params import load_vehicle


def test_patterns_are_the_four_orthogonal_corner_modes():
    S = np.array([sign_pattern(c) for c in CONFIGURATIONS])
    np.testing.assert_array_equal(S @ S.T, 4 * np.eye(4))   # Hadamard: orthogonal
    assert np.all(np.abs(S) == 1)


def test_patterns_move_the_body_in_their_mode():
    # unit corner forces s_i on the 7-DOF body (generalised force L s, eq 3.4 geometry):
    # bounce lifts, roll lifts the left (+phi), pitch lifts the front (-theta, ISO nose down),
    # articulation gives no body force or moment with equal front/rear tracks.
    m = build_model(load_vehicle('suv_table3_2'))
    gen = {c: m.L @ sign_pattern(c) for c in CONFIGURATIONS}
    assert gen['bounce'][0] == 4 and gen['bounce'][2] == 0
    assert gen['roll'][0] == 0 and gen['roll'][2] > 0
    assert gen['pitch'][0] == 0 and gen['pitch'][1] < 0
    np.testing.assert_allclose(gen['articulation'], 0.0, atol=1e-12)


def test_three_valves_select_each_configuration_and_fl_is_fixed():
    for config, pos in VALVE_POSITIONS.items():
        assert configuration_of_positions(pos) == config
        assert sign_pattern(config)[0] == 1.0
        # each valve crosses exactly one cylinder: V1 FR, V2 RL, V3 RR
        np.testing.assert_array_equal(sign_pattern(config)[1:] < 0, np.array(pos, bool))
    assert configuration_of_positions((1, 0, 0)) is None
    assert set(VALVE_POSITIONS) == set(CONFIGURATIONS)


def test_passive_and_locked_have_no_servo_force_and_unknown_is_rejected():
    np.testing.assert_array_equal(sign_pattern('passive'), np.zeros(4))
    np.testing.assert_array_equal(sign_pattern('locked'), np.zeros(4))
    with pytest.raises(ParameterError, match='heave'):
        sign_pattern('heave')


def test_switch_ramps_through_zero_in_the_switch_time():
    v = DirectionalValveSet(initial='roll', switch_time=0.04)
    n = v.command('pitch', t=1.0)
    # roll [+ - + -] -> pitch [+ + - -]: FR and RL flip
    assert n == 2
    np.testing.assert_allclose(v.pattern(1.0), sign_pattern('roll'))
    mid = v.pattern(1.02)
    np.testing.assert_allclose(mid, [1, 0, 0, -1], atol=1e-12)
    assert v.is_switching(1.02) and v.state == 'switching'
    np.testing.assert_allclose(v.pattern(1.05), sign_pattern('pitch'))
    assert v.state == 'pitch' and not v.is_switching(1.05)
    assert v.command('pitch', t=2.0) == 0


def test_switch_pressure_transient_mixing():
    assert switch_pressure_transient(10e5, 0) == 10e5
    assert switch_pressure_transient(10e5, 2) == pytest.approx(0.0)
    assert switch_pressure_transient(10e5, 1) == pytest.approx(5e5)
    with pytest.raises(ParameterError):
        switch_pressure_transient(1.0, 4)


def test_pattern_list_equals_the_numpy_ramp_bit_for_bit():
    """pattern_list (Python floats, settled: s_to itself) against the numpy form
    ``(1 - lam) s_from + lam s_to`` it replaced, before, through and after switches."""
    v = DirectionalValveSet('passive', switch_time=0.04)
    for config, t_cmd in (('roll', 0.1), ('pitch', 0.12), ('articulation', 0.3),
                          ('locked', 0.5)):
        v.command(config, t_cmd)
        for t in np.concatenate([np.linspace(t_cmd - 0.01, t_cmd + 0.06, 141), [np.nan]]):
            start, end, lam = v._from.copy(), v._to.copy(), v.progress(t)
            want = (1 - lam) * start + lam * end
            got = v.pattern_list(t)
            np.testing.assert_array_equal(got, want)
            np.testing.assert_array_equal(v.pattern(t), want)
    assert v.state == 'locked' and v.pattern_list(1.0) == [0.0, 0.0, 0.0, 0.0]

"""The inverse eigenvalue problem recovers the parameters from exact modes."""

import numpy as np
import pytest

from his.identify.physical import fit, model_modes, model_of, param_value
from his.params import load_vehicle


def exact_targets(vp):
    """Modes of a vehicle's model as identified-mode targets (shapes on body channels)."""
    out = []
    for name, wn, zeta, shape in model_modes(model_of(vp)):
        if name.startswith('wheel') or name == 'articulation':
            if name != 'wheel_bounce':
                continue
            name = 'wheel_hop_front'
        out.append({'name': name, 'frequency_hz': wn / (2 * np.pi), 'sigma_f': 1e-3,
                    'damping_ratio': zeta, 'sigma_zeta': 2e-3,
                    'shape': {c: [v.real, v.imag] for c, v in shape.items()}})
    return out


def test_full_car_from_exact_modes():
    truth = load_vehicle('suv_table3_2').with_values(
        k_s=[36000.0, 36000.0, 52000.0, 52000.0], I_xx=700.0, c_s=[2200.0] * 4)
    template = load_vehicle('suv_table3_2')
    M = truth['m_s'] + truth['m_u'].sum()
    res = fit(template, exact_targets(truth), M)
    for name, value in res['values'].items():
        assert value == pytest.approx(param_value(truth, name), rel=0.02), name
    assert all(res['standard_errors'][n] > 0 for n in res['values'])


def test_undeterminable_parameter_is_named_and_left_at_the_template():
    truth = load_vehicle('suv_table3_2')
    # the roll mode alone says nothing about the pitch inertia
    targets = [t for t in exact_targets(truth) if t['name'] == 'body_roll']
    res = fit(truth.with_values(I_yy=3000.0), targets, 1960.0, free=('I_xx', 'I_yy'))
    assert res['undetermined'] == ['I_yy']
    assert res['vehicle']['I_yy'] == 3000.0
    assert res['values']['I_xx'] == pytest.approx(780.0, rel=0.01)
    assert any(u in w for u in res['undetermined'] for w in res['warnings'])

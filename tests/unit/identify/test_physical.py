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


def _modal(record_device, modes):
    return {'records': [{'device': record_device}],
            'modes': [{'name': n, 'frequency_hz': f, 'frequency_hz_uncertainty': sf,
                       'damping_ratio': z, 'damping_ratio_uncertainty': sz, 'share': sh,
                       'n_estimates': 3, 'low_confidence': False, 'shape': None}
                      for n, f, sf, z, sz, sh in modes]}


def test_merge_associates_body_modes_by_pole_not_by_label():
    from his.identify.physical import merge_modes
    # bench drops of the rear_heavy set (bench/bench_identification.py): the roll drop
    # labels the pitch pole (1.46 Hz) bounce and a poor bounce pole (1.53 Hz) pitch
    bounce = _modal('none', [('body_bounce', 1.598, 0.0025, 0.267, 0.0015, 0.57),
                             ('body_pitch', 1.462, 0.0021, 0.208, 0.0017, 0.43)])
    roll = _modal('none', [('body_roll', 1.212, 0.0010, 0.210, 0.0008, 0.41),
                           ('body_bounce', 1.452, 0.0038, 0.229, 0.0059, 0.34),
                           ('body_pitch', 1.528, 0.1178, 0.251, 0.0400, 0.23)])
    report = []
    t = {m['name']: m for m in merge_modes([bounce, roll], report=report)}
    assert set(t) == {'body_bounce', 'body_pitch', 'body_roll'}
    assert t['body_bounce']['frequency_hz'] == pytest.approx(1.598)      # alone
    # body_pitch: inverse-variance mean of 1.462 (sigma 0.1 % floor: 0.002924) and 1.452
    # (sigma 0.0038); damping of 0.208 and 0.229 with the 0.005 floor on both
    w1, w2 = 1 / 0.002924 ** 2, 1 / 0.0038 ** 2
    assert t['body_pitch']['frequency_hz'] == pytest.approx((w1 * 1.462 + w2 * 1.452)
                                                            / (w1 + w2), rel=1e-9)
    zw1, zw2 = 1 / 0.005 ** 2, 1 / 0.0059 ** 2
    assert t['body_pitch']['damping_ratio'] == pytest.approx((zw1 * 0.208 + zw2 * 0.229)
                                                             / (zw1 + zw2), rel=1e-9)
    assert len(report) == 2 and 'is the pole of body_pitch' in report[0]
    assert 'left out' in report[1]
    # a device drop's modes are not mixed in
    bar = _modal('anti_roll_bar', [('body_roll', 1.355, 0.001, 0.170, 0.001, 0.4)])
    t = {m['name']: m for m in merge_modes([bounce, roll, bar])}
    assert t['body_roll']['frequency_hz'] == pytest.approx(1.212)


def test_wheel_modes_pair_by_hub_shape():
    from his.identify.physical import _match
    truth = load_vehicle('suv_table3_2').with_values(l_f=1.60, l_r=1.19, m_s=1650.0,
                                                      I_yy=3300.0)
    wheel = [(n, wn, z, sh) for n, wn, z, sh in model_modes(model_of(truth))
             if not n.startswith('body_')]
    targets = [{'name': f'wheel_mode_{i}', 'frequency_hz': wn / (2 * np.pi),
                'shape': {c: [v.real, v.imag] for c, v in sh.items()}, 'truth': n}
               for i, (n, wn, z, sh) in enumerate(wheel)]
    # the model of a template 20 % off in k_s and k_t: the four wheel modes (13.7-14.1 Hz)
    # move by several per cent, more than they are apart
    template = truth.with_values(k_s=truth['k_s'] * 0.8, k_t=truth['k_t'] * 1.2)
    pairs = _match(model_modes(model_of(template)), targets)
    assert len(pairs) == len(targets)
    assert all(t['truth'] == r[0] for t, r in pairs), [(t['truth'], r[0]) for t, r in pairs]


def test_two_poles_of_one_record_stay_two_modes():
    from his.identify.physical import merge_modes
    # the low_damping set's anti-roll-bar roll drop (bench): bounce and the bar-stiffened
    # roll 0.8 % and 0.018 apart, both well excited; one record's poles are two modes
    bar = _modal('anti_roll_bar', [('body_bounce', 1.4579, 0.002, 0.141, 0.002, 0.55),
                                   ('body_roll', 1.4698, 0.002, 0.123, 0.002, 0.34)])
    report = []
    t = {m['name']: m for m in merge_modes([bar], 'anti_roll_bar', report=report)}
    assert t['body_roll']['frequency_hz'] == pytest.approx(1.4698)
    assert t['body_bounce']['frequency_hz'] == pytest.approx(1.4579)
    assert report == []

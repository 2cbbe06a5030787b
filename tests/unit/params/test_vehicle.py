"""Vehicle parameter files: the shipped sets load, and every malformed file is refused.

Reference values: thesis Table 3.2 (SUV), Tables 7.1/7.3/7.5 (Ford Territory) and the
half-car sets reconstructed from Table 3.2 (see the comments in ``his/data/vehicles``).
"""

import math

import numpy as np
import pytest
import yaml

from his.errors import ParameterError
from his.params import available_vehicles, load_vehicle
from his.params.vehicle import DATA_DIR

SHIPPED = ('ford_territory_table7_1', 'pitch_half_car_table4_1', 'roll_half_car_table4_1',
           'suv_table3_2')


def _suv_doc():
    return yaml.safe_load((DATA_DIR / 'suv_table3_2.yaml').read_text())


def _write(tmp_path, doc, name='bad.yaml'):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(doc))
    return path


def test_shipped_sets_are_listed():
    assert set(SHIPPED) <= set(available_vehicles())


@pytest.mark.parametrize('name', SHIPPED)
def test_shipped_set_loads(name):
    p = load_vehicle(name)
    assert p.name == name
    assert p.source
    for key, value in p.values.items():
        assert np.all(np.isfinite(value)), key
        if np.ndim(value):
            assert np.shape(value) == (p.n_wheels,), key


def test_suv_values_are_table_3_2():
    # Thesis Table 3.2: m_s 1800 kg, I_xx 780, I_yy 3800 kg m^2, l_f 1.36, l_r 1.43 m,
    # t 0.575 m, k_s 40 / 46.5 kN/m front / rear, c_s 2500 N s/m, k_t 270 kN/m, m_u 40 kg.
    p = load_vehicle('suv_table3_2')
    assert (p['m_s'], p['I_xx'], p['I_yy']) == (1800.0, 780.0, 3800.0)
    assert (p['l_f'], p['l_r'], p['t_f'], p['t_r']) == (1.36, 1.43, 0.575, 0.575)
    np.testing.assert_array_equal(p['k_s'], [40e3, 40e3, 46.5e3, 46.5e3])
    np.testing.assert_array_equal(p['c_s'], [2500.0] * 4)
    np.testing.assert_array_equal(p['k_t'], [270e3] * 4)
    np.testing.assert_array_equal(p['m_u'], [40.0] * 4)


def test_load_by_path_equals_load_by_name(tmp_path):
    path = _write(tmp_path, _suv_doc(), 'suv.yaml')
    assert load_vehicle(path).digest() == load_vehicle('suv_table3_2').digest()


def test_good_copy_loads(tmp_path):
    # The mutations below must be what makes a file bad, not the round trip through YAML.
    load_vehicle(_write(tmp_path, _suv_doc()))


def _mutate(doc, key, **entry):
    doc['parameters'][key].update(entry)
    return doc


BAD_FILES = {
    'missing key': (lambda d: d['parameters'].pop('I_yy') and d, 'I_yy'),
    'wrong unit': (lambda d: _mutate(d, 'k_s', unit='kN/m'), 'k_s'),
    'negative mass': (lambda d: _mutate(d, 'm_s', value=-1800.0), 'm_s'),
    'zero mass': (lambda d: _mutate(d, 'm_s', value=0.0), 'm_s'),
    'NaN': (lambda d: _mutate(d, 'k_t', value=[270e3, math.nan, 270e3, 270e3]), 'k_t'),
    'infinite': (lambda d: _mutate(d, 'I_xx', value=math.inf), 'I_xx'),
    'short per-wheel list': (lambda d: _mutate(d, 'c_s', value=[2500.0] * 3), 'c_s'),
    'long per-wheel list': (lambda d: _mutate(d, 'm_u', value=[40.0] * 5), 'm_u'),
    'list for a scalar': (lambda d: _mutate(d, 'I_yy', value=[3800.0, 3800.0]), 'I_yy'),
    'not numeric': (lambda d: _mutate(d, 'l_f', value='long'), 'l_f'),
    'negative damping': (lambda d: _mutate(d, 'c_s', value=[2500.0, -1.0, 2500.0, 2500.0]),
                         'c_s'),
    'unknown key': (lambda d: d['parameters'].update(
        k_arb={'value': 1.0, 'unit': 'N*m/rad'}) or d, 'k_arb'),
    # mm written where m is meant: l_f = 1360, l_r = 1430 -> wheelbase 2790 "m".
    'wheelbase in mm': (lambda d: _mutate(_mutate(d, 'l_f', value=1360.0), 'l_r',
                                          value=1430.0), 'l_f + l_r'),
    'half track in mm': (lambda d: _mutate(d, 't_r', value=575.0), 't_r'),
    # Positive-definite inertia tensor needs I_xz^2 < I_xx I_zz = 780 * 4050.
    'indefinite inertia': (lambda d: _mutate(d, 'I_xz', value=math.sqrt(780.0 * 4050.0)),
                           'I_xz'),
    'entry without unit': (lambda d: d['parameters'].update(m_s={'value': 1800.0}) or d, 'm_s'),
}


@pytest.mark.parametrize('case', sorted(BAD_FILES))
def test_bad_file_is_refused_naming_the_key(tmp_path, case):
    mutate, key = BAD_FILES[case]
    path = _write(tmp_path, mutate(_suv_doc()))
    with pytest.raises(ParameterError) as info:
        load_vehicle(path)
    assert key in str(info.value)


def test_missing_file_and_unknown_layout(tmp_path):
    with pytest.raises(ParameterError, match='not found'):
        load_vehicle(tmp_path / 'nope.yaml')
    doc = _suv_doc()
    doc['layout'] = 'tricycle'
    with pytest.raises(ParameterError, match='tricycle'):
        load_vehicle(_write(tmp_path, doc))


def test_with_values_rechecks():
    p = load_vehicle('suv_table3_2')
    q = p.with_values(c_s=[0.0] * 4)
    np.testing.assert_array_equal(q['c_s'], np.zeros(4))
    np.testing.assert_array_equal(p['c_s'], [2500.0] * 4)  # the original is unchanged
    for bad, key in (({'m_s': -1.0}, 'm_s'), ({'k_s': [1.0, 2.0]}, 'k_s'),
                     ({'l_f': 1360.0}, 'l_f'), ({'k_roll': 1.0}, 'k_roll'),
                     ({'I_xz': 2000.0}, 'I_xz')):
        with pytest.raises(ParameterError) as info:
            p.with_values(**bad)
        assert key in str(info.value)


def test_missing_attribute_names_key():
    with pytest.raises(ParameterError, match="'t'"):
        load_vehicle('suv_table3_2')['t']

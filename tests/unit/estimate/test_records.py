"""Recorded measurements for the estimator (his.estimate.records) and ``his estimate``."""

import json
import math

import numpy as np
import pytest

from his.cli import main
from his.errors import ParameterError
from his.estimate.records import measurement_fields_to_channels, read_csv_channels
from his.mem.modes import MODE_NAMES
from his.sensors import write_measurement_csv

G = 9.80665


def _record(n=400):
    t = np.arange(n) * 1e-3
    rng = np.random.default_rng(0)
    ch = {f'deflection_{i}': 1e-5 * rng.standard_normal(n) for i in range(1, 5)}
    ch.update({f'hub_accel_{i}': 0.01 * rng.standard_normal(n) for i in range(1, 5)})
    ch.update(accel_vertical=0.002 * rng.standard_normal(n),
              roll_rate=1e-4 * rng.standard_normal(n), pitch_rate=1e-4 * rng.standard_normal(n))
    return t, ch


@pytest.mark.parametrize('level, what', [(1.0, 'in g'), (G, 'gravity not removed')])
def test_static_level_in_g_or_with_gravity_names_the_column(tmp_path, level, what):
    t, ch = _record()
    ch['hub_accel_3'] = ch['hub_accel_3'] + level
    path = tmp_path / 'bad.csv'
    write_measurement_csv(path, t, ch)
    with pytest.raises(ParameterError, match=f'column hub_accel_3.*{what}'):
        read_csv_channels(path)


def test_unknown_column_and_non_monotonic_time_name_the_column(tmp_path):
    path = tmp_path / 'x.csv'
    path.write_text('time_s,deflection_1,deflektion_2\n0,0,0\n0.001,0,0\n')
    with pytest.raises(ParameterError, match='deflektion_2'):
        read_csv_channels(path)
    path.write_text('time_s,deflection_1\n0,0\n0.002,0\n0.001,0\n')
    with pytest.raises(ParameterError, match='time_s does not increase'):
        read_csv_channels(path)


def test_message_fields_to_channels_invalid_flag_is_nan():
    f = {'deflection': [1, 2, 3, 4], 'deflection_valid': [True, False, True, True],
         'hub_accel': [0] * 4, 'hub_accel_valid': [True] * 4, 'accel_vertical': 0.5,
         'accel_vertical_valid': True, 'accel_lateral': 0.0, 'accel_lateral_valid': False,
         'accel_longitudinal': 0.0, 'accel_longitudinal_valid': True, 'roll_rate': 0.0,
         'roll_rate_valid': True, 'pitch_rate': 0.0, 'pitch_rate_valid': True,
         'circuit_pressure': [0, 0], 'circuit_pressure_valid': [False, False]}
    ch = measurement_fields_to_channels(f)
    assert ch['deflection_1'] == 1 and math.isnan(ch['deflection_2'])
    assert math.isnan(ch['accel_lateral']) and ch['accel_longitudinal'] == 0.0
    f['deflection'] = [1, 2, 3]
    with pytest.raises(ParameterError, match='deflection has 3 values'):
        measurement_fields_to_channels(f)


def test_his_estimate_json_per_sample(tmp_path, capsys):
    t, ch = _record(200)
    ch['deflection_2'][50:60] = np.nan
    path = tmp_path / 'rec.csv'
    write_measurement_csv(path, t, ch)
    assert main(['estimate', str(path), '--json']) == 0
    out = json.loads(capsys.readouterr().out)
    assert out['modes'] == list(MODE_NAMES)
    assert len(out['samples']) == 200
    s = out['samples'][100]
    assert len(s['q']) == 7 and len(s['q_dot']) == 7 and len(s['ratio']) == 7
    assert out['dropped']['deflection_2'] == 10
    assert main(['estimate', str(tmp_path / 'missing.csv')]) == 2

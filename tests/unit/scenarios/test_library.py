"""The scenario library: names, thesis values, templates, building, offline runs, his simulate.

Reference values: thesis Section 3.6.2 (bump a = 100 mm, b = 200 mm at 20/30/50 km/h),
3.6.3 (potholes a = -50 mm / b = 800 mm and a = -80 mm / b = 200 mm, left track,
100 km/h), 3.6.4 (120 km/h, 0.4 g for 4 s, steer in the last 2 s), 3.6.5 (fishhook
75 km/h; 10 mm out-of-phase sines at 1.28 / 13.88 Hz), eq 3.18 (Amp1 = -Amp2 = -0.55 Amp3
= 0.55 Amp4 = 0.02 m), eq 4.13 (A1 = -0.5 A2 = A3 = -0.5 A4 = 0.01 m, 2 Hz), 7.3.5
(cones 10 m apart, 30 km/h).
"""

import numpy as np
import pytest

from his.bag import BagReader
from his.cli import main as his_main
from his.errors import ParameterError
from his.scenarios import list_scenarios, load_scenario, run_scenario, scenario_from_mapping

CONTRACT = ('bump_20kmh', 'bump_30kmh', 'bump_50kmh', 'pothole_shallow_100kmh',
            'pothole_deep_100kmh', 'highway_exit_120kmh', 'brake_steer_80kmh',
            'brake_steer_120kmh', 'fishhook_75kmh', 'fishhook_75kmh_body_roll',
            'fishhook_75kmh_wheel_roll', 'slalom_30kmh', 'ground_excitation_2hz')


def test_every_contract_name_is_shipped():
    names = list_scenarios()
    for name in CONTRACT:
        assert name in names
        assert load_scenario(name).name == name
    assert 'iso8608_{road_class}_{speed_kmh}kmh' in names
    assert 'noise_articulation_{frequency_hz}hz' in names


@pytest.mark.parametrize('speed', [20, 30, 50])
def test_bumps(speed):
    sc = load_scenario(f'bump_{speed}kmh')
    assert sc.speed == pytest.approx(speed / 3.6)
    assert (sc.road['type'], sc.road['height_m'], sc.road['width_m'], sc.road['track']) == \
        ('bump', 0.1, 0.2, 'both')
    assert sc.driver is None


def test_potholes_left_track_100kmh():
    for name, a, b in (('pothole_shallow_100kmh', -0.05, 0.8),
                       ('pothole_deep_100kmh', -0.08, 0.2)):
        sc = load_scenario(name)
        assert sc.speed_kmh == pytest.approx(100.0)
        assert (sc.road['height_m'], sc.road['width_m'], sc.road['track']) == (a, b, 'left')


def test_brake_steer_scenarios():
    for name, v in (('highway_exit_120kmh', 120), ('brake_steer_120kmh', 120),
                    ('brake_steer_80kmh', 80)):
        sc = load_scenario(name)
        assert sc.speed_kmh == pytest.approx(v)
        d = sc.driver
        assert (d['type'], d['decel_g'], d['brake_s'], d['steer_lead_s']) == \
            ('brake_steer', 0.4, 4.0, 2.0)
        assert d['steer_deg'] == 30.0                               # Section 4.7.3


def test_fishhook_three_ways_and_slalom():
    base = load_scenario('fishhook_75kmh')
    assert base.road == {'type': 'flat'} and base.speed_kmh == pytest.approx(75.0)
    for name, f in (('fishhook_75kmh_body_roll', 1.28), ('fishhook_75kmh_wheel_roll', 13.88)):
        sc = load_scenario(name)
        assert sc.driver == base.driver
        assert sc.road['frequency_hz'] == f
        amp = np.array(sc.road['amplitude_m'])
        np.testing.assert_allclose(amp, [0.01, -0.01, 0.01, -0.01])   # left/right out of phase
    sl = load_scenario('slalom_30kmh')
    assert sl.speed_kmh == pytest.approx(30.0) and sl.driver['cone_spacing_m'] == 10.0


def test_fishhook_amplitude_is_nhtsa_6_5_delta_0_3g():
    """A = 6.5 delta_0.3g (NHTSA DOT HS 809 513): delta_0.3g gives 0.3 g steady at 50 mph."""
    from his.manoeuvre.calibrate import NHTSA_SPEED, steady_lateral_accel
    assert load_scenario('fishhook_75kmh').driver['amplitude_deg'] == 'nhtsa'
    car, _, driver, _, _ = load_scenario('fishhook_75kmh').build()
    delta = driver.amplitude / 6.5
    assert steady_lateral_accel(car, delta, NHTSA_SPEED) == pytest.approx(0.3 * 9.80665,
                                                                          rel=0.01)
    assert 60 < np.degrees(driver.amplitude) < 250         # an SUV's usual range


def test_ground_excitation_eq_4_13_and_noise_eq_3_18():
    a = np.array(load_scenario('ground_excitation_2hz').road['amplitude_m'])
    assert a[0] == pytest.approx(0.01) and -0.5 * a[1] == pytest.approx(0.01)
    assert a[2] == pytest.approx(0.01) and -0.5 * a[3] == pytest.approx(0.01)
    sc = load_scenario('noise_articulation_7hz')
    assert sc.road['frequency_hz'] == 7.0 and sc.road['noise_std_m'] > 0
    amp = np.array(sc.road['amplitude_m'])
    for value in (amp[0], -amp[1], -0.55 * amp[2], 0.55 * amp[3]):
        assert value == pytest.approx(0.02)
    assert load_scenario('noise_articulation_7hz').road['seed'] == \
        load_scenario('noise_articulation_21hz').road['seed']       # the same noise


def test_iso8608_template():
    sc = load_scenario('iso8608_D_65kmh')
    assert sc.name == 'iso8608_D_65kmh' and sc.speed_kmh == pytest.approx(65.0)
    assert sc.road['class'] == 'D'
    assert sc.road_config()['length_m'] == pytest.approx(65 / 3.6 * sc.duration + 20.0)
    car, road, driver, speed, duration = sc.build(model='7dof')
    z, _ = road.height(np.full(4, 40.0))
    assert np.all(np.abs(z) < 0.2) and np.any(z != 0)


def test_errors():
    with pytest.raises(ParameterError, match='unknown'):
        load_scenario('bump_25kmh')
    with pytest.raises(ParameterError, match='unknown'):
        load_scenario('iso8608_Z_80kmh')
    doc = {'name': 'x', 'speed_kmh': 20.0, 'duration_s': 1.0, 'road': {'type': 'flat'}}
    assert scenario_from_mapping(doc).speed == pytest.approx(20 / 3.6)
    for bad, match in (({'speed_kmh': -5.0}, 'speed_kmh'), ({'duration_s': 0.0}, 'duration'),
                       ({'wheels': 4}, 'unknown key'), ({'road': {'height_m': 0.1}}, 'type'),
                       ({'driver': 'fishhook'}, 'driver'), ({'dt_s': 0.5}, 'dt_s')):
        with pytest.raises(ParameterError, match=match):
            scenario_from_mapping({**doc, **bad})
    with pytest.raises(ParameterError, match='10dof'):
        load_scenario('fishhook_75kmh').build(model='7dof')
    with pytest.raises(ParameterError, match='model'):
        load_scenario('bump_20kmh').build(model='9dof')


def test_build_gives_the_contract_objects():
    from his.models.car10dof import Car10DOF
    car, road, driver, speed, duration = load_scenario('highway_exit_120kmh').build()
    assert isinstance(car, Car10DOF) and speed == pytest.approx(120 / 3.6) and duration == 6.0
    assert driver(3.0)[1] == pytest.approx(-0.4 * 9.80665)
    car, road, driver, speed, _ = load_scenario('pothole_deep_100kmh').build(dt=2e-3)
    assert callable(road.height) and driver is None


def test_run_scenario_on_both_models():
    """The same scenario drives the 7-DOF and the 10-DOF model; the MEM runs on each.

    (The small-motion agreement of the two models is the 10-DOF car's own test.)
    """
    a = run_scenario('bump_20kmh', dt=2e-3, duration=0.8, model='7dof')
    b = run_scenario('bump_20kmh', dt=2e-3, duration=0.8)
    assert len(a.mem) == len(b.mem) == 401 and b.has_planar and not a.has_planar
    for run in (a, b):                                    # eq 3.17 crest a under each wheel
        np.testing.assert_allclose(run.z_g.max(0), 0.1, rtol=0.02)
    for run in (a, b):
        e = run.mem.energy.max(0)
        # a bump under both tracks: no roll or articulation by left-right symmetry
        assert e[[0, 4, 6]].max() < 1e-6 * e.max()
        assert np.argmax(e) == 3                          # wheel bounce during the front hit
    assert b.mem_state.shape == (401, 14) and np.isfinite(b.mem.total).all()
    assert b.X.shape == (401,)                            # the trajectory's earth x (m)


def test_his_simulate_writes_a_bag(tmp_path, capsys):
    bag = tmp_path / 'run'
    assert his_main(['simulate', 'fishhook_75kmh', '--duration', '0.3', '--dt', '0.002',
                     '--out', str(bag), '--json']) == 0
    out = capsys.readouterr().out
    assert '"scenario": "fishhook_75kmh"' in out and '"bag_messages": 302' in out
    reader = BagReader(bag)
    assert reader.topics['/his/vehicle_state'].count == 151
    msgs = [m for _, _, m in reader.decoded(topics=['/his/vehicle_state'])]
    assert all(m.has_planar and m.model_id == '10dof' for m in msgs)
    assert msgs[-1].v_x == pytest.approx(75 / 3.6, rel=0.01)
    assert his_main(['simulate', '--list']) == 0
    assert 'bump_20kmh' in capsys.readouterr().out
    assert his_main(['simulate', 'no_such_scenario']) == 2


@pytest.mark.parametrize('road, key', [
    ({'type': 'bump', 'height_m': True}, 'road.height_m'),
    ({'type': 'bump', 'height_m': '0.1'}, 'road.height_m'),
    ({'type': 'sine', 'amplitude_m': [0.0, '0.01', 0.0, 0.0]}, 'road.amplitude_m'),
])
def test_scenario_refuses_booleans_and_quoted_numbers(tmp_path, road, key):
    import yaml
    path = tmp_path / 's.yaml'
    path.write_text(yaml.safe_dump({'name': 's', 'speed_kmh': 20.0, 'duration_s': 1.0,
                                    'road': road}))
    with pytest.raises(ParameterError, match=rf'{path}: {key} = .* expected a number'):
        load_scenario(path)


def test_scenario_file_with_a_duplicate_key_names_its_line(tmp_path):
    path = tmp_path / 's.yaml'
    path.write_text('name: s\nspeed_kmh: 20.0\nduration_s: 1.0\nspeed_kmh: 30.0\n'
                    'road: {type: flat}\n')
    with pytest.raises(ParameterError, match="line 4, column 1: duplicate key 'speed_kmh'"):
        load_scenario(path)

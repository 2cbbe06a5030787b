"""Rig excitation: mode patterns, limits, drop test, CSV profiles, the time-road view."""

import numpy as np
import pytest

from his.errors import ParameterError
from his.rig import excitation as ex
from his.rig.limits import G, RigLimits
from his.road.profiles import BumpRoad

DT = 1e-3


def test_mode_patterns_follow_iso8855_signs():
    # roll + = left side up (FL, RL are left); pitch + = nose down (fronts go down)
    s = ex.Sine(0.01, 2.0, cycles=4, fade_cycles=0.0)
    for mode, pat in (('bounce', [1, 1, 1, 1]), ('roll', [1, -1, 1, -1]),
                      ('pitch', [-1, -1, 1, 1]), ('articulation', [1, -1, -1, 1])):
        z, zd = ex.ModeExcitation(mode, s)(0.125)     # quarter period: sin = 1
        np.testing.assert_allclose(z, 0.01 * np.array(pat), atol=1e-12)
    with pytest.raises(ParameterError, match='mode'):
        ex.ModeExcitation('heave', s)


def test_sine_velocity_is_the_derivative_of_position():
    s = ex.Sine(0.02, 3.0, cycles=6, fade_cycles=1.0)
    t = np.linspace(0.01, s.duration - 0.01, 500)
    x = np.array([s(tk)[0] for tk in t])
    v = np.array([s(tk)[1] for tk in t])
    h = 1e-6
    v_num = np.array([(s(tk + h)[0] - s(tk - h)[0]) / (2 * h) for tk in t])
    np.testing.assert_allclose(v, v_num, atol=1e-6)
    assert s(0.0) == (0.0, 0.0) and abs(x).max() <= 0.02


def test_frequency_band_enforced():
    for f in (0.05, 61.0):       # Table 6.2: 0.1-60 Hz
        with pytest.raises(ParameterError, match='frequency'):
            ex.Sine(0.001, f)
    with pytest.raises(ParameterError, match='frequency'):
        ex.HalfSine(0.01, width_s=10.0)        # 1 / (2 T) = 0.05 Hz


def test_check_limits_refuses_and_fit_scales():
    # 50 mm at 2 Hz: v = 2 pi f A = 0.63 m/s > 0.4 m/s (Table 6.2)
    exc = ex.Excitation(ex.ModeExcitation('bounce', ex.Sine(0.05, 2.0, cycles=4)))
    with pytest.raises(ParameterError, match='velocity'):
        ex.check_limits(exc)
    msg = ex.fit_to_limits(exc)
    assert 'scaled' in msg
    px, pv, pa = ex.check_limits(exc)
    assert pv.max() <= 0.4 and px.max() <= 0.076


@pytest.mark.parametrize('mode', ['bounce', 'roll', 'pitch', 'articulation'])
@pytest.mark.parametrize('f', [0.5, 10.0, 60.0])
def test_fitted_mode_sines_stay_within_every_limit(mode, f):
    exc = ex.Excitation(ex.ModeExcitation(mode, ex.Sine(0.07, f, cycles=3)),
                        lateral=ex.Sine(0.03, f, cycles=3), yaw=ex.Sine(0.01, f, cycles=3))
    ex.fit_to_limits(exc, vehicle_mass_kg=2000.0)
    px, pv, pa = ex.peaks(exc)
    a_max, _ = RigLimits().actuator_accel_limits(2000.0)
    assert px.max() <= 0.076 and pv.max() <= 0.4 and np.all(pa <= a_max)


def test_lateral_and_yaw_channels_from_their_own_profiles():
    lat, yaw = ex.Sine(0.01, 1.0, cycles=2), ex.HalfSine(0.005, 0.5, start_s=0.2)
    exc = ex.Excitation(None, lat, yaw, lever_front_m=1.2, lever_rear_m=1.6)
    for t in (0.1, 0.3, 0.45, 1.5):
        x, v = exc(t)
        y, yd = lat(t)
        p, pd = yaw(t)
        np.testing.assert_allclose(x[4:], [y + 1.2 * p, y - 1.6 * p])
        np.testing.assert_allclose(v[4:], [yd + 1.2 * pd, yd - 1.6 * pd])
        assert np.all(x[:4] == 0)
    # in phase = lateral only; out of phase = yaw only (thesis 6.2)
    only_yaw = ex.Excitation(None, None, ex.Sine(0.01, 1.0, cycles=2), 1.0, 1.0)
    x, _ = only_yaw(0.25)
    assert x[4] == pytest.approx(-x[5])


def test_drop_test_profile():
    d = ex.DropTest('roll', height_m=0.05, rise_s=1.0, hold_s=0.5, settle_s=1.0)
    z, _ = d(1.2)                                    # held on the blocks
    np.testing.assert_allclose(z, [0.05, 0, 0.05, 0])    # left side (FL, RL) raised
    z_end, v_end = d(d.duration)
    np.testing.assert_allclose(z_end, 0.0, atol=1e-12)
    np.testing.assert_allclose(v_end, 0.0)
    px, pv, pa = ex.check_limits(ex.Excitation(d))
    assert pv.max() == pytest.approx(0.4, rel=1e-3)   # drops at the rig's top speed
    # initial fall at g (a tyre rolling off a block): v = g t just after the drop
    t = d.t_drop + 0.01
    assert -d(t)[1][0] == pytest.approx(G * 0.01, rel=1e-6)
    # the fall covers the block height: position continuous at the end of the drop
    assert d(d.t_drop + d.drop_time - 1e-9)[0][0] == pytest.approx(0.0, abs=1e-6)
    assert ex.DropTest('pitch').mask.tolist() == [1, 1, 0, 0]
    with pytest.raises(ParameterError, match='group'):
        ex.DropTest('yaw')


def test_road_profile_and_time_road_view():
    wx, wy = np.array([1.2, 1.2, -1.5, -1.5]), np.array([0.8, -0.8, 0.8, -0.8])
    road = BumpRoad(wx, wy, height=0.05, width=2.0, speed=2.0, start=0.5)
    exc = ex.Excitation(ex.RoadExcitation(road, 4.0))
    ex.check_limits(exc)
    tr = ex.ExcitationRoad(exc)
    for t in (0.3, 0.8, 2.0):
        z, zd = tr(t)
        np.testing.assert_allclose(z, road(t)[0])
        np.testing.assert_allclose(zd, road(t)[1])
        assert z.shape == (4,) and zd.shape == (4,)
    assert tr.end_time() == 4.0


def test_from_config():
    exc, warn = ex.excitation_from_config({'type': 'sine', 'mode': 'roll', 'amplitude_m': 0.01,
                                           'frequency_hz': 1.5, 'cycles': 3,
                                           'yaw_amplitude_rad': 0.002, 'yaw_frequency_hz': 1.5})
    assert warn == '' and exc.duration == pytest.approx(2.0)
    assert ex.excitation_from_config({'type': 'none'}) == (None, '')
    with pytest.raises(ParameterError, match='velocity'):
        ex.excitation_from_config({'type': 'sine', 'amplitude_m': 0.07, 'frequency_hz': 5.0})
    exc, warn = ex.excitation_from_config({'type': 'sine', 'amplitude_m': 0.07,
                                           'frequency_hz': 5.0, 'fit': 'scale'})
    assert 'scaled' in warn
    with pytest.raises(ParameterError, match='type'):
        ex.excitation_from_config({'type': 'chirp'})


def test_csv_profile(tmp_path):
    f = tmp_path / 'p.csv'
    f.write_text('# a comment\ntime_s,post_fl,lateral_m,yaw_rad\n0,0,0,0\n1,0.01,0.002,0\n'
                 '2,0.0,0,0.001\n')
    exc = ex.load_csv(f, lever_front_m=1.0, lever_rear_m=2.0)
    x, v = exc(0.5)
    np.testing.assert_allclose(x[:4], [0.005, 0, 0, 0])
    np.testing.assert_allclose(v[:4], [0.01, 0, 0, 0])
    np.testing.assert_allclose(x[4:], [0.001, 0.001])
    x, _ = exc(1.5)
    np.testing.assert_allclose(x[4:], [0.001 + 0.0005, 0.001 - 2 * 0.0005])
    x, v = exc(5.0)                      # holds the end value
    np.testing.assert_allclose(v, 0)
    assert exc.duration == 2.0
    ex.check_limits(exc)


@pytest.mark.parametrize('text, match', [
    ('', 'empty'),
    ('post_fl\n0\n1\n', 'time_s'),
    ('time_s,post_xx\n0,0\n1,0\n', 'unknown'),
    ('time_s,post_fl\n0,0\n', 'two data rows'),
    ('time_s,post_fl\n0,0\n1,abc\n', r'line 3, column post_fl'),
    ('time_s,post_fl\n0,0\n1\n', 'fields'),
    ('time_s,post_fl\n0,0\n0,1\n', 'increase'),
    ('time_s,post_fl\n0,0\n1,nan\n', 'not finite'),
])
def test_malformed_csv(tmp_path, text, match):
    f = tmp_path / 'bad.csv'
    f.write_text(text)
    with pytest.raises(ParameterError, match=match):
        ex.load_csv(f)


def test_csv_beyond_limits_refused(tmp_path):
    f = tmp_path / 'big.csv'
    f.write_text('time_s,post_rr\n0,0\n0.1,0.1\n')     # 100 mm > 76 mm, 1 m/s > 0.4 m/s
    with pytest.raises(ParameterError, match='post_rr'):
        ex.check_limits(ex.load_csv(f))
    with pytest.raises(ParameterError, match='not found'):
        ex.load_csv(tmp_path / 'missing.csv')


@pytest.mark.parametrize('group, mode', [('bounce', 'body_bounce'), ('roll', 'body_roll'),
                                         ('pitch', 'body_pitch')])
def test_drop_test_excites_its_mode_through_the_time_road(group, mode):
    # thesis 7.2.3: dropping all four tyres excites bounce, one side roll (and, by the same
    # reasoning, one axle pitch). The 7-DOF plant is driven by the generator's time road;
    # the free decay after the drop is dominated by that mode's MEM energy (Ch 3).
    from his.mem import MODE_NAMES, MotionModeEnergy
    from his.models import build_model
    from his.params import load_vehicle
    from his.sim.plant import simulate
    model = build_model(load_vehicle())
    d = ex.DropTest(group, height_m=0.05, rise_s=1.5, hold_s=1.5, settle_s=1.5)
    run = simulate(model, ex.ExcitationRoad(ex.Excitation(d)), d.duration, 2e-3)
    after = run['t'] > d.t_drop + d.drop_time + 0.05
    res = MotionModeEnergy(model).compute(run['X'][after], run['z_g'][after])
    share = res.energy.sum(0) / res.energy.sum()
    assert MODE_NAMES[int(np.argmax(share))] == mode
    assert share.max() > 0.5


def test_road_from_config_follows_the_his_road_profile():
    from his.models import build_model
    from his.params import load_vehicle
    from his.road.profiles import BumpRoad
    model = build_model(load_vehicle())
    cfg = {'type': 'road', 'road_type': 'bump', 'road_height_m': 0.04, 'road_width_m': 1.0,
           'road_speed_mps': 1.0, 'road_start_m': 0.5, 'duration_s': 6.0}
    exc, warn = ex.excitation_from_config(cfg, model=model)
    ref = BumpRoad(model.wheel_x, model.wheel_y, height=0.04, width=1.0, speed=1.0, start=0.5)
    for t in (0.7, 1.0, 3.9):
        np.testing.assert_allclose(exc(t)[0][:4], ref(t)[0])
    assert warn == '' and exc.duration == 6.0
    with pytest.raises(ParameterError, match='model'):
        ex.excitation_from_config(cfg)
    # a 100 mm bump at 20 km/h (Section 3.6.2) is beyond the rig: refused or scaled
    big = dict(cfg, road_height_m=0.1, road_width_m=0.2, road_speed_mps=20 / 3.6)
    with pytest.raises(ParameterError, match='limit'):
        ex.excitation_from_config(big, model=model)
    exc, warn = ex.excitation_from_config(dict(big, fit='scale'), model=model)
    assert 'scaled' in warn


def test_live_command_road_rejects_set_points_beyond_the_rig():
    """Found by tests/fuzz/test_plant_node.py: finite but absurd RigCommand set-points
    (8.6 m, 44 m) were held, and the 10-DOF car under them left its validity (forward speed
    negative, then a non-finite state) and plant_node exited 2. A set-point beyond the
    Table 6.2 stroke (76 mm) or velocity (0.4 m/s) is now rejected before the dynamics,
    and the last good one stays held."""
    road = ex.LiveCommandRoad()
    good = [0.076, -0.076, 0.0, 0.01]
    road.set(good, [0.4, -0.4, 0.0, 0.0])                  # at the limits: accepted
    for z, zd in (([8.56, 0, 0, 0], None), ([0, 0, 0, 1e154], None),
                  ([0, 0, 0, 0], [0, 0, 49.7, 0]), ([0.0761, 0, 0, 0], None)):
        with pytest.raises(ParameterError, match='beyond the rig'):
            road.set(z, zd)
    z, zd = road(0.0)
    np.testing.assert_array_equal(z, good)
    np.testing.assert_array_equal(zd, [0.4, -0.4, 0.0, 0.0])
    narrow = ex.LiveCommandRoad(RigLimits(displacement_m=0.05))
    with pytest.raises(ParameterError, match='beyond the rig'):
        narrow.set([0.06, 0, 0, 0])

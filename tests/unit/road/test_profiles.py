"""Road inputs: the isolated irregularity of thesis eq 3.17 and the sines of eq 3.18.

Reference values: eq 3.17 with a = 100 mm, b = 200 mm (Section 3.6.1); the Table 3.2
wheelbase l_f + l_r = 1.36 + 1.43 m for the front-to-rear delay.
"""

import numpy as np
import pytest

from his.errors import ParameterError
from his.models import build_model
from his.params import load_vehicle
from his.road import BumpRoad, FlatRoad, SineRoad, bump_profile


def test_bump_profile_eq_3_17():
    a, b = 0.1, 0.2                                  # Section 3.6.1
    x = np.linspace(-0.1, 0.3, 401)
    r, slope = bump_profile(x, a, b)
    inside = (x >= 0) & (x <= b)
    np.testing.assert_allclose(r[inside], 0.5 * a * (1 - np.cos(2 * np.pi * x[inside] / b)),
                               rtol=1e-14, atol=1e-17)
    assert (r[~inside] == 0).all() and (slope[~inside] == 0).all()
    peak, _ = bump_profile(b / 2, a, b)
    assert peak == pytest.approx(a, rel=1e-15)
    assert r.max() == pytest.approx(a, rel=1e-12)
    assert bump_profile(0.0, a, b)[0] == 0.0
    assert bump_profile(b, a, b)[0] == pytest.approx(0.0, abs=1e-17)
    # slope = d/dx of eq 3.17 = pi a / b sin(2 pi x / b); check by central differences
    h = 1e-7
    xs = np.array([0.01, 0.05, 0.1, 0.13, 0.19])
    fd = (bump_profile(xs + h, a, b)[0] - bump_profile(xs - h, a, b)[0]) / (2 * h)
    np.testing.assert_allclose(bump_profile(xs, a, b)[1], fd, rtol=1e-6, atol=1e-8)
    assert bump_profile(b / 4, a, b)[1] == pytest.approx(np.pi * a / b, rel=1e-14)


def test_pothole_is_negative_bump():
    x = np.linspace(0, 0.2, 11)
    r, s = bump_profile(x, 0.1, 0.2)
    rp, sp = bump_profile(x, -0.1, 0.2)
    np.testing.assert_array_equal(rp, -r)
    np.testing.assert_array_equal(sp, -s)


@pytest.fixture(scope='module')
def suv():
    return build_model(load_vehicle('suv_table3_2'))


def _first_contact(road, t):
    z = np.array([road(ti)[0] for ti in t])
    return np.array([t[np.flatnonzero(z[:, i] != 0)[0]] for i in range(z.shape[1])]), z


def test_rear_wheels_meet_bump_a_wheelbase_later(suv):
    v, start = 10.0, 1.0
    road = BumpRoad(suv.wheel_x, suv.wheel_y, height=0.1, width=0.2, speed=v, start=start)
    t = np.arange(0.0, 1.0, 1e-4)
    t0, z = _first_contact(road, t)
    wheelbase = 1.36 + 1.43                      # Table 3.2
    np.testing.assert_allclose(t0[:2], start / v, atol=2e-4)
    np.testing.assert_allclose(t0[2:] - t0[:2], wheelbase / v, atol=2e-4)
    # each wheel sees the whole eq 3.17 profile, peak a at b / 2 past contact
    for i, tc in enumerate((start / v, start / v, start / v + wheelbase / v, start / v
                            + wheelbase / v)):
        assert road(tc + 0.1 / v)[0][i] == pytest.approx(0.1, rel=1e-12)
        _, rate = road(tc + 0.05 / v)
        assert rate[i] == pytest.approx(np.pi * 0.1 / 0.2 * v, rel=1e-12)  # slope * v
    assert road.end_time == pytest.approx((start + wheelbase + 0.2) / v, rel=1e-14)
    assert (np.array(road(road.end_time + 1e-6)[0]) == 0).all()


def test_track_selection(suv):
    kw = dict(height=0.1, width=0.2, speed=5.0, start=0.0)
    t = 0.1 / 5.0                                # front wheels at the bump crest
    for track, hit in (('left', [1, 0, 1, 0]), ('right', [0, 1, 0, 1]),
                       ('both', [1, 1, 1, 1])):
        road = BumpRoad(suv.wheel_x, suv.wheel_y, track=track, **kw)
        z, _ = road(t)
        np.testing.assert_array_equal(z[:2] > 0, np.array(hit[:2], bool))
        z, _ = road(t + (1.36 + 1.43) / 5.0)
        np.testing.assert_array_equal(z[2:] > 0, np.array(hit[2:], bool))


def test_track_side_needs_wheels_on_that_side():
    half = build_model(load_vehicle('pitch_half_car_table4_1'))
    with pytest.raises(ParameterError, match='left'):
        BumpRoad(half.wheel_x, half.wheel_y, height=0.1, width=0.2, speed=5.0, track='left')


@pytest.mark.parametrize('bad,key', [
    (dict(height=0.0), 'height'), (dict(height=0.6), 'height'), (dict(height=np.nan), 'height'),
    (dict(width=0.0), 'width'), (dict(width=25.0), 'width'), (dict(speed=0.0), 'speed'),
    (dict(speed=-5.0), 'speed'), (dict(speed=100.0), 'speed'), (dict(start=-1.0), 'start'),
    (dict(track='middle'), 'middle'),
])
def test_bad_bump_inputs(suv, bad, key):
    kw = dict(height=0.1, width=0.2, speed=5.0, start=1.0, track='both')
    kw.update(bad)
    with pytest.raises(ParameterError, match=key):
        BumpRoad(suv.wheel_x, suv.wheel_y, **kw)


def test_flat_road():
    z, zd = FlatRoad(4)(3.0)
    assert z.shape == zd.shape == (4,)
    assert not z.any() and not zd.any()


def test_sine_road_eq_3_18():
    amp, f, ph = np.array([0.01, 0.02, 0.03, 0.04]), 2.0, np.array([0.0, 0.5, 1.0, 1.5])
    road = SineRoad(amp, f, ph)
    for t in (0.0, 0.1, 0.37):
        z, zd = road(t)
        np.testing.assert_allclose(z, amp * np.sin(2 * np.pi * f * t + ph), rtol=1e-14)
        np.testing.assert_allclose(zd, amp * 2 * np.pi * f * np.cos(2 * np.pi * f * t + ph),
                                   rtol=1e-14)


def _sample(road, t):
    return np.array([road(ti)[0] for ti in t])


def test_sine_road_noise_reproducible_for_a_seed():
    t = np.arange(0.0, 0.2, 5e-4)
    kw = dict(amplitude=[0.01] * 4, frequency=1.0, noise_std=0.002, dt=1e-3)
    a, b = _sample(SineRoad(seed=5, **kw), t), _sample(SineRoad(seed=5, **kw), t)
    c = _sample(SineRoad(seed=6, **kw), t)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)
    # zero-order hold: the noise changes only at multiples of dt
    noise = a - 0.01 * np.sin(2 * np.pi * t)[:, None]
    np.testing.assert_allclose(noise[0::2], noise[1::2], atol=1e-15)
    assert 0.001 < noise.std() < 0.004


@pytest.mark.parametrize('bad', [
    dict(amplitude=[0.3, 0.0, 0.0, 0.0]), dict(amplitude=[np.nan] * 4),
    dict(frequency=-1.0), dict(frequency=200.0), dict(phase=[0.0, 1.0]),
    dict(noise_std=-0.1), dict(dt=0.0), dict(amplitude=[[0.01, 0.01], [0.01, 0.01]]),
])
def test_bad_sine_inputs(bad):
    kw = dict(amplitude=[0.01] * 4, frequency=1.0)
    kw.update(bad)
    with pytest.raises(ParameterError):
        SineRoad(**kw)


def test_sine_noise_std_wrong_length_is_parameter_error():
    with pytest.raises(ParameterError):
        SineRoad([0.01] * 4, 1.0, noise_std=[0.001, 0.001])


def test_bump_position_road_equals_time_road_at_constant_speed(suv):
    """height(s) is the position contract; road(t) = height(v t), z_dot = v dz/ds."""
    v, start = 8.0, 0.7
    timed = BumpRoad(suv.wheel_x, suv.wheel_y, height=0.1, width=0.2, speed=v, start=start)
    placed = BumpRoad(suv.wheel_x, suv.wheel_y, height=0.1, width=0.2, start=start)
    for t in np.arange(0.0, 0.6, 0.013):
        z, zd = timed(t)
        zs, dzs = placed.height(np.full(4, v * t))
        np.testing.assert_array_equal(z, zs)
        np.testing.assert_allclose(zd, v * dzs, rtol=1e-15, atol=0)
    # each wheel sees eq 3.17 at its own travelled distance: the rear wheels a wheelbase on
    s = np.array([start + 0.1, start + 0.05, start + 0.1 + 2.79, 0.0])
    z, dz = placed.height(s)
    np.testing.assert_allclose(z, [0.1, 0.05, 0.1, 0.0], rtol=1e-12, atol=1e-15)
    assert dz[1] == pytest.approx(np.pi * 0.1 / 0.2, rel=1e-12)   # pi a / b at x = b / 4
    assert placed.end_distance == pytest.approx(start + 2.79 + 0.2, rel=1e-14)
    assert placed.end_time is None
    with pytest.raises(ParameterError, match='height'):
        placed(0.1)


def test_pothole_on_the_left_track_is_a_negative_eq_3_17(suv):
    """Section 3.6.3: pothole a = -50 mm, b = 800 mm along the left track."""
    road = BumpRoad(suv.wheel_x, suv.wheel_y, height=-0.05, width=0.8, start=1.0, track='left')
    z, _ = road.height(np.full(4, 1.4))
    np.testing.assert_allclose(z[[0, 2]], [-0.05, 0.0], rtol=1e-12)
    assert z[1] == 0 and z[3] == 0
    z, _ = road.height(np.full(4, 1.4 + 2.79))
    assert z[2] == pytest.approx(-0.05, rel=1e-12) and z[3] == 0

"""ISO 8608 random roads: PSD level per class, waviness, left/right coherence, wheel delay.

Reference values: ISO 8608:2016 Table 1 (geometric-mean G_d(n0) of classes A-E at
n0 = 0.1 cycles/m: 16, 64, 256, 1024, 4096 x 1e-6 m^3; class bounds a factor 2 either side;
waviness w = 2). The coherence model is checked against a direct numerical integration
(scipy.integrate.quad) of the isotropic 2-D spectrum it is derived from (Dodds & Robson 1973).
Table 3.2 geometry: l_f + l_r = 2.79 m wheelbase, half track 0.575 m.
"""

import numpy as np
import pytest
from scipy import integrate, signal

from his.errors import ParameterError
from his.road import Iso8608Road, road_from_config
from his.road.iso8608 import CLASS_BOUNDS, CLASS_GD_N0, coherence, psd

WX = np.array([1.36, 1.36, -1.43, -1.43])        # Table 3.2: l_f, l_r
WY = np.array([0.575, -0.575, 0.575, -0.575])    # Table 3.2: t_f, t_r
WHEELBASE = 1.36 + 1.43
ISO_TABLE1 = {'A': 16e-6, 'B': 64e-6, 'C': 256e-6, 'D': 1024e-6, 'E': 4096e-6}


def _welch(road, track, length, fs=20.0, nperseg=4096):
    x = np.arange(0.0, length, 1 / fs)
    z, _ = road.profile(x, track)
    return signal.welch(z, fs=fs, nperseg=nperseg)          # one-sided PSD, m^2/(cycles/m)


def test_class_table_is_iso_8608():
    for c, g in ISO_TABLE1.items():
        assert CLASS_GD_N0[c] == pytest.approx(g, rel=1e-12)
        lo, hi = CLASS_BOUNDS[c]
        assert hi == pytest.approx(2 * g)
        assert lo == (0.0 if c == 'A' else pytest.approx(g / 2))
    assert psd(0.1, 'C') == pytest.approx(256e-6)
    assert psd(1.0, 'C') == pytest.approx(256e-6 * 0.01)     # (n/n0)^-2


@pytest.mark.parametrize('road_class', list('ABCDE'))
def test_psd_level_and_waviness_per_class(road_class):
    length = 4000.0
    road = Iso8608Road(WX, WY, road_class=road_class, length_m=length, seed=11, fade_m=0.0)
    for track in ('left', 'right'):
        n, P = _welch(road, track, length)
        band = (n >= 0.02) & (n <= 2.0)
        slope, icpt = np.polyfit(np.log(n[band] / 0.1), np.log(P[band]), 1)
        assert slope == pytest.approx(-2.0, abs=0.1), track           # waviness w = 2
        # G_d(n0) estimated with w fixed at 2: geometric mean of P(n) (n/n0)^2 over the band
        gd = np.exp(np.mean(np.log(P[band] * (n[band] / 0.1) ** 2)))
        assert gd == pytest.approx(ISO_TABLE1[road_class], rel=0.15), track
        lo, hi = CLASS_BOUNDS[road_class]
        assert lo < gd < hi


def test_variance_is_the_integral_of_the_psd():
    road = Iso8608Road(WX, WY, road_class='D', length_m=1000.0, seed=3, fade_m=0.0)
    # discrete sum of A_k^2 / 2 = integral of G_d over the band (dn -> 0)
    n1, n2 = road.band
    expected = 1024e-6 * 0.1 ** 2 * (1 / n1 - 1 / n2)
    assert np.sum(road.amplitude_k ** 2) / 2 == pytest.approx(expected, rel=0.05)


def test_isotropic_coherence_function_matches_its_integral_definition():
    B = 1.15
    for n in (0.01, 0.05, 0.1, 0.3, 1.0):
        # cross / auto spectrum of two tracks B apart on a surface with 2-D spectrum
        # ~ |kappa|^-3 (isotropic, w = 2): int cos(2 pi m B) S2 dm / int S2 dm
        def s2(m, n=n):
            return (n * n + m * m) ** -1.5
        num = integrate.quad(s2, 0, np.inf, weight='cos', wvar=2 * np.pi * B)[0]
        den = integrate.quad(s2, 0, np.inf)[0]
        assert coherence(n, B) == pytest.approx(num / den, rel=1e-6, abs=1e-9)
    assert coherence(1e-6, B) == pytest.approx(1.0, abs=1e-4)
    g = coherence(np.linspace(0.01, 3, 50), B)
    assert np.all(np.diff(g) < 0) and g[-1] < 1e-3


def test_left_right_coherence_follows_the_model():
    length = 6000.0
    road = Iso8608Road(WX, WY, road_class='C', length_m=length, seed=5, fade_m=0.0)
    x = np.arange(0.0, length, 0.05)
    zl, _ = road.profile(x, 'left')
    zr, _ = road.profile(x, 'right')
    n, C = signal.coherence(zl, zr, fs=20.0, nperseg=4096)
    # Welch averages over 2 * 6000/204.8 - 1 ~ 57 segments: bias ~ 1/57, spread ~ 0.1
    for nc in (0.03, 0.08, 0.15, 0.3):
        sel = (n > nc * 0.8) & (n < nc * 1.25)
        assert C[sel].mean() == pytest.approx(np.mean(coherence(n[sel], 1.15) ** 2), abs=0.1)
    assert C[(n > 1.0) & (n < 2.0)].mean() < 0.06               # short waves: independent
    same = Iso8608Road(WX, WY, road_class='C', length_m=100.0, seed=5, coherence_model='identical')
    np.testing.assert_array_equal(same.z_grid[0], same.z_grid[1])
    indep = Iso8608Road(WX, WY, road_class='C', length_m=length, seed=5,
                        coherence_model='independent', fade_m=0.0)
    _, Ci = signal.coherence(*(indep.profile(x, t)[0] for t in ('left', 'right')), fs=20.0,
                             nperseg=4096)
    assert Ci[(n > 0.02) & (n < 0.3)].mean() < 0.06


def test_rear_wheels_follow_the_fronts_a_wheelbase_later():
    road = Iso8608Road(WX, WY, road_class='C', length_m=200.0, seed=2)
    for s in (5.0, 17.3, 120.0):
        z, dz = road.height(np.full(4, s))
        zb, dzb = road.height(np.full(4, s + WHEELBASE))
        np.testing.assert_allclose(z[:2], zb[2:], atol=1e-15)     # left/right, front -> rear
        np.testing.assert_allclose(dz[:2], dzb[2:], atol=1e-13)
        zl, _ = road.profile(s, 'left')
        assert z[0] == pytest.approx(float(zl), abs=1e-15)
    z, _ = road.height(np.zeros(4))
    assert not z.any()                                            # faded in: a level start
    z, _ = road.height(np.full(4, 1.0))
    assert np.all(z[2:] == 0)                                     # rear not on the road yet


def test_slope_is_the_derivative_of_the_elevation_and_time_road_scales_it():
    road = Iso8608Road(WX, WY, road_class='E', length_m=100.0, seed=4, speed=20.0)
    s = np.array([7.123, 7.5, 31.01, 60.0])
    h = 1e-6
    fd = (road.height(s + h)[0] - road.height(s - h)[0]) / (2 * h)
    np.testing.assert_allclose(road.height(s)[1], fd, rtol=1e-5, atol=1e-8)
    # Hermite interpolant through the exact sum-of-sines grid values
    np.testing.assert_allclose(road.profile(road.x_grid[:500], 'right')[0], road.z_grid[1, :500],
                               atol=1e-15)
    z, zd = road(1.5)
    zs, dzs = road.height(np.full(4, 30.0))
    np.testing.assert_allclose(z, zs, atol=0)
    np.testing.assert_allclose(zd, 20.0 * dzs, rtol=1e-14)


def test_seed_reproducible():
    a = Iso8608Road(WX, WY, road_class='B', length_m=50.0, seed=9)
    b = Iso8608Road(WX, WY, road_class='B', length_m=50.0, seed=9)
    c = Iso8608Road(WX, WY, road_class='B', length_m=50.0, seed=10)
    np.testing.assert_array_equal(a.z_grid, b.z_grid)
    assert not np.allclose(a.z_grid, c.z_grid)


def test_from_config_and_errors():
    class Model:
        wheel_x, wheel_y, n_wheels = WX, WY, 4
    road = road_from_config({'type': 'iso8608', 'class': 'A', 'length_m': 30.0, 'seed': 1,
                             'speed_mps': 10.0}, Model, 1e-3)
    assert road.road_class == 'A' and road.gd_n0 == 16e-6
    with pytest.raises(ParameterError, match='exhausted'):
        road.height(np.full(4, 31.0))
    with pytest.raises(ParameterError, match='unknown keys'):
        road_from_config({'type': 'iso8608', 'clas': 'A'}, Model, 1e-3)
    for bad, key in ((dict(road_class='Z'), 'class'), (dict(length_m=-1.0), 'length'),
                     (dict(waviness=5.0), 'waviness'), (dict(dx_m=0.5), 'dx_m'),
                     (dict(coherence_model='ammon'), 'coherence'),
                     (dict(speed=-3.0), 'speed'), (dict(band=(1.0, 0.5)), 'band')):
        with pytest.raises(ParameterError, match=key):
            Iso8608Road(WX, WY, **{'length_m': 20.0, **bad})
    with pytest.raises(ParameterError, match='both tracks'):
        Iso8608Road(WX, np.abs(WY), length_m=20.0)
    with pytest.raises(ParameterError, match='height'):
        Iso8608Road(WX, WY, length_m=20.0)(0.1)                   # no speed: position only

"""The causal Savitzky-Golay rate on jittered stamps (his.nn.features.SavGolRate.step).

With unequal sample intervals the filter fits the polynomial to the actual stamps. The
closed-form slope (cofactors of the 3x3 Gram matrix for order 2, normal equations else)
must equal an independent least-squares fit (numpy lstsq, SVD) of the same window, and be
exact for a polynomial of the filter's order.
"""

import numpy as np
import pytest

from his.nn.features import SavGolRate


@pytest.mark.parametrize('order', [1, 2, 3])
def test_jittered_rate_equals_lstsq_fit(order):
    rng = np.random.default_rng(order)
    window = 25
    f = SavGolRate(window, order, 2)
    t = np.cumsum(1e-3 * (1.0 + 0.05 * rng.standard_normal(200)))
    x = np.c_[np.sin(7.0 * t), np.cos(3.0 * t)]
    f.step(x[0], 0.0)                                # starts the history at sample 0
    for k in range(1, len(t)):
        dt = t[k] - t[k - 1]
        rate = f.step(x[k], dt)
        m = min(k + 1, window)
        tk, h = t[k + 1 - m:k + 1], x[k + 1 - m:k + 1]
        V = np.vander((tk - tk[-1]) / dt, min(order, m - 1) + 1, increasing=True)
        ref = np.linalg.lstsq(V, h, rcond=None)[0][1] / dt
        np.testing.assert_allclose(rate, ref, rtol=1e-9, atol=1e-9 * np.abs(ref).max())


def test_jittered_rate_exact_for_a_quadratic():
    rng = np.random.default_rng(7)
    f = SavGolRate(25, 2, 1)
    t = np.cumsum(1e-3 * (1.0 + 0.1 * rng.standard_normal(60)))
    x = 0.3 + 2.0 * t - 40.0 * t ** 2                # d/dt = 2 - 80 t
    f.step(x[:1], 0.0)
    for k in range(1, len(t)):
        rate = f.step(x[k:k + 1], t[k] - t[k - 1])
    assert rate[0] == pytest.approx(2.0 - 80.0 * t[-1], rel=1e-9)


@pytest.mark.parametrize('window, order', [(25, 2), (61, 3)])
def test_jittered_second_derivative_equals_lstsq_fit(window, order):
    """accel=True on jittered stamps: twice the tau^2 coefficient of the same least-squares
    fit (numpy lstsq, SVD), and the slope still the tau coefficient."""
    rng = np.random.default_rng(window)
    f = SavGolRate(window, order, 2, accel=True)
    t = np.cumsum(1e-3 * (1.0 + 0.05 * rng.standard_normal(300)))
    x = np.c_[np.sin(7.0 * t), np.cos(3.0 * t)]
    f.step(x[0], 0.0)
    for k in range(1, len(t)):
        dt = t[k] - t[k - 1]
        rate = f.step(x[k], dt)
        m = min(k + 1, window)
        tk, h = t[k + 1 - m:k + 1], x[k + 1 - m:k + 1]
        deg = min(order, m - 1)
        coef = np.linalg.lstsq(np.vander((tk - tk[-1]) / dt, deg + 1, increasing=True), h,
                               rcond=None)[0]
        np.testing.assert_allclose(rate, coef[1] / dt, rtol=1e-8,
                                   atol=1e-9 * np.abs(coef[1] / dt).max())
        ref = 2.0 * coef[2] / dt ** 2 if deg >= 2 else np.zeros(2)
        np.testing.assert_allclose(f.accel, ref, rtol=1e-6, atol=1e-6 * np.abs(ref).max() + 1e-9)

"""The estimator's Kalman filter (his.estimate.kalman) against independent computations.

References:
- the steady-state gain against python-control's ``dlqe`` (which solves the DARE through
  slycot SB02OD when slycot is present, not scipy);
- the time-varying filter against the batch Gaussian conditional (the joint covariance of
  all states and measurements built by direct summation, then ``E[x_N | y_0..y_N]``): for a
  linear Gaussian model the Kalman filter's posterior equals it exactly (Kailath, Sayed &
  Hassibi, "Linear Estimation", 2000, ch. 9);
- consistency: on data drawn from the filter's own linear model the NIS is chi-square with
  as many degrees of freedom as valid channels (Bar-Shalom, Li & Kirubarajan, "Estimation
  with Applications to Tracking and Navigation", 2001, §5.4.2): its time average lies in
  the two-sided 95 % band of chi2(N m) / N.
"""

import numpy as np
import pytest
from scipy.stats import chi2

from his.errors import ParameterError
from his.estimate import (
    MEASURED_CHANNELS,
    EstimatorConfig,
    EstimatorModel,
    FilterOptions,
    KalmanEstimator,
)
from his.estimate.model import N_X

CHANNELS = MEASURED_CHANNELS[:11]          # the rig set without post positions
#: the filter on its own linear plant: no model-error floor in R
EXACT = EstimatorConfig(model_error={}, planar_inputs=False)


@pytest.fixture(scope='module')
def est_model(vehicle):
    return EstimatorModel(vehicle, CHANNELS, EXACT)


def _sqrt_psd(a):
    w, v = np.linalg.eigh(0.5 * (a + a.T))
    return v * np.sqrt(np.clip(w, 0.0, None))


def _simulate(model, times, rng, x0=None):
    """States and measurements drawn from the filter's own discrete model."""
    x = model.x0 + _sqrt_psd(model.P0) @ rng.standard_normal(N_X) if x0 is None else x0
    r = np.sqrt(model.R_diag)
    xs, ys, steps = [], [], {}
    for k, t in enumerate(times):
        if k:
            dt = round(t - times[k - 1], 12)
            if dt not in steps:
                ad, _, qd = model.discretize(dt)
                steps[dt] = ad, _sqrt_psd(qd)
            ad, sq = steps[dt]
            x = ad @ x + sq @ rng.standard_normal(N_X)
        xs.append(x)
        ys.append(model.C @ x + r * rng.standard_normal(len(r)))
    return np.array(xs), np.array(ys)


def test_steady_state_gain_matches_python_control_dlqe(est_model):
    control = pytest.importorskip('control')
    kf = KalmanEstimator(est_model)
    # dlqe returns L = A P C^T (C P C^T + R)^-1 for the prior P: our K_ss premultiplied by Ad
    L, P, _ = control.dlqe(kf.Ad, np.eye(N_X), kf.C, kf.Qd, kf.R)
    # the states span 10 decades (m to N): compare in units of each state's / channel's std
    sx = np.sqrt(np.diag(kf.P_ss))
    sy = np.sqrt(np.diag(kf.C @ kf.P_ss @ kf.C.T + kf.R))
    np.testing.assert_allclose(P / np.outer(sx, sx), kf.P_ss / np.outer(sx, sx), atol=1e-4)
    np.testing.assert_allclose(L * sy / sx[:, None], kf.Ad @ kf.K_ss * sy / sx[:, None],
                               atol=1e-4)
    # and P_ss solves the DARE: P = A P A^T - A P C^T S^-1 C P A^T + Q
    A, C = kf.Ad, kf.C
    S = C @ kf.P_ss @ C.T + kf.R
    res = A @ kf.P_ss @ A.T - A @ kf.P_ss @ C.T @ np.linalg.solve(S, C @ kf.P_ss @ A.T) + \
        kf.Qd - kf.P_ss
    assert np.abs(res / np.outer(sx, sx)).max() < 1e-7
    # the closed loop of the prediction form is stable
    assert np.max(np.abs(np.linalg.eigvals(kf.Ad - L @ kf.C))) < 1.0


def test_time_varying_filter_equals_batch_conditional(est_model):
    rng = np.random.default_rng(15)
    dts = np.full(24, 1e-3)
    dts[[5, 11]] = [2.5e-3, 0.4e-3]          # irregular stamps
    times = np.concatenate([[0.0], np.cumsum(dts)])
    _, ys = _simulate(est_model, times, rng)
    valid = rng.random(ys.shape) > 0.2        # dropouts on every channel
    valid[3] = False                          # one sample with nothing valid
    kf = KalmanEstimator(est_model, FilterOptions(converge_tol=1e-300))
    for t, y, ok in zip(times, ys, valid, strict=True):
        s = kf.step(t, np.where(ok, y, np.nan))
    assert not s.steady
    # batch: X_k = Phi_k x_0 + sum_j Phi_{k,j+1} w_j, cov built by direct summation
    n, N = N_X, len(times)
    phis = [np.eye(n)]
    qds = []
    for k in range(1, N):
        ad, _, qd = est_model.discretize(times[k] - times[k - 1])
        phis.append(ad)
        qds.append(qd)
    trans = np.zeros((N, N, n, n))            # trans[i, j] = state transition j -> i
    for i in range(N):
        trans[i, i] = np.eye(n)
        for j in range(i - 1, -1, -1):
            trans[i, j] = trans[i, j + 1] @ phis[j + 1]
    cov = np.zeros((N * n, N * n))
    for i in range(N):
        for j in range(N):
            c = trans[i, 0] @ est_model.P0 @ trans[j, 0].T
            for l_ in range(1, min(i, j) + 1):
                c += trans[i, l_] @ qds[l_ - 1] @ trans[j, l_].T
            cov[i * n:(i + 1) * n, j * n:(j + 1) * n] = c
    rows, yv, rv = [], [], []
    for k in range(N):
        for c in np.flatnonzero(valid[k]):
            h = np.zeros(N * n)
            h[k * n:(k + 1) * n] = est_model.C[c]
            rows.append(h)
            yv.append(ys[k, c])
            rv.append(est_model.R_diag[c])
    H = np.array(rows)
    syy = H @ cov @ H.T + np.diag(rv)
    last = slice((N - 1) * n, N * n)
    cxy = cov[last] @ H.T
    mean = est_model.x0 + cxy @ np.linalg.solve(syy, np.array(yv) - H @ np.tile(est_model.x0, N))
    p_last = cov[last, last] - cxy @ np.linalg.solve(syy, cxy.T)
    scale = np.sqrt(np.diag(p_last))
    np.testing.assert_allclose(s.x / scale, mean / scale, atol=1e-6)
    np.testing.assert_allclose(kf.P / np.outer(scale, scale), p_last / np.outer(scale, scale),
                               atol=1e-6)


@pytest.mark.parametrize('dropout', [0.0, 0.2])
def test_nis_inside_95_percent_chi_square_band(est_model, dropout):
    rng = np.random.default_rng(8608 + int(dropout * 10))
    N = 3000
    times = np.arange(N) * 1e-3
    _, ys = _simulate(est_model, times, rng)
    ys[rng.random(ys.shape) < dropout] = np.nan
    kf = KalmanEstimator(est_model)
    nis, dof = np.empty(N), np.empty(N)
    for k in range(N):
        s = kf.step(times[k], ys[k])
        nis[k], dof[k] = s.nis, s.dof
    use = dof > 0
    total, m = nis[use].sum(), dof[use].sum()
    lo, hi = chi2.ppf(0.025, m), chi2.ppf(0.975, m)
    assert lo <= total <= hi, (lo, total, hi)
    if dropout == 0.0:
        assert kf.steady                      # all valid, nominal step: constant gain


def test_covariance_stays_symmetric_and_positive(est_model):
    rng = np.random.default_rng(3)
    times = np.cumsum(rng.uniform(0.5e-3, 3e-3, 400))
    _, ys = _simulate(est_model, times, rng)
    ys[rng.random(ys.shape) < 0.5] = np.nan
    kf = KalmanEstimator(est_model)
    for t, y in zip(times, ys, strict=True):
        kf.step(t, y)
        assert np.array_equal(kf.P, kf.P.T)
        # positive definite: the correlation matrix (P in units of each state's std; the
        # states span ten decades) has a Cholesky factor
        d = 1.0 / np.sqrt(np.diag(kf.P))
        np.linalg.cholesky(kf.P * np.outer(d, d))


def test_invalid_channel_grows_covariance_then_recovers(est_model):
    kf = KalmanEstimator(est_model)
    y = np.zeros(len(CHANNELS))
    t = 0.0
    for _ in range(3000):
        s = kf.step(t, y)
        t += 1e-3
    assert s.steady
    ref = np.diag(kf.P_ss_post)
    y_bad = y.copy()
    y_bad[[0, 4]] = np.nan                    # deflection_1 and hub_accel_1 lost
    for _ in range(50):
        s = kf.step(t, y_bad)
        t += 1e-3
    assert not s.steady and not s.valid[0] and s.dof == len(CHANNELS) - 2
    # fewer measurements never make a state more certain; the front-left wheel speed
    # (seen by exactly those two channels) gets much less certain
    assert np.all(s.p_diag >= 0.999 * ref)
    assert s.p_diag[10] > 2.0 * ref[10]
    assert kf.dropped[0] == kf.dropped[4] == 50 and kf.dropped.sum() == 100
    for _ in range(3000):
        s = kf.step(t, y)
        t += 1e-3
    assert s.steady


def test_out_of_range_value_is_invalid_and_counted(est_model):
    kf = KalmanEstimator(est_model)
    y = np.zeros(len(CHANNELS))
    y[0] = 5.0                                # 5 m of suspension deflection: a fault
    s = kf.step(0.0, y)
    assert not s.valid[0] and np.isnan(s.innovation[0]) and kf.dropped[0] == 1


def test_divergence_resets_and_counts(est_model):
    opt = FilterOptions(divergence_nis=25.0, divergence_samples=20)
    kf = KalmanEstimator(est_model, opt)
    y = np.zeros(len(CHANNELS))
    t = 0.0
    for _ in range(500):
        kf.step(t, y)
        t += 1e-3
    resets = []
    for _ in range(400):
        # deflections of 5 cm at 30 Hz with the accelerometers at rest: no state explains it
        y[:4] = 0.05 * np.sin(2 * np.pi * 30 * t)
        resets.append(kf.step(t, y).reset)
        t += 1e-3
    assert 'divergence' in resets
    assert kf.resets['divergence'] >= 1


def test_gap_restarts_and_bad_time_raises(est_model):
    kf = KalmanEstimator(est_model)
    y = np.zeros(len(CHANNELS))
    kf.step(0.0, y)
    kf.step(0.001, y)
    assert kf.step(0.5, y).reset == 'gap' and kf.resets['gap'] == 1
    with pytest.raises(ParameterError, match='after the previous'):
        kf.step(0.5, y)
    with pytest.raises(ParameterError, match='11 values'):
        kf.step(0.6, y[:3])


def test_unknown_channel_and_bad_config_raise(vehicle):
    with pytest.raises(ParameterError, match='sill_accel_left'):
        EstimatorModel(vehicle, ['deflection_1', 'sill_accel_left'])
    with pytest.raises(ParameterError, match='road_class'):
        EstimatorConfig(road_class='Z')
    with pytest.raises(ParameterError, match='divergence_samples'):
        FilterOptions(divergence_samples=0)

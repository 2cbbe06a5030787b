"""Feature extraction against thesis eqs 4.5-4.8 and the MEM (eqs 3.12-3.13)."""

import numpy as np
import pytest

from his.errors import ParameterError
from his.models.linear import full_car_7dof, pitch_half_car, roll_half_car
from his.nn.features import (
    PlaneFeatures,
    RateFilter,
    SavGolRate,
    deflection_matrix,
    make_rate_filter,
    plane_ratio,
)
from his.params import load_vehicle


@pytest.fixture(scope='module', params=['pitch', 'roll'])
def plane(request):
    name, build = {'pitch': ('pitch_half_car_table4_1', pitch_half_car),
                   'roll': ('roll_half_car_table4_1', roll_half_car)}[request.param]
    model = build(load_vehicle(name))
    return PlaneFeatures(model, 'joint'), PlaneFeatures(model, 'thesis')


def test_thesis_mode_parts_follow_eqs_4_5_and_4_8(plane):
    _, th = plane
    rng = np.random.default_rng(0)
    s = rng.normal(size=(5, 2)) * 0.01
    c = th.mode_parts(s)                                   # (N, 2, n)
    # eq 4.5 + 4.8: q_d = (L Psi) \ s; c_i = Re(phi_i q_di); D sum c_i = Re(D Psi q_d) = s
    np.testing.assert_allclose(c.sum(axis=1) @ th.D.T, s, atol=1e-15)
    qd = np.linalg.solve(th.D @ th.psi, s.T.astype(complex)).T
    np.testing.assert_allclose(c[:, 0], np.real(qd[:, [0]] * th.psi[:, 0]), atol=1e-15)


def test_thesis_sigmas_are_the_eq_4_6_energy_forms(plane):
    _, th = plane
    m = th.model
    rng = np.random.default_rng(1)
    s, sd = rng.normal(size=(4, 2)) * 0.01, rng.normal(size=(4, 2)) * 0.1
    sig = th.sigmas(s, sd)
    c, v = th.mode_parts(s), th.mode_parts(sd)             # eq 4.8: c_i and v_i
    for i in range(2):
        # eq 4.6-4.7: 1/2 (L c)^T K_s (L c) + 1/2 (T c)^T K_t (T c), and 1/2 v^T M v
        defl = c[:, i] @ deflection_matrix(m).T
        tyre = c[:, i, m.n_body:]
        pot = 0.5 * (defl ** 2 @ np.diag(m.K_s) + tyre ** 2 @ np.diag(m.K_t))
        kin = 0.5 * np.einsum('ni,ij,nj->n', v[:, i], m.M, v[:, i])
        np.testing.assert_allclose(sig[:, i, 0], pot, rtol=1e-10)
        np.testing.assert_allclose(sig[:, i, 1], kin, rtol=1e-10)


def test_joint_sigmas_equal_mem_energies_of_body_mode_states(plane):
    jt, _ = plane
    mem, m = jt.mem, jt.model
    other = 'body_pitch' if m.name == 'pitch_half_car' else 'body_roll'
    X = mem.mode_state('body_bounce', 0.01, 0.3) + mem.mode_state(other, 0.02, 1.1)
    s, sd = m.corner_deflection(X[:m.n]), m.corner_deflection(X[m.n:])
    sig = jt.sigmas(s, sd)[0]
    res = mem.compute(X)
    from his.mem.modes import mode_index
    for i, name in enumerate(('body_bounce', other)):
        k = mode_index(name)
        # MEM eqs 3.12-3.13 on the same (body-mode) state
        assert sig[i, 0] == pytest.approx(res.potential[0, k], rel=1e-9)
        assert sig[i, 1] == pytest.approx(res.kinetic[0, k], rel=1e-9)
    x, total = jt.inputs(s, sd)
    assert (1 + x[0, 0]) / 2 == pytest.approx(plane_ratio(res, m.name)[0], rel=1e-9)


def test_inputs_are_scale_free_and_bounded(plane):
    jt, _ = plane
    rng = np.random.default_rng(2)
    s, sd = rng.normal(size=(50, 2)), rng.normal(size=(50, 2)) * 10
    x1, t1 = jt.inputs(s, sd)
    x2, t2 = jt.inputs(3 * s, 3 * sd)
    np.testing.assert_allclose(x1, x2, atol=1e-12)
    np.testing.assert_allclose(t2, 9 * t1)
    assert np.all(np.abs(x1) <= 1 + 1e-12)
    x0, t0 = jt.inputs(np.zeros((1, 2)), np.zeros((1, 2)))
    assert t0[0] == 0 and np.all(x0 == 0)


def test_full_car_model_is_refused():
    with pytest.raises(ParameterError, match='half-car'):
        PlaneFeatures(full_car_7dof(load_vehicle('suv_table3_2')))


def test_rate_filter_streaming_equals_batch_and_tracks_a_ramp():
    dt, f = 1e-3, RateFilter(5e-3)
    t = np.arange(0, 0.2, dt)
    s = np.stack([0.3 * t, -0.1 * t], axis=1)
    batch = f.filter(s, dt)
    stream = np.array([f.step(x, dt) for x in s])
    np.testing.assert_allclose(stream, batch, atol=1e-12)
    np.testing.assert_allclose(batch[-1], [0.3, -0.1], rtol=1e-6)  # ramp: exact slope


def test_rate_filter_delay_and_bandwidth_as_documented():
    dt, tau = 1e-3, 5e-3
    f = RateFilter(tau)
    assert f.bandwidth_hz == pytest.approx(1 / (2 * np.pi * tau))
    t = np.arange(0, 4, dt)
    w = 2 * np.pi * 1.0                                  # 1 Hz: the body-mode band
    rate = f.filter(np.sin(w * t)[:, None], dt)[:, 0]
    late = t > 1
    # the estimate equals the true rate delayed by tau + dt/2 (low-frequency delay)
    delayed = w * np.cos(w * (t - f.delay_s(dt)))
    assert np.max(np.abs(rate[late] - delayed[late])) < 0.01 * w
    with pytest.raises(ParameterError):
        RateFilter(0.0)


def test_savgol_weights_are_scipys_and_streaming_equals_batch():
    from scipy.signal import savgol_coeffs
    dt, f = 1e-3, SavGolRate(25, 2)
    ref = savgol_coeffs(25, 2, deriv=1, delta=dt, pos=24, use='dot')   # causal endpoint slope
    np.testing.assert_allclose(f._w[25] / dt, ref, rtol=1e-9, atol=1e-9)
    rng = np.random.default_rng(0)
    s = np.cumsum(rng.normal(size=(80, 2)), axis=0)
    stream = np.array([f.step(x, dt) for x in s])
    np.testing.assert_allclose(stream, SavGolRate(25, 2).filter(s, dt), rtol=1e-9, atol=1e-9)
    # start-up: 0 from one sample, then the backward difference
    np.testing.assert_allclose(stream[0], 0.0)
    np.testing.assert_allclose(stream[1], (s[1] - s[0]) / dt, rtol=1e-12)


def test_savgol_is_exact_on_quadratics_also_with_irregular_stamps():
    rng = np.random.default_rng(1)
    t = np.cumsum(rng.uniform(0.5e-3, 1.5e-3, 60))         # jittered stamps
    q = np.stack([1 + 2 * t - 30 * t ** 2, -0.5 * t + 4 * t ** 2], axis=1)
    f = SavGolRate(25, 2)
    rates = np.array([f.step(x, dt) for x, dt in zip(q, np.r_[0.0, np.diff(t)], strict=True)])
    exact = np.stack([2 - 60 * t, -0.5 + 8 * t], axis=1)    # d/dt: no delay, no gain error
    np.testing.assert_allclose(rates[3:], exact[3:], rtol=1e-7, atol=1e-9)


def test_savgol_frequency_response_as_documented():
    f, dt = SavGolRate(25, 2), 1e-3
    g = f.gain(np.array([1.0, 6.0, 14.0, 27.0]), dt)
    # docs/nn.md: |H / j w| = 1.002 at 1 Hz, 1.075 at 6 Hz, 1.31 at 14 Hz, 1.59 at 27 Hz
    np.testing.assert_allclose(np.abs(g), [1.002, 1.075, 1.311, 1.587], atol=2e-3)
    assert abs(np.angle(g[0])) < 2e-4                       # 1 Hz: phase error < 0.2 mrad
    assert f.delay_s(dt) == 0.0
    # the measured rate of a 1 Hz sine follows the true rate within 0.3 %
    t = np.arange(0, 2, dt)
    w = 2 * np.pi
    r = f.filter(np.sin(w * t)[:, None], dt)[30:, 0]
    assert np.max(np.abs(r - w * np.cos(w * t[30:]))) < 3e-3 * w


def test_savgol_rebase_gives_no_spike_and_bad_specs_are_refused():
    f, dt = SavGolRate(5, 2, n=1), 1e-3
    for k in range(10):
        f.step([0.001 * k], dt)
    f.rebase([0.5])                                          # channel swap: a 0.5 m step
    assert abs(f.step([0.5 + 0.001], dt)[0] - 1.0) < 1e-9   # slope kept, no 500 m/s spike
    with pytest.raises(ParameterError):
        SavGolRate(1, 1)
    with pytest.raises(ParameterError):
        SavGolRate(5, 5)
    with pytest.raises(ParameterError):
        make_rate_filter({'kind': 'nope'})
    assert isinstance(make_rate_filter({'kind': 'lowpass1', 'tau': 5e-3}), RateFilter)
    assert make_rate_filter({'kind': 'savgol', 'window': 9, 'order': 2}).window == 9


def test_fitted_features_recover_the_joint_map_on_body_mode_states(plane):
    joint, _ = plane
    f = PlaneFeatures(joint.model, 'joint')
    rng = np.random.default_rng(2)
    c = rng.normal(size=(200, 4))                 # random body-mode coefficients
    X = c @ f.basis.T                              # states made only of the two body modes
    z = np.hstack([X[:, :f.model.n] @ f.D.T, X[:, f.model.n:] @ f.D.T])
    np.testing.assert_allclose(f.body_coefficients(X), c, atol=1e-9)
    f.fit(z, c)                                    # exact data: least squares = joint solve
    assert f.kind == 'fitted'
    np.testing.assert_allclose(f.R, joint.R, rtol=1e-6, atol=1e-9 * np.abs(joint.R).max())
    np.testing.assert_allclose(f.A, joint.A, rtol=1e-6, atol=1e-9 * np.abs(joint.A).max())


def test_savgol_second_derivative_is_scipys_exact_on_quadratics_and_as_documented():
    from scipy.signal import savgol_coeffs
    dt, f = 1e-3, SavGolRate(25, 2, accel=True)
    ref = savgol_coeffs(25, 2, deriv=2, delta=dt, pos=24, use='dot')   # causal endpoint
    np.testing.assert_allclose(f._w2[25] / dt ** 2, ref, rtol=1e-9)
    rng = np.random.default_rng(3)
    s = np.cumsum(rng.normal(size=(80, 2)), axis=0)
    acc = []
    for x in s:
        f.step(x, dt)
        acc.append(f.accel.copy())
    np.testing.assert_allclose(acc, SavGolRate(25, 2).filter_accel(s, dt), rtol=1e-9,
                               atol=1e-6)
    # jittered stamps: the fit of the actual times, exact on a quadratic
    t = np.cumsum(rng.uniform(0.5e-3, 1.5e-3, 60))
    q = np.stack([1 + 2 * t - 30 * t ** 2, -0.5 * t + 4 * t ** 2], axis=1)
    g = SavGolRate(25, 2, accel=True)
    for x, h in zip(q, np.r_[0.0, np.diff(t)], strict=True):
        g.step(x, h)
    np.testing.assert_allclose(g.accel, [-60.0, 8.0], rtol=1e-6)
    # docstring: gain 1.000 / 0.984 / 0.917 at 1 / 6 / 14 Hz, delay (25 - 1) dt / 2 = 12 ms
    w2 = f._w2[25]
    for hz, gain in ((1.0, 1.000), (6.0, 0.984), (14.0, 0.917)):
        h = np.exp(-2j * np.pi * hz * dt * np.arange(24, -1, -1)) @ w2 / dt ** 2
        h /= -(2 * np.pi * hz) ** 2
        assert abs(h) == pytest.approx(gain, abs=1e-3)
        if hz == 1.0:
            assert -np.angle(h) / (2 * np.pi * hz) == pytest.approx(0.012, rel=1e-3)
    with pytest.raises(ParameterError, match='Savitzky-Golay'):
        make_rate_filter({'kind': 'lowpass1', 'tau': 5e-3}, accel=True)


def test_cubic_61_sample_estimator_as_documented():
    # features.SECOND_DERIVATIVE_SAVGOL docstring / docs/nn.md "Rates": rate gain 1.000,
    # 1.10, 2.06 and s_ddot gain 1.015, 1.39, 1.84 at 1, 6, 14 Hz; exact on cubics
    from his.nn.features import SECOND_DERIVATIVE_SAVGOL
    dt = 1e-3
    f = make_rate_filter(SECOND_DERIVATIVE_SAVGOL, 1, accel=True)
    assert (f.window, f.order) == (61, 3)
    k = np.arange(60, -1, -1)
    for hz, g1, g2 in ((1.0, 1.000, 1.015), (6.0, 1.104, 1.389), (14.0, 2.059, 1.836)):
        z, w = np.exp(-2j * np.pi * hz * dt * k), 2 * np.pi * hz
        assert abs(z @ f._w[61] / dt / (1j * w)) == pytest.approx(g1, abs=2e-3)
        assert abs(z @ f._w2[61] / dt ** 2 / -(w * w)) == pytest.approx(g2, abs=2e-3)
    t = np.arange(200) * dt
    q = (0.3 - t + 5 * t ** 2 - 40 * t ** 3)[:, None]
    np.testing.assert_allclose(f.filter(q, dt)[100:, 0], (-1 + 10 * t - 120 * t ** 2)[100:],
                               atol=1e-9)
    np.testing.assert_allclose(f.filter_accel(q, dt)[100:, 0], (10 - 240 * t)[100:],
                               atol=1e-6)


def test_fit_with_second_derivative_recovers_a_linear_map(plane):
    joint, _ = plane
    f = PlaneFeatures(joint.model, 'joint')
    rng = np.random.default_rng(4)
    z = rng.normal(size=(300, 6))                   # [s, s_dot, s_ddot]
    R = rng.normal(size=(4, 6))
    f.fit(z, z @ R.T)                               # exact linear data: the fit is R
    np.testing.assert_allclose(f.R, R, rtol=1e-9, atol=1e-12)
    assert f.derivatives == 2 and f.A.shape == (2, 6, 6)
    # the sigmas are the MEM-form energies of the rebuilt mode parts (eqs 3.12-3.13)
    n = f.model.n
    part = z[:5] @ (f.basis[:, :2] @ R[:2]).T       # bounce mode's state part
    pot = 0.5 * np.einsum('ni,ij,nj->n', part[:, :n], f.model.K, part[:, :n])
    sig = f.sigmas(z[:5, :2], z[:5, 2:4], z[:5, 4:])
    np.testing.assert_allclose(sig[:, 0, 0], pot, rtol=1e-9)
    with pytest.raises(ParameterError, match='s_ddot'):
        f.sigmas(z[:5, :2], z[:5, 2:4])

"""Full-car classifier (beyond the thesis): state reconstruction against the 7-DOF MEM,
hub-velocity integrator, model file checks, shipped-model accuracy."""

import numpy as np
import pytest

from his.errors import ParameterError
from his.mem.modes import MODE_NAMES
from his.nn import fullcar as F
from his.nn import fullcar_data as FD
from his.nn import fullcar_train as FT
from his.nn.modelfile import ModelFileError
from his.params import load_vehicle


@pytest.fixture(scope='module')
def suv():
    return load_vehicle('suv_table3_2')


@pytest.fixture(scope='module')
def feats(suv):
    return F.FullCarFeatures(suv)


def _exact_zeta(feats, X, x_g, loads=None):
    """zeta = [s, s_dot, a_u, v_u] of true states X (N, 14) under road x_g (N, 4)."""
    m = feats.model
    a, b = m.state_space()
    Xd = X @ a.T + x_g @ b.T
    if loads is not None:                      # body loads act on the body rows only
        Xd[:, m.n:m.n + 3] += loads @ np.linalg.inv(m.M)[:3, :3].T
    q, qd = X[:, :m.n], X[:, m.n:]
    return np.hstack([m.corner_deflection(q), m.corner_deflection(qd), Xd[:, m.n + 3:],
                      qd[:, 3:]])


def test_reconstruction_gives_the_mem_of_the_true_state(feats):
    # docs/mem.md "Ground input": the MEM of (X, x_g); with exact rates and wheel velocities
    # the reconstructed state must give the same seven ratios and energies, whatever the
    # road elevation and body loads (they leave no trace in delta or q~ but through a_u)
    rng = np.random.default_rng(3)
    X = rng.normal(size=(50, 14)) * np.r_[[0.02, 0.02, 0.02], [0.005] * 4, [0.2] * 3,
                                           [0.3] * 4]
    x_g = rng.normal(size=(50, 4)) * 0.01
    loads = rng.normal(size=(50, 3)) * 1e3
    zeta = _exact_zeta(feats, X, x_g, loads)
    res = feats.mem.compute(X, x_g)
    idx = [MODE_NAMES.index(k) for k in F.MODES]
    np.testing.assert_allclose(F.feature_ratios(zeta, feats.A, feats.B), res.ratio[:, idx],
                               atol=1e-9)
    pot, kin = F.fullcar_energies(zeta, feats.A, feats.B)
    np.testing.assert_allclose(pot + kin, res.energy[:, idx], rtol=1e-8,
                               atol=1e-9 * res.total.max())
    # X^ itself: displacements relative to the road-imposed equilibrium, absolute rates
    Xt = X.copy()
    Xt[:, :7] -= x_g @ feats.model.static_road_response().T
    np.testing.assert_allclose(feats.state(zeta), Xt, atol=1e-9)


def test_inputs_are_shares_and_kinetic_minus_potential(feats):
    rng = np.random.default_rng(4)
    x = F.fullcar_inputs(rng.normal(size=(10, 16)), feats.A, feats.B)
    np.testing.assert_allclose(x[:, :7].sum(axis=1), 1.0)
    assert np.all(x[:, :7] >= -1e-12) and np.all(np.abs(x[:, 7:]) <= x[:, :7] + 1e-12)
    np.testing.assert_array_equal(F.fullcar_inputs(np.zeros((1, 16)), feats.A, feats.B), 0.0)


def test_observer_needs_a_full_car():
    with pytest.raises(ParameterError, match='full_car'):
        F.FullCarFeatures(load_vehicle('pitch_half_car_table4_1'))


def test_hub_velocity_integrates_and_leaks():
    dt, tau = 1e-3, 3.0
    t = np.arange(4000) * dt
    w = 2 * np.pi * 14.0                       # wheel hop
    a = w * np.sin(w * t)                      # v = 1 - cos(w t) from rest
    # without leak: the trapezoidal rule, gain error (w dt)^2 / 12 = 6e-4 at 14 Hz
    v = F.HubVelocity(1e9, 1).filter(a[:, None], dt)[:, 0]
    np.testing.assert_allclose(v, 1.0 - np.cos(w * t), atol=2e-3)
    # constant acceleration: the leaky integral settles at a0 tau (high-pass of 1/s)
    vc = F.HubVelocity(tau, 1).filter(np.ones((40_000, 1)), dt)[-1, 0]
    assert vc == pytest.approx(tau, rel=1e-3)
    hv2 = F.HubVelocity(tau, 1)
    steps = np.array([hv2.step(a[k:k + 1], dt)[0] for k in range(200)])
    np.testing.assert_allclose(steps, F.HubVelocity(tau, 1).filter(a[:200, None], dt)[:, 0],
                               atol=1e-12)
    with pytest.raises(ParameterError):
        F.HubVelocity(0.0)


def test_excitation_directions_excite_their_mode(feats):
    # a static load Re(M_b phi_b) is 1 cm at the largest corner; a road pattern of a wheel
    # mode has its largest entry 1 (module docstring)
    loads, wheels = FD._modal_directions(feats)
    m = feats.model
    for f in loads:
        q = np.linalg.solve(m.K, np.concatenate([f, np.zeros(4)]))
        assert np.abs(feats.D @ q).max() == pytest.approx(0.01)
    np.testing.assert_allclose(np.abs(wheels).max(axis=1), 1.0)


def _random_net(rng):
    return F.PlaneNetwork(rng.normal(size=(45, 14)), rng.normal(size=45),
                          rng.normal(size=(7, 45)), rng.normal(size=7))


def test_predictions_are_ratios():
    rng = np.random.default_rng(0)
    p = F.predict(_random_net(rng), rng.uniform(-1, 1, (20, 14)))
    assert np.all(p >= 0)
    np.testing.assert_allclose(p.sum(axis=1), 1.0)


def test_model_file_round_trip_and_rejection(tmp_path, feats, suv):
    net = _random_net(np.random.default_rng(1))
    meta = {'format': F.FORMAT, 'version': F.VERSION, 'vehicle': suv.name,
            'vehicle_digest': suv.digest()}
    path = tmp_path / 'fc.npz'
    F.save_fullcar(path, meta, net, feats.A, feats.B, feats.G)
    _, net2, A2, _, G2 = F.load_fullcar(path, suv)
    np.testing.assert_array_equal(net2.w_out, net.w_out)
    np.testing.assert_array_equal(A2, feats.A)
    np.testing.assert_array_equal(G2, feats.G)
    with pytest.raises(ModelFileError, match='trained for'):
        F.load_fullcar(path, load_vehicle('ford_territory_table7_1'))
    old = tmp_path / 'v1.npz'
    F.save_fullcar(old, dict(meta, version=1), net, feats.A, feats.B, feats.G)
    with pytest.raises(ModelFileError, match='version'):
        F.load_fullcar(old)
    path.write_bytes(path.read_bytes()[:100])
    with pytest.raises(ModelFileError, match='corrupt or truncated'):
        F.load_fullcar(path)


def test_shipped_model_meets_the_protocol_goal_on_a_small_fresh_set(suv):
    # section 4.8 protocol on fresh data (seed 20 001, disjoint from training seed 0);
    # docs/nn.md: 95 % intervals within +-2 % on 4000 samples per mode; a quarter of the
    # data here, so the goal of the issue (+-2.5 %) is asserted
    meta, net, *_ = F.load_fullcar(None, suv)
    assert meta['modes'] == list(MODE_NAMES) and net.w_hidden.shape == (45, 14)
    assert F.DEFAULT_FULLCAR_MODEL.stat().st_size < 1_000_000
    acc = FT.accuracy_fullcar(suv, seed=20_001, n_samples=1000, segments=48)
    for mode, st in acc.items():
        assert st['n'] >= 900, mode
        lo, hi = st['ci95']
        assert -0.025 <= lo and hi <= 0.025, (mode, lo, hi)


def test_shipped_model_follows_the_mem_on_the_10dof_ground_excitation(suv):
    # section 4.7.1 case on the 10-DOF car (not used for training); docs/nn.md full-car
    # validation table: RMS 0.0019 over the seven ratios, 100 % dominant agreement
    res = FT.validation_fullcar(suv, cases=['ground_excitation_2hz'])['ground_excitation_2hz']
    assert res['samples'] > 3000
    assert res['dominant_agreement'] >= 0.98
    assert res['rms_ratio_difference'] < 0.01


@pytest.fixture(scope='module')
def run7(suv):
    """A 7-DOF run from rest (zero road at t = 0, no tyre damping: a_u(0) = 0 exactly, so the
    batch integrator's 'at rest before the record' and the streaming one's 'from the first
    sample' coincide): deflections and hub accelerations."""
    from his.models import build_model
    from his.road.profiles import SineRoad
    from his.sim.plant import simulate
    m = build_model(suv)
    out = simulate(m, SineRoad(np.array([0.01, -0.015, 0.005, -0.01]), 1.7), 1.5, 1e-3)
    return (out['t'], m.corner_deflection(out['X'][:, :m.n]),
            out['X_dot'][:, m.n + m.n_body:])


def test_streaming_equals_batch(suv, run7):
    t, s, a = run7
    clf = F.FullCarClassifier(vehicle=suv)
    batch = clf.estimate(s, a, 1e-3)
    est = F.FullCarStreamingEstimator(clf)
    ones = np.ones(4, bool)
    out = [est.step(tk, sk, ak, ones, ones) for tk, sk, ak in zip(t, s, a, strict=True)]
    got = np.array([r['ratios'] for r in out])
    np.testing.assert_allclose(got, batch, atol=1e-9)
    feat = F.feature_ratios(clf.zeta(s, a, 1e-3), clf.A, clf.B)
    np.testing.assert_allclose(np.array([r['feature_ratios'] for r in out])[1:], feat[1:],
                               atol=1e-9)
    assert np.allclose(got.sum(axis=1), 1.0) and (got >= 0).all()
    conf = np.array([r['confidence'] for r in out])
    assert (conf[:est.window - 1] == 0).all()                  # rate window not yet full
    assert 0.9 < np.median(conf[200:]) <= 1.0                  # network agrees with the MEM


def test_streaming_holds_on_an_invalid_channel_and_restarts(suv, run7):
    t, s, a = run7
    est = F.FullCarStreamingEstimator(F.FullCarClassifier(vehicle=suv))
    ones = np.ones(4, bool)
    for k in range(600):
        last = est.step(t[k], s[k], a[k], ones, ones)
    bad = ones.copy()
    bad[2] = False
    held = est.step(t[600], s[600], a[600], ones, bad)           # RL hub accelerometer out
    assert held['held'] and held['confidence'] == 0.0
    np.testing.assert_array_equal(held['ratios'], last['ratios'])
    nan = s[601].copy()
    nan[0] = np.nan                                              # flagged valid but NaN
    assert est.step(t[601], nan, a[601], ones, ones)['held']
    back = [est.step(t[k], s[k], a[k], ones, ones) for k in range(602, 700)]
    assert not back[0]['held'] and back[0]['confidence'] == 0.0   # restarted filters
    assert back[-1]['confidence'] > 0 and np.isfinite(back[-1]['ratios']).all()
    with pytest.raises(F.DimensionError):
        est.step(t[700], s[700][:3], a[700], ones, ones)

"""Network (sec 4.4.1, eq 4.4), training determinism and the classifier on the 7-DOF car."""

from pathlib import Path

import numpy as np
import pytest

from his.models import build_model
from his.nn.classifier import ModeRatioClassifier, StreamingEstimator
from his.nn.network import bipolar_logistic, from_sklearn, train_network
from his.params import load_vehicle
from his.road.profiles import SineRoad
from his.sim.plant import simulate

MODELS = Path(__file__).resolve().parents[3] / 'models'
#: The second shipped model (fitted features of s and s_dot only), kept in models/.
FIRST_DERIVATIVE = MODELS / 'mode_ratio_suv_first_derivative_seed0.npz'


def test_bipolar_logistic_is_eq_4_4():
    v = np.linspace(-8, 8, 33)
    np.testing.assert_allclose(bipolar_logistic(v), 2 / (1 + np.exp(-v)) - 1, atol=1e-15)


def test_numpy_forward_equals_sklearn_predict():
    from sklearn.neural_network import MLPRegressor
    rng = np.random.default_rng(0)
    x, y = rng.uniform(-1, 1, (200, 3)), rng.uniform(-0.5, 0.5, (200, 11))
    net = MLPRegressor(hidden_layer_sizes=(45,), activation='tanh', max_iter=5,
                       random_state=0).fit(x, y)
    np.testing.assert_allclose(from_sklearn(net).forward(x), np.clip(net.predict(x), -1, 1),
                               atol=1e-12)


def test_training_is_deterministic_per_seed():
    rng = np.random.default_rng(1)
    x, y = rng.uniform(-1, 1, (300, 3)), np.sign(rng.uniform(-1, 1, (300, 11)))
    a, b = train_network(x, y, seed=3, max_iter=3), train_network(x, y, seed=3, max_iter=3)
    c = train_network(x, y, seed=4, max_iter=3)
    np.testing.assert_array_equal(a.w_hidden, b.w_hidden)
    np.testing.assert_array_equal(a.w_out, b.w_out)
    assert not np.allclose(a.w_hidden, c.w_hidden)


@pytest.fixture(scope='module')
def run7():
    vehicle = load_vehicle('suv_table3_2')
    model = build_model(vehicle)
    # thesis eq 4.13 amplitudes (A1 = -0.5 A2 = A3 = -0.5 A4 = 0.01 m) at 2 Hz, 1.5 s
    run = simulate(model, SineRoad(np.array([0.01, -0.02, 0.01, -0.02]), 2.0), 1.5, 1e-3)
    return vehicle, model.corner_deflection(run['X'][:, :7]), run['t']


@pytest.mark.parametrize('rates', ['model', 'first_derivative', 'lowpass1'])
def test_streaming_equals_batch_when_all_channels_valid(run7, rates):
    vehicle, s, t = run7
    clf = ModeRatioClassifier(None if rates == 'model' else FIRST_DERIVATIVE, vehicle=vehicle)
    assert clf.derivatives == (2 if rates == 'model' else 1)
    if rates == 'lowpass1':                   # the version-1 files' 5 ms low-pass
        clf.rate_spec = {'kind': 'lowpass1', 'tau': 5e-3}
    batch, _ = clf.estimate(s, 1e-3)
    est = StreamingEstimator(clf)
    out = np.array([[r['bounce'], r['pitch'], r['roll']] for r in
                    (est.step(tk, sk, np.ones(4, bool)) for tk, sk in zip(t, s, strict=True))])
    np.testing.assert_allclose(out[1:], batch[1:], atol=1e-9)
    # eq 4.13 excites mainly roll (left/right opposite): roll dominates after start-up
    assert np.mean(np.argmax(batch[500:], axis=1) == 2) > 0.9


def test_invalid_channels_lower_confidence_and_never_give_nan(run7):
    vehicle, s, t = run7
    clf = ModeRatioClassifier(vehicle=vehicle)
    est = StreamingEstimator(clf)
    full, one, none = [], [], []
    for k, (tk, sk) in enumerate(zip(t, s, strict=True)):
        valid = np.ones(4, bool)
        if 600 <= k < 900:
            valid[0] = False                 # FL missing: FR stands in for the front axle
        if 1000 <= k < 1100:
            valid[:] = False                 # everything missing: hold the last estimate
        sk = sk.copy()
        sk[~valid] = np.nan
        r = est.step(tk, sk, valid)
        vals = [r['bounce'], r['pitch'], r['roll']]
        assert np.all(np.isfinite(vals)) and abs(sum(vals) - 1) < 1e-9
        (full if valid.all() else one if valid.any() else none).append(r)
    assert max(r['confidence'] for r in one) <= 0.75 + 1e-12   # 3 of 4 channels
    assert all(r['confidence'] == 0 for r in none)
    assert np.mean([r['confidence'] for r in full[500:]]) > np.mean(
        [r['confidence'] for r in one])
    held = [(r['bounce'], r['pitch'], r['roll']) for r in none]
    assert len(set(held)) == 1                                   # held, not NaN


def test_train_model_is_reproducible_and_records_the_vehicle():
    from his.nn.train import train_model
    vehicle = load_vehicle('suv_table3_2')
    tiny = {'segments': 12, 'duration_s': 1.5, 'per_class': 30, 'per_bin': 30, 'epochs': 2}
    calls = []
    m1, p1 = train_model(vehicle, seed=5, settings=tiny, progress=calls.append)
    m2, p2 = train_model(vehicle, seed=5, settings=tiny)
    assert len(calls) == 2 * (tiny['epochs'] + 1)          # the progress-bar total of the CLI
    assert m1 == m2 and m1['vehicle_digest'] == vehicle.digest()
    for plane in ('pitch', 'roll'):
        np.testing.assert_array_equal(p1[plane][0].w_hidden, p2[plane][0].w_hidden)
        np.testing.assert_array_equal(p1[plane][0].w_out, p2[plane][0].w_out)
        assert p1[plane][1].shape == (2, 6, 6)                 # default: s, s_dot, s_ddot
    # the second shipped recipe (s, s_dot only) and the thesis's class targets still train
    m3, p3 = train_model(vehicle, seed=5, settings=dict(tiny, derivatives=1, targets='class'))
    assert m3['derivatives'] == 1 and p3['roll'][1].shape == (2, 4, 4)


@pytest.mark.parametrize('path', [None, FIRST_DERIVATIVE])
def test_fast_path_equals_general_path(run7, path):
    vehicle, s, t = run7
    clf = ModeRatioClassifier(path, vehicle=vehicle)
    fast, general = StreamingEstimator(clf), StreamingEstimator(clf)
    for tk, sk in zip(t[:400], s[:400], strict=True):
        general._fast_ready = False                      # force the masked path
        a, b = fast.step(tk, sk, [True] * 4), general.step(tk, sk, [True] * 4)
        for key in ('bounce', 'pitch', 'roll', 'confidence', 'energy'):
            assert a[key] == pytest.approx(b[key], rel=1e-12, abs=1e-15), key
        np.testing.assert_allclose(a['pitch_prob'], b['pitch_prob'], atol=1e-15)


def test_shipped_model_uses_the_documented_recipe():
    clf = ModeRatioClassifier(vehicle=load_vehicle('suv_table3_2'))
    # docs/nn.md: Savitzky-Golay rates and second derivatives (61 samples, cubic),
    # fitted features of [s, s_dot, s_ddot], segment interpretation
    assert clf.rate_spec == {'kind': 'savgol', 'window': 61, 'order': 3}
    assert clf.method == 'segment' and clf.meta['feature_kind'] == 'fitted'
    assert clf.derivatives == 2 and clf.meta['derivatives'] == 2
    assert clf.planes['pitch'][1].shape == (2, 6, 6)
    assert ModeRatioClassifier(method='floor').method == 'floor'     # explicit wins

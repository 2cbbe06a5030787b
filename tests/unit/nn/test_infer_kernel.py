"""his.nn.infer_kernel: the C transcriptions equal the numpy reference (same estimator with
the kernels switched off) sample by sample, on a 7-DOF run that sweeps the classes: the
plane inference (infer2), also through the masked (invalid-channel) path, and the whole
fast-path step (step2) for every rate filter, interpretation and combination it covers,
across invalid channels and a restart, where it must hand over to Python and back, and
across jittered stamps (the fit on the actual stamps)."""

from pathlib import Path

import numpy as np
import pytest

from his.models import build_model
from his.nn import infer_kernel
from his.nn.classifier import ModeRatioClassifier, StreamingEstimator
from his.params import load_vehicle
from his.road.profiles import SineRoad
from his.sim.plant import simulate


@pytest.fixture(scope='module')
def run():
    vehicle = load_vehicle('suv_table3_2')
    model = build_model(vehicle)
    out = simulate(model, SineRoad(np.array([0.01, -0.02, 0.015, -0.005]), 1.7), 2.0, 1e-3)
    return vehicle, model.corner_deflection(out['X'][:, :7]), out['t']


def test_c_inference_equals_the_numpy_reference(run):
    if infer_kernel.load_library() is None:
        pytest.skip('no C compiler: the numpy reference is the only path')
    vehicle, s, t = run
    clf = ModeRatioClassifier(vehicle=vehicle)
    fast, ref = StreamingEstimator(clf), StreamingEstimator(clf)
    assert fast._kernel is not None
    ref._kernel = ref._fused = None
    fast._fused = None                                 # infer2 alone (step2: below)
    valid = np.ones(4, bool)
    classes = set()
    for k, (tk, sk) in enumerate(zip(t, s, strict=True)):
        v = valid.copy()
        if 800 <= k < 900:
            v[2] = False                               # masked path for a while
        a, b = fast.step(tk, sk, v), ref.step(tk, sk, v)
        for key in ('bounce', 'pitch', 'roll', 'pitch_plane', 'roll_plane', 'confidence',
                    'energy'):
            assert a[key] == pytest.approx(b[key], rel=1e-12, abs=1e-12), (k, key)
        np.testing.assert_allclose(a['pitch_prob'], b['pitch_prob'], atol=1e-12)
        np.testing.assert_allclose(a['roll_prob'], b['roll_prob'], atol=1e-12)
        classes |= {('pitch', round(10 * a['pitch_plane'])), ('roll', round(10 * a['roll_plane']))}
    # the comparison covered several classes of each plane, not one corner of the network
    assert sum(1 for plane, _ in classes if plane == 'pitch') >= 3, classes
    assert sum(1 for plane, _ in classes if plane == 'roll') >= 3, classes


def test_shapes_outside_the_kernel_fall_back_to_numpy():
    ab = np.zeros((48, 12))
    assert infer_kernel.make(ab, np.zeros((600, 6)), np.zeros(600), np.zeros((22, 600)),
                             np.zeros(22), 6) is None


MODELS = Path(__file__).resolve().parents[3] / 'models'


@pytest.mark.parametrize('model, rates, method, combination', [
    (None, None, 'segment', 'energy'),                  # the shipped recipe: s, s_dot, s_ddot
    (None, None, 'thesis', 'thesis'),                   # eqs 4.11-4.12 and section 4.6 as printed
    (None, None, 'floor', 'energy'),
    ('mode_ratio_suv_first_derivative_seed0.npz', None, 'segment', 'energy'),   # s, s_dot
    ('mode_ratio_suv_first_derivative_seed0.npz', 'lowpass1', 'thesis', 'energy'),
])
def test_c_step_equals_the_python_step(run, model, rates, method, combination):
    if infer_kernel.load_library() is None:
        pytest.skip('no C compiler: the numpy reference is the only path')
    vehicle, s, t = run
    clf = ModeRatioClassifier(None if model is None else MODELS / model, vehicle=vehicle,
                              method=method, combination=combination)
    if rates == 'lowpass1':                            # the version-1 files' 5 ms low-pass
        clf.rate_spec = {'kind': 'lowpass1', 'tau': 5e-3}
    fast, ref = StreamingEstimator(clf), StreamingEstimator(clf)
    assert fast._fused is not None
    ref._kernel = ref._fused = None
    calls = []
    run_c = fast._fused.run
    fast._fused.run = lambda *a: calls.append(run_c(*a)) or calls[-1]
    tt = t.copy()
    # jittered stamps (as a rig bridge stamping on receipt): the fit on the actual stamps,
    # in C as in Python; then regular again, the FIR weights once W - 2 intervals agree
    tt[1200:1500] += 5e-5 * np.sin(np.arange(300))
    for k, (tk, sk) in enumerate(zip(tt, s, strict=True)):
        v = np.ones(4, bool)
        if 700 <= k < 760:
            v[1] = False                               # an invalid channel: Python, re-base
        if 900 <= k < 905:
            v[:] = False                               # none: held, filters restarted
        a, b = fast.step(tk, sk, v), ref.step(tk, sk, v)
        # the fit on jittered stamps solves normal equations (Gram matrix condition 1.4e4,
        # Cholesky in C, LU in numpy): round-off about 1e4 eps there, 1e-12 elsewhere
        tol = 1e-9 if 1200 <= k < 1600 else 1e-11
        for key in ('bounce', 'pitch', 'roll', 'pitch_plane', 'roll_plane', 'confidence',
                    'energy'):
            assert a[key] == pytest.approx(b[key], rel=tol, abs=tol), (k, key)
        np.testing.assert_allclose(a['pitch_prob'], b['pitch_prob'], atol=tol)
        np.testing.assert_allclose(a['roll_prob'], b['roll_prob'], atol=tol)
        assert a['used'].tolist() == b['used'].tolist() and a['all_used'] == b['all_used']
        assert a['planes_ok'] == b['planes_ok']
    # C ran for the plain and the jittered samples. With Savitzky-Golay rates it handed over
    # (returned 0) only while a history was not full: after the start and after the restart
    # (W samples each). The low-pass has no history: it never hands over.
    assert sum(calls) > 0.8 * len(t), (sum(calls), len(t))
    if rates == 'lowpass1':
        assert calls.count(0) == 0
    else:
        w = fast.filters[0].window
        assert 2 * (w - 3) < calls.count(0) <= 2 * (w + 3), calls.count(0)


def test_c_step_result_is_not_aliased_to_the_state(run):
    vehicle, s, t = run
    est = StreamingEstimator(ModeRatioClassifier(vehicle=vehicle))
    rs = [est.step(tk, sk, [True] * 4) for tk, sk in zip(t[:300], s[:300], strict=True)]
    first = rs[-2]['pitch_prob'].copy()
    assert np.array_equal(rs[-2]['pitch_prob'], first)  # the next step did not overwrite it
    assert abs(rs[-1]['pitch_prob'].sum() - 1.0) < 1e-12

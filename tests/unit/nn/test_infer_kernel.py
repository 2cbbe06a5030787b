"""his.nn.infer_kernel: the C transcription of StreamingEstimator._infer equals the numpy
reference (same estimator with the kernel switched off) sample by sample, on a 7-DOF run
that sweeps the classes, also through the masked (invalid-channel) path."""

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
    ref._kernel = None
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

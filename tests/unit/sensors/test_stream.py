"""The streamed sensor models (his.sensors.stream) against the batch ones (his.sensors.models):
the same spec gives the same statistics (the draws differ in order, so not the same samples).
"""

import numpy as np

from his.sensors import DEFAULT_SPECS, SensorSet, SensorSpec
from his.sensors.stream import SensorStream, StreamingSensorSet

FS = 1000.0


def test_ideal_stream_is_identity():
    st = StreamingSensorSet(SensorSet(ideal=True), FS)
    vals = {'deflection_1': 0.0123, 'roll_rate': -0.4}
    assert st.measure(vals) == vals


def test_stream_noise_matches_batch_statistics():
    spec = DEFAULT_SPECS['body_accel']
    n = 20000
    batch = spec.apply(np.zeros(n), FS, np.random.default_rng(1))
    s = SensorStream(spec, FS, np.random.default_rng(2))
    stream = np.array([s(0.0) for _ in range(n)])
    # remove each run's constant offset draw; compare the fluctuation (noise + drift)
    for a, b in ((batch, stream),):
        da, db = np.diff(a), np.diff(b)
        assert abs(np.std(db) / np.std(da) - 1) < 0.1


def test_stream_dropout_saturation_quantisation():
    spec = SensorSpec(range_min=-1.0, range_max=1.0, resolution=0.25, dropout_rate=0.3)
    s = SensorStream(spec, FS, np.random.default_rng(3))
    out = np.array([s(v) for v in np.full(5000, 5.0)])
    frac = np.isnan(out).mean()
    # binomial(5000, 0.3): std 0.0065; 5 sigma
    assert abs(frac - 0.3) < 0.033
    assert set(out[~np.isnan(out)]) == {1.0}                  # clipped at range_max
    s2 = SensorStream(SensorSpec(resolution=0.25), FS, np.random.default_rng(3))
    assert s2(0.3) == 0.25 and s2(0.38) == 0.5

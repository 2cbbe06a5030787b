"""The NN detector (thesis Ch 4) on the recorded SuspensionMeasurement of a bag.

The network estimates the body motion-mode ratios (bounce, pitch, roll; they sum to 1)
from the four suspension deflections alone. This module reads the deflections (samples
with all four channels valid) and runs :class:`his.nn.classifier.ModeRatioClassifier`
(the shipped model file unless ``model`` is given) on them with
:meth:`~his.nn.classifier.ModeRatioClassifier.estimate`. When the bag also holds states,
the estimates are compared with the MEM's body shares ``e_i / (e_bounce + e_pitch +
e_roll)`` of the same samples, over the samples whose body energy is at least
:data:`MIN_BODY_ENERGY_J`. When :mod:`his.nn` or its model cannot be loaded, the result
says so; nothing is guessed.
"""

import numpy as np

from his.bag import BagReader
from his.errors import HisError
from his.mem import mode_index

MEASUREMENT_TOPIC = '/his/suspension_measurement'
#: Body energy (J) below which a sample is left out of the NN-vs-MEM comparison (the
#: shares of a body at rest are noise).
MIN_BODY_ENERGY_J = 1.0
BODY_MODES = ('body_bounce', 'body_pitch', 'body_roll')


def read_deflections(reader, topic=MEASUREMENT_TOPIC):
    """Deflections of the samples whose four deflection channels are valid.

    Returns
    -------
    tuple
        ``(t (N,) s, index (N,), deflection (N, 4) m, invalid count)``, or None if the bag
        has no such topic.
    """
    if topic not in reader.topics:
        return None
    t, index, s, invalid = [], [], [], 0
    for _, _, msg in reader.decoded(topics=[topic]):
        d = np.asarray(msg.deflection, dtype=float)
        valid = np.asarray(msg.deflection_valid, dtype=bool)
        if d.shape != (4,) or valid.shape != (4,) or not valid.all() or not np.isfinite(d).all():
            invalid += 1
            continue
        t.append(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9)
        index.append(int(msg.sample_index))
        s.append(d)
    return np.array(t), np.array(index, dtype=int), np.array(s).reshape(-1, 4), invalid


def _compare_with_mem(t_index, body, mem_data):
    states, result = mem_data['states'], mem_data['result']
    pos = {int(k): i for i, k in enumerate(states.index)}
    rows = [(j, pos[int(k)]) for j, k in enumerate(t_index) if int(k) in pos]
    if not rows:
        return None
    nn_rows, mem_rows = (np.array(r) for r in zip(*rows, strict=True))
    e = result.energy[mem_rows][:, [mode_index(m) for m in BODY_MODES]]
    tot = e.sum(axis=1)
    keep = tot >= MIN_BODY_ENERGY_J
    if not keep.any():
        return {'compared': 0}
    share = e[keep] / tot[keep, None]
    est = body[nn_rows][keep]
    return {
        'compared': int(keep.sum()), 'min_body_energy_J': MIN_BODY_ENERGY_J,
        'mean_abs_diff': {m: float(np.mean(np.abs(est[:, i] - share[:, i])))
                          for i, m in enumerate(BODY_MODES)},
        'dominant_agreement': float(np.mean(np.argmax(est, 1) == np.argmax(share, 1))),
    }


def analyze_nn(path, vehicle, topic=MEASUREMENT_TOPIC, mem_data=None, model=None):
    """Run the NN detector on the bag's SuspensionMeasurement, if it can be run.

    Parameters
    ----------
    path : path-like
        Bag.
    vehicle : VehicleParams
        Checked against the model file's vehicle digest.
    topic : str
    mem_data : dict, optional
        ``data`` of :func:`his.analyze.bag_mem.analyze_mem`, for the comparison.
    model : path-like, optional
        NN model file (default: the shipped one).

    Returns
    -------
    tuple
        ``(report, data)``; ``report['available']`` is False with a ``reason`` when the
        bag has no measurements or the NN cannot be loaded; ``data`` holds ``t`` (s),
        ``index`` and ``ratios`` (name -> (N,)) for the figures (or is None).
    """
    reader = BagReader(path)
    read = read_deflections(reader, topic)
    if read is None:
        return {'available': False, 'reason': f'the bag has no {topic}'}, None
    t, index, s, invalid = read
    report = {'topic': topic, 'samples': int(len(t)), 'invalid_samples': int(invalid)}
    if len(t) < 2:
        report.update(available=False, reason=f'{topic} holds fewer than 2 valid samples')
        return report, None
    try:
        from his.nn.classifier import ModeRatioClassifier
    except ImportError as exc:
        report.update(available=False, reason=f'his.nn is not importable ({exc})')
        return report, None
    try:
        clf = ModeRatioClassifier(model, vehicle=vehicle)
    except (HisError, OSError) as exc:
        report.update(available=False, reason=f'the NN model cannot be loaded: {exc}')
        return report, None
    dt = float(np.median(np.diff(t)))
    body, _ = clf.estimate(s, dt)
    ratios = {m: body[:, i] for i, m in enumerate(BODY_MODES)}
    report.update(available=True, dt_s=dt,
                  mean_ratio={k: float(np.mean(v)) for k, v in ratios.items()},
                  versus_mem=(_compare_with_mem(index, body, mem_data) if mem_data else None))
    return report, {'t': t, 'index': index, 'ratios': ratios}

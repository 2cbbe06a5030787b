"""Training and evaluation of the full-car network (:mod:`his.nn.fullcar`): the data of
:mod:`his.nn.fullcar_data`, the Section 4.8 accuracy protocol and the Section 4.7 cases.

Kept apart from :mod:`his.nn.fullcar` (the model file and the streaming estimator that
``nn_node`` runs), so the node never imports the data generator or scikit-learn.
"""

import warnings

import numpy as np

from his.mem.modes import MODE_NAMES
from his.models import build_model
from his.nn.evaluate import VALIDATION_CASES, error_stats
from his.nn.fullcar import (
    FORMAT,
    FULLCAR_DEFAULTS,
    MODES,
    VERSION,
    FullCarClassifier,
    FullCarFeatures,
    feature_ratios,
    fullcar_inputs,
)
from his.nn.fullcar_data import simulate_full
from his.nn.network import from_sklearn
from his.scenarios import run_scenario


def train_fullcar(vehicle, seed=0, settings=None, progress=None):
    """Train the full-car network; returns ``(meta, PlaneNetwork, A, B, G)``.

    ``settings`` overrides :data:`FULLCAR_DEFAULTS`. ``progress(1)`` after each epoch. The
    shipped file is ``save_fullcar(DEFAULT_FULLCAR_MODEL, *train_fullcar(suv))``.
    """
    from sklearn.exceptions import ConvergenceWarning  # sklearn: deferred, training only
    from sklearn.neural_network import MLPRegressor
    cfg = dict(FULLCAR_DEFAULTS, **(settings or {}))
    feats = FullCarFeatures(vehicle)
    rng = np.random.default_rng([seed, 7])
    data = simulate_full(feats, rng, n_segments=cfg['segments'], duration=cfg['duration_s'],
                         dt=cfg['dt_s'], rate_filter=cfg['rate_filter'],
                         hub_tau=cfg['hub_tau_s'])
    idx = np.sort(rng.choice(len(data.ratio), min(cfg['samples'], len(data.ratio)),
                             replace=False))
    x = fullcar_inputs(data.zeta[idx], feats.A, feats.B)
    net = MLPRegressor(hidden_layer_sizes=(45,), activation='tanh', learning_rate_init=3e-3,
                       batch_size=256, max_iter=1, warm_start=True, random_state=int(seed),
                       tol=0.0)
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', ConvergenceWarning)
        for _ in range(int(cfg['epochs'])):
            net.fit(x, data.ratio[idx])
            if progress is not None:
                progress(1)
    meta = {'format': FORMAT, 'version': VERSION, 'vehicle': vehicle.name,
            'vehicle_digest': vehicle.digest(), 'modes': list(MODES), 'seed': int(seed),
            'settings': cfg, 'samples': int(len(idx)), 'rate_filter': cfg['rate_filter'],
            'hub_tau_s': cfg['hub_tau_s'], 'inputs': ['s', 's_dot', 'hub_accel', 'hub_vel']}
    return meta, from_sklearn(net), feats.A, feats.B, feats.G


def accuracy_fullcar(vehicle, path=None, seed=20_000, n_samples=4000, segments=192):
    """Section 4.8 protocol per mode ratio on fresh data.

    Returns dict mode -> stats (:func:`his.nn.evaluate.error_stats`) of the network, with
    ``feature_only`` (the reconstructed-state MEM alone) and ``classes_covered``.
    """
    clf = FullCarClassifier(path, vehicle)
    feats = FullCarFeatures(vehicle)
    data = simulate_full(feats, np.random.default_rng([seed, 7]), n_segments=segments,
                         rate_filter=clf.meta['rate_filter'], hub_tau=clf.meta['hub_tau_s'])
    pred = clf.ratios_of(data.zeta)
    plain = feature_ratios(data.zeta, clf.A, clf.B)
    out = {}
    rng = np.random.default_rng(seed)
    centres = np.arange(0.05, 1.0, 0.1)
    per = int(np.ceil(n_samples / len(centres)))
    for j, mode in enumerate(MODES):
        near = [np.flatnonzero(np.abs(data.ratio[:, j] - c) <= 0.005) for c in centres]
        idx = np.concatenate([rng.permutation(c)[:per] for c in near])
        idx = rng.permutation(idx)[:n_samples]
        if len(idx) == 0:
            out[mode] = {'n': 0}
            continue
        out[mode] = error_stats(pred[idx, j] - data.ratio[idx, j])
        out[mode]['feature_only'] = error_stats(plain[idx, j] - data.ratio[idx, j])
        out[mode]['classes_covered'] = int(sum(len(c) >= per for c in near))
    return out


def validation_fullcar(vehicle, path=None, cases=None, min_energy=1e-6):
    """The section 4.7 cases on the 10-DOF car: the seven ratios against the 7-DOF MEM.

    Hub accelerations: central differences of the 10-DOF wheel velocities (the plant node
    publishes the model's own ``q_ddot``). Per case: RMS of the seven ratio differences and
    the share of samples on which both name the same dominant mode of the seven (samples
    with MEM energy below ``min_energy`` J left out). dict case -> summary, or
    ``{'missing': reason}``.
    """
    clf = FullCarClassifier(path, vehicle)
    model = build_model(vehicle)
    out = {}
    for name in cases or VALIDATION_CASES:
        try:
            run = run_scenario(name)
        except (ImportError, AttributeError) as exc:
            out[name] = {'missing': str(exc)}
            continue
        tr, dt = run.trajectory, run.dt
        s = model.corner_deflection(tr.q7)
        a_u = np.gradient(tr.q7_dot[:, model.n_body:], dt, axis=0)
        pred = clf.estimate(s, a_u, dt)
        mem = run.mem.ratio[:, [list(MODE_NAMES).index(k) for k in MODES]]
        live = run.mem.total > min_energy
        diff = pred[live] - mem[live]
        agree = float(np.mean(np.argmax(pred[live], 1) == np.argmax(mem[live], 1)))
        out[name] = {'samples': int(live.sum()),
                     'rms_ratio_difference': float(np.sqrt(np.mean(diff ** 2))),
                     'dominant_agreement': agree,
                     'max_abs_difference': dict(zip(MODES, np.abs(diff).max(axis=0).tolist(),
                                                    strict=True))}
    return out

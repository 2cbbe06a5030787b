"""Training of the two plane networks (thesis section 4.5) and the half cars of a full car.

:func:`half_cars` derives the pitch- and roll-plane 4-DOF models of a full-car set the way
the shipped Table 4.1 sets were reconstructed (half the sprung mass and inertia, one wheel
per axle / side, roll-plane values the front/rear means); for the Table 3.2 SUV it gives
exactly ``pitch_half_car_table4_1`` and ``roll_half_car_table4_1``.
"""


import numpy as np

from his.errors import ParameterError
from his.models.linear import pitch_half_car, roll_half_car
from his.nn import interpret
from his.nn.features import (
    DEFAULT_RATE_TAU_S,
    DEFAULT_SAVGOL,
    SECOND_DERIVATIVE_SAVGOL,
    PlaneFeatures,
)
from his.nn.halfcar_data import class_balanced, ratio_balanced, simulate_plane
from his.nn.network import train_network
from his.params.vehicle import vehicle_from_mapping

#: Training settings of the shipped model (one to two minutes on 2 cores). ``targets``:
#: ``'interpolated'`` (default; :func:`interpret.interpolated_targets` of every ratio,
#: ``per_bin`` samples in each of ``bins`` ratio bins, read with the ``'segment'``
#: interpretation) or ``'class'`` (the thesis's class codes of the samples within
#: ``half_width`` of a class, ``per_class`` per class, read with ``'floor'``).
#: ``derivatives``: 2 (default) fits the features on ``[s, s_dot, s_ddot]``, 1 on
#: ``[s, s_dot]`` (the second shipped model); only the fitted features use 2.
DEFAULTS = {'segments': 256, 'duration_s': 4.0, 'dt_s': 1e-3, 'per_class': 2000,
            'half_width': 0.01, 'epochs': 200, 'feature_kind': 'fitted',
            'rate_filter': dict(SECOND_DERIVATIVE_SAVGOL), 'targets': 'interpolated', 'bins': 20,
            'per_bin': 4400, 'derivatives': 2}
#: Settings of the first shipped model (5 ms low-pass rates, class targets).
LEGACY = {'rate_filter': {'kind': 'lowpass1', 'tau': DEFAULT_RATE_TAU_S}, 'targets': 'class',
          'feature_kind': 'joint', 'derivatives': 1}
#: Settings of the second shipped model (fitted features of s and s_dot only, 25-sample
#: quadratic Savitzky-Golay rates).
FIRST_DERIVATIVE = {'derivatives': 1, 'rate_filter': dict(DEFAULT_SAVGOL)}
TARGETS = ('interpolated', 'class')


def half_cars(vehicle):
    """Pitch- and roll-plane VehicleParams of a full-car set."""
    v = vehicle

    def p(value, unit):
        value = np.asarray(value, dtype=float)
        return {'value': value.tolist() if value.ndim else float(value), 'unit': unit}
    ks, cs, kt, mu = v['k_s'], v['c_s'], v['k_t'], v['m_u']
    pitch = {'name': f'{v.name}_pitch_half', 'source': f'pitch plane of {v.name}',
             'layout': 'pitch_half_car', 'parameters': {
                 'm_s': p(v['m_s'] / 2, 'kg'), 'I_yy': p(v['I_yy'] / 2, 'kg*m^2'),
                 'm_u': p([mu[:2].mean(), mu[2:].mean()], 'kg'),
                 'l_f': p(v['l_f'], 'm'), 'l_r': p(v['l_r'], 'm'),
                 'k_s': p([ks[:2].mean(), ks[2:].mean()], 'N/m'),
                 'c_s': p([cs[:2].mean(), cs[2:].mean()], 'N*s/m'),
                 'k_t': p([kt[:2].mean(), kt[2:].mean()], 'N/m')}}
    side = np.array([[0.5, 0, 0.5, 0], [0, 0.5, 0, 0.5]])
    roll = {'name': f'{v.name}_roll_half', 'source': f'roll plane of {v.name}',
            'layout': 'roll_half_car', 'parameters': {
                'm_s': p(v['m_s'] / 2, 'kg'), 'I_xx': p(v['I_xx'] / 2, 'kg*m^2'),
                'm_u': p(side @ mu, 'kg'), 't': p((v['t_f'] + v['t_r']) / 2, 'm'),
                'k_s': p(side @ ks, 'N/m'), 'c_s': p(side @ cs, 'N*s/m'),
                'k_t': p(side @ kt, 'N/m'), 'k_tr': p(0.0, 'N*m/rad')}}
    return vehicle_from_mapping(pitch), vehicle_from_mapping(roll)


def plane_features(vehicle, kind='joint'):
    """{'pitch': PlaneFeatures, 'roll': PlaneFeatures} of a full-car set.

    ``kind='fitted'`` gives the joint features, to be :meth:`PlaneFeatures.fit` on data.
    """
    hp, hr = half_cars(vehicle)
    kind = 'joint' if kind == 'fitted' else kind
    return {'pitch': PlaneFeatures(pitch_half_car(hp), kind),
            'roll': PlaneFeatures(roll_half_car(hr), kind)}


def make_plane_data(features, seed, settings):
    """Simulate one plane's data set with a seed (see :mod:`his.nn.halfcar_data`)."""
    rng = np.random.default_rng(seed)
    return simulate_plane(features, rng, n_segments=settings['segments'],
                          duration=settings['duration_s'], dt=settings['dt_s'],
                          rate_filter=settings.get('rate_filter'),
                          derivatives=settings.get('derivatives', 1),
                          noise_m=settings.get('deflection_noise_m', 0.0))


def train_model(vehicle, seed=0, settings=None, progress=None):
    """Generate the data and train both plane networks.

    Parameters
    ----------
    vehicle : VehicleParams
        Full-car set (layout ``full_car``).
    seed : int
    settings : dict, optional
        Overrides of :data:`DEFAULTS`.
    progress : callable, optional
        ``progress(n)`` after each step; the total is ``2 * (epochs + 1)``.

    Returns
    -------
    meta : dict
    planes : dict
        plane -> (PlaneNetwork, A, B), ready for :func:`his.nn.modelfile.save_model`.
    """
    cfg = dict(DEFAULTS, **(settings or {}))
    if cfg['targets'] not in TARGETS:
        raise ParameterError(f'targets {cfg["targets"]!r} must be one of {TARGETS}')
    if cfg['feature_kind'] != 'fitted':
        cfg['derivatives'] = 1                 # the second derivative enters through the fit
    if cfg['derivatives'] not in (1, 2):
        raise ParameterError(f'derivatives {cfg["derivatives"]!r} must be 1 or 2')
    feats = plane_features(vehicle, cfg['feature_kind'])
    planes, stats = {}, {}
    tick = (lambda: progress(1)) if progress else None
    for k, (name, f) in enumerate(feats.items()):
        data = make_plane_data(f, [seed, k, 0], cfg)
        if cfg['feature_kind'] == 'fitted':
            f.fit(data.z, data.coef)
            data.x, data.total = f.inputs(data.s, data.s_dot, data.s_ddot)
        rng = np.random.default_rng([seed, k, 1])
        if cfg['targets'] == 'class':
            idx, lab, counts = class_balanced(data, rng, interpret.RATIO_CLASSES,
                                              cfg['half_width'], cfg['per_class'])
            targets = interpret.targets_of_class(lab)
        else:
            idx, counts = ratio_balanced(data, rng, cfg['bins'], cfg['per_bin'])
            targets = interpret.interpolated_targets(data.ratio[idx])
        if progress:
            progress(1)
        net = train_network(data.x[idx], targets, seed=seed, max_iter=cfg['epochs'],
                            progress=tick)
        planes[name] = (net, f.A, f.B)
        stats[name] = {'half_car': f.model.params.name, 'samples': int(len(idx)),
                       ('available_per_class' if cfg['targets'] == 'class' else
                        'available_per_bin'): counts.tolist()}
    hp, hr = half_cars(vehicle)
    meta = {'vehicle': vehicle.name, 'vehicle_digest': vehicle.digest(),
            'plane_digests': {'pitch': hp.digest(), 'roll': hr.digest()},
            'feature_kind': cfg['feature_kind'], 'rate_tau_s': DEFAULT_RATE_TAU_S,
            'derivatives': cfg['derivatives'],
            'rate_filter': cfg['rate_filter'],
            'interpretation': 'segment' if cfg['targets'] == 'interpolated' else 'floor',
            'dt_s': cfg['dt_s'], 'seed': int(seed), 'settings': cfg, 'training': stats,
            'hidden_units': int(planes['pitch'][0].w_hidden.shape[0])}
    return meta, planes

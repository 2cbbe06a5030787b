"""``his nn``: train and evaluate the mode-ratio networks (thesis Ch 4, docs/nn.md)."""

import json
from pathlib import Path

from his.params.vehicle import DEFAULT_VEHICLE


def _train(args):
    from tqdm import tqdm

    from his.errors import ParameterError
    from his.nn.modelfile import save_model
    from his.nn.train import DEFAULTS, train_model
    from his.params import load_vehicle
    vehicle = load_vehicle(args.params)
    if vehicle.layout != 'full_car':
        raise ParameterError(f'--params {args.params!r} has layout {vehicle.layout}; his nn '
                             f'train needs a full_car set (the half cars are derived from it)')
    if args.full_car:
        return _train_full_car(vehicle, args)
    settings = {}
    if args.legacy:
        from his.nn.train import LEGACY
        settings.update(LEGACY)
    if args.features:
        settings['feature_kind'] = args.features
    if args.first_derivative:
        from his.nn.train import FIRST_DERIVATIVE
        settings.update(FIRST_DERIVATIVE)
    if args.rates:
        from his.nn.features import DEFAULT_RATE_TAU_S, DEFAULT_SAVGOL, SECOND_DERIVATIVE_SAVGOL
        settings['rate_filter'] = {
            'savgol': dict(DEFAULT_SAVGOL), 'savgol_cubic': dict(SECOND_DERIVATIVE_SAVGOL),
            'lowpass1': {'kind': 'lowpass1', 'tau': DEFAULT_RATE_TAU_S}}[args.rates]
    if args.targets:
        settings['targets'] = args.targets
    if args.epochs:
        settings['epochs'] = args.epochs
    if args.noise:
        settings['deflection_noise_m'] = args.noise
    total = 2 * (settings.get('epochs', DEFAULTS['epochs']) + 1)
    with tqdm(total=total, desc='his nn train', unit='step', disable=args.quiet) as bar:
        meta, planes = train_model(vehicle, seed=args.seed, settings=settings,
                                   progress=bar.update)
    out = Path(args.out or f'models/mode_ratio_{vehicle.name}_seed{args.seed}.npz')
    save_model(out, meta, planes)
    print(f'wrote {out} (vehicle {vehicle.name}, seed {args.seed})')
    return 0


def _train_full_car(vehicle, args):
    """``his nn train --full-car``: the seven-ratio full-car network (docs/nn.md)."""
    from tqdm import tqdm

    from his.nn.fullcar import FULLCAR_DEFAULTS, save_fullcar
    from his.nn.fullcar_train import train_fullcar
    settings = {'epochs': args.epochs} if args.epochs else {}
    total = settings.get('epochs', FULLCAR_DEFAULTS['epochs'])
    with tqdm(total=total, desc='his nn train --full-car', unit='epoch',
              disable=args.quiet) as bar:
        res = train_fullcar(vehicle, seed=args.seed, settings=settings, progress=bar.update)
    out = Path(args.out or f'models/mode_ratio_fullcar_{vehicle.name}_seed{args.seed}.npz')
    save_fullcar(out, *res)
    print(f'wrote {out} (full car, vehicle {vehicle.name}, seed {args.seed})')
    return 0


def _full_car(vehicle, args):
    """Beyond the thesis: the full-car network, all seven mode ratios (docs/nn.md)."""
    from his.nn.fullcar import DEFAULT_FULLCAR_MODEL, load_fullcar
    from his.nn.fullcar_train import accuracy_fullcar, validation_fullcar
    path = args.fullcar_model or DEFAULT_FULLCAR_MODEL
    meta = load_fullcar(path, vehicle)[0]
    out = {'note': 'beyond the thesis (future work #4): the seven MEM ratios (eq 3.16) from '
                   'the 4 deflections and the 4 wheel-hub accelerations (model-based state '
                   'reconstruction + network); section 4.8 protocol per mode ratio on fresh '
                   '7-DOF data; feature_only = the reconstructed-state MEM without network; '
                   'validation: the section 4.7 cases on the 10-DOF car, dominant mode of '
                   'seven',
           'model': str(args.fullcar_model or 'shipped default'),
           'inputs': meta.get('inputs'), 'rate_filter': meta.get('rate_filter'),
           'hub_tau_s': meta.get('hub_tau_s'),
           'accuracy': accuracy_fullcar(vehicle, path, n_samples=args.samples)}
    if not args.no_validation:
        out['validation'] = validation_fullcar(vehicle, path)
    return out


def _evaluate(args):
    from his.nn.classifier import ModeRatioClassifier
    from his.nn.evaluate import (
        GOAL_AGREEMENT,
        GOAL_CI,
        THESIS_ACCURACY,
        accuracy,
        validation,
    )
    from his.params import load_vehicle
    vehicle = load_vehicle(args.params)
    if args.bag:
        from his.nn.evaluate import compare_bag
        res = compare_bag(args.bag, plot_dir=args.plot)
        if args.json:
            print(json.dumps(res, indent=2))
        else:
            print(f'{args.bag}: {res["joined_samples"]} samples, RMS '
                  f'{res["rms_ratio_difference"]:.3f}, dominant agreement '
                  f'{100 * res["dominant_agreement"]:.1f} %')
        return 0
    clf = ModeRatioClassifier(args.model, vehicle=vehicle, method=args.method,
                              combination=args.combination)
    report = {'model': str(args.model or 'shipped default'), 'vehicle': vehicle.name,
              'interpretation': clf.method, 'rate_filter': clf.rate_spec,
              'combination': args.combination,
              'feature_kind': clf.meta.get('feature_kind'),
              'thesis_accuracy': THESIS_ACCURACY, 'goal_ci95_abs': GOAL_CI,
              'goal_dominant_agreement': GOAL_AGREEMENT,
              'deflection_noise_m': args.noise,
              'accuracy': accuracy(clf, vehicle, n_samples=args.samples, noise_m=args.noise),
              'full_car_classifier': _full_car(vehicle, args)}
    if not args.no_validation:
        report['validation'] = validation(clf, vehicle, plot_dir=args.plot)
    if args.json:
        print(json.dumps(report, indent=2))
        return 0
    print(f'model {report["model"]} for {vehicle.name}, interpretation {clf.method}')
    for plane, res in report['accuracy'].items():
        for exc, st in res.items():
            lo, hi = st['ci95']
            print(f'  {plane:5s} {exc:12s} n={st["n"]} mean {100 * st["mean"]:+.2f} %  '
                  f'95 % [{100 * lo:+.1f}, {100 * hi:+.1f}] %')
    for mode, st in report['full_car_classifier']['accuracy'].items():
        if st.get('n'):
            lo, hi = st['ci95']
            flo, fhi = st['feature_only']['ci95']
            print(f'  full car {mode:13s} n={st["n"]} mean {100 * st["mean"]:+.2f} %  '
                  f'95 % [{100 * lo:+.1f}, {100 * hi:+.1f}] % (features alone '
                  f'[{100 * flo:+.1f}, {100 * fhi:+.1f}] %)')
    for case, st in report['full_car_classifier'].get('validation', {}).items():
        if 'missing' not in st:
            print(f'  full car {case}: RMS {st["rms_ratio_difference"]:.3f}, dominant '
                  f'agreement (7 modes) {100 * st["dominant_agreement"]:.1f} %')
    for case, st in report.get('validation', {}).items():
        if 'missing' in st:
            print(f'  {case}: MISSING ({st["missing"]})')
        else:
            print(f'  {case} [{st["plant"]}]: RMS {st["rms_ratio_difference"]:.3f}, dominant '
                  f'agreement {100 * st["dominant_agreement"]:.1f} %')
    return 0


def register(subparsers):
    """Add the ``nn`` command group."""
    parser = subparsers.add_parser(
        'nn', help='mode-ratio neural networks (thesis Ch 4)',
        description='Two plane networks that estimate the bounce/pitch/roll mode ratios from '
                    'the four suspension deflections only (docs/nn.md).')
    sub = parser.add_subparsers(dest='nn_command', required=True)
    tr = sub.add_parser('train', help='generate half-car data and train both networks',
                        description='Reproducible for a given seed. Writes models/*.npz.')
    tr.add_argument('--params', default=DEFAULT_VEHICLE,
                    help='full-car parameter set: shipped name or YAML file')
    tr.add_argument('--seed', type=int, default=0, help='random seed (data and weights)')
    tr.add_argument('--epochs', type=int, default=None, help='training epochs per network')
    tr.add_argument('--features', default=None, choices=('fitted', 'joint', 'thesis'),
                    help='feature extraction (docs/nn.md): fitted (default), joint, or eqs '
                         '4.5-4.8 literally')
    tr.add_argument('--legacy', action='store_true',
                    help='the first shipped recipe: 5 ms low-pass rates, class targets, '
                         'floor interpretation (docs/nn.md, before/after table)')
    tr.add_argument('--rates', default=None, choices=('savgol_cubic', 'savgol', 'lowpass1'),
                    help='rate estimator (docs/nn.md "Rates"): savgol_cubic (61 samples, '
                         'cubic; default), savgol (25 samples, quadratic; default of '
                         '--first-derivative and --legacy --rates savgol) or the 5 ms low-pass')
    tr.add_argument('--targets', default=None, choices=('interpolated', 'class'),
                    help='training targets: interpolated codes of every ratio (default) or '
                         "the thesis's class codes")
    tr.add_argument('--first-derivative', action='store_true',
                    help='fitted features of s and s_dot only (the second shipped model), '
                         'without the second derivative (docs/nn.md)')
    tr.add_argument('--noise', type=float, default=0.0, metavar='M',
                    help='white deflection noise RMS (m) in the training data (default 0)')
    tr.add_argument('--full-car', action='store_true',
                    help='train the full-car network instead (seven mode ratios from '
                         'deflections and hub accelerations; docs/nn.md)')
    tr.add_argument('--out', default=None, help='output file (default models/...npz)')
    tr.add_argument('--quiet', action='store_true', help='no progress bar')
    tr.set_defaults(func=_train)
    ev = sub.add_parser('evaluate', help='accuracy protocol (sec 4.8) and validation (4.7)')
    ev.add_argument('--model', default=None, help='model file (default: the shipped one)')
    ev.add_argument('--params', default=DEFAULT_VEHICLE, help='full-car parameter set')
    ev.add_argument('--fullcar-model', default=None,
                    help='full-car model file (default: the shipped one)')
    ev.add_argument('--method', default=None, choices=('segment', 'floor', 'thesis'),
                    help='interpretation of eqs 4.11-4.12 (docs/nn.md); default: the '
                         "model file's")
    ev.add_argument('--combination', default='energy', choices=('energy', 'thesis'),
                    help='plane combination of section 4.6 (docs/nn.md)')
    ev.add_argument('--samples', type=int, default=4000, help='samples per plane (sec 4.8)')
    ev.add_argument('--noise', type=float, default=0.0, metavar='M',
                    help='white deflection noise RMS (m) in the protocol data (default 0)')
    ev.add_argument('--plot', default=None, metavar='DIR',
                    help='write NN-vs-MEM figures of the validation cases (PNG) into DIR')
    ev.add_argument('--bag', default=None, metavar='DIR',
                    help='only compare /his/mode_ratio_nn with /his/mode_energy in a recorded '
                         'bag (e.g. of a stack running nn_node and mem_node side by side)')
    ev.add_argument('--no-validation', action='store_true', help='skip the 10-DOF cases')
    ev.add_argument('--json', action='store_true', help='print JSON')
    ev.set_defaults(func=_evaluate)

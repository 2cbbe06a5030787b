"""Thesis Chapter 4 findings with the shipped mode-ratio networks (docs/nn.md).

Rows ``{finding, thesis, ours, difference, ok, note}``: the accuracy protocol of
Section 4.8 per plane, and the four validation cases of Section 4.7 on the 10-DOF car
(dominant-mode agreement with the MEM; the thesis shows figures only, so its column
states the claim), and beyond the thesis (future work #4) the full-car classifier's
protocol per mode ratio. ``args.quick`` (if present) runs the protocols on 1000 samples.
"""

from his.nn.classifier import ModeRatioClassifier
from his.nn.evaluate import GOAL_AGREEMENT, GOAL_CI, THESIS_ACCURACY, accuracy, validation
from his.nn.fullcar_train import accuracy_fullcar
from his.params import load_vehicle
from his.params.vehicle import DEFAULT_VEHICLE


def _row(finding, thesis, ours, difference, ok, note=''):
    return {'finding': finding, 'thesis': thesis, 'ours': ours, 'difference': difference,
            'ok': bool(ok), 'note': note}


def run(args=None):
    """Rows of the Chapter 4 reproduction."""
    vehicle = load_vehicle(getattr(args, 'params', None) or DEFAULT_VEHICLE)
    clf = ModeRatioClassifier(getattr(args, 'model', None), vehicle=vehicle)
    n = 1000 if getattr(args, 'quick', False) else 4000
    rows = []
    t_mean, (t_lo, t_hi) = THESIS_ACCURACY['mean'], THESIS_ACCURACY['ci95']
    for plane, res in accuracy(clf, vehicle, n_samples=n).items():
        st = res['training_mix']
        lo, hi = st['ci95']
        rows.append(_row(
            f'sec 4.8 {plane}-plane error, {st["n"]} between-class samples',
            f'mean {100 * t_mean:+.2f} %, 95 % [{100 * t_lo:+.1f}, {100 * t_hi:+.1f}] %',
            f'mean {100 * st["mean"]:+.2f} %, 95 % [{100 * lo:+.1f}, {100 * hi:+.1f}] %',
            f'interval width {100 * (hi - lo):.1f} % vs {100 * (t_hi - t_lo):.1f} %',
            (hi - lo) <= (t_hi - t_lo) + 1e-9,
            f'goal +-{100 * GOAL_CI:.1f} % {"met" if st["within_goal"] else "NOT met"}; '
            f'road-excited samples: 95 % {[round(100 * v, 1) for v in res["road"]["ci95"]]} %'))
    for case, st in validation(clf, vehicle).items():
        if 'missing' in st:
            rows.append(_row(f'sec 4.7 {case}', 'NN matches MEM', 'not run', '', False,
                             st['missing']))
            continue
        agree = st['dominant_agreement']
        rows.append(_row(
            f'sec 4.7 {case}: dominant body mode NN vs MEM', 'good agreement (figures)',
            f'{100 * agree:.1f} % agree, RMS {st["rms_ratio_difference"]:.3f}',
            f'{100 * (agree - GOAL_AGREEMENT):+.1f} % vs goal {100 * GOAL_AGREEMENT:.0f} %',
            agree >= GOAL_AGREEMENT, f'plant {st["plant"]}, {st["samples"]} samples'))
    for mode, st in accuracy_fullcar(vehicle, n_samples=n).items():
        if not st.get('n'):
            rows.append(_row(f'future work #4: full-car {mode} ratio', 'not done', 'no samples',
                             '', False))
            continue
        lo, hi = st['ci95']
        flo, fhi = st['feature_only']['ci95']
        rows.append(_row(
            f'future work #4: full-car {mode} ratio error, {st["n"]} between-class samples',
            'not done (future work)',
            f'mean {100 * st["mean"]:+.2f} %, 95 % [{100 * lo:+.1f}, {100 * hi:+.1f}] %',
            f'goal +-{100 * GOAL_CI:.1f} %', st['within_goal'],
            f'deflections + hub accelerations; reconstructed-state MEM alone '
            f'[{100 * flo:+.1f}, {100 * fhi:+.1f}] %'))
    return rows

"""Accuracy protocol (thesis section 4.8) and validation cases (section 4.7).

Accuracy: fresh half-car data (seeds disjoint from training) whose MEM plane ratio lies
within +-0.005 of a between-class value 0.05, 0.15, ..., 0.95; 4000 samples per plane
(class-balanced), error = NN ratio - MEM ratio. The distribution is not normal (thesis), so
its 95 % interval is the empirical 2.5 / 97.5 percentiles. Reported for the training
excitation (inertial body loads: manoeuvres) and, for reference, for road input, which the
deflections cannot resolve (docs/nn.md: the MEM counts the absolute kinetic energy of a body
that follows the road, which leaves no trace in the deflections).

Validation: deflections of the full car through the classifier, against the MEM of the
7-DOF model on the same run, restricted to the three body modes and renormalised
(``eta_j / (eta_bounce + eta_pitch + eta_roll)``). Per case: RMS difference of the three
ratios, and the share of samples on which both name the same dominant body mode (samples
where the MEM body energy is below 1e-6 J are left out: no mode dominates).
"""

from pathlib import Path

import numpy as np

from his.errors import BagError
from his.mem import MotionModeEnergy
from his.mem.modes import mode_index
from his.models import build_model
from his.nn import interpret
from his.nn.halfcar_data import class_balanced
from his.nn.train import DEFAULTS, make_plane_data, plane_features
from his.road.profiles import SineRoad
from his.sim.plant import simulate

THESIS_ACCURACY = {'mean': 0.0026, 'ci95': (-0.042, 0.05)}
GOAL_CI = 0.025
GOAL_AGREEMENT = 0.98
VALIDATION_CASES = ('ground_excitation_2hz', 'fishhook_75kmh', 'brake_steer_80kmh',
                    'brake_steer_120kmh')
BODY = ('body_bounce', 'body_pitch', 'body_roll')


def error_stats(err):
    """Error statistics of the Section 4.8 protocol: n, mean, 95 % interval, RMS, within goal."""
    lo, hi = np.percentile(err, [2.5, 97.5])
    return {'n': int(len(err)), 'mean': float(err.mean()), 'ci95': [float(lo), float(hi)],
            'rms': float(np.sqrt(np.mean(err ** 2))),
            'within_goal': bool(lo >= -GOAL_CI and hi <= GOAL_CI)}


def accuracy(clf, vehicle, n_samples=4000, seed=10_000, segments=192, noise_m=0.0):
    """Section 4.8 protocol per plane; dict plane -> {excitation -> stats}.

    ``noise_m``: white deflection noise RMS (m) in the protocol data (default none, as the
    plant node).
    """
    feats = plane_features(vehicle, clf.meta.get('feature_kind', 'joint'))
    centres = np.arange(0.05, 1.0, 0.1)
    out = {}
    for k, (plane, f) in enumerate(feats.items()):
        res = {}
        for j, (label, share) in enumerate((('training_mix', None), ('road', 1.0))):
            # the model's own rate estimator (as in its training data and in the node)
            cfg = dict(DEFAULTS, segments=segments, rate_filter=clf.rate_spec,
                       derivatives=clf.derivatives, deflection_noise_m=noise_m)
            if share is None:
                data = make_plane_data(f, [seed, k, j], cfg)
            else:
                from his.nn.halfcar_data import simulate_plane
                data = simulate_plane(f, np.random.default_rng([seed, k, j]),
                                      n_segments=segments, duration=cfg['duration_s'],
                                      dt=cfg['dt_s'], road_share=share,
                                      rate_filter=clf.rate_spec,
                                      derivatives=clf.derivatives, noise_m=noise_m)
            rng = np.random.default_rng([seed, k, j, 1])
            per = int(np.ceil(n_samples / len(centres)))
            idx, _, _ = class_balanced(data, rng, centres, 0.005, per)
            idx = idx[rng.permutation(len(idx))[:n_samples]]
            r, _ = clf.plane_ratio(plane, data.s[idx], data.s_dot[idx],
                                   s_ddot=data.s_ddot[idx])
            res[label] = error_stats(r - data.ratio[idx])
        out[plane] = res
    return out


def mem_body_ratios(vehicle, q7, q7_dot, z_g=None):
    """MEM body ratios (N, 3) bounce, pitch, roll of 7-DOF states, and body energy (N,)."""
    mem = MotionModeEnergy(build_model(vehicle))
    res = mem.compute(np.hstack([q7, q7_dot]), z_g)
    e = res.energy[:, [mode_index(m) for m in BODY]]
    tot = e.sum(axis=1)
    ratios = np.divide(e, tot[:, None], out=np.zeros_like(e), where=tot[:, None] > 0)
    return ratios, tot


def compare(nn_ratios, mem_ratios, mem_energy, min_energy=1e-6):
    """RMS ratio difference and dominant-mode agreement of two (N, 3) ratio series."""
    live = mem_energy > min_energy
    diff = nn_ratios[live] - mem_ratios[live]
    agree = np.argmax(nn_ratios[live], 1) == np.argmax(mem_ratios[live], 1)
    return {'samples': int(live.sum()), 'rms_ratio_difference': float(np.sqrt(np.mean(diff ** 2)))
            if live.any() else None,
            'dominant_agreement': float(agree.mean()) if live.any() else None,
            'goal_met': bool(live.any() and agree.mean() >= GOAL_AGREEMENT)}


def deflections_7dof(vehicle, q7):
    """Corner deflections (N, 4) of 7-DOF coordinates."""
    return build_model(vehicle).corner_deflection(q7)


def run_case(clf, vehicle, name, dt=1e-3):
    """One validation case; returns (summary dict, series dict) or raises ImportError."""
    try:
        from his.scenarios import run_scenario
        traj = run_scenario(name, dt=dt)
        q7, q7d, zg, t = traj.q7, traj.q7_dot, traj.z_g, traj.t
        plant = '10dof'
    except (ImportError, AttributeError):
        if name != 'ground_excitation_2hz':
            raise ImportError(
                f'his.scenarios.run_scenario is not available for {name!r}') from None
        amp = np.array([0.01, -0.02, 0.01, -0.02])            # eq 4.13: A1 = -0.5 A2 = ...
        run = simulate(build_model(vehicle), SineRoad(amp, 2.0), 5.0, dt)
        t, X, zg = run['t'], run['X'], run['z_g']
        q7, q7d = X[:, :7], X[:, 7:]
        plant = '7dof (10-DOF scenario missing)'
    s = deflections_7dof(vehicle, q7)
    nn, _ = clf.estimate(s, dt)
    mem, e = mem_body_ratios(vehicle, q7, q7d, zg)
    summary = dict(compare(nn, mem, e), plant=plant, duration_s=float(t[-1] - t[0]))
    return summary, {'t': t, 'nn': nn, 'mem': mem, 's': s}


def validation(clf, vehicle, cases=VALIDATION_CASES, plot_dir=None):
    """dict case -> summary (or {'missing': reason}); with plot_dir, one PNG per case."""
    out = {}
    for name in cases:
        try:
            summary, series = run_case(clf, vehicle, name)
        except ImportError as exc:
            out[name] = {'missing': str(exc)}
            continue
        if plot_dir is not None:
            summary['figure'] = str(plot_case(name, series, summary, plot_dir))
        out[name] = summary
    return out


def compare_bag(path, plot_dir=None):
    """NN vs MEM from one recorded bag (``/his/mode_ratio_nn`` and ``/his/mode_energy``).

    The two are joined on ``sample_index``; the MEM body ratios are the ModeEnergy energies
    of body bounce, pitch and roll, renormalised as in :func:`mem_body_ratios`.
    """

    from his.bag.reader import BagReader
    mem, nn, stamp = {}, {}, {}
    slots = [mode_index(m) for m in BODY]
    with BagReader(path) as bag:
        for topic, _ts, msg in bag.decoded(['/his/mode_energy', '/his/mode_ratio_nn']):
            k = int(msg.sample_index)
            if topic == '/his/mode_energy':
                mem[k] = np.asarray(msg.energy, dtype=float)[slots]
            else:
                nn[k] = (msg.bounce, msg.pitch, msg.roll)
                stamp[k] = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
    common = sorted(set(mem) & set(nn))
    if not common:
        raise BagError(f'{path}: no sample has both /his/mode_energy and /his/mode_ratio_nn')
    e = np.array([mem[k] for k in common])
    tot = e.sum(axis=1)
    mem_r = np.divide(e, tot[:, None], out=np.zeros_like(e), where=tot[:, None] > 0)
    nn_r = np.array([nn[k] for k in common])
    summary = dict(compare(nn_r, mem_r, tot), bag=str(path), joined_samples=len(common),
                   mem_only=len(set(mem) - set(nn)), nn_only=len(set(nn) - set(mem)))
    if plot_dir is not None:
        series = {'t': np.array([stamp[k] for k in common]), 'nn': nn_r, 'mem': mem_r}
        summary['figure'] = str(plot_case(f'bag_{Path(path).name}', series, summary,
                                          plot_dir))
    return summary


def plot_case(name, series, summary, out_dir):
    """MEM (a) and NN (b) body ratios side by side, like thesis Figures 4.6-4.13."""

    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    try:
        from his.plot.style import MODE_COLOURS
    except ImportError:                                   # pragma: no cover
        MODE_COLOURS = {}
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.2), sharey=True)
    for ax, key, title in ((axes[0], 'mem', '(a) MEM'), (axes[1], 'nn', '(b) NN')):
        for j, mode in enumerate(BODY):
            ax.plot(series['t'], series[key][:, j], color=MODE_COLOURS.get(mode),
                    label=mode.replace('_', ' '))
        ax.set_title(title)
        ax.set_xlabel('time (s)')
        ax.grid(alpha=0.3)
    axes[0].set_ylabel('mode ratio (-)')
    axes[1].legend(loc='best', fontsize=8)
    fig.suptitle(f'{name}: RMS difference {summary["rms_ratio_difference"]:.3f}, dominant '
                 f'agreement {100 * summary["dominant_agreement"]:.1f} %', fontsize=10)
    fig.tight_layout()
    path = Path(out_dir) / f'nn_vs_mem_{name}.png'
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def class_probability_check(clf):
    """Outputs at the exact class codes map back to their classes (sanity of eq 4.11-4.12)."""
    p = interpret.probabilities(interpret.CLASS_CODES, clf.method)
    return float(np.abs(interpret.expected_ratio(p) - interpret.RATIO_CLASSES).max())

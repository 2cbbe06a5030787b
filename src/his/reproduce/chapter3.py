"""Thesis Chapter 3 (Section 3.6) studies re-run on the 10-DOF car: six findings.

Each study runs scenarios of ``his.scenarios`` offline (10-DOF car, MEM of the 7-DOF model
on ``car.body_wheel_state``) and returns table rows ``{finding, thesis, ours, difference,
ok, note}``; ``ok`` says whether the thesis's *trend or ordering* holds for us, not whether
the joules agree. docs/reproduction.md explains every difference.

Two readings of the MEM are reported where they differ:

- ``MEM`` (as implemented, the stack's mem_node): the state is taken relative to the
  static equilibrium the road imposes (docs/mem.md, "Ground input");
- ``absolute``: the same MEM with the road input ignored (x_g = 0), i.e. eqs 3.9-3.16 on
  the absolute body-wheel state, a literal reading of the thesis (which omits y_g).

``quick=True`` uses a 2 ms step and shorter runs and sweeps (the unit tests); the default
is the scenarios' 1 ms step.
"""

import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from his.analyze.run_summary import dominant_sequence
from his.mem import MODE_NAMES, MotionModeEnergy, mode_index
from his.plot.compare import bump_peaks_figure, fishhook_comparison_figure, noise_rms_figure
from his.plot.style import pyplot
from his.scenarios import load_scenario, run_scenario

BUMP_SPEEDS = (20, 30, 50)
THESIS_SEQUENCE = ('body_pitch', 'wheel_bounce', 'body_bounce', 'wheel_pitch')
THESIS_PEAK1 = (2076.0, 2411.0, 2600.0)     # J, body pitch, Section 3.6.2
THESIS_PEAK2 = (2688.0, 1522.0, 600.0)      # J, wheel bounce, Section 3.6.2
NOISE_FREQS = (1, 2, 3, 5, 8, 10, 12, 13, 14, 15, 16, 18, 20, 25, 30)
NOISE_FREQS_QUICK = (1, 15, 30)
ROLL_MODES = ('body_roll', 'wheel_roll')
WHEEL_MODES = ('wheel_bounce', 'wheel_roll', 'wheel_pitch', 'articulation')
BODY_MODES = ('body_roll', 'body_pitch', 'body_bounce')
#: Data the studies leave for the comparison figures (``his reproduce chapter3 --plots``).
FIGURE_DATA = {}


def _row(finding, thesis, ours, difference, ok, note='', judged=''):
    return {'finding': finding, 'thesis': thesis, 'ours': ours, 'difference': difference,
            'ok': bool(ok), 'note': note, 'judged': judged}


#: What ``ok`` compares in the rows whose thesis value is a number we do not match.
TREND_ONLY = 'only the trend over speed ({}); the joules are not compared'
SIGN_ONLY = ('only that the energy rises (ours > 0 %); the size of the rise is not '
             'compared (docs/reproduction.md, finding 5)')


def _absolute(run):
    return MotionModeEnergy(run.mem_model, alpha=run.scenario.mem['alpha_J'],
                            beta=run.scenario.mem['beta_J']).compute(run.mem_state)


def _sequence(run, result):
    seq = dominant_sequence(run.t, result.dominant, result.total, min_run_s=0.02,
                            min_energy_j=1.0)
    return [MODE_NAMES[m] for m, _, _ in seq]


def _peak(result, t, mode, window):
    sel = (t >= window[0]) & (t < window[1])
    return float(result.energy[sel, mode_index(mode)].max())


def _trend(values):
    d = np.diff(values)
    return 'increasing' if np.all(d > 0) else 'decreasing' if np.all(d < 0) else 'mixed'


def _pct(ours, thesis):
    return [round(100.0 * (o - t) / t, 1) for o, t in zip(ours, thesis, strict=True)]


# ---------------------------------------------------------------- findings 1 and 2: bumps
def bump_study(dt=None, quick=False):
    """Findings 1 (dominant-mode sequence) and 2 (front-impact peaks vs speed)."""
    runs = {}
    for v in BUMP_SPEEDS:
        name = f'bump_{v}kmh'
        runs[v] = run_scenario(name, dt=dt, duration=2.0 if quick else None)
    rows = []
    seqs = {v: _sequence(r, r.mem) for v, r in runs.items()}
    for v in BUMP_SPEEDS:
        ours = seqs[v]
        same_set = (set(ours[:2]) == set(THESIS_SEQUENCE[:2])
                    and set(ours[2:4]) == set(THESIS_SEQUENCE[2:4]))
        rows.append(_row(
            f'1. bump {v} km/h: dominant-mode sequence', ' -> '.join(THESIS_SEQUENCE),
            ' -> '.join(ours), 'same' if tuple(ours) == THESIS_SEQUENCE else
            ('same modes per impact, order within each impact swapped' if same_set
             else 'different'), tuple(ours) == THESIS_SEQUENCE,
            'front impact {body pitch, wheel bounce}, rear impact {body bounce, wheel pitch}'
            if same_set else ''))
    same = all(seqs[v] == seqs[BUMP_SPEEDS[0]] for v in BUMP_SPEEDS)
    rows.append(_row('1. bump: the sequence is the same at 20, 30 and 50 km/h', 'same',
                     'same' if same else 'differs', '' if same else 'differs', same))
    for label, reader in (('MEM', lambda r: r.mem), ('absolute', _absolute)):
        p1, p2 = [], []
        for r in runs.values():
            res = reader(r)
            sc = r.scenario
            t_rear = (sc.road['start_m'] + 2.79) / sc.speed     # rear wheels reach the bump
            p1.append(round(_peak(res, r.t, 'body_pitch', (0.0, t_rear)), 1))
            p2.append(round(_peak(res, r.t, 'wheel_bounce', (0.0, t_rear)), 1))
        FIGURE_DATA.setdefault('bump_peaks', {})[f'body pitch {label}'] = ('body_pitch', p1)
        FIGURE_DATA['bump_peaks'][f'wheel bounce {label}'] = ('wheel_bounce', p2)
        rows.append(_row(
            f'2. bump front impact: body-pitch peak (J) at 20/30/50 km/h grows [{label}]',
            list(THESIS_PEAK1), p1, f'{_pct(p1, THESIS_PEAK1)} %; trend {_trend(p1)}',
            _trend(p1) == 'increasing', judged=TREND_ONLY.format('increasing')))
        rows.append(_row(
            f'2. bump front impact: wheel-bounce peak (J) at 20/30/50 km/h shrinks [{label}]',
            list(THESIS_PEAK2), p2, f'{_pct(p2, THESIS_PEAK2)} %; trend {_trend(p2)}',
            _trend(p2) == 'decreasing', judged=TREND_ONLY.format('decreasing')))
    # The thesis's peak 1 against the road-imposed energy at the moment of contact: the
    # largest mode energy of the road-relative MEM while the front wheels are on the bump.
    contact = []
    for r in runs.values():
        sc = r.scenario
        t0 = sc.road['start_m'] / sc.speed
        t1 = t0 + sc.road['width_m'] / sc.speed + 0.005
        sel = (r.t >= t0) & (r.t <= t1)
        contact.append(round(float(r.mem.energy[sel].max()), 1))
    rows.append(_row(
        '2. bump: thesis peak 1 vs our road-relative energy at contact (J), grows with speed',
        list(THESIS_PEAK1), contact, f'{_pct(contact, THESIS_PEAK1)} %; trend {_trend(contact)}',
        _trend(contact) == 'increasing',
        'largest mode energy (wheel bounce) while the front wheels are on the bump; the '
        'thesis labels this peak body pitch (docs/reproduction.md)',
        judged=TREND_ONLY.format('increasing')))
    return rows


# ---------------------------------------------------------------- finding 3: potholes
def pothole_study(dt=None, quick=False):
    """Finding 3: roll modes at the front impact, articulation at the rear; pothole 2's
    wheel-mode peak barely there."""
    rows, wheel_peak = [], {}
    for name in ('pothole_shallow_100kmh', 'pothole_deep_100kmh'):
        r = run_scenario(name, dt=dt, duration=0.8 if quick else None)
        sc = r.scenario
        t_front = sc.road['start_m'] / sc.speed
        t_rear = (sc.road['start_m'] + 2.79) / sc.speed
        span = 0.1                                          # s after each contact
        front = (r.t >= t_front) & (r.t < t_front + span)
        rear = (r.t >= t_rear) & (r.t < t_rear + span)
        ratio = r.mem.ratio
        roll_f = max(ratio[front, mode_index(m)].max() for m in ROLL_MODES)
        roll_r = max(ratio[rear, mode_index(m)].max() for m in ROLL_MODES)
        art_f = ratio[front, mode_index('articulation')].max()
        art_r = ratio[rear, mode_index('articulation')].max()
        ok = roll_f > 0.2 and art_r > 0.2 and art_r > art_f
        rows.append(_row(
            f'3. {name}: roll modes at the front impact, articulation at the rear',
            'roll at front, articulation at rear',
            f'max roll-mode ratio front {roll_f:.2f} / rear {roll_r:.2f}; articulation '
            f'front {art_f:.2f} / rear {art_r:.2f}', 'same' if ok else 'differs', ok,
            'within 0.1 s of each contact'))
        for label, res in (('MEM', r.mem), ('absolute', _absolute(r))):
            wheel = max(res.energy[:, mode_index(m)].max() for m in WHEEL_MODES)
            body = max(res.energy[:, mode_index(m)].max() for m in BODY_MODES)
            wheel_peak.setdefault(label, {})[name] = (wheel, body)
    for label, peaks in wheel_peak.items():
        ws, wd = peaks['pothole_shallow_100kmh'][0], peaks['pothole_deep_100kmh'][0]
        rows.append(_row(
            f'3. deep pothole (a = -80 mm, b = 200 mm): wheel-mode peak barely there [{label}]',
            'second (wheel-mode) peak notably absent',
            f'peak wheel-mode energy deep {wd:.1f} J vs shallow {ws:.1f} J',
            f'ratio deep/shallow {wd / ws:.2f}', wd < 0.5 * ws))
    return rows


# ---------------------------------------------------------------- finding 4: highway exit
def highway_exit_study(dt=None, quick=False):
    """Finding 4: body pitch dominates 0-2 s, body roll once the steering starts."""
    r = run_scenario('highway_exit_120kmh', dt=dt, duration=4.0 if quick else None)
    dom = r.mem.dominant
    early = (r.t > 0.05) & (r.t < 2.0)
    late = (r.t > 2.5) & (r.t < 4.0)
    pitch = float(np.mean(dom[early] == mode_index('body_pitch')))
    roll = float(np.mean(dom[late] == mode_index('body_roll')))
    steer = np.flatnonzero(r.delta_sw > 0)
    take = np.flatnonzero((r.t > 2.0) & (dom == mode_index('body_roll')))
    t_take = float(r.t[take[0]]) if take.size else float('nan')
    return [_row('4. highway exit: body pitch dominates 0-2 s, body roll after the steer',
                 'pitch 0-2 s; roll after 2 s',
                 f'body pitch dominant {100 * pitch:.0f}% of 0.05-2 s; body roll dominant '
                 f'{100 * roll:.0f}% of 2.5-4 s; roll takes over at {t_take:.2f} s',
                 f'steer starts at {r.t[steer[0]]:.2f} s' if steer.size else '',
                 pitch > 0.9 and roll > 0.9)]


# ---------------------------------------------------------------- finding 5: fishhook
def fishhook_study(dt=None, quick=False):
    """Finding 5: energy rises with body-roll (+84%) and wheel-roll (+62%) excitation; RCF
    worst under wheel-roll excitation."""
    names = ('fishhook_75kmh', 'fishhook_75kmh_body_roll', 'fishhook_75kmh_wheel_roll')
    runs = {n: run_scenario(n, dt=dt) for n in names}     # the whole 5 s manoeuvre
    FIGURE_DATA['fishhook'] = runs
    mean_e = {n: float(np.mean(r.mem.total)) for n, r in runs.items()}
    peak_e = {n: float(np.max(r.mem.total)) for n, r in runs.items()}
    # RCF level during the manoeuvre (t >= the steer start): its 1st percentile, a minimum
    # that a single-sample spike of 1 - |LTR| (near-zero total unclipped load) cannot set.
    t0 = float(runs[names[0]].scenario.driver.get('t_start_s', 0.5))
    rcf = {n: float(np.percentile(r.rcf[r.t >= t0], 1)) for n, r in runs.items()}
    lifted = {n: float(np.mean(np.any(r.lift_off[r.t >= t0], axis=1)))
              for n, r in runs.items()}
    base = names[0]
    rows = []
    for n, thesis in ((names[1], 84.0), (names[2], 62.0)):
        inc = 100 * (mean_e[n] / mean_e[base] - 1)
        inc_peak = 100 * (peak_e[n] / peak_e[base] - 1)
        rows.append(_row(f'5. fishhook: total mode energy increase with '
                         f'{n.rsplit("_", 2)[-2]}-roll excitation (%)', thesis,
                         round(inc, 1), round(inc - thesis, 1), inc > 0,
                         f'time-mean of E over the run; peak E {inc_peak:+.1f}%',
                         judged=SIGN_ONLY))
    worst = min(rcf, key=rcf.get)
    rows.append(_row('5. fishhook: RCF is worst (lowest) under wheel-roll excitation',
                     'wheel-roll worst', {n: round(v, 3) for n, v in rcf.items()},
                     'same' if worst == names[2] else f'worst: {worst}', worst == names[2],
                     '1st percentile of the RCF (rollover critical factor 1 - |LTR|, LTR the '
                     'lateral load transfer ratio) over the manoeuvre; share of time with a '
                     'wheel lifted: ' + ', '.join(f'{n} {100 * b:.0f}%'
                                                  for n, b in lifted.items()),
                     judged='only which excitation gives the lowest RCF'))
    return rows


# ---------------------------------------------------------------- finding 6: noise study
def noise_rms(freq, dt=None, quick=False):
    """RMS of the noise in the articulation mode-ratio at one excitation frequency.

    The noise is the difference between the ratio with and without the white noise of the
    scenario (same sines), over t >= ``analysis.settle_s``.
    """

    sc = load_scenario(f'noise_articulation_{freq}hz')
    duration = 2.5 if quick else sc.duration
    settle = 1.5 if quick else float(sc.analysis.get('settle_s', 2.0))
    clean = replace(sc, road={**sc.road, 'noise_std_m': 0.0})
    k = mode_index('articulation')
    noisy_run = run_scenario(sc, dt=dt, duration=duration)
    clean_run = run_scenario(clean, dt=dt, duration=duration)
    sel = noisy_run.t >= settle
    diff = noisy_run.mem.ratio[sel, k] - clean_run.mem.ratio[sel, k]
    return float(np.sqrt(np.mean(diff ** 2))), float(np.mean(clean_run.mem.ratio[sel, k]))


def noise_study(dt=None, quick=False):
    """Finding 6: ratio-noise RMS highest at 1 Hz, lowest near the articulation frequency."""
    freqs = NOISE_FREQS_QUICK if quick else NOISE_FREQS
    rms = {f: noise_rms(f, dt, quick)[0] for f in freqs}
    FIGURE_DATA['noise'] = rms
    f_max, f_min = max(rms, key=rms.get), min(rms, key=rms.get)
    return [
        _row('6. noise study: RMS of the articulation-ratio noise is highest at 1 Hz',
             0.033, round(rms[f_max], 4) if f_max == 1 else round(rms[1], 4),
             f'max at {f_max} Hz ({rms[f_max]:.4f})', f_max == min(freqs),
             'RMS over f: ' + ', '.join(f'{f} Hz {v:.4f}' for f, v in rms.items())),
        _row('6. noise study: lowest near the articulation natural frequency (15 Hz)', 0.004,
             round(rms[f_min], 4), f'min at {f_min} Hz', 10 <= f_min <= 20,
             'articulation natural frequency 14.1 Hz (Table 3.3)'),
    ]


STUDIES = (bump_study, pothole_study, highway_exit_study, fishhook_study, noise_study)


def write_figures(out_dir):
    """Write the comparison figures of the last run as PNGs; returns their paths."""

    plt = pyplot()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []

    def save(fig, stem):
        fig.savefig(out / f'{stem}.png')
        plt.close(fig)
        written.append(out / f'{stem}.png')

    if 'bump_peaks' in FIGURE_DATA:
        save(bump_peaks_figure(BUMP_SPEEDS, FIGURE_DATA['bump_peaks'],
                               {'body_pitch': THESIS_PEAK1, 'wheel_bounce': THESIS_PEAK2}),
             'bump_front_impact_peaks')
    if 'fishhook' in FIGURE_DATA:
        save(fishhook_comparison_figure(FIGURE_DATA['fishhook']), 'fishhook_comparison')
    if 'noise' in FIGURE_DATA:
        rms = FIGURE_DATA['noise']
        save(noise_rms_figure(list(rms), list(rms.values())), 'noise_rms_vs_frequency')
    return written


def run(args):
    """All Chapter 3 findings as table rows (``his reproduce chapter3``).

    ``args.quick``: 2 ms step, shorter runs; ``args.dt``: step (s); ``args.plots``: a
    directory for the comparison figures (Figures 3.14-3.15, 3.17, the bump peaks).
    """
    dt = getattr(args, 'dt', None)
    quick = bool(getattr(args, 'quick', False))
    if quick and dt is None:
        dt = 2e-3
    FIGURE_DATA.clear()
    rows = []
    for study in STUDIES:
        rows.extend(study(dt=dt, quick=quick))
    plots = getattr(args, 'plots', None)
    if plots:
        for path in write_figures(plots):
            print(f'wrote {path}', file=sys.stderr)
    return rows

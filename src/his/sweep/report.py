"""``his sweep report DIR``: distributions, the change against passive, the worst cases.

Every case is compared with the ``passive`` case of the same vehicle, scenario, perturbation
and seed (the same true car on the same road): ``change = 100 (x / x_passive - 1)`` %.
Writes into ``DIR/report/``:

- ``distribution_all.png``: per metric (all of the study's), the distribution of its value
  over the cases of each architecture; ``distribution.png``: of the change against passive
  for the do-no-harm metrics;
- ``heatmap_<metric>.png``: scenario x architecture, the worst (largest) change over the
  perturbations and seeds;
- ``report.md``: the do-no-harm table (cases more than :data:`HARM_PCT` worse than passive
  on a :data:`HARM_METRICS` metric) and the worst cases, each with the command that reruns it
  alone (``his sweep case DIR KEY``), and the failed cases with their errors.
"""

import math
from collections import defaultdict
from pathlib import Path

from his.errors import ParameterError
from his.sweep.engine import read_table
from his.sweep.study import ARCHITECTURES, METRICS

#: The metrics of the do-no-harm rule (issue 20 item 5) and its tolerance (%).
HARM_METRICS = ('roll_peak', 'pitch_peak', 'heave_acc_peak', 'tyre_load_peak')
HARM_PCT = 5.0
ACTIVE = ('active_his', 'full_active')


def changes(rows):
    """``(row, {metric: change % against passive})`` for every ok non-passive row."""
    ref = {(r['vehicle'], r['scenario'], r['perturbation'], r['seed']): r for r in rows
           if r['architecture'] == 'passive' and r['status'] == 'ok'}
    out = []
    for r in rows:
        if r['architecture'] == 'passive' or r['status'] != 'ok':
            continue
        p = ref.get((r['vehicle'], r['scenario'], r['perturbation'], r['seed']))
        if p is None:
            continue
        out.append((r, {m: 100.0 * (r[m] / p[m] - 1.0) for m in HARM_METRICS
                        if m in r and p.get(m) and p[m] > 0}))
    return out


def harm_cases(rows, tol=HARM_PCT):
    """The active cases worse than passive by more than ``tol`` % (row, metric, change)."""
    return sorted(((r, m, c) for r, ch in changes(rows) if r['architecture'] in ACTIVE
                   for m, c in ch.items() if c > tol), key=lambda x: -x[2])


def _plots(rows, out):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    ch = changes(rows)
    archs = sorted({r['architecture'] for r, _ in ch})
    fig, axes = plt.subplots(1, len(HARM_METRICS), figsize=(4 * len(HARM_METRICS), 4))
    for ax, m in zip(axes, HARM_METRICS, strict=True):
        data = [[c[m] for r, c in ch if r['architecture'] == a and m in c] for a in archs]
        ax.boxplot([d or [math.nan] for d in data], tick_labels=archs)
        ax.axhline(0, color='k', lw=0.8)
        ax.axhline(HARM_PCT, color='r', lw=0.8, ls='--')
        ax.set_title(f'{m}: change vs passive (%)')
        ax.tick_params(axis='x', rotation=45)
    fig.tight_layout()
    fig.savefig(out / 'distribution.png', dpi=110)
    plt.close(fig)
    metrics = [k for k in METRICS if k in rows[0]]
    ok = [r for r in rows if r['status'] == 'ok']
    all_archs = [a for a in ARCHITECTURES if any(r['architecture'] == a for r in ok)]
    ncol = 4
    fig, axes = plt.subplots(math.ceil(len(metrics) / ncol), ncol,
                             figsize=(4.2 * ncol, 3.2 * math.ceil(len(metrics) / ncol)),
                             squeeze=False)
    for ax, m in zip(axes.flat, metrics, strict=False):
        data = [[r[m] for r in ok if r['architecture'] == a] for a in all_archs]
        ax.boxplot([d or [math.nan] for d in data], tick_labels=all_archs)
        ax.set_title(f'{METRICS[m][0]} ({METRICS[m][1]})', fontsize=9)
        ax.tick_params(axis='x', rotation=45, labelsize=7)
    for ax in list(axes.flat)[len(metrics):]:
        ax.set_visible(False)
    fig.tight_layout()
    fig.savefig(out / 'distribution_all.png', dpi=100)
    plt.close(fig)
    scen = sorted({r['scenario'] for r, _ in ch})
    for m in HARM_METRICS:
        grid = [[max((c[m] for r, c in ch if r['scenario'] == s and r['architecture'] == a
                      and m in c), default=math.nan) for a in archs] for s in scen]
        fig, ax = plt.subplots(figsize=(1.6 * len(archs) + 3, 0.35 * len(scen) + 1.5))
        im = ax.imshow(grid, cmap='RdBu_r', vmin=-50, vmax=50, aspect='auto')
        ax.set_xticks(range(len(archs)), archs, rotation=30)
        ax.set_yticks(range(len(scen)), scen)
        for i, line in enumerate(grid):
            for j, v in enumerate(line):
                if not math.isnan(v):
                    ax.text(j, i, f'{v:+.0f}', ha='center', va='center', fontsize=7)
        fig.colorbar(im, label='worst change vs passive (%)')
        ax.set_title(f'{m}: worst case over the perturbations')
        fig.tight_layout()
        fig.savefig(out / f'heatmap_{m}.png', dpi=110)
        plt.close(fig)


def summary_table(rows):
    """Markdown: per architecture and do-no-harm metric, median / worst change and harm count."""
    ch = changes(rows)
    lines = ['| architecture | metric | cases | median change | worst change | '
             f'cases > +{HARM_PCT:g} % |', '|---|---|---|---|---|---|']
    for a in sorted({r['architecture'] for r, _ in ch}):
        for m in HARM_METRICS:
            v = sorted(c[m] for r, c in ch if r['architecture'] == a and m in c)
            if not v:
                continue
            med = v[len(v) // 2] if len(v) % 2 else 0.5 * (v[len(v) // 2 - 1] + v[len(v) // 2])
            lines.append(f'| {a} | {m} | {len(v)} | {med:+.1f} % | {v[-1]:+.1f} % | '
                         f'{sum(x > HARM_PCT for x in v)} |')
    return '\n'.join(lines)


def scenario_table(rows):
    """Markdown: scenario x architecture, the worst change (%) over the perturbations of each
    do-no-harm metric, as ``roll / pitch / heave acc / tyre load``."""
    ch = changes(rows)
    archs = [a for a in ARCHITECTURES if any(r['architecture'] == a for r, _ in ch)]
    lines = ['| scenario | ' + ' | '.join(archs) + ' |', '|---' * (len(archs) + 1) + '|']

    def cell(s, a):
        vals = []
        for m in HARM_METRICS:
            v = [c[m] for r, c in ch if r['scenario'] == s and r['architecture'] == a
                 and m in c]
            vals.append(f'{max(v):+.0f}' if v else '-')
        return ' / '.join(vals)
    for s in sorted({r['scenario'] for r, _ in ch}):
        lines.append(f'| {s} | ' + ' | '.join(cell(s, a) for a in archs) + ' |')
    return '\n'.join(lines)


def write_report(out_dir, worst=15):
    """Write the report of a study directory; returns the path of ``report.md``."""
    out_dir = Path(out_dir)
    table = read_table(out_dir)
    if table is None:
        raise ParameterError(f'{out_dir}: no results/part-*.parquet (run his sweep first)')
    rows = table.to_pylist()
    rep = out_dir / 'report'
    rep.mkdir(exist_ok=True)
    _plots(rows, rep)
    n_ok = sum(r['status'] == 'ok' for r in rows)
    by_arch = defaultdict(int)
    for r in rows:
        by_arch[r['architecture']] += 1
    text = [f'# Sweep report: {out_dir}', '',
            f'{len(rows)} cases ({n_ok} ok, {len(rows) - n_ok} failed); per architecture: '
            + ', '.join(f'{a} {n}' for a, n in sorted(by_arch.items())), '',
            'Change against the passive car (same true car, road and seed), %:', '',
            summary_table(rows), '',
            'Worst change (%) per scenario over the perturbations, '
            'roll / pitch / heave acc / tyre load peaks ("-": passive value 0):', '',
            scenario_table(rows), '',
            f'## Do-no-harm: active cases more than {HARM_PCT:g} % worse than passive', '']
    harm = harm_cases(rows)
    text += ['| architecture | scenario | perturbation | metric | change | rerun |',
             '|---|---|---|---|---|---|']
    for r, m, c in harm[:worst]:
        text.append(f'| {r["architecture"]} | {r["scenario"]} | {r["perturbation"]} | {m} | '
                    f'{c:+.1f} % | `his sweep case {out_dir} {r["key"]}` |')
    text += ['', f'{len(harm)} (case, metric) pairs in all.', '']
    failed = [r for r in rows if r['status'] != 'ok']
    if failed:
        text += ['## Failed cases', '']
        text += [f'- {r["architecture"]} {r["scenario"]} {r["perturbation"]}: {r["error"][:300]}'
                 f' (`his sweep case {out_dir} {r["key"]}`)' for r in failed]
    text += ['', 'Plots: distribution_all.png, distribution.png, ' + ', '.join(f'heatmap_{m}.png'
                                                        for m in HARM_METRICS)]
    path = rep / 'report.md'
    path.write_text('\n'.join(text) + '\n')
    return path

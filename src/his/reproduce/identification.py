"""Thesis §7.2 (Tables 7.2, 7.3 and 7.5) with simulated drop tests of the SUV.

The thesis measured a Ford Territory; we drop the 10-DOF SUV of Table 3.2 (the truth is
known), through the default sensor models, and run the same procedure
(docs/identification.md). Rows compare what the comparison means: Table 7.2's FFT-vs-SVM
gap (thesis <= 5.3 %) and our SVM against the true model, Table 7.3's physical
parameters against the truth, Table 7.5's added roll stiffness against the project's static
computation and the thesis's ordering.
"""

import numpy as np

from his.identify.analysis import identify_modal, public
from his.identify.droptest import run_drop
from his.identify.physical import fit, merge_modes, model_modes, model_of, param_value
from his.identify.rollstiff import table_7_5
from his.params import load_vehicle

THESIS_EPS_MAX = 5.3                 # % Table 7.2, unsprung mass row
THESIS_TABLE_7_5 = {'anti_roll_bar': 16.5, 'his_20bar': 22.9, 'his_30bar': 26.7}   # kN m/rad


def _row(finding, thesis, ours, difference, ok, note=''):
    return {'finding': finding, 'thesis': thesis, 'ours': ours, 'difference': difference,
            'ok': bool(ok), 'note': note}


def run(args=None):
    """Rows of the §7.2 reproduction."""
    quick = getattr(args, 'quick', False)
    vp = load_vehicle('suv_table3_2')
    duration = 4.0 if quick else 5.0
    modal = {k: public(identify_modal([run_drop(k, duration=duration)]))
             for k in ('bounce', 'roll')}
    truth = {r[0]: (r[1] / (2 * np.pi), r[2]) for r in model_modes(model_of(vp))}
    rows = []
    for kind, name in (('bounce', 'body_bounce'), ('roll', 'body_roll')):
        m = next((m for m in modal[kind]['modes'] if m['name'] == name), None)
        if m is None:
            rows.append(_row(f'Table 7.2 {name}', 'identified', 'not found', '', False))
            continue
        eps = m['epsilon_percent']
        rows.append(_row(
            f'Table 7.2 {name}: FFT vs SVM damped frequency gap epsilon (%)',
            f'<= {THESIS_EPS_MAX}', eps, None if eps is None else eps - THESIS_EPS_MAX,
            eps is not None and eps <= THESIS_EPS_MAX,
            f'SVM f_d {m["damped_frequency_hz"]:.4f} Hz, FFT {m["fft_damped_frequency_hz"]:.4f}'
            ' Hz; FFT peaks of modes with zeta ~0.2 are broad'))
        f_true, z_true = truth[name]
        err = 100 * (m['frequency_hz'] / f_true - 1)
        rows.append(_row(
            f'Table 7.2 {name}: SVM f_n vs the true model (%)', 'no truth (measured car)',
            f'{m["frequency_hz"]:.4f} Hz, zeta {m["damping_ratio"]:.4f}',
            f'{err:+.2f} %, zeta {m["damping_ratio"] - z_true:+.4f}',
            abs(err) <= 1.0 and abs(m['damping_ratio'] - z_true) <= 0.02,
            'truth: linear 7-DOF model; the roll mode of the 10-DOF car is lowered by the '
            'gravity moment m_s g h_s' if name == 'body_roll' else 'truth: linear 7-DOF model'))
    M = float(vp['m_s'] + np.sum(vp['m_u']))
    template = vp.with_values(k_s=[30000.0] * 4, c_s=[2000.0] * 4, I_xx=600.0, I_yy=3000.0)
    res = fit(template, merge_modes(list(modal.values())), M)
    for name in ('m_s', 'I_xx', 'I_yy', 'k_s_front', 'k_s_rear', 'c_s_front', 'c_s_rear'):
        if name not in res['values']:
            rows.append(_row(f'Table 7.3 {name}', 'estimated', 'undetermined', '', False,
                             'left at the template value'))
            continue
        v, t = res['values'][name], param_value(vp, name)
        rows.append(_row(f'Table 7.3 {name} from bounce + roll drops vs truth',
                         'estimated (no truth)', f'{v:.5g} +- {res["standard_errors"][name]:.2g}',
                         f'{100 * (v / t - 1):+.2f} %', abs(v / t - 1) <= 0.05,
                         f'truth {t:g}; template started 15-25 % off'))
    by = {'anti_roll_bar': [public(identify_modal([run_drop('roll', device='anti_roll_bar',
                                                             duration=duration)]))]}
    if not quick:
        for p in (20, 30):
            by[f'his_{p}bar'] = [public(identify_modal([run_drop(
                'roll', device='his', pressure_bar=p, duration=duration)]))]
    try:
        t75 = table_7_5(vp, by, {'his_20bar': 20.0, 'his_30bar': 30.0})
    except Exception as exc:   # a device whose roll mode was not identified
        return rows + [_row('Table 7.5', 'k_tr per device', 'not identified', '', False,
                            str(exc))]
    for r in t75[1:]:
        d = r['k_tr_vs_static_percent']
        rows.append(_row(
            f'Table 7.5 k_tr of {r["system"]} (kN m/rad) vs our static computation',
            THESIS_TABLE_7_5.get(r['system']), round(r['k_tr'] / 1e3, 2),
            f'{d:+.1f} % vs static {r["static_k_tr"] / 1e3:.2f}', abs(d) <= 5.0,
            f'thesis is the Ford Territory; dc_s {r["dc_s_percent"]:+.1f} % (thesis -14 to '
            '-24 %)'))
    return rows

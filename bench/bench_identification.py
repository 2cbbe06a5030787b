#!/usr/bin/env python3
"""Accuracy of the drop-test identification (docs/identification.md, issue 16 targets).

For the SUV of Table 3.2 and three vehicle sets of our own (rear-heavy mass distribution,
soft front / stiff rear springs, low damping), simulated drops (bounce, roll, pitch) of
the 10-DOF car at 1 kHz, 5 s, default sensor noise, seed 0:

- modal: identified f_n and zeta of the body modes against the 7-DOF model with the
  gravity roll moment (``his.identify.physical.model_of``); targets 1 % and 0.02; per drop
  (with the tool's low-confidence mark) and ``merged:`` (the three drops associated by
  pole, :func:`his.identify.physical.merge_modes`, what the physical fit uses);
- physical: the inverse problem from the three drops, template = the SUV with its
  stiffness, damping and inertias 20 % off; target 5 % per parameter;
- devices: k_tr of the anti-roll bar (and with ``--his`` the 20/30-bar HIS) from roll drops,
  against the static computation; target 5 %.

Run: ``source env.sh && python bench/bench_identification.py [--vehicles suv,...] [--his]
[--json] [--cache DIR]``. A benchmark, not a test: it prints PASS/FAIL per target and exits 0.
"""

import argparse
import json
from pathlib import Path

import numpy as np

from his.identify.analysis import identify_modal, public
from his.identify.droptest import run_drop
from his.identify.physical import fit, merge_modes, model_modes, model_of, param_value
from his.identify.rollstiff import table_7_5
from his.params import load_vehicle


def vehicles():
    suv = load_vehicle('suv_table3_2')
    return {
        'suv': suv,
        'rear_heavy': suv.with_values(l_f=1.60, l_r=1.19, m_s=1650.0, I_yy=3300.0),
        'soft_front': suv.with_values(k_s=[30000.0, 30000.0, 55000.0, 55000.0]),
        'low_damping': suv.with_values(c_s=[1500.0, 1500.0, 1700.0, 1700.0], I_xx=650.0),
    }


def modal_of(vp, kind, device=None, pressure_bar=None, cache=None, label=None):
    """``public(identify_modal([run_drop(...)]))``; with ``cache`` (a directory) kept as
    ``<label>_<kind>[_<device>[_<p>bar]].json`` and read back on a rerun (the drop and the
    modal step are deterministic: seed 0)."""
    bar = None if pressure_bar is None else f'{pressure_bar:g}bar'
    name = '_'.join(str(x) for x in (label, kind, device, bar) if x is not None)
    path = Path(cache) / f'{name}.json' if cache else None
    if path is not None and path.exists():
        return json.loads(path.read_text())
    kw = {'device': device} if device else {}
    if pressure_bar is not None:
        kw['pressure_bar'] = pressure_bar
    res = public(identify_modal([run_drop(kind, vehicle=vp, **kw)]))
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(res, default=float))
    return res


def bench_vehicle(vp, his=False, cache=None, label=None):
    modal = {k: modal_of(vp, k, cache=cache, label=label) for k in ('bounce', 'roll', 'pitch')}
    truth = {r[0]: (r[1] / (2 * np.pi), r[2]) for r in model_modes(model_of(vp))}
    modes = {}
    for kind, res in modal.items():
        for m in res['modes']:
            if m['name'] in truth and m['name'].startswith('body'):
                f, z = truth[m['name']]
                modes[f'{kind}:{m["name"]}'] = {
                    'f_err_percent': 100 * (m['frequency_hz'] / f - 1),
                    'zeta_err': m['damping_ratio'] - z,
                    'low_confidence': bool(m['low_confidence']), 'share': m['share']}
    association = []
    merged = merge_modes(list(modal.values()), report=association)
    for t in merged:                 # the three drops together, as the physical fit uses them
        if t['name'] in truth and t['name'].startswith('body'):
            f, z = truth[t['name']]
            modes[f'merged:{t["name"]}'] = {
                'f_err_percent': 100 * (t['frequency_hz'] / f - 1),
                'zeta_err': t['damping_ratio'] - z, 'low_confidence': False}
    M = float(vp['m_s'] + np.sum(vp['m_u']))
    tmpl = vp.with_values(k_s=vp['k_s'] * 0.8, c_s=vp['c_s'] * 1.2, I_xx=vp['I_xx'] * 0.8,
                          I_yy=vp['I_yy'] * 1.2)
    res = fit(tmpl, merged, M)
    phys = {n: 100 * (v / param_value(vp, n) - 1) for n, v in res['values'].items()}
    by = {'anti_roll_bar': [modal_of(vp, 'roll', 'anti_roll_bar', cache=cache, label=label)]}
    if his:
        for p in (20, 30):
            by[f'his_{p}bar'] = [modal_of(vp, 'roll', 'his', p, cache=cache, label=label)]
    try:
        dev = {r['system']: r['k_tr_vs_static_percent'] for r in table_7_5(
            vp, by, {'his_20bar': 20.0, 'his_30bar': 30.0})[1:]}
    except Exception as exc:     # noqa: BLE001 - reported, not hidden
        dev = {'error': str(exc)}
    return {'modes': modes, 'association': association,
            'physical_percent': phys, 'undetermined': res['undetermined'],
            'device_k_tr_vs_static_percent': dev}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--vehicles', default='suv,rear_heavy,soft_front,low_damping')
    ap.add_argument('--his', action='store_true')
    ap.add_argument('--json', action='store_true')
    ap.add_argument('--cache', default=None, metavar='DIR',
                    help='keep the modal results of the drops in DIR and reuse them')
    args = ap.parse_args()
    sets = vehicles()
    out = {name: bench_vehicle(sets[name], args.his, args.cache, name)
           for name in args.vehicles.split(',')}
    if args.json:
        print(json.dumps(out, indent=2, default=float))
        return 0
    for name, r in out.items():
        print(f'== {name}')
        for k, m in r['modes'].items():
            ok = abs(m['f_err_percent']) <= 1 and abs(m['zeta_err']) <= 0.02
            verdict = 'PASS' if ok else 'FAIL'
            if m['low_confidence']:          # the tool says so: the alternative
                verdict += f' (marked low-confidence, share {100 * m["share"]:.1f} %)'
            print(f'  {k:<24} f {m["f_err_percent"]:+6.2f} %  zeta {m["zeta_err"]:+.4f}  '
                  f'{verdict}')
        for line in r['association']:
            print(f'  association: {line}')
        for n, e in r['physical_percent'].items():
            print(f'  {n:<24} {e:+6.2f} %  {"PASS" if abs(e) <= 5 else "FAIL"}')
        for n in r['undetermined']:
            print(f'  {n:<24} undetermined  FAIL')
        for n, e in r['device_k_tr_vs_static_percent'].items():
            ok = isinstance(e, float) and abs(e) <= 5
            print(f'  k_tr {n:<19} {e if isinstance(e, str) else f"{e:+6.2f} %"}  '
                  f'{"PASS" if ok else "FAIL"}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())

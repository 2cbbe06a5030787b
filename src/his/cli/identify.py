"""``his identify``: vehicle identification from drop tests (thesis §7.2).

Sub-commands: ``drop`` (simulate a drop test to a CSV file or a bag), ``modal`` (SVM
modal parameters, ERA cross-check, FFT peaks), ``physical`` (inverse eigenvalue problem
to a vehicle file) and ``roll-stiffness`` (Table 7.5).
"""

import json
from pathlib import Path


def _drop(args):
    from his.identify.droptest import run_drop
    from his.sensors import SensorSet
    rec = run_drop(args.kind, vehicle=args.vehicle, height=args.height, device=args.device,
                   pressure_bar=args.pressure, duration=args.duration, dt=args.dt,
                   sensors=SensorSet(seed=args.seed, ideal=args.ideal), seed=args.seed)
    out = Path(args.out)
    if out.suffix == '.csv':
        cols = rec.to_csv(out)
        print(f'wrote {len(rec.t)} samples of {len(cols)} channels to {out}')
    else:
        n = rec.to_bag(out, overwrite=args.overwrite)
        print(f'wrote {n} SuspensionMeasurement messages to {out}')
    return 0


def _modal(args):
    from his.identify.analysis import identify_modal, public
    from his.identify.records import load_record
    records = [load_record(p) for p in args.data]
    chans = args.channels.split(',') if args.channels else None
    res = identify_modal(records, chans)
    if args.plot:
        from his.identify.plots import plot_modal
        res['plots'] = plot_modal(res, args.plot)
    out = public(res)
    if args.json:
        print(json.dumps(out, indent=2, default=_jsonable))
        return 0
    for r in out['records']:
        print(f'{r.get("file", "?")}: {r.get("kind", "")} drop, device {r.get("device", "?")},'
              f' decay from {r["t0_s"]:.2f} s, identified at {r["fs_identification_hz"]:.0f} Hz')
    print(f'{"mode":<18} {"f_n (Hz)":>14} {"f_d (Hz)":>9} {"FFT f_d":>8} {"eps %":>6} '
          f'{"zeta":>14} {"ERA f_n":>8}')
    for m in out['modes']:
        era = m['era']['frequency_hz'] if m['era'] else float('nan')
        eps = m['epsilon_percent'] if m['epsilon_percent'] is not None else float('nan')
        flag = '  LOW CONFIDENCE: ' + '; '.join(m['notes']) if m['low_confidence'] else ''
        print(f'{m["name"]:<18} {m["frequency_hz"]:7.4f}+-{m["frequency_hz_uncertainty"]:<6.4f}'
              f'{m["damped_frequency_hz"]:9.4f} {m["fft_damped_frequency_hz"]:8.4f} {eps:6.1f} '
              f'{m["damping_ratio"]:7.4f}+-{m["damping_ratio_uncertainty"]:<6.4f}{era:8.4f}{flag}')
    print(f'{len(out["rejected"])} poles rejected (noise modes), e.g. '
          + '; '.join(f'{r["frequency_hz"]:.2f} Hz: {r["reason"]}' for r in out['rejected'][:3]))
    for w in out['warnings']:
        print(f'warning: {w}')
    return 0


def _jsonable(o):
    import numpy as np
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, complex):
        return [o.real, o.imag]
    return str(o)


def _load_modal(paths):
    from his.errors import ParameterError
    out = []
    for p in paths:
        try:
            out.append(json.loads(Path(p).read_text()))
        except (OSError, json.JSONDecodeError) as exc:
            raise ParameterError(f'modal file {p}: {exc}') from None
        if 'modes' not in out[-1]:
            raise ParameterError(f'modal file {p}: no "modes" (write it with his identify '
                                 'modal --json)')
    return out


def _physical(args):
    from his.identify.physical import file_hash, fit, merge_modes, vehicle_yaml
    from his.params import load_vehicle
    results = _load_modal(args.modal)
    template = load_vehicle(args.template)
    association = []
    targets = merge_modes(results, report=association)
    res = fit(template, targets, args.total_mass)
    # a mode estimate renamed or left out by the association across drops is said, in the
    # output and in the file's provenance
    res['warnings'] = [f'mode association: {a}' for a in association] + res['warnings']
    name = args.name or Path(args.out).stem
    vp = res['vehicle']
    vp = type(vp)(name=name, source=f'identified from drop tests ({", ".join(args.modal)}) by '
                  f'his identify physical; template {template.name}', layout=vp.layout,
                  values=vp.values)
    text = vehicle_yaml(vp, res, [(p, file_hash(p)) for p in args.modal],
                        f'inverse eigenvalue problem, {template.layout} form', args.total_mass)
    Path(args.out).write_text(text)
    load_vehicle(args.out)            # the stack's loader must read it back
    out = {'out': args.out, 'values': res['values'], 'standard_errors': res['standard_errors'],
           'undetermined': res['undetermined'], 'warnings': res['warnings'],
           'residuals': res['residuals']}
    if args.json:
        print(json.dumps(out, indent=2, default=_jsonable))
        return 0
    for n, v in res['values'].items():
        print(f'{n:<10} {v:12.6g} +- {res["standard_errors"][n]:.3g}')
    for w in res['warnings']:
        print(f'warning: {w}')
    print(f'wrote {args.out}')
    return 0


def _roll(args):
    from his.identify.rollstiff import table_7_5
    from his.params import load_vehicle
    vp = load_vehicle(args.vehicle)
    by, pressures = {}, {}
    for spec in args.device:
        label, _, files = spec.partition('=')
        by[label] = _load_modal(files.split(','))
        if label.startswith('his'):
            digits = ''.join(c for c in label if c.isdigit())
            pressures[label] = float(digits) if digits else 20.0
    rows = table_7_5(vp, by, pressures, args.front_share)
    if args.json:
        print(json.dumps(rows, indent=2, default=_jsonable))
        return 0
    print(f'{"system":<14} {"k_roll kNm/rad":>14} {"k_tr":>8} {"dk %":>6} {"c_s Ns/m":>9} '
          f'{"dc %":>6} {"static k_tr":>11}')
    for r in rows:
        print(f'{r["system"]:<14} {r["k_roll"] / 1e3:14.2f} {r["k_tr"] / 1e3:8.2f} '
              f'{r["dk_roll_percent"]:6.1f} {r["c_s"]:9.0f} {r["dc_s_percent"]:6.1f} '
              f'{r["static_k_tr"] / 1e3:11.2f}')
    return 0


def register(subparsers):
    """Add the ``identify`` command."""
    parser = subparsers.add_parser(
        'identify', help='vehicle identification from drop tests (thesis 7.2)',
        description='Drop tests (thesis 7.2.3), modal parameters by the State Variable Method '
                    '(7.2.4), physical parameters by the inverse eigenvalue problem (7.2.5) '
                    'and the roll stiffness of anti-roll devices (7.2.6). See '
                    'docs/identification.md.')
    sub = parser.add_subparsers(dest='identify_command', required=True, metavar='STEP')
    p = sub.add_parser('drop', help='simulate a drop test to a CSV file or a bag')
    p.add_argument('kind', help='bounce, roll, pitch or a drop scenario name / YAML path')
    p.add_argument('--out', required=True, help='FILE.csv or a bag directory')
    p.add_argument('--vehicle', default=None, help='vehicle set or YAML (default: the SUV)')
    p.add_argument('--device', choices=('none', 'anti_roll_bar', 'his'), default=None)
    p.add_argument('--pressure', type=float, default=None, help='HIS pressure (bar)')
    p.add_argument('--height', type=float, default=None, help='block height (m)')
    p.add_argument('--duration', type=float, default=None, help='record length (s)')
    p.add_argument('--dt', type=float, default=None, help='sample step (s)')
    p.add_argument('--seed', type=int, default=0, help='sensor noise seed')
    p.add_argument('--ideal', action='store_true', help='ideal sensors (no noise)')
    p.add_argument('--overwrite', action='store_true')
    p.set_defaults(func=_drop)
    p = sub.add_parser('modal', help='modal parameters of drop records (SVM, ERA, FFT)')
    p.add_argument('data', nargs='+', help='CSV files or bags of repeated drops')
    p.add_argument('--channels', default=None, help='comma-separated channels (default: the '
                   'body accelerometers, gyros and hub accelerometers present)')
    p.add_argument('--json', action='store_true')
    p.add_argument('--plot', metavar='DIR', default=None, help='write PNG figures into DIR')
    p.set_defaults(func=_modal)
    p = sub.add_parser('physical', help='physical parameters from modal files (inverse '
                                        'eigenvalue problem) to a vehicle file')
    p.add_argument('--modal', nargs='+', required=True, help='JSON of his identify modal')
    p.add_argument('--total-mass', type=float, required=True, help='total mass M (kg)')
    p.add_argument('--template', default='suv_table3_2', help='vehicle set giving the model '
                   'form (layout), geometry and the values not determined')
    p.add_argument('--out', required=True, help='VEHICLE.yaml to write')
    p.add_argument('--name', default=None, help='vehicle name (default: the file stem)')
    p.add_argument('--json', action='store_true')
    p.set_defaults(func=_physical)
    p = sub.add_parser('roll-stiffness', help='Table 7.5: roll stiffness and damping added by '
                                              'anti-roll devices')
    p.add_argument('--vehicle', required=True, help='the car without a device (identified)')
    p.add_argument('--device', action='append', required=True, metavar='LABEL=MODAL.json,...',
                   help='e.g. anti_roll_bar=bar.json, his_20bar=h20.json (repeatable)')
    p.add_argument('--front-share', type=float, default=0.5, help='front share of k_tr')
    p.add_argument('--json', action='store_true')
    p.set_defaults(func=_roll)

"""``his control``: offline design of the active-HIS controllers.

``his control design`` synthesises the switched mode gains (thesis Ch 5) and writes
gains files (his.control.gains); ``his control hinf`` reports the roll-plane H-infinity
design of §7.4.6 (γ and independently computed closed-loop norms).
"""

import json

from his.params.vehicle import DEFAULT_VEHICLE


def _design(args):
    from his.control.design import default_gains_path, write_gains
    from his.errors import ParameterError
    from his.params import load_vehicle
    vehicle = load_vehicle(args.params)
    archs = ('active_his', 'full_active') if args.arch == 'both' else (args.arch,)
    if args.out and len(archs) > 1:
        raise ParameterError('--out names one file; give --arch active_his or full_active')
    rows = []
    for arch in archs:
        path = args.out or default_gains_path(arch, vehicle.name)
        bound = {'auto': None, 'on': True, 'off': False}[args.deflection_bound]
        path, gains, cert = write_gains(vehicle, arch, path, solver=args.solver,
                                        deflection_bound=bound)
        rows.append({'architecture': arch, 'path': str(path), 'gamma': gains.gamma,
                     'solver': gains.info['solver'], 'solve_time_s': gains.info['solve_time_s'],
                     'certificate': cert})
    if args.json:
        print(json.dumps(rows, indent=2))
    else:
        for r in rows:
            g = ' '.join(f'{m}={v:.3f}' for m, v in r['gamma'].items())
            c = r['certificate']
            print(f'{r["architecture"]}: wrote {r["path"]} ({r["solver"]}, '
                  f'{r["solve_time_s"]:.2f} s)\n  gamma {g}\n  certificate '
                  f'{"OK" if c["ok"] else "FAILED"}: min eig P = {c["min_eig_P"]:.3g}, '
                  f'max eig(A_cl^T P + P A_cl)/|P| = {c["max_eig_lyap"]:.3g} over '
                  f'{c["n_cases"]} mode/blend/configuration cases')
    return 0 if all(r['certificate']['ok'] for r in rows) else 1


def _hinf(args):
    from his.control.design import roll_hinf_report
    rep = roll_hinf_report(args.params)
    if args.json:
        print(json.dumps(rep, indent=2))
    else:
        print(f'roll-plane H-infinity (thesis 7.4.6) on {rep["vehicle"]}: gamma = '
              f'{rep["gamma"]:.5g}; closed-loop norm by frequency sweep {rep["norm_sweep"]:.5g}, '
              f'by control.norm {rep["norm_control"]:.5g}; controller order '
              f'{rep["controller_order"]}')
    return 0


def register(subparsers):
    """Add the ``control`` command."""
    parser = subparsers.add_parser(
        'control', help='design the active-HIS controllers (writes gains files)',
        description='Offline H-infinity design for the active HIS. Nodes load the files '
                    'this writes and never synthesise at start-up.')
    sub = parser.add_subparsers(dest='control_command', required=True, metavar='ACTION')
    d = sub.add_parser('design', help='switched mode gains with a common Lyapunov P (Ch 5)')
    d.add_argument('--arch', default='active_his',
                   choices=('active_his', 'full_active', 'both'),
                   help='actuator architecture: one servo + valves, or 4 force actuators')
    d.add_argument('--params', default=DEFAULT_VEHICLE,
                   help='full-car vehicle parameter set (default suv_table3_2)')
    d.add_argument('--solver', default='CLARABEL', choices=('CLARABEL', 'SCS'),
                   help='SDP solver (default CLARABEL)')
    d.add_argument('--deflection-bound', default='auto', choices=('auto', 'on', 'off'),
                   help='second stage: least strut-deflection bound with every gamma within '
                        '0.1 %% of its optimum (auto: on for full_active, off for active_his)')
    d.add_argument('--out', default=None,
                   help='gains file to write (default: the shipped file in his/data/control)')
    d.add_argument('--json', action='store_true', help='print JSON')
    d.set_defaults(func=_design)
    h = sub.add_parser('hinf', help='roll-plane H-infinity design of thesis 7.4.6')
    h.add_argument('--params', default='roll_half_car_table4_1',
                   help='roll-plane half-car parameter set (default roll_half_car_table4_1)')
    h.add_argument('--json', action='store_true', help='print JSON')
    h.set_defaults(func=_hinf)
